//! Stage 6: the study kinds, each composing the stages before it (computing kept apart from
//! drawing): [`characteristic`] (the static model, Figs. 5–10), [`launch`] (one start-up, nominal
//! and perturbed, Fig. 11) and [`robustness`] (sampled start-ups: statistics, gates, report;
//! shards, merge, replay, bench).

pub mod characteristic;
pub mod launch;
pub mod robustness;
