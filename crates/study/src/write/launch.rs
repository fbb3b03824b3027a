//! The outputs of one or more simulated launches (`launch` studies and `study replay`):
//! `metrics.json`, `trajectory.csv` of the nominal launch, and the charts of speeds (Fig. 11),
//! torques, bearing position and vehicle jerk against time.

use std::collections::BTreeMap;

use clutch::controller::RPM;
use clutch::launch::LaunchState as S;
use clutch::{Outcome, Sample};
use serde::Serialize;

use super::plot::{LineChart, Palette, Series};
use crate::Result;
use crate::analysis::PerMetric;
use crate::exec::OutDir;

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

/// A case in `metrics.json`.
#[derive(Serialize)]
struct CaseJson<'a> {
    name: &'a str,
    set: BTreeMap<&'a str, f64>,
    status: &'static str,
    reason: &'a str,
    metrics: PerMetric<f64>,
    counters: Counters,
}

#[derive(Serialize)]
struct Counters {
    steps: u64,
    rejected: u64,
    rhs_evals: u64,
    events: u64,
}

impl<'a> CaseJson<'a> {
    fn of(c: &'a Case) -> CaseJson<'a> {
        let o = &c.outcome;
        CaseJson {
            name: &c.name,
            set: c.set.iter().map(|(k, v)| (k.as_str(), *v)).collect(),
            status: o.status.name(),
            reason: &o.reason,
            metrics: PerMetric(o.metrics.values().to_vec()),
            counters: Counters {
                steps: o.counters.steps,
                rejected: o.counters.rejected,
                rhs_evals: o.counters.rhs_evals,
                events: o.counters.events,
            },
        }
    }
}

/// `metrics.json`.
#[derive(Serialize)]
struct MetricsJson<'a> {
    study: &'a str,
    description: &'a str,
    nominal: CaseJson<'a>,
    perturbations: Vec<CaseJson<'a>>,
}

/// The trajectory CSV header.
pub const TRAJECTORY_HEADER: &str = "t_s,engine_speed_rad_s,clutch_speed_rad_s,damper_twist_rad,mainshaft_speed_rad_s,\
driveshaft_twist_rad,wheel_speed_rad_s,x_mm,hysteresis_z,te_nm,clutch_integrator_nm,engine_integrator_nm,\
friction_energy_j,engine_work_j,engine_friction_j,driveshaft_damping_j,road_load_work_j,hysteresis_z_hat,\
tf_nm,te_ref_nm,x_ref_mm,engine_speed_ref_rad_s,clutch_speed_ref_rad_s,mode,accel_m_s2,jerk_m_s3";

/// Writes the trajectory as CSV into `w`, a row at a time (NaN as `NaN`; numbers as
/// `exec::results::cell` writes them).
pub fn write_trajectory(w: &mut impl std::io::Write, traj: &[Sample]) -> std::io::Result<()> {
    use crate::exec::results::cell;
    writeln!(w, "{TRAJECTORY_HEADER}")?;
    for s in traj {
        let mut cells: Vec<String> = vec![cell(s.t)];
        for (i, v) in s.y.iter().enumerate() {
            cells.push(cell(if i == S::X { v * 1e3 } else { *v }));
        }
        for v in [s.tf, s.te_ref, s.x_ref * 1e3, s.we_ref, s.wc_ref] {
            cells.push(cell(v));
        }
        cells.push(s.mode.code().to_string());
        cells.push(cell(s.accel));
        cells.push(cell(s.jerk));
        writeln!(w, "{}", cells.join(","))?;
    }
    Ok(())
}

/// Writes a trajectory file `name` of the output folder, streaming.
pub fn trajectory_file(out: &OutDir, name: &str, traj: &[Sample]) -> Result<()> {
    let path = out.file(name);
    out.write_with(name, |w| write_trajectory(w, traj).map_err(crate::Error::io(path, "cannot write")))
}

/// Writes `metrics.json`, the nominal `trajectory.csv` and the charts of the cases (the first is
/// the nominal launch; `kiss` is the nominal kiss point \[m\], drawn on the position chart).
pub fn write(study: &str, description: &str, kiss: f64, cases: &[Case], out: &OutDir) -> Result<()> {
    let json = MetricsJson {
        study,
        description,
        nominal: CaseJson::of(&cases[0]),
        perturbations: cases[1..].iter().map(CaseJson::of).collect(),
    };
    out.write("metrics.json", serde_json::to_string_pretty(&serde_json::to_value(&json)?)? + "\n")?;
    trajectory_file(out, "trajectory.csv", &cases[0].trajectory)?;
    charts(kiss, cases, out)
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

fn charts(kiss: f64, cases: &[Case], out: &OutDir) -> Result<()> {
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

    let kiss = kiss * 1e3;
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
