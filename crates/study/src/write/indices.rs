//! The report's sections on interval convergence and Sobol' indices: per gate a chart of its
//! estimate and 95 % interval over the prefixes of R · 2^k samples with its limit, and a sentence
//! (half-width, samples that would halve it); per metric a bar chart of S_i and S_Ti with their
//! intervals (title: the interaction share 1 − Σ S_i) and a chart of the indices over the
//! prefixes; a function study's exact indices beside the estimates.

use plotters::prelude::*;

use super::plot::{Axis, Frame, Glyph, Palette, axis, draw};
use super::{escape as esc, number};
use crate::Result;
use crate::analysis::Summary;
use crate::analysis::convergence::Series;
use crate::analysis::sobol::Indices;
use crate::exec::OutDir;
use crate::spec::Study;
use crate::spec::function::Exact;
use crate::spec::params::param_label;

/// `[lo, hi]` of an interval as text.
fn interval(ci: Option<[f64; 2]>) -> String {
    ci.map_or_else(|| "—".to_string(), |[a, b]| format!("[{}, {}]", number(a), number(b)))
}

/// The vertical range of estimates and intervals (and extra values), padded.
fn y_range(vals: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = super::plot::extremes(vals.into_iter().filter(|v| v.is_finite()));
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    axis(lo, hi, 0.08)
}

/// A gate's estimate and interval over the prefixes, with its limit.
pub fn convergence_chart(s: &Series, unit: &str) -> Result<String> {
    let names: Vec<String> = s.points.iter().map(|p| p.n.to_string()).collect();
    let y = y_range(
        s.points
            .iter()
            .flat_map(|p| [p.estimate].into_iter().chain(p.ci95.into_iter().flatten()))
            .chain(s.limit),
    );
    let unit = if unit.is_empty() { "–" } else { unit };
    let frame = Frame {
        title: format!("Convergence — {}", s.name),
        x: Axis::names("samples n (prefixes of R · 2^k) [–]", names),
        y: Axis::values(format!("estimate [{unit}]"), y),
    };
    draw(&frame, |c| {
        let band: Vec<(usize, [f64; 2])> =
            s.points.iter().enumerate().filter_map(|(i, p)| p.ci95.map(|ci| (i, ci))).collect();
        let lo: Vec<(f64, f64)> = band.iter().map(|(i, ci)| (*i as f64, ci[0].max(y.0))).collect();
        let hi: Vec<(f64, f64)> = band.iter().map(|(i, ci)| (*i as f64, ci[1].min(y.1))).collect();
        if band.len() >= 2 {
            c.band(&lo, &hi, Palette::BLUE.mix(0.2))?;
        }
        for ((x, a), (_, b)) in lo.iter().zip(&hi) {
            c.line(&[(*x, *a), (*x, *b)], Palette::BLUE, 1.5, false)?;
        }
        c.entry("95 % interval", Glyph::Fill(Palette::BLUE.mix(0.2)));
        let est: Vec<(f64, f64)> = s.points.iter().enumerate().map(|(i, p)| (i as f64, p.estimate)).collect();
        c.line(&est, Palette::BLUE, 2.0, false)?;
        c.dots(&est, 3.0, Palette::BLUE.to_rgba())?;
        c.entry("estimate", Glyph::Line(Palette::BLUE.to_rgba(), 2.0, false));
        if let Some(l) = s.limit {
            let n = s.points.len().max(1) as f64;
            c.line(&[(-0.5, l), (n - 0.5, l)], Palette::RED, 2.0, false)?;
            c.entry(format!("limit {}", number(l)), Glyph::Line(Palette::RED.to_rgba(), 2.0, false));
        }
        Ok(())
    })
}

/// One metric's indices over the prefixes: S_T solid, S dashed, a colour per parameter.
pub fn index_convergence_chart(label: &str, series: &[&Series], params: &[String]) -> Result<String> {
    let Some(longest) = series.iter().max_by_key(|s| s.points.len()) else {
        return Err(crate::Error::Chart("no index series".into()));
    };
    let names: Vec<String> = longest.points.iter().map(|p| p.n.to_string()).collect();
    let pos = |n: u64| names.iter().position(|m| *m == n.to_string()).unwrap_or(0) as f64;
    // The estimates and [0, 1]; the early prefixes' wide intervals are cut at the frame.
    let y = y_range(series.iter().flat_map(|s| s.points.iter().map(|p| p.estimate)).chain([0.0, 1.0]));
    let frame = Frame {
        title: format!("Sobol' indices over the samples — {label}"),
        x: Axis::names("samples n (prefixes of R · 2^k) [–]", names.clone()),
        y: Axis::values("index [–]", y),
    };
    draw(&frame, |c| {
        for s in series {
            let j = params.iter().position(|p| Some(p) == s.parameter.as_ref()).unwrap_or(0);
            let color = Palette::SERIES[j % Palette::SERIES.len()];
            let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (pos(p.n), p.estimate)).collect();
            let dashed = s.kind == "first";
            for p in &s.points {
                if let Some([a, b]) = p.ci95 {
                    let x = pos(p.n) + if dashed { 0.08 } else { -0.08 };
                    c.line(&[(x, a.max(y.0)), (x, b.min(y.1))], color, 1.0, false)?;
                }
            }
            c.line(&pts, color, if dashed { 1.5 } else { 2.0 }, dashed)?;
            let p = s.parameter.as_deref().unwrap_or("");
            c.entry(
                format!("{} {}", if dashed { "S" } else { "S_T" }, short(p)),
                Glyph::Line(color.to_rgba(), 2.0, dashed),
            );
        }
        Ok(())
    })
}

/// A parameter's short name: the last part of its path (`clutch.mu` → `mu`).
fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// One metric's S_i and S_Ti with their intervals, a row per parameter.
pub fn sobol_chart(label: &str, ix: &Indices, params: &[String], exact: Option<&Exact>) -> Result<String> {
    let n = params.len();
    let names: Vec<String> = params.iter().rev().map(|p| param_label(p)).collect();
    let all = params.iter().flat_map(|p| {
        let (s, t) = (ix.first[p], ix.total[p]);
        [s.estimate, t.estimate]
            .into_iter()
            .chain(s.ci95.into_iter().flatten())
            .chain(t.ci95.into_iter().flatten())
    });
    let (lo, hi) = super::plot::extremes(all.chain([0.0, 1.0]).filter(|v| v.is_finite()));
    let frame = Frame {
        title: format!(
            "Sobol' indices — {label}; interaction 1 − ΣS = {} {}",
            number(ix.interaction.estimate),
            interval(ix.interaction.ci95)
        ),
        x: Axis::values("variance share [–]", axis(lo.min(0.0), hi.max(1.0), 0.03)),
        y: Axis::names("uncertain parameter [–]", names),
    };
    draw(&frame, |c| {
        for (j, p) in params.iter().enumerate() {
            let y = (n - 1 - j) as f64;
            for (k, (e, color)) in
                [(ix.first[p], Palette::BLUE), (ix.total[p], Palette::ORANGE)].into_iter().enumerate()
            {
                let (y0, y1) = if k == 0 { (y + 0.02, y + 0.34) } else { (y - 0.34, y - 0.02) };
                c.boxes(&[((0.0, y0), (e.estimate, y1))], color.mix(0.8))?;
                if let Some([a, b]) = e.ci95 {
                    let ym = 0.5 * (y0 + y1);
                    c.line(&[(a, ym), (b, ym)], Palette::BLACK, 1.5, false)?;
                    c.line(&[(a, y0 + 0.06), (a, y1 - 0.06)], Palette::BLACK, 1.5, false)?;
                    c.line(&[(b, y0 + 0.06), (b, y1 - 0.06)], Palette::BLACK, 1.5, false)?;
                }
            }
            if let Some(x) = exact {
                c.dots(&[(x.first[j], y + 0.18), (x.total[j], y - 0.18)], 4.0, Palette::RED.to_rgba())?;
            }
        }
        c.entry("first order S_i", Glyph::Fill(Palette::BLUE.mix(0.8)));
        c.entry("total S_Ti", Glyph::Fill(Palette::ORANGE.mix(0.8)));
        c.entry("joint 95 % intervals (replicates)", Glyph::Line(Palette::BLACK.to_rgba(), 1.5, false));
        if exact.is_some() {
            c.entry("exact value", Glyph::Fill(Palette::RED.to_rgba()));
        }
        Ok(())
    })
}

/// The convergence section: a sentence and a chart per gate.
pub fn convergence_html(study: &Study, summary: &Summary, out: &OutDir) -> Result<String> {
    let gates: Vec<&Series> = summary.convergence.iter().filter(|s| s.kind == "gate").collect();
    if gates.is_empty() {
        return Ok(String::new());
    }
    let mut body = format!(
        "<h2>How sure: the gates' intervals</h2>\n<p>{}. Each gate's estimate and interval on the first n samples, n = R · 2^k (every replicate's first 2^k points), and on all of them.</p>\n<ul>\n",
        esc(&summary.intervals)
    );
    let mut imgs = String::new();
    for (k, s) in gates.iter().enumerate() {
        let unit = match &study.robust.gates[k].rule {
            crate::spec::Rule::Statistic { metric, .. } => study.robust.metrics[*metric].unit,
            _ => "",
        };
        body.push_str(&format!("<li>{}</li>\n", esc(&s.sentence(unit))));
        let file = format!("convergence_gate_{k}.svg");
        out.write(&file, convergence_chart(s, unit)?)?;
        imgs.push_str(&format!("<img src=\"{file}\" alt=\"convergence of {}\">\n", esc(&s.name)));
    }
    body.push_str("</ul>\n");
    body.push_str(&imgs);
    Ok(body)
}

/// The Sobol' section: per metric the table, the bar chart and the convergence chart.
pub fn sobol_html(study: &Study, summary: &Summary, out: &OutDir) -> Result<String> {
    let Some(sobol) = &summary.sobol else { return Ok(String::new()) };
    let r = &study.robust;
    let params = &summary.parameters;
    let exact = study
        .function
        .as_ref()
        .and_then(|f| f.exact(&r.uncertain.iter().map(|u| &u.dist).collect::<Vec<_>>()));
    let mut body = format!(
        "<h2>Which uncertainty drives the spread: Sobol' indices</h2>\n<p>First-order S_i: the share of the metric's variance that parameter i explains alone; total S_Ti: its share with every interaction it takes part in; 1 − ΣS_i: the share of interactions. Saltelli design: {} blocks of d + 2 = {} runs ({} runs); S_i by Saltelli et al. (2010), S_Ti by Jansen (1999); intervals from {} replicates, holding jointly at 95 % for a metric's 2d indices (each at 1 − 0.05/2d, Bonferroni). A block in which a run failed or left the metric undefined is dropped for that metric (counted below).{}</p>\n",
        summary.samples,
        r.block_runs(),
        summary.runs,
        r.replicates,
        if exact.is_some() { " Red dots: the exact values." } else { "" }
    );
    for (m, ix) in sobol.0.iter().enumerate() {
        let info = &r.metrics[m];
        let label = crate::spec::params::metric_label(info);
        let title = info.label;
        let Some(ix) = ix else {
            body.push_str(&format!(
                "<h3>{} <code>{}</code></h3>\n<p>No indices: the metric is constant or defined on fewer than two blocks.</p>\n",
                esc(&label),
                info.name
            ));
            continue;
        };
        body.push_str(&format!(
            "<h3>{} <code>{}</code></h3>\n<p>{} blocks used, {} dropped; variance {}. Interaction share 1 − ΣS_i = {} {}.</p>\n<table><tr><th>parameter</th><th>S_i</th><th>95 % interval</th><th>S_Ti</th><th>95 % interval</th>{}</tr>\n",
            esc(&label),
            info.name,
            ix.blocks,
            ix.dropped,
            number(ix.variance),
            number(ix.interaction.estimate),
            interval(ix.interaction.ci95),
            if exact.is_some() { "<th>exact S_i</th><th>exact S_Ti</th>" } else { "" }
        ));
        for (j, p) in params.iter().enumerate() {
            let (s, t) = (ix.first[p], ix.total[p]);
            let ex = exact.as_ref().map_or(String::new(), |x| {
                format!(
                    "<td class=\"num\">{}</td><td class=\"num\">{}</td>",
                    number(x.first[j]),
                    number(x.total[j])
                )
            });
            body.push_str(&format!(
                "<tr><td>{}</td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td>{ex}</tr>\n",
                esc(&param_label(p)),
                number(s.estimate),
                interval(s.ci95),
                number(t.estimate),
                interval(t.ci95)
            ));
        }
        body.push_str("</table>\n");
        let bars = format!("sobol_{}.svg", info.name);
        out.write(&bars, sobol_chart(title, ix, params, exact.as_ref())?)?;
        body.push_str(&format!("<img src=\"{bars}\" alt=\"Sobol' indices of {}\">\n", esc(&label)));
        let series: Vec<&Series> =
            summary.convergence.iter().filter(|s| s.kind != "gate" && s.metric == Some(info.name)).collect();
        if !series.is_empty() {
            let file = format!("sobol_convergence_{}.svg", info.name);
            out.write(&file, index_convergence_chart(title, &series, params)?)?;
            body.push_str(&format!(
                "<img src=\"{file}\" alt=\"Sobol' indices of {} over the samples\">\n",
                esc(&label)
            ));
        }
    }
    Ok(body)
}
