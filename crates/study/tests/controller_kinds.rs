//! The `[controller]` section's kinds as a study file writes them (docs/model.md §4.11–§4.13,
//! studies/README.md): each kind loads with its keys, a key of another kind or a typo is an error
//! located at the key, the new rules state their limits, and every new numeric key is a parameter
//! path (perturbations, uncertain parameters).

use clutch::ControlLaw;
use study::spec::{FileError, Source, Study};

fn check(text: &str) -> Result<Study, FileError> {
    Study::check(Source { path: "s.toml".into(), text: text.into() })
}

fn error(text: &str) -> FileError {
    match check(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

const HEAD: &str = "name = \"s\"\nkind = \"launch\"\n\n[controller]\n";

#[test]
fn the_controller_kinds_load_with_their_keys() {
    let s = check(&format!("{HEAD}kind = \"sampled\"\nperiod = 0.002\nmeasurement_delay = 0.001\nactuation_delay = 0.0005\nspeed_quantum_rpm = 2\nclutch_kp = 30\nhysteresis_observer = false\n")).unwrap();
    let ControlLaw::Sampled(c) = s.model.nominal.controller else {
        panic!("{:?}", s.model.nominal.controller)
    };
    assert_eq!(
        (c.period, c.measurement_delay, c.actuation_delay, c.speed_quantum_rpm),
        (0.002, 0.001, 0.0005, 2.0)
    );
    assert_eq!((c.law.clutch_kp, c.law.hysteresis_observer, c.law.engine_kp), (30.0, false, 8.0));
    let s = check(&format!("{HEAD}kind = \"conventional\"\ntorque_rate = 150\nhold_torque = 110\n")).unwrap();
    let ControlLaw::Conventional(c) = s.model.nominal.controller else { panic!() };
    assert_eq!((c.torque_rate, c.hold_torque, c.start_torque), (150.0, 110.0, 5.0));
    // Today's keys without `kind` are the decoupling controller, as is `kind = "decoupling"`.
    let a = check(&format!("{HEAD}clutch_kp = 30\n")).unwrap().model.nominal.controller;
    let b =
        check(&format!("{HEAD}kind = \"decoupling\"\nclutch_kp = 30\n")).unwrap().model.nominal.controller;
    assert_eq!(a, b);
    assert_eq!(a, ControlLaw::Decoupling(clutch::Decoupling { clutch_kp: 30.0, ..Default::default() }));
}

#[test]
fn a_key_the_kind_lacks_is_a_located_error() {
    let e = error(&format!("{HEAD}period = 0.01\n"));
    assert_eq!((e.key.as_str(), e.line), ("controller.period", 5), "{e}");
    assert!(
        e.rule.contains("for kind = \"decoupling\"") && e.rule.contains("a key of kind = \"sampled\""),
        "{e}"
    );
    assert!(e.rule.contains("expected one of `kind`, `clutch_kp`"), "{e}");
    let e = error(&format!("{HEAD}kind = \"conventional\"\nclutch_kp = 3\n"));
    assert_eq!((e.key.as_str(), e.line), ("controller.clutch_kp", 6), "{e}");
    assert!(e.rule.contains("kind = \"decoupling\" or \"sampled\""), "{e}");
    let e = error(&format!("{HEAD}kind = \"sampled\"\nperod = 0.01\n"));
    assert_eq!(e.key, "controller.perod", "{e}");
    assert!(
        e.rule.starts_with("unknown field `perod`, expected one of") && e.rule.contains("`period`"),
        "{e}"
    );
    let e = error(&format!("{HEAD}kind = \"sampld\"\n"));
    assert_eq!(e.key, "controller.kind", "{e}");
    assert!(e.rule.contains("unknown variant `sampld`") && e.rule.contains("`conventional`"), "{e}");
    let e = error(&format!("{HEAD}kind = \"sampled\"\nperiod = \"ten\"\n"));
    assert_eq!(e.key, "controller.period", "{e}");
    // A top-level key after [controller] gets the hint.
    let e = error(&format!("{HEAD}kind = \"sampled\"\nseed = 4\n"));
    assert!(e.rule.contains("`seed` is a top-level key"), "{e}");
}

#[test]
fn the_new_rules_are_located_and_state_their_limits() {
    let e = error(&format!("{HEAD}kind = \"sampled\"\nperiod = 1e-5\n"));
    assert_eq!(e.key, "controller.period", "{e}");
    assert!(
        e.rule.contains("must lie in [0.0001 s, antiwindup_time = 0.05 s]")
            && e.rule.ends_with("(got 0.00001)"),
        "{e}"
    );
    let e = error(&format!("{HEAD}kind = \"sampled\"\nactuation_delay = 0.5\n"));
    assert_eq!(e.key, "controller.actuation_delay", "{e}");
    assert!(e.rule.contains("[0, 0.1 s]"), "{e}");
    let e = error(&format!("{HEAD}kind = \"conventional\"\nstart_torque = 50\nhold_torque = 40\n"));
    assert_eq!(e.key, "controller.hold_torque", "{e}");
    assert!(e.rule.contains(">= start_torque = 50 N m"), "{e}");
    let e = error(&format!("{HEAD}kind = \"conventional\"\nx_max = 0\n"));
    assert_eq!(e.key, "controller.x_max", "{e}");
}

/// Every numeric key of a kind is a parameter path of a study of that kind (perturbations,
/// uncertain parameters): the rules apply, and another kind's key is an error naming it.
#[test]
fn the_new_parameters_are_paths() {
    let sampled = check(&format!("{HEAD}kind = \"sampled\"\n")).unwrap().model;
    for (path, v) in [
        ("controller.period", 0.004),
        ("controller.measurement_delay", 0.002),
        ("controller.actuation_delay", 0.003),
        ("controller.speed_quantum_rpm", 5.0),
        ("controller.clutch_kp", 20.0),
    ] {
        let l = sampled.with_overrides(&[(path.into(), v)]).unwrap();
        let ControlLaw::Sampled(c) = l.controller else { panic!() };
        let got = match path {
            "controller.period" => c.period,
            "controller.measurement_delay" => c.measurement_delay,
            "controller.actuation_delay" => c.actuation_delay,
            "controller.speed_quantum_rpm" => c.speed_quantum_rpm,
            _ => c.law.clutch_kp,
        };
        assert_eq!(got, v, "{path}");
    }
    let e = sampled.with_overrides(&[("controller.period".into(), 0.2)]).unwrap_err().to_string();
    assert!(e.starts_with("`controller.period`: must lie in") && e.ends_with("(got 0.2)"), "{e}");
    let conventional = check(&format!("{HEAD}kind = \"conventional\"\n")).unwrap().model;
    for path in ["controller.start_torque", "controller.torque_rate", "controller.hold_torque"] {
        assert!(conventional.with_overrides(&[(path.into(), 100.0)]).is_ok(), "{path}");
    }
    let decoupling = check(HEAD).unwrap().model;
    let e = decoupling.with_overrides(&[("controller.period".into(), 0.01)]).unwrap_err().to_string();
    assert!(e.contains("unknown field `period` for kind = \"decoupling\""), "{e}");
}

/// The seeded campaign's extremes (tests/campaign.rs) on every new key of each kind: the file is
/// refused with a located error or loads, and then its nominal launch ends with a status, in
/// bounded work, without a panic.
#[test]
fn extreme_values_of_the_new_keys_are_refused_or_run() {
    const VALUES: [&str; 11] =
        ["nan", "inf", "-inf", "1e308", "-1e308", "5e-324", "1e-300", "0.0", "-0.0", "1e12", "1e-12"];
    let keys = [
        ("sampled", ["period", "measurement_delay", "actuation_delay", "speed_quantum_rpm"].as_slice()),
        ("conventional", ["start_torque", "torque_rate", "hold_torque"].as_slice()),
    ];
    let (mut refused, mut ran) = (0, 0);
    for (kind, keys) in keys {
        for key in keys {
            for v in VALUES {
                let text = format!("{HEAD}kind = \"{kind}\"\n{key} = {v}\n");
                match check(&text) {
                    Err(e) => {
                        // At the key, or at the key its relation names (hold_torque >= start_torque).
                        let at = e
                            .key
                            .strip_prefix("controller.")
                            .unwrap_or_else(|| panic!("{kind} {key} = {v}: {e}"));
                        assert!(at == *key || keys.contains(&at), "{kind} {key} = {v}: {e}");
                        refused += 1;
                    }
                    Ok(s) => {
                        let l = &s.model.nominal;
                        let o = std::panic::catch_unwind(|| l.simulate(None, |_| {}))
                            .unwrap_or_else(|_| panic!("{kind} {key} = {v}: the launch panicked"));
                        assert!(
                            o.counters.steps + o.counters.rejected <= l.solver.max_steps,
                            "{kind} {key} = {v}"
                        );
                        assert!(
                            o.status == clutch::Status::Locked || !o.reason.is_empty(),
                            "{kind} {key} = {v}"
                        );
                        ran += 1;
                    }
                }
            }
        }
    }
    assert!(refused > 30 && ran > 10, "{refused} refused, {ran} ran");
}
