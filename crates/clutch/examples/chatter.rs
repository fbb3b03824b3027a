//! Search for a chattering open-loop case.
use clutch::controller::OpenLoop;
use clutch::*;
fn main() {
    let nominal = Clutch::new(ClutchParams::default()).unwrap();
    for model in [DrivelineModel::Full] {
        for cap in [1.0, 3.0, 10.0] {
            for te in [0.0, 1.0, 3.0, 5.0, 10.0, 20.0] {
                for dw in [-50.0, 10.0, 100.0] {
                    let mut d = Driveline { model, ..Driveline::default() };
                    d.tl = 0.0;
                    d.beta_mw = 0.0;
                    let x = nominal.position_for_torque(cap, -1.0);
                    let mut m = Manoeuvre::default();
                    m.open_loop = Some(OpenLoop { te, x });
                    m.x_start = Some(x);
                    m.engine_start_rpm = 1000.0;
                    m.clutch_start_rpm = 1000.0 - dw;
                    m.stall_rpm = 100.0;
                    m.horizon = 10.0;
                    m.max_switches = 1000;
                    let l = Launch {
                        plant: nominal.clone(),
                        driveline: d,
                        nominal: nominal.clone(),
                        nominal_driveline: d,
                        controller: Controller::default(),
                        manoeuvre: m,
                        solver: Solver::default(),
                    };
                    let o = l.simulate(None, |_| {});
                    println!(
                        "cap {cap} te {te} dw {dw}: {:?} events {} steps {} {}",
                        o.status, o.counters.events, o.counters.steps, o.reason
                    );
                }
            }
        }
    }
}
