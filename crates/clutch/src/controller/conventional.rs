//! A conventional launch strategy, the kind production controllers used before model-based
//! control (docs/model.md §4.13): a calibrated clutch-torque ramp through the nominal inverse,
//! open loop in the clutch speed, and an engine-speed PI with the commanded clutch torque as its
//! feed-forward.
//!
//! ```text
//!   Tc(t)     = min(T0 + ρ t, Th)                                  ramp from the start torque, then hold
//!   x_ref     = clamp(T̂f⁻¹(Tc, −1), x_min, x_max)                 nominal inverse, closing branch
//!   ωs(t)     = ωe0 + (ωf − ωe0) · min(t/T, 1)                      engine-speed set-point: a linear ramp
//!   Te_ref    = sat(Tc + βe ωe + kp,e (ωs − ωe) + Ie)              slip phase
//!   Te_ref    = sat(βe ωe + kp,e (ωs − ωe) + Ie)                   post-lock phase, x_ref = x_min
//!   İe        = ki,e (ωs − ωe) + (Te_sat − Te_raw)/Tt              back-calculation anti-windup
//! ```
//!
//! ωe0, ωf and T are the manoeuvre's `engine_start_rpm`, `final_rpm` and `duration`: the same
//! start and launch speed as the decoupling controller's references, joined by a straight line
//! (a rate-limited launch-speed request) instead of the smoothstep. At the first lock-up the
//! clutch closes fully and the engine PI loses its clutch-torque feed-forward, its integrator
//! taking over that value (bumpless transfer). No clutch-speed feedback, no vehicle model, no
//! hysteresis estimate: the map T̂f⁻¹ is the closing branch.

use super::{Command, Controller, Inputs, Manoeuvre, Nominal, Phase, RPM, States};
use crate::ParamError;
use crate::characteristic::WarmStart;

/// The conventional launch strategy: `kind = "conventional"`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conventional {
    /// Clutch torque at t = 0, T0 \[N m\]. Default 5: just above the road load at the clutch,
    /// TL/(ig id) = 3.3 N m, so the car moves from the first contact. Finite, ≥ 0.
    pub start_torque: f64,
    /// Ramp rate ρ of the clutch-torque command \[N m/s\]. Default 163: with the default T0 and Th,
    /// the nominal launch's slip time is the decoupling controller's (docs/model.md §4.13).
    /// Finite, > 0.
    pub torque_rate: f64,
    /// Torque Th the ramp ends at and holds until lock-up \[N m\]. Default 120: te_max less 30 N m
    /// (20 %) of headroom for the engine-speed PI. Finite, ≥ T0.
    pub hold_torque: f64,
    /// Engine-speed PI proportional gain \[N m s/rad\]. Default 8 (the decoupling controller's).
    pub engine_kp: f64,
    /// Engine-speed PI integral gain \[N m/rad\]. Default 60.
    pub engine_ki: f64,
    /// Anti-windup tracking time Tt \[s\]. Default 0.05.
    pub antiwindup_time: f64,
    /// Actuator time constant τa \[s\]. Default 0.03.
    pub actuator_tau: f64,
    /// Actuator lower position limit \[m\]. Default 0.
    pub x_min: f64,
    /// Actuator upper position limit \[m\]. Default 3e-3.
    pub x_max: f64,
    /// Engine torque lag τe \[s\]. Default 0.05.
    pub engine_tau: f64,
    /// Lowest engine torque \[N m\]. Default 0.
    pub te_min: f64,
    /// Highest engine torque \[N m\]. Default 150.
    pub te_max: f64,
}

impl Default for Conventional {
    fn default() -> Self {
        let d = super::Decoupling::default();
        Conventional {
            start_torque: 5.0,
            torque_rate: 163.0,
            hold_torque: 120.0,
            engine_kp: d.engine_kp,
            engine_ki: d.engine_ki,
            antiwindup_time: d.antiwindup_time,
            actuator_tau: d.actuator_tau,
            x_min: d.x_min,
            x_max: d.x_max,
            engine_tau: d.engine_tau,
            te_min: d.te_min,
            te_max: d.te_max,
        }
    }
}

impl Conventional {
    /// Checks the ramp (T0 ≥ 0, ρ > 0, Th ≥ T0, all finite), the engine gains and the actuators
    /// by the decoupling controller's rules.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.start_torque >= 0.0 && self.start_torque.is_finite()) {
            return Err(ParamError::new("start_torque", self.start_torque, "must be finite and >= 0"));
        }
        ParamError::positive("torque_rate", self.torque_rate)?;
        if !(self.hold_torque >= self.start_torque && self.hold_torque.is_finite()) {
            return Err(ParamError::new(
                "hold_torque",
                self.hold_torque,
                &format!("must be finite and >= start_torque = {} N m", crate::sig(self.start_torque)),
            ));
        }
        super::Decoupling {
            engine_kp: self.engine_kp,
            engine_ki: self.engine_ki,
            antiwindup_time: self.antiwindup_time,
            actuator_tau: self.actuator_tau,
            x_min: self.x_min,
            x_max: self.x_max,
            engine_tau: self.engine_tau,
            te_min: self.te_min,
            te_max: self.te_max,
            ..super::Decoupling::default()
        }
        .validate()
    }

    /// The clutch-torque command min(T0 + ρ t, Th) at t \[N m\].
    #[inline]
    pub fn clutch_torque(&self, t: f64) -> f64 {
        (self.start_torque + self.torque_rate * t.max(0.0)).min(self.hold_torque)
    }
}

impl Controller for Conventional {
    /// Slip phase: x_ref through the nominal inverse of the ramp, `Te_ref = Tc + βe ωe + PI`;
    /// post-lock: x_ref = x_min, `Te_ref = βe ωe + PI`; Te_ref saturated, back-calculation
    /// anti-windup.
    #[inline]
    fn command(&self, u: &Inputs, phase: Phase, nominal: Nominal<'_>, warm: &WarmStart) -> Command {
        let ee = u.refs[0] - u.we;
        let pi = nominal.driveline.beta_e * u.we + self.engine_kp * ee + u.states.ie;
        let (x_ref, te_raw) = match phase {
            Phase::Slip => {
                let tc = self.clutch_torque(u.t);
                let x = nominal.clutch.position_for_torque_from(tc, -1.0, warm);
                (x.clamp(self.x_min, self.x_max), tc + pi)
            }
            Phase::PostLock => (self.x_min, pi),
        };
        let te_ref = te_raw.clamp(self.te_min, self.te_max);
        let d_ie = self.engine_ki * ee + (te_ref - te_raw) / self.antiwindup_time;
        Command { x_ref, te_ref, d_ic: 0.0, d_ie }
    }

    /// No hysteresis estimate: the map is the closing branch.
    #[inline]
    fn estimate_rate(&self, _z_hat: f64, _dx: f64, _nominal: Nominal<'_>) -> f64 {
        0.0
    }

    /// Re-sets the engine integrator so that the post-lock Te_ref equals the slip law's:
    /// `Ie = Te_ref − βe ωe − kp,e (ωs − ωe)`.
    fn lock_up(&self, u: &Inputs, slip: &Command, nominal: Nominal<'_>) -> States {
        let ee = u.refs[0] - u.we;
        let ie = slip.te_ref - nominal.driveline.beta_e * u.we - self.engine_kp * ee;
        States { ie, ..u.states }
    }

    /// The engine-speed set-point ωs(t) = ωe0 + (ωf − ωe0) min(t/T, 1) and its slope; no clutch
    /// speed reference (NaN).
    #[inline]
    fn references(&self, m: &Manoeuvre, t: f64) -> [f64; 4] {
        let (we0, wf) = (m.engine_start_rpm * RPM, m.final_rpm * RPM);
        let (s, ds) = if t <= 0.0 {
            (0.0, 0.0)
        } else if t >= m.duration {
            (1.0, 0.0)
        } else {
            (t / m.duration, 1.0 / m.duration)
        };
        [we0 + (wf - we0) * s, (wf - we0) * ds, f64::NAN, f64::NAN]
    }
}
