//! Figs. 5–10 of the paper from the curves of a `characteristic` study
//! (`kinds::characteristic::compute`), its key numbers and its `index.html`.

use clutch::ContactEvolution;

use super::plot::{LineChart, Palette, Series};
use super::{escape, number};
use crate::Result;
use crate::exec::OutDir;
use crate::spec::Study;

/// A polyline (x, y) in the figure's units.
pub type Curve = Vec<(f64, f64)>;

/// What the figures draw.
pub struct Figures {
    /// Rows of `characteristic.csv` (x in mm first; columns of `kinds::characteristic::header`).
    pub rows: Vec<Vec<f64>>,
    /// Kiss point \[m\]: Fig. 7 stops there.
    pub kiss_point: f64,
    /// Fig. 5: closing and opening branches (x in mm, Fto in N).
    pub branches: [Curve; 2],
    /// Fig. 5: a path with reversals through the band.
    pub minor_loop: Curve,
    /// Fig. 6: inner radius (mm) against clamp load (N), per contact evolution.
    pub inner_radius: Vec<(ContactEvolution, Curve)>,
    /// Fig. 10: relative torque difference (%) per first-contact radius, with its label.
    pub first_contact: Vec<(String, Curve)>,
    /// Fig. 10's friction model, as words.
    pub model: String,
    /// Pre-charge at the wear, Fn0(w) \[N\].
    pub precharge: f64,
    /// The largest torque of the clutch's friction model over the sweep (closing branch, µ):
    /// (x \[mm\], torque \[N m\]).
    pub peak_torque: (f64, f64),
    /// Dynamic friction coefficient µ of the torque columns.
    pub mu: f64,
}

/// The key numbers of the characteristic, as (what, value with unit): printed at the end of
/// `study run` and tabled on `index.html`.
pub fn key_numbers(f: &Figures) -> Vec<(&'static str, String)> {
    let rows = &f.rows;
    let x_max = rows.last().map_or(0.0, |r| r[0]);
    vec![
        ("kiss point x̄", format!("{} mm", number(f.kiss_point * 1e3))),
        ("pre-charge Fn0(w)", format!("{} N", number(f.precharge))),
        (
            "peak transmissible torque",
            format!(
                "{} N m at x = {} mm ({}, µ = {})",
                number(f.peak_torque.1),
                number(f.peak_torque.0),
                f.model,
                number(f.mu)
            ),
        ),
        ("sweep", format!("x from 0 to {} mm, {} points, closing branch", number(x_max), rows.len())),
    ]
}

/// The figures' files with their captions, in page order.
const FIGURES: [(&str, &str); 6] = [
    ("fig5_belleville.svg", "Fig. 5: Belleville bearing load, both branches and a path with reversals"),
    ("fig6_inner_radius.svg", "Fig. 6: inner contact radius against clamp load"),
    ("fig7_k.svg", "Fig. 7: coefficient k of the parabolic pressure"),
    ("fig8_torque.svg", "Fig. 8: torque of the five friction models"),
    ("fig9_relative_difference.svg", "Fig. 9: contact models relative to uniform wear"),
    ("fig10_first_contact_radius.svg", "Fig. 10: effect of the first-contact radius"),
];

/// `index.html` of a characteristic study: the key numbers and Figs. 5–10.
fn index_html(study: &Study, f: &Figures) -> String {
    let mut body = super::heading("Static characteristic", study, &study.source.path.display().to_string());
    body.push_str("<h2>Key numbers</h2>\n<table>\n");
    for (what, value) in key_numbers(f) {
        body.push_str(&format!("<tr><th>{}</th><td>{}</td></tr>\n", escape(what), escape(&value)));
    }
    body.push_str("</table>\n<p>Every curve: <a href=\"characteristic.csv\">characteristic.csv</a>.</p>\n<h2>Figures</h2>\n");
    for (file, caption) in FIGURES {
        body.push_str(&format!("<img src=\"{file}\" alt=\"{}\">\n", escape(caption)));
    }
    body.push_str(&super::study_file_html(study));
    super::page(&format!("{} — static characteristic", study.name), &body)
}

fn evolution_color(e: ContactEvolution) -> plotters::style::RGBColor {
    match e {
        ContactEvolution::Linear => Palette::BLUE,
        ContactEvolution::Convex => Palette::ORANGE,
        ContactEvolution::Concave => Palette::GREEN,
        ContactEvolution::Classical => Palette::BLACK,
    }
}

/// Writes Figs. 5–10 and `index.html`.
pub fn write(study: &Study, f: &Figures, out: &OutDir) -> Result<()> {
    let rows = &f.rows;
    let col = |j: usize| -> Curve { rows.iter().map(|r| (r[0], r[j])).collect() };
    let engaged =
        |pts: Curve| -> Curve { pts.into_iter().filter(|(x, _)| *x * 1e-3 < f.kiss_point).collect() };
    let [closing, opening] = &f.branches;
    let fig5 = LineChart::new(
        "Fig. 5 — Belleville characteristic",
        "throwout-bearing position x [mm]",
        "bearing load Fto [N]",
    )
    .with(Series::new("closing branch", Palette::BLUE, closing.clone()))
    .with(Series::new("opening branch", Palette::RED, opening.clone()))
    .with(Series::dashed("path with reversals (hysteresis state)", Palette::GREY, f.minor_loop.clone()));
    out.write("fig5_belleville.svg", fig5.render()?)?;

    let mut fig6 = LineChart::new(
        "Fig. 6 — inner contact radius against clamp load",
        "clamp load F̃n [N]",
        "inner radius ri [mm]",
    );
    for (e, pts) in &f.inner_radius {
        fig6 = fig6.with(Series::new(e.name(), evolution_color(*e), pts.clone()));
    }
    out.write("fig6_inner_radius.svg", fig6.render()?)?;

    // Fig. 7: k of (24), in N/mm⁴ (the CSV's N/m⁴ × 10⁻¹²: pressure in N/mm² over radii in mm).
    let mut fig7 = LineChart::new(
        "Fig. 7 — coefficient k of the parabolic pressure (24)",
        "throwout-bearing position x [mm]",
        "k [N/mm⁴]",
    );
    for (i, e) in ContactEvolution::CONTACT.into_iter().enumerate() {
        let k: Curve = engaged(col(11 + i)).into_iter().map(|(x, k)| (x, k * 1e-12)).collect();
        fig7 = fig7.with(Series::new(e.name(), evolution_color(e), k));
    }
    out.write("fig7_k.svg", fig7.render()?)?;

    // Fig. 8: torque of the five models.
    let mut fig8 =
        LineChart::new("Fig. 8 — transmitted torque", "throwout-bearing position x [mm]", "torque Tf [N m]")
            .with(Series::new("uniform pressure", Palette::RED, col(3)))
            .with(Series::new("uniform wear", Palette::BLACK, col(4)));
    for (i, e) in ContactEvolution::CONTACT.into_iter().enumerate() {
        fig8 = fig8.with(Series::new(format!("contact, {} ri", e.name()), evolution_color(e), col(5 + i)));
    }
    out.write("fig8_torque.svg", fig8.render()?)?;

    // Fig. 9: relative difference against uniform wear.
    let rel = |j: usize| -> Curve {
        rows.iter().filter(|r| r[4] > 0.0).map(|r| (r[0], 100.0 * (r[j] - r[4]) / r[4])).collect()
    };
    let mut fig9 = LineChart::new(
        "Fig. 9 — contact models relative to uniform wear",
        "throwout-bearing position x [mm]",
        "(T − T_uniform wear)/T_uniform wear [%]",
    );
    for (i, e) in ContactEvolution::CONTACT.into_iter().enumerate() {
        fig9 = fig9.with(Series::new(format!("{} ri", e.name()), evolution_color(e), rel(5 + i)));
    }
    out.write("fig9_relative_difference.svg", fig9.render()?)?;

    let mut fig10 = LineChart::new(
        format!("Fig. 10 — effect of the first-contact radius R0 ({})", f.model),
        "throwout-bearing position x [mm]",
        "(T − T_uniform wear)/T_uniform wear [%]",
    );
    for (i, (label, pts)) in f.first_contact.iter().enumerate() {
        fig10 = fig10.with(Series::new(
            label.clone(),
            [Palette::BROWN, Palette::PINK, Palette::OLIVE, Palette::PURPLE][i % 4],
            pts.clone(),
        ));
    }
    out.write("fig10_first_contact_radius.svg", fig10.render()?)?;
    out.write("index.html", index_html(study, f))
}
