//! The mode switch at a zero of the slip speed or of the capacity margin: stick or slip, the
//! momentum-conserving lock-up, and the controller's bumpless transfer at the first lock-up.

use nalgebra::SVector;

use super::rhs::Rhs;
use super::state::{LaunchState as S, Mode, set_controller_states};
use crate::driveline::{Driveline, DrivelineModel};

/// The mode of a state without slip: locked if the holding torque lies within the static
/// capacity faces µs Rµ F̃n, else slipping in the holding torque's direction.
pub(super) fn stick_or_slip<const M: usize>(r: &Rhs<'_>, y: &SVector<f64, M>) -> Mode {
    let hold = r.holding(y, y[S::TE]);
    if hold.abs() <= r.l.plant.capacity(y[S::X], y[S::Z]) {
        Mode::Locked
    } else if hold > 0.0 {
        Mode::SlipForward
    } else {
        Mode::SlipBackward
    }
}

/// The mode after the mode guard fired in the mode of `r`: a locked clutch breaks away in the
/// holding torque's direction; a slipping one sticks or slips ([`stick_or_slip`]).
pub(super) fn next_mode<const M: usize>(r: &Rhs<'_>, y: &SVector<f64, M>) -> Mode {
    match r.mode {
        Mode::Locked => {
            if r.holding(y, y[S::TE]) > 0.0 {
                Mode::SlipForward
            } else {
                Mode::SlipBackward
            }
        }
        _ => stick_or_slip(r, y),
    }
}

/// Sets ωe and ωc of `y` to their common speed by conservation of momentum across the (tiny)
/// residual slip, `ω = (Je ωe + J ωc)/(Je + J)` with J = Jc (full model) or Jv (reduced, which
/// also sets ωm = ω and ωw = ω/(ig id)).
pub(super) fn conserve_momentum<const M: usize>(d: &Driveline, y: &mut SVector<f64, M>) {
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
}

/// Bumpless transfer at the first lock-up: re-sets the controller's states in `y` to those its
/// [`Controller::lock_up`](crate::Controller::lock_up) gives from the slip law's command at
/// (t, y), `r` being the slip phase's right-hand side. The sampled-data controller's states are
/// left alone: its task makes the transfer at its first reading of the lock-up.
pub(super) fn bumpless_transfer<const M: usize>(r: &Rhs<'_>, t: f64, y: &mut SVector<f64, M>) {
    if r.held.is_some() {
        return;
    }
    let mut dy = SVector::<f64, M>::zeros();
    let slip = r.eval(t, y, &mut dy).command;
    if let Some(states) = r.l.controller.lock_up(&r.inputs(t, y), &slip, r.nominal()) {
        set_controller_states(y, states);
    }
}

/// ω̇c at (t, y) in the mode of `r` \[rad/s²\].
pub(super) fn accel_c<const M: usize>(r: &Rhs<'_>, t: f64, y: &SVector<f64, M>) -> f64 {
    let mut dy = SVector::<f64, M>::zeros();
    r.eval(t, y, &mut dy);
    dy[S::WC]
}
