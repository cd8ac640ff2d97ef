//! Recordings that match their model come out `consistent` with no findings, at both noise levels.
mod diagnose_support;
use diagnose_support::*;
use rotormix::diagnose::Verdict;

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
