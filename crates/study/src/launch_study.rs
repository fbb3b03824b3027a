//! The `launch` study kind: one closed-loop start-up with the nominal plant and with each listed
//! perturbation, as the paper's §IV.B and Fig. 11: `metrics.json`, `trajectory.csv` (nominal)
//! and charts of speeds, torques, bearing position and vehicle jerk against time.

use clutch::controller::RPM;
use clutch::launch::LaunchState as S;
use clutch::{Launch, Metrics, Outcome, Sample};
use serde_json::{Value, json};

use crate::output::OutDir;
use crate::plot::{LineChart, Palette, Series};
use crate::study::Study;

/// One simulated case.
pub struct Case {
    /// Legend text.
    pub name: String,
    /// Overrides applied to the plant.
    pub set: Vec<(String, f64)>,
    /// Result.
    pub outcome: Outcome,
    /// Trajectory on the output grid.
    pub trajectory: Vec<Sample>,
}

/// Runs a launch and records its trajectory.
pub fn simulate(l: &Launch, dt: f64) -> (Outcome, Vec<Sample>) {
    let mut traj = Vec::new();
    let o = l.simulate(Some(dt), |s| traj.push(*s));
    (o, traj)
}

/// JSON of the metrics, NaN as null.
pub fn metrics_json(m: &Metrics) -> Value {
    let mut map = serde_json::Map::new();
    for (k, v) in Metrics::NAMES.iter().zip(m.values()) {
        map.insert(k.to_string(), if v.is_finite() { json!(v) } else { Value::Null });
    }
    Value::Object(map)
}

fn case_json(c: &Case) -> Value {
    let o = &c.outcome;
    json!({
        "name": c.name,
        "set": c.set.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "status": o.status.name(),
        "reason": o.reason,
        "metrics": metrics_json(&o.metrics),
        "counters": {
            "steps": o.counters.steps,
            "rejected": o.counters.rejected,
            "rhs_evals": o.counters.rhs_evals,
            "events": o.counters.events,
        },
    })
}

/// The trajectory CSV header.
pub const TRAJECTORY_HEADER: &str = "t_s,engine_speed_rad_s,clutch_speed_rad_s,damper_twist_rad,mainshaft_speed_rad_s,\
driveshaft_twist_rad,wheel_speed_rad_s,x_mm,hysteresis_z,te_nm,clutch_integrator_nm,engine_integrator_nm,\
friction_energy_j,engine_work_j,engine_friction_j,driveshaft_damping_j,road_load_work_j,hysteresis_z_hat,\
tf_nm,te_ref_nm,x_ref_mm,engine_speed_ref_rad_s,clutch_speed_ref_rad_s,mode,accel_m_s2,jerk_m_s3";

/// The trajectory as CSV.
pub fn trajectory_csv(traj: &[Sample]) -> String {
    let mut out = String::with_capacity(traj.len() * 400);
    out.push_str(TRAJECTORY_HEADER);
    out.push('\n');
    for s in traj {
        let mut cells: Vec<String> = vec![format!("{}", s.t)];
        for (i, v) in s.y.iter().enumerate() {
            cells.push(format!("{}", if i == S::X { v * 1e3 } else { *v }));
        }
        for v in [s.tf, s.te_ref, s.x_ref * 1e3, s.we_ref, s.wc_ref] {
            cells.push(format!("{v}"));
        }
        cells.push(s.mode.code().to_string());
        cells.push(format!("{}", s.accel));
        cells.push(format!("{}", s.jerk));
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Runs the study into `out`.
pub fn run(study: &Study, out: &OutDir) -> anyhow::Result<Vec<Case>> {
    let dt = study.launch.output_dt;
    let mut cases = Vec::new();
    let (o, t) = simulate(&study.nominal, dt);
    cases.push(Case { name: "nominal".into(), set: Vec::new(), outcome: o, trajectory: t });
    for p in &study.launch.perturbation {
        let set: Vec<(String, f64)> = p.set.iter().map(|(k, v)| (k.clone(), *v)).collect();
        let l = study.with_overrides(&set).map_err(|e| anyhow::anyhow!("perturbation `{}`: {e}", p.name))?;
        let (o, t) = simulate(&l, dt);
        cases.push(Case { name: p.name.clone(), set, outcome: o, trajectory: t });
    }
    write(study, &cases, out)?;
    Ok(cases)
}

/// One sample of a robustness study beside the nominal launch (`study replay`).
pub fn replay(
    study: &Study,
    l: &Launch,
    name: &str,
    set: Vec<(String, f64)>,
    out: &OutDir,
) -> anyhow::Result<Vec<Case>> {
    let dt = study.launch.output_dt;
    let (o, t) = simulate(&study.nominal, dt);
    let (o2, t2) = simulate(l, dt);
    let cases = vec![
        Case { name: "nominal".into(), set: Vec::new(), outcome: o, trajectory: t },
        Case { name: name.into(), set, outcome: o2, trajectory: t2 },
    ];
    write(study, &cases, out)?;
    // The replayed sample's own trajectory, beside the nominal one.
    out.write("sample_trajectory.csv", trajectory_csv(&cases[1].trajectory))?;
    Ok(cases)
}

fn write(study: &Study, cases: &[Case], out: &OutDir) -> anyhow::Result<()> {
    let json = json!({
        "study": study.name,
        "description": study.description,
        "nominal": case_json(&cases[0]),
        "perturbations": cases[1..].iter().map(case_json).collect::<Vec<_>>(),
    });
    out.write("metrics.json", serde_json::to_string_pretty(&json)? + "\n")?;
    out.write("trajectory.csv", trajectory_csv(&cases[0].trajectory))?;
    charts(study, cases, out)
}

fn color(i: usize) -> plotters::style::RGBColor {
    [
        Palette::BLACK,
        Palette::BLUE,
        Palette::ORANGE,
        Palette::GREEN,
        Palette::PURPLE,
        Palette::BROWN,
        Palette::PINK,
        Palette::OLIVE,
    ][i % 8]
}

fn series(traj: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    traj.iter().map(|s| (s.t, f(s))).collect()
}

fn charts(study: &Study, cases: &[Case], out: &OutDir) -> anyhow::Result<()> {
    // Fig. 11: engine (solid) and clutch (dashed) speeds, every case.
    let mut fig =
        LineChart::new("Fig. 11 — engine (solid) and clutch (dashed) speeds", "time t [s]", "speed [rpm]");
    fig.legend = plotters::chart::SeriesLabelPosition::LowerRight;
    for (i, c) in cases.iter().enumerate() {
        fig = fig.with(Series::new(c.name.clone(), color(i), series(&c.trajectory, |s| s.y[S::WE] / RPM)));
        fig = fig.with(Series::dashed("", color(i), series(&c.trajectory, |s| s.y[S::WC] / RPM)));
    }
    out.write("fig11_speeds.svg", fig.render()?)?;

    let nominal = &cases[0].trajectory;
    let torques = LineChart::new("Nominal launch — torques", "time t [s]", "torque [N m]")
        .with(Series::new("engine torque Te", Palette::RED, series(nominal, |s| s.y[S::TE])))
        .with(Series::dashed("engine torque reference", Palette::GREY, series(nominal, |s| s.te_ref)))
        .with(Series::new("clutch torque Tf", Palette::BLUE, series(nominal, |s| s.tf)));
    out.write("torques.svg", torques.render()?)?;

    let kiss = study.nominal.nominal.kiss_point() * 1e3;
    let x = LineChart::new("Nominal launch — throwout-bearing position", "time t [s]", "position x [mm]")
        .with(Series::new("position x", Palette::BLUE, series(nominal, |s| s.y[S::X] * 1e3)))
        .with(Series::dashed("reference x_ref", Palette::GREY, series(nominal, |s| s.x_ref * 1e3)))
        .with(Series::dashed(
            "nominal kiss point",
            Palette::RED,
            vec![(0.0, kiss), (nominal.last().map_or(1.0, |s| s.t), kiss)],
        ));
    out.write("position.svg", x.render()?)?;

    let mut jerk = LineChart::new("Vehicle jerk, nominal and perturbed clutch", "time t [s]", "jerk [m/s³]");
    for (i, c) in cases.iter().enumerate() {
        jerk = jerk.with(Series::new(c.name.clone(), color(i), series(&c.trajectory, |s| s.jerk)));
    }
    out.write("jerk.svg", jerk.render()?)?;
    Ok(())
}
