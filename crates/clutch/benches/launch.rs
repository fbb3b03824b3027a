//! Criterion benchmarks: one closed-loop launch (full and reduced model), one right-hand-side
//! evaluation, the characteristic and its inverse. Run: `cargo bench -p clutch`.
#![allow(missing_docs)] // criterion_group! generates undocumented functions

use std::hint::black_box;

use clutch::*;
use criterion::{Criterion, criterion_group, criterion_main};

fn launch(model: DrivelineModel) -> Launch {
    Launch::paper(model)
}

fn benches(c: &mut Criterion) {
    for (name, model) in [("launch_full", DrivelineModel::Full), ("launch_reduced", DrivelineModel::Reduced)]
    {
        let l = launch(model);
        let o = l.simulate(None, |_| {});
        eprintln!("{name}: {:?}, {:?}", o.status, o.counters);
        c.bench_function(name, |b| b.iter(|| black_box(l.simulate(None, |_| {}))));
    }
    // The bundled robustness studies' tolerances (studies/launch-robustness.toml).
    let mut l = launch(DrivelineModel::Full);
    (l.solver.rtol, l.solver.atol) = (1e-5, 1e-7);
    eprintln!("launch_full_study_tolerance: {:?}", l.simulate(None, |_| {}).counters);
    c.bench_function("launch_full_study_tolerance", |b| b.iter(|| black_box(l.simulate(None, |_| {}))));
    let l = launch(DrivelineModel::Full);
    // A state in mid-engagement, taken from the nominal trajectory at t = 1 s.
    let mut y = l.initial_state();
    let mut along = Vec::new();
    l.simulate(Some(0.01), |s| {
        if (s.t - 1.0).abs() < 1e-12 {
            y = s.y;
        }
        along.push((s.t, s.y));
    });
    c.bench_function("rhs_evaluation", |b| b.iter(|| black_box(l.derivative(black_box(1.0), black_box(&y)))));
    // The states of the whole nominal launch every 10 ms (slip, lock-up, settling), one
    // evaluation each: the mean time of an evaluation along a launch is this over their count.
    eprintln!("rhs_evaluations_along_launch: {} states", along.len());
    c.bench_function("rhs_evaluations_along_launch", |b| {
        b.iter(|| {
            for (t, y) in &along {
                black_box(l.derivative(black_box(*t), black_box(y)));
            }
        })
    });
    let clutch = Clutch::new(ClutchParams::default()).unwrap();
    let k = clutch.kiss_point();
    c.bench_function("characteristic_torque", |b| {
        let mut i = 0u32;
        b.iter(|| {
            i = i.wrapping_add(1);
            black_box(clutch.torque(black_box(k * (i % 1000) as f64 / 1000.0), -0.3))
        })
    });
    c.bench_function("characteristic_inverse", |b| {
        let mut i = 0u32;
        b.iter(|| {
            i = i.wrapping_add(1);
            black_box(clutch.position_for_torque(black_box(1.0 + (i % 150) as f64), -0.3))
        })
    });
}

criterion_group!(launch_benches, benches);
criterion_main!(launch_benches);
