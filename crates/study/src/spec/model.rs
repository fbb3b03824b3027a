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

    #[test]
    fn the_not_a_path_message_lists_the_sections() {
        let e = OverrideError::NotAPath("pad.r0".into()).to_string();
        assert!(e.contains(&MODEL_SECTIONS.join(", ")), "{e}");
    }
}
