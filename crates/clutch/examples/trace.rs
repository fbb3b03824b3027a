//! Prints the nominal trajectory every 50 ms.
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
    let mut last_mode = None;
    let o = l.simulate(Some(0.05), |s| {
        let rpm = 30.0 / std::f64::consts::PI;
        if last_mode != Some(s.mode) || (s.t * 20.0).fract() < 1e-6 || (s.t*20.0).fract() > 1.0 - 1e-6 {
            println!("t={:.4} mode={:?} we={:.1} wc={:.1} weref={:.1} wcref={:.1} x={:.4}mm xref={:.4} z={:.3} Te={:.1} Teref={:.1} Tf={:.1} a={:.3} j={:.2}", s.t, s.mode, s.y[0]*rpm, s.y[1]*rpm, s.we_ref*rpm, s.wc_ref*rpm, s.y[6]*1e3, s.x_ref*1e3, s.y[7], s.y[8], s.te_ref, s.tf, s.accel, s.jerk);
        }
        last_mode = Some(s.mode);
    });
    println!("{:?} {} {:?}", o.status, o.reason, o.metrics);
}
