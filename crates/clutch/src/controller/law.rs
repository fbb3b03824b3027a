//! The controller kinds as one enum, [`ControlLaw`]: what a launch runs and the study file's
//! `[controller]` section. Matched in the right-hand side (static dispatch).
//!
//! The section is one flat table: `kind` (`"decoupling"`, the default when left out,
//! `"sampled"` or `"conventional"`) and the kind's keys. A key of another kind is rejected with
//! the kind's key list, so a typo or a key left over from another kind is an error, located at
//! the key.

use std::fmt;

use serde::de::{self, IgnoredAny, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{
    Command, Controller, Conventional, Decoupling, Inputs, Manoeuvre, Nominal, Phase, Sampled, States,
};
use crate::ParamError;
use crate::characteristic::WarmStart;

/// The controller kinds, as the study file's `kind` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    /// [`Decoupling`]: the continuous decoupling controller.
    Decoupling,
    /// [`Sampled`]: the decoupling law as a sampled-data controller.
    Sampled,
    /// [`Conventional`]: the clutch-torque ramp and engine-speed PI baseline.
    Conventional,
}

impl LawKind {
    /// Name in the study file.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Decoupling => "decoupling",
            LawKind::Sampled => "sampled",
            LawKind::Conventional => "conventional",
        }
    }

    /// The kind's keys, in the order the documentation lists them (`kind` left out).
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            LawKind::Decoupling => &DECOUPLING_KEYS,
            LawKind::Sampled => &SAMPLED_KEYS,
            LawKind::Conventional => &CONVENTIONAL_KEYS,
        }
    }
}

const DECOUPLING_KEYS: [&str; 12] = [
    "clutch_kp",
    "clutch_ki",
    "engine_kp",
    "engine_ki",
    "antiwindup_time",
    "actuator_tau",
    "x_min",
    "x_max",
    "engine_tau",
    "te_min",
    "te_max",
    "hysteresis_observer",
];

/// The sampled-data keys beside the law's.
const SAMPLING_KEYS: [&str; 4] = ["period", "measurement_delay", "actuation_delay", "speed_quantum_rpm"];

const SAMPLED_KEYS: [&str; 16] = {
    let mut k = [""; 16];
    let mut i = 0;
    while i < 12 {
        k[i] = DECOUPLING_KEYS[i];
        i += 1;
    }
    while i < 16 {
        k[i] = SAMPLING_KEYS[i - 12];
        i += 1;
    }
    k
};

const CONVENTIONAL_KEYS: [&str; 12] = [
    "start_torque",
    "torque_rate",
    "hold_torque",
    "engine_kp",
    "engine_ki",
    "antiwindup_time",
    "actuator_tau",
    "x_min",
    "x_max",
    "engine_tau",
    "te_min",
    "te_max",
];

/// The launch controller: one of the kinds, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlLaw {
    /// The continuous decoupling controller (the default).
    Decoupling(Decoupling),
    /// The decoupling law as a sampled-data controller.
    Sampled(Sampled),
    /// The conventional baseline.
    Conventional(Conventional),
}

impl Default for ControlLaw {
    fn default() -> Self {
        ControlLaw::Decoupling(Decoupling::default())
    }
}

impl From<Decoupling> for ControlLaw {
    fn from(c: Decoupling) -> Self {
        ControlLaw::Decoupling(c)
    }
}

impl From<Sampled> for ControlLaw {
    fn from(c: Sampled) -> Self {
        ControlLaw::Sampled(c)
    }
}

impl From<Conventional> for ControlLaw {
    fn from(c: Conventional) -> Self {
        ControlLaw::Conventional(c)
    }
}

/// The actuator and engine limits every kind has \[s, m, m, s, N m, N m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// Actuator time constant τa \[s\].
    pub actuator_tau: f64,
    /// Lower actuator limit \[m\].
    pub x_min: f64,
    /// Upper actuator limit \[m\].
    pub x_max: f64,
    /// Engine torque lag τe \[s\].
    pub engine_tau: f64,
    /// Lowest engine torque \[N m\].
    pub te_min: f64,
    /// Highest engine torque \[N m\].
    pub te_max: f64,
}

impl ControlLaw {
    /// The numeric parameter of this kind under its study-file key (`clutch_kp`, `period`, ...),
    /// `None` for a key the kind does not have (and for the switch `hysteresis_observer`). Setting
    /// it is what deserializing the section with that key written gives.
    pub fn number_mut(&mut self, key: &str) -> Option<&mut f64> {
        match self {
            ControlLaw::Decoupling(c) => c.field(key),
            ControlLaw::Sampled(c) => c.field(key),
            ControlLaw::Conventional(c) => c.field(key),
        }
    }

    /// Which kind.
    pub fn kind(&self) -> LawKind {
        match self {
            ControlLaw::Decoupling(_) => LawKind::Decoupling,
            ControlLaw::Sampled(_) => LawKind::Sampled,
            ControlLaw::Conventional(_) => LawKind::Conventional,
        }
    }

    /// The actuator and engine parameters.
    #[inline]
    pub fn actuators(&self) -> Actuators {
        match self {
            ControlLaw::Decoupling(c) | ControlLaw::Sampled(Sampled { law: c, .. }) => Actuators {
                actuator_tau: c.actuator_tau,
                x_min: c.x_min,
                x_max: c.x_max,
                engine_tau: c.engine_tau,
                te_min: c.te_min,
                te_max: c.te_max,
            },
            ControlLaw::Conventional(c) => Actuators {
                actuator_tau: c.actuator_tau,
                x_min: c.x_min,
                x_max: c.x_max,
                engine_tau: c.engine_tau,
                te_min: c.te_min,
                te_max: c.te_max,
            },
        }
    }

    /// The actuator time constant τa \[s\].
    #[inline]
    pub fn actuator_tau(&self) -> f64 {
        self.actuators().actuator_tau
    }

    /// The engine torque lag τe \[s\].
    #[inline]
    pub fn engine_tau(&self) -> f64 {
        self.actuators().engine_tau
    }

    /// The lower actuator limit \[m\] (clutch closed).
    #[inline]
    pub fn x_min(&self) -> f64 {
        self.actuators().x_min
    }

    /// The upper actuator limit \[m\] (clutch open).
    #[inline]
    pub fn x_max(&self) -> f64 {
        self.actuators().x_max
    }

    /// The kind's rules; the field names the key (`period`, `torque_rate`, ...).
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            ControlLaw::Decoupling(c) => c.validate(),
            ControlLaw::Sampled(c) => c.validate(),
            ControlLaw::Conventional(c) => c.validate(),
        }
    }

    /// The kind's references at t ([`Controller::references`]): the manoeuvre's smoothstep but
    /// for the conventional baseline's set-point.
    #[inline(always)]
    pub fn references(&self, m: &Manoeuvre, t: f64) -> [f64; 4] {
        match self {
            ControlLaw::Conventional(c) => c.references(m, t),
            ControlLaw::Decoupling(_) | ControlLaw::Sampled(_) => m.references(t),
        }
    }

    /// The continuous command at `u` in `phase` (the sampled kind: its law's, as if a task ran at
    /// u.t without delay).
    #[inline]
    pub fn command(&self, u: &Inputs, phase: Phase, nominal: Nominal<'_>, warm: &WarmStart) -> Command {
        match self {
            ControlLaw::Decoupling(c) => c.command(u, phase, nominal, warm),
            ControlLaw::Sampled(c) => c.law.command(u, phase, nominal, warm),
            ControlLaw::Conventional(c) => c.command(u, phase, nominal, warm),
        }
    }

    /// The continuous kinds' bumpless transfer at the first lock-up ([`Controller::lock_up`]);
    /// `None` for the sampled kind, whose task does it at the first reading of the lock-up.
    pub fn lock_up(&self, u: &Inputs, slip: &Command, nominal: Nominal<'_>) -> Option<States> {
        match self {
            ControlLaw::Decoupling(c) => Some(c.lock_up(u, slip, nominal)),
            ControlLaw::Sampled(_) => None,
            ControlLaw::Conventional(c) => Some(c.lock_up(u, slip, nominal)),
        }
    }
}

/// A numeric field of a kind by key, for reading and writing the flat study-file form.
trait Fields {
    fn field(&mut self, key: &str) -> Option<&mut f64>;
}

impl Fields for Decoupling {
    fn field(&mut self, key: &str) -> Option<&mut f64> {
        Some(match key {
            "clutch_kp" => &mut self.clutch_kp,
            "clutch_ki" => &mut self.clutch_ki,
            "engine_kp" => &mut self.engine_kp,
            "engine_ki" => &mut self.engine_ki,
            "antiwindup_time" => &mut self.antiwindup_time,
            "actuator_tau" => &mut self.actuator_tau,
            "x_min" => &mut self.x_min,
            "x_max" => &mut self.x_max,
            "engine_tau" => &mut self.engine_tau,
            "te_min" => &mut self.te_min,
            "te_max" => &mut self.te_max,
            _ => return None,
        })
    }
}

impl Fields for Sampled {
    fn field(&mut self, key: &str) -> Option<&mut f64> {
        Some(match key {
            "period" => &mut self.period,
            "measurement_delay" => &mut self.measurement_delay,
            "actuation_delay" => &mut self.actuation_delay,
            "speed_quantum_rpm" => &mut self.speed_quantum_rpm,
            _ => return self.law.field(key),
        })
    }
}

impl Fields for Conventional {
    fn field(&mut self, key: &str) -> Option<&mut f64> {
        Some(match key {
            "start_torque" => &mut self.start_torque,
            "torque_rate" => &mut self.torque_rate,
            "hold_torque" => &mut self.hold_torque,
            "engine_kp" => &mut self.engine_kp,
            "engine_ki" => &mut self.engine_ki,
            "antiwindup_time" => &mut self.antiwindup_time,
            "actuator_tau" => &mut self.actuator_tau,
            "x_min" => &mut self.x_min,
            "x_max" => &mut self.x_max,
            "engine_tau" => &mut self.engine_tau,
            "te_min" => &mut self.te_min,
            "te_max" => &mut self.te_max,
            _ => return None,
        })
    }
}

/// `a`, `b` and `c` as serde lists expected keys.
fn key_list(keys: &[&str]) -> String {
    let k: Vec<String> =
        std::iter::once("kind").chain(keys.iter().copied()).map(|k| format!("`{k}`")).collect();
    k.join(", ")
}

/// The kinds that have `key`, for the message of a key the file's kind lacks.
fn kinds_with(key: &str) -> Vec<&'static str> {
    [LawKind::Decoupling, LawKind::Sampled, LawKind::Conventional]
        .into_iter()
        .filter(|k| k.keys().contains(&key))
        .map(LawKind::name)
        .collect()
}

/// One value read from the table: a number or the observer switch.
enum Value {
    Number(f64),
    Switch(bool),
}

struct LawVisitor;

impl<'de> Visitor<'de> for LawVisitor {
    type Value = ControlLaw;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a table of controller parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ControlLaw, A::Error> {
        let mut kind = None;
        let mut values: Vec<(String, Value)> = Vec::new();
        let mut unknown: Option<String> = None;
        while let Some(key) = map.next_key::<String>()? {
            if key == "kind" {
                kind = Some(map.next_value::<LawKind>()?);
            } else if key == "hysteresis_observer" {
                values.push((key, Value::Switch(map.next_value()?)));
            } else if kinds_with(&key).is_empty() {
                map.next_value::<IgnoredAny>()?;
                unknown.get_or_insert(key);
            } else {
                let v = map.next_value::<f64>()?;
                values.push((key, Value::Number(v)));
            }
        }
        let kind = kind.unwrap_or(LawKind::Decoupling);
        let expected = key_list(kind.keys());
        if let Some(key) = unknown {
            return Err(de::Error::custom(format!("unknown field `{key}`, expected one of {expected}")));
        }
        if let Some((key, _)) = values.iter().find(|(k, _)| !kind.keys().contains(&k.as_str())) {
            return Err(de::Error::custom(format!(
                "unknown field `{key}` for kind = \"{}\" (a key of kind = {}), expected one of {expected}",
                kind.name(),
                kinds_with(key).iter().map(|k| format!("\"{k}\"")).collect::<Vec<_>>().join(" or ")
            )));
        }
        let mut law = match kind {
            LawKind::Decoupling => ControlLaw::Decoupling(Decoupling::default()),
            LawKind::Sampled => ControlLaw::Sampled(Sampled::default()),
            LawKind::Conventional => ControlLaw::Conventional(Conventional::default()),
        };
        for (key, v) in values {
            let landed = match (v, &mut law) {
                (Value::Switch(b), ControlLaw::Decoupling(Decoupling { hysteresis_observer: o, .. }))
                | (
                    Value::Switch(b),
                    ControlLaw::Sampled(Sampled { law: Decoupling { hysteresis_observer: o, .. }, .. }),
                ) => {
                    *o = b;
                    true
                }
                (Value::Switch(_), ControlLaw::Conventional(_)) => false,
                (Value::Number(v), law) => {
                    let field = match law {
                        ControlLaw::Decoupling(c) => c.field(&key),
                        ControlLaw::Sampled(c) => c.field(&key),
                        ControlLaw::Conventional(c) => c.field(&key),
                    };
                    field.map(|f| *f = v).is_some()
                }
            };
            // The key lists and the fields agree (tested): a listed key always lands.
            if !landed {
                return Err(de::Error::custom(format!("unknown field `{key}`, expected one of {expected}")));
            }
        }
        Ok(law)
    }
}

impl<'de> Deserialize<'de> for ControlLaw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(LawVisitor)
    }
}

impl Serialize for ControlLaw {
    /// The decoupling kind as [`Decoupling`] serialises (no `kind`: the file's form when `kind`
    /// is left out); the others with `kind` first, then their keys in [`LawKind::keys`] order.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (mut copy, observer) = match self {
            ControlLaw::Decoupling(c) => return c.serialize(s),
            ControlLaw::Sampled(c) => (*self, Some(c.law.hysteresis_observer)),
            ControlLaw::Conventional(_) => (*self, None),
        };
        let kind = self.kind();
        let mut map = s.serialize_map(Some(kind.keys().len() + 1))?;
        map.serialize_entry("kind", kind.name())?;
        for key in kind.keys() {
            let number = match &mut copy {
                ControlLaw::Decoupling(c) => c.field(key),
                ControlLaw::Sampled(c) => c.field(key),
                ControlLaw::Conventional(c) => c.field(key),
            };
            match (number, observer) {
                (Some(v), _) => map.serialize_entry(key, v)?,
                (None, Some(b)) => map.serialize_entry(key, &b)?,
                (None, None) => {}
            }
        }
        map.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every listed key is a field of its kind (or the observer switch), and the numeric fields
    /// are the listed ones.
    #[test]
    fn the_key_lists_are_the_fields() {
        let mut d = Decoupling::default();
        let mut s = Sampled::default();
        let mut c = Conventional::default();
        for k in DECOUPLING_KEYS {
            assert!(d.field(k).is_some() || k == "hysteresis_observer", "{k}");
        }
        for k in SAMPLED_KEYS {
            assert!(s.field(k).is_some() || k == "hysteresis_observer", "{k}");
        }
        for k in CONVENTIONAL_KEYS {
            assert!(c.field(k).is_some(), "{k}");
        }
        assert_eq!(&SAMPLED_KEYS[..12], &DECOUPLING_KEYS);
        assert!(d.field("period").is_none() && c.field("clutch_kp").is_none());
    }
}
