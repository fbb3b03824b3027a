//! Statistics of a robustness study and its gate verdicts, from the per-sample results in index
//! order (so the same samples give the same bytes, however they were computed or sharded).
//!
//! - Per metric, over the samples where it is defined (finite): moments and type-7 quantiles, and
//!   distribution-free 95 % confidence intervals of the quantiles from order statistics.
//! - Failure probability (any status but `locked`) with its 95 % Clopper–Pearson interval.
//! - Sensitivity of each metric to each uncertain parameter: Spearman rank correlation and
//!   standardized regression coefficients (with R²), on the samples where the metric is defined.
//! - Gates. A failed sample counts against every gate: as +∞ (at_most) or −∞ (at_least) for a
//!   statistic, as an exceedance for an exceedance gate, as a failure for the failure gate.

use clutch::{Metrics, Status};
use serde_json::{Value, json};

use crate::robust::{Gate, Robust, Rule};
use crate::stats;

/// One sample's result.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleResult {
    /// Sample index.
    pub index: u64,
    /// Values of the uncertain parameters (boxed: no spare capacity, a million of them are kept).
    pub values: Box<[f64]>,
    /// Status name (one of [`STATUSES`]).
    pub status: &'static str,
    /// Reason for anything but `locked`.
    pub reason: Box<str>,
    /// Metrics in [`Metrics::NAMES`] order (NaN when undefined).
    pub metrics: [f64; 9],
}

impl SampleResult {
    /// Whether the launch failed (did not lock up cleanly).
    pub fn failed(&self) -> bool {
        self.status != Status::Locked.name()
    }
}

/// Every status a sample can have, by name.
pub const STATUSES: [&str; 4] = ["locked", "no-lock-up", "stalled", "failed"];

/// A gate's verdict.
#[derive(Clone, Debug)]
pub struct Verdict {
    /// Gate name.
    pub name: String,
    /// Passed.
    pub passed: bool,
    /// The value compared (statistic, or upper confidence bound of the probability).
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// Point estimate of the probability (probability gates).
    pub estimate: Option<f64>,
    /// A sentence for reports.
    pub detail: String,
}

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn statistic(s: &stats::Summary, name: &str) -> f64 {
    match name {
        "mean" => s.mean,
        "std" => s.std,
        "min" => s.min,
        "max" => s.max,
        "p05" => s.p05,
        "p50" => s.p50,
        "p95" => s.p95,
        "p99" => s.p99,
        _ => f64::NAN,
    }
}

/// Evaluates the gates.
pub fn verdicts(robust: &Robust, results: &[SampleResult]) -> Vec<Verdict> {
    let n = results.len() as u64;
    robust.gates.iter().map(|g| verdict(g, results, n)).collect()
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
            let value = if vals.iter().any(|v| v.is_infinite()) && matches!(stat.as_str(), "mean" | "std") {
                worst
            } else {
                let mut sorted = vals.clone();
                sorted.sort_by(f64::total_cmp);
                match stat.as_str() {
                    "min" => sorted[0],
                    "max" => sorted[sorted.len() - 1],
                    "p05" => stats::quantile_sorted(&sorted, 0.05),
                    "p50" => stats::quantile_sorted(&sorted, 0.50),
                    "p95" => stats::quantile_sorted(&sorted, 0.95),
                    "p99" => stats::quantile_sorted(&sorted, 0.99),
                    _ => stats::summarize(&vals).map_or(f64::NAN, |s| statistic(&s, stat)),
                }
            };
            let passed = if *upper { value <= *limit } else { value >= *limit };
            let failed = results.iter().filter(|r| r.failed()).count();
            Verdict {
                name: g.name.clone(),
                passed,
                value,
                limit: *limit,
                estimate: None,
                detail: format!(
                    "{stat} of {} = {value} ({} {limit}; {failed} failed samples counted as {})",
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

/// summary.json.
pub fn summary_json(
    study_name: &str,
    robust: &Robust,
    results: &[SampleResult],
    verdicts: &[Verdict],
) -> Value {
    let n = results.len();
    let failed = results.iter().filter(|r| r.failed()).count();
    let mut statuses = std::collections::BTreeMap::<&str, usize>::new();
    for r in results {
        *statuses.entry(r.status).or_default() += 1;
    }
    let (lo, hi) = stats::clopper_pearson(failed as u64, n as u64, 0.95);
    let names = robust.parameter_names();

    let mut metrics = serde_json::Map::new();
    let mut sensitivity = serde_json::Map::new();
    let mut regression = serde_json::Map::new();
    for (m, mname) in Metrics::NAMES.iter().enumerate() {
        // The samples where the metric is defined: its values and the parameters', one pass.
        let defined = || results.iter().filter(|r| r.metrics[m].is_finite());
        let vals: Vec<f64> = defined().map(|r| r.metrics[m]).collect();
        let entry = match stats::summarize(&vals) {
            None => json!({ "n": 0 }),
            Some(s) => {
                let mut sorted = vals.clone();
                sorted.sort_by(f64::total_cmp);
                let mut ci = serde_json::Map::new();
                for (k, p) in [("p05", 0.05), ("p50", 0.5), ("p95", 0.95), ("p99", 0.99)] {
                    ci.insert(
                        k.into(),
                        stats::quantile_ci(&sorted, p, 0.95)
                            .map_or(Value::Null, |(a, b)| json!([num(a), num(b)])),
                    );
                }
                json!({
                    "n": s.n, "mean": num(s.mean), "std": num(s.std), "min": num(s.min), "max": num(s.max),
                    "p05": num(s.p05), "p50": num(s.p50), "p95": num(s.p95), "p99": num(s.p99),
                    "ci95": Value::Object(ci),
                })
            }
        };
        metrics.insert(mname.to_string(), entry);
        let xs: Vec<Vec<f64>> = (0..names.len()).map(|j| defined().map(|r| r.values[j]).collect()).collect();
        let mut sp = serde_json::Map::new();
        for (j, p) in names.iter().enumerate() {
            sp.insert(p.clone(), stats::spearman(&xs[j], &vals).map_or(Value::Null, num));
        }
        sensitivity.insert(mname.to_string(), Value::Object(sp));
        let mut src = serde_json::Map::new();
        if let Some((coef, r2)) = stats::src(&xs, &vals) {
            for (p, c) in names.iter().zip(coef) {
                src.insert(p.clone(), num(c));
            }
            src.insert("r2".into(), num(r2));
        }
        regression.insert(mname.to_string(), Value::Object(src));
    }
    json!({
        "study": study_name,
        "samples": n,
        "failed": failed,
        "failure_probability": { "estimate": num(failed as f64 / n.max(1) as f64), "ci95": [num(lo), num(hi)] },
        "status_counts": statuses,
        "seed": robust.seed,
        "design": robust.design.name(),
        "parameters": names,
        "metrics": Value::Object(metrics),
        "gates": verdicts.iter().map(|v| json!({
            "name": v.name, "passed": v.passed, "value": num(v.value), "limit": num(v.limit),
            "estimate": v.estimate.map_or(Value::Null, num), "detail": v.detail,
        })).collect::<Vec<_>>(),
        "sensitivity": Value::Object(sensitivity),
        "regression": Value::Object(regression),
    })
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// junit.xml: one test case per gate.
pub fn junit_xml(study_name: &str, verdicts: &[Verdict]) -> String {
    let failures = verdicts.iter().filter(|v| !v.passed).count();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<testsuites tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\">\n",
        verdicts.len(),
        xml_escape(study_name),
        verdicts.len()
    ));
    for v in verdicts {
        x.push_str(&format!(
            "    <testcase classname=\"{}\" name=\"{}\"",
            xml_escape(study_name),
            xml_escape(&v.name)
        ));
        if v.passed {
            x.push_str(&format!(
                ">\n      <system-out>{}</system-out>\n    </testcase>\n",
                xml_escape(&v.detail)
            ));
        } else {
            x.push_str(&format!(
                ">\n      <failure message=\"{}\">{}</failure>\n    </testcase>\n",
                xml_escape(&format!("value {} against limit {}", v.value, v.limit)),
                xml_escape(&v.detail)
            ));
        }
    }
    x.push_str("  </testsuite>\n</testsuites>\n");
    x
}
