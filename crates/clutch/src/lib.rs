//! # clutch — dry-clutch torque transmissibility and vehicle launch
//!
//! The model of Taglialatela Scafati, Vasca, Iannelli and Senatore, "Modeling torque
//! transmissibility for automotive dry clutch engagement" (ACC 2008), as stated in the project's
//! `MODEL.md`. Physics only: no I/O.
//!
//! From the throwout-bearing position x to the torque the clutch transmits:
//! 1. the Belleville spring gives the bearing load Fto(x, z) with hysteresis state z and wear w
//!    ([`belleville`]);
//! 2. the lever ratio turns it into the clamp load Fn = Fn0(w) − ρB Fto (10), cut at the kiss
//!    point (11) ([`characteristic`]);
//! 3. a pressure distribution on a contact annulus whose inner radius may follow the load gives the
//!    friction radius and the torque Tf = faces µ Rµ(F̃n) F̃n (12)–(24) ([`friction`]).
//!
//! Units are SI throughout: m, N, N m, rad/s, kg m².

pub mod belleville;
pub mod characteristic;
pub mod controller;
pub mod driveline;
pub mod friction;
pub mod launch;
pub mod ode;

pub use belleville::{Bearing, Diaphragm, Hysteresis, Interp, Spring, SpringModel, Table, Wear};
pub use characteristic::{Clutch, ClutchParams};
pub use controller::{Controller, Manoeuvre};
pub use driveline::{Driveline, DrivelineModel};
pub use friction::{ContactEvolution, FrictionModel, Pad, PressureModel};
pub use launch::{Launch, MetricInfo, Metrics, Mode, Outcome, Sample, Solver, Status};

/// A parameter that breaks a rule. `field` is the dotted path of the parameter inside the
/// parameter struct being checked (`pad.r0`, `spring.hysteresis.width`, ...).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {rule}")]
pub struct ParamError {
    /// Dotted path of the offending field.
    pub field: String,
    /// The value found.
    pub value: f64,
    /// The rule it breaks.
    pub rule: String,
}

impl ParamError {
    /// A new error for `field`.
    pub fn new(field: &str, value: f64, rule: &str) -> ParamError {
        ParamError { field: field.to_string(), value, rule: rule.to_string() }
    }

    /// Checks `value > 0` and finite.
    pub fn positive(field: &str, value: f64) -> Result<(), ParamError> {
        if value > 0.0 && value.is_finite() {
            Ok(())
        } else {
            Err(ParamError::new(field, value, "must be finite and > 0"))
        }
    }

    /// Prefixes the field path with the enclosing struct's field.
    pub fn within(mut self, parent: &str) -> ParamError {
        self.field = format!("{parent}.{}", self.field);
        self
    }
}

/// Relative Newton step below which the inverse maps stop \[-\]. Newton converges
/// quadratically, so the root returned after a step δ is within ≈ δ²/scale of the exact one:
/// 1e-6 of the range leaves an error near 1e-12 of it (the tests hold the torque to 1e-9), and
/// saves the confirming evaluation a tighter stop would need after a good warm start. (Should the
/// safeguard's bisection end the search instead, the bracket bounds the error by the same 1e-6.)
pub(crate) const NEWTON_STEP: f64 = 1e-6;

/// A smooth increasing map u(v) on [v0, v1] tabulated at n + 1 equally spaced nodes with its
/// exact values and slopes, read back by cubic Hermite interpolation: the error is at most
/// (Δv)⁴/384 · max |u''''| on each interval, so it falls 16-fold for each doubling of n. Used for
/// the controller's inverse characteristic, whose two stages are such maps (their error is
/// bounded and tested in `characteristic.rs`).
#[derive(Clone, Debug)]
pub(crate) struct HermiteTable {
    v0: f64,
    inv_dv: f64,
    /// Interval i's cubic in the local coordinate t ∈ [0, 1]: u = ((c3 t + c2) t + c1) t + c0.
    cubics: Vec<[f64; 4]>,
}

impl HermiteTable {
    /// Tabulates `node(v) = (u, du/dv)` at n + 1 nodes of [v0, v1] (n ≥ 1, v1 > v0).
    pub(crate) fn new(v0: f64, v1: f64, n: usize, node: impl FnMut(f64) -> (f64, f64)) -> HermiteTable {
        let dv = (v1 - v0) / n as f64;
        let nodes: Vec<(f64, f64)> =
            (0..=n).map(|i| if i == n { v1 } else { v0 + dv * i as f64 }).map(node).collect();
        let cubics = nodes
            .windows(2)
            .map(|w| {
                let ((u0, d0), (u1, d1)) = (w[0], w[1]);
                let (s0, s1) = (dv * d0, dv * d1);
                [u0, s0, 3.0 * (u1 - u0) - 2.0 * s0 - s1, 2.0 * (u0 - u1) + s0 + s1]
            })
            .collect();
        HermiteTable { v0, inv_dv: 1.0 / dv, cubics }
    }

    /// u(v) for v in [v0, v1] (outside, the end intervals' cubics extrapolate).
    pub(crate) fn eval(&self, v: f64) -> f64 {
        let s = (v - self.v0) * self.inv_dv;
        let i = (s.max(0.0) as usize).min(self.cubics.len() - 1);
        let t = s - i as f64;
        let [c0, c1, c2, c3] = self.cubics[i];
        ((c3 * t + c2) * t + c1) * t + c0
    }
}

/// Root of an increasing function on [lo, hi] that brackets it (f(lo) ≤ 0 ≤ f(hi)): Newton steps
/// on the exact derivative, bisection whenever a step would leave the bracket. Returns once a
/// Newton step is below `xtol` (the error is then of the order of its square) or the bracket is.
/// `f` returns (value, derivative); `x0` is the first guess (clamped into the bracket). Returns
/// the root and the derivative at the last point evaluated (a predictor for a nearby solve).
pub(crate) fn newton_bracketed(
    f: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    x0: f64,
    xtol: f64,
) -> (f64, f64) {
    let mut x = if x0 > lo && x0 < hi { x0 } else { 0.5 * (lo + hi) };
    let mut dv = f64::NAN;
    for _ in 0..200 {
        let v;
        (v, dv) = f(x);
        if v == 0.0 {
            return (x, dv);
        }
        if v < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = if dv > 0.0 { x - v / dv } else { f64::NAN };
        if newton > lo && newton < hi {
            if (newton - x).abs() <= xtol {
                return (newton, dv);
            }
            x = newton;
        } else {
            x = 0.5 * (lo + hi);
        }
        if hi - lo <= xtol {
            return (x, dv);
        }
    }
    (x, dv)
}
