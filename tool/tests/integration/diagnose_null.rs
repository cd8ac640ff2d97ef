//! Recordings that match their model come out `consistent` with no findings, at both noise levels.
use super::flight_support;
use flight_support::*;
use rotormix_tool::diagnose::Verdict;

#[test]
fn clean_null_flight_is_consistent() {
    let d = run(&[], CLEAN, 11);
    assert_eq!(d.verdict, Verdict::Consistent, "{:?}", d.findings);
    assert!(d.findings.is_empty() && d.unexplained.is_empty());
}

#[test]
fn vibrating_null_flight_is_consistent() {
    let d = run(&[], VIBRATING, 12);
    assert_eq!(d.verdict, Verdict::Consistent, "{:?}", d.findings);
    assert!(d.findings.is_empty() && d.unexplained.is_empty());
}

/// More null seeds (slow; `cargo test --release --test diagnose_null -- --ignored`).
#[test]
#[ignore]
fn many_null_flights_are_consistent() {
    let mut bad = Vec::new();
    for seed in 1000..1008 {
        for noise in [CLEAN, VIBRATING] {
            let d = run(&[], noise, seed);
            if d.verdict != Verdict::Consistent {
                bad.push((
                    seed,
                    noise.acc,
                    d.findings.iter().map(|f| f.effect.id()).collect::<Vec<_>>(),
                    d.unexplained.len(),
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:?}");
}
