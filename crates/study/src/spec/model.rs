//! The model sections of a study file (`[clutch]`, `[driveline]`, `[controller]`, `[manoeuvre]`,
//! `[solver]`) and parameter paths into them: the nominal launch, and any launch with parameters
//! replaced by path (`clutch.pad.r0 = 0.2`), checked by the model's own rules.

use clutch::{Clutch, ClutchParams, ControlLaw, Driveline, Launch, Manoeuvre, ParamError, Solver};
use serde::Deserialize;

pub use super::source::MODEL_SECTIONS;

/// The sections that define a launch, as they deserialize from a (possibly overridden) table.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ModelFile {
    #[serde(default)]
    pub clutch: ClutchParams,
    #[serde(default)]
    pub driveline: Driveline,
    #[serde(default)]
    pub controller: ControlLaw,
    #[serde(default)]
    pub manoeuvre: Manoeuvre,
    #[serde(default)]
    pub solver: Solver,
}

/// Why a set of parameter values cannot make a launch. The messages name the path.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// The path does not start with a model section or names no parameter.
    #[error(
        "`{0}` is not a parameter path: it must start with one of clutch, driveline, controller, manoeuvre, solver and name a parameter"
    )]
    NotAPath(String),
    /// A segment on the way is a value, not a table.
    #[error("`{path}`: `{segment}` is not a table")]
    NotATable {
        /// The path.
        path: String,
        /// The segment that is not a table.
        segment: String,
    },
    /// The overridden sections do not deserialize (unknown key, wrong type).
    #[error("`{key}`: {message}")]
    Schema {
        /// Dotted key.
        key: String,
        /// serde's message.
        message: String,
    },
    /// A value breaks one of the model's rules.
    #[error("`{key}`: {rule} (got {})", super::source::number(*value))]
    Rule {
        /// Dotted key from the file's root.
        key: String,
        /// The rule.
        rule: String,
        /// The value found.
        value: f64,
    },
}

impl OverrideError {
    fn rule(prefix: &str, e: ParamError) -> OverrideError {
        OverrideError::Rule { key: format!("{prefix}{}", e.field), rule: e.rule, value: e.value }
    }
}

/// The model of a study: its model sections as written, and the nominal launch they define.
#[derive(Clone, Debug)]
pub struct Model {
    /// The nominal launch (plant = the controller's nominal model).
    pub nominal: Launch,
    /// The model sections of the file, for parameter overrides by path.
    table: toml::Table,
    /// What they deserialize to: the sections an override leaves alone are taken from here.
    file: ModelFile,
}

impl Model {
    /// The model of `file`'s sections; `table` holds those sections as written. The nominal
    /// clutch comes checked (its errors are located by the caller). Errors: the rule broken.
    pub(super) fn new(table: toml::Table, clutch: Clutch, file: ModelFile) -> Result<Model, ParamError> {
        // The controller's inverse is tabulated once here: every sample's launch clones this nominal.
        clutch.tabulate_inverse();
        let nominal = Launch {
            plant: clutch.clone(),
            driveline: file.driveline,
            nominal: clutch,
            nominal_driveline: file.driveline,
            controller: file.controller,
            manoeuvre: file.manoeuvre,
            solver: file.solver,
        };
        nominal.validate()?;
        Ok(Model { nominal, table, file })
    }

    /// The launch with parameters replaced by path (`clutch.pad.r0`, `driveline.jw`, ...): the
    /// plant takes them; the controller's nominal model stays the study's nominal one.
    pub fn with_overrides(&self, set: &[(String, f64)]) -> Result<Launch, OverrideError> {
        let file = self.overridden_file(set)?;
        let plant = Clutch::new(file.clutch).map_err(|e| OverrideError::rule("clutch.", e))?;
        let l = Launch {
            plant,
            driveline: file.driveline,
            nominal: self.nominal.nominal.clone(),
            nominal_driveline: self.nominal.nominal_driveline,
            controller: file.controller,
            manoeuvre: file.manoeuvre,
            solver: file.solver,
        };
        l.validate().map_err(|e| OverrideError::rule("", e))?;
        Ok(l)
    }

    /// The model with parameters replaced by path in its sections as if the file had written
    /// them: the plant and the controller's nominal model both take them (a calibration or a
    /// design change, which the controller knows; [`Model::with_overrides`] changes the plant
    /// only).
    pub fn rebased(&self, set: &[(String, f64)]) -> Result<Model, OverrideError> {
        let table = self.overridden(set)?;
        let file = sections(table.clone())?;
        let clutch = Clutch::new(file.clutch.clone()).map_err(|e| OverrideError::rule("clutch.", e))?;
        Model::new(table, clutch, file).map_err(|e| OverrideError::rule("", e))
    }

    /// What the sections deserialize to with `set` written into them: only the sections `set`
    /// touches are copied, written and deserialized again (the cost of a sample's launch), the
    /// others are the file's.
    fn overridden_file(&self, set: &[(String, f64)]) -> Result<ModelFile, OverrideError> {
        // The plain numbers straight into their fields (what the round trip below gives them).
        let mut file = self.file.clone();
        if set.iter().all(|(path, v)| number_mut(&mut file, path).map(|f| *f = *v).is_some()) {
            return Ok(file);
        }
        self.round_trip(set)
    }

    /// [`Model::overridden_file`] through TOML: the touched sections written and deserialized.
    fn round_trip(&self, set: &[(String, f64)]) -> Result<ModelFile, OverrideError> {
        let mut touched = toml::Table::new();
        for (path, value) in set {
            let name = path.split('.').next().unwrap_or_default();
            if !touched.contains_key(name) {
                let section = self.table.get(name).cloned();
                touched.insert(name.to_string(), section.unwrap_or_else(|| toml::Table::new().into()));
            }
            set_path(&mut touched, path, *value)?;
        }
        let mut file = self.file.clone();
        for (name, value) in touched {
            use serde::Deserialize as _;
            let done = match name.as_str() {
                "clutch" => ClutchParams::deserialize(value).map(|v| file.clutch = v),
                "driveline" => Driveline::deserialize(value).map(|v| file.driveline = v),
                "controller" => ControlLaw::deserialize(value).map(|v| file.controller = v),
                "manoeuvre" => Manoeuvre::deserialize(value).map(|v| file.manoeuvre = v),
                _ => Solver::deserialize(value).map(|v| file.solver = v),
            };
            if done.is_err() {
                // The whole sections again, tracking the path, for the error naming the key.
                return sections(self.overridden(set)?);
            }
        }
        Ok(file)
    }

    /// The sections with `set` written into them.
    fn overridden(&self, set: &[(String, f64)]) -> Result<toml::Table, OverrideError> {
        let mut table = self.table.clone();
        for (path, value) in set {
            set_path(&mut table, path, *value)?;
        }
        Ok(table)
    }
}

/// The f64 field at a dotted parameter path of the deserialized sections: setting it is what
/// writing the path into its section and deserializing the section again gives, bit for bit (a
/// TOML float read into an f64 is that float), without the cost of the round trip (a sample's
/// launch takes one per sample). `None` sends the path through the round trip: an optional
/// number, a table's entries, an integer, a switch, a key the section (or the controller's kind)
/// does not have — whose errors the round trip names. A test walks every number the sections
/// serialize and checks both ways agree.
fn number_mut<'f>(file: &'f mut ModelFile, path: &str) -> Option<&'f mut f64> {
    let (c, d, m) = (&mut file.clutch, &mut file.driveline, &mut file.manoeuvre);
    let (sp, s) = (&mut c.spring, &mut file.solver);
    Some(match path {
        "clutch.mu" => &mut c.mu,
        "clutch.mu_s" => &mut c.mu_s,
        "clutch.rho_b" => &mut c.rho_b,
        "clutch.fn0" => &mut c.fn0,
        "clutch.pad.r1" => &mut c.pad.r1,
        "clutch.pad.r2" => &mut c.pad.r2,
        "clutch.pad.r0" => &mut c.pad.r0,
        "clutch.pad.f_full" => &mut c.pad.f_full,
        "clutch.pad.faces" => &mut c.pad.faces,
        "clutch.spring.diaphragm.youngs_modulus" => &mut sp.diaphragm.youngs_modulus,
        "clutch.spring.diaphragm.poisson" => &mut sp.diaphragm.poisson,
        "clutch.spring.diaphragm.thickness" => &mut sp.diaphragm.thickness,
        "clutch.spring.diaphragm.cone_height" => &mut sp.diaphragm.cone_height,
        "clutch.spring.diaphragm.outer_diameter" => &mut sp.diaphragm.outer_diameter,
        "clutch.spring.diaphragm.inner_diameter" => &mut sp.diaphragm.inner_diameter,
        "clutch.spring.diaphragm.finger_ratio" => &mut sp.diaphragm.finger_ratio,
        "clutch.spring.diaphragm.band" => &mut sp.diaphragm.band,
        "clutch.spring.hysteresis.width" => &mut sp.hysteresis.width,
        "clutch.spring.hysteresis.transition" => &mut sp.hysteresis.transition,
        "clutch.spring.wear.wear" => &mut sp.wear.wear,
        "clutch.spring.wear.installed_fraction" => &mut sp.wear.installed_fraction,
        "clutch.spring.wear.bearing_shift_ratio" => &mut sp.wear.bearing_shift_ratio,
        "driveline.je" => &mut d.je,
        "driveline.jc" => &mut d.jc,
        "driveline.jeq" => &mut d.jeq,
        "driveline.jw" => &mut d.jw,
        "driveline.kds" => &mut d.kds,
        "driveline.kmw" => &mut d.kmw,
        "driveline.ig" => &mut d.ig,
        "driveline.id" => &mut d.id,
        "driveline.beta_mw" => &mut d.beta_mw,
        "driveline.beta_e" => &mut d.beta_e,
        "driveline.tl" => &mut d.tl,
        "driveline.wheel_radius" => &mut d.wheel_radius,
        "driveline.load_speed" => &mut d.load_speed,
        "manoeuvre.engine_start_rpm" => &mut m.engine_start_rpm,
        "manoeuvre.clutch_start_rpm" => &mut m.clutch_start_rpm,
        "manoeuvre.final_rpm" => &mut m.final_rpm,
        "manoeuvre.duration" => &mut m.duration,
        "manoeuvre.lock_margin_rpm" => &mut m.lock_margin_rpm,
        "manoeuvre.horizon" => &mut m.horizon,
        "manoeuvre.settle" => &mut m.settle,
        "manoeuvre.stall_rpm" => &mut m.stall_rpm,
        "solver.rtol" => &mut s.rtol,
        "solver.atol" => &mut s.atol,
        "solver.event_tol" => &mut s.event_tol,
        _ => file.controller.number_mut(path.strip_prefix("controller.")?)?,
    })
}

/// What model sections deserialize to.
fn sections(table: toml::Table) -> Result<ModelFile, OverrideError> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| OverrideError::Schema {
        key: e.path().to_string(),
        message: e.inner().message().trim().to_string(),
    })
}

/// Sets a float at a dotted path in a TOML table, creating tables on the way. The first segment
/// must be a model section.
pub fn set_path(table: &mut toml::Table, path: &str, value: f64) -> Result<(), OverrideError> {
    let segs: Vec<&str> = path.split('.').collect();
    if !MODEL_SECTIONS.contains(&segs[0]) || segs.len() < 2 || segs.iter().any(|s| s.is_empty()) {
        return Err(OverrideError::NotAPath(path.to_string()));
    }
    let mut t = table;
    for seg in &segs[..segs.len() - 1] {
        let entry = t.entry(seg.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(OverrideError::NotATable { path: path.to_string(), segment: seg.to_string() }),
        };
    }
    t.insert(segs[segs.len() - 1].to_string(), toml::Value::Float(value));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every float of the sections as they serialize, in files of every controller kind, an
    /// open-loop manoeuvre and a measured spring: set straight into its field and through the
    /// TOML round trip, the sections are equal; and every plain f64 field takes the direct way.
    #[test]
    fn direct_numbers_equal_the_round_trip_for_every_float_of_the_sections() {
        let files = [
            "",
            "[controller]\nkind = \"sampled\"\n[manoeuvre]\nx_start = 0.002",
            "[controller]\nkind = \"conventional\"\n[manoeuvre.open_loop]\nte = 50.0\nx = 0.002",
            "[clutch.spring.bearing]\nsource = \"table\"\nx = [0.0, 0.004, 0.008]\nclosing = [0.0, 2500.0, 3500.0]\nopening = [100.0, 2700.0, 3700.0]",
        ];
        let mut direct = 0;
        for text in files {
            let table: toml::Table = text.parse().unwrap();
            let file = sections(table.clone()).unwrap();
            let model = Model::new(table, Clutch::new(file.clutch.clone()).unwrap(), file.clone()).unwrap();
            let mut paths = Vec::new();
            let values = [
                ("clutch", toml::Value::try_from(&file.clutch).unwrap()),
                ("driveline", toml::Value::try_from(file.driveline).unwrap()),
                ("controller", toml::Value::try_from(file.controller).unwrap()),
                ("manoeuvre", toml::Value::try_from(file.manoeuvre).unwrap()),
                ("solver", toml::Value::try_from(file.solver).unwrap()),
            ];
            fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<(String, f64)>) {
                match v {
                    toml::Value::Float(x) => out.push((prefix.to_string(), *x)),
                    toml::Value::Table(t) => {
                        t.iter().for_each(|(k, v)| walk(&format!("{prefix}.{k}"), v, out))
                    }
                    _ => {}
                }
            }
            for (name, v) in &values {
                walk(name, v, &mut paths);
            }
            assert!(paths.len() > 40, "{text}: {paths:?}");
            for (path, x) in paths {
                let set = [(path.clone(), x * 1.37 + 1e-3)];
                let (fast, slow) = (model.overridden_file(&set).unwrap(), model.round_trip(&set).unwrap());
                assert_eq!(fast.clutch, slow.clutch, "{path}");
                assert_eq!(fast.driveline, slow.driveline, "{path}");
                assert_eq!(fast.controller, slow.controller, "{path}");
                assert_eq!(fast.manoeuvre, slow.manoeuvre, "{path}");
                assert_eq!(fast.solver, slow.solver, "{path}");
                let optional = ["manoeuvre.x_start", "manoeuvre.open_loop.te", "manoeuvre.open_loop.x"];
                let mut scratch = model.file.clone();
                assert_eq!(
                    number_mut(&mut scratch, &path).is_some(),
                    !optional.contains(&path.as_str()),
                    "{path}"
                );
                direct += 1;
            }
        }
        assert!(direct > 160);
    }

    #[test]
    fn the_not_a_path_message_lists_the_sections() {
        let e = OverrideError::NotAPath("pad.r0".into()).to_string();
        assert!(e.contains(&MODEL_SECTIONS.join(", ")), "{e}");
    }
}
