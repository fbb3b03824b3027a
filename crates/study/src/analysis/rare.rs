//! Rare-event probabilities from independent runs of subset simulation ([`crate::exec::subset`]).
//!
//! A subset-simulation gate runs a pilot and R independent replicates (their own random streams)
//! of N points a level ([`crate::exec::subset::replicated`]): the pilot places the levels
//! adaptively (Au & Beck 2001), the replicates run at the pilot's thresholds, fixed, which makes
//! each replicate's estimate P_r unbiased (adaptive levels carry a bias of order 1/N, which
//! compounds over the levels: 3–5 % on the linear limit states at N = 4000, about 10 % on the
//! launch). The estimate is the mean P̄ of the replicates' P_r; its coefficient of variation is δ = s / (P̄ √R), s
//! the replicates' sample standard deviation; the interval is log-normal with Student-t
//! quantiles: P̄ · exp(± t_{R−1}((1 + c)/2) · σ_l), σ_l² = ln(1 + δ²) (a positive interval for a
//! positive, right-skewed estimator), and a gate reads the one-sided upper bound P̄ · exp(t_{R−1}(c)
//! σ_l). Independent replicates are used, not the single run's Au–Beck δ, because that δ neglects
//! the correlation between levels: on linear limit states it under-covered (87–90 % for a 95 %
//! interval, spread up to 1.6× δ at d = 10), the replicates' interval covers 92–96 % (the tests
//! below and `tests/rare_cli.rs`).
//!
//! When every replicate gives the same estimate (g takes few values, e.g. only discrete inputs
//! matter), s = 0 says nothing: δ is then Au & Beck's, the root mean square of the replicates' δ_r
//! over √R, with the normal quantile.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use crate::exec::subset::{GateRuns, Level};
use crate::spec::{Robust, Rule};

/// How a pooled interval was made (in `summary.json`).
pub const METHOD: &str = "subset simulation (Au & Beck 2001): a pilot run places the levels, independent replicates run at those fixed levels; the mean of their estimates, a log-normal Student-t interval from their spread";

/// A probability pooled from replicates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pooled {
    /// The mean of the replicates' estimates.
    pub probability: f64,
    /// Its coefficient of variation.
    pub cov: f64,
    /// The two-sided 95 % interval.
    pub ci95: [f64; 2],
    /// Whether the interval comes from the replicates' spread (false: all equal, Au & Beck's δ).
    pub from_spread: bool,
}

/// The quantile a pooled interval uses at probability `q`: Student t with R − 1 degrees of
/// freedom from the spread, else the normal.
fn quantile(q: f64, replicates: usize, from_spread: bool) -> f64 {
    match StudentsT::new(0.0, 1.0, (replicates.max(2) - 1) as f64) {
        Ok(t) if from_spread => t.inverse_cdf(q),
        _ => Normal::standard().inverse_cdf(q),
    }
}

impl Pooled {
    /// Pools replicates' (estimate, Au–Beck δ) pairs (at least 2). If every replicate estimates
    /// 0 (none found a point in the event) nothing bounds the probability: the interval is
    /// [0, 1] and the one-sided bound 1, so a gate fails.
    pub fn new(runs: &[(f64, f64)]) -> Pooled {
        let r = runs.len() as f64;
        let m = runs.iter().map(|x| x.0).sum::<f64>() / r;
        if m == 0.0 {
            return Pooled { probability: 0.0, cov: f64::INFINITY, ci95: [0.0, 1.0], from_spread: false };
        }
        let s2 = runs.iter().map(|x| (x.0 - m).powi(2)).sum::<f64>() / (r - 1.0).max(1.0);
        // A spread below rounding (equal estimates whose mean is not exactly one of them) is none.
        let from_spread = s2.sqrt() > 1e-12 * m.abs() && runs.len() >= 2;
        let cov = if from_spread {
            s2.sqrt() / (m * r.sqrt())
        } else {
            (runs.iter().map(|x| x.1 * x.1).sum::<f64>() / r).sqrt() / r.sqrt()
        };
        let mut p = Pooled { probability: m, cov, ci95: [0.0, 0.0], from_spread };
        let h = p.log_sd() * quantile(0.975, runs.len(), from_spread);
        p.ci95 = [m * (-h).exp(), (m * h.exp()).min(1.0)];
        p
    }

    /// σ_l = √ln(1 + δ²).
    fn log_sd(&self) -> f64 {
        self.cov.mul_add(self.cov, 1.0).ln().sqrt()
    }

    /// The one-sided upper bound at confidence `conf` of `replicates` replicates (1 when every
    /// replicate estimated 0).
    pub fn upper(&self, conf: f64, replicates: usize) -> f64 {
        if self.probability == 0.0 {
            return 1.0;
        }
        (self.probability * (self.log_sd() * quantile(conf, replicates, self.from_spread)).exp()).min(1.0)
    }
}

/// One run of a gate: the pilot or a replicate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Whether this is the pilot, whose adaptive levels the replicates take (not pooled).
    pub pilot: bool,
    /// Its estimate.
    pub probability: f64,
    /// Au & Beck's δ of the run (a diagnostic: it neglects the correlation between levels).
    pub cov: f64,
    /// Whether it reached the event's threshold within max_levels.
    pub reached: bool,
    /// Its evaluations (launches).
    pub evaluations: usize,
    /// Of them, failed launches (counted as in the event).
    pub failed: usize,
    /// Its levels.
    pub levels: Vec<Level>,
}

/// The evaluation in the event nearest the origin of the standard-normal space: the most
/// probable failure point the runs found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MostProbable {
    /// Its replicate.
    pub replicate: usize,
    /// Its level.
    pub level: usize,
    /// Its evaluation number (the `index` column of `subset.csv`).
    pub index: u64,
    /// ‖u‖, the reliability index of the point.
    pub distance: f64,
    /// The uncertain parameters' values, in file order.
    pub values: Vec<f64>,
    /// The gated metric there (null when undefined).
    pub metric: f64,
    /// How the launch ended.
    pub status: &'static str,
}

/// A subset-simulation gate's estimate (`summary.json` → `subset`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rare {
    /// The gate's index among the study's gates.
    pub gate: usize,
    /// Its name.
    pub name: String,
    /// The event, `P(min_engine_speed_rpm < 400)`.
    pub event: String,
    /// How the estimate and its interval are made.
    pub method: &'static str,
    /// The estimate pooled from the replicates.
    #[serde(flatten)]
    pub estimate: Pooled,
    /// The gate's confidence.
    pub confidence: f64,
    /// The one-sided upper bound at that confidence, which the gate compares with its limit.
    pub upper: f64,
    /// Points per level N.
    pub samples_per_level: u64,
    /// The intermediate levels' conditional probability.
    pub p0: f64,
    /// Independent runs pooled (the pilot besides).
    pub replicates: u64,
    /// Evaluations of every run, the pilot's included (launches).
    pub evaluations: usize,
    /// Of them, failed ones (a launch that ended other than locked; counted as in the event).
    pub failed: usize,
    /// What an evaluation and a failed one are called: ("launches", "did not lock up"), or for a
    /// function study ("evaluations", "not finite").
    #[serde(skip)]
    pub what: (&'static str, &'static str),
    /// Whether every pooled run reached the event's threshold.
    pub reached: bool,
    /// Whether the replicates ran at the pilot's levels (false: the pilot did not reach the
    /// event, and they placed their own, adaptive levels, with their bias of order 1/N).
    pub fixed_levels: bool,
    /// Launches crude Monte Carlo would need for the same coefficient of variation, (1 − P)/(P δ²).
    pub crude_equivalent: f64,
    /// The runs: the pilot, then the replicates.
    pub runs: Vec<RunSummary>,
    /// The most probable failure point found (none if no evaluation was in the event).
    pub most_probable: Option<MostProbable>,
}

/// The estimates of a study's subset-simulation gates from their runs (`function`: of a
/// function study).
pub fn summaries(robust: &Robust, gates: &[GateRuns], function: bool) -> Vec<Rare> {
    let what = if function { ("evaluations", "not finite") } else { ("launches", "did not lock up") };
    gates
        .iter()
        .map(|g| {
            let gate = &robust.gates[g.gate];
            let Rule::Subset { confidence, metric, .. } = gate.rule else {
                unreachable!("GateRuns are made for subset-simulation gates only")
            };
            // The pilot (run 0) placed the levels; the estimate pools the runs at them.
            let pairs: Vec<(f64, f64)> = g.runs[1..].iter().map(|r| (r.probability, r.cov)).collect();
            let estimate = Pooled::new(&pairs);
            let upper = estimate.upper(confidence, pairs.len());
            let runs: Vec<RunSummary> = g
                .runs
                .iter()
                .enumerate()
                .map(|(k, r)| RunSummary {
                    pilot: k == 0,
                    probability: r.probability,
                    cov: r.cov,
                    reached: r.reached,
                    evaluations: r.evaluations.len(),
                    failed: r.evaluations.iter().filter(|e| e.out.failed()).count(),
                    levels: r.levels.clone(),
                })
                .collect();
            let mut best: Option<MostProbable> = None;
            for (rep, r) in g.runs.iter().enumerate() {
                for e in r.evaluations.iter().filter(|e| crate::exec::subset::in_event(e.g)) {
                    let distance = e.distance();
                    if best.as_ref().is_none_or(|b| distance < b.distance) {
                        best = Some(MostProbable {
                            replicate: rep,
                            level: e.level,
                            index: e.out.index,
                            distance,
                            values: e.out.values.to_vec(),
                            metric: e.out.metrics[metric],
                            status: e.out.status.name(),
                        });
                    }
                }
            }
            let p = estimate.probability;
            let crude_equivalent = if p > 0.0 && estimate.cov > 0.0 {
                (1.0 - p) / (p * estimate.cov * estimate.cov)
            } else {
                f64::NAN
            };
            Rare {
                gate: g.gate,
                name: gate.name.clone(),
                event: gate.rule.event(robust.metrics).unwrap_or_default(),
                method: METHOD,
                estimate,
                confidence,
                upper,
                samples_per_level: robust.subset.samples_per_level,
                p0: robust.subset.p0,
                replicates: robust.subset.replicates,
                evaluations: runs.iter().map(|r| r.evaluations).sum(),
                failed: runs.iter().map(|r| r.failed).sum(),
                what,
                reached: runs[1..].iter().all(|r| r.reached),
                fixed_levels: runs[0].reached,
                crude_equivalent,
                runs,
                most_probable: best,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::subset::{Settings, replicated};

    /// The linear limit state g(u) = β − Σ u_i/√d: P = Φ(−β) exactly.
    fn linear(beta: f64, d: usize) -> impl Fn(&[f64]) -> (f64, ()) + Sync {
        move |u: &[f64]| (beta - u.iter().sum::<f64>() / (d as f64).sqrt(), ())
    }

    /// A pilot and R replicates of N a level on the linear limit state, pooled.
    fn pooled(beta: f64, d: usize, n: usize, r: u64, seed: u64) -> Pooled {
        let s = Settings { n, p0: 0.1, max_levels: 40, seed, stream: 0 };
        let runs = replicated(d, linear(beta, d), &s, r, |_| Ok::<(), ()>(())).unwrap();
        assert!(runs.iter().all(|x| x.reached));
        let pairs: Vec<(f64, f64)> = runs[1..].iter().map(|x| (x.probability, x.cov)).collect();
        Pooled::new(&pairs)
    }

    #[test]
    fn the_interval_covers_linear_limit_states() {
        // 200 seeds at the defaults (4 replicates of 4000 a level): the 95 % interval's coverage
        // and the one-sided 95 % bound's within the binomial spread of 200 trials of 0.95
        // (sd 0.015: at least 0.91), the mean estimate within 10 % of exact (the bias of order
        // 1/N measured 1–4 %).
        let d = crate::spec::robust::Subset::default();
        for (beta, dims) in [(3.0, 2), (4.5, 12)] {
            let exact = Normal::standard().cdf(-beta);
            let (mut two, mut one, mut ratio, seeds) = (0, 0, 0.0, 200u64);
            for seed in 0..seeds {
                let p = pooled(beta, dims, d.samples_per_level as usize, d.replicates, seed);
                two += usize::from(p.ci95[0] <= exact && exact <= p.ci95[1]);
                one += usize::from(exact <= p.upper(0.95, d.replicates as usize));
                ratio += p.probability / exact / seeds as f64;
            }
            let (two, one) = (two as f64 / seeds as f64, one as f64 / seeds as f64);
            assert!(two >= 0.91, "β {beta} d {dims}: coverage {two}");
            assert!(one >= 0.91, "β {beta} d {dims}: one-sided {one}");
            assert!((ratio - 1.0).abs() < 0.1, "β {beta} d {dims}: mean ratio {ratio}");
        }
    }

    #[test]
    fn replicates_that_all_estimate_zero_bound_nothing() {
        let p = Pooled::new(&[(0.0, f64::INFINITY), (0.0, f64::INFINITY)]);
        assert_eq!((p.probability, p.ci95, p.upper(0.95, 2)), (0.0, [0.0, 1.0], 1.0));
        // One replicate found the event: a finite bound above the mean.
        let q = Pooled::new(&[(0.0, f64::INFINITY), (1e-4, 0.3)]);
        assert!(q.probability == 5e-5 && q.upper(0.95, 2) > 5e-5 && q.upper(0.95, 2) <= 1.0);
    }

    #[test]
    fn equal_replicates_fall_back_to_au_and_beck() {
        let p = Pooled::new(&[(1e-4, 0.3), (1e-4, 0.3), (1e-4, 0.3), (1e-4, 0.3)]);
        assert!(!p.from_spread && (p.cov - 0.15).abs() < 1e-12);
        assert!(p.ci95[0] < 1e-4 && p.ci95[1] > 1e-4);
        let q = Pooled::new(&[(1e-4, 0.3), (2e-4, 0.3)]);
        assert!(q.from_spread && (q.probability - 1.5e-4).abs() < 1e-18);
        // s = 7.07e-5, δ = s / (P̄ √2) = 1/3.
        assert!((q.cov - 1.0 / 3.0).abs() < 1e-12, "{}", q.cov);
        assert!(q.upper(0.95, 2) > q.ci95[0] && q.upper(0.95, 2) < q.ci95[1]);
    }

    /// Measurement (run with `--ignored --nocapture`): coverage, the share within 30 % and the
    /// mean ratio at several settings on linear limit states.
    #[test]
    #[ignore]
    fn measure_settings() {
        for (n, r) in [(4000usize, 4u64)] {
            for (beta, d) in
                [(3.0, 2), (4.0, 10), (5.0, 2), (5.0, 10), (4.5, 20), (3.5, 50), (6.0, 1), (6.0, 10)]
            {
                let exact = Normal::standard().cdf(-beta);
                let (mut cov, mut w30, mut ratio, seeds) = (0, 0, 0.0, 200u64);
                for seed in 0..seeds {
                    let p = pooled(beta, d, n, r, 1000 + seed);
                    cov += usize::from(p.ci95[0] <= exact && exact <= p.ci95[1]);
                    w30 += usize::from((p.probability / exact - 1.0).abs() <= 0.3);
                    ratio += p.probability / exact / seeds as f64;
                }
                println!(
                    "N {n} R {r} β {beta} d {d}: coverage {:.3}, within 30 % {:.3}, mean ratio {ratio:.3}",
                    cov as f64 / seeds as f64,
                    w30 as f64 / seeds as f64
                );
            }
        }
    }
}
