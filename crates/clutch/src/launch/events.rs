//! The events of a launch: the guards of the current mode and the location of the earliest
//! zero crossing in a step on the integrator's dense output.

use nalgebra::SVector;

use super::rhs::Rhs;
use super::state::{LaunchState as S, Mode};
use crate::controller::RPM;
use crate::ode::Dopri5;

/// An event of the simulation loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Event {
    /// The mode guard: slipping, the slip speed reaches zero; locked, the holding torque leaves
    /// the static capacity.
    Mode,
    /// First torque transmission: the clamp load turns positive.
    FirstTransmission,
    /// The engine speed falls below the stall speed.
    Stall,
}

/// Event functions of the current mode, evaluated on a state.
#[derive(Clone, Copy)]
pub(super) struct Guards {
    /// Slip speed in the mode's direction (slip) or capacity − |hold| (locked).
    pub(super) mode: f64,
    /// Clamp load sign for first transmission (positive once transmitting).
    pub(super) first: f64,
    /// ωe − ω_stall.
    pub(super) stall: f64,
}

impl Guards {
    /// The guards at state `y` in the mode of `r`.
    #[inline]
    pub(super) fn at<const M: usize>(r: &Rhs<'_>, y: &SVector<f64, M>) -> Guards {
        let p = &r.l.plant;
        let (slip, stall) = Guards::of_speeds(r.mode, y[S::WE], y[S::WC], r.l.manoeuvre.stall_rpm * RPM);
        let mode = match r.mode {
            Mode::Locked => p.capacity(y[S::X], y[S::Z]) - r.holding(y, y[S::TE]).abs(),
            _ => slip,
        };
        let first = p.clamp_load_raw(y[S::X], y[S::Z]).min(p.kiss_point() - y[S::X]);
        Guards { mode, first, stall }
    }

    /// The guards that read only the engine and clutch speeds `we`, `wc` \[rad/s\] in `mode`: the
    /// slip speed in the mode's direction (+∞ while locked, where the mode guard is the
    /// capacity's) and ωe − `stall` \[rad/s\] (what a metric probe checks, `Sim::sample_step`).
    #[inline]
    pub(super) fn of_speeds(mode: Mode, we: f64, wc: f64, stall: f64) -> (f64, f64) {
        let slip = match mode {
            Mode::SlipForward => we - wc,
            Mode::SlipBackward => wc - we,
            Mode::Locked => f64::INFINITY,
        };
        (slip, we - stall)
    }
}

/// The earliest event in the step (t0, t1] that `ode` has just taken, with the guards `g0` at t0
/// and `g1` at t1 in the mode of `r`, located to `tol` \[s\]: the mode guard and the stall falling
/// through zero, the first transmission (while `first_pending`) rising through it. Of events at
/// the same time, the first of that list.
pub(super) fn earliest<const M: usize>(
    ode: &Dopri5<M>,
    r: &Rhs<'_>,
    g0: &Guards,
    g1: &Guards,
    first_pending: bool,
    tol: f64,
) -> Option<(f64, Event)> {
    let mut event: Option<(f64, Event)> = None;
    let mut consider =
        |which: Event, a: f64, b: f64, rising: bool, f: &dyn Fn(f64, &SVector<f64, M>) -> f64| {
            let crossed = if rising { a <= 0.0 && b > 0.0 } else { a > 0.0 && b <= 0.0 };
            if crossed
                && let Some(te) = ode.locate_root(f, a, b, tol)
                && event.is_none_or(|(t, _)| te < t)
            {
                event = Some((te, which));
            }
        };
    consider(Event::Mode, g0.mode, g1.mode, false, &|_, y| Guards::at(r, y).mode);
    if first_pending {
        consider(Event::FirstTransmission, g0.first, g1.first, true, &|_, y| Guards::at(r, y).first);
    }
    consider(Event::Stall, g0.stall, g1.stall, false, &|_, y| Guards::at(r, y).stall);
    event
}
