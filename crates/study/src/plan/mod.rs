//! Stage 2: what sample i is. Sample index → design point ([`design`]) → parameter values
//! (each uncertain parameter's quantile transform) → a checked launch. No I/O: a pure function
//! of the study, the sample count, the seed and the index.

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
}

impl<'a> Plan<'a> {
    /// The plan of `samples` samples with this seed (the design's rules were checked with the
    /// study, for the file's sample count; a count from the command line is checked here).
    pub fn new(study: &'a Study, samples: u64, seed: u64) -> Result<Plan<'a>, crate::Error> {
        let r = &study.robust;
        let sampler = Sampler::new(r.design, r.dims(), samples, seed)
            .map_err(|e| crate::Error::Refused(e.to_string()))?;
        Ok(Plan { study, sampler })
    }

    /// The parameter values of sample i, in the order of the `[[uncertain]]` entries.
    pub fn values(&self, i: u64) -> Vec<f64> {
        let mut u = vec![0.0; self.sampler.dims()];
        self.sampler.point(i, &mut u);
        self.study.robust.uncertain.iter().zip(&u).map(|(p, &ui)| p.dist.quantile(ui)).collect()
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
