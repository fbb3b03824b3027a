//! Prints the metrics of the nominal launch and of a few perturbed plants.
use clutch::*;

fn main() {
    let base = ClutchParams::default();
    let args: Vec<String> = std::env::args().collect();
    let model =
        if args.iter().any(|a| a == "reduced") { DrivelineModel::Reduced } else { DrivelineModel::Full };
    for (name, mu, r0, wear, hw) in [
        ("nominal", 0.28, base.pad.r0, 0.0, 1.0),
        ("mu=0.32", 0.32, base.pad.r0, 0.0, 1.0),
        ("mu=0.24", 0.24, base.pad.r0, 0.0, 1.0),
        ("r0=0.095", 0.28, 0.095, 0.0, 1.0),
        ("wear 1mm", 0.28, base.pad.r0, 1e-3, 1.0),
        ("hyst x2", 0.28, base.pad.r0, 0.0, 2.0),
    ] {
        let mut p = base.clone();
        p.mu = mu;
        p.mu_s = mu;
        p.pad.r0 = r0;
        p.spring.wear.wear = wear;
        p.spring.hysteresis.width = hw;
        let mut l = Launch::paper(model);
        l.plant = Clutch::new(p).unwrap();
        let t = std::time::Instant::now();
        let o = l.simulate(None, |_| {});
        let el = t.elapsed();
        println!("{name:10} {:?} {} {:?} {:?} {:?}", o.status, o.reason, o.metrics, o.counters, el);
    }
}
