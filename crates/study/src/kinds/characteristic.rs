//! The `characteristic` study kind: the static model of paper §III swept over the bearing
//! position, written as `characteristic.csv`, the paper's Figs. 5–10 as SVG and `index.html`;
//! its key numbers (kiss point, pre-charge, peak torque) printed at the end.
//!
//! Every column is taken on the closing branch of the Belleville hysteresis (z = −1): the branch an
//! engagement runs on, and the one the paper's static figures show.

use clutch::{Clutch, ContactEvolution, FrictionModel, PressureModel};

use crate::Result;
use crate::exec::OutDir;
use crate::spec::Study;
use crate::write::characteristic::{Curve, Figures};

const CLOSING: f64 = -1.0;

const UP: FrictionModel =
    FrictionModel { pressure: PressureModel::UniformPressure, contact: ContactEvolution::Classical };
const UW: FrictionModel =
    FrictionModel { pressure: PressureModel::UniformWear, contact: ContactEvolution::Classical };

fn contact(e: ContactEvolution) -> FrictionModel {
    FrictionModel { pressure: PressureModel::Parabolic, contact: e }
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

/// Runs the study into `out`: `characteristic.csv`, Figs. 5–10 and `index.html`; prints the key
/// numbers.
pub fn run(study: &Study, out: &OutDir) -> Result<()> {
    let f = compute(study);
    let mut csv = header().join(",");
    csv.push('\n');
    for r in &f.rows {
        let cells: Vec<String> = r.iter().map(|v| crate::exec::results::cell(*v)).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    out.write("characteristic.csv", csv)?;
    crate::write::characteristic::write(study, &f, out)?;
    for (what, value) in crate::write::characteristic::key_numbers(&f) {
        eprintln!("{what:<26} {value}");
    }
    Ok(())
}

/// The sweep and every curve of the figures.
pub fn compute(study: &Study) -> Figures {
    let c = &study.clutch;
    let s = &study.characteristic;
    let x_max = s.x_max.unwrap_or(1.25 * c.kiss_point());
    let xs: Vec<f64> = (0..s.points).map(|i| x_max * i as f64 / (s.points - 1) as f64).collect();
    let rows: Vec<Vec<f64>> = xs.iter().map(|&x| row(c, x)).collect();

    // Fig. 5: both branches over the whole stroke, and one minor loop through the band.
    let stroke = c.spring().stroke().max(x_max);
    let n = 600;
    let branch = |z: f64| -> Curve {
        (0..=n).map(|i| stroke * i as f64 / n as f64).map(|x| (x * 1e3, c.bearing_load(x, z))).collect()
    };
    let mut minor_loop = Vec::new();
    let hy = c.params().spring.hysteresis;
    let (mut x, mut z) = (0.0, -1.0);
    for &(target, steps) in &[(0.8 * stroke, 400), (0.45 * stroke, 200), (0.65 * stroke, 150), (0.0, 400)] {
        let dx = (target - x) / steps as f64;
        for _ in 0..steps {
            z = hy.advance(z, dx);
            x += dx;
            minor_loop.push((x * 1e3, c.bearing_load(x, z)));
        }
    }

    // Fig. 6: inner radius against clamp load.
    let pad = &c.params().pad;
    let fmax = c.precharge();
    let inner_radius = ContactEvolution::CONTACT
        .into_iter()
        .map(|e| {
            let pts = (0..=400)
                .map(|i| fmax * i as f64 / 400.0)
                .map(|f| (f, pad.inner_radius(e, f) * 1e3))
                .collect();
            (e, pts)
        })
        .collect();

    // Fig. 10: the clutch's friction model for several first-contact radii, relative to uniform wear.
    let first_contact = s
        .r0_fractions
        .iter()
        .map(|f| {
            let mut p = *pad;
            p.r0 = p.r2 - f * (p.r2 - p.r1);
            let pts = xs
                .iter()
                .filter_map(|&x| {
                    let fn_eff = c.clamp_load(x, CLOSING);
                    let uw = pad.torque(UW, 1.0, fn_eff);
                    (uw > 0.0).then(|| (x * 1e3, 100.0 * (p.torque(c.params().model, 1.0, fn_eff) - uw) / uw))
                })
                .collect();
            (format!("(R2 − R0) = {f:.2}·(R2 − R1), R0 = {:.2} mm", p.r0 * 1e3), pts)
        })
        .collect();
    // The first position of the largest torque.
    let peak_torque = xs
        .iter()
        .map(|&x| (x * 1e3, c.torque(x, CLOSING)))
        .fold((0.0, f64::NEG_INFINITY), |best, p| if p.1 > best.1 { p } else { best });
    Figures {
        rows,
        kiss_point: c.kiss_point(),
        branches: [branch(-1.0), branch(1.0)],
        minor_loop,
        inner_radius,
        first_contact,
        model: format!(
            "{} pressure, {} ri",
            pressure_name(c.params().model.pressure),
            c.params().model.contact.name()
        ),
        precharge: c.precharge(),
        peak_torque,
        mu: c.params().mu,
    }
}

fn pressure_name(p: PressureModel) -> &'static str {
    match p {
        PressureModel::UniformPressure => "uniform",
        PressureModel::UniformWear => "uniform-wear",
        PressureModel::Parabolic => "parabolic",
    }
}
