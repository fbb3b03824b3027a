//! Property tests on random parameters (a fixed-seed campaign, so a failure is reproducible: the
//! message gives the case's seed). Bounds are the physical ranges a study could sample.

use clutch::controller::OpenLoop;
use clutch::launch::LaunchState as S;
use clutch::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_clutch(rng: &mut ChaCha8Rng) -> ClutchParams {
    let mut p = ClutchParams::default();
    p.pad.r1 = rng.random_range(0.05..0.09);
    p.pad.r2 = p.pad.r1 + rng.random_range(0.015..0.05);
    p.pad.r0 = p.pad.r2 - rng.random_range(0.02..0.6) * (p.pad.r2 - p.pad.r1);
    p.pad.f_full = rng.random_range(200.0..3000.0);
    p.mu = rng.random_range(0.15..0.45);
    p.mu_s = p.mu * rng.random_range(1.0..1.2);
    p.rho_b = rng.random_range(0.9..1.3);
    p.fn0 = rng.random_range(2000.0..3200.0);
    p.spring.hysteresis.width = rng.random_range(0.0..2.5);
    p.spring.hysteresis.transition = rng.random_range(5e-5..1e-3);
    p.spring.wear.wear = rng.random_range(0.0..1.5e-3);
    let pressures = [PressureModel::UniformPressure, PressureModel::UniformWear, PressureModel::Parabolic];
    let contacts = [
        ContactEvolution::Classical,
        ContactEvolution::Linear,
        ContactEvolution::Convex,
        ContactEvolution::Concave,
    ];
    p.model = FrictionModel {
        pressure: pressures[rng.random_range(0..3usize)],
        contact: contacts[rng.random_range(0..4usize)],
    };
    p
}

/// Clutches that the model rejects (a spring that cannot open them) are skipped, not failures.
fn clutches(n: usize, seed: u64) -> Vec<(u64, Clutch)> {
    let mut out = Vec::new();
    for i in 0..n as u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(i);
        if let Ok(c) = Clutch::new(random_clutch(&mut rng)) {
            out.push((i, c));
        }
    }
    out
}

#[test]
fn torque_is_never_negative_never_above_capacity_and_monotone_in_position() {
    let cs = clutches(600, 1);
    assert!(cs.len() > 400, "most random clutches are valid: {}", cs.len());
    let mut monotone_cases = 0;
    for (i, c) in &cs {
        let k = c.kiss_point();
        for z in [-1.0, -0.3, 0.4, 1.0] {
            // Monotone in x wherever the Belleville branch is monotone up to the kiss point (a
            // spring whose load peaks before it, and opens the clutch only past its valley, gives
            // a torque that legitimately rises again over the valley).
            let n = 400;
            let xs: Vec<f64> = (0..=n).map(|j| 1.2 * k * j as f64 / n as f64).collect();
            let monotone = xs
                .windows(2)
                .filter(|w| w[1] <= k)
                .all(|w| c.bearing_load(w[1], z) >= c.bearing_load(w[0], z));
            let mut prev = f64::INFINITY;
            for &x in &xs {
                let t = c.torque(x, z);
                assert!(t >= 0.0, "case {i}: negative torque {t} at x {x}");
                assert!(t <= c.capacity(x, z) * (1.0 + 1e-12), "case {i}: above capacity");
                if monotone {
                    assert!(
                        t <= prev * (1.0 + 1e-12),
                        "case {i} z {z}: torque rises at x {x}: {t} after {prev}"
                    );
                }
                prev = t;
            }
            monotone_cases += usize::from(monotone);
        }
    }
    assert!(monotone_cases > 3 * cs.len(), "monotonicity was checked on most branches: {monotone_cases}");
}

#[test]
fn inverse_is_consistent_with_the_forward_map_on_random_clutches() {
    for (i, c) in clutches(300, 2) {
        for z in [-1.0, 0.0, 0.8] {
            let t0 = c.torque(0.0, z);
            for j in 1..50 {
                let t = t0 * j as f64 / 50.0;
                let x = c.position_for_torque(t, z);
                assert!(
                    (c.torque(x, z) - t).abs() <= 1e-9 * t,
                    "case {i} z {z}: T {t} gives {}",
                    c.torque(x, z)
                );
            }
        }
    }
}

#[test]
fn hysteresis_stays_inside_its_band_on_random_paths() {
    for (i, c) in clutches(100, 3) {
        let hy = c.params().spring.hysteresis;
        let mut rng = ChaCha8Rng::seed_from_u64(i);
        let (mut x, mut z) = (0.5 * c.kiss_point(), -1.0);
        for _ in 0..2000 {
            let dx = rng.random_range(-3e-4..3e-4);
            x = (x + dx).clamp(0.0, 2.0 * c.kiss_point());
            z = hy.advance(z, dx);
            let (lo, hi) = (c.bearing_load(x, -1.0), c.bearing_load(x, 1.0));
            let f = c.bearing_load(x, z);
            assert!(z.abs() <= 1.0, "case {i}: z {z}");
            assert!(f >= lo - 1e-9 && f <= hi + 1e-9, "case {i}: {f} outside [{lo}, {hi}]");
        }
    }
}

fn random_launch(c: Clutch, nominal: &Clutch, rng: &mut ChaCha8Rng, model: DrivelineModel) -> Launch {
    let mut d = Driveline { model, ..Driveline::default() };
    d.je = rng.random_range(0.1..0.4);
    d.jw = rng.random_range(80.0..250.0);
    d.kds = rng.random_range(30.0..200.0);
    d.tl = rng.random_range(0.0..80.0);
    let mut m = Manoeuvre::default();
    m.duration = rng.random_range(1.0..3.0);
    m.horizon = m.duration + 1.0;
    Launch {
        plant: c,
        driveline: d,
        nominal: nominal.clone(),
        nominal_driveline: Driveline { model, ..Driveline::default() },
        controller: Decoupling::default().into(),
        manoeuvre: m,
        solver: Solver::default(),
    }
}

#[test]
fn every_random_launch_ends_with_a_status_within_bounded_work() {
    let nominal = Clutch::new(ClutchParams::default()).unwrap();
    let mut statuses = std::collections::BTreeMap::new();
    for (i, c) in clutches(150, 4) {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + i);
        let model = if i % 2 == 0 { DrivelineModel::Full } else { DrivelineModel::Reduced };
        let l = random_launch(c, &nominal, &mut rng, model);
        let o = l.simulate(None, |_| {});
        assert!(o.counters.steps + o.counters.rejected <= l.solver.max_steps, "case {i}");
        assert!(o.counters.events <= l.manoeuvre.max_switches as u64 + 3, "case {i}: {:?}", o.counters);
        assert!(o.t_end <= l.manoeuvre.horizon + l.manoeuvre.settle + 1e-9);
        assert!(
            o.status == Status::Locked || !o.reason.is_empty(),
            "case {i}: a non-locked run gives its reason"
        );
        assert!(o.y_end.iter().all(|v| v.is_finite()) || o.status == Status::Failed, "case {i}");
        *statuses.entry(o.status.name()).or_insert(0) += 1;
    }
    assert!(statuses.get("locked").copied().unwrap_or(0) > 50, "{statuses:?}");
}

#[test]
fn energy_balance_holds_for_random_parameters() {
    let nominal = Clutch::new(ClutchParams::default()).unwrap();
    for (i, c) in clutches(40, 5) {
        let mut rng = ChaCha8Rng::seed_from_u64(200 + i);
        let mut l = random_launch(c, &nominal, &mut rng, DrivelineModel::Full);
        l.solver.rtol = 1e-10;
        l.solver.atol = 1e-10;
        // Some runs open-loop (constant torques), some closed-loop.
        if i % 3 == 0 {
            let x = 0.6 * l.plant.kiss_point();
            l.manoeuvre.open_loop = Some(OpenLoop { te: 60.0, x });
            l.manoeuvre.x_start = Some(x);
        }
        let o = l.simulate(None, |_| {});
        if o.status == Status::Failed {
            continue;
        }
        let (d, y) = (l.driveline, o.y_end);
        let we0 = l.manoeuvre.engine_start_rpm * clutch::controller::RPM;
        let kinetic = 0.5
            * (d.je * y[S::WE].powi(2)
                + d.jc * y[S::WC].powi(2)
                + d.jeq * y[S::WM].powi(2)
                + d.jw * y[S::WW].powi(2))
            - 0.5 * d.je * we0 * we0;
        let spring = 0.5 * (d.kds * y[S::TH_CM].powi(2) + d.kmw * y[S::TH_MW].powi(2));
        let out = y[S::E_FRIC] + kinetic + spring + y[S::W_BE] + y[S::W_BMW] + y[S::W_LOAD];
        let scale = y[S::W_ENG].abs().max(y[S::E_FRIC]).max(1.0);
        assert!(
            (y[S::W_ENG] - out).abs() <= 1e-6 * scale,
            "case {i}: residual {} of {scale}",
            y[S::W_ENG] - out
        );
    }
}

/// Arbitrary parameter values (NaN, infinities, zero, negative, huge) never panic the model:
/// `Clutch::new` accepts or rejects them, and an accepted clutch evaluates to finite numbers.
#[test]
fn arbitrary_parameters_are_accepted_or_rejected_never_a_panic() {
    const ODD: [f64; 10] = [f64::NAN, f64::INFINITY, -f64::INFINITY, 0.0, -1.0, 1e-300, 1e300, 0.5, 1.0, 2.0];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let (mut accepted, mut rejected) = (0, 0);
    for case in 0..20_000 {
        let mut p = random_clutch(&mut rng);
        let fields: [&mut f64; 12] = [
            &mut p.pad.r1,
            &mut p.pad.r2,
            &mut p.pad.r0,
            &mut p.pad.f_full,
            &mut p.pad.faces,
            &mut p.mu,
            &mut p.mu_s,
            &mut p.rho_b,
            &mut p.fn0,
            &mut p.spring.hysteresis.width,
            &mut p.spring.wear.wear,
            &mut p.spring.diaphragm.thickness,
        ];
        let k = rng.random_range(0..fields.len());
        let v = ODD[rng.random_range(0..ODD.len())];
        *fields.into_iter().nth(k).unwrap() = v;
        match std::panic::catch_unwind(|| Clutch::new(p.clone())) {
            Err(_) => panic!("case {case}: Clutch::new panicked on {p:?}"),
            Ok(Err(e)) => {
                assert!(!e.field.is_empty() && !e.rule.is_empty());
                rejected += 1;
            }
            Ok(Ok(c)) => {
                for j in 0..=20 {
                    let x = c.kiss_point() * j as f64 / 20.0;
                    let t = c.torque(x, 0.0);
                    assert!(t.is_finite() && t >= 0.0, "case {case}: torque {t} for {p:?}");
                    let xi = c.position_for_torque(t, 0.0);
                    assert!(xi.is_finite(), "case {case}: inverse {xi}");
                }
                accepted += 1;
            }
        }
    }
    assert!(accepted > 1000 && rejected > 1000, "{accepted} accepted, {rejected} rejected");
}
