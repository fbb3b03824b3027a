//! Cubic Hermite tables of smooth increasing maps.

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
        // The interval: ⌊s⌋ within [0, n − 1] (NaN gives 0); clamped as a float, so that the
        // conversion is the plain one to a signed integer.
        let i = s.clamp(0.0, (self.cubics.len() - 1) as f64) as i64 as usize;
        let t = s - i as f64;
        let [c0, c1, c2, c3] = self.cubics[i];
        ((c3 * t + c2) * t + c1) * t + c0
    }
}
