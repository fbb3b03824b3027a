//! Stage 4: the statistics of a robustness study, from the per-sample results in index order (so
//! the same samples give the same bytes, however they were computed or sharded), as typed
//! structs: [`Summary`] serialised is `summary.json`, and the HTML and JUnit writers read it.
//!
//! - Per metric, over the samples where it is defined (finite): moments and type-7 quantiles, and
//!   distribution-free 95 % confidence intervals of the quantiles from order statistics.
//! - Failure probability (any status but `locked`) with its 95 % Clopper–Pearson interval.
//! - Sensitivity of each metric to each uncertain parameter: Spearman rank correlation and
//!   standardized regression coefficients (with R²), on the samples where the metric is defined.
//! - Gates ([`gates`]).
//! - Fan-chart bands: quantiles of the launch signals over the samples at each grid point.

use std::collections::BTreeMap;

use clutch::{Metrics, Status};
use serde::{Serialize, Serializer};

pub mod gates;
pub mod stats;

pub use gates::{Verdict, verdicts};

use crate::exec::{Fan, SampleResult};
use crate::spec::Robust;
use crate::spec::robust::QuantileName;

/// One metric's statistics over the samples where it is defined.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricSummary {
    /// Samples where the metric is defined.
    pub n: usize,
    /// The statistics; none when no sample defines the metric.
    #[serde(flatten)]
    pub stats: Option<MetricStats>,
}

/// Moments, extremes and quantiles of one metric, with the quantiles' confidence intervals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricStats {
    /// Mean, std, min, max and the type-7 quantiles p05, p50, p95, p99.
    #[serde(flatten)]
    pub summary: stats::Summary,
    /// Distribution-free 95 % confidence intervals of the quantiles, by name (`p95`); null where
    /// the sample is too small for that coverage.
    pub ci95: BTreeMap<&'static str, Option<[f64; 2]>>,
}

/// A probability estimated from k events in n samples, with its 95 % Clopper–Pearson interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Probability {
    /// k / n.
    pub estimate: f64,
    /// Lower and upper bound.
    pub ci95: [f64; 2],
}

/// Per metric, in [`Metrics::TABLE`] order; written as a JSON object keyed by metric name.
#[derive(Clone, Debug, PartialEq)]
pub struct PerMetric<T>(pub Vec<T>);

impl<T: Serialize> Serialize for PerMetric<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(Metrics::NAMES.iter().zip(&self.0))
    }
}

/// Everything `summary.json` holds. Its keys are written sorted (the file is the serialisation
/// of this struct through `serde_json::Value`, whose maps are ordered by key).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Study name.
    pub study: String,
    /// Samples in the run.
    pub samples: usize,
    /// Samples that did not lock up cleanly.
    pub failed: usize,
    /// P(failure).
    pub failure_probability: Probability,
    /// Samples by status name (statuses that occur).
    pub status_counts: BTreeMap<&'static str, usize>,
    /// Study seed of the run.
    pub seed: u64,
    /// Design name.
    pub design: &'static str,
    /// The uncertain parameters' paths, in file order.
    pub parameters: Vec<String>,
    /// Statistics of every metric.
    pub metrics: PerMetric<MetricSummary>,
    /// Gate verdicts, in file order.
    pub gates: Vec<Verdict>,
    /// Spearman ρ of every metric with every parameter (null where undefined).
    pub sensitivity: PerMetric<BTreeMap<String, Option<f64>>>,
    /// Standardized regression coefficients of every metric on the parameters, and `r2`
    /// (empty where the regression is undefined).
    pub regression: PerMetric<BTreeMap<String, f64>>,
}

impl Summary {
    /// The statistics of a study's results (in index order) with its gate verdicts.
    pub fn new(study: &str, robust: &Robust, results: &[SampleResult], gates: Vec<Verdict>) -> Summary {
        let n = results.len();
        let failed = results.iter().filter(|r| r.failed()).count();
        let mut status_counts = BTreeMap::new();
        for r in results {
            *status_counts.entry(r.status.name()).or_default() += 1;
        }
        let (lo, hi) = stats::clopper_pearson(failed as u64, n as u64, 0.95);
        let names = robust.parameter_names();
        let (mut metrics, mut sensitivity, mut regression) = (Vec::new(), Vec::new(), Vec::new());
        for m in 0..Metrics::COUNT {
            // The samples where the metric is defined: its values and the parameters'.
            let defined = || results.iter().filter(|r| r.metrics[m].is_finite());
            let vals: Vec<f64> = defined().map(|r| r.metrics[m]).collect();
            metrics.push(metric_summary(&vals));
            let xs: Vec<Vec<f64>> =
                (0..names.len()).map(|j| defined().map(|r| r.values[j]).collect()).collect();
            sensitivity
                .push(names.iter().zip(&xs).map(|(p, x)| (p.clone(), stats::spearman(x, &vals))).collect());
            let mut src = BTreeMap::new();
            if let Some((coef, r2)) = stats::src(&xs, &vals) {
                src.extend(names.iter().cloned().zip(coef));
                src.insert("r2".into(), r2);
            }
            regression.push(src);
        }
        Summary {
            study: study.to_string(),
            samples: n,
            failed,
            failure_probability: Probability { estimate: failed as f64 / n.max(1) as f64, ci95: [lo, hi] },
            status_counts,
            seed: robust.seed,
            design: robust.design.name(),
            parameters: names,
            metrics: PerMetric(metrics),
            gates,
            sensitivity: PerMetric(sensitivity),
            regression: PerMetric(regression),
        }
    }

    /// Whether every gate passed.
    pub fn passed(&self) -> bool {
        self.gates.iter().all(|v| v.passed)
    }

    /// Samples with this status.
    pub fn count(&self, status: Status) -> usize {
        self.status_counts.get(status.name()).copied().unwrap_or(0)
    }

    /// `summary.json`: pretty JSON, keys sorted, NaN and ±∞ as null.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(&serde_json::to_value(self)?)? + "\n")
    }
}

fn metric_summary(vals: &[f64]) -> MetricSummary {
    let Some(s) = stats::summarize(vals) else { return MetricSummary { n: 0, stats: None } };
    let mut sorted = vals.to_vec();
    sorted.sort_by(f64::total_cmp);
    let ci95 = QuantileName::ALL
        .iter()
        .map(|q| (q.name(), stats::quantile_ci(&sorted, q.p(), 0.95).map(|(a, b)| [a, b])))
        .collect();
    MetricSummary { n: s.n, stats: Some(MetricStats { summary: s, ci95 }) }
}

/// The quantiles a fan chart draws: its bands' edges and the median.
pub const FAN_QUANTILES: [f64; 5] = [0.05, 0.25, 0.5, 0.75, 0.95];

/// The fan-chart bands of one signal: at each grid point the [`FAN_QUANTILES`] of the samples'
/// values (bin centres, exact to within a bin width).
#[derive(Clone, Debug, PartialEq)]
pub struct Bands {
    /// Signal index in `exec::fan::FAN_SIGNALS`.
    pub signal: usize,
    /// `quantiles[q][p]`: quantile q at grid point p.
    pub quantiles: [Vec<f64>; 5],
}

/// The bands of signal k.
pub fn bands(fan: &Fan, k: usize) -> Bands {
    Bands {
        signal: k,
        quantiles: FAN_QUANTILES.map(|q| (0..fan.points).map(|p| fan.quantile(k, p, q)).collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_json_is_sorted_and_nan_is_null() {
        let robust = Robust {
            samples: 2,
            seed: 3,
            design: crate::spec::Design::Sobol,
            nominal_follows_plant: false,
            uncertain: Vec::new(),
            gates: Vec::new(),
        };
        let mut metrics = [1.0; Metrics::COUNT];
        metrics[0] = 2.0;
        metrics[1] = f64::NAN;
        let ok = SampleResult {
            index: 0,
            values: Box::new([]),
            status: Status::Locked,
            reason: "".into(),
            metrics,
        };
        let bad = SampleResult::failure(1, Box::new([]), "stalled");
        let s = Summary::new("t", &robust, &[ok, bad], Vec::new());
        assert_eq!((s.samples, s.failed, s.count(Status::Failed), s.count(Status::Stalled)), (2, 1, 1, 0));
        let json = s.to_json().unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        // One defined value: std is NaN → null; quantile intervals need more samples → null.
        assert_eq!(v["metrics"]["slip_time_s"]["n"], 1);
        assert_eq!(v["metrics"]["slip_time_s"]["mean"], 2.0);
        assert!(v["metrics"]["slip_time_s"]["std"].is_null());
        assert!(v["metrics"]["slip_time_s"]["ci95"]["p95"].is_null());
        // A metric no sample defines: its count alone.
        assert_eq!(v["metrics"]["lock_time_s"], serde_json::json!({ "n": 0 }));
        assert_eq!(v["failure_probability"]["estimate"], 0.5);
        assert_eq!(v["status_counts"]["failed"], 1);
        // Keys in sorted order at the top level.
        let top: Vec<usize> = ["design", "failed", "failure_probability", "gates", "metrics", "parameters"]
            .iter()
            .map(|k| json.find(&format!("\n  \"{k}\"")).unwrap())
            .collect();
        assert!(top.windows(2).all(|w| w[0] < w[1]));
        // Every metric is a key, from the one table.
        for name in Metrics::NAMES {
            assert!(v["metrics"][name].is_object(), "{name}");
        }
    }
}
