//! A tuning's results as typed values: each candidate's measures on the common samples, the
//! slack of its gates, its violation and cost, the starts, the chosen candidate, the Pareto front
//! and the re-validation (the search itself: `kinds::tuning`).

use serde::Serialize;

use super::Verdict;
use super::compare::Compared;
use crate::spec::Rule;
use crate::spec::tuning::Tuning;

/// What a candidate's evaluation measured on the common samples (what the journal keeps).
#[derive(Clone, Debug, PartialEq)]
pub struct Measures {
    /// The objective's statistic (failed samples counted as the worst value).
    pub objective: f64,
    /// Each gate's value (a statistic, or a probability's upper bound), in the gates' order.
    pub gates: Vec<f64>,
    /// The Pareto chart's second statistic.
    pub pareto: f64,
    /// Samples whose launch failed.
    pub failed: u64,
}

impl Measures {
    /// Whether two measures are the same bit for bit (NaN included).
    pub fn same_bits(&self, other: &Measures) -> bool {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        same(self.objective, other.objective)
            && same(self.pareto, other.pareto)
            && self.failed == other.failed
            && self.gates.len() == other.gates.len()
            && self.gates.iter().zip(&other.gates).all(|(a, b)| same(*a, *b))
    }
}

impl Candidate {
    /// What its evaluation measured.
    pub fn measures(&self) -> Measures {
        Measures {
            objective: self.objective,
            gates: self.gate_values.clone(),
            pareto: self.pareto,
            failed: self.failed,
        }
    }
}

/// An evaluated candidate.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    /// Evaluation order (0: the study's calibration).
    pub index: usize,
    /// The start whose search evaluated it first.
    pub start: usize,
    /// Launches spent when it was done (the search's budget counts these).
    pub launches: u64,
    /// The decision variables' values, in the file's order.
    pub values: Vec<f64>,
    /// The objective's statistic.
    pub objective: f64,
    /// Each gate's value.
    pub gate_values: Vec<f64>,
    /// Each gate's slack (a fraction of its limit; ≥ margin: passes with the margin).
    pub slack: Vec<f64>,
    /// Σ max(0, margin − slack) (0: feasible).
    pub violation: f64,
    /// Every gate passes with the margin.
    pub feasible: bool,
    /// The Pareto chart's second statistic.
    pub pareto: f64,
    /// Failed samples.
    pub failed: u64,
    /// The search's cost of the candidate (inside the box).
    pub cost: f64,
}

/// How one start ended.
#[derive(Clone, Debug, Serialize)]
pub struct StartRun {
    /// Its number (0: the study's calibration).
    pub start: usize,
    /// Its first point in the parameters' units.
    pub from: Vec<f64>,
    /// Candidates it evaluated first (cached points are not counted again).
    pub candidates: usize,
    /// Its best candidate (by cost).
    pub best: Option<usize>,
    /// Why it stopped: converged, iterations, budget, or skipped (no budget left for its
    /// simplex).
    pub stopped: &'static str,
}

/// The search's result.
pub struct Tuned {
    /// Every distinct candidate, in evaluation order.
    pub candidates: Vec<Candidate>,
    /// The starts.
    pub starts: Vec<StartRun>,
    /// The chosen candidate.
    pub best: usize,
    /// |objective| of the study's calibration, the objective's unit in the cost.
    pub scale: f64,
    /// Launches spent.
    pub launches: u64,
}

/// A gate's slack: how far its value passes the limit, as a fraction of |limit| (of 1 when the
/// limit is 0); negative when it fails, −∞ when the value is undefined. Statistic gates
/// `at_most`: (limit − value)/|limit|, `at_least`: (value − limit)/|limit|; probability gates:
/// (limit − upper bound)/limit.
pub fn slack(rule: &Rule, value: f64) -> f64 {
    let (limit, above) = match *rule {
        Rule::Statistic { limit, upper, .. } => (limit, !upper),
        Rule::Exceedance { limit, .. } | Rule::Failure { limit, .. } | Rule::Subset { limit, .. } => {
            (limit, false)
        }
    };
    let norm = if limit == 0.0 { 1.0 } else { limit.abs() };
    let s = if above { (value - limit) / norm } else { (limit - value) / norm };
    if s.is_nan() { f64::NEG_INFINITY } else { s }
}

/// Most a gate adds to the violation (an undefined value's −∞ slack).
const MAX_VIOLATION: f64 = 1e6;
/// The cost of an undefined objective, in units of the study's calibration's objective.
const UNDEFINED_OBJECTIVE: f64 = 1e6;

/// The derived figures of a candidate's measures.
pub fn assess(
    t: &Tuning,
    index: usize,
    start: usize,
    launches: u64,
    z: &[f64],
    m: Measures,
    scale: f64,
) -> Candidate {
    let slack: Vec<f64> = t.gates().iter().zip(&m.gates).map(|(g, &v)| slack(&g.rule, v)).collect();
    let violation = slack.iter().fold(0.0, |v, &s| v + (t.margin - s).clamp(0.0, MAX_VIOLATION));
    let sign = if t.maximise { -1.0 } else { 1.0 };
    let objective = if m.objective.is_finite() { sign * m.objective / scale } else { UNDEFINED_OBJECTIVE };
    Candidate {
        index,
        start,
        launches,
        values: t.values(z).into_iter().map(|(_, v)| v).collect(),
        objective: m.objective,
        gate_values: m.gates,
        feasible: violation == 0.0,
        slack,
        violation,
        pareto: m.pareto,
        failed: m.failed,
        // An infeasible candidate's failed samples add to its cost: a plateau of undefined gates
        // (each at most MAX_VIOLATION) still slopes towards fewer failures.
        cost: objective
            + t.search.penalty
                * (violation
                    + if violation > 0.0 { m.failed as f64 / t.study.robust.samples as f64 } else { 0.0 }),
    }
}

/// `p95 of slip_time_s`.
pub fn objective_name(t: &Tuning) -> String {
    format!("{} of {}", t.objective.statistic.name(), t.study.robust.metrics[t.objective.metric].name)
}

/// The chosen candidate: the feasible one with the smallest objective (the first on ties), else
/// the one with the smallest violation (and share of failed samples).
pub fn choose(candidates: &[Candidate]) -> usize {
    let key = |c: &Candidate| if c.feasible { (0, c.cost, 0) } else { (1, c.violation, c.failed) };
    candidates
        .iter()
        .min_by(|a, b| {
            let (x, y) = (key(a), key(b));
            x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)).then(a.index.cmp(&b.index))
        })
        .map_or(0, |c| c.index)
}

/// The re-validation: both sides' gate verdicts and the comparison.
pub struct Revalidated {
    /// The study's calibration's verdicts on the fresh samples.
    pub start: Vec<Verdict>,
    /// The tuned calibration's.
    pub tuned: Vec<Verdict>,
    /// The comparison (regression gates, paired differences).
    pub compared: Compared,
}

/// The feasible candidates not dominated in (Pareto statistic, objective), each minimised or
/// maximised as the file says, sorted by the Pareto statistic.
pub fn pareto_front(t: &Tuning, candidates: &[Candidate]) -> Vec<usize> {
    let sign = |max: bool| if max { -1.0 } else { 1.0 };
    let key = |c: &Candidate| (sign(t.pareto_maximise) * c.pareto, sign(t.maximise) * c.objective);
    let ok: Vec<&Candidate> =
        candidates.iter().filter(|c| c.feasible && c.pareto.is_finite() && c.objective.is_finite()).collect();
    let mut front: Vec<&Candidate> = ok
        .iter()
        .copied()
        .filter(|a| {
            let (ax, ay) = key(a);
            !ok.iter().any(|b| {
                let (bx, by) = key(b);
                bx <= ax && by <= ay && (bx < ax || by < ay)
            })
        })
        .collect();
    front.sort_by(|a, b| a.pareto.total_cmp(&b.pareto).then(a.index.cmp(&b.index)));
    front.dedup_by(|a, b| a.pareto == b.pareto && a.objective == b.objective);
    front.iter().map(|c| c.index).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{Statistic, robust::QuantileName};

    fn stat(limit: f64, upper: bool) -> Rule {
        Rule::Statistic { metric: 0, statistic: Statistic::Quantile(QuantileName::P95), limit, upper }
    }

    #[test]
    fn slack_is_the_fraction_of_the_limit_a_gate_passes_by() {
        assert_eq!(slack(&stat(200.0, true), 150.0), 0.25);
        assert_eq!(slack(&stat(200.0, true), 250.0), -0.25);
        assert_eq!(slack(&stat(-200.0, true), -250.0), 0.25);
        assert_eq!(slack(&stat(800.0, false), 1000.0), 0.25);
        assert_eq!(slack(&stat(0.0, true), -0.5), 0.5);
        let p = Rule::Failure { limit: 0.01, confidence: 0.95 };
        assert_eq!(slack(&p, 0.0025), 0.75);
        assert_eq!(slack(&stat(200.0, true), f64::NAN), f64::NEG_INFINITY);
        assert_eq!(slack(&stat(200.0, true), f64::INFINITY), f64::NEG_INFINITY);
    }
}
