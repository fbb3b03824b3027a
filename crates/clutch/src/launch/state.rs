//! The launch's state layout: one fixed-size state for both driveline models, its slots, their
//! scales, the clutch mode, and the recorded [`Sample`].

use nalgebra::SVector;
use serde::Serialize;

use crate::controller::States;
use crate::driveline::Shafts;

/// Length of the full state vector: the dynamic states, the friction energy and the four work
/// integrals of the energy balance ([`Launch::simulate`](crate::Launch::simulate)).
pub const N: usize = 17;

/// Length of the state without the four work integrals, which no metric reads
/// ([`Launch::simulate_signals`](crate::Launch::simulate_signals) integrates only these: the
/// integrals are outside error control, so the other components come out bit for bit the same).
pub const N_METRICS: usize = 13;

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
    /// The controller's estimate ẑ of the hysteresis state, from the measured x \[-\].
    pub const Z_HAT: usize = 11;
    /// Friction loss ∫ |Tf (ωe − ωc)| dt \[J\] (the friction-energy metric).
    pub const E_FRIC: usize = 12;
    /// Engine work ∫ Te ωe dt \[J\] (this and the next three: the full state only).
    pub const W_ENG: usize = 13;
    /// Engine friction loss ∫ βe ωe² dt \[J\].
    pub const W_BE: usize = 14;
    /// Driveshaft damping loss ∫ βmw (ωm/(ig id) − ωw)² dt \[J\].
    pub const W_BMW: usize = 15;
    /// Road-load work ∫ TL ωw dt \[J\].
    pub const W_LOAD: usize = 16;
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

/// The driveline's states (1) in `y`.
#[inline]
pub(super) fn shafts<const M: usize>(y: &SVector<f64, M>) -> Shafts {
    Shafts { we: y[S::WE], wc: y[S::WC], th_cm: y[S::TH_CM], wm: y[S::WM], th_mw: y[S::TH_MW], ww: y[S::WW] }
}

/// The controller's states in `y`.
#[inline]
pub(super) fn controller_states<const M: usize>(y: &SVector<f64, M>) -> States {
    States { ic: y[S::IC], ie: y[S::IE], z_hat: y[S::Z_HAT] }
}

/// Writes the controller's states into `y`.
#[inline]
pub(super) fn set_controller_states<const M: usize>(y: &mut SVector<f64, M>, s: States) {
    (y[S::IC], y[S::IE], y[S::Z_HAT]) = (s.ic, s.ie, s.z_hat);
}
