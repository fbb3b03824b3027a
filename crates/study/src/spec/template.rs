//! Starting study files for `study init KIND`: every important key of the kind written out with
//! the `paper` preset's value, its unit and what it means, so a newcomer edits numbers instead of
//! looking up keys. The fragments live in `crates/study/templates/`; a test checks that each
//! kind's file passes `check` without warnings.

use super::Kind;

const CLUTCH: &str = include_str!("../../templates/clutch.toml");
const MODEL: &str = include_str!("../../templates/model.toml");
const CHARACTERISTIC: &str = include_str!("../../templates/characteristic.toml");
const LAUNCH: &str = include_str!("../../templates/launch.toml");
const ROBUSTNESS_HEAD: &str = include_str!("../../templates/robustness.toml");
const ROBUSTNESS_TAIL: &str = include_str!("../../templates/robustness-tail.toml");
const FUNCTION: &str = include_str!("../../templates/function.toml");

/// A study name made from a file name: letters, digits, `-` and `_` kept, anything else `-`
/// (a name must be non-empty: `study` when nothing is left).
pub fn name_from(stem: &str) -> String {
    let n: String =
        stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '-' }).collect();
    if n.chars().all(|c| c == '-') { "study".to_string() } else { n }
}

/// The starting study of `kind`, named `name` (which must be a valid study name).
pub fn template(kind: Kind, name: &str) -> String {
    let (what, parts): (&str, &[&str]) = match kind {
        Kind::Characteristic => (
            "the static characteristic of a clutch: bearing load, clamp load, kiss point and transmissible torque over the bearing position",
            &[CLUTCH, CHARACTERISTIC],
        ),
        Kind::Launch => (
            "one closed-loop vehicle start-up, on the nominal plant and on perturbed plants",
            &[CLUTCH, MODEL, LAUNCH],
        ),
        Kind::Robustness => (
            "start-ups over sampled uncertain plant parameters, with statistics, charts and gates",
            &[ROBUSTNESS_HEAD, CLUTCH, MODEL, ROBUSTNESS_TAIL],
        ),
        Kind::Function => (
            "the robustness pipeline (designs, statistics, Sobol' indices, gates) on an analytic test function with exact answers",
            &[FUNCTION],
        ),
    };
    let required = if kind == Kind::Function {
        "Required: `name`, `kind`, the `[function]` section and one\n\
         # [[uncertain]] input each; no model sections. `study show FILE` lists the function and its\n\
         # inputs; studies/README.md documents each key.\n"
    } else {
        "Only `name` and `kind` are required: every other key takes the\n\
         # `paper` preset's value when left out (Table I of the paper). `study show FILE` lists every\n\
         # parameter with its value, unit and where it comes from; studies/README.md documents each key.\n"
    };
    let kind = kind.name();
    let mut s = format!(
        "# A `{kind}` study: {what}.\n\
         # Written by `study init {kind}`. {required}\
         #   study check FILE   validate (errors and unit warnings name the line)\n\
         #   study run FILE     run; outputs in reports/{name}/ (open index.html)\n\
         # Top-level keys come before the first [table].\n\
         name = \"{name}\"\n\
         description = \"My {kind} study.\"\n\
         kind = \"{kind}\"\n\
         preset = \"paper\"\n"
    );
    for p in parts {
        s.push_str(p);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{Source, Study};

    #[test]
    fn every_kind_has_a_template_that_checks_without_warnings() {
        for kind in Kind::ALL {
            let text = template(kind, "mine");
            let s = Study::check(Source { path: "mine.toml".into(), text: text.clone() })
                .unwrap_or_else(|e| panic!("{}: {e}\n{text}", kind.name()));
            assert_eq!((s.kind, s.name.as_str()), (kind, "mine"));
            assert!(s.warnings.is_empty(), "{}: {:?}", kind.name(), s.warnings);
            // Commented: every table and most keys say what they are.
            assert!(text.lines().filter(|l| l.contains('#')).count() > 20, "{}", kind.name());
        }
    }

    #[test]
    fn names_from_file_names_are_valid_study_names() {
        assert_eq!(name_from("my clutch.v2"), "my-clutch-v2");
        assert_eq!(name_from("é"), "study");
        assert_eq!(name_from("a_b-1"), "a_b-1");
    }
}
