//! The decoupling law as a sampled-data controller (docs/model.md §4.12): an ECU task of period
//! Ts on delayed, quantised measurements, its commands held (zero-order hold) and applied after
//! the actuation delay.
//!
//! ```text
//!   task k at t_k = k Ts reads  ω̃e = Q(ωe(t_k − τm)),  ω̃c = Q(ωc(t_k − τm)),  x̃ = x(t_k − τm),
//!                               and whether the clutch had locked up by t_k − τm
//!   Q(ω) = q · round(ω / q)     (q = speed_quantum_rpm in rad/s; q = 0: no quantisation)
//!   ẑ_k  = s + (ẑ_{k−1} − s) exp(−|x̃_k − x̃_{k−1}| / xh),  s = sgn(x̃_k − x̃_{k−1})   (exact on the increment)
//!   u_k  = the decoupling law at (ω̃e, ω̃c, x̃, the references at t_k, I_k, ẑ_k)
//!   I_{k+1} = I_k + Ts · İ(u_k)                                   (forward Euler, anti-windup included)
//!   x_ref(t), Te_ref(t) = those of u_k  for t in [t_k + τu, t_{k+1} + τu)  (zero-order hold)
//! ```
//!
//! Before the first command arrives (t < τu) the actuators hold their initial state:
//! x_ref = x(0), Te_ref = Te(0). The plant before t = 0 rests in its initial state, so a reading
//! at t_k − τm < 0 is the state at 0. At the first task that reads a locked clutch, the law turns
//! to its post-lock phase with the continuous law's bumpless transfer, done on that task's
//! readings. The scheduling (the integrator stops at every t_k − τm and t_k + τu) is the launch
//! loop's (`launch/ecu.rs`).

use super::{Command, Controller, Decoupling, Inputs, Nominal, Phase, RPM, States};
use crate::ParamError;
use crate::characteristic::WarmStart;

/// The decoupling controller run as a sampled-data controller: `kind = "sampled"` (its study-file
/// form, the law's keys and these side by side, is [`ControlLaw`](super::ControlLaw)'s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampled {
    /// The law the ECU runs: the decoupling controller's gains, actuator and engine (the same
    /// keys and defaults).
    pub law: Decoupling,
    /// Task period Ts \[s\]. Default 0.01 (a 10 ms ECU task). In [[`Sampled::MIN_PERIOD`],
    /// `antiwindup_time`].
    pub period: f64,
    /// Measurement delay τm \[s\]: a task at t_k reads the plant at t_k − τm. Default 0. In
    /// [0, [`Sampled::MAX_DELAY`]].
    pub measurement_delay: f64,
    /// Actuation delay τu \[s\]: the command of the task at t_k reaches the actuators at t_k + τu.
    /// Default 0. In [0, [`Sampled::MAX_DELAY`]].
    pub actuation_delay: f64,
    /// Speed-sensor resolution q \[rpm per count\]: the task reads q · round(ω/q) for ωe and ωc.
    /// Default 0 (no quantisation). Finite and ≥ 0.
    pub speed_quantum_rpm: f64,
}

impl Default for Sampled {
    fn default() -> Self {
        Sampled {
            law: Decoupling::default(),
            period: 0.01,
            measurement_delay: 0.0,
            actuation_delay: 0.0,
            speed_quantum_rpm: 0.0,
        }
    }
}

/// What one task reads: the measured speeds and position (before quantisation) and whether the
/// clutch had locked up by the reading's time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// Engine speed \[rad/s\].
    pub we: f64,
    /// Clutch speed \[rad/s\].
    pub wc: f64,
    /// Bearing position \[m\].
    pub x: f64,
    /// Whether the first lock-up had happened.
    pub locked: bool,
}

/// The ECU's state between two tasks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discrete {
    /// The integrators and the hysteresis estimate for the next task.
    pub states: States,
    /// The bearing position the last task read \[m\] (the observer's increment starts there).
    pub x_prev: f64,
    /// The law's phase: post-lock from the first task that reads a locked clutch.
    pub phase: Phase,
}

impl Discrete {
    /// The state before the first task: integrators at 0, the estimate ẑ0 and the bearing at x0.
    pub fn new(z_hat: f64, x0: f64) -> Discrete {
        Discrete { states: States { ic: 0.0, ie: 0.0, z_hat }, x_prev: x0, phase: Phase::Slip }
    }
}

impl Sampled {
    /// Smallest task period \[s\]: 0.1 ms. Each sample and delay instant ends an integration step
    /// (and steps count against `solver.max_steps`); this keeps a launch of a few seconds to some
    /// 10⁵ instants.
    pub const MIN_PERIOD: f64 = 1e-4;
    /// Largest measurement or actuation delay \[s\]: 0.1 s, ten default periods (the commands in
    /// flight are queued).
    pub const MAX_DELAY: f64 = 0.1;

    /// Checks the law's rules, Ts in [[`Sampled::MIN_PERIOD`], antiwindup_time] (forward Euler of
    /// the back-calculation term bleeds at most the whole saturation excess per period), the
    /// delays in [0, [`Sampled::MAX_DELAY`]], the quantum finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.law.validate()?;
        let tt = self.law.antiwindup_time;
        if !(self.period >= Sampled::MIN_PERIOD && self.period <= tt) {
            return Err(ParamError::new(
                "period",
                self.period,
                &format!(
                    "must lie in [{} s, antiwindup_time = {} s]: at least 0.1 ms (every sample instant ends an integration step), at most the anti-windup time (forward Euler of the back-calculation term)",
                    Sampled::MIN_PERIOD,
                    crate::sig(tt)
                ),
            ));
        }
        for (f, v) in
            [("measurement_delay", self.measurement_delay), ("actuation_delay", self.actuation_delay)]
        {
            if !(0.0..=Sampled::MAX_DELAY).contains(&v) {
                return Err(ParamError::new(f, v, &format!("must lie in [0, {} s]", Sampled::MAX_DELAY)));
            }
        }
        if !(self.speed_quantum_rpm >= 0.0 && self.speed_quantum_rpm.is_finite()) {
            return Err(ParamError::new(
                "speed_quantum_rpm",
                self.speed_quantum_rpm,
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }

    /// A speed as the sensor reports it: q · round(ω/q), q = `speed_quantum_rpm` in rad/s
    /// (unchanged for q = 0) \[rad/s\].
    #[inline]
    pub fn quantise(&self, w: f64) -> f64 {
        let q = self.speed_quantum_rpm * RPM;
        if q > 0.0 { q * (w / q).round() } else { w }
    }

    /// Task k at `tk` = k Ts with the references `refs` at tk and the reading `r`: updates the
    /// hysteresis estimate on the measured increment (exactly, [`crate::Hysteresis::advance`]),
    /// turns to post-lock with bumpless transfer at the first locked reading, evaluates the law
    /// and steps the integrators by forward Euler, `I_{k+1} = I_k + Ts İ`. Returns the command to
    /// hold (its integrator rates 0: they are held constant between tasks) and the states it was
    /// computed with; `d` becomes the state for the next task.
    pub fn task(
        &self,
        tk: f64,
        refs: [f64; 4],
        r: Reading,
        d: &mut Discrete,
        nominal: Nominal<'_>,
        warm: &WarmStart,
    ) -> (Command, States) {
        let law = &self.law;
        let x = r.x;
        let mut states = d.states;
        if law.hysteresis_observer {
            states.z_hat = nominal.clutch.params().spring.hysteresis.advance(states.z_hat, x - d.x_prev);
        }
        d.x_prev = x;
        let mut u = Inputs { t: tk, we: self.quantise(r.we), wc: self.quantise(r.wc), x, refs, states };
        if r.locked && d.phase == Phase::Slip {
            let slip = law.command(&u, Phase::Slip, nominal, warm);
            u.states = law.lock_up(&u, &slip, nominal);
            d.phase = Phase::PostLock;
        }
        let c = law.command(&u, d.phase, nominal, warm);
        let s = u.states;
        d.states =
            States { ic: s.ic + self.period * c.d_ic, ie: s.ie + self.period * c.d_ie, z_hat: s.z_hat };
        (Command { x_ref: c.x_ref, te_ref: c.te_ref, d_ic: 0.0, d_ie: 0.0 }, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_to_the_nearest_count() {
        let s = Sampled { speed_quantum_rpm: 10.0, ..Sampled::default() };
        let q = 10.0 * RPM;
        assert_eq!(s.quantise(0.0), 0.0);
        assert_eq!(s.quantise(0.49 * q), 0.0);
        assert_eq!(s.quantise(0.51 * q), q);
        assert_eq!(s.quantise(123.4 * q), 123.0 * q);
        assert_eq!(s.quantise(-0.6 * q), -q);
        let exact = Sampled::default();
        assert_eq!(exact.quantise(1.2345), 1.2345);
    }

    #[test]
    fn the_rules_state_their_limits() {
        let bad = |s: Sampled| s.validate().unwrap_err();
        let e = bad(Sampled { period: 5e-5, ..Sampled::default() });
        assert_eq!(e.field, "period");
        assert!(e.rule.contains("[0.0001 s, antiwindup_time = 0.05 s]"), "{e}");
        assert_eq!(bad(Sampled { period: 0.06, ..Sampled::default() }).field, "period");
        assert_eq!(bad(Sampled { period: f64::NAN, ..Sampled::default() }).field, "period");
        let e = bad(Sampled { actuation_delay: 0.2, ..Sampled::default() });
        assert_eq!((e.field.as_str(), e.rule.as_str()), ("actuation_delay", "must lie in [0, 0.1 s]"));
        assert_eq!(
            bad(Sampled { measurement_delay: -1e-3, ..Sampled::default() }).field,
            "measurement_delay"
        );
        assert_eq!(bad(Sampled { speed_quantum_rpm: -1.0, ..Sampled::default() }).field, "speed_quantum_rpm");
        assert_eq!(
            bad(Sampled { speed_quantum_rpm: f64::INFINITY, ..Sampled::default() }).field,
            "speed_quantum_rpm"
        );
        // The law's own rules come first, by their own names.
        let mut s = Sampled::default();
        s.law.actuator_tau = 0.0;
        assert_eq!(bad(s).field, "actuator_tau");
        assert!(Sampled::default().validate().is_ok());
    }
}
