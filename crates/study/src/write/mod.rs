//! Stage 5: the files a study leaves, written from the typed results only: `summary.json` (the
//! serialisation of [`crate::analysis::Summary`]), `junit.xml`, the launch outputs, the SVG charts
//! and the HTML report.

use crate::analysis::Verdict;

pub mod characteristic;
pub mod launch;
pub mod plot;
pub mod report;

/// `s` with every control or text-direction character ([`crate::spec::unsafe_char`]) but those
/// in `keep`, and the non-characters U+FFFE and U+FFFF, written as `\u{..}`: text that may hold
/// TOML escapes such as `\u0007` or `\u001b` (keys, file names, reasons), made safe for a
/// terminal, XML and HTML.
pub fn visible(s: &str, keep: &[char]) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if (crate::spec::unsafe_char(c) && !keep.contains(&c)) || c == '\u{fffe}' || c == '\u{ffff}' {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// Escapes text for XML and HTML (text and attribute values): the markup characters as
/// entities, control characters other than tab, newline and carriage return (not allowed in
/// XML 1.0) as `\u{..}`.
pub fn escape(s: &str) -> String {
    visible(s, &['\t', '\n', '\r'])
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// junit.xml: one test case per gate.
pub fn junit_xml(study_name: &str, verdicts: &[Verdict]) -> String {
    let failures = verdicts.iter().filter(|v| !v.passed).count();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str(&format!(
        "<testsuites tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\">\n",
        verdicts.len(),
        escape(study_name),
        verdicts.len()
    ));
    for v in verdicts {
        x.push_str(&format!(
            "    <testcase classname=\"{}\" name=\"{}\"",
            escape(study_name),
            escape(&v.name)
        ));
        if v.passed {
            x.push_str(&format!(
                ">\n      <system-out>{}</system-out>\n    </testcase>\n",
                escape(&v.detail)
            ));
        } else {
            x.push_str(&format!(
                ">\n      <failure message=\"{}\">{}</failure>\n    </testcase>\n",
                escape(&format!("value {} against limit {}", v.value, v.limit)),
                escape(&v.detail)
            ));
        }
    }
    x.push_str("  </testsuite>\n</testsuites>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verdict(name: &str, passed: bool) -> Verdict {
        Verdict {
            name: name.into(),
            passed,
            value: 2.5,
            limit: 2.2,
            estimate: None,
            detail: "p95 of slip_time_s = 2.5 (limit at most 2.2; 0 failed samples counted as +inf)".into(),
        }
    }

    #[test]
    fn junit_counts_failures_and_escapes() {
        let x = junit_xml("a<b", &[verdict("ok & fine", true), verdict("p95 \"slip\"", false)]);
        assert!(x.contains("<testsuites tests=\"2\" failures=\"1\">"), "{x}");
        assert!(x.contains("name=\"a&lt;b\""), "{x}");
        assert!(x.contains("name=\"ok &amp; fine\""), "{x}");
        assert!(x.contains("<failure message=\"value 2.5 against limit 2.2\">"), "{x}");
        assert!(x.contains("name=\"p95 &quot;slip&quot;\""), "{x}");
        assert_eq!(x.matches("<testcase ").count(), 2);
        // Control characters (legal TOML escapes) never reach the XML.
        let x = junit_xml("s", &[verdict("bell\u{7} nul\u{0} esc\u{1b}[31m", false)]);
        assert!(x.contains("name=\"bell\\u{7} nul\\u{0} esc\\u{1b}[31m\""), "{x}");
        assert!(!x.chars().any(|c| c.is_control() && c != '\n'), "{x:?}");
    }
}
