//! Launch simulation against closed forms and invariants.

use clutch::controller::{OpenLoop, RPM};
use clutch::launch::{LaunchState as S, N, N_METRICS};
use clutch::*;

fn launch(model: DrivelineModel) -> Launch {
    Launch::paper(model)
}

/// Reduced model, no losses, constant engine torque and bearing position: every speed is linear in
/// time and the lock-up time, speeds, friction energy and acceleration step have closed forms.
#[test]
fn open_loop_reduced_model_matches_the_closed_form() {
    let mut l = launch(DrivelineModel::Reduced);
    l.driveline.tl = 0.0;
    l.driveline.beta_e = 0.0;
    let x = l.plant.position_for_torque(80.0, -1.0);
    let te = 60.0;
    l.manoeuvre.open_loop = Some(OpenLoop { te, x });
    l.manoeuvre.x_start = Some(x);
    l.manoeuvre.settle = 3.0;
    l.solver.rtol = 1e-10;
    l.solver.atol = 1e-12;
    let o = l.simulate(None, |_| {});
    assert_eq!(o.status, Status::Locked, "{}", o.reason);

    let d = l.driveline;
    let (je, jv) = (d.je, d.jv());
    let tf = l.plant.torque(x, -1.0);
    assert!((tf - 80.0).abs() < 1e-9);
    let we0 = 1500.0 * RPM;
    let k = tf / jv - (te - tf) / je; // slip deceleration
    let t_lock = we0 / k;
    let w_lock = tf / jv * t_lock;
    assert!((o.metrics.lock_time_s - t_lock).abs() < 1e-9 * t_lock, "{} vs {t_lock}", o.metrics.lock_time_s);
    assert!((o.metrics.slip_time_s - t_lock).abs() < 1e-9 * t_lock, "torque from t = 0");
    // Friction energy ∫ Tf s dt with s = we0 − k t.
    let e = tf * we0 * we0 / (2.0 * k);
    assert!((o.metrics.friction_energy_j - e).abs() < 1e-7 * e, "{} vs {e}", o.metrics.friction_energy_j);
    // After lock-up: (Je + Jv) ω̇ = Te.
    let w_end = w_lock + te / (je + jv) * l.manoeuvre.settle;
    assert!((o.y_end[S::WE] - w_end).abs() < 1e-8 * w_end);
    assert!((o.y_end[S::WC] - w_end).abs() < 1e-8 * w_end);
    // The acceleration step at lock-up, as vehicle acceleration.
    let lurch = d.wheel_radius * (te / (je + jv) - tf / jv).abs() / d.ratio();
    assert!((o.metrics.lurch_m_s2 - lurch).abs() < 1e-9 * lurch);
    // Constant torques: no jerk anywhere (in particular no spike at lock-up).
    assert!(o.metrics.jerk_peak_m_s3 < 1e-6, "{}", o.metrics.jerk_peak_m_s3);
    // The engine only decelerates then accelerates: its minimum is at lock-up.
    assert!((o.metrics.min_engine_speed_rpm - w_lock / RPM).abs() < 1e-6);
    let wf = 1000.0 * RPM;
    let over = 100.0 * (w_end - wf) / wf;
    assert!((o.metrics.driveline_overshoot_pct - over).abs() < 1e-6 * over.abs().max(1.0));
    // Engine speed against the smoothstep reference, maximum differences during slip on a fine grid.
    let (mut up, mut down) = (0.0f64, 0.0f64);
    let decel = (tf - te) / je;
    for i in 0..=100_000 {
        let t = t_lock * i as f64 / 100_000.0;
        let r = l.manoeuvre.references(t);
        up = up.max(we0 - decel * t - r[0]);
        down = down.max(r[0] - (we0 - decel * t));
    }
    assert!(
        (o.metrics.engine_overshoot_rpm - up / RPM).abs() < 0.05,
        "{} vs {}",
        o.metrics.engine_overshoot_rpm,
        up / RPM
    );
    assert!(
        (o.metrics.engine_dip_rpm - down / RPM).abs() < 0.05,
        "{} vs {}",
        o.metrics.engine_dip_rpm,
        down / RPM
    );
}

/// Engine work = friction loss + kinetic + spring energy + damping and road-load work.
#[test]
fn energy_balance_of_the_full_model() {
    for mu in [0.28, 0.32] {
        let mut l = launch(DrivelineModel::Full);
        let mut p = l.plant.params().clone();
        p.mu = mu;
        p.mu_s = mu;
        l.plant = Clutch::new(p).unwrap();
        l.solver.rtol = 1e-10;
        l.solver.atol = 1e-10;
        let o = l.simulate(None, |_| {});
        assert_eq!(o.status, Status::Locked);
        let (d, y) = (l.driveline, o.y_end);
        let kinetic = 0.5
            * (d.je * y[S::WE].powi(2)
                + d.jc * y[S::WC].powi(2)
                + d.jeq * y[S::WM].powi(2)
                + d.jw * y[S::WW].powi(2));
        let we0 = 1500.0 * RPM;
        let kinetic0 = 0.5 * d.je * we0 * we0;
        let spring = 0.5 * (d.kds * y[S::TH_CM].powi(2) + d.kmw * y[S::TH_MW].powi(2));
        let out = y[S::E_FRIC] + (kinetic - kinetic0) + spring + y[S::W_BE] + y[S::W_BMW] + y[S::W_LOAD];
        let residual = (y[S::W_ENG] - out).abs() / y[S::W_ENG];
        assert!(residual < 1e-6, "mu {mu}: residual {residual:e} of {} J", y[S::W_ENG]);
    }
}

#[test]
fn metrics_converge_as_the_tolerance_shrinks() {
    let run = |rtol: f64| {
        let mut l = launch(DrivelineModel::Full);
        l.solver.rtol = rtol;
        l.solver.atol = rtol * 1e-2;
        l.simulate(None, |_| {})
    };
    let reference = run(1e-11);
    let mut prev_err = f64::INFINITY;
    for rtol in [1e-5, 1e-7, 1e-9] {
        let o = run(rtol);
        let err = (o.metrics.lock_time_s - reference.metrics.lock_time_s).abs();
        assert!(err <= prev_err.max(1e-12), "rtol {rtol}: {err} after {prev_err}");
        prev_err = err;
    }
    assert!(prev_err < 1e-6, "lock time at rtol 1e-9 within 1 µs: {prev_err}");
    // The default tolerance is good to well under 1 ms on every time metric and 1 % on the rest.
    let o = run(Solver::default().rtol);
    assert!((o.metrics.slip_time_s - reference.metrics.slip_time_s).abs() < 1e-4);
    for (a, b) in o.metrics.values().iter().zip(reference.metrics.values()) {
        assert!((a - b).abs() <= 0.01 * b.abs().max(1e-3), "{a} vs {b}");
    }
}

/// The bundled robustness studies integrate at rtol 1e-5, atol 1e-7: over their uncertainty box
/// (R0, µ, wear, hysteresis width) every metric stays within the bounds the study files quote of a
/// rtol 1e-9 reference: slip time 0.3 ms, engine dip 1 rpm, jerk 0.01 m/s³, lurch 0.01 m/s²,
/// friction energy 0.03 %.
#[test]
fn study_tolerance_is_within_its_stated_bounds_over_the_uncertainty_box() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    for case in 0..24 {
        let mut l = launch(DrivelineModel::Full);
        let mut p = l.plant.params().clone();
        p.pad.r0 = rng.random_range(0.0944..0.1063);
        p.mu = rng.random_range(0.22..0.34);
        p.mu_s = p.mu;
        p.spring.wear.wear = rng.random_range(0.0..0.0015);
        p.spring.hysteresis.width = rng.random_range(0.5..2.0);
        l.plant = Clutch::new(p).unwrap();
        let run = |rtol: f64, atol: f64| {
            let mut l = l.clone();
            (l.solver.rtol, l.solver.atol) = (rtol, atol);
            l.simulate(None, |_| {})
        };
        let (study, reference) = (run(1e-5, 1e-7), run(1e-9, 1e-10));
        assert_eq!(study.status, reference.status, "case {case}");
        let (a, b) = (study.metrics, reference.metrics);
        let close = |name: &str, x: f64, y: f64, bound: f64| {
            assert!((x - y).abs() <= bound, "case {case}: {name} {x} vs {y} (bound {bound})")
        };
        close("slip time", a.slip_time_s, b.slip_time_s, 3e-4);
        close("engine dip", a.engine_dip_rpm, b.engine_dip_rpm, 1.0);
        close("jerk", a.jerk_peak_m_s3, b.jerk_peak_m_s3, 0.01);
        close("lurch", a.lurch_m_s2, b.lurch_m_s2, 0.01);
        close("friction energy", a.friction_energy_j, b.friction_energy_j, 3e-4 * b.friction_energy_j);
    }
}

#[test]
fn full_and_reduced_models_agree_on_slip_time() {
    let full = launch(DrivelineModel::Full).simulate(None, |_| {});
    let reduced = launch(DrivelineModel::Reduced).simulate(None, |_| {});
    assert_eq!(full.status, Status::Locked);
    assert_eq!(reduced.status, Status::Locked);
    let rel = (full.metrics.slip_time_s - reduced.metrics.slip_time_s).abs() / full.metrics.slip_time_s;
    assert!(rel < 0.03, "full {} reduced {}", full.metrics.slip_time_s, reduced.metrics.slip_time_s);
}

#[test]
fn nominal_launch_is_smooth_and_locks_near_the_reference_crossing() {
    let l = launch(DrivelineModel::Full);
    let o = l.simulate(None, |_| {});
    assert_eq!(o.status, Status::Locked);
    assert!(o.metrics.lock_time_s > 1.8 && o.metrics.lock_time_s < 2.0, "{}", o.metrics.lock_time_s);
    assert!(o.metrics.jerk_peak_m_s3 > 0.5 && o.metrics.jerk_peak_m_s3 < 10.0);
    assert!(o.metrics.engine_dip_rpm < 50.0);
    assert!(o.metrics.min_engine_speed_rpm > 900.0);
}

/// Locked at t = 0 with the clutch closed; the bearing then opens it while the engine pushes:
/// the clutch breaks away forward when the capacity falls below the holding torque.
#[test]
fn break_away_is_located_where_capacity_meets_the_holding_torque() {
    let mut l = launch(DrivelineModel::Reduced);
    l.manoeuvre.clutch_start_rpm = 1500.0;
    l.manoeuvre.x_start = Some(0.0);
    l.manoeuvre.open_loop = Some(OpenLoop { te: 100.0, x: 3e-3 });
    let mut modes = Vec::new();
    let mut at_switch = Vec::new();
    let o = l.simulate(Some(0.01), |s| {
        if modes.last() != Some(&s.mode) {
            modes.push(s.mode);
            at_switch.push(*s);
        }
    });
    assert_eq!(modes[..2], [Mode::Locked, Mode::SlipForward], "{modes:?} {}", o.reason);
    let s = at_switch[1];
    let d = l.driveline;
    let jv = d.jv();
    let hold =
        (jv * (100.0 - d.beta_e * s.y[S::WE]) + d.je * d.road_load(s.y[S::WW]) / d.ratio()) / (d.je + jv);
    let cap = l.plant.capacity(s.y[S::X], s.y[S::Z]);
    assert!((hold - cap).abs() < 1e-6 * hold, "hold {hold} cap {cap}");
    assert!(s.t > 0.0 && s.t < 0.2);
}

/// Forward slip, engine losing speed faster than the clutch can hold it: at zero slip the holding
/// torque exceeds the small capacity, so the slip reverses instead of locking.
#[test]
fn slip_reverses_when_the_capacity_cannot_hold() {
    let mut l = launch(DrivelineModel::Reduced);
    l.driveline.tl = 0.0;
    let x = l.plant.position_for_torque(2.0, -1.0);
    l.manoeuvre.open_loop = Some(OpenLoop { te: 0.0, x });
    l.manoeuvre.x_start = Some(x);
    l.manoeuvre.engine_start_rpm = 1500.0;
    l.manoeuvre.clutch_start_rpm = 1400.0;
    l.manoeuvre.stall_rpm = 100.0;
    let mut modes = Vec::new();
    let o = l.simulate(Some(0.01), |s| {
        if modes.last() != Some(&s.mode) {
            modes.push(s.mode);
        }
    });
    assert_eq!(modes, [Mode::SlipForward, Mode::SlipBackward], "{}", o.reason);
    assert_eq!(o.status, Status::NoLockUp);
    assert!(o.metrics.lock_time_s.is_nan() && o.metrics.slip_time_s.is_nan());
}

/// Static friction below dynamic friction (µs < µ) with a holding torque between the two
/// capacities: at zero slip the clutch cannot lock, and either slip direction drives the slip
/// straight back to zero — a Zeno sequence of reversals. The chatter guard ends it with a status,
/// in bounded work.
#[test]
fn chatter_guard_ends_a_chattering_run() {
    let mut l = launch(DrivelineModel::Reduced);
    let mut p = l.plant.params().clone();
    p.mu = 0.3;
    p.mu_s = 0.2;
    l.plant = Clutch::new(p).unwrap();
    let x = l.plant.position_for_torque(50.0, -1.0);
    l.manoeuvre.open_loop = Some(OpenLoop { te: 48.0, x });
    l.manoeuvre.x_start = Some(x);
    l.manoeuvre.engine_start_rpm = 1000.0;
    l.manoeuvre.clutch_start_rpm = 900.0;
    l.manoeuvre.stall_rpm = 100.0;
    l.manoeuvre.max_switches = 20;
    let o = l.simulate(None, |_| {});
    assert_eq!(o.status, Status::Failed, "{:?} {}", o.status, o.reason);
    assert!(o.reason.contains("chatter guard"), "{}", o.reason);
    assert_eq!(o.counters.events as u32, l.manoeuvre.max_switches + 1);
    assert!(o.counters.steps < 10_000, "{:?}", o.counters);
}

#[test]
fn a_stalling_engine_is_reported() {
    let mut l = launch(DrivelineModel::Reduced);
    l.manoeuvre.open_loop = Some(OpenLoop { te: 0.0, x: 0.0 });
    l.manoeuvre.x_start = Some(0.0);
    let o = l.simulate(None, |_| {});
    assert_eq!(o.status, Status::Stalled, "{}", o.reason);
    assert!((o.y_end[S::WE] - 400.0 * RPM).abs() < 1e-6);
}

/// `simulate_signals` runs the same launch as `simulate` (same outcome, bit for bit) and records
/// the same grid: equal states, speeds and clutch torque; the jerk from the dense output's
/// derivative (as the jerk metric's probes take it) within 0.01 m/s³ of the right-hand side's for
/// the full model and 0.05 m/s³ for the reduced one, whose jerk is the directional derivative of
/// Tf along the interpolated (ẋ, ż) (measured 2e-3 and 1.4e-2, integration-tolerance level: they
/// move with the integration path; the fan charts' jerk bins are 0.15 m/s³ wide); the controller
/// fields NaN.
#[test]
fn signals_only_recording_matches_the_full_recording() {
    for model in [DrivelineModel::Full, DrivelineModel::Reduced] {
        let l = launch(model);
        let (mut full, mut light) = (Vec::new(), Vec::new());
        let a = l.simulate(Some(0.01), |s| full.push(*s));
        let b = l.simulate_signals(Some(0.01), |s| light.push(*s));
        // The signals-only run leaves the work integrals out of its state: NaN in its records.
        assert_eq!((a.status, a.counters, a.t_end), (b.status, b.counters, b.t_end));
        assert_eq!(a.y_end.rows(0, N_METRICS), b.y_end.rows(0, N_METRICS));
        assert!(b.y_end.rows(N_METRICS, N - N_METRICS).iter().all(|v| v.is_nan()));
        assert_eq!(a.metrics.values().map(f64::to_bits), b.metrics.values().map(f64::to_bits));
        assert_eq!(full.len(), light.len());
        assert!(full.len() > 250, "{}", full.len());
        let mut worst_jerk = 0.0f64;
        for (f, s) in full.iter().zip(&light).skip(1) {
            assert_eq!((f.t, f.y.rows(0, N_METRICS), f.mode), (s.t, s.y.rows(0, N_METRICS), s.mode));
            assert!(s.y.rows(N_METRICS, N - N_METRICS).iter().all(|v| v.is_nan()));
            assert!((f.tf - s.tf).abs() <= 1e-12 * f.tf.abs().max(1.0), "t {}: tf {} vs {}", f.t, f.tf, s.tf);
            assert_eq!((f.we_ref, f.wc_ref), (s.we_ref, s.wc_ref));
            worst_jerk = worst_jerk.max((f.jerk - s.jerk).abs());
            let is_event = ((f.t / 0.01).round() * 0.01 - f.t).abs() > 1e-9;
            assert!(is_event || (s.te_ref.is_nan() && s.x_ref.is_nan()), "t {}", s.t);
        }
        println!("{model:?}: worst jerk difference {worst_jerk:.2e} m/s³ over {} points", full.len());
        let bound = if model == DrivelineModel::Full { 0.01 } else { 0.05 };
        assert!(worst_jerk < bound, "{model:?}: {worst_jerk}");
    }
}

/// A launch whose probes see the engine below the stall speed ends stalled, whatever its steps:
/// near rare-stall's most probable stall point (its study's tolerances, the engine's full-load
/// torque swept over ±2 N m in 0.001 N m steps) some launches dip below 400 rpm and recover inside
/// one integration step, which the guard at the step's ends cannot see. Each of them must stall
/// (and so end at the stall speed), and no launch that does not stall may have dipped below it.
#[test]
fn a_dip_below_the_stall_speed_inside_a_step_stalls() {
    let mut l = launch(DrivelineModel::Full);
    (l.solver.rtol, l.solver.atol) = (1e-5, 1e-7);
    let mut p = l.plant.params().clone();
    (p.mu, p.mu_s) = (0.3168418945296652, 0.3168418945296652);
    p.spring.wear.wear = 0.0010590259403108673;
    p.spring.hysteresis.width = 0.9794414460050616;
    l.plant = Clutch::new(p).unwrap();
    (l.driveline.jw, l.driveline.tl) = (166.24704275398338, 242.05609001290674);
    let stall = l.manoeuvre.stall_rpm;
    let (mut stalled, mut not) = (0, 0);
    for k in 0..4000 {
        let mut l = l.clone();
        let te_max = 141.7 + 0.001 * k as f64;
        let ControlLaw::Decoupling(d) = &mut l.controller else { panic!("the paper's controller") };
        d.te_max = te_max;
        let o = l.simulate_signals(None, |_| {});
        let min = o.metrics.min_engine_speed_rpm;
        if o.status == Status::Stalled {
            stalled += 1;
            assert!(min <= stall, "te_max {te_max}: stalled with its minimum {min} rpm above {stall}");
        } else {
            not += 1;
            assert!(min >= stall, "te_max {te_max}: {:?} with its minimum {min} rpm below {stall}", o.status);
        }
    }
    assert!(stalled > 100 && not > 100, "the sweep must straddle the stall: {stalled} stalled, {not} not");
}
