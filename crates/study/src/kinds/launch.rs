//! The `launch` study kind: one closed-loop start-up with the nominal plant and with each listed
//! perturbation, as the paper's §IV.B and Fig. 11: `metrics.json`, `trajectory.csv` (nominal),
//! charts of speeds, torques, bearing position and vehicle jerk against time, and `index.html`;
//! each case's status and key metrics printed at the end.

use clutch::{Launch, Outcome, Sample};

use crate::exec::OutDir;
use crate::spec::Study;
use crate::write::launch::{Case, summary_lines, trajectory_file, write};
use crate::{Error, Result};

/// Runs a launch and records its trajectory (a panic in the model is a `failed` outcome with the
/// trajectory recorded up to it).
pub fn simulate(l: &Launch, dt: f64) -> (Outcome, Vec<Sample>) {
    let mut traj = Vec::new();
    let o = crate::exec::caught(|| l.simulate(Some(dt), |s| traj.push(*s)));
    (o, traj)
}

/// Runs the study into `out` and prints a line per case.
pub fn run(study: &Study, out: &OutDir) -> Result<()> {
    let dt = study.launch.output_dt;
    let mut cases = Vec::new();
    let (o, t) = simulate(&study.model.nominal, dt);
    cases.push(Case { name: "nominal".into(), set: Vec::new(), outcome: o, trajectory: t });
    for p in &study.launch.perturbation {
        let set: Vec<(String, f64)> = p.set.iter().map(|(k, v)| (k.clone(), *v)).collect();
        let l = study
            .model
            .with_overrides(&set)
            .map_err(|e| Error::Refused(format!("perturbation `{}`: {e}", p.name)))?;
        let (o, t) = simulate(&l, dt);
        cases.push(Case { name: p.name.clone(), set, outcome: o, trajectory: t });
    }
    write(study, "Launch study", &cases, &[], out)?;
    for line in summary_lines(&cases) {
        eprintln!("{line}");
    }
    Ok(())
}

/// One launch of a robustness study beside the nominal launch (`study replay`): the outputs of a
/// launch study of the two, and the replayed launch's own `sample_trajectory.csv`. Returns the
/// replayed launch's outcome.
pub fn replay(
    study: &Study,
    l: &Launch,
    name: &str,
    set: Vec<(String, f64)>,
    out: &OutDir,
) -> Result<Outcome> {
    let dt = study.launch.output_dt;
    let (o, t) = simulate(&study.model.nominal, dt);
    let (o2, t2) = simulate(l, dt);
    let mut cases = vec![
        Case { name: "nominal".into(), set: Vec::new(), outcome: o, trajectory: t },
        Case { name: name.into(), set, outcome: o2, trajectory: t2 },
    ];
    let files = [("sample_trajectory.csv", "the replayed launch's trajectory")];
    write(study, &format!("Replay of {name}"), &cases, &files, out)?;
    trajectory_file(out, files[0].0, &cases[1].trajectory)?;
    Ok(cases.pop().expect("two cases").outcome)
}
