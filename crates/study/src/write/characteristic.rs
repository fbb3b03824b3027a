//! Figs. 5–10 of the paper from the curves of a `characteristic` study
//! (`kinds::characteristic::compute`).

use clutch::ContactEvolution;

use super::plot::{LineChart, Palette, Series};
use crate::Result;
use crate::exec::OutDir;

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
}

fn evolution_color(e: ContactEvolution) -> plotters::style::RGBColor {
    match e {
        ContactEvolution::Linear => Palette::BLUE,
        ContactEvolution::Convex => Palette::ORANGE,
        ContactEvolution::Concave => Palette::GREEN,
        ContactEvolution::Classical => Palette::BLACK,
    }
}

/// Writes Figs. 5–10.
pub fn write(f: &Figures, out: &OutDir) -> Result<()> {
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

    // Fig. 7: k of (24).
    let mut fig7 = LineChart::new(
        "Fig. 7 — coefficient k of the parabolic pressure (24)",
        "throwout-bearing position x [mm]",
        "k [N/m⁴]",
    );
    for (i, e) in ContactEvolution::CONTACT.into_iter().enumerate() {
        fig7 = fig7.with(Series::new(e.name(), evolution_color(e), engaged(col(11 + i))));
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
    fig9.legend = plotters::chart::SeriesLabelPosition::UpperLeft;
    for (i, e) in ContactEvolution::CONTACT.into_iter().enumerate() {
        fig9 = fig9.with(Series::new(format!("{} ri", e.name()), evolution_color(e), rel(5 + i)));
    }
    out.write("fig9_relative_difference.svg", fig9.render()?)?;

    let mut fig10 = LineChart::new(
        format!("Fig. 10 — effect of the first-contact radius R0 ({})", f.model),
        "throwout-bearing position x [mm]",
        "(T − T_uniform wear)/T_uniform wear [%]",
    );
    fig10.legend = plotters::chart::SeriesLabelPosition::UpperLeft;
    for (i, (label, pts)) in f.first_contact.iter().enumerate() {
        fig10 = fig10.with(Series::new(
            label.clone(),
            [Palette::BROWN, Palette::PINK, Palette::OLIVE, Palette::PURPLE][i % 4],
            pts.clone(),
        ));
    }
    out.write("fig10_first_contact_radius.svg", fig10.render()?)
}
