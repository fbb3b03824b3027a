//! A newcomer's first commands: `study init` for every kind, `check`, `show`, a short `run` of
//! what init wrote, and the unit-mistake warnings at `check` and `run`.

mod common;

use common::{Dir, study, text};

#[test]
fn init_writes_a_study_of_each_kind_that_checks_shows_and_runs() {
    let d = Dir::new("newcomer-init");
    for kind in ["characteristic", "launch", "robustness"] {
        let o = study(&d.0, &["init", kind]);
        assert!(o.status.success(), "{kind}: {}", text(&o.stderr));
        let file = format!("my-{kind}.toml");
        assert!(d.0.join(&file).is_file());
        let o = study(&d.0, &["check", &file]);
        assert!(o.status.success() && o.stderr.is_empty(), "{kind}: {}", text(&o.stderr));
        let o = study(&d.0, &["show", &file]);
        let shown = text(&o.stdout);
        assert!(o.status.success(), "{kind}: {}", text(&o.stderr));
        for row in ["clutch.pad.r1", "0.074 m", "74 mm", "inner pad radius R1", "file", "preset paper"] {
            assert!(shown.contains(row), "{kind}: `{row}` missing from show:\n{shown}");
        }
        // Init never overwrites.
        let o = study(&d.0, &["init", kind]);
        assert_eq!(o.status.code(), Some(2));
        assert!(text(&o.stderr).contains("never overwrites"), "{}", text(&o.stderr));
    }
    let o = study(&d.0, &["run", "my-characteristic.toml", "--out", "out-c"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = study(&d.0, &["run", "my-robustness.toml", "--samples", "16", "--out", "out-r", "--quiet"]);
    assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "{}", text(&o.stderr));
    assert!(d.0.join("out-r/summary.json").is_file());
    // --out names the file and the study.
    let o = study(&d.0, &["init", "launch", "--out", "clutch b.toml"]);
    assert!(o.status.success());
    assert!(std::fs::read_to_string(d.0.join("clutch b.toml")).unwrap().contains("name = \"clutch-b\""));
    let o = study(&d.0, &["init", "robust"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("kinds are characteristic, launch, robustness"));
}

#[test]
fn a_bearing_table_in_millimetres_warns_at_check_and_run() {
    let d = Dir::new("newcomer-mm");
    let file = "name = \"mm\"\nkind = \"characteristic\"\n\n[clutch.spring.bearing]\nsource = \"table\"\nx       = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]\nclosing = [0.0, 900, 1700, 2400, 2900, 3100, 3000, 2800, 2600]\nopening = [200, 1100, 1950, 2650, 3150, 3350, 3250, 3050, 2850]\n";
    std::fs::write(d.0.join("mm.toml"), file).unwrap();
    for args in [&["check", "mm.toml"][..], &["run", "mm.toml", "--out", "out"][..]] {
        let o = study(&d.0, args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(
            err.contains("warning: mm.toml:6:1: `clutch.spring.bearing.x`: bearing position x = 4 m is larger than a clutch or vehicle would have")
                && err.contains("this key takes metres"),
            "{args:?}: {err}"
        );
    }
}
