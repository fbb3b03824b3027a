//! Median time of one nominal launch (full model), for quick profiling.
use clutch::*;
fn main() {
    let nominal = Clutch::new(ClutchParams::default()).unwrap();
    let d = Driveline::default();
    let l = Launch {
        plant: nominal.clone(),
        driveline: d,
        nominal: nominal.clone(),
        nominal_driveline: d,
        controller: Controller::default(),
        manoeuvre: Manoeuvre::default(),
        solver: Solver::default(),
    };
    let grid = std::env::args().nth(1).and_then(|s| s.parse::<f64>().ok());
    let only = std::env::args().any(|a| a == "only");
    let mut times = Vec::new();
    let mut o = None;
    for _ in 0..200 {
        let t = std::time::Instant::now();
        let mut n = 0usize;
        o = Some(l.simulate(grid, |_| n += 1));
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let o = o.unwrap();
    println!(
        "median {:.1} µs, {:?} lock {} jerk {} dip {}",
        times[100] * 1e6,
        o.counters,
        o.metrics.lock_time_s,
        o.metrics.jerk_peak_m_s3,
        o.metrics.engine_dip_rpm
    );
    if only {
        return;
    }
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for i in 0..1_000_000 {
        acc += nominal.position_for_torque(1.0 + (i % 150) as f64, -0.5);
    }
    println!("inverse {:.1} ns ({acc})", t.elapsed().as_secs_f64() * 1e3);
    let t = std::time::Instant::now();
    for i in 0..1_000_000 {
        acc += nominal.torque(1e-3 * (i % 1800) as f64 / 1000.0, -0.5);
    }
    println!("torque {:.1} ns ({acc})", t.elapsed().as_secs_f64() * 1e3);
}
