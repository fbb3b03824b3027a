//! Gate verdicts. A failed sample counts against every gate: as +∞ (at_most) or −∞ (at_least)
//! for a statistic (so a mean or std with one failure is ±∞ and fails), as an exceedance for an
//! exceedance gate, as a failure for the failure gate. A sample whose metric is undefined (NaN)
//! without failing counts the same way. Probability gates are decided on the one-sided
//! Clopper–Pearson upper bound of k events in n samples at the gate's confidence.

use clutch::Metrics;
use serde::Serialize;

use super::stats;
use crate::exec::SampleResult;
use crate::spec::{Gate, Robust, Rule, Statistic};

/// A gate's verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Gate name.
    pub name: String,
    /// Passed.
    pub passed: bool,
    /// The value compared (statistic, or upper confidence bound of the probability); ±∞ is
    /// written as null.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// Point estimate of the probability (probability gates).
    pub estimate: Option<f64>,
    /// A sentence for reports.
    pub detail: String,
}

/// Evaluates the gates on results in index order.
pub fn verdicts(robust: &Robust, results: &[SampleResult]) -> Vec<Verdict> {
    let n = results.len() as u64;
    robust.gates.iter().map(|g| verdict(g, results, n)).collect()
}

/// The statistic of `vals` (failed samples already ±∞).
fn statistic_of(stat: Statistic, vals: &[f64], worst: f64) -> f64 {
    if vals.iter().any(|v| v.is_infinite()) && matches!(stat, Statistic::Mean | Statistic::Std) {
        return worst;
    }
    let mut sorted = vals.to_vec();
    sorted.sort_by(f64::total_cmp);
    match stat {
        Statistic::Min => sorted[0],
        Statistic::Max => sorted[sorted.len() - 1],
        Statistic::Quantile(q) => stats::quantile_sorted(&sorted, q.p()),
        Statistic::Mean => stats::summarize(vals).map_or(f64::NAN, |s| s.mean),
        Statistic::Std => stats::summarize(vals).map_or(f64::NAN, |s| s.std),
    }
}

fn verdict(g: &Gate, results: &[SampleResult], n: u64) -> Verdict {
    match &g.rule {
        Rule::Statistic { metric, statistic: stat, limit, upper } => {
            let worst = if *upper { f64::INFINITY } else { f64::NEG_INFINITY };
            let vals: Vec<f64> =
                results
                    .iter()
                    .map(|r| {
                        if r.failed() || !r.metrics[*metric].is_finite() { worst } else { r.metrics[*metric] }
                    })
                    .collect();
            let value = statistic_of(*stat, &vals, worst);
            let passed = if *upper { value <= *limit } else { value >= *limit };
            let failed = results.iter().filter(|r| r.failed()).count();
            Verdict {
                name: g.name.clone(),
                passed,
                value,
                limit: *limit,
                estimate: None,
                detail: format!(
                    "{} of {} = {value} ({} {limit}; {failed} failed samples counted as {})",
                    stat.name(),
                    Metrics::NAMES[*metric],
                    if *upper { "limit at most" } else { "limit at least" },
                    if *upper { "+inf" } else { "-inf" }
                ),
            }
        }
        Rule::Exceedance { metric, threshold, limit, confidence } => {
            let k = results
                .iter()
                .filter(|r| r.failed() || !r.metrics[*metric].is_finite() || r.metrics[*metric] > *threshold)
                .count() as u64;
            probability_verdict(
                g,
                k,
                n,
                *limit,
                *confidence,
                &format!("exceed {threshold} (failed samples included)"),
            )
        }
        Rule::Failure { limit, confidence } => {
            let k = results.iter().filter(|r| r.failed()).count() as u64;
            probability_verdict(g, k, n, *limit, *confidence, "failed")
        }
    }
}

/// A probability gate decided on the one-sided Clopper–Pearson upper bound of k events in n.
fn probability_verdict(g: &Gate, k: u64, n: u64, limit: f64, confidence: f64, what: &str) -> Verdict {
    let upper = stats::clopper_pearson_upper(k, n, confidence);
    Verdict {
        name: g.name.clone(),
        passed: upper <= limit,
        value: upper,
        limit,
        estimate: Some(k as f64 / n as f64),
        detail: format!(
            "{k} of {n} samples {what}; upper {} % bound {upper:.5} against {limit}",
            confidence * 100.0
        ),
    }
}
