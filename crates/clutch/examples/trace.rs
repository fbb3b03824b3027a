use clutch::*;
fn main() {
    let mut l = Launch::paper(DrivelineModel::Full);
    l.solver.rtol = 1e-5;
    let o = l.simulate(None, |_| {});
    println!("{:?}", o.counters);
}
