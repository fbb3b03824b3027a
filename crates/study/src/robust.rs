//! The `robustness` study kind's file sections: uncertain parameters, design and gates, checked
//! before anything runs.

use serde::Deserialize;

use crate::config::Source;
use crate::design::{Design, Sampler};
use crate::dist::Dist;
use crate::study::Study;
use clutch::{Launch, Metrics};

/// Sampling design as written in the file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DesignName {
    /// Independent pseudo-random points.
    MonteCarlo,
    /// Latin hypercube: every parameter's range cut into `samples` strata, each hit once.
    LatinHypercube,
    /// Scrambled Sobol' low-discrepancy points (default).
    #[default]
    Sobol,
}

impl DesignName {
    /// The sampler's design.
    pub fn design(self) -> Design {
        match self {
            DesignName::MonteCarlo => Design::MonteCarlo,
            DesignName::LatinHypercube => Design::LatinHypercube,
            DesignName::Sobol => Design::Sobol,
        }
    }

    /// Name in the file.
    pub fn name(self) -> &'static str {
        match self {
            DesignName::MonteCarlo => "monte-carlo",
            DesignName::LatinHypercube => "latin-hypercube",
            DesignName::Sobol => "sobol",
        }
    }
}

/// One uncertain parameter.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertain {
    /// Parameter path, e.g. `clutch.mu`.
    pub path: String,
    /// Further paths that take the same value (e.g. `clutch.mu_s` with `clutch.mu`).
    #[serde(default)]
    pub also: Vec<String>,
    /// Its distribution.
    pub dist: Dist,
}

/// A gate as written in the file; exactly one of three forms.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateFile {
    /// Name shown in reports and junit.xml; default generated from the rule.
    pub name: Option<String>,
    /// Metric gated (statistic and exceedance gates).
    pub metric: Option<String>,
    /// Statistic: mean, std, min, max, p05, p50, p95, p99.
    pub statistic: Option<String>,
    /// Threshold of an exceedance gate: the gate is on P(metric > exceeds).
    pub exceeds: Option<f64>,
    /// `true` for the failure-probability gate.
    pub failures: Option<bool>,
    /// Upper limit on the statistic.
    pub at_most: Option<f64>,
    /// Lower limit on the statistic.
    pub at_least: Option<f64>,
    /// Upper limit on the probability (exceedance and failure gates).
    pub probability_at_most: Option<f64>,
    /// One-sided confidence of the probability's upper bound. Default 0.95.
    pub confidence: Option<f64>,
}

/// Statistics a gate can use.
pub const STATISTICS: [&str; 8] = ["mean", "std", "min", "max", "p05", "p50", "p95", "p99"];

/// A checked gate.
#[derive(Clone, Debug, PartialEq)]
pub enum Rule {
    /// `statistic of metric` at most / at least `limit`.
    Statistic {
        /// Metric index in [`Metrics::NAMES`].
        metric: usize,
        /// One of [`STATISTICS`].
        statistic: String,
        /// The limit.
        limit: f64,
        /// true: value ≤ limit; false: value ≥ limit.
        upper: bool,
    },
    /// P(metric > threshold) ≤ limit, decided on the Clopper–Pearson upper bound.
    Exceedance {
        /// Metric index.
        metric: usize,
        /// Threshold.
        threshold: f64,
        /// Probability limit.
        limit: f64,
        /// Confidence of the upper bound.
        confidence: f64,
    },
    /// P(failure) ≤ limit, decided on the Clopper–Pearson upper bound.
    Failure {
        /// Probability limit.
        limit: f64,
        /// Confidence.
        confidence: f64,
    },
}

/// A named gate.
#[derive(Clone, Debug, PartialEq)]
pub struct Gate {
    /// Name.
    pub name: String,
    /// Rule.
    pub rule: Rule,
}

/// Settings of a robustness study, checked.
#[derive(Clone, Debug)]
pub struct Robust {
    /// Number of samples.
    pub samples: u64,
    /// Study seed.
    pub seed: u64,
    /// Design.
    pub design: DesignName,
    /// Whether the controller's nominal characteristic follows the sampled plant.
    pub nominal_follows_plant: bool,
    /// Uncertain parameters.
    pub uncertain: Vec<Uncertain>,
    /// Gates.
    pub gates: Vec<Gate>,
}

/// Largest sample count accepted.
pub const MAX_SAMPLES: u64 = 100_000_000;

/// The raw top-level keys of a robustness study.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct RobustFile {
    /// Sample count.
    pub samples: Option<u64>,
    /// Seed.
    pub seed: Option<u64>,
    /// Design.
    #[serde(default)]
    pub design: DesignName,
    /// Controller nominal follows the plant.
    #[serde(default)]
    pub nominal_follows_plant: bool,
    /// Uncertain parameters.
    #[serde(default)]
    pub uncertain: Vec<Uncertain>,
    /// Gates.
    #[serde(default)]
    pub gate: Vec<GateFile>,
}

fn metric_index(name: &str) -> Option<usize> {
    Metrics::NAMES.iter().position(|m| *m == name)
}

fn prob_ok(p: f64) -> bool {
    p > 0.0 && p < 1.0
}

impl RobustFile {
    /// Checks everything against the study's model: distributions, that each path names a numeric
    /// model parameter, that bounded ranges stay within the model's rules, and the gates.
    pub fn check(
        self,
        src: &Source,
        study: &Study,
        robustness: bool,
    ) -> Result<Robust, crate::config::FileError> {
        let samples = self.samples.unwrap_or(1000);
        if robustness {
            if samples == 0 {
                return Err(src.error("samples", "must be at least 1"));
            }
            if samples > MAX_SAMPLES {
                return Err(src.error("samples", format!("must be at most {MAX_SAMPLES}")));
            }
            if self.uncertain.is_empty() {
                return Err(
                    src.error("uncertain", "a robustness study needs at least one [[uncertain]] parameter")
                );
            }
        }
        for (i, u) in self.uncertain.iter().enumerate() {
            let key = format!("uncertain[{i}]");
            u.dist.validate().map_err(|(k, rule)| src.error(&format!("{key}.dist.{k}"), rule))?;
            for (j, path) in std::iter::once(&u.path).chain(&u.also).enumerate() {
                let pkey = if j == 0 { format!("{key}.path") } else { format!("{key}.also[{}]", j - 1) };
                if std::iter::once(&u.path).chain(&u.also).take(j).any(|p| p == path) {
                    return Err(src.error(&pkey, format!("`{path}` appears twice in this parameter")));
                }
                for (k, other) in self.uncertain.iter().enumerate().take(i) {
                    if other.path == *path || other.also.contains(path) {
                        return Err(
                            src.error(&pkey, format!("`{path}` is already sampled by uncertain[{k}]"))
                        );
                    }
                }
                // The path must name a numeric parameter: setting the nominal value must work.
                let probe = u.dist.extremes().first().copied().unwrap_or_else(|| u.dist.quantile(0.5));
                if let Err(e) = study.with_overrides(&[(path.clone(), probe)]) {
                    return Err(src.error(&pkey, e));
                }
            }
            for v in u.dist.extremes() {
                let set: Vec<(String, f64)> =
                    std::iter::once(&u.path).chain(&u.also).map(|p| (p.clone(), v)).collect();
                if let Err(e) = study.with_overrides(&set) {
                    return Err(src.error(
                        &format!("{key}.dist"),
                        format!("the range reaches {v}, which the model rejects: {e}"),
                    ));
                }
            }
        }
        let mut gates = Vec::new();
        for (i, g) in self.gate.iter().enumerate() {
            let key = format!("gate[{i}]");
            let metric = match &g.metric {
                Some(m) => Some(metric_index(m).ok_or_else(|| {
                    src.error(
                        &format!("{key}.metric"),
                        format!("unknown metric `{m}`; metrics are {}", Metrics::NAMES.join(", ")),
                    )
                })?),
                None => None,
            };
            let confidence = g.confidence.unwrap_or(0.95);
            if !prob_ok(confidence) {
                return Err(src.error(&format!("{key}.confidence"), "must lie in (0, 1)"));
            }
            let rule = match (metric, &g.statistic, g.exceeds, g.failures) {
                (Some(m), Some(stat), None, None) => {
                    if !STATISTICS.contains(&stat.as_str()) {
                        return Err(src.error(
                            &format!("{key}.statistic"),
                            format!("must be one of {}", STATISTICS.join(", ")),
                        ));
                    }
                    let (limit, upper) = match (g.at_most, g.at_least) {
                        (Some(v), None) => (v, true),
                        (None, Some(v)) => (v, false),
                        _ => {
                            return Err(
                                src.error(&key, "a statistic gate needs exactly one of at_most, at_least")
                            );
                        }
                    };
                    if !limit.is_finite() {
                        return Err(src.error(&key, "the limit must be finite"));
                    }
                    if g.probability_at_most.is_some() || g.confidence.is_some() {
                        return Err(src.error(
                            &key,
                            "probability_at_most and confidence belong to exceedance and failure gates",
                        ));
                    }
                    Rule::Statistic { metric: m, statistic: stat.clone(), limit, upper }
                }
                (Some(_), None, Some(_), None) | (None, None, None, Some(true))
                    if g.at_most.is_some() || g.at_least.is_some() =>
                {
                    let which = if g.at_most.is_some() { "at_most" } else { "at_least" };
                    return Err(src.error(
                        &format!("{key}.{which}"),
                        "at_most and at_least belong to statistic gates; exceedance and failure gates take probability_at_most",
                    ));
                }
                (Some(m), None, Some(threshold), None) => {
                    let limit = g
                        .probability_at_most
                        .ok_or_else(|| src.error(&key, "an exceedance gate needs probability_at_most"))?;
                    if !prob_ok(limit) {
                        return Err(src.error(&format!("{key}.probability_at_most"), "must lie in (0, 1)"));
                    }
                    if !threshold.is_finite() {
                        return Err(src.error(&format!("{key}.exceeds"), "must be finite"));
                    }
                    Rule::Exceedance { metric: m, threshold, limit, confidence }
                }
                (None, None, None, Some(true)) => {
                    let limit = g
                        .probability_at_most
                        .ok_or_else(|| src.error(&key, "a failure gate needs probability_at_most"))?;
                    if !prob_ok(limit) {
                        return Err(src.error(&format!("{key}.probability_at_most"), "must lie in (0, 1)"));
                    }
                    Rule::Failure { limit, confidence }
                }
                _ => {
                    return Err(src.error(
                        &key,
                        "a gate is one of: metric + statistic + at_most/at_least; metric + exceeds + probability_at_most; failures = true + probability_at_most",
                    ));
                }
            };
            let name = g.name.clone().unwrap_or_else(|| match &rule {
                Rule::Statistic { metric, statistic, limit, upper } => {
                    format!(
                        "{statistic} of {} {} {limit}",
                        Metrics::NAMES[*metric],
                        if *upper { "at most" } else { "at least" }
                    )
                }
                Rule::Exceedance { metric, threshold, limit, confidence } => format!(
                    "P({} > {threshold}) at most {} % at {} % confidence",
                    Metrics::NAMES[*metric],
                    limit * 100.0,
                    confidence * 100.0
                ),
                Rule::Failure { limit, confidence } => {
                    format!("P(failure) at most {} % at {} % confidence", limit * 100.0, confidence * 100.0)
                }
            });
            gates.push(Gate { name, rule });
        }
        let seed = self.seed.unwrap_or(0);
        let dims = self.uncertain.len().max(1);
        if robustness {
            Sampler::new(self.design.design(), dims, samples, seed)
                .map_err(|e| src.error("design", e.to_string()))?;
        }
        Ok(Robust {
            samples,
            seed,
            design: self.design,
            nominal_follows_plant: self.nominal_follows_plant,
            uncertain: self.uncertain,
            gates,
        })
    }
}

impl Robust {
    /// Column names of the sampled values: each uncertain parameter's path.
    pub fn parameter_names(&self) -> Vec<String> {
        self.uncertain.iter().map(|u| u.path.clone()).collect()
    }

    /// The sampler for these settings (checked at load time).
    pub fn sampler(&self, samples: u64, seed: u64) -> anyhow::Result<Sampler> {
        Sampler::new(self.design.design(), self.uncertain.len().max(1), samples, seed)
            .map_err(|e| anyhow::anyhow!("{e}"))
    }

    /// The parameter values of sample i.
    pub fn values(&self, sampler: &Sampler, i: u64) -> Vec<f64> {
        let mut u = vec![0.0; sampler.dims()];
        sampler.point(i, &mut u);
        self.uncertain.iter().zip(&u).map(|(p, &ui)| p.dist.quantile(ui)).collect()
    }

    /// The launch of one sample, or why its parameters are invalid.
    pub fn launch(&self, study: &Study, values: &[f64]) -> Result<Launch, String> {
        let set: Vec<(String, f64)> = self
            .uncertain
            .iter()
            .zip(values)
            .flat_map(|(u, &v)| std::iter::once(&u.path).chain(&u.also).map(move |p| (p.clone(), v)))
            .collect();
        let mut l = study.with_overrides(&set)?;
        if self.nominal_follows_plant {
            l.nominal = l.plant.clone();
            l.nominal_driveline = l.driveline;
        }
        Ok(l)
    }
}
