//! The `characteristic` study kind: the static model of paper §III swept over the bearing
//! position, written as `characteristic.csv` and the paper's Figs. 5–10 as SVG.
//!
//! Every column is taken on the closing branch of the Belleville hysteresis (z = −1): the branch an
//! engagement runs on, and the one the paper's static figures show.

use clutch::{Clutch, ContactEvolution, FrictionModel, PressureModel};

use crate::output::OutDir;
use crate::plot::{LineChart, Palette, Series};
use crate::study::Study;

const CLOSING: f64 = -1.0;

const UP: FrictionModel =
    FrictionModel { pressure: PressureModel::UniformPressure, contact: ContactEvolution::Classical };
const UW: FrictionModel =
    FrictionModel { pressure: PressureModel::UniformWear, contact: ContactEvolution::Classical };

fn contact(e: ContactEvolution) -> FrictionModel {
    FrictionModel { pressure: PressureModel::Parabolic, contact: e }
}

fn evolution_color(e: ContactEvolution) -> plotters::style::RGBColor {
    match e {
        ContactEvolution::Linear => Palette::BLUE,
        ContactEvolution::Convex => Palette::ORANGE,
        ContactEvolution::Concave => Palette::GREEN,
        ContactEvolution::Classical => Palette::BLACK,
    }
}

/// The CSV header, in order.
pub fn header() -> Vec<String> {
    let mut h: Vec<String> = ["x_mm", "bearing_load_n", "clamp_load_n"].map(String::from).into();
    h.push("torque_uniform_pressure_nm".into());
    h.push("torque_uniform_wear_nm".into());
    for e in ContactEvolution::CONTACT {
        h.push(format!("torque_contact_{}_nm", e.name()));
    }
    for e in ContactEvolution::CONTACT {
        h.push(format!("inner_radius_{}_mm", e.name()));
    }
    for e in ContactEvolution::CONTACT {
        h.push(format!("k_{}_n_per_m4", e.name()));
    }
    h
}

/// One row of the CSV at bearing position x \[m\], in the CSV's units.
pub fn row(c: &Clutch, x: f64) -> Vec<f64> {
    let mu = c.params().mu;
    let pad = &c.params().pad;
    let f = c.clamp_load(x, CLOSING);
    let mut r = vec![x * 1e3, c.bearing_load(x, CLOSING), f];
    r.push(c.torque_with(UP, mu, x, CLOSING));
    r.push(c.torque_with(UW, mu, x, CLOSING));
    for e in ContactEvolution::CONTACT {
        r.push(c.torque_with(contact(e), mu, x, CLOSING));
    }
    for e in ContactEvolution::CONTACT {
        r.push(pad.inner_radius(e, f) * 1e3);
    }
    for e in ContactEvolution::CONTACT {
        r.push(clutch::friction::parabolic_k(f, pad.inner_radius(e, f), pad.r2));
    }
    r
}

/// Runs the study into `out`.
pub fn run(study: &Study, out: &OutDir) -> anyhow::Result<()> {
    let c = &study.clutch;
    let s = &study.characteristic;
    let x_max = s.x_max.unwrap_or(1.25 * c.kiss_point());
    let xs: Vec<f64> = (0..s.points).map(|i| x_max * i as f64 / (s.points - 1) as f64).collect();
    let rows: Vec<Vec<f64>> = xs.iter().map(|&x| row(c, x)).collect();

    let mut csv = header().join(",");
    csv.push('\n');
    for r in &rows {
        let cells: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    out.write("characteristic.csv", csv)?;

    let col = |j: usize| -> Vec<(f64, f64)> { rows.iter().map(|r| (r[0], r[j])).collect() };
    let engaged = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        pts.into_iter().filter(|(x, _)| *x * 1e-3 < c.kiss_point()).collect()
    };

    // Fig. 5: both branches over the whole stroke, and one minor loop through the band.
    let stroke = c.spring().stroke().max(x_max);
    let n = 600;
    let branch = |z: f64| -> Vec<(f64, f64)> {
        (0..=n).map(|i| stroke * i as f64 / n as f64).map(|x| (x * 1e3, c.bearing_load(x, z))).collect()
    };
    let mut loop_pts = Vec::new();
    let hy = c.params().spring.hysteresis;
    let (mut x, mut z) = (0.0, -1.0);
    for &(target, steps) in &[(0.8 * stroke, 400), (0.45 * stroke, 200), (0.65 * stroke, 150), (0.0, 400)] {
        let dx = (target - x) / steps as f64;
        for _ in 0..steps {
            z = hy.advance(z, dx);
            x += dx;
            loop_pts.push((x * 1e3, c.bearing_load(x, z)));
        }
    }
    let fig5 = LineChart::new(
        "Fig. 5 — Belleville characteristic",
        "throwout-bearing position x [mm]",
        "bearing load Fto [N]",
    )
    .with(Series::new("closing branch", Palette::BLUE, branch(-1.0)))
    .with(Series::new("opening branch", Palette::RED, branch(1.0)))
    .with(Series::dashed("path with reversals (hysteresis state)", Palette::GREY, loop_pts));
    out.write("fig5_belleville.svg", fig5.render()?)?;

    // Fig. 6: inner radius against clamp load.
    let pad = &c.params().pad;
    let fmax = c.precharge();
    let mut fig6 = LineChart::new(
        "Fig. 6 — inner contact radius against clamp load",
        "clamp load F̃n [N]",
        "inner radius ri [mm]",
    );
    for e in ContactEvolution::CONTACT {
        let pts =
            (0..=400).map(|i| fmax * i as f64 / 400.0).map(|f| (f, pad.inner_radius(e, f) * 1e3)).collect();
        fig6 = fig6.with(Series::new(e.name(), evolution_color(e), pts));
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
    let rel = |j: usize| -> Vec<(f64, f64)> {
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

    // Fig. 10: the clutch's friction model for several first-contact radii, relative to uniform wear.
    let mut fig10 = LineChart::new(
        format!(
            "Fig. 10 — effect of the first-contact radius R0 ({} pressure, {} ri)",
            pressure_name(c.params().model.pressure),
            c.params().model.contact.name()
        ),
        "throwout-bearing position x [mm]",
        "(T − T_uniform wear)/T_uniform wear [%]",
    );
    fig10.legend = plotters::chart::SeriesLabelPosition::UpperLeft;
    for (i, f) in s.r0_fractions.iter().enumerate() {
        let mut p = pad.clone();
        p.r0 = p.r2 - f * (p.r2 - p.r1);
        let pts = xs
            .iter()
            .filter_map(|&x| {
                let fn_eff = c.clamp_load(x, CLOSING);
                let uw = pad.torque(UW, 1.0, fn_eff);
                (uw > 0.0).then(|| (x * 1e3, 100.0 * (p.torque(c.params().model, 1.0, fn_eff) - uw) / uw))
            })
            .collect();
        let label = format!("(R2 − R0) = {f:.2}·(R2 − R1), R0 = {:.2} mm", p.r0 * 1e3);
        fig10 = fig10.with(Series::new(
            label,
            [Palette::BROWN, Palette::PINK, Palette::OLIVE, Palette::PURPLE][i % 4],
            pts,
        ));
    }
    out.write("fig10_first_contact_radius.svg", fig10.render()?)?;
    Ok(())
}

fn pressure_name(p: PressureModel) -> &'static str {
    match p {
        PressureModel::UniformPressure => "uniform",
        PressureModel::UniformWear => "uniform-wear",
        PressureModel::Parabolic => "parabolic",
    }
}
