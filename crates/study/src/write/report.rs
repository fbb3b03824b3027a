//! The report of a robustness study: SVG charts of the statistics and one `index.html` that
//! opens from the file system with no network.
//!
//! Charts: per metric a histogram with its gate limits, the empirical CDF with the p05/p50/p95
//! markers and a 95 % Dvoretzky–Kiefer–Wolfowitz band (ε = √(ln(2/0.05)/(2n))), a tornado chart of
//! the Spearman rank correlations, a scatter against each uncertain parameter; fan charts of the
//! launch signals (median, 25–75 % and 5–95 % bands, nominal drawn over them, see [`Fan`]); and a
//! breakdown of the samples by status.
//!
//! Colours: blue = the sample population, black = the nominal launch, red = limits and failures,
//! grey = confidence bands and markers.

use plotters::prelude::*;
use rayon::prelude::*;

use clutch::{Metrics, Sample, Status};

use super::plot::{Palette, axis, chart, drawable, extremes, legend, svg};
use crate::Result;
use crate::analysis::{Bands, Summary, bands};
use crate::exec::fan::{FAN_DT, FAN_SIGNALS, Fan, signal_value};
use crate::exec::{OutDir, SampleResult};
use crate::spec::robust::QuantileName;
use crate::spec::{Robust, Rule, Study};

fn range(vals: &[f64], extra: &[f64]) -> (f64, f64) {
    let (lo, hi) = extremes(vals.iter().chain(extra).copied());
    axis(lo, hi, 0.05)
}

/// Gate limits drawn on a metric's axis: (value, label).
pub fn gate_lines(robust: &Robust, m: usize) -> Vec<(f64, String)> {
    robust
        .gates
        .iter()
        .filter_map(|g| match &g.rule {
            Rule::Statistic { metric, limit, .. } if *metric == m => Some((*limit, g.name.clone())),
            Rule::Exceedance { metric, threshold, .. } if *metric == m => Some((*threshold, g.name.clone())),
            _ => None,
        })
        .collect()
}

/// Histogram of one metric with gate lines.
pub fn histogram(name: &str, vals: &[f64], gates: &[(f64, String)]) -> Result<String> {
    let lines: Vec<f64> = gates.iter().map(|g| g.0).collect();
    let (lo, hi) = range(vals, &lines);
    let bins = 40usize;
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in vals.iter().filter(|v| drawable(**v)) {
        counts[(((v - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.1 + 1.0;
    svg(|root| {
        let mut c = chart(&root, &format!("Histogram — {name}"), lo..hi, 0.0..top, 60)?;
        c.configure_mesh().x_desc(name).y_desc("samples").label_style(("sans-serif", 14)).draw()?;
        c.draw_series(counts.iter().enumerate().map(|(i, &n)| {
            let x0 = lo + i as f64 * w;
            Rectangle::new([(x0, 0.0), (x0 + w, n as f64)], Palette::BLUE.mix(0.7).filled())
        }))?
        .label(format!("{} samples", vals.iter().filter(|v| drawable(**v)).count()))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], Palette::BLUE.filled()));
        for (v, label) in gates {
            c.draw_series(LineSeries::new(vec![(*v, 0.0), (*v, top)], Palette::RED.stroke_width(2)))?
                .label(format!("gate: {label}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Palette::RED.stroke_width(2)));
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// Empirical CDF with p05/p50/p95 markers and the 95 % DKW band.
pub fn ecdf(name: &str, vals: &[f64]) -> Result<String> {
    let mut sorted: Vec<f64> = vals.iter().copied().filter(|v| drawable(*v)).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len().max(1) as f64;
    let eps = ((2.0f64 / 0.05).ln() / (2.0 * n)).sqrt();
    let (lo, hi) = range(&sorted, &[]);
    svg(|root| {
        let mut c = chart(&root, &format!("Empirical CDF — {name}"), lo..hi, 0.0..1.0, 60)?;
        c.configure_mesh()
            .x_desc(name)
            .y_desc("fraction of samples ≤ x")
            .label_style(("sans-serif", 14))
            .draw()?;
        // At most MAX_POINTS vertices: every k-th order statistic (and the last), so the file
        // stays small at a million samples; the step between two drawn vertices is below 1/MAX_POINTS.
        let k = sorted.len().div_ceil(MAX_POINTS).max(1);
        let step = |off: f64| -> Vec<(f64, f64)> {
            sorted
                .iter()
                .enumerate()
                .filter(|(i, _)| i % k == 0 || *i + 1 == sorted.len())
                .map(|(i, &v)| (v, ((i + 1) as f64 / n + off).clamp(0.0, 1.0)))
                .collect()
        };
        c.draw_series(LineSeries::new(step(eps), Palette::GREY.stroke_width(1)))?
            .label("95 % confidence band (DKW)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Palette::GREY.stroke_width(1)));
        c.draw_series(LineSeries::new(step(-eps), Palette::GREY.stroke_width(1)))?;
        c.draw_series(LineSeries::new(step(0.0), Palette::BLUE.stroke_width(2)))?
            .label("empirical CDF")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Palette::BLUE.stroke_width(2)));
        for (p, label) in [(0.05, "p05"), (0.5, "p50"), (0.95, "p95")] {
            if sorted.is_empty() {
                break;
            }
            let q = crate::analysis::stats::quantile_sorted(&sorted, p);
            c.draw_series(std::iter::once(Circle::new((q, p), 5, Palette::BLACK.filled())))?;
            // Label right of and above the marker, so that none leaves the plot area.
            let at = (q + 0.015 * (hi - lo), p + 0.035);
            c.draw_series(std::iter::once(Text::new(format!("{label} = {q:.4}"), at, ("sans-serif", 13))))?;
        }
        legend(&mut c, SeriesLabelPosition::LowerRight)?;
        Ok(())
    })
}

/// Most points drawn in one ECDF or scatter chart.
pub const MAX_POINTS: usize = 4000;

/// Scatter of a metric against a parameter; ρ is computed on every sample, the chart draws the
/// first [`MAX_POINTS`] samples by index (a design's leading points cover the ranges evenly).
pub fn scatter(metric: &str, param: &str, xs: &[f64], ys: &[f64]) -> Result<String> {
    let all: Vec<(f64, f64)> =
        xs.iter().zip(ys).filter(|(x, y)| drawable(**x) && drawable(**y)).map(|(x, y)| (*x, *y)).collect();
    let (ax, ay): (Vec<f64>, Vec<f64>) = all.iter().copied().unzip();
    let rho = crate::analysis::stats::spearman(&ax, &ay);
    let pts: Vec<(f64, f64)> = all.into_iter().take(MAX_POINTS).collect();
    let (px, py): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
    let (x0, x1) = range(&px, &[]);
    let (y0, y1) = range(&py, &[]);
    svg(|root| {
        let mut c = chart(
            &root,
            &format!(
                "{metric} against {param} — Spearman ρ = {}",
                rho.map_or("n/a".into(), |r| format!("{r:.3}"))
            ),
            x0..x1,
            y0..y1,
            70,
        )?;
        c.configure_mesh().x_desc(param).y_desc(metric).label_style(("sans-serif", 14)).draw()?;
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 2, Palette::BLUE.mix(0.5).filled())))?;
        Ok(())
    })
}

/// Tornado chart: Spearman correlation of each parameter with one metric, largest first.
pub fn tornado(metric: &str, params: &[String], rho: &[Option<f64>]) -> Result<String> {
    let mut rows: Vec<(String, f64)> =
        params.iter().zip(rho).map(|(p, r)| (p.clone(), r.unwrap_or(0.0))).collect();
    rows.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let n = rows.len();
    svg(|root| {
        let mut c = chart(
            &root,
            &format!("Sensitivity of {metric} (Spearman rank correlation)"),
            -1.0..1.0,
            -0.5..(n as f64 - 0.5),
            230,
        )?;
        let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
        c.configure_mesh()
            .x_desc("rank correlation ρ")
            .y_labels(n)
            .y_label_formatter(&|y: &f64| {
                let k = y.round();
                if (y - k).abs() > 1e-6 || k < 0.0 {
                    return String::new();
                }
                labels.get(n.saturating_sub(1 + k as usize)).cloned().unwrap_or_default()
            })
            .label_style(("sans-serif", 14))
            .draw()?;
        c.draw_series(rows.iter().enumerate().map(|(i, (_, r))| {
            let y = (n - 1 - i) as f64;
            let col = if *r >= 0.0 { Palette::BLUE } else { Palette::ORANGE };
            Rectangle::new([(0.0, y - 0.35), (*r, y + 0.35)], col.filled())
        }))?;
        Ok(())
    })
}

/// Samples by status.
pub fn status_chart(results: &[SampleResult]) -> Result<String> {
    // Every status, in name order (the bars' order since the first report).
    let mut rows: Vec<(String, usize)> = Status::ALL
        .iter()
        .map(|s| (s.name().to_string(), results.iter().filter(|r| r.status == *s).count()))
        .collect();
    rows.sort();
    let top = rows.iter().map(|r| r.1).max().unwrap_or(1) as f64 * 1.15 + 1.0;
    let n = rows.len();
    svg(|root| {
        let mut c = chart(&root, "Samples by status", -0.5..(n as f64 - 0.5), 0.0..top, 60)?;
        let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
        c.configure_mesh()
            .x_desc("status")
            .y_desc("samples")
            .x_labels(n)
            .x_label_formatter(&|x: &f64| {
                let k = x.round();
                if (x - k).abs() > 1e-6 || k < 0.0 {
                    String::new()
                } else {
                    labels.get(k as usize).cloned().unwrap_or_default()
                }
            })
            .disable_x_mesh()
            .label_style(("sans-serif", 14))
            .draw()?;
        c.draw_series(rows.iter().enumerate().map(|(i, (st, k))| {
            let col = if st == Status::Locked.name() { Palette::BLUE } else { Palette::RED };
            Rectangle::new([(i as f64 - 0.35, 0.0), (i as f64 + 0.35, *k as f64)], col.filled())
        }))?;
        c.draw_series(rows.iter().enumerate().map(|(i, (_, k))| {
            Text::new(k.to_string(), (i as f64 - 0.05, *k as f64 + top * 0.02), ("sans-serif", 14))
        }))?;
        Ok(())
    })
}

/// Fan chart of a signal's bands with the nominal launch over them.
pub fn fan_chart(b: &Bands, nominal: &[Sample]) -> Result<String> {
    let k = b.signal;
    let (title, unit, _, _, _) = FAN_SIGNALS[k];
    let points = b.quantiles[0].len();
    let t = |p: usize| p as f64 * FAN_DT;
    // Quantile q of FAN_QUANTILES (0.05, 0.25, 0.5, 0.75, 0.95) over time.
    let band = |q: usize| -> Vec<(f64, f64)> {
        b.quantiles[q].iter().enumerate().map(|(p, v)| (t(p), *v)).collect()
    };
    let nom: Vec<(f64, f64)> = nominal.iter().map(|s| (s.t, signal_value(k, s))).collect();
    let all: Vec<f64> = band(0).iter().chain(band(4).iter()).chain(nom.iter()).map(|p| p.1).collect();
    let (lo, hi) = range(&all, &[]);
    svg(|root| {
        let mut c = chart(&root, &format!("Fan chart — {title}"), 0.0..t(points - 1), lo..hi, 70)?;
        c.configure_mesh().x_desc("time t [s]").y_desc(unit).label_style(("sans-serif", 14)).draw()?;
        let area = |a: usize, b: usize| -> Vec<(f64, f64)> {
            let mut v = band(a);
            v.extend(band(b).into_iter().rev());
            v
        };
        c.draw_series(std::iter::once(Polygon::new(area(0, 4), Palette::BLUE.mix(0.18).filled())))?
            .label("5–95 % of samples")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], Palette::BLUE.mix(0.18).filled()));
        c.draw_series(std::iter::once(Polygon::new(area(1, 3), Palette::BLUE.mix(0.4).filled())))?
            .label("25–75 %")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], Palette::BLUE.mix(0.4).filled()));
        c.draw_series(LineSeries::new(band(2), Palette::BLUE.stroke_width(2)))?
            .label("median")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Palette::BLUE.stroke_width(2)));
        c.draw_series(LineSeries::new(nom, Palette::BLACK.stroke_width(2)))?
            .label("nominal launch")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], Palette::BLACK.stroke_width(2)));
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

use super::escape as esc;

fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

/// Largest study whose charts are drawn in parallel ([`write()`]).
const PARALLEL_CHARTS_MAX: usize = 200_000;

/// `f(0..n)`, on the rayon pool or in order; results in index order either way.
fn jobs(n: usize, parallel: bool, f: impl Fn(usize) -> Result<String> + Sync + Send) -> Vec<Result<String>> {
    if parallel { (0..n).into_par_iter().map(f).collect() } else { (0..n).map(f).collect() }
}

/// Writes every chart and index.html of a robustness study: its results in index order, their
/// summary, and the fan counts with the nominal launch's recorded signals (none for a merge of
/// old shards without counts).
pub fn write(
    study: &Study,
    study_path: &str,
    results: &[SampleResult],
    summary: &Summary,
    fan: Option<(&Fan, &[Sample])>,
    out: &OutDir,
) -> Result<()> {
    // A metric's charts (and the fan charts) are drawn in parallel up to PARALLEL_CHARTS_MAX
    // samples, one at a time above: at 10^6 samples drawing them at once took the peak memory
    // from 263 to 358 MB (the target is 300); at 10^4 it takes the report from ~0.16 to ~0.12 s.
    let parallel = results.len() <= PARALLEL_CHARTS_MAX;
    let mut body = header_html(study, study_path, results, summary);
    body.push_str("<h2>Samples by status</h2>\n");
    out.write("status.svg", status_chart(results)?)?;
    body.push_str("<img src=\"status.svg\" alt=\"samples by status\">\n");
    if let Some((fan, nominal)) = fan {
        body.push_str("<h2>Launch signals over all samples</h2>\n");
        let charts = jobs(FAN_SIGNALS.len(), parallel, |k| fan_chart(&bands(fan, k), nominal));
        for (k, svg) in charts.into_iter().enumerate() {
            let file = format!("{}.svg", FAN_SIGNALS[k].2);
            out.write(&file, svg?)?;
            body.push_str(&format!("<img src=\"{file}\" alt=\"{}\">\n", FAN_SIGNALS[k].0));
        }
    }
    body.push_str("<h2>Metrics</h2>\n");
    // One metric at a time: at 10^6 samples each metric's column is 8 MB, and the memory target
    // leaves no room to hold two metrics' at once.
    for m in 0..Metrics::COUNT {
        body.push_str(&metric_charts(study, results, summary, m, parallel, out)?);
    }
    let title = esc(&study.name);
    let html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title>\n<style>\
body{{font-family:sans-serif;max-width:1700px;margin:2em auto;padding:0 1em;color:#222}}\
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:4px 8px;text-align:left;font-size:14px}}\
td.pass{{background:#d8f0d8;font-weight:bold}}td.fail{{background:#f6d0d0;font-weight:bold;color:#a00}}\
img{{width:800px;max-width:100%;margin:4px}}img.small{{width:400px}}pre{{background:#f6f6f6;padding:1em;overflow:auto;font-size:12px}}\
</style></head><body>\n{body}</body></html>\n"
    );
    out.write("index.html", html)
}

/// The `study replay` command that re-runs sample `index` of this run.
fn replay_command(study: &Study, study_path: &str, index: u64) -> String {
    format!(
        "<code>study replay {} --sample {index} --samples {} --seed {} --out reports/{}-sample-{index}</code>",
        esc(study_path),
        study.robust.samples,
        study.robust.seed,
        esc(&study.name),
    )
}

/// The page down to the statistics table: title, run, gates, worst samples, parameters, the
/// study file, the statistics.
fn header_html(study: &Study, study_path: &str, results: &[SampleResult], summary: &Summary) -> String {
    let mut body = String::new();
    body.push_str(&format!(
        "<h1>Robustness study — {}</h1>\n<p>{}</p>\n",
        esc(&study.name),
        esc(&study.description)
    ));
    body.push_str(&format!(
        "<p>{} samples ({} design, seed {}), {} failed. Controller nominal characteristic: {}.</p>\n",
        summary.samples,
        summary.design,
        summary.seed,
        summary.failed,
        if study.robust.nominal_follows_plant { "follows the sampled plant" } else { "stays nominal" }
    ));
    body.push_str("<h2>Gates</h2>\n<table><tr><th>gate</th><th>verdict</th><th>value</th><th>limit</th><th>detail</th></tr>\n");
    for v in &summary.gates {
        body.push_str(&format!(
            "<tr><td>{}</td><td class=\"{}\">{}</td><td>{:.6}</td><td>{}</td><td>{}</td></tr>\n",
            esc(&v.name),
            if v.passed { "pass" } else { "fail" },
            if v.passed { "PASS" } else { "FAIL" },
            v.value,
            v.limit,
            esc(&v.detail)
        ));
    }
    body.push_str("</table>\n<h2>Worst samples of the gated metrics</h2>\n<ul>\n");
    let mut gated: Vec<usize> = study
        .robust
        .gates
        .iter()
        .filter_map(|g| match g.rule {
            Rule::Statistic { metric, .. } | Rule::Exceedance { metric, .. } => Some(metric),
            Rule::Failure { .. } => None,
        })
        .collect();
    gated.sort();
    gated.dedup();
    for m in gated {
        let lower_is_better = Metrics::TABLE[m].lower_is_better;
        let worst = results.iter().filter(|r| r.metrics[m].is_finite()).max_by(|a, b| {
            let (x, y) = (a.metrics[m], b.metrics[m]);
            if lower_is_better { x.total_cmp(&y) } else { y.total_cmp(&x) }
        });
        if let Some(w) = worst {
            let name = Metrics::NAMES[m];
            body.push_str(&format!(
                "<li>{name}: sample {} ({name} = {:.6}) — {} (<a href=\"samples.csv\">samples.csv</a>, row {})</li>\n",
                w.index,
                w.metrics[m],
                replay_command(study, study_path, w.index),
                w.index + 1
            ));
        }
    }
    if let Some(f) = results.iter().find(|r| r.failed()) {
        body.push_str(&format!(
            "<li>first failed sample: {} ({}: {}) — {}</li>\n",
            f.index,
            esc(f.status.name()),
            esc(&f.reason),
            replay_command(study, study_path, f.index)
        ));
    }
    body.push_str("</ul>\n<h2>Uncertain parameters</h2>\n<table><tr><th>path</th><th>also sets</th><th>distribution</th></tr>\n");
    for u in &study.robust.uncertain {
        body.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td></tr>\n",
            esc(&u.path),
            esc(&u.also.join(", ")),
            esc(&u.dist.describe())
        ));
    }
    body.push_str("</table>\n<h2>Base parameters</h2>\n<pre>");
    body.push_str(&esc(&study.source.text));
    body.push_str("</pre>\n<p>Every parameter not in the file takes the <code>paper</code> preset (Table I and the defaults of docs/model.md; see studies/README.md).</p>\n");
    body.push_str(&statistics_html(summary));
    body
}

/// The statistics table: one row per metric of the table.
fn statistics_html(summary: &Summary) -> String {
    let mut t = String::from(
        "<h2>Statistics</h2>\n<table><tr><th>metric</th><th>n</th><th>mean</th><th>std</th><th>min</th><th>p05</th><th>p50</th><th>p95</th><th>p99</th><th>max</th><th>p95 95 % CI</th></tr>\n",
    );
    let dash = || "—".to_string();
    for (name, m) in Metrics::NAMES.iter().zip(&summary.metrics.0) {
        let f = |v: f64| if v.is_finite() { format!("{v:.4}") } else { dash() };
        let cells = match &m.stats {
            None => vec![dash(); 8],
            Some(st) => {
                let s = &st.summary;
                let mut c = vec![f(s.mean), f(s.std), f(s.min)];
                c.extend(QuantileName::ALL.iter().map(|q| f(s.quantile(*q))));
                c.push(f(s.max));
                c
            }
        };
        let ci =
            m.stats.as_ref().and_then(|s| s.ci95[QuantileName::P95.name()]).map_or_else(dash, |[a, b]| {
                let g = |v: f64| if v.is_finite() { format!("{v:.4}") } else { "NaN".to_string() };
                format!("[{}, {}]", g(a), g(b))
            });
        t.push_str(&format!("<tr><td>{name}</td><td>{}</td>", m.n));
        for c in cells {
            t.push_str(&format!("<td>{c}</td>"));
        }
        t.push_str(&format!("<td>{ci}</td></tr>\n"));
    }
    t.push_str("</table>\n");
    t
}

/// Draws metric m's histogram, ECDF, tornado and scatters; returns its section of the page.
fn metric_charts(
    study: &Study,
    results: &[SampleResult],
    summary: &Summary,
    m: usize,
    parallel: bool,
    out: &OutDir,
) -> Result<String> {
    let name = Metrics::NAMES[m];
    let params = &summary.parameters;
    let col: Vec<f64> = results.iter().map(|r| r.metrics[m]).collect();
    let (h, e, t) = (format!("hist_{name}.svg"), format!("ecdf_{name}.svg"), format!("tornado_{name}.svg"));
    let rho: Vec<Option<f64>> = params.iter().map(|p| summary.sensitivity.0[m][p]).collect();
    let scatters: Vec<String> = params.iter().map(|p| format!("scatter_{name}_{}.svg", slug(p))).collect();
    let charts = jobs(3 + params.len(), parallel, |job| match job {
        0 => histogram(name, &col, &gate_lines(&study.robust, m)),
        1 => ecdf(name, &col),
        2 => tornado(name, params, &rho),
        _ => {
            let j = job - 3;
            let xs: Vec<f64> = results.iter().map(|r| r.values[j]).collect();
            scatter(name, &params[j], &xs, &col)
        }
    });
    for (file, svg) in [&h, &e, &t].into_iter().chain(&scatters).zip(charts) {
        out.write(file, svg?)?;
    }
    let mut section = format!(
        "<h3>{name}</h3>\n<img src=\"{h}\" alt=\"histogram\"><img src=\"{e}\" alt=\"ECDF\"><img src=\"{t}\" alt=\"sensitivity\">\n"
    );
    for (p, f) in params.iter().zip(&scatters) {
        section.push_str(&format!("<img class=\"small\" src=\"{f}\" alt=\"{name} against {}\">\n", esc(p)));
    }
    Ok(section)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::fan::FAN_BINS;
    use clutch::controller::RPM;
    use clutch::launch::LaunchState as S;

    #[test]
    fn histogram_shows_gate_lines_and_labels() {
        let vals: Vec<f64> = (0..100).map(|i| i as f64 / 10.0).collect();
        let s = histogram("slip_time_s", &vals, &[(8.5, "p95 of slip_time_s at most 8.5".into())]).unwrap();
        assert!(s.contains("Histogram — slip_time_s"));
        assert!(s.contains("gate: p95 of slip_time_s at most 8.5"));
        assert!(s.contains("#D62728") || s.contains("#d62728"), "the gate line is drawn in red");
        assert!(s.contains("100 samples"));
    }

    #[test]
    fn ecdf_has_markers_and_band() {
        let vals: Vec<f64> = (0..200).map(|i| i as f64).collect();
        let s = ecdf("jerk_peak_m_s3", &vals).unwrap();
        assert!(s.contains("p50 = 99.5"), "type-7 median of 0..199");
        assert!(s.contains("95 % confidence band (DKW)"));
    }

    #[test]
    fn fan_quantiles_are_within_a_bin() {
        let mut fan = Fan::new(0.02);
        let mut a = Fan::new(0.02);
        // 1000 launches with engine speed i rpm at every grid point.
        for i in 0..1000 {
            let mut s = Sample {
                t: 0.0,
                y: nalgebra::SVector::zeros(),
                mode: clutch::Mode::Locked,
                tf: 0.0,
                te_ref: 0.0,
                x_ref: 0.0,
                we_ref: 0.0,
                wc_ref: 0.0,
                accel: 0.0,
                jerk: 0.0,
            };
            s.y[S::WE] = (i as f64 + 0.5) * RPM;
            let traj: Vec<Sample> = (0..3)
                .map(|p| {
                    let mut x = s;
                    x.t = p as f64 * FAN_DT;
                    x
                })
                .collect();
            if i % 2 == 0 { fan.add(&traj) } else { a.add(&traj) }
        }
        fan.merge(&a);
        let width = 2500.0 / FAN_BINS as f64;
        for q in [0.05, 0.25, 0.5, 0.75, 0.95] {
            let exact = q * 1000.0;
            assert!((fan.quantile(0, 1, q) - exact).abs() <= width, "q {q}: {}", fan.quantile(0, 1, q));
        }
        let svg = fan_chart(&bands(&fan, 0), &[]).unwrap();
        assert!(
            svg.contains("5–95 % of samples") && svg.contains("median") && svg.contains("nominal launch")
        );
    }

    #[test]
    fn tornado_and_status_render_labels() {
        let s =
            tornado("slip_time_s", &["clutch.mu".into(), "clutch.pad.r0".into()], &[Some(-0.8), Some(0.1)])
                .unwrap();
        assert!(s.contains("clutch.mu") && s.contains("clutch.pad.r0"));
        let mut r = SampleResult::failure(0, Box::new([]), "");
        r.status = Status::Stalled;
        let s = status_chart(&[r]).unwrap();
        assert!(s.contains("stalled") && s.contains("no-lock-up"));
    }
}
