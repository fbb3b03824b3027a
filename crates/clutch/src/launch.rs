//! One closed-loop vehicle start-up as a hybrid stick/slip simulation (MODEL.md §3–§5).
//!
//! # State
//! One fixed-size state serves both driveline models ([`LaunchState`] names the slots): the six
//! driveline states of (1), the bearing position x, the hysteresis state z, the engine torque Te,
//! the two PI integrators, the controller's hysteresis estimate ẑ, and five work integrals (friction loss, engine work, engine friction,
//! driveshaft damping, road load) used for the friction-energy metric and the energy balance. The
//! reduced model keeps ωm = ωc, ωw = ωc/(ig id) and zero shaft twists, so the same outputs exist.
//!
//! # Modes
//! Slip forward (ωe > ωc, Tf = +Tf(x, z)), slip backward (Tf = −Tf(x, z)), locked (ωe = ωc). The
//! friction torque is never smoothed: a mode ends at a located event (a zero crossing found on the
//! integrator's dense output):
//! - slipping, the slip speed reaches zero: the clutch locks if the holding torque lies within the
//!   static capacity faces µs Rµ F̃n; otherwise the slip reverses;
//! - locked, the holding torque leaves the capacity: the clutch breaks away in its direction.
//!
//! Other events: first torque transmission (clamp load turns positive), engine stall, the horizon.
//! The chatter guard ends the run with status `failed` after `max_switches` mode switches, so
//! a Zeno sequence cannot hang it.
//!
//! # Metrics (MODEL.md §5)
//! Sampled at every accepted step at n ≥ 3 equally spaced points of the dense output, at most
//! 1/300 s apart (`PROBE_DT`), and at every event:
//! - `slip_time_s`: first torque transmission to the first lock-up; `lock_time_s`: t of lock-up;
//! - `jerk_peak_m_s3`: max |da/dt| of a = rw ω̇w over the run, from the model: full model
//!   `Jw ω̈w = ig id dT̃m/dt − TL'(ωw) ω̇w` with dT̃m/dt from the state derivative; reduced model from
//!   the derivative of (3b), where dTf/dt is the directional derivative of the characteristic along
//!   (ẋ, ż);
//! - `lurch_m_s2`: the step of the clutch-side acceleration at lock-up, as vehicle acceleration,
//!   `rw |ω̇c(t⁺) − ω̇c(t⁻)| / (ig id)`;
//! - `engine_overshoot_rpm`, `engine_dip_rpm`: max of ωe − ωe_ref and of ωe_ref − ωe during slip
//!   (0 when never above / below); `min_engine_speed_rpm`: min ωe over the run;
//! - `driveline_overshoot_pct`: after lock-up, `100 · max(ωc − ωf, 0)/ωf`, ωf the final speed;
//! - `friction_energy_j`: ∫ |Tf (ωe − ωc)| dt.
//!
//! Metrics that do not exist for a run (slip time without lock-up) are NaN.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::ParamError;
use crate::characteristic::{Clutch, WarmStart};
use crate::controller::{Controller, Manoeuvre, RPM};
use crate::driveline::{Driveline, DrivelineModel};
use crate::ode::{Counters, Dopri5, Options, System};

/// Length of the state vector.
pub const N: usize = 17;

/// Names of the state slots.
pub struct LaunchState;

impl LaunchState {
    /// Engine speed ωe \[rad/s\].
    pub const WE: usize = 0;
    /// Clutch disk speed ωc \[rad/s\].
    pub const WC: usize = 1;
    /// Damper twist θc − θm \[rad\].
    pub const TH_CM: usize = 2;
    /// Mainshaft speed ωm \[rad/s\].
    pub const WM: usize = 3;
    /// Driveshaft twist Δθmw \[rad\].
    pub const TH_MW: usize = 4;
    /// Wheel speed ωw \[rad/s\].
    pub const WW: usize = 5;
    /// Bearing position x \[m\].
    pub const X: usize = 6;
    /// Hysteresis state z \[-\].
    pub const Z: usize = 7;
    /// Engine torque Te \[N m\].
    pub const TE: usize = 8;
    /// Clutch-loop integrator \[N m\].
    pub const IC: usize = 9;
    /// Engine-loop integrator \[N m\].
    pub const IE: usize = 10;
    /// Friction loss ∫ |Tf (ωe − ωc)| dt \[J\].
    pub const E_FRIC: usize = 11;
    /// Engine work ∫ Te ωe dt \[J\].
    pub const W_ENG: usize = 12;
    /// Engine friction loss ∫ βe ωe² dt \[J\].
    pub const W_BE: usize = 13;
    /// Driveshaft damping loss ∫ βmw (ωm/(ig id) − ωw)² dt \[J\].
    pub const W_BMW: usize = 14;
    /// Road-load work ∫ TL ωw dt \[J\].
    pub const W_LOAD: usize = 15;
    /// The controller's estimate ẑ of the hysteresis state, from the measured x \[-\].
    pub const Z_HAT: usize = 16;
}

use LaunchState as S;

/// Scale of each state for its absolute tolerance `solver.atol · scale` (units of the state):
/// speeds 100 rad/s (about 1000 rpm; the wheel 10 rad/s), twists 0.1 rad, x 1 mm (the stroke
/// is a few mm), z and ẑ 1 (they live in [−1, 1]), Te and the integrators 100 N m (the engine's
/// range). The work integrals (∫ of powers, J) are infinite: outside error control, their
/// accuracy follows from the steps the dynamic states need (the energy-balance test bounds it).
pub const STATE_SCALE: [f64; N] = {
    let inf = f64::INFINITY;
    let mut s = [inf; N];
    (s[S::WE], s[S::WC], s[S::WM], s[S::WW]) = (100.0, 100.0, 100.0, 10.0);
    (s[S::TH_CM], s[S::TH_MW]) = (0.1, 0.1);
    (s[S::X], s[S::Z], s[S::Z_HAT]) = (1e-3, 1.0, 1.0);
    (s[S::TE], s[S::IC], s[S::IE]) = (100.0, 100.0, 100.0);
    s
};

/// Integrator settings of a launch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    /// Relative tolerance. Default 1e-6: slip time converged to well below 1 ms (see the tests).
    pub rtol: f64,
    /// Absolute tolerance as a fraction of each state's scale ([`STATE_SCALE`]: 100 rad/s for
    /// the engine and clutch speeds, 1 mm for x, 100 N m for torques, ...), so that a state
    /// passing through or starting from zero (the clutch speed at rest, the integrators) is held
    /// to the same significance as the others. The five work integrals are quadratures for the
    /// metrics and the energy balance, not error-controlled. Default 1e-8 (1e-6 rad/s, 1e-11 m,
    /// 1e-6 N m).
    pub atol: f64,
    /// Accepted-step budget per launch. Default 200000.
    pub max_steps: u64,
    /// Event location tolerance in time \[s\]. Default 1e-10.
    pub event_tol: f64,
}

impl Default for Solver {
    fn default() -> Self {
        Solver { rtol: 1e-6, atol: 1e-8, max_steps: 200_000, event_tol: 1e-10 }
    }
}

impl Solver {
    /// Checks tolerances in (0, 1) and a positive budget.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (f, v) in [("rtol", self.rtol), ("atol", self.atol)] {
            if !(v > 0.0 && v < 1.0) {
                return Err(ParamError::new(f, v, "must lie in (0, 1)"));
            }
        }
        if self.max_steps == 0 {
            return Err(ParamError::new("max_steps", 0.0, "must be >= 1"));
        }
        ParamError::positive("event_tol", self.event_tol)
    }
}

/// Everything a launch needs: the plant, the controller's nominal model, the manoeuvre.
#[derive(Clone, Debug)]
pub struct Launch {
    /// The true clutch.
    pub plant: Clutch,
    /// The true driveline.
    pub driveline: Driveline,
    /// The controller's nominal characteristic T̂f.
    pub nominal: Clutch,
    /// The controller's nominal driveline (Je, Jv, βe, TL, ratios of the feed-forward).
    pub nominal_driveline: Driveline,
    /// Gains and actuators.
    pub controller: Controller,
    /// References and limits.
    pub manoeuvre: Manoeuvre,
    /// Integrator settings.
    pub solver: Solver,
}

/// Clutch mode of the hybrid system.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// ωe > ωc.
    SlipForward,
    /// ωe < ωc.
    SlipBackward,
    /// ωe = ωc.
    Locked,
}

impl Mode {
    /// Integer code for CSV output: 1 forward, −1 backward, 0 locked.
    pub fn code(self) -> i8 {
        match self {
            Mode::SlipForward => 1,
            Mode::SlipBackward => -1,
            Mode::Locked => 0,
        }
    }
}

/// How a launch ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Locked up within the horizon, settling window done.
    Locked,
    /// No lock-up before the horizon.
    NoLockUp,
    /// Engine speed fell below the stall speed.
    Stalled,
    /// The simulation failed (integration error, chatter guard); see the reason.
    Failed,
}

impl Status {
    /// Every status, in output order (status counts, charts, tables iterate this).
    pub const ALL: [Status; 4] = [Status::Locked, Status::NoLockUp, Status::Stalled, Status::Failed];

    /// Name used in every output.
    pub fn name(self) -> &'static str {
        match self {
            Status::Locked => "locked",
            Status::NoLockUp => "no-lock-up",
            Status::Stalled => "stalled",
            Status::Failed => "failed",
        }
    }

    /// The status of a name written by [`Status::name`].
    pub fn from_name(name: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether the launch did not lock up cleanly (anything but `locked`).
    pub fn failed(self) -> bool {
        self != Status::Locked
    }
}

/// The metrics of one start-up (MODEL.md §5). NaN where undefined.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// First torque transmission to lock-up \[s\].
    pub slip_time_s: f64,
    /// Lock-up time from the manoeuvre start \[s\].
    pub lock_time_s: f64,
    /// Peak |vehicle jerk| \[m/s³\].
    pub jerk_peak_m_s3: f64,
    /// Vehicle-equivalent acceleration step at lock-up \[m/s²\].
    pub lurch_m_s2: f64,
    /// Max engine speed above its reference during slip \[rpm\].
    pub engine_overshoot_rpm: f64,
    /// Max engine speed below its reference during slip \[rpm\].
    pub engine_dip_rpm: f64,
    /// Minimum engine speed \[rpm\].
    pub min_engine_speed_rpm: f64,
    /// Post-lock driveline speed overshoot \[%\].
    pub driveline_overshoot_pct: f64,
    /// Friction energy dissipated \[J\].
    pub friction_energy_j: f64,
}

/// One metric of [`Metrics`]: its name in every output, its unit and what it measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricInfo {
    /// Name in CSV headers, JSON keys, gate files and chart file names.
    pub name: &'static str,
    /// Unit as shown on chart axes.
    pub unit: &'static str,
    /// A short description.
    pub what: &'static str,
    /// Whether a smaller value is the better launch (false: larger is better).
    pub lower_is_better: bool,
}

impl Metrics {
    /// Number of metrics.
    pub const COUNT: usize = 9;

    /// The metrics, in output order: every writer iterates this table.
    pub const TABLE: [MetricInfo; Metrics::COUNT] = [
        MetricInfo {
            name: "slip_time_s",
            unit: "s",
            what: "first torque transmission to lock-up",
            lower_is_better: true,
        },
        MetricInfo {
            name: "lock_time_s",
            unit: "s",
            what: "lock-up time from the manoeuvre start",
            lower_is_better: true,
        },
        MetricInfo {
            name: "jerk_peak_m_s3",
            unit: "m/s³",
            what: "peak |vehicle jerk|",
            lower_is_better: true,
        },
        MetricInfo {
            name: "lurch_m_s2",
            unit: "m/s²",
            what: "vehicle acceleration step at lock-up",
            lower_is_better: true,
        },
        MetricInfo {
            name: "engine_overshoot_rpm",
            unit: "rpm",
            what: "engine speed above its reference during slip",
            lower_is_better: true,
        },
        MetricInfo {
            name: "engine_dip_rpm",
            unit: "rpm",
            what: "engine speed below its reference during slip",
            lower_is_better: true,
        },
        MetricInfo {
            name: "min_engine_speed_rpm",
            unit: "rpm",
            what: "minimum engine speed",
            lower_is_better: false,
        },
        MetricInfo {
            name: "driveline_overshoot_pct",
            unit: "%",
            what: "post-lock driveline speed overshoot",
            lower_is_better: true,
        },
        MetricInfo {
            name: "friction_energy_j",
            unit: "J",
            what: "friction energy dissipated",
            lower_is_better: true,
        },
    ];

    /// Metric names, in output order (the names of [`Metrics::TABLE`]).
    pub const NAMES: [&'static str; Metrics::COUNT] = {
        let mut n = [""; Metrics::COUNT];
        let mut i = 0;
        while i < Metrics::COUNT {
            n[i] = Metrics::TABLE[i].name;
            i += 1;
        }
        n
    };

    /// Values in the order of [`Metrics::TABLE`].
    pub fn values(&self) -> [f64; Metrics::COUNT] {
        [
            self.slip_time_s,
            self.lock_time_s,
            self.jerk_peak_m_s3,
            self.lurch_m_s2,
            self.engine_overshoot_rpm,
            self.engine_dip_rpm,
            self.min_engine_speed_rpm,
            self.driveline_overshoot_pct,
            self.friction_energy_j,
        ]
    }

    /// Index of a metric by name.
    pub fn index(name: &str) -> Option<usize> {
        Metrics::NAMES.iter().position(|m| *m == name)
    }
}

/// One point of a trajectory.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// State.
    pub y: SVector<f64, N>,
    /// Mode.
    pub mode: Mode,
    /// Transmitted clutch torque (signed while slipping; the holding torque while locked) \[N m\].
    pub tf: f64,
    /// Engine torque reference after saturation \[N m\].
    pub te_ref: f64,
    /// Bearing position reference \[m\].
    pub x_ref: f64,
    /// Engine and clutch speed references \[rad/s\].
    pub we_ref: f64,
    /// Clutch speed reference \[rad/s\].
    pub wc_ref: f64,
    /// Vehicle acceleration rw ω̇w \[m/s²\].
    pub accel: f64,
    /// Vehicle jerk \[m/s³\].
    pub jerk: f64,
}

/// The result of one launch.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// How it ended.
    pub status: Status,
    /// Why, for anything but `locked`.
    pub reason: String,
    /// Metrics.
    pub metrics: Metrics,
    /// Integrator counters.
    pub counters: Counters,
    /// Final time \[s\].
    pub t_end: f64,
    /// Final state.
    pub y_end: SVector<f64, N>,
}

/// Controller phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Slip,
    PostLock,
}

/// The right-hand side in one mode and phase.
struct Rhs<'a> {
    l: &'a Launch,
    mode: Mode,
    phase: Phase,
    /// Warm start of the controller's inverse characteristic (where the last inverse ended).
    warm: &'a WarmStart,
}

/// Everything the right-hand side computes besides the derivative.
#[derive(Clone, Copy, Default)]
struct Aux {
    tf: f64,
    te_ref: f64,
    x_ref: f64,
    we_ref: f64,
    wc_ref: f64,
}

impl Rhs<'_> {
    /// Torque the clutch transmits in the current mode \[N m\]: ±Tf(x, z) while slipping, the
    /// holding torque while locked.
    fn transmitted(&self, y: &SVector<f64, N>) -> f64 {
        let tf = || self.l.plant.torque(y[S::X], y[S::Z]);
        match self.mode {
            Mode::SlipForward => tf(),
            Mode::SlipBackward => -tf(),
            Mode::Locked => self.holding(y, y[S::TE]),
        }
    }

    /// Holding torque needed to keep the clutch locked \[N m\].
    fn holding(&self, y: &SVector<f64, N>, te: f64) -> f64 {
        let d = &self.l.driveline;
        let w = y[S::WE];
        match d.model {
            DrivelineModel::Full => (d.jc * (te - d.beta_e * w) + d.je * d.kds * y[S::TH_CM]) / (d.je + d.jc),
            DrivelineModel::Reduced => {
                let jv = d.jv();
                (jv * (te - d.beta_e * w) + d.je * d.road_load(y[S::WW]) / d.ratio()) / (d.je + jv)
            }
        }
    }

    fn eval(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) -> Aux {
        let l = self.l;
        let (d, c, m) = (&l.driveline, &l.controller, &l.manoeuvre);
        let nd = &l.nominal_driveline;
        let (we, wc, x, z, te) = (y[S::WE], y[S::WC], y[S::X], y[S::Z], y[S::TE]);
        let [we_ref, dwe_ref, wc_ref, dwc_ref] = m.references(t);
        let sat_te = |u: f64| u.clamp(c.te_min, c.te_max);

        // Controller.
        let (x_ref, te_ref_raw, dic, die);
        let ee = we_ref - we;
        match (self.phase, m.open_loop) {
            (_, Some(ol)) => {
                dic = 0.0;
                x_ref = ol.x;
                te_ref_raw = ol.te;
            }
            (Phase::Slip, None) => {
                let ec = wc_ref - wc;
                let uc = nd.jv() * dwc_ref + nd.tl / nd.ratio() + c.clutch_kp * ec + y[S::IC];
                let zh = y[S::Z_HAT];
                // The torque command saturates at [0, T̂f(x_min)], the range of the clipped nominal
                // inverse; T̂f is decreasing in x, so the upper bound is only needed (and only
                // evaluated) when the inverse lands at or below x_min.
                let uc_pos = uc.max(0.0);
                let x_inv = l.nominal.position_for_torque_from(uc_pos, zh, self.warm);
                x_ref = x_inv.clamp(c.x_min, c.x_max);
                let uc_sat = if x_inv > c.x_min { uc_pos } else { uc_pos.min(l.nominal.torque(c.x_min, zh)) };
                dic = c.clutch_ki * ec + (uc_sat - uc) / c.antiwindup_time;
                let delta = nd.je * dwe_ref + nd.beta_e * we + c.engine_kp * ee + y[S::IE];
                te_ref_raw = l.nominal.torque(x, zh) + delta;
            }
            (Phase::PostLock, None) => {
                dic = 0.0;
                x_ref = c.x_min;
                te_ref_raw = self.post_lock_feedforward(t, we) + c.engine_kp * ee + y[S::IE];
            }
        }
        let te_ref = if m.open_loop.is_some() { te_ref_raw } else { sat_te(te_ref_raw) };
        die = if m.open_loop.is_some() {
            0.0
        } else {
            c.engine_ki * ee + (te_ref - te_ref_raw) / c.antiwindup_time
        };
        let dx = (x_ref - x) / c.actuator_tau;

        // Plant.
        let tf = self.transmitted(y);
        let (g, ww) = (d.ratio(), y[S::WW]);
        let tl = d.road_load(ww);
        match d.model {
            DrivelineModel::Full => {
                let tds = d.kds * y[S::TH_CM];
                let v = y[S::WM] / g - ww;
                let tm = (d.kmw * y[S::TH_MW] + d.beta_mw * v) / g;
                if self.mode == Mode::Locked {
                    let a = (te - d.beta_e * we - tds) / (d.je + d.jc);
                    dy[S::WE] = a;
                    dy[S::WC] = a;
                } else {
                    dy[S::WE] = (te - d.beta_e * we - tf) / d.je;
                    dy[S::WC] = (tf - tds) / d.jc;
                }
                dy[S::TH_CM] = wc - y[S::WM];
                dy[S::WM] = (tds - tm) / d.jeq;
                dy[S::TH_MW] = v;
                dy[S::WW] = (g * tm - tl) / d.jw;
                dy[S::W_BMW] = d.beta_mw * v * v;
            }
            DrivelineModel::Reduced => {
                if self.mode == Mode::Locked {
                    let a = (te - d.beta_e * we - tl / g) / (d.je + d.jv());
                    dy[S::WE] = a;
                    dy[S::WC] = a;
                } else {
                    dy[S::WE] = (te - d.beta_e * we - tf) / d.je;
                    dy[S::WC] = (tf - tl / g) / d.jv();
                }
                dy[S::TH_CM] = 0.0;
                dy[S::WM] = dy[S::WC];
                dy[S::TH_MW] = 0.0;
                dy[S::WW] = dy[S::WC] / g;
                dy[S::W_BMW] = 0.0;
            }
        }
        dy[S::X] = dx;
        dy[S::Z] = l.plant.params().spring.hysteresis.rate(z, dx);
        dy[S::Z_HAT] = if c.hysteresis_observer {
            l.nominal.params().spring.hysteresis.rate(y[S::Z_HAT], dx)
        } else {
            0.0
        };
        dy[S::TE] = (te_ref - te) / c.engine_tau;
        dy[S::IC] = dic;
        dy[S::IE] = die;
        // |Tf (ωe − ωc)| with the mode's sign rather than abs(): equal while the mode holds, and
        // smooth through the slip's zero, so the dense output is exact to order at the lock-up
        // event that ends the mode (abs() would put a kink inside that step).
        dy[S::E_FRIC] = if self.mode == Mode::Locked { 0.0 } else { tf * (we - wc) };
        dy[S::W_ENG] = te * we;
        dy[S::W_BE] = d.beta_e * we * we;
        dy[S::W_LOAD] = tl * ww;
        Aux { tf, te_ref, x_ref, we_ref, wc_ref }
    }

    /// The post-lock engine feed-forward `(Je + Jv) ω̇e_ref + TL/(ig id) + βe ωe` (nominal model).
    fn post_lock_feedforward(&self, t: f64, we: f64) -> f64 {
        let nd = &self.l.nominal_driveline;
        let dwe_ref = self.l.manoeuvre.references(t)[1];
        (nd.je + nd.jv()) * dwe_ref + nd.tl / nd.ratio() + nd.beta_e * we
    }

    /// Vehicle acceleration and jerk from components of the state, `y(i)`, and of its
    /// derivative, `dy(i)` (probes pass the dense output's, one component at a time).
    fn accel_jerk(&self, y: impl Fn(usize) -> f64, dy: impl Fn(usize) -> f64) -> (f64, f64) {
        let d = &self.l.driveline;
        let g = d.ratio();
        let dww = dy(S::WW);
        let dtl = d.road_load_slope(y(S::WW)) * dww;
        let ddww = match d.model {
            DrivelineModel::Full => {
                let dtm = (d.kmw * dy(S::TH_MW) + d.beta_mw * (dy(S::WM) / g - dww)) / g;
                (g * dtm - dtl) / d.jw
            }
            DrivelineModel::Reduced => {
                let ddwc = if self.mode == Mode::Locked {
                    (dy(S::TE) - d.beta_e * dy(S::WE) - dtl / g) / (d.je + d.jv())
                } else {
                    // Directional derivative of Tf along (ẋ, ż), exact (Clutch::torque_rate).
                    let rate = self.l.plant.torque_rate(y(S::X), y(S::Z), dy(S::X), dy(S::Z));
                    let dtf = if self.mode == Mode::SlipForward { rate } else { -rate };
                    (dtf - dtl / g) / d.jv()
                };
                ddwc / g
            }
        };
        (d.wheel_radius * dww, d.wheel_radius * ddww)
    }
}

impl System<N> for Rhs<'_> {
    fn rhs(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        self.eval(t, y, dy);
    }
}

impl Launch {
    /// The paper's launch: Table I clutch and driveline (of the given model), the default
    /// controller and manoeuvre, the plant equal to the controller's nominal model.
    pub fn paper(model: DrivelineModel) -> Launch {
        let nominal = Clutch::new(crate::ClutchParams::default()).expect("the paper's clutch is valid");
        let d = Driveline { model, ..Driveline::default() };
        Launch {
            plant: nominal.clone(),
            driveline: d,
            nominal,
            nominal_driveline: d,
            controller: Controller::default(),
            manoeuvre: Manoeuvre::default(),
            solver: Solver::default(),
        }
    }

    /// Checks the parts that the clutches do not check themselves.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.driveline.validate().map_err(|e| e.within("driveline"))?;
        self.nominal_driveline.validate().map_err(|e| e.within("driveline"))?;
        self.controller.validate().map_err(|e| e.within("controller"))?;
        self.manoeuvre.validate().map_err(|e| e.within("manoeuvre"))?;
        self.solver.validate().map_err(|e| e.within("solver"))?;
        if let Some(ol) = self.manoeuvre.open_loop
            && !(ol.x >= self.controller.x_min && ol.x <= self.controller.x_max)
        {
            return Err(ParamError::new(
                "manoeuvre.open_loop.x",
                ol.x,
                "must lie within [controller.x_min, controller.x_max]",
            ));
        }
        if let Some(x) = self.manoeuvre.x_start
            && !(x >= self.controller.x_min && x <= self.controller.x_max)
        {
            return Err(ParamError::new(
                "manoeuvre.x_start",
                x,
                "must lie within [controller.x_min, controller.x_max]",
            ));
        }
        Ok(())
    }

    /// The right-hand side at (t, y) in forward slip and the slip phase, cold-started (one
    /// evaluation as the integrator sees it; for benchmarks and checks).
    pub fn derivative(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N> {
        let cold = std::cell::Cell::new(None);
        let mut dy = SVector::<f64, N>::zeros();
        Rhs { l: self, mode: Mode::SlipForward, phase: Phase::Slip, warm: &cold }.eval(t, y, &mut dy);
        dy
    }

    /// The initial state: engine at its start speed, driveline at rest (or at the clutch start
    /// speed), actuator at x_start, hysteresis on the closing branch, engine torque at its
    /// steady-state value βe ωe0, integrators at zero.
    pub fn initial_state(&self) -> SVector<f64, N> {
        let m = &self.manoeuvre;
        let d = &self.driveline;
        let mut y = SVector::<f64, N>::zeros();
        y[S::WE] = m.engine_start_rpm * RPM;
        let wc = m.clutch_start_rpm * RPM;
        y[S::WC] = wc;
        y[S::WM] = wc;
        y[S::WW] = wc / d.ratio();
        y[S::X] = m.x_start.unwrap_or(self.controller.x_max);
        y[S::Z] = -1.0;
        y[S::Z_HAT] = -1.0;
        y[S::TE] = match m.open_loop {
            Some(ol) => ol.te,
            None => (d.beta_e * y[S::WE]).clamp(self.controller.te_min, self.controller.te_max),
        };
        y
    }

    /// Runs the launch. `grid`: if given, `observe` is called on a fixed time grid of that
    /// spacing \[s\] (from t = 0, dense output), plus once at every event; pass `None` and a no-op to
    /// skip all recording.
    pub fn simulate(&self, grid: Option<f64>, mut observe: impl FnMut(&Sample)) -> Outcome {
        let warm = std::cell::Cell::new(None);
        let mut sim = Sim::new(self, &warm, false);
        let result = sim.run(grid, &mut observe);
        sim.finish(result)
    }

    /// [`Launch::simulate`] recording only the plant's signals between events: the grid points
    /// (after t = 0) come from the dense output alone — state, Tf (or the holding torque),
    /// acceleration and jerk from the interpolated state and derivative, as the metric probes
    /// take them — and their controller fields `te_ref` and `x_ref` are NaN: no right-hand side,
    /// no inverse characteristic, for studies that keep the speeds, torque and jerk of every
    /// launch. The run itself, its metrics and the events' records are those of `simulate`.
    pub fn simulate_signals(&self, grid: f64, mut observe: impl FnMut(&Sample)) -> Outcome {
        let warm = std::cell::Cell::new(None);
        let mut sim = Sim::new(self, &warm, true);
        let result = sim.run(Some(grid), &mut observe);
        sim.finish(result)
    }
}

/// The running simulation.
struct Sim<'a> {
    l: &'a Launch,
    warm: &'a WarmStart,
    /// Warm start of the inverse for probes and recorded points.
    probe_warm: WarmStart,
    ode: Dopri5<N>,
    mode: Mode,
    phase: Phase,
    switches: u32,
    t_first: Option<f64>,
    t_lock: Option<f64>,
    jerk_peak: f64,
    lurch: f64,
    over: f64,
    dip: f64,
    min_we: f64,
    drive_over: f64,
    next_grid: f64,
    /// Grid points from the dense output alone ([`Launch::simulate_signals`]).
    signals_only: bool,
}

/// Largest step after lock-up \[s\] (10 ms before). The event scan then samples the break-away
/// guard every 2.5 ms (8 points a step): an excursion of the holding torque past the capacity
/// shorter than that can be missed (before lock-up the scan resolution stays 1.25 ms).
const H_MAX_POST_LOCK: f64 = 0.02;

/// Largest spacing of the metric probes on the dense output \[s\]: peaks (jerk, dip, overshoot)
/// are maxima over probes, so their resolution is this, whatever the step size. 1/300 s keeps the
/// probe density of three probes in a 10 ms step.
const PROBE_DT: f64 = 0.01 / 3.0;

/// How the event loop ended.
type RunEnd = Result<Status, (Status, String)>;

/// Event functions of the current mode, evaluated on a state.
#[derive(Clone, Copy)]
struct Guards {
    /// Slip speed in the mode's direction (slip) or capacity − |hold| (locked).
    mode: f64,
    /// Clamp load sign for first transmission (positive once transmitting).
    first: f64,
    /// ωe − ω_stall.
    stall: f64,
}

impl<'a> Sim<'a> {
    fn new(l: &'a Launch, warm: &'a WarmStart, signals_only: bool) -> Sim<'a> {
        let y0 = l.initial_state();
        let opts = Options {
            rtol: l.solver.rtol,
            atol: l.solver.atol,
            max_steps: l.solver.max_steps,
            h_max: 0.01,
            ..Options::default()
        };
        let mode = if y0[S::WE] > y0[S::WC] {
            Mode::SlipForward
        } else if y0[S::WE] < y0[S::WC] {
            Mode::SlipBackward
        } else {
            let r = Rhs { l, mode: Mode::Locked, phase: Phase::Slip, warm };
            let hold = r.holding(&y0, y0[S::TE]);
            if hold.abs() <= l.plant.capacity(y0[S::X], y0[S::Z]) {
                Mode::Locked
            } else if hold > 0.0 {
                Mode::SlipForward
            } else {
                Mode::SlipBackward
            }
        };
        let rhs = Rhs { l, mode, phase: Phase::Slip, warm };
        Sim {
            l,
            warm,
            probe_warm: std::cell::Cell::new(None),
            ode: {
                let mut ode = Dopri5::new(&rhs, 0.0, y0, opts);
                ode.set_atol(SVector::from(STATE_SCALE) * l.solver.atol);
                ode
            },
            mode,
            phase: Phase::Slip,
            switches: 0,
            t_first: None,
            t_lock: None,
            jerk_peak: 0.0,
            lurch: 0.0,
            over: 0.0,
            dip: 0.0,
            min_we: f64::INFINITY,
            drive_over: 0.0,
            next_grid: 0.0,
            signals_only,
        }
    }

    fn rhs(&self) -> Rhs<'a> {
        Rhs { l: self.l, mode: self.mode, phase: self.phase, warm: self.warm }
    }

    fn guards(&self, t: f64, y: &SVector<f64, N>) -> Guards {
        let r = self.rhs();
        let p = &self.l.plant;
        let mode = match self.mode {
            Mode::SlipForward => y[S::WE] - y[S::WC],
            Mode::SlipBackward => y[S::WC] - y[S::WE],
            Mode::Locked => p.capacity(y[S::X], y[S::Z]) - r.holding(y, y[S::TE]).abs(),
        };
        let _ = t;
        let first = p.clamp_load_raw(y[S::X], y[S::Z]).min(p.kiss_point() - y[S::X]);
        Guards { mode, first, stall: y[S::WE] - self.l.manoeuvre.stall_rpm * RPM }
    }

    /// Updates the running metrics at one point, and records it on the grid.
    ///
    /// `metrics`: update the running metrics (dense points and events; grid points only record, so
    /// the metrics do not depend on the output grid). `record`: pass the point to `observe`.
    fn probe(
        &mut self,
        t: f64,
        y: &SVector<f64, N>,
        observe: &mut impl FnMut(&Sample),
        record: bool,
        metrics: bool,
    ) {
        // Probes keep their own warm start: the integrator's must not depend on which points are
        // probed or recorded, or the output grid would move the integration path.
        let r = Rhs { warm: &self.probe_warm, ..self.rhs() };
        let mut dy = SVector::<f64, N>::zeros();
        let aux = r.eval(t, y, &mut dy);
        let (accel, jerk) = r.accel_jerk(|i| y[i], |i| dy[i]);
        if metrics {
            self.update_metrics(y[S::WE], y[S::WC], jerk, aux.we_ref);
        }
        if record {
            observe(&Sample {
                t,
                y: *y,
                mode: self.mode,
                tf: aux.tf,
                te_ref: aux.te_ref,
                x_ref: aux.x_ref,
                we_ref: aux.we_ref,
                wc_ref: aux.wc_ref,
                accel,
                jerk,
            });
        }
    }

    /// A grid point of [`Launch::simulate_signals`] at t in the last step, y = y(t).
    fn signals(&self, t: f64, y: &SVector<f64, N>) -> Sample {
        let r = self.rhs();
        let at = self.ode.dense_at(t);
        let (accel, jerk) = r.accel_jerk(|i| y[i], |i| at.derivative(i));
        let tf = r.transmitted(y);
        let [we_ref, _, wc_ref, _] = self.l.manoeuvre.references(t);
        let nan = f64::NAN;
        Sample { t, y: *y, mode: self.mode, tf, te_ref: nan, x_ref: nan, we_ref, wc_ref, accel, jerk }
    }

    /// Running maxima and minima at a point with its jerk and engine speed reference.
    fn update_metrics(&mut self, we: f64, wc: f64, jerk: f64, we_ref: f64) {
        if jerk.is_finite() {
            self.jerk_peak = self.jerk_peak.max(jerk.abs());
        }
        self.min_we = self.min_we.min(we);
        match self.phase {
            Phase::Slip => {
                self.over = self.over.max(we - we_ref);
                self.dip = self.dip.max(we_ref - we);
            }
            Phase::PostLock => {
                let wf = self.l.manoeuvre.final_rpm * RPM;
                self.drive_over = self.drive_over.max((wc - wf) / wf);
            }
        }
    }

    fn run(&mut self, grid: Option<f64>, observe: &mut impl FnMut(&Sample)) -> RunEnd {
        let m = self.l.manoeuvre;
        let tol = self.l.solver.event_tol;
        let y0 = *self.ode.y();
        self.probe(0.0, &y0, observe, grid.is_some(), true);
        if let Some(dt) = grid {
            self.next_grid = dt;
        }
        let mut g_prev = self.guards(0.0, &y0);
        if g_prev.first > 0.0 {
            self.t_first = Some(0.0);
        }
        loop {
            let t_stop = match self.t_lock {
                None => m.horizon,
                Some(tl) => tl + m.settle,
            };
            let t0 = self.ode.t();
            if t0 >= t_stop {
                return Ok(if self.t_lock.is_some() { Status::Locked } else { Status::NoLockUp });
            }
            let rhs = self.rhs();
            let t1 = match self.ode.step(&rhs, t_stop) {
                Ok(t) => t,
                Err(e) => return Err((Status::Failed, format!("integration: {e}"))),
            };
            let y1 = *self.ode.y();
            let g1 = self.guards(t1, &y1);

            // Earliest event in (t0, t1].
            let mut event: Option<(f64, u8)> = None;
            let mut consider = |which: u8,
                                a: f64,
                                b: f64,
                                rising: bool,
                                ode: &Dopri5<N>,
                                f: &dyn Fn(f64, &SVector<f64, N>) -> f64| {
                let crossed = if rising { a <= 0.0 && b > 0.0 } else { a > 0.0 && b <= 0.0 };
                if crossed && let Some(te) = ode.locate_root(f, a, b, tol) {
                    if event.is_none_or(|(t, _)| te < t) {
                        event = Some((te, which));
                    }
                }
            };
            let me = &*self;
            consider(0, g_prev.mode, g1.mode, false, &self.ode, &|t, y| me.guards(t, y).mode);
            if self.t_first.is_none() {
                consider(1, g_prev.first, g1.first, true, &self.ode, &|t, y| me.guards(t, y).first);
            }
            consider(2, g_prev.stall, g1.stall, false, &self.ode, &|t, y| me.guards(t, y).stall);

            // Probe the dense output inside the step (and the grid points up to the event or end).
            let t_probe_end = event.map_or(t1, |(te, _)| te);
            self.sample_step(t0, t_probe_end, grid, observe);

            let Some((te, which)) = event else {
                g_prev = g1;
                continue;
            };
            self.ode.truncate_at(te);
            let ye = *self.ode.y();
            match which {
                1 => {
                    self.t_first = Some(te);
                    // The metrics at the event itself (te is just past the root, so the state
                    // transmits): the jerk jumps there, and its peak right after contact must not
                    // depend on where the next step's probes fall.
                    self.probe(te, &ye, observe, grid.is_some(), true);
                    g_prev = self.guards(te, &ye);
                    // The first-transmission guard is satisfied from here on.
                    continue;
                }
                2 => {
                    self.probe(te, &ye, observe, grid.is_some(), true);
                    return Err((
                        Status::Stalled,
                        format!("engine speed fell below {} rpm at t = {te:.4} s", m.stall_rpm),
                    ));
                }
                _ => {}
            }
            // A mode switch.
            self.switches += 1;
            if self.switches > m.max_switches {
                return Err((
                    Status::Failed,
                    format!("chatter guard: more than {} mode switches by t = {te:.6} s", m.max_switches),
                ));
            }
            let mut y = ye;
            let new_mode = self.next_mode(te, &y);
            if new_mode == Mode::Locked && self.mode != Mode::Locked {
                let before = self.accel_c(te, &y);
                // Common speed by conservation of momentum across the (tiny) residual slip.
                let d = &self.l.driveline;
                let jc = match d.model {
                    DrivelineModel::Full => d.jc,
                    DrivelineModel::Reduced => d.jv(),
                };
                let w = (d.je * y[S::WE] + jc * y[S::WC]) / (d.je + jc);
                y[S::WE] = w;
                y[S::WC] = w;
                if d.model == DrivelineModel::Reduced {
                    y[S::WM] = w;
                    y[S::WW] = w / d.ratio();
                }
                if self.t_lock.is_none() {
                    self.t_lock = Some(te);
                    // Bumpless transfer of the engine loop to the post-lock law.
                    let r_slip = self.rhs();
                    let mut dy = SVector::<f64, N>::zeros();
                    let aux = r_slip.eval(te, &y, &mut dy);
                    self.phase = Phase::PostLock;
                    self.ode.set_h_max(H_MAX_POST_LOCK);
                    let c = &self.l.controller;
                    let ee = aux.we_ref - y[S::WE];
                    y[S::IE] = aux.te_ref - self.rhs().post_lock_feedforward(te, y[S::WE]) - c.engine_kp * ee;
                }
                self.mode = Mode::Locked;
                let after = self.accel_c(te, &y);
                let d = &self.l.driveline;
                self.lurch = self.lurch.max(d.wheel_radius * (after - before).abs() / d.ratio());
            } else {
                self.mode = new_mode;
            }
            let rhs = self.rhs();
            self.ode.reset(&rhs, te, y);
            self.probe(te, &y, observe, grid.is_some(), true);
            g_prev = self.guards(te, &y);
            // Just after a switch the guard sits at its root: nudge it to the new mode's side.
            if g_prev.mode <= 0.0 {
                g_prev.mode = f64::MIN_POSITIVE;
            }
        }
    }

    /// ω̇c in the current mode.
    fn accel_c(&self, t: f64, y: &SVector<f64, N>) -> f64 {
        let mut dy = SVector::<f64, N>::zeros();
        self.rhs().eval(t, y, &mut dy);
        dy[S::WC]
    }

    /// The mode after a guard fired in the current one.
    fn next_mode(&self, t: f64, y: &SVector<f64, N>) -> Mode {
        let r = self.rhs();
        let p = &self.l.plant;
        let hold = r.holding(y, y[S::TE]);
        let cap = p.capacity(y[S::X], y[S::Z]);
        let _ = t;
        match self.mode {
            Mode::Locked => {
                if hold > 0.0 {
                    Mode::SlipForward
                } else {
                    Mode::SlipBackward
                }
            }
            _ if hold.abs() <= cap => Mode::Locked,
            _ if hold > cap => Mode::SlipForward,
            _ => Mode::SlipBackward,
        }
    }

    /// Probes the dense output at n ≥ 3 equally spaced points of the step ending at `t1`, at
    /// most [`PROBE_DT`] apart, and on the output grid.
    fn sample_step(&mut self, t0: f64, t1: f64, grid: Option<f64>, observe: &mut impl FnMut(&Sample)) {
        let n = (((t1 - t0) / PROBE_DT).ceil() as usize).max(3);
        for k in 1..=n {
            let t = t0 + (t1 - t0) * k as f64 / n as f64;
            // Inside a step the dense output gives the state and its derivative: no evaluation,
            // and only the components the metrics read.
            let at = self.ode.dense_at(t);
            let y = |i| at.value(i);
            let (_, jerk) = self.rhs().accel_jerk(y, |i| at.derivative(i));
            let (we, wc) = (y(S::WE), y(S::WC));
            self.update_metrics(we, wc, jerk, self.l.manoeuvre.references(t)[0]);
        }
        if let Some(dt) = grid {
            while self.next_grid <= t1 {
                let t = self.next_grid;
                let y = self.ode.interpolate(t);
                if self.signals_only {
                    observe(&self.signals(t, &y));
                } else {
                    self.probe(t, &y, observe, true, false);
                }
                self.next_grid += dt;
            }
        }
    }

    fn finish(self, result: RunEnd) -> Outcome {
        let y = *self.ode.y();
        let (status, reason) = match result {
            Ok(Status::NoLockUp) => {
                (Status::NoLockUp, format!("no lock-up within the horizon of {} s", self.l.manoeuvre.horizon))
            }
            Ok(s) => (s, String::new()),
            Err((s, r)) => (s, r),
        };
        let nan = f64::NAN;
        let metrics = Metrics {
            slip_time_s: match (self.t_first, self.t_lock) {
                (Some(a), Some(b)) => b - a,
                _ => nan,
            },
            lock_time_s: self.t_lock.unwrap_or(nan),
            jerk_peak_m_s3: self.jerk_peak,
            lurch_m_s2: if self.t_lock.is_some() { self.lurch } else { nan },
            engine_overshoot_rpm: self.over / RPM,
            engine_dip_rpm: self.dip / RPM,
            min_engine_speed_rpm: self.min_we / RPM,
            driveline_overshoot_pct: if self.t_lock.is_some() {
                100.0 * self.drive_over.max(0.0)
            } else {
                nan
            },
            friction_energy_j: y[S::E_FRIC],
        };
        Outcome { status, reason, metrics, counters: self.ode.counters(), t_end: self.ode.t(), y_end: y }
    }
}
