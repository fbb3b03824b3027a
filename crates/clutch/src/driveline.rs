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

/// The driveline's states of (1), or their rates: speeds ωe, ωc, ωm, ωw \[rad/s\] and twists
/// θcm, Δθmw \[rad\] (rates: rad/s² and rad/s). The reduced model (3) keeps ωm = ωc,
/// ωw = ωc/(ig id) and zero twists.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shafts {
    /// Engine speed ωe \[rad/s\].
    pub we: f64,
    /// Clutch disk speed ωc \[rad/s\].
    pub wc: f64,
    /// Damper twist θcm = θc − θm \[rad\].
    pub th_cm: f64,
    /// Mainshaft speed ωm \[rad/s\].
    pub wm: f64,
    /// Driveshaft twist Δθmw \[rad\].
    pub th_mw: f64,
    /// Wheel speed ωw \[rad/s\].
    pub ww: f64,
}

/// The right-hand side of the driveline at one state ([`Driveline::derivatives`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// The states' rates \[rad/s², rad/s\].
    pub d: Shafts,
    /// Driveshaft damping loss βmw (ωm/(ig id) − ωw)² \[W\] (0 in the reduced model).
    pub damping_power: f64,
    /// Road load TL(ωw) \[N m\].
    pub road_load: f64,
}

/// What drives the clutch side in the reduced model's jerk ([`Driveline::accel_jerk`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClutchSide {
    /// Slipping: the rate dTf/dt of the transmitted torque, signed as Tf \[N m/s\].
    Slipping {
        /// dTf/dt \[N m/s\].
        dtf: f64,
    },
    /// Locked: the rates of the engine torque \[N m/s\] and speed \[rad/s²\].
    Locked {
        /// dTe/dt \[N m/s\].
        dte: f64,
        /// ω̇e \[rad/s²\].
        dwe: f64,
    },
}

impl Driveline {
    /// The driveline's rates at state `s` with engine torque `te` and clutch torque `tf` \[N m\]
    /// (`tf` is not read while `locked`).
    ///
    /// Full model (1)–(2), with Tds = kds θcm and T̃m = (kmw Δθmw + βmw (ωm/(ig id) − ωw))/(ig id):
    /// slipping `Je ω̇e = Te − βe ωe − Tf`, `Jc ω̇c = Tf − Tds`; locked
    /// `(Je + Jc) ω̇ = Te − βe ω − Tds`; `Jeq ω̇m = Tds − T̃m`, `Jw ω̇w = ig id T̃m − TL(ωw)`,
    /// `θ̇cm = ωc − ωm`, `Δθ̇mw = ωm/(ig id) − ωw`.
    ///
    /// Reduced model (3)–(4): slipping `Je ω̇e = Te − βe ωe − Tf`, `Jv ω̇c = Tf − TL/(ig id)`;
    /// locked `(Je + Jv) ω̇ = Te − βe ω − TL/(ig id)`; ω̇m = ω̇c, ω̇w = ω̇c/(ig id), no twist.
    #[inline]
    pub fn derivatives(&self, s: &Shafts, te: f64, tf: f64, locked: bool) -> Rates {
        let (g, ww) = (self.ratio(), s.ww);
        let tl = self.road_load(ww);
        match self.model {
            DrivelineModel::Full => {
                let tds = self.kds * s.th_cm;
                let v = s.wm / g - ww;
                let tm = (self.kmw * s.th_mw + self.beta_mw * v) / g;
                let (dwe, dwc) = if locked {
                    let a = (te - self.beta_e * s.we - tds) / (self.je + self.jc);
                    (a, a)
                } else {
                    ((te - self.beta_e * s.we - tf) / self.je, (tf - tds) / self.jc)
                };
                let d = Shafts {
                    we: dwe,
                    wc: dwc,
                    th_cm: s.wc - s.wm,
                    wm: (tds - tm) / self.jeq,
                    th_mw: v,
                    ww: (g * tm - tl) / self.jw,
                };
                Rates { d, damping_power: self.beta_mw * v * v, road_load: tl }
            }
            DrivelineModel::Reduced => {
                let (dwe, dwc) = if locked {
                    let a = (te - self.beta_e * s.we - tl / g) / (self.je + self.jv());
                    (a, a)
                } else {
                    ((te - self.beta_e * s.we - tf) / self.je, (tf - tl / g) / self.jv())
                };
                let d = Shafts { we: dwe, wc: dwc, th_cm: 0.0, wm: dwc, th_mw: 0.0, ww: dwc / g };
                Rates { d, damping_power: 0.0, road_load: tl }
            }
        }
    }

    /// Holding torque \[N m\] the clutch carries while locked (ωe = ωc = ω, engine torque `te`):
    /// full model `(Jc (Te − βe ω) + Je Tds)/(Je + Jc)`, Tds = kds θcm; reduced model
    /// `(Jv (Te − βe ω) + Je TL(ωw)/(ig id))/(Je + Jv)`.
    #[inline]
    pub fn holding_torque(&self, te: f64, we: f64, th_cm: f64, ww: f64) -> f64 {
        match self.model {
            DrivelineModel::Full => {
                (self.jc * (te - self.beta_e * we) + self.je * self.kds * th_cm) / (self.je + self.jc)
            }
            DrivelineModel::Reduced => {
                let jv = self.jv();
                (jv * (te - self.beta_e * we) + self.je * self.road_load(ww) / self.ratio()) / (self.je + jv)
            }
        }
    }

    /// Vehicle acceleration a = rw ω̇w \[m/s²\] and jerk da/dt = rw ω̈w \[m/s³\] (docs/model.md §5), from
    /// ωw and ω̇w and, read only by the model that needs them, the shafts' rates
    /// `shafts() = (Δθ̇mw, ω̇m)` (full) or the clutch side's (reduced):
    /// - full: `Jw ω̈w = ig id dT̃m/dt − TL'(ωw) ω̇w`, `dT̃m/dt = (kmw Δθ̇mw + βmw (ω̇m/(ig id) − ω̇w))/(ig id)`;
    /// - reduced, the derivative of (3b): `ω̈w = ω̈c/(ig id)` with slipping
    ///   `Jv ω̈c = dTf/dt − TL'(ωw) ω̇w/(ig id)`, locked
    ///   `(Je + Jv) ω̈c = dTe/dt − βe ω̇e − TL'(ωw) ω̇w/(ig id)`.
    #[inline]
    pub fn accel_jerk(
        &self,
        ww: f64,
        dww: f64,
        shafts: impl FnOnce() -> (f64, f64),
        clutch_side: impl FnOnce() -> ClutchSide,
    ) -> (f64, f64) {
        let g = self.ratio();
        let dtl = self.road_load_slope(ww) * dww;
        let ddww = match self.model {
            DrivelineModel::Full => {
                let (dth_mw, dwm) = shafts();
                let dtm = (self.kmw * dth_mw + self.beta_mw * (dwm / g - dww)) / g;
                (g * dtm - dtl) / self.jw
            }
            DrivelineModel::Reduced => {
                let ddwc = match clutch_side() {
                    ClutchSide::Locked { dte, dwe } => {
                        (dte - self.beta_e * dwe - dtl / g) / (self.je + self.jv())
                    }
                    ClutchSide::Slipping { dtf } => (dtf - dtl / g) / self.jv(),
                };
                ddwc / g
            }
        };
        (self.wheel_radius * dww, self.wheel_radius * ddww)
    }
}
