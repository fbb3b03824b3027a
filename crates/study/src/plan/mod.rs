//! Stage 2: what run i is. Run index → design point ([`design`]) → parameter values (each
//! uncertain parameter's quantile transform) → a checked launch (or the function's inputs). No
//! I/O: a pure function of the study, the sample count, the seed and the index.
//!
//! Without Sobol' indices run i is sample i, point i of a d-dimensional design. With them (the
//! Saltelli scheme: A. Saltelli et al., *Variance based sensitivity analysis of model output.
//! Design and estimator for the total sensitivity index*, Comput. Phys. Commun. 181, 2010) the
//! design has 2d dimensions and the runs come in blocks of d + 2: run `i = b (d + 2) + k` is row
//! k of block b, where block b is point b of the 2d-dimensional design, A_b its first d
//! coordinates and B_b its last d; row 0 is A_b, row 1 is B_b, row 2 + j is A_b with coordinate
//! j taken from B_b (A_B^(j)). The A rows are the distribution's samples; a block's replicate is
//! its point's.

pub mod design;

use clutch::Launch;

use crate::spec::{OverrideError, Study};
use design::Sampler;

/// The samples of one run of a robustness study: its design over the study's uncertain
/// parameters. Cheap to share between threads.
pub struct Plan<'a> {
    /// The study.
    pub study: &'a Study,
    /// The design's points.
    pub sampler: Sampler,
    /// Samples (design points; with Sobol' indices, blocks).
    pub samples: u64,
}

impl<'a> Plan<'a> {
    /// The plan of `samples` samples with this seed (the design's rules were checked with the
    /// study, for the file's sample count; a count from the command line is checked here).
    pub fn new(study: &'a Study, samples: u64, seed: u64) -> Result<Plan<'a>, crate::Error> {
        let r = &study.robust;
        let sampler = Sampler::new(r.design, r.design_dims(), samples, seed, r.replicates)
            .map_err(|e| crate::Error::Refused(e.to_string()))?;
        Ok(Plan { study, sampler, samples })
    }

    /// The runs of the plan: its samples, or samples × (d + 2) with Sobol' indices.
    pub fn runs(&self) -> u64 {
        self.study.robust.runs(self.samples)
    }

    /// The parameter values of run i, in the order of the `[[uncertain]]` entries.
    pub fn values(&self, i: u64) -> Vec<f64> {
        let r = &self.study.robust;
        let (block, row) = (i / r.block_runs(), i % r.block_runs());
        let mut u = vec![0.0; self.sampler.dims()];
        self.sampler.point(block, &mut u);
        let d = r.uncertain.len();
        if r.sobol_indices {
            // Row 0: A; row 1: B; row 2 + j: A with coordinate j of B.
            match row {
                0 => u.truncate(d),
                1 => {
                    u.drain(..d);
                }
                _ => {
                    let j = row as usize - 2;
                    u[j] = u[d + j];
                    u.truncate(d);
                }
            }
        }
        r.uncertain.iter().zip(&u).map(|(p, &ui)| p.dist.quantile(ui)).collect()
    }

    /// The launch of one sample's values, or why the model rejects them.
    pub fn launch(&self, values: &[f64]) -> Result<Launch, OverrideError> {
        let r = &self.study.robust;
        let set: Vec<(String, f64)> = r
            .uncertain
            .iter()
            .zip(values)
            .flat_map(|(u, &v)| std::iter::once(&u.path).chain(&u.also).map(move |p| (p.clone(), v)))
            .collect();
        let mut l = self.study.model.with_overrides(&set)?;
        if r.nominal_follows_plant {
            l.nominal = l.plant.clone();
            l.nominal_driveline = l.driveline;
        }
        Ok(l)
    }
}
