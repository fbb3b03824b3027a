//! The right-hand side of a launch in one mode and phase: the controller (or the open-loop
//! inputs), the actuator and engine lags, the plant's clutch and the driveline (docs/model.md §3–§4).

use nalgebra::SVector;

use super::Launch;
use super::state::{LaunchState as S, Mode, N, controller_states, shafts};
use crate::characteristic::WarmStart;
use crate::controller::{
    Command, ControlLaw, Controller, Decoupling, Inputs, Nominal, Phase, Sampled, Smoothstep,
};
use crate::driveline::ClutchSide;
use crate::ode::System;

/// The right-hand side in one mode and phase.
pub(super) struct Rhs<'a> {
    pub(super) l: &'a Launch,
    /// The controller's nominal model of `l` ([`Nominal::new`]).
    pub(super) nominal: Nominal<'a>,
    /// The manoeuvre's references ([`Manoeuvre::smoothstep`](crate::Manoeuvre::smoothstep)).
    pub(super) smooth: Smoothstep,
    pub(super) mode: Mode,
    pub(super) phase: Phase,
    /// Warm start of the controller's inverse characteristic (where the last inverse ended).
    pub(super) warm: &'a WarmStart,
    /// The sampled-data controller's held command (its integrator rates 0), `None` for the
    /// continuous kinds (and for a sampled one outside the loop: its law then runs continuously).
    pub(super) held: Option<Command>,
}

/// Everything the right-hand side computes besides the derivative.
#[derive(Clone, Copy)]
pub(super) struct Aux {
    /// Transmitted clutch torque ([`Rhs::transmitted`]) \[N m\].
    pub(super) tf: f64,
    /// What the controller commanded (the open-loop inputs in an open-loop engagement).
    pub(super) command: Command,
    /// Engine speed reference \[rad/s\].
    pub(super) we_ref: f64,
    /// Clutch speed reference \[rad/s\].
    pub(super) wc_ref: f64,
}

impl<'a> Rhs<'a> {
    /// The controller's nominal model.
    pub(super) fn nominal(&self) -> Nominal<'a> {
        self.nominal
    }

    /// The controller's references at t ([`ControlLaw::references`]).
    #[inline]
    pub(super) fn references(&self, t: f64) -> [f64; 4] {
        match &self.l.controller {
            ControlLaw::Conventional(c) => c.references(&self.l.manoeuvre, t),
            ControlLaw::Decoupling(_) | ControlLaw::Sampled(_) => self.smooth.at(t),
        }
    }

    /// What the controller reads at (t, y).
    #[inline]
    pub(super) fn inputs<const M: usize>(&self, t: f64, y: &SVector<f64, M>) -> Inputs {
        let refs = self.references(t);
        Inputs { t, we: y[S::WE], wc: y[S::WC], x: y[S::X], refs, states: controller_states(y) }
    }

    /// Torque the clutch transmits in the current mode \[N m\]: ±Tf(x, z) while slipping, the
    /// holding torque while locked.
    #[inline(always)]
    pub(super) fn transmitted<const M: usize>(&self, y: &SVector<f64, M>) -> f64 {
        let tf = || self.l.plant.torque(y[S::X], y[S::Z]);
        match self.mode {
            Mode::SlipForward => tf(),
            Mode::SlipBackward => -tf(),
            Mode::Locked => self.holding(y, y[S::TE]),
        }
    }

    /// Holding torque needed to keep the clutch locked at engine torque `te` \[N m\]
    /// ([`Driveline::holding_torque`](crate::Driveline::holding_torque)).
    #[inline]
    pub(super) fn holding<const M: usize>(&self, y: &SVector<f64, M>, te: f64) -> f64 {
        self.l.driveline.holding_torque(te, y[S::WE], y[S::TH_CM], y[S::WW])
    }

    /// The derivative at (t, y) into `dy`: the controller's command (docs/model.md §4; open loop: the
    /// constant inputs, integrators frozen; sampled: the held command), the actuator
    /// `ẋ = (x_ref − x)/τa`, the plant's hysteresis ż and the controller's estimate ẑ, the engine
    /// lag `Ṫe = (Te_ref − Te)/τe`, the driveline (1)–(4) with Tf of the mode, the friction
    /// energy, and the four work integrals if the state has them (M = [`N`]; the metrics' state
    /// of [`N_METRICS`](super::state::N_METRICS) components leaves them out).
    #[inline(always)]
    pub(super) fn eval<const M: usize>(&self, t: f64, y: &SVector<f64, M>, dy: &mut SVector<f64, M>) -> Aux {
        let l = self.l;
        let (d, m) = (&l.driveline, &l.manoeuvre);
        let (we, wc, x, z, te) = (y[S::WE], y[S::WC], y[S::X], y[S::Z], y[S::TE]);
        let inputs = Inputs { t, we, wc, x, refs: self.smooth.at(t), states: controller_states(y) };

        // Controller: one match over the kinds (static dispatch). The default kind's law is
        // inlined here, the other kinds and the open loop are a call away ([`Rhs::other_law`]),
        // so the default path is as short as before the kinds existed.
        let nominal = self.nominal();
        let (command, actuator_tau, engine_tau, observer, refs) = match (&l.controller, m.open_loop) {
            (ControlLaw::Decoupling(c), None) => {
                let command = c.command(&inputs, self.phase, nominal, self.warm);
                (command, c.actuator_tau, c.engine_tau, Some(c), inputs.refs)
            }
            // Not `inputs` by reference: the default path keeps it in registers.
            _ => self.other_law(t, y),
        };
        let dx = (command.x_ref - x) / actuator_tau;

        // Plant.
        let tf = self.transmitted(y);
        let ww = y[S::WW];
        let r = d.derivatives(&shafts(y), te, tf, self.mode == Mode::Locked);
        dy[S::WE] = r.d.we;
        dy[S::WC] = r.d.wc;
        dy[S::TH_CM] = r.d.th_cm;
        dy[S::WM] = r.d.wm;
        dy[S::TH_MW] = r.d.th_mw;
        dy[S::WW] = r.d.ww;
        dy[S::X] = dx;
        dy[S::Z] = l.plant.params().spring.hysteresis.rate(z, dx);
        dy[S::Z_HAT] = observer.map_or(0.0, |c| c.estimate_rate(y[S::Z_HAT], dx, nominal));
        dy[S::TE] = (command.te_ref - te) / engine_tau;
        dy[S::IC] = command.d_ic;
        dy[S::IE] = command.d_ie;
        // |Tf (ωe − ωc)| with the mode's sign rather than abs(): equal while the mode holds, and
        // smooth through the slip's zero, so the dense output is exact to order at the lock-up
        // event that ends the mode (abs() would put a kink inside that step).
        dy[S::E_FRIC] = if self.mode == Mode::Locked { 0.0 } else { tf * (we - wc) };
        if M == N {
            dy[S::W_ENG] = te * we;
            dy[S::W_BE] = d.beta_e * we * we;
            dy[S::W_BMW] = r.damping_power;
            dy[S::W_LOAD] = r.road_load * ww;
        }
        Aux { tf, command, we_ref: refs[0], wc_ref: refs[2] }
    }

    /// The command, the actuator and engine time constants and the law whose hysteresis estimate
    /// runs, for every kind but the continuous decoupling controller in closed loop: the open-loop
    /// inputs, the sampled-data controller's held command (or, outside the loop, its law run
    /// continuously), the conventional baseline (which reads its own references into `inputs`).
    #[cold]
    #[inline(never)]
    fn other_law<const M: usize>(
        &self,
        t: f64,
        y: &SVector<f64, M>,
    ) -> (Command, f64, f64, Option<&Decoupling>, [f64; 4]) {
        let (l, nominal) = (self.l, self.nominal());
        let u = self.inputs(t, y);
        let observer = match &l.controller {
            ControlLaw::Decoupling(c) | ControlLaw::Sampled(Sampled { law: c, .. }) => Some(c),
            ControlLaw::Conventional(_) => None,
        };
        if let Some(ol) = l.manoeuvre.open_loop {
            let a = l.controller.actuators();
            let command = Command { x_ref: ol.x, te_ref: ol.te, d_ic: 0.0, d_ie: 0.0 };
            return (command, a.actuator_tau, a.engine_tau, observer, u.refs);
        }
        let (command, actuator_tau, engine_tau) = match (&l.controller, &self.held) {
            (ControlLaw::Sampled(c), Some(held)) => (*held, c.law.actuator_tau, c.law.engine_tau),
            (ControlLaw::Conventional(c), _) => {
                (c.command(&u, self.phase, nominal, self.warm), c.actuator_tau, c.engine_tau)
            }
            (ControlLaw::Decoupling(c) | ControlLaw::Sampled(Sampled { law: c, .. }), _) => {
                (c.command(&u, self.phase, nominal, self.warm), c.actuator_tau, c.engine_tau)
            }
        };
        (command, actuator_tau, engine_tau, observer.filter(|_| self.held.is_none()), u.refs)
    }

    /// Vehicle acceleration and jerk ([`Driveline::accel_jerk`](crate::Driveline::accel_jerk))
    /// from components of the state, `y(i)`, and of its derivative, `dy(i)` (probes pass the
    /// dense output's, one component at a time; only those the model needs are read).
    #[inline]
    pub(super) fn accel_jerk(&self, y: impl Fn(usize) -> f64, dy: impl Fn(usize) -> f64) -> (f64, f64) {
        let clutch_side = || match self.mode {
            Mode::Locked => ClutchSide::Locked { dte: dy(S::TE), dwe: dy(S::WE) },
            // Directional derivative of Tf along (ẋ, ż), exact (Clutch::torque_rate).
            slip => {
                let rate = self.l.plant.torque_rate(y(S::X), y(S::Z), dy(S::X), dy(S::Z));
                ClutchSide::Slipping { dtf: if slip == Mode::SlipForward { rate } else { -rate } }
            }
        };
        self.l.driveline.accel_jerk(y(S::WW), dy(S::WW), || (dy(S::TH_MW), dy(S::WM)), clutch_side)
    }
}

impl<const M: usize> System<M> for Rhs<'_> {
    /// Always inlined: the integrator's six stages each get the right-hand side in place (no
    /// call frame, and the launch's constants loaded once per try rather than once per stage).
    #[inline(always)]
    fn rhs(&self, t: f64, y: &SVector<f64, M>, dy: &mut SVector<f64, M>) {
        self.eval(t, y, dy);
    }
}

impl Launch {
    /// The right-hand side at (t, y) in forward slip and the slip phase, cold-started (one
    /// evaluation as the integrator sees it; for benchmarks and checks).
    pub fn derivative(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N> {
        let cold = std::cell::Cell::new(None);
        let mut dy = SVector::<f64, N>::zeros();
        let nominal = Nominal::new(&self.nominal, &self.nominal_driveline);
        let smooth = self.manoeuvre.smoothstep();
        Rhs {
            l: self,
            nominal,
            smooth,
            mode: Mode::SlipForward,
            phase: Phase::Slip,
            warm: &cold,
            held: None,
        }
        .eval(t, y, &mut dy);
        dy
    }
}
