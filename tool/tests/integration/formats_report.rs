//! Diagnosis report JSON (spec section 3): exact field names, validation of names and invariants,
//! findings ordered by `explains`, write → read round trip.

use rotormix_tool::physics::effects::Effect;
use rotormix_tool::report::{
    ChannelStats, Confounded, Discovered, DiscoveredTerm, Finding, Param, Report, Unexplained, Verdict, CHANNELS,
    FORMAT,
};
use std::collections::BTreeMap;

fn finding(effect: &Effect, explains: f64) -> Finding {
    let (parameters, windows) = Finding::parameters_of(effect);
    let uncertainty = parameters
        .iter()
        .map(|(k, v)| {
            let u = match v {
                Param::Number(_) => Param::Number(0.01),
                Param::Array(a) => Param::Array(vec![0.01; a.len()]),
            };
            (k.clone(), u)
        })
        .collect();
    let channels = vec!["acc_x".to_string(), "acc_y".to_string()];
    Finding {
        effect: effect.id().into(),
        parameters,
        uncertainty,
        channels,
        windows,
        explains,
        summary: "s".into(),
        tested: None,
    }
}

fn report() -> Report {
    let stats = ChannelStats { noise: 0.05, rms_before: 0.61, rms_after: 0.07 };
    Report {
        format: FORMAT.into(),
        recording: "flight.csv".into(),
        model: "nominal.toml".into(),
        verdict: Verdict::Mismatch,
        channels: CHANNELS.iter().map(|c| (c.to_string(), stats)).collect(),
        findings: vec![
            finding(&Effect::Mass { mass: 0.55 }, 0.3),
            finding(&Effect::RotorDrag { dx: 0.41, dy: 0.37, dz: 0.02 }, 0.91),
            finding(&Effect::ExternalForce { force: [0.5, 0.0, 0.0], windows: Some(vec![[12.5, 31.0]]) }, 0.5),
        ],
        unexplained: vec![Unexplained {
            channels: vec!["dw_z".into()],
            windows: Some(vec![[40.2, 41.0]]),
            summary: "u".into(),
        }],
        confounded: vec![Confounded { effects: vec!["mass".into(), "thrust_curve".into()], summary: "c".into() }],
        discovered: Vec::new(),
        ignored_columns: Vec::new(),
    }
}

fn discovered() -> Discovered {
    Discovered {
        channel: "dw_y".into(),
        terms: vec![DiscoveredTerm { feature: "v_x".into(), coefficient: -12.3, uncertainty: 0.6 }],
        windows: None,
        explains: 0.74,
        rms_before: 27.1,
        rms_after: 7.0,
        interpretation: "resembles a pitch moment".into(),
        summary: "s".into(),
    }
}

#[test]
fn discovered_entries_have_the_spec_fields_and_are_checked() {
    let mut r = report();
    r.discovered.push(discovered());
    let json: serde_json::Value = serde_json::from_str(&r.to_json_string().unwrap()).unwrap();
    let d = &json["discovered"][0];
    let keys: Vec<_> = d.as_object().unwrap().keys().cloned().collect();
    assert_eq!(
        keys,
        ["channel", "explains", "interpretation", "rms_after", "rms_before", "summary", "terms", "windows"]
    );
    assert_eq!(d["terms"], serde_json::json!([{"feature": "v_x", "coefficient": -12.3, "uncertainty": 0.6}]));
    // Only discovered entries: still a mismatch, and a valid one.
    let only = Report { findings: Vec::new(), unexplained: Vec::new(), confounded: Vec::new(), ..r.clone() };
    assert!(only.validate().is_ok());
    let bad = |edit: fn(&mut Discovered)| {
        let mut r = report();
        let mut d = discovered();
        edit(&mut d);
        r.discovered.push(d);
        r.validate().unwrap_err()
    };
    assert!(bad(|d| d.channel = "dw_q".into()).contains("discovered[0].channel"));
    assert!(bad(|d| d.terms[0].feature = "v_q".into()).contains("unknown feature `v_q`"));
    assert!(bad(|d| d.terms[0].coefficient = f64::NAN).contains("discovered[0].terms[0]"));
    assert!(bad(|d| d.terms.clear()).contains("at least one term"));
    assert!(bad(|d| d.explains = 1.5).contains("explains"));
    // A discovered structure is never a catalogue finding.
    let mut r = report();
    r.findings[0].effect = "discovered".into();
    assert!(r.validate().unwrap_err().contains("not a catalogue finding"), "{:?}", r.validate());
}

fn invalid(edit: impl FnOnce(&mut Report)) -> String {
    let mut r = report();
    edit(&mut r);
    r.validate().unwrap_err()
}

#[test]
fn json_has_exactly_the_spec_fields_and_sorted_findings() {
    let json: serde_json::Value = serde_json::from_str(&report().to_json_string().unwrap()).unwrap();
    let keys: Vec<_> = json.as_object().unwrap().keys().cloned().collect();
    assert_eq!(keys.len(), 8, "{keys:?}");
    for k in ["format", "recording", "model", "verdict", "channels", "findings", "unexplained", "confounded"] {
        assert!(json.get(k).is_some(), "{k}");
    }
    assert_eq!(json["format"], "rotormix-diagnosis/1");
    assert_eq!(json["verdict"], "mismatch");
    assert_eq!(json["channels"]["acc_x"], serde_json::json!({"noise": 0.05, "rms_before": 0.61, "rms_after": 0.07}));
    let f = &json["findings"];
    let explains: Vec<f64> = f.as_array().unwrap().iter().map(|f| f["explains"].as_f64().unwrap()).collect();
    assert_eq!(explains, [0.91, 0.5, 0.3]);
    assert_eq!(f[0]["parameters"], serde_json::json!({"dx": 0.41, "dy": 0.37, "dz": 0.02}));
    assert_eq!(f[1]["parameters"]["force"], serde_json::json!([0.5, 0.0, 0.0]));
    assert_eq!(f[1]["windows"], serde_json::json!([[12.5, 31.0]]));
    assert!(f[2]["windows"].is_null());
    let finding_keys: Vec<_> = f[0].as_object().unwrap().keys().cloned().collect();
    assert_eq!(finding_keys, ["channels", "effect", "explains", "parameters", "summary", "uncertainty", "windows"]);
}

#[test]
fn reports_round_trip_through_a_file() {
    let dir = std::env::temp_dir().join(format!("rotormix-formats-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("report.json");
    let mut r = report();
    r.ignored_columns = vec!["mode".into()];
    // The extension field of a finding tested in sample (omitted for held-out findings).
    r.findings[2].tested = Some("in_sample".into());
    r.write(&path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap().matches("\"tested\": \"in_sample\"").count(), 1);
    let back = Report::read(&path).unwrap();
    back.validate().unwrap();
    r.sort_findings();
    assert_eq!(back, r);
    assert_eq!(
        back.findings[1].to_effect(4).unwrap(),
        Effect::ExternalForce { force: [0.5, 0.0, 0.0], windows: Some(vec![[12.5, 31.0]]) }
    );
    // Unknown (additive) fields are accepted on read.
    let text = std::fs::read_to_string(&path).unwrap().replacen('{', "{\"tool\": \"other 2.0\",", 1);
    assert_eq!(Report::parse(&text, "r.json").unwrap(), r);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn validation_names_the_offending_key() {
    assert!(invalid(|r| r.format = "rotormix-diagnosis/2".into()).starts_with("format: must be"));
    let e = invalid(|r| {
        r.channels.insert("acc_w".into(), ChannelStats { noise: 0.0, rms_before: 0.0, rms_after: 0.0 });
    });
    assert!(e.starts_with("channels.acc_w: unknown channel `acc_w`"), "{e}");
    let e = invalid(|r| r.channels.get_mut("dw_x").unwrap().noise = f64::NAN);
    assert!(e.starts_with("channels.dw_x: noise and RMS values must be finite"), "{e}");
    let e = invalid(|r| r.findings[0].effect = "wind".into());
    assert!(e.starts_with("findings[0].effect: unknown effect `wind`"), "{e}");
    let e = invalid(|r| {
        let p = r.findings[1].parameters.remove("dx").unwrap();
        r.findings[1].parameters.insert("dq".into(), p);
    });
    assert_eq!(e, "findings[1].parameters.dx: missing");
    let e = invalid(|r| drop(r.findings[1].parameters.insert("dq".into(), Param::Number(1.0))));
    assert!(e.starts_with("findings[1].parameters.dq: unknown parameter"), "{e}");
    let e = invalid(|r| drop(r.findings[0].parameters.insert("mass".into(), Param::Array(vec![1.0]))));
    assert!(e.starts_with("findings[0].parameters.mass: must be a finite number"), "{e}");
    let e = invalid(|r| drop(r.findings[1].uncertainty.remove("dz")));
    assert_eq!(e, "findings[1].uncertainty: must give exactly the parameters dx, dy, dz");
    let e = invalid(|r| drop(r.findings[1].uncertainty.insert("dz".into(), Param::Number(-1.0))));
    assert!(e.starts_with("findings[1].uncertainty.dz: must have the parameter's shape"), "{e}");
    let e = invalid(|r| r.findings[0].channels = vec!["acc".into()]);
    assert!(e.starts_with("findings[0].channels: unknown channel `acc`"), "{e}");
    let e = invalid(|r| r.findings[0].windows = Some(vec![[3.0, 2.0]]));
    assert!(e.starts_with("findings[0].windows: [3, 2] is not a finite interval"), "{e}");
    assert!(invalid(|r| r.findings[0].explains = 1.5).starts_with("findings[0].explains: must lie in [0, 1]"));
    assert!(invalid(|r| r.unexplained[0].channels.clear()).starts_with("unexplained[0].channels: needs at least one"));
    assert!(invalid(|r| r.confounded[0].effects.pop().map(drop).unwrap())
        .starts_with("confounded[0].effects: needs at least two"));
}

#[test]
fn verdict_must_agree_with_the_findings() {
    let e = invalid(|r| r.verdict = Verdict::Consistent);
    assert_eq!(e, "verdict: `consistent`, but there are findings (must be `mismatch`)");
    let e = invalid(|r| {
        r.findings.clear();
        r.unexplained.clear();
        r.confounded.clear();
    });
    assert_eq!(e, "verdict: `mismatch`, but there are no findings, unexplained or confounded entries");
    let mut null = report();
    (null.verdict, null.findings, null.unexplained, null.confounded) = (Verdict::Consistent, vec![], vec![], vec![]);
    null.validate().unwrap();
    let mut bad = report();
    bad.findings[0].explains = 2.0;
    let e = bad.write(&std::env::temp_dir().join("never-written.json")).unwrap_err().to_string();
    assert!(e.contains("never-written.json: invalid report: findings[") && e.contains("explains"), "{e}");
}

#[test]
fn json_errors_have_line_and_column() {
    let e = Report::parse("{\n  \"format\": 3\n}", "r.json").unwrap_err().to_string();
    assert!(e.starts_with("r.json:2:"), "{e}");
    let _: BTreeMap<String, Param> = serde_json::from_str("{\"a\": 1, \"b\": [1, 2]}").unwrap();
}
