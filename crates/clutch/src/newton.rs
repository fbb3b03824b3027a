//! Safeguarded Newton iteration for the inverse maps.

/// Relative Newton step below which the inverse maps stop \[-\]. Newton converges
/// quadratically, so the root returned after a step δ is within ≈ δ²/scale of the exact one:
/// 1e-6 of the range leaves an error near 1e-12 of it (the tests hold the torque to 1e-9), and
/// saves the confirming evaluation a tighter stop would need after a good warm start. (Should the
/// safeguard's bisection end the search instead, the bracket bounds the error by the same 1e-6.)
pub(crate) const NEWTON_STEP: f64 = 1e-6;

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
