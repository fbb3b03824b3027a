//! The driveline (paper §II, eqs. (1)–(4); Table I).
//!
//! Full model (1)–(2), states ωe, ωc, θcm = θc − θm, ωm, Δθmw, ωw:
//!
//! ```text
//!   Je ω̇e  = Te − βe ωe − Tf               Jc ω̇c = Tf − Tds,   Tds = kds θcm
//!   Jeq ω̇m = Tds − T̃m                      Jw ω̇w = ig id T̃m − TL(ωw)
//!   θ̇cm = ωc − ωm,   Δθ̇mw = ωm/(ig id) − ωw,   T̃m = (kmw Δθmw + βmw (ωm/(ig id) − ωw)) / (ig id)
//! ```
//!
//! Reduced model (3)–(4), rigid shafts: `Je ω̇e = Te − βe ωe − Tf`, `Jv ω̇c = Tf − TL/(ig id)` with
//! `Jv = Jc + Jeq + Jw/(ig id)²`. While locked (ωe = ωc) the two inertias on either side of the
//! clutch move together: full `(Je + Jc) ω̇ = Te − βe ω − Tds`, reduced `(Je + Jv) ω̇ = Te − βe ω − TL/(ig id)`,
//! and the clutch carries the holding torque
//! `(Jc (Te − βe ω) + Je Tds)/(Je + Jc)` (full) or `(Jv (Te − βe ω) + Je TL/(ig id))/(Je + Jv)` (reduced).
//!
//! The road load TL opposes motion. A constant TL at standstill would drive a car with an open
//! clutch backwards, so it is regularised over a small wheel speed:
//! `TL(ωw) = TL · clamp(ωw / ωε, −1, 1)` (ωε documented on [`Driveline::load_speed`]).

use serde::{Deserialize, Serialize};

use crate::ParamError;

/// Which driveline model the plant uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrivelineModel {
    /// (1)–(2): damper spring and driveshaft compliance.
    #[default]
    Full,
    /// (3)–(4): rigid shafts.
    Reduced,
}

/// Driveline parameters (Table I unless stated).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Driveline {
    /// Model used by the plant. Default full.
    pub model: DrivelineModel,
    /// Engine inertia Je \[kg m²\]. Default 0.2.
    pub je: f64,
    /// Clutch disk inertia Jc \[kg m²\]. Default 0.1.
    pub jc: f64,
    /// Equivalent mainshaft inertia Jeq \[kg m²\]. Default 0.670.
    pub jeq: f64,
    /// Wheel and vehicle inertia Jw \[kg m²\]. Default 133.
    pub jw: f64,
    /// Damper spring stiffness kds \[N m/rad\]. Default 60.
    pub kds: f64,
    /// Driveshaft stiffness kmw \[N m/rad\]. Default 6200.
    pub kmw: f64,
    /// Gear ratio ig \[-\]. Default 3.08 (first gear).
    pub ig: f64,
    /// Differential ratio id \[-\]. Default 3.94.
    pub id: f64,
    /// Driveshaft damping βmw \[N m s/rad\]. Default 295.
    pub beta_mw: f64,
    /// Engine friction βe \[N m s/rad\]. Default 0.03.
    pub beta_e: f64,
    /// Road load at the wheels TL \[N m\]. Default 40.
    pub tl: f64,
    /// Wheel radius rw \[m\]: vehicle speed, acceleration and jerk. Not in the paper; default 0.3.
    pub wheel_radius: f64,
    /// Wheel speed ωε \[rad/s\] over which the road load builds up from standstill. Default 0.05
    /// (1.5 cm/s of vehicle speed): small beside every speed of a launch, and with Jw it gives a
    /// time constant Jw ωε / TL ≈ 0.17 s, which the integrator takes without stiffness.
    pub load_speed: f64,
}

impl Default for Driveline {
    fn default() -> Self {
        Driveline {
            model: DrivelineModel::Full,
            je: 0.2,
            jc: 0.1,
            jeq: 0.670,
            jw: 133.0,
            kds: 60.0,
            kmw: 6200.0,
            ig: 3.08,
            id: 3.94,
            beta_mw: 295.0,
            beta_e: 0.03,
            tl: 40.0,
            wheel_radius: 0.3,
            load_speed: 0.05,
        }
    }
}

impl Driveline {
    /// Checks every parameter: inertias, stiffnesses, ratios, radius positive; damping and load ≥ 0.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (f, v) in [
            ("je", self.je),
            ("jc", self.jc),
            ("jeq", self.jeq),
            ("jw", self.jw),
            ("kds", self.kds),
            ("kmw", self.kmw),
            ("ig", self.ig),
            ("id", self.id),
            ("wheel_radius", self.wheel_radius),
            ("load_speed", self.load_speed),
        ] {
            ParamError::positive(f, v)?;
        }
        for (f, v) in [("beta_mw", self.beta_mw), ("beta_e", self.beta_e), ("tl", self.tl)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ParamError::new(f, v, "must be finite and >= 0"));
            }
        }
        Ok(())
    }

    /// Overall ratio ig · id \[-\].
    pub fn ratio(&self) -> f64 {
        self.ig * self.id
    }

    /// Reduced-model inertia (4) `Jv = Jc + Jeq + Jw/(ig id)²` \[kg m²\].
    pub fn jv(&self) -> f64 {
        self.jc + self.jeq + self.jw / self.ratio().powi(2)
    }

    /// Road load TL(ωw) \[N m\] at wheel speed ωw \[rad/s\].
    pub fn road_load(&self, ww: f64) -> f64 {
        self.tl * (ww / self.load_speed).clamp(-1.0, 1.0)
    }

    /// d TL / d ωw \[N m s/rad\].
    pub fn road_load_slope(&self, ww: f64) -> f64 {
        if ww.abs() < self.load_speed { self.tl / self.load_speed } else { 0.0 }
    }
}
