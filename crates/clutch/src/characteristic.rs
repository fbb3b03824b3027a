//! The clutch characteristic: from throwout-bearing position to transmissible torque
//! (paper (7)–(12), (16); docs/model.md §1).
//!
//! ```text
//!   Fn(x, z)  = Fn0(w) − ρB Fto(x, z)                      (10), Fto from the spring, z hysteresis
//!   x̄        = smallest x with Fn(x, −1) ≤ 0                (kiss point on the closing branch)
//!   F̃n(x, z) = max(Fn(x, z), 0) for x < x̄, 0 for x ≥ x̄   (11)
//!   Tf        = faces · µ · Rµ(F̃n) · F̃n                    (12), (16)
//!   capacity  = faces · µs · Rµ(F̃n) · F̃n                   (static friction, for lock-up)
//! ```
//!
//! The cut-off at the closing-branch kiss point x̄ (the largest of the kiss points, since the
//! closing branch is the lower one) makes the plate stay lifted where the spring's load falls past
//! its peak and `Fn0 − ρB Fto` would turn positive again. For states z > −1 the smaller kiss point
//! of that state is found by the `max(·, 0)` itself wherever the branches rise up to x̄, so (11)
//! holds exactly for every state on such springs.
//!
//! [`Clutch::position_for_torque`] inverts the map on a given hysteresis state in its two
//! one-dimensional stages, torque → clamp load (the pad) and clamp load → position (the spring):
//! each is tabulated once per clutch (cubic Hermite on exact values and slopes, 64 intervals) —
//! the load as F̃n/T over the torque, so its relative error holds down to small torques; the
//! position over the spring's mid-line load, read back with one Newton step on the spring's cubic —
//! and used only where a check at every interval midpoint shows it exact to 1e-10 (the load,
//! relative) or 1e-10 of x̄ (the position), and, for the position, where the mid line rises
//! over all of [0, x̄] so that the root is unique; otherwise (and always for a measured spring
//! table, whose load is not m(x)(1 + k z)) a warm-started, safeguarded Newton solve.

use serde::{Deserialize, Serialize};

use crate::ParamError;
use crate::belleville::{Spring, SpringModel};
use crate::error::sig;
use crate::friction::{FrictionModel, Pad};
use crate::hermite::HermiteTable;

/// Every parameter of the static characteristic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClutchParams {
    /// Pad geometry and first contact.
    pub pad: Pad,
    /// Friction model used by the simulation.
    pub model: FrictionModel,
    /// Dynamic (slipping) friction coefficient µ \[-\]. Default 0.28 (Table I).
    pub mu: f64,
    /// Static friction coefficient µs \[-\]: lock-up capacity and (7). Default 0.28 (Table I, µ = µs).
    pub mu_s: f64,
    /// Load-constant lever ratio ρB \[-\] of (10). Default 1.1 (Table I).
    pub rho_b: f64,
    /// Pre-charge Fn0 of the new clutch \[N\], (8)/(10). Default 3000 (Table I).
    pub fn0: f64,
    /// Belleville spring, hysteresis and wear.
    pub spring: Spring,
}

impl Default for ClutchParams {
    fn default() -> Self {
        ClutchParams {
            pad: Pad::default(),
            model: FrictionModel::PAPER,
            mu: 0.28,
            mu_s: 0.28,
            rho_b: 1.1,
            fn0: 3000.0,
            spring: Spring::default(),
        }
    }
}

/// Where an inverse [`Clutch::position_for_torque_from`] ended: its torque \[N m\], load \[N\] and
/// dF̃n/dT \[N/(N m)\], bearing load \[N\], position \[m\] and dx/dFto \[m/N\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseStart {
    torque: f64,
    load: f64,
    load_rate: f64,
    bearing: f64,
    x: f64,
    x_rate: f64,
}

/// The warm start of a sequence of inverses (empty: a cold start).
pub type WarmStart = std::cell::Cell<Option<InverseStart>>;

/// A checked clutch: parameters plus the quantities derived once (pre-charge at the current wear,
/// kiss point).
#[derive(Clone, Debug)]
pub struct Clutch {
    params: ClutchParams,
    spring: SpringModel,
    /// Fn0(w) \[N\].
    fn0_w: f64,
    /// Closing-branch kiss point x̄ \[m\].
    kiss: f64,
    /// The tabulated inverse, built at the first [`Clutch::position_for_torque_from`] (only a
    /// controller's nominal clutch is inverted in a launch); clones share what is built.
    tables: std::sync::OnceLock<InverseTables>,
}

/// Intervals of each table of the inverse: the load table's verified relative error is then
/// ≈ 1e-11 for the paper's clutch; the position table's (≈ 1e-8 of x̄ near the spring's peak for a
/// worn clutch) is squared by the Newton step that follows each look-up, to rounding level. 64
/// keeps the build (2 × 65 nodes and 2 × 64 checks, each an exact solve) small beside a launch.
const TABLE_INTERVALS: usize = 64;

/// Largest error a table may show at its interval midpoints, relative to its range (F̂ for the
/// load, x̄ for the position); a table that misses it is not used (Newton instead).
const TABLE_TOL: f64 = 1e-10;

/// Newton's relative stopping step for the tables' nodes and checks: the solves converge to
/// rounding (quadratically, so the root is exact to about the square of this).
const EXACT_STEP: f64 = 1e-12;

/// The two one-dimensional stages of the inverse characteristic, tabulated (cubic Hermite on
/// exact values and slopes) and verified at every interval midpoint against the exact solve.
#[derive(Clone, Debug)]
struct InverseTables {
    /// Slipping torque at full contact Tf(F̂) \[N m\]: above it F̃n = T / k_full exactly.
    t_full: f64,
    /// faces µ Rµ(F̂) \[m\].
    k_full: f64,
    /// F̃n/T = 1/(faces µ Rµ(F̃n(T))) \[1/m\] on [0, t_full], if verified: F̃n = T · this, so the
    /// table's relative error is that of F̃n, down to the smallest torque.
    load: Option<HermiteTable>,
    /// For a spring with Fto(x, z) = m(x) (1 + k z) (the diaphragm): x(m) \[m\] on
    /// [m(0), m(x̄)] and k, if verified.
    mid: Option<(HermiteTable, f64)>,
}

/// Scan resolution for the kiss point before bisection.
const KISS_SCAN: usize = 4000;

impl Clutch {
    /// Validates the parameters and finds the kiss point. Field names in errors are the
    /// [`ClutchParams`] field paths (`pad.r0`, `spring.hysteresis.width`, ...).
    pub fn new(params: ClutchParams) -> Result<Clutch, ParamError> {
        params.pad.validate().map_err(|e| e.within("pad"))?;
        for (field, v) in [("mu", params.mu), ("mu_s", params.mu_s)] {
            if !(v > 0.0 && v < 1.0) {
                return Err(ParamError::new(field, v, "must lie in (0, 1)"));
            }
        }
        ParamError::positive("rho_b", params.rho_b)?;
        ParamError::positive("fn0", params.fn0)?;
        let spring = SpringModel::new(params.spring.clone()).map_err(|e| e.within("spring"))?;
        let fn0_w = params.fn0 * spring.precharge_ratio();
        let mut clutch = Clutch { params, spring, fn0_w, kiss: 0.0, tables: std::sync::OnceLock::new() };
        clutch.kiss = clutch.find_kiss()?;
        Ok(clutch)
    }

    fn find_kiss(&self) -> Result<f64, ParamError> {
        let fn_at = |x: f64| self.fn0_w - self.params.rho_b * self.spring.bearing_load(x, -1.0);
        // The messages give both sides of the rule, and the pre-charge Fn0 that would meet it at
        // this wear (Fn0(w) = Fn0 × the spring's load ratio at w).
        let ratio = self.fn0_w / self.params.fn0;
        if fn_at(0.0) <= 0.0 {
            let load = self.params.rho_b * self.spring.bearing_load(0.0, -1.0);
            return Err(ParamError::new(
                "fn0",
                self.params.fn0,
                &format!(
                    "the clutch is open at x = 0: rho_b * bearing load at x = 0 = {} N must be below the worn pre-charge Fn0(w) = {} N (fn0 × {} at this wear): fn0 must exceed {} N here",
                    sig(load),
                    sig(self.fn0_w),
                    sig(ratio),
                    sig(load / ratio)
                ),
            ));
        }
        let stroke = self.spring.stroke();
        let at = |i: usize| stroke * i as f64 / KISS_SCAN as f64;
        let bisect = |mut lo: f64, mut hi: f64| {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if fn_at(mid) <= 0.0 { hi = mid } else { lo = mid }
            }
            hi
        };
        // The kiss point is the bisection of the first scan cell [x_(i−1), x_i] with
        // fn_at(x_i) <= 0. Over the scan points up to `steep`, where the diaphragm's closing load
        // rises by more than 1e-6 Fn0(w) a cell (ρB (1 − k) dm/dx Δx, against rounding errors of
        // ~1e-13 Fn0(w)), that test is monotone in i, so bisection over the indices finds the
        // scan's first cell, bit for bit, in ~12 evaluations instead of up to 4000. Beyond it
        // (the load's hump, a measured table) the scan goes on point by point.
        let mut start = 1;
        if let Some(k) = self.spring.band_ratio().filter(|k| *k < 1.0) {
            let rate = 1e-6 * self.fn0_w / (self.params.rho_b * (1.0 - k) * (stroke / KISS_SCAN as f64));
            let steep_to = |i: usize| self.spring.mid_line_rises_at_least(0.0, at(i), rate);
            let (mut ok, mut bad) = (0, KISS_SCAN + 1);
            while bad - ok > 1 {
                let mid = (ok + bad) / 2;
                if steep_to(mid) { ok = mid } else { bad = mid }
            }
            let steep = ok;
            if steep > 0 && fn_at(at(steep)) <= 0.0 {
                // fn_at(x_0) > 0 (checked above) and fn_at(x_steep) <= 0.
                let (mut pos, mut neg) = (0, steep);
                while neg - pos > 1 {
                    let mid = (pos + neg) / 2;
                    if fn_at(at(mid)) <= 0.0 { neg = mid } else { pos = mid }
                }
                return Ok(bisect(at(pos), at(neg)));
            }
            start = steep + 1;
        }
        let mut lo = at(start - 1);
        for i in start..=KISS_SCAN {
            let hi = at(i);
            if fn_at(hi) <= 0.0 {
                return Ok(bisect(lo, hi));
            }
            lo = hi;
        }
        let peak = (0..=KISS_SCAN)
            .map(|i| self.params.rho_b * self.spring.bearing_load(stroke * i as f64 / KISS_SCAN as f64, -1.0))
            .fold(f64::NEG_INFINITY, f64::max);
        Err(ParamError::new(
            "fn0",
            self.params.fn0,
            &format!(
                "the spring never opens the clutch: rho_b * peak bearing load (closing branch) = {} N must exceed the worn pre-charge Fn0(w) = {} N (fn0 × {} at this wear): fn0 must be below {} N here, or the wear, hysteresis or bearing load changed",
                sig(peak),
                sig(self.fn0_w),
                sig(ratio),
                sig(peak / ratio)
            ),
        ))
    }

    /// The parameters.
    pub fn params(&self) -> &ClutchParams {
        &self.params
    }

    /// The checked spring.
    pub fn spring(&self) -> &SpringModel {
        &self.spring
    }

    /// Pre-charge at the current wear Fn0(w) \[N\].
    pub fn precharge(&self) -> f64 {
        self.fn0_w
    }

    /// Kiss point x̄ on the closing branch \[m\].
    pub fn kiss_point(&self) -> f64 {
        self.kiss
    }

    /// Bearing load Fto(x, z) \[N\].
    pub fn bearing_load(&self, x: f64, z: f64) -> f64 {
        self.spring.bearing_load(x, z)
    }

    /// Clamp load (10) `Fn0(w) − ρB Fto(x, z)` \[N\], before the cut-off of (11).
    pub fn clamp_load_raw(&self, x: f64, z: f64) -> f64 {
        self.fn0_w - self.params.rho_b * self.spring.bearing_load(x, z)
    }

    /// Effective clamp load F̃n (11) \[N\].
    pub fn clamp_load(&self, x: f64, z: f64) -> f64 {
        if x >= self.kiss {
            return 0.0;
        }
        self.clamp_load_raw(x, z).max(0.0)
    }

    /// Torque (12) with friction coefficient `mu` and friction model `model` \[N m\].
    pub fn torque_with(&self, model: FrictionModel, mu: f64, x: f64, z: f64) -> f64 {
        self.params.pad.torque(model, mu, self.clamp_load(x, z))
    }

    /// Slipping torque Tf(x, z) with the dynamic µ and the clutch's friction model \[N m\].
    /// Always inlined, [`Clutch::torque_with`] staying a call: the fewest instructions a launch
    /// of the choices measured (inlining `torque_with` too costs 3 % more; BENCHMARKS.md).
    #[inline(always)]
    pub fn torque(&self, x: f64, z: f64) -> f64 {
        self.torque_with(self.params.model, self.params.mu, x, z)
    }

    /// dTf/dt \[N m/s\] along a path with velocities (ẋ, ż) \[m/s, 1/s\] through (x, z), exactly:
    /// `(dTf/dF̃n) · (−ρB) (∂Fto/∂x ẋ + d(x) ż)` where the clamp load transmits (F̃n > 0), 0 where
    /// it does not. At a cut-off it is the transmitting side's value wherever F̃n > 0, however
    /// small, so the jerk's jump at first contact is seen in full at the event; at F̂ the slope of
    /// the contact evolution's side below it.
    pub fn torque_rate(&self, x: f64, z: f64, dx: f64, dz: f64) -> f64 {
        let f = self.clamp_load(x, z);
        if f <= 0.0 {
            return 0.0;
        }
        let p = &self.params;
        let (_, dfto_dx) = self.spring.bearing_load_and_slope(x, z);
        let (_, half_band) = self.spring.mid_and_half_band(x);
        let (r, dr) = p.pad.friction_radius_and_slope_below_full(p.model, f.min(p.pad.f_full));
        let dr = if f >= p.pad.f_full { 0.0 } else { dr };
        p.pad.faces * p.mu * (r + f * dr) * -p.rho_b * (dfto_dx * dx + half_band * dz)
    }

    /// Static capacity with µs (lock-up holds while |holding torque| ≤ this) \[N m\].
    pub fn capacity(&self, x: f64, z: f64) -> f64 {
        self.torque_with(self.params.model, self.params.mu_s, x, z)
    }

    /// Maximum transmissible torque (7) `faces µs Rm Fn0(w)` \[N m\].
    pub fn max_torque(&self) -> f64 {
        self.params.pad.max_torque(self.params.mu_s, self.fn0_w)
    }

    /// Full-contact position x̂ \[m\] of (20c) on state z: the largest x where F̃n ≥ F̂, or None when
    /// even x = 0 gives less than F̂.
    pub fn full_contact_position(&self, z: f64) -> Option<f64> {
        let f_full = self.params.pad.f_full;
        (self.clamp_load(0.0, z) >= f_full)
            .then(|| self.position_for_load(f_full, z, None, crate::newton::NEWTON_STEP).0)
    }

    /// Position x \[m\] whose slipping torque on state z equals `torque` \[N m\]: the inverse of
    /// [`Clutch::torque`], clipped to [0, x̄]: `torque ≤ 0` gives the lift-off position of state z
    /// ([`Clutch::lift_off_position`]; x̄ on the closing branch), the limit of the inverse as the
    /// torque falls to 0, so that a command passing through zero moves the actuator continuously;
    /// a torque above Tf(0, z) gives 0.
    ///
    /// The torque depends on (x, z) only through the clamp load, so the inverse is two
    /// one-dimensional ones: the load F̃n of the torque
    /// ([`Pad::load_for_torque`](crate::Pad::load_for_torque)), then the position of the bearing
    /// load (Fn0(w) − F̃n)/ρB on the spring; each from its table and one Newton step where the
    /// table is verified (see the module docs), by safeguarded Newton otherwise.
    pub fn position_for_torque(&self, torque: f64, z: f64) -> f64 {
        self.position_for_torque_from(torque, z, &std::cell::Cell::new(None))
    }

    /// [`Clutch::position_for_torque`] starting its Newton iterations where an earlier call
    /// ended, and leaving this call's end there. The first guesses are the earlier solutions moved
    /// along their tangents (load by dF̃n/dT, position by dx/dFto), so along a trajectory each
    /// solve takes one or two iterations. The result is the same root to the solver's tolerance
    /// whatever the start.
    pub fn position_for_torque_from(&self, torque: f64, z: f64, warm: &WarmStart) -> f64 {
        let p = &self.params;
        if torque <= 0.0 {
            return self.lift_off_position_from(z, warm.get().map(|w| w.x));
        }
        let tables = self.tables.get_or_init(|| self.tabulate());
        // (F̃n, dF̃n/dT): the rate only predicts the next Newton solve, which the table needs not.
        let (f, load_rate) = match &tables.load {
            _ if torque >= tables.t_full => (torque / tables.k_full, 1.0 / tables.k_full),
            Some(t) => (torque * t.eval(torque), 0.0),
            None => {
                let guess = warm.get().map(|w| w.load + (torque - w.torque) * w.load_rate);
                p.pad.load_and_rate_for_torque(p.model, p.mu, torque, guess, crate::newton::NEWTON_STEP)
            }
        };
        // F̃n(0, z) from the spring's cached load at x = 0 (the kiss point is > 0).
        if f >= (self.fn0_w - p.rho_b * self.spring.bearing_load_at_zero(z)).max(0.0) {
            return 0.0;
        }
        let bearing = (self.fn0_w - f) / p.rho_b;
        if let Some((t, k)) = &tables.mid {
            // m(x) = Fto / (1 + k z), inside [m(0), m(x̄)] here: F̃n < F̃n(0, z) and F̃n > 0.
            return self.mid_inverse(t, bearing / (1.0 + k * z));
        }
        let guess = warm.get().map(|w| w.x + (bearing - w.bearing) * w.x_rate);
        let (x, x_rate) = self.position_for_load(f, z, guess, crate::newton::NEWTON_STEP);
        // A rate from a degenerate last Newton point (exact hit, bisection exit) is not a tangent:
        // predict with the last solution alone then.
        let tangent = |r: f64| if r.is_finite() { r } else { 0.0 };
        let (load_rate, x_rate) = (tangent(load_rate), tangent(x_rate));
        warm.set(Some(InverseStart { torque, load: f, load_rate, bearing, x, x_rate }));
        x
    }

    /// x with m(x) = `m` from the mid-line table and one Newton step on m itself: the table's
    /// error e becomes ≈ (m''/2m') e², rounding level (the table alone loses accuracy where m
    /// flattens towards the spring's peak, near x̄ for a worn clutch with a wide band).
    fn mid_inverse(&self, table: &HermiteTable, m: f64) -> f64 {
        let x = table.eval(m);
        let (mx, slope) = self.spring.bearing_load_and_slope(x, 0.0);
        (x - (mx - m) / slope).clamp(0.0, self.kiss)
    }

    /// Builds the tables of the inverse and keeps each one only if its error at every interval
    /// midpoint (where a cubic Hermite interpolant's error peaks) is within [`TABLE_TOL`] of its
    /// range.
    fn tabulate(&self) -> InverseTables {
        let p = &self.params;
        let (pad, f_full) = (&p.pad, p.pad.f_full);
        let c = pad.faces * p.mu;
        let k_full = c * pad.friction_radius(p.model, f_full);
        let t_full = k_full * f_full;
        let load_at = |t: f64| {
            if t >= t_full {
                f_full
            } else {
                pad.load_and_rate_for_torque(p.model, p.mu, t, None, EXACT_STEP).0
            }
        };
        // g(T) = F̃n/T = 1/(c R(F̃n)): g' = −R'(F̃n) F̃n'(T) / (c R²), F̃n'(T) = 1/(c (R + F̃n R')).
        let load = HermiteTable::new(0.0, t_full, TABLE_INTERVALS, |t| {
            let f = load_at(t);
            let (r, dr) = pad.friction_radius_and_slope_below_full(p.model, f);
            (1.0 / (c * r), -dr / (c * r * r * c * (r + f * dr)))
        });
        let dt = t_full / TABLE_INTERVALS as f64;
        let load_ok = (0..TABLE_INTERVALS).all(|i| {
            let t = dt * (i as f64 + 0.5);
            let f = load_at(t);
            (t * load.eval(t) - f).abs() <= TABLE_TOL * f
        });
        let mid = self.spring.band_ratio().and_then(|k| {
            // On z = 0 the bearing load is the mid line m(x).
            let (m0, m1) = (self.spring.bearing_load(0.0, 0.0), self.spring.bearing_load(self.kiss, 0.0));
            let x_at = |m: f64| self.position_for_load(self.fn0_w - p.rho_b * m, 0.0, None, EXACT_STEP);
            let table = HermiteTable::new(m0, m1, TABLE_INTERVALS, |m| {
                let x = x_at(m).0;
                (x, 1.0 / self.spring.bearing_load_and_slope(x, 0.0).1)
            });
            let dm = (m1 - m0) / TABLE_INTERVALS as f64;
            let ok = m1 > m0
                && self.spring.mid_line_rises(0.0, self.kiss)
                && (0..TABLE_INTERVALS).all(|i| {
                    let m = m0 + dm * (i as f64 + 0.5);
                    (self.mid_inverse(&table, m) - x_at(m).0).abs() <= TABLE_TOL * self.kiss
                });
            ok.then_some((table, k))
        });
        InverseTables { t_full, k_full, load: load_ok.then_some(load), mid }
    }

    /// Builds the inverse's tables now, if not built yet (the first inverse would), and says
    /// which are in use (load, position). A clutch cloned afterwards shares them: build them once
    /// on a template that many launches clone.
    pub fn tabulate_inverse(&self) -> (bool, bool) {
        let t = self.tables.get_or_init(|| self.tabulate());
        (t.load.is_some(), t.mid.is_some())
    }

    /// Lift-off position on state z \[m\]: the smallest x in [0, x̄] where the raw clamp load (10)
    /// vanishes, so no torque is transmitted from there to x̄. It is x̄ on the closing branch
    /// (z = −1), earlier on the others (their bearing load is higher), and 0 when the clutch is
    /// already open at x = 0 on state z.
    pub fn lift_off_position(&self, z: f64) -> f64 {
        self.lift_off_position_from(z, None)
    }

    fn lift_off_position_from(&self, z: f64, guess: Option<f64>) -> f64 {
        if z <= -1.0 {
            return self.kiss;
        }
        let target = self.fn0_w / self.params.rho_b;
        if self.spring.bearing_load_at_zero(z) >= target {
            return 0.0;
        }
        // A measured table whose branches cross between rows can put state z below the closing
        // branch at x̄: no lift-off before x̄ then.
        if self.spring.bearing_load(self.kiss, z) < target {
            return self.kiss;
        }
        self.position_for_load(0.0, z, guess, crate::newton::NEWTON_STEP).0
    }

    /// The smallest position in [0, x̄] with clamp load `f` \[N\] on state z (0 ≤ f < F̃n(0, z)),
    /// and dx/dFto there \[m/N\].
    fn position_for_load(&self, f: f64, z: f64, guess: Option<f64>, step_tol: f64) -> (f64, f64) {
        let target = (self.fn0_w - f) / self.params.rho_b;
        let g = |x: f64| {
            let (l, dl) = self.spring.bearing_load_and_slope(x, z);
            (l - target, dl)
        };
        // First guess: the secant between x = 0 and the kiss point of the closing branch.
        let l0 = self.spring.bearing_load_at_zero(z);
        let lk = self.fn0_w / self.params.rho_b;
        let guess = guess.unwrap_or(self.kiss * ((target - l0) / (lk - l0)).clamp(0.0, 1.0));
        let (x, slope) = crate::newton::newton_bracketed(g, 0.0, self.kiss, guess, step_tol * self.kiss);
        (x, 1.0 / slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belleville::{Bearing, Hysteresis, Interp, Table, Wear};
    use crate::friction::{ContactEvolution, PressureModel};
    use approx::assert_relative_eq;

    fn all_models() -> Vec<FrictionModel> {
        let mut v = vec![
            FrictionModel { pressure: PressureModel::UniformPressure, contact: ContactEvolution::Classical },
            FrictionModel { pressure: PressureModel::UniformWear, contact: ContactEvolution::Classical },
        ];
        for contact in ContactEvolution::CONTACT {
            for pressure in
                [PressureModel::UniformPressure, PressureModel::UniformWear, PressureModel::Parabolic]
            {
                v.push(FrictionModel { pressure, contact });
            }
        }
        v
    }

    /// The kiss point as the plain scan finds it: the first of KISS_SCAN points with a closed
    /// clamp load, then bisection.
    fn scanned_kiss(c: &Clutch) -> f64 {
        let f = |x: f64| c.precharge() - c.params().rho_b * c.spring().bearing_load(x, -1.0);
        let stroke = c.spring().stroke();
        let mut lo = 0.0;
        for i in 1..=KISS_SCAN {
            let mut hi = stroke * i as f64 / KISS_SCAN as f64;
            if f(hi) <= 0.0 {
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if f(mid) <= 0.0 { hi = mid } else { lo = mid }
                }
                return hi;
            }
            lo = hi;
        }
        f64::NAN
    }

    /// Random diaphragms (geometry, pre-charge, hysteresis, wear and a release shift of either
    /// sign), and pre-charges placed just under the load's hump, where the closing load meets
    /// Fn0(w)/ρB only in a window of 1e-4 N to 10 N: the kiss point is the plain scan's, bit for bit.
    #[test]
    fn the_kiss_point_is_the_plain_scans_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut checked, mut near_peak) = (0, 0);
        for trial in 0..3000 {
            let mut p = ClutchParams::default();
            let d = &mut p.spring.diaphragm;
            d.thickness *= rng.random_range(0.7..1.3);
            d.cone_height *= rng.random_range(0.6..1.4);
            d.finger_ratio *= rng.random_range(0.8..1.2);
            d.band = rng.random_range(0.0..0.3);
            p.spring.hysteresis.width = rng.random_range(0.0..1.0);
            p.spring.wear.wear = rng.random_range(0.0..1.5e-3);
            p.spring.wear.bearing_shift_ratio = rng.random_range(-1.0..1.0);
            p.rho_b = rng.random_range(0.9..1.3);
            p.fn0 = rng.random_range(500.0..6000.0);
            if trial % 3 == 0 {
                // Just under the hump of the closing load: Fn0(w) = ρB max Fto(x, −1) − δ.
                let Ok(c) = Clutch::new(p.clone()) else { continue };
                let stroke = c.spring().stroke();
                let peak = (0..=40_000)
                    .map(|i| c.spring().bearing_load(stroke * i as f64 / 40_000.0, -1.0))
                    .fold(f64::NEG_INFINITY, f64::max);
                let ratio = c.precharge() / p.fn0;
                let delta = 10f64.powf(rng.random_range(-4.0..1.0));
                p.fn0 = (p.rho_b * peak - delta) / ratio;
                near_peak += 1;
            }
            let Ok(c) = Clutch::new(p.clone()) else { continue };
            assert_eq!(c.kiss_point().to_bits(), scanned_kiss(&c).to_bits(), "trial {trial}: {p:?}");
            checked += 1;
        }
        assert!(checked > 1500 && near_peak > 500, "{checked} {near_peak}");
    }

    fn measured() -> ClutchParams {
        let mut p = ClutchParams::default();
        p.spring.bearing = Bearing::Table(Table {
            x: vec![0.0, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3, 6e-3],
            closing: vec![0.0, 1300.0, 2300.0, 3000.0, 3300.0, 3100.0, 2500.0],
            opening: vec![150.0, 1500.0, 2600.0, 3300.0, 3600.0, 3350.0, 2700.0],
            interp: Interp::MonotoneCubic,
        });
        p
    }

    #[test]
    fn kiss_point_is_where_the_clamp_load_vanishes() {
        for p in [ClutchParams::default(), measured()] {
            let c = Clutch::new(p).unwrap();
            let k = c.kiss_point();
            assert!(k > 0.0);
            assert!(c.clamp_load_raw(k, -1.0).abs() < 1e-9 * c.precharge());
            assert!(c.clamp_load(k * (1.0 - 1e-6), -1.0) > 0.0);
            assert_eq!(c.clamp_load(k, -1.0), 0.0);
            // Beyond the kiss point the plate stays lifted, whatever the spring does.
            for i in 0..100 {
                assert_eq!(c.torque(k + i as f64 * 1e-4, -1.0), 0.0);
            }
            assert_relative_eq!(c.clamp_load(0.0, -1.0), c.precharge() - 1.1 * c.bearing_load(0.0, -1.0));
        }
    }

    #[test]
    fn torque_is_monotone_in_position_and_below_capacity() {
        for p in [ClutchParams::default(), measured()] {
            for model in all_models() {
                let c = Clutch::new(ClutchParams { model, mu: 0.25, ..p.clone() }).unwrap();
                let mut prev = f64::INFINITY;
                for i in 0..=2000 {
                    let x = c.kiss_point() * 1.2 * i as f64 / 2000.0;
                    let t = c.torque(x, -1.0);
                    assert!(t >= 0.0 && t <= prev, "{model:?} x={x}: {t} after {prev}");
                    assert!(t <= c.capacity(x, -1.0));
                    prev = t;
                }
            }
        }
    }

    /// The tabulated inverse against bisection on the forward map (200 halvings: exact to
    /// rounding), for every friction model, springs new and worn, bands narrow to wide: within
    /// 1e-13 m (≈ 5e-11 of x̄; measured 1e-14) wherever the tables are used, and they are used for the
    /// paper's clutch. A table that fails its own midpoint check is not used (the exact Newton
    /// solve is), so the bound holds whatever the parameters.
    #[test]
    fn tabulated_inverse_matches_bisection() {
        let mut worst = 0.0f64;
        assert_eq!(Clutch::new(ClutchParams::default()).unwrap().tabulate_inverse(), (true, true));
        // A worn clutch with a shifted bearing and a very wide band: its mid line dips inside
        // [0, x̄], so a load has several positions and the position table is not used (it returned
        // a later root than the smallest one before this check).
        let mut p = ClutchParams::default();
        p.spring.wear.wear = 0.5 * p.spring.wear.installed_fraction * p.spring.diaphragm.cone_height;
        p.spring.wear.bearing_shift_ratio = 1.0;
        p.spring.hysteresis.width = 4.0;
        assert_eq!(Clutch::new(p).unwrap().tabulate_inverse(), (true, false));
        for model in all_models() {
            for (wear, width) in [(0.0, 0.5), (0.0, 1.0), (0.0015, 1.0), (0.0015, 2.0)] {
                let mut p = ClutchParams { model, ..ClutchParams::default() };
                p.spring.wear.wear = wear;
                p.spring.hysteresis.width = width;
                let c = Clutch::new(p).unwrap();
                let used = c.tabulate_inverse();
                for z in [-1.0, -0.4, 0.0, 0.6, 1.0] {
                    let t0 = c.torque(0.0, z);
                    for i in 1..400 {
                        let t = t0 * (i as f64 - 0.31) / 400.0;
                        let (mut lo, mut hi) = (0.0, c.kiss_point());
                        for _ in 0..200 {
                            let m = 0.5 * (lo + hi);
                            if c.torque(m, z) > t { lo = m } else { hi = m }
                        }
                        let err = (c.position_for_torque(t, z) - 0.5 * (lo + hi)).abs();
                        assert!(
                            err <= 1e-13,
                            "{model:?} wear {wear} width {width} z {z} T {t}: {err:e} {used:?}"
                        );
                        worst = worst.max(err);
                    }
                }
            }
        }
        println!("tabulated inverse: worst error {worst:.2e} m");
    }

    /// The exact directional derivative against central differences of Tf inside the
    /// transmitting region (below and above full contact, every friction model, a moving z), 0
    /// where open, and just past the kiss point the transmitting side's value (a forward
    /// difference), not the half of it a central difference across the cut-off gives.
    #[test]
    fn torque_rate_is_the_directional_derivative() {
        for model in all_models() {
            let c = Clutch::new(ClutchParams { model, ..ClutchParams::default() }).unwrap();
            let (dx, dz) = (-2e-3, 0.7);
            for i in 1..40 {
                let x = c.kiss_point() * i as f64 / 40.0;
                let z = -0.6;
                let h = 1e-8;
                let fd = (c.torque(x + h * dx, z + h * dz) - c.torque(x - h * dx, z - h * dz)) / (2.0 * h);
                let rate = c.torque_rate(x, z, dx, dz);
                assert!((rate - fd).abs() <= 1e-5 * fd.abs().max(1.0), "{model:?} x {x}: {rate} vs {fd}");
            }
            assert_eq!(c.torque_rate(c.kiss_point() * 1.01, -1.0, dx, dz), 0.0);
            let x = c.kiss_point() * (1.0 - 1e-9);
            let h = 1e-10;
            let forward = (c.torque(x + h * dx, -1.0) - c.torque(x, -1.0)) / h;
            let rate = c.torque_rate(x, -1.0, dx, 0.0);
            assert!((rate - forward).abs() <= 1e-3 * forward.abs(), "{model:?}: {rate} vs {forward}");
        }
    }

    #[test]
    fn inverse_round_trip_to_1e_9() {
        for p in [ClutchParams::default(), measured()] {
            for model in all_models() {
                let c = Clutch::new(ClutchParams { model, ..p.clone() }).unwrap();
                for z in [-1.0, 0.0, 0.7] {
                    let t0 = c.torque(0.0, z);
                    for i in 1..200 {
                        let t = t0 * i as f64 / 200.0;
                        let x = c.position_for_torque(t, z);
                        assert!((c.torque(x, z) - t).abs() <= 1e-9 * t, "{model:?} z={z} T={t}");
                    }
                    // and from position to torque and back where strictly monotone
                    for i in 1..100 {
                        let x = c.kiss_point() * i as f64 / 100.0;
                        let t = c.torque(x, z);
                        if t > 0.0 {
                            let x2 = c.position_for_torque(t, z);
                            assert!((c.torque(x2, z) - t).abs() <= 1e-9 * t);
                        }
                    }
                    // Zero torque: the lift-off position, where the inverse of small torques ends.
                    let x0 = c.position_for_torque(0.0, z);
                    assert_eq!(c.position_for_torque(-5.0, z), x0);
                    if z == -1.0 {
                        assert_eq!(x0, c.kiss_point());
                    } else {
                        assert!(x0 < c.kiss_point());
                    }
                    assert!(c.clamp_load_raw(x0, z).abs() <= 1e-9 * c.precharge(), "{model:?} z={z}");
                    let x_small = c.position_for_torque(1e-9 * t0, z);
                    assert!(x_small < x0 && x0 - x_small <= 1e-6 * c.kiss_point(), "{x_small} {x0}");
                    assert_eq!(c.position_for_torque(2.0 * t0, z), 0.0);
                }
            }
        }
    }

    #[test]
    fn full_contact_load_is_reached_at_the_full_contact_position() {
        let c = Clutch::new(ClutchParams::default()).unwrap();
        let xh = c.full_contact_position(-1.0).unwrap();
        assert!(xh > 0.0 && xh < c.kiss_point());
        assert_relative_eq!(c.clamp_load(xh, -1.0), c.params().pad.f_full, max_relative = 1e-9);
        let p = &c.params().pad;
        assert_relative_eq!(p.inner_radius(ContactEvolution::Linear, c.clamp_load(xh * 0.99, -1.0)), p.r1);
    }

    #[test]
    fn closed_clutch_torque_is_the_maximum_transmissible_torque_for_uniform_wear() {
        let uw = FrictionModel { pressure: PressureModel::UniformWear, contact: ContactEvolution::Classical };
        let mut p = ClutchParams { model: uw, ..ClutchParams::default() };
        p.spring.hysteresis = Hysteresis { width: 0.0, ..Hysteresis::default() };
        let c = Clutch::new(p).unwrap();
        // The diaphragm bearing load is 0 at x = 0, so F̃n = Fn0 and (12) is (7).
        assert_relative_eq!(c.capacity(0.0, 0.0), c.max_torque(), max_relative = 1e-14);
        assert_relative_eq!(c.max_torque(), 2.0 * 0.28 * 0.091 * 3000.0, max_relative = 1e-14);
    }

    #[test]
    fn opening_branch_transmits_less_and_kisses_earlier() {
        let c = Clutch::new(ClutchParams::default()).unwrap();
        let x = 0.6 * c.kiss_point();
        assert!(c.torque(x, 1.0) < c.torque(x, 0.0) && c.torque(x, 0.0) < c.torque(x, -1.0));
        assert!(c.position_for_torque(100.0, 1.0) < c.position_for_torque(100.0, -1.0));
    }

    #[test]
    fn wear_moves_the_kiss_point_with_the_precharge() {
        let at = |w: f64| {
            let mut p = ClutchParams::default();
            p.spring.wear = Wear { wear: w, ..Wear::default() };
            Clutch::new(p).unwrap()
        };
        let (new, worn) = (at(0.0), at(0.6e-3));
        assert!(worn.precharge() > new.precharge());
        assert!(worn.kiss_point() > new.kiss_point());
    }

    #[test]
    fn errors_name_the_field() {
        let mut p = ClutchParams::default();
        p.pad.r0 = 0.2;
        assert_eq!(Clutch::new(p).unwrap_err().field, "pad.r0");
        let p = ClutchParams { mu: 1.2, ..ClutchParams::default() };
        assert_eq!(Clutch::new(p).unwrap_err().field, "mu");
        let p = ClutchParams { fn0: 9000.0, ..ClutchParams::default() };
        let e = Clutch::new(p).unwrap_err();
        assert!(e.rule.contains("never opens"), "{e}");
        let mut p = ClutchParams::default();
        p.spring.hysteresis.transition = 0.0;
        assert_eq!(Clutch::new(p).unwrap_err().field, "spring.hysteresis.transition");
    }
}
