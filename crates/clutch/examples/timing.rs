//! Median time of one nominal launch (full model) over 200 runs, for quick profiling; with `all`
//! also the characteristic's forward and inverse maps.
use clutch::*;

fn main() {
    let l = Launch::paper(DrivelineModel::Full);
    let mut times = Vec::new();
    let mut o = None;
    for _ in 0..std::env::var("N").map(|v| v.parse().unwrap()).unwrap_or(200) {
        let t = std::time::Instant::now();
        o = Some(l.simulate(None, |_| {}));
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let o = o.expect("ran");
    println!(
        "launch median {:.1} µs, min {:.1} µs, {:?}",
        times[times.len() / 2] * 1e6,
        times[0] * 1e6,
        o.counters
    );
    if !std::env::args().any(|a| a == "all") {
        return;
    }
    let c = &l.nominal;
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for i in 0..1_000_000 {
        acc += c.position_for_torque(1.0 + (i % 150) as f64, -0.5);
    }
    println!("inverse {:.1} ns ({acc})", t.elapsed().as_secs_f64() * 1e3);
    let t = std::time::Instant::now();
    for i in 0..1_000_000 {
        acc += c.torque(1e-3 * (i % 1800) as f64 / 1000.0, -0.5);
    }
    println!("torque {:.1} ns ({acc})", t.elapsed().as_secs_f64() * 1e3);
}
