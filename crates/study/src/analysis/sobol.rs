//! Sobol' indices from the Saltelli design (`plan`: blocks of d + 2 runs, rows A, B, A_B^(i)).
//!
//! With f_A, f_B and f_ABi a block's values, centred by the mean f₀ of all f_A and f_B values
//! (centring changes no expectation and removes the estimators' sensitivity to a large mean):
//!
//! * V = the sample variance of the 2N values f_A, f_B;
//! * first order: V_i = (1/N) Σ f_B (f_ABi − f_A), S_i = V_i / V (Saltelli et al. 2010,
//!   Comput. Phys. Commun. 181, 259–270, Table 2 (b));
//! * total: V_Ti = (1/2N) Σ (f_A − f_ABi)², S_Ti = V_Ti / V (Jansen 1999, Comput. Phys. Commun.
//!   117, 35–43; Table 2 (f) of Saltelli et al. 2010);
//! * the interaction share 1 − Σ S_i: the part of the variance no parameter explains alone.
//!
//! Intervals: the same estimators on each replicate's blocks alone (block b belongs to replicate
//! b mod R), and the Student-t interval of the R replicate estimates around the pooled one
//! ([`super::intervals::replicate_interval`]). A metric's 2d indices are read together (which
//! parameter matters, which does not), so their intervals hold jointly: each at confidence
//! 1 − 0.05/(2d) (Bonferroni), so that all 2d cover at once with probability at least 95 %
//! (a single index's interval covers with 1 − 0.05/(2d)). The interaction share's interval is
//! a plain 95 % one.
//!
//! Failed runs: a block is used for a metric only if all its d + 2 runs defined the metric (did
//! not fail, and gave a finite value). The estimators need the same block in every row, so a
//! block with one failed run is dropped whole, and the indices describe the metric on the
//! blocks where it is defined. The number of dropped blocks is reported beside the indices (a
//! failure that depends on the parameters makes the indices conditional on not failing: the
//! report says how many blocks that is).

use std::collections::BTreeMap;

use serde::Serialize;

use super::intervals::replicate_interval;
use crate::exec::SampleResult;

/// An estimate with its 95 % interval (null when it cannot be computed).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate on all blocks.
    pub estimate: f64,
    /// Interval from the replicates: 95 %, or for an index the joint 95 % of its metric's
    /// indices ([`Indices::confidence`] each).
    pub ci95: Option<[f64; 2]>,
}

/// The Sobol' indices of one metric.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Indices {
    /// Blocks used (every run defined the metric).
    pub blocks: usize,
    /// Confidence of each index's interval: 1 − 0.05/(2d), so that the 2d hold jointly at 95 %.
    pub confidence: f64,
    /// Blocks dropped because a run failed or left the metric undefined.
    pub dropped: usize,
    /// The metric's variance V over the A and B rows.
    pub variance: f64,
    /// First-order index S_i of each parameter.
    pub first: BTreeMap<String, Estimate>,
    /// Total index S_Ti of each parameter.
    pub total: BTreeMap<String, Estimate>,
    /// 1 − Σ S_i.
    pub interaction: Estimate,
}

/// Point estimates of one set of blocks: (S_i for each i, S_Ti for each i, 1 − Σ S_i, V).
type Point = (Vec<f64>, Vec<f64>, f64, f64);

/// The estimators on blocks `rows` (each: f_A, f_B, f_AB1..f_ABd); None when fewer than two
/// blocks or the variance is zero.
fn point(rows: &[&[f64]], d: usize) -> Option<Point> {
    let n = rows.len();
    if n < 2 {
        return None;
    }
    // Values so large that their squares overflow are scaled by a power of two (exact; the
    // indices are ratios, the variance is scaled back).
    let s = super::stats::overflow_scale(rows.iter().flat_map(|r| r.iter().copied()));
    let scaled: Vec<Vec<f64>>;
    let rows: Vec<&[f64]> = if s == 1.0 {
        rows.to_vec()
    } else {
        scaled = rows.iter().map(|r| r.iter().map(|v| v * s).collect()).collect();
        scaled.iter().map(|r| r.as_slice()).collect()
    };
    let nf = n as f64;
    let f0 = rows.iter().map(|r| r[0] + r[1]).sum::<f64>() / (2.0 * nf);
    let v = rows.iter().map(|r| (r[0] - f0).powi(2) + (r[1] - f0).powi(2)).sum::<f64>() / (2.0 * nf - 1.0);
    if !(v > 0.0) {
        return None;
    }
    let mut first = Vec::with_capacity(d);
    let mut total = Vec::with_capacity(d);
    for i in 0..d {
        let vi = rows.iter().map(|r| (r[1] - f0) * (r[2 + i] - r[0])).sum::<f64>() / nf;
        let vti = rows.iter().map(|r| (r[0] - r[2 + i]).powi(2)).sum::<f64>() / (2.0 * nf);
        first.push(vi / v);
        total.push(vti / v);
    }
    let interaction = 1.0 - first.iter().sum::<f64>();
    Some((first, total, interaction, v / s / s))
}

/// The blocks of metric `m` in the results of a Saltelli run (every run, in index order): for
/// each block b, its values, or None when a run failed or left the metric undefined.
pub fn blocks(results: &[SampleResult], d: usize, m: usize) -> Vec<Option<Vec<f64>>> {
    results
        .chunks(d + 2)
        .map(|c| {
            (c.len() == d + 2 && c.iter().all(|r| !r.failed() && r.metrics[m].is_finite()))
                .then(|| c.iter().map(|r| r.metrics[m]).collect())
        })
        .collect()
}

/// The indices of the first `n` blocks of `blocks` (in block order), with intervals from
/// `replicates` replicates; None when no estimate exists (too few blocks, zero variance).
pub fn indices(blocks: &[Option<Vec<f64>>], n: usize, names: &[String], replicates: u64) -> Option<Indices> {
    let d = names.len();
    let used: Vec<(usize, &[f64])> =
        blocks[..n].iter().enumerate().filter_map(|(b, v)| v.as_deref().map(|v| (b, v))).collect();
    let all: Vec<&[f64]> = used.iter().map(|u| u.1).collect();
    let (first, total, inter, v) = point(&all, d)?;
    let reps: Vec<Option<Point>> = (0..replicates)
        .map(|r| {
            let rows: Vec<&[f64]> =
                used.iter().filter(|u| u.0 as u64 % replicates == r).map(|u| u.1).collect();
            point(&rows, d)
        })
        .collect();
    let joint = 1.0 - 0.05 / (2 * d) as f64;
    let interval = |pooled: f64, conf: f64, pick: &dyn Fn(&Point) -> f64| {
        let est: Vec<f64> = reps.iter().map(|p| p.as_ref().map_or(f64::NAN, pick)).collect();
        Estimate { estimate: pooled, ci95: replicate_interval(pooled, &est, conf) }
    };
    Some(Indices {
        blocks: used.len(),
        confidence: joint,
        dropped: n - used.len(),
        variance: v,
        first: names
            .iter()
            .enumerate()
            .map(|(i, p)| (p.clone(), interval(first[i], joint, &|q| q.0[i])))
            .collect(),
        total: names
            .iter()
            .enumerate()
            .map(|(i, p)| (p.clone(), interval(total[i], joint, &|q| q.1[i])))
            .collect(),
        interaction: interval(inter, 0.95, &|q| q.2),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_additive_model_by_hand() {
        // y = x1 + 2 x2 on four blocks with exact A/B pairs: the estimators by hand.
        // Rows (f_A, f_B, f_AB1, f_AB2) for A = (a1, a2), B = (b1, b2):
        let pts = [
            ((0.0, 1.0), (1.0, 0.0)),
            ((1.0, 1.0), (0.0, 0.0)),
            ((0.0, 0.0), (1.0, 1.0)),
            ((1.0, 0.0), (0.0, 1.0)),
        ];
        let f = |x1: f64, x2: f64| x1 + 2.0 * x2;
        let rows: Vec<Vec<f64>> = pts
            .iter()
            .map(|&((a1, a2), (b1, b2))| vec![f(a1, a2), f(b1, b2), f(b1, a2), f(a1, b2)])
            .collect();
        let refs: Vec<&[f64]> = rows.iter().map(|r| r.as_slice()).collect();
        let (s, st, inter, v) = point(&refs, 2).unwrap();
        assert!((v - 10.0 / 7.0).abs() < 1e-12);
        // f_A = 2, 3, 0, 1; f_B = 1, 0, 3, 2: f0 = 1.5, V = (Σ (f − 1.5)²) / 7 = 10 / 7.
        // V_1 = (1/4) Σ (f_B − 1.5)(f_AB1 − f_A): f_AB1 − f_A = 1, −1, 1, −1 and f_B − 1.5 =
        // −0.5, −1.5, 1.5, 0.5: (−0.5 + 1.5 + 1.5 − 0.5)/4 = 0.5. V_T1 = (1/8) Σ 1 = 0.5.
        assert!((s[0] - 0.5 / (10.0 / 7.0)).abs() < 1e-12, "{s:?}");
        assert!((st[0] - 0.5 / (10.0 / 7.0)).abs() < 1e-12, "{st:?}");
        // f_AB2 − f_A = −2, −2, 2, 2: V_2 = (1 + 3 + 3 + 1)/4 = 2, V_T2 = 16/8 = 2.
        assert!((s[1] - 2.0 / (10.0 / 7.0)).abs() < 1e-12 && (st[1] - 2.0 / (10.0 / 7.0)).abs() < 1e-12);
        assert!((inter - (1.0 - s[0] - s[1])).abs() < 1e-15);
        // A constant metric has no indices.
        let flat = vec![vec![1.0; 4]; 3];
        let refs: Vec<&[f64]> = flat.iter().map(|r| r.as_slice()).collect();
        assert!(point(&refs, 2).is_none());
    }

    #[test]
    fn a_block_with_a_failed_run_is_dropped_and_counted() {
        let names = vec!["x1".to_string()];
        let mut blocks: Vec<Option<Vec<f64>>> =
            (0..40).map(|b| Some(vec![b as f64, (b * 7 % 40) as f64, (b * 7 % 40) as f64])).collect();
        blocks[3] = None;
        let ix = indices(&blocks, 40, &names, 4).unwrap();
        assert_eq!((ix.blocks, ix.dropped), (39, 1));
        // f_AB1 = f_B: y depends on x1 alone, so S_1 = S_T1 = 1 up to sampling.
        assert!(ix.total["x1"].ci95.is_some());
    }
}
