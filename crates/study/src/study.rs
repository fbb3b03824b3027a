//! The study file: its top-level keys and their checks. Field by field documentation with units
//! and defaults: `studies/README.md`.

use std::path::Path;

use clutch::{Clutch, ClutchParams};
use serde::Deserialize;

use crate::config::{FileError, Source, inline_csv_table};

/// What a study computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The static characteristic: Figs. 5–10 and `characteristic.csv`.
    Characteristic,
}

/// The named base parameter sets. Every parameter can be overridden on top.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Table I of the paper and the defaults of MODEL.md.
    #[default]
    Paper,
}

/// Settings of a `characteristic` study.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CharacteristicSettings {
    /// Rows of `characteristic.csv`, evenly spaced in x from 0 to `x_max`. Default 401.
    pub points: usize,
    /// Last bearing position \[m\]. Default: 1.25 × the kiss point, which shows the whole
    /// engagement range and the cut-off.
    pub x_max: Option<f64>,
    /// Fig. 10: first-contact radii given as (R2 − R0)/(R2 − R1). Default the paper's 0.10, 0.25, 0.40.
    pub r0_fractions: Vec<f64>,
}

impl Default for CharacteristicSettings {
    fn default() -> Self {
        CharacteristicSettings {
            points: 401,
            x_max: None,
            r0_fractions: vec![0.10, 0.25, 0.40],
        }
    }
}

/// The raw file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    name: String,
    #[serde(default)]
    description: String,
    kind: Kind,
    #[serde(default)]
    #[allow(dead_code)]
    preset: Preset,
    #[serde(default)]
    clutch: ClutchParams,
    #[serde(default)]
    characteristic: CharacteristicSettings,
}

/// A checked study.
pub struct Study {
    /// Text of the file, for error messages.
    pub source: Source,
    /// Study name: the default output folder `reports/<name>/`.
    pub name: String,
    /// Free text shown in reports.
    pub description: String,
    /// What it computes.
    pub kind: Kind,
    /// The clutch (checked).
    pub clutch: Clutch,
    /// Settings of a characteristic study.
    pub characteristic: CharacteristicSettings,
}

/// Maximum rows of a characteristic sweep.
pub const MAX_POINTS: usize = 1_000_000;

impl Study {
    /// Reads and checks a study file.
    pub fn load(path: &Path) -> anyhow::Result<Study> {
        let source = Source::read(path)?;
        let mut root = source.table()?;
        if let Some(toml::Value::Table(clutch)) = root.get_mut("clutch")
            && let Some(toml::Value::Table(spring)) = clutch.get_mut("spring")
            && let Some(toml::Value::Table(bearing)) = spring.get_mut("bearing")
        {
            inline_csv_table(&source, "clutch.spring.bearing", bearing)?;
        }
        let file: StudyFile = source.deserialize("", toml::Value::Table(root))?;
        if file.name.is_empty()
            || !file
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(source
                .error(
                    "name",
                    "must be non-empty and use only letters, digits, '-' and '_'",
                )
                .into());
        }
        let clutch = clutch_from(&source, "clutch", file.clutch)?;
        let c = &file.characteristic;
        if !(2..=MAX_POINTS).contains(&c.points) {
            return Err(source
                .error("characteristic.points", format!("must lie in [2, {MAX_POINTS}]"))
                .into());
        }
        if let Some(x) = c.x_max
            && !(x > 0.0 && x.is_finite())
        {
            return Err(source
                .error("characteristic.x_max", "must be finite and > 0 (metres)")
                .into());
        }
        for (i, f) in c.r0_fractions.iter().enumerate() {
            if !(*f > 0.0 && *f < 1.0) {
                return Err(source
                    .error(
                        &format!("characteristic.r0_fractions.{i}"),
                        "must lie in (0, 1): R0 strictly between R1 and R2",
                    )
                    .into());
            }
        }
        Ok(Study {
            name: file.name,
            description: file.description,
            kind: file.kind,
            clutch,
            characteristic: file.characteristic,
            source,
        })
    }
}

/// Checks clutch parameters, reporting a broken rule at its key under `prefix`.
pub fn clutch_from(source: &Source, prefix: &str, params: ClutchParams) -> Result<Clutch, FileError> {
    Clutch::new(params).map_err(|e| {
        source.error(
            &format!("{prefix}.{}", e.field),
            format!("{} (got {})", e.rule, e.value),
        )
    })
}
