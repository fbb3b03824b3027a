//! Every model parameter by path: the name and unit shown on charts, tables and `study show`,
//! the unit the study file takes, and the magnitudes that are more likely a unit mistake than a
//! clutch. One table: the writers, the unit-mistake warnings and `study show` all read it, and a
//! test checks it has a row for every parameter the model has.
//!
//! Metrics carry their own name and unit in [`clutch::Metrics::TABLE`]; [`metric_label`] shows them
//! the same way.

/// One parameter: path, name, units and plausible magnitudes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// Parameter path from the file's root (`clutch.spring.wear.wear`).
    pub path: &'static str,
    /// Name shown on charts and tables.
    pub name: &'static str,
    /// Unit the study file takes (SI, or rpm for the manoeuvre's speeds); "–" for none.
    pub unit: &'static str,
    /// Unit values are shown in.
    pub shown: &'static str,
    /// Shown value = file value × `scale`.
    pub scale: f64,
    /// Magnitudes outside [lo, hi] (in the file's unit) are typical of a unit mistake: `check`
    /// and `run` warn. Infinite ends mean no bound.
    pub plausible: (f64, f64),
}

impl Param {
    /// Axis and column title: "facing wear [mm]" ("[–]" when dimensionless).
    pub fn label(&self) -> String {
        format!("{} [{}]", self.name, self.shown)
    }

    /// A value from the file in the shown unit.
    pub fn show(&self, v: f64) -> f64 {
        v * self.scale
    }

    /// Why the value of largest magnitude among `vals` that looks like a unit mistake does (a
    /// unit mistake inflates the largest values most), or `None`.
    pub fn worst(&self, vals: &[f64]) -> Option<String> {
        let mut by_size = vals.to_vec();
        by_size.sort_by(|a, b| b.abs().total_cmp(&a.abs()));
        by_size.iter().find_map(|&v| self.implausible(v))
    }

    /// Why `v` looks like a unit mistake, or `None`.
    pub fn implausible(&self, v: f64) -> Option<String> {
        let (lo, hi) = self.plausible;
        if !v.is_finite() || (v.abs() >= lo && v.abs() <= hi) || v == 0.0 {
            return None;
        }
        let side = if v.abs() > hi { "larger" } else { "smaller" };
        let bound = if v.abs() > hi { hi } else { lo };
        Some(
            format!(
                "{} = {} {} is {side} than a clutch or vehicle would have ({} {}): this key takes {}{}",
                self.name,
                clutch::sig(v),
                self.unit,
                clutch::sig(bound),
                self.unit,
                unit_name(self.unit),
                if self.unit == "m" { " (1 mm = 0.001)" } else { "" },
            ) + if self.path == "clutch.spring.bearing.x" {
                "; the CSV form of the table takes millimetres in a column `x_mm`"
            } else {
                ""
            },
        )
    }
}

fn unit_name(unit: &str) -> &str {
    match unit {
        "m" => "metres",
        "Pa" => "pascals",
        "s" => "seconds",
        "N" => "newtons",
        other => other,
    }
}

const NONE: (f64, f64) = (0.0, f64::INFINITY);
/// A stroke, thickness or travel: up to 50 mm.
const STROKE: (f64, f64) = (0.0, 0.05);
/// A radius: up to 1 m.
const RADIUS: (f64, f64) = (0.0, 1.0);
/// A diameter: up to 2 m.
const DIAMETER: (f64, f64) = (0.0, 2.0);
/// A time constant of the actuator, engine or controller: up to 10 s.
const TAU: (f64, f64) = (0.0, 10.0);

const fn p(path: &'static str, name: &'static str, unit: &'static str) -> Param {
    Param { path, name, unit, shown: unit, scale: 1.0, plausible: NONE }
}

const fn mm(path: &'static str, name: &'static str, plausible: (f64, f64)) -> Param {
    Param { path, name, unit: "m", shown: "mm", scale: 1e3, plausible }
}

const fn ms(path: &'static str, name: &'static str) -> Param {
    Param { path, name, unit: "s", shown: "ms", scale: 1e3, plausible: TAU }
}

const D: &str = "–";

/// Every numeric model parameter, in the order of `studies/README.md`.
pub const PARAMS: &[Param] = &[
    p("clutch.mu", "friction coefficient µ", D),
    p("clutch.mu_s", "static friction coefficient µs", D),
    p("clutch.rho_b", "lever ratio ρB", D),
    p("clutch.fn0", "pre-charge Fn0", "N"),
    mm("clutch.pad.r1", "inner pad radius R1", RADIUS),
    mm("clutch.pad.r2", "outer pad radius R2", RADIUS),
    mm("clutch.pad.r0", "first-contact radius R0", RADIUS),
    p("clutch.pad.f_full", "full-contact load F̂", "N"),
    p("clutch.pad.faces", "friction faces", D),
    Param {
        path: "clutch.spring.diaphragm.youngs_modulus",
        name: "Young's modulus E",
        unit: "Pa",
        shown: "GPa",
        scale: 1e-9,
        plausible: (1e9, 1e13),
    },
    p("clutch.spring.diaphragm.poisson", "Poisson's ratio ν", D),
    mm("clutch.spring.diaphragm.thickness", "diaphragm thickness t", STROKE),
    mm("clutch.spring.diaphragm.cone_height", "cone height h0", STROKE),
    mm("clutch.spring.diaphragm.outer_diameter", "diaphragm outer diameter De", DIAMETER),
    mm("clutch.spring.diaphragm.inner_diameter", "diaphragm inner diameter Di", DIAMETER),
    p("clutch.spring.diaphragm.finger_ratio", "finger lever ratio ρf", D),
    p("clutch.spring.diaphragm.band", "diaphragm hysteresis band", D),
    mm("clutch.spring.bearing.x", "bearing position x", STROKE),
    p("clutch.spring.bearing.closing", "closing-branch load", "N"),
    p("clutch.spring.bearing.opening", "opening-branch load", "N"),
    p("clutch.spring.hysteresis.width", "hysteresis width", D),
    mm("clutch.spring.hysteresis.transition", "hysteresis transition xh", STROKE),
    mm("clutch.spring.wear.wear", "facing wear w", STROKE),
    p("clutch.spring.wear.installed_fraction", "installed deflection s_inst/h0", D),
    p("clutch.spring.wear.bearing_shift_ratio", "bearing shift per wear", "m/m"),
    p("driveline.je", "engine inertia Je", "kg m²"),
    p("driveline.jc", "clutch disk inertia Jc", "kg m²"),
    p("driveline.jeq", "mainshaft inertia Jeq", "kg m²"),
    p("driveline.jw", "wheel and vehicle inertia Jw", "kg m²"),
    p("driveline.kds", "damper stiffness kds", "N m/rad"),
    p("driveline.kmw", "driveshaft stiffness kmw", "N m/rad"),
    p("driveline.ig", "gear ratio ig", D),
    p("driveline.id", "differential ratio id", D),
    p("driveline.beta_mw", "driveshaft damping βmw", "N m s/rad"),
    p("driveline.beta_e", "engine friction βe", "N m s/rad"),
    p("driveline.tl", "road load TL", "N m"),
    Param { plausible: (0.05, 1.0), ..p("driveline.wheel_radius", "wheel radius", "m") },
    p("driveline.load_speed", "road-load build-up speed ωε", "rad/s"),
    p("controller.clutch_kp", "clutch-speed P gain", "N m s/rad"),
    p("controller.clutch_ki", "clutch-speed I gain", "N m/rad"),
    p("controller.engine_kp", "engine-speed P gain", "N m s/rad"),
    p("controller.engine_ki", "engine-speed I gain", "N m/rad"),
    ms("controller.antiwindup_time", "anti-windup time Tt"),
    ms("controller.actuator_tau", "actuator time constant τa"),
    mm("controller.x_min", "actuator lower limit x_min", STROKE),
    mm("controller.x_max", "actuator upper limit x_max", STROKE),
    ms("controller.engine_tau", "engine torque lag τe"),
    p("controller.te_min", "lowest engine torque", "N m"),
    p("controller.te_max", "highest engine torque", "N m"),
    ms("controller.period", "sample period Ts"),
    ms("controller.measurement_delay", "measurement delay τm"),
    ms("controller.actuation_delay", "actuation delay τu"),
    p("controller.speed_quantum_rpm", "speed-sensor resolution q", "rpm"),
    p("controller.start_torque", "ramp start torque T0", "N m"),
    p("controller.torque_rate", "clutch-torque ramp rate ρ", "N m/s"),
    p("controller.hold_torque", "ramp hold torque Th", "N m"),
    p("manoeuvre.engine_start_rpm", "engine start speed", "rpm"),
    p("manoeuvre.clutch_start_rpm", "clutch start speed", "rpm"),
    p("manoeuvre.final_rpm", "final speed ωf", "rpm"),
    p("manoeuvre.duration", "reference duration T", "s"),
    p("manoeuvre.lock_margin_rpm", "lock margin δ", "rpm"),
    p("manoeuvre.horizon", "lock-up horizon", "s"),
    p("manoeuvre.settle", "settling window", "s"),
    p("manoeuvre.stall_rpm", "stall speed", "rpm"),
    mm("manoeuvre.x_start", "initial bearing position", STROKE),
    p("manoeuvre.max_switches", "mode switches allowed", D),
    p("manoeuvre.open_loop.te", "open-loop engine torque", "N m"),
    mm("manoeuvre.open_loop.x", "open-loop bearing position", STROKE),
    p("solver.rtol", "relative tolerance", D),
    p("solver.atol", "absolute tolerance", D),
    p("solver.max_steps", "step limit", D),
    p("solver.event_tol", "event tolerance", "s"),
];

/// The parameter at `path`.
pub fn param(path: &str) -> Option<&'static Param> {
    PARAMS.iter().find(|p| p.path == path)
}

/// Axis title of a parameter path: its [`Param::label`], or the path itself for a path the
/// table does not know.
pub fn param_label(path: &str) -> String {
    param(path).map_or_else(|| path.to_string(), Param::label)
}

/// A value at `path` in its shown unit (unchanged for a path the table does not know).
pub fn shown(path: &str, v: f64) -> f64 {
    param(path).map_or(v, |p| p.show(v))
}

/// Axis title of a metric: "engine dip [rpm]" ("y [–]" without a unit).
pub fn metric_label(info: &clutch::MetricInfo) -> String {
    format!("{} [{}]", info.label, if info.unit.is_empty() { "–" } else { info.unit })
}

/// Where a resolved parameter's value comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Written in the study file.
    File,
    /// Read from the Belleville table's CSV file.
    Csv(String),
    /// Not in the file: the preset's value (or a default derived from other keys).
    Preset,
}

/// One resolved parameter of a study's nominal model.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// Parameter path.
    pub path: String,
    /// The value as the model uses it (a number, a list, a name).
    pub value: toml::Value,
    /// Where it comes from.
    pub origin: Origin,
}

/// Appends the leaves of `v` under `path` to `out`, each with its origin.
pub fn flatten(path: &str, v: toml::Value, out: &mut Vec<Resolved>, origin: &dyn Fn(&str) -> Origin) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{path}.{k}"), v, out, origin);
            }
        }
        value => out.push(Resolved { origin: origin(path), path: path.to_string(), value }),
    }
}

/// The `[characteristic]` sweep's end `x_max`, which is not a model parameter but a length like
/// the stroke.
pub fn sweep_end() -> Param {
    mm("characteristic.x_max", "sweep end x_max", STROKE)
}

/// The numbers of a value: itself, or the numbers of a list (empty for names and switches).
pub fn numbers(v: &toml::Value) -> Vec<f64> {
    match v {
        toml::Value::Float(x) => vec![*x],
        toml::Value::Integer(i) => vec![*i as f64],
        toml::Value::Array(a) => {
            a.iter().filter_map(|x| x.as_float().or(x.as_integer().map(|i| i as f64))).collect()
        }
        _ => Vec::new(),
    }
}

/// The unit-mistake warnings of the model parameters written in a study file, from its text
/// alone: `study` prints them even when the file breaks a rule (a unit mistake often does, and
/// the warning then says why).
pub fn written(source: &super::source::Source) -> Vec<super::source::FileError> {
    let Ok(table) = source.table() else { return Vec::new() };
    let mut leaves = Vec::new();
    for (section, v) in table {
        if super::source::MODEL_SECTIONS.contains(&section.as_str()) {
            flatten(&section, v, &mut leaves, &|_| Origin::File);
        }
    }
    leaves
        .iter()
        .filter_map(|r| {
            let why = param(&r.path)?.worst(&numbers(&r.value))?;
            Some(source.error(&r.path, why))
        })
        .collect()
}
