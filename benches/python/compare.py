#!/usr/bin/env python3
"""Rust vs Python: metrics of the nominal launch and of the mu = 0.32 plant, full and reduced.

    python3 compare.py                      # Rust `nominal` example (its default rtol 1e-6)
    python3 compare.py --rust-tol 1e-8 1e-10  # also Rust at the Python tolerances (see below)
    python3 compare.py --repeat 5           # Python timing: median of 5 launches per case

The Rust numbers come from `cargo run -q --release -p clutch --example nominal [-- reduced]`
run in the repository root, found from this file's location as benches/python/../.. (nothing
there is modified). With --rust-tol, a scratch crate is generated in a temporary directory (path
dependency on crates/clutch of the repository, the workspace Cargo.lock,
`cargo build --offline`, its own target dir) that runs the same launches through the public API
with `Solver { rtol, atol, .. }` and times them; it adds a second Rust column.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import launch as L  # noqa: E402

MAIN = os.path.abspath(os.path.join(HERE, "..", ".."))
CASES = [("full", "nominal", 0.28), ("full", "mu=0.32", 0.32),
         ("reduced", "nominal", 0.28), ("reduced", "mu=0.32", 0.32)]
NUM = r"(-?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|NaN|inf))"


def parse_duration(s: str) -> float:
    m = re.fullmatch(r"([\d.]+)(ns|µs|us|ms|s)", s.strip())
    if not m:
        return math.nan
    return float(m.group(1)) * {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}[m.group(2)]


def parse_rust_line(line: str):
    m = re.search(r"Metrics \{([^}]*)\}", line)
    metrics = {k: float(v) for k, v in re.findall(r"(\w+): " + NUM, m.group(1))} if m else {}
    status = line.split()[1] if len(line.split()) > 1 else "?"
    dur = parse_duration(line.split()[-1])
    return status, metrics, dur


def rust_example(model: str):
    cmd = ["cargo", "run", "-q", "--release", "-p", "clutch", "--example", "nominal"]
    if model == "reduced":
        cmd += ["--", "reduced"]
    out = subprocess.run(cmd, cwd=MAIN, capture_output=True, text=True, check=True).stdout
    res = {}
    for line in out.splitlines():
        if line.strip():
            res[line.split()[0]] = parse_rust_line(line)
    return res


SCRATCH_MAIN = r'''
use clutch::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let rtol: f64 = a[1].parse().unwrap();
    let atol: f64 = a[2].parse().unwrap();
    let repeat: usize = a[3].parse().unwrap();
    let base = ClutchParams::default();
    let nominal = Clutch::new(base.clone()).unwrap();
    for (model, mname) in [(DrivelineModel::Full, "full"), (DrivelineModel::Reduced, "reduced")] {
        for (name, mu) in [("nominal", 0.28), ("mu=0.32", 0.32)] {
            let mut p = base.clone();
            p.mu = mu;
            p.mu_s = mu;
            let d = Driveline { model, ..Driveline::default() };
            let l = Launch {
                plant: Clutch::new(p).unwrap(),
                driveline: d,
                nominal: nominal.clone(),
                nominal_driveline: d,
                controller: Controller::default(),
                manoeuvre: Manoeuvre::default(),
                solver: Solver { rtol, atol, ..Solver::default() },
            };
            let mut times = Vec::new();
            let mut o = l.simulate(None, |_| {});
            for _ in 0..repeat {
                let t = std::time::Instant::now();
                o = l.simulate(None, |_| {});
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let med = if times.is_empty() { f64::NAN } else { times[times.len() / 2] };
            println!("{mname} {name} {:?} {:?} {:?} median_s={med:e}", o.status, o.metrics, o.counters);
        }
    }
}
'''


def rust_scratch(rtol: float, atol: float, repeat: int):
    d = tempfile.mkdtemp(prefix="clutch_rustcheck_")
    try:
        os.makedirs(os.path.join(d, "src"))
        with open(os.path.join(d, "Cargo.toml"), "w") as f:
            f.write('[package]\nname = "rustcheck"\nversion = "0.1.0"\nedition = "2021"\n'
                    f'[dependencies]\nclutch = {{ path = "{MAIN}/crates/clutch" }}\n')
        with open(os.path.join(d, "src", "main.rs"), "w") as f:
            f.write(SCRATCH_MAIN)
        shutil.copy(os.path.join(MAIN, "Cargo.lock"), d)
        subprocess.run(["cargo", "build", "-q", "--release", "--offline"], cwd=d, check=True)
        out = subprocess.run([os.path.join(d, "target", "release", "rustcheck"), repr(rtol),
                              repr(atol), str(repeat)], capture_output=True, text=True,
                             check=True).stdout
    finally:
        shutil.rmtree(d, ignore_errors=True)
    res = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 3:
            continue
        m = re.search(r"Metrics \{([^}]*)\}", line)
        metrics = {k: float(v) for k, v in re.findall(r"(\w+): " + NUM, m.group(1))}
        med = float(re.search(r"median_s=(\S+)", line).group(1))
        res[(parts[0], parts[1])] = (parts[2], metrics, med)
    return res


def rel(a: float, b: float) -> float:
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if a == b:
        return 0.0
    return (b - a) / max(abs(a), 1e-300)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="Python launches timed per case")
    ap.add_argument("--rust-tol", nargs=2, type=float, metavar=("RTOL", "ATOL"),
                    help="also run Rust at these tolerances (scratch crate, ~30 s build)")
    ap.add_argument("--rust-repeat", type=int, default=20, help="Rust launches timed per case")
    ap.add_argument("--method", default="RK45", choices=["RK45", "DOP853"])
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    a = ap.parse_args()

    rust = {m: rust_example(m) for m in ("full", "reduced")}
    scratch = rust_scratch(*a.rust_tol, a.rust_repeat) if a.rust_tol else None

    for model, name, mu in CASES:
        st_r, m_r, dur_r = rust[model][name]
        r = L.make_launch(model, mu, a.rtol, a.atol, a.method).simulate()
        times = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            L.make_launch(model, mu, a.rtol, a.atol, a.method).simulate()
            times.append(time.perf_counter() - t0)
        t_py = statistics.median(times) if times else math.nan
        head = (f"\n== {model} model, {name} (plant mu = mu_s = {mu}, controller 0.28) ==\n"
                f"status: Rust {st_r}, Python {r.status};  time per launch: Rust example "
                f"{dur_r * 1e3:.2f} ms (single run, rtol 1e-6), Python {t_py:.3f} s "
                f"(median of {a.repeat}, {a.method} rtol {a.rtol:g}, nfev {r.nfev})")
        cols = f"{'metric':26s} {'Rust(1e-6)':>18s} {'Python':>18s} {'rel.diff':>10s}"
        if scratch:
            st_s, m_s, med_s = scratch[(model, name)]
            head += (f"\n        Rust rtol {a.rust_tol[0]:g}: status {st_s}, median "
                     f"{med_s * 1e3:.2f} ms per launch (of {a.rust_repeat})")
            cols += f" {'Rust(' + format(a.rust_tol[0], 'g') + ')':>18s} {'rel.diff':>10s}"
        print(head)
        print(cols)
        for k in L.METRIC_NAMES:
            vr, vp = m_r.get(k, math.nan), r.metrics[k]
            line = f"{k:26s} {vr:18.10g} {vp:18.10g} {rel(vr, vp):10.2e}"
            if scratch:
                vs = m_s.get(k, math.nan)
                line += f" {vs:18.10g} {rel(vs, vp):10.2e}"
            print(line)
    print("\nrel.diff = (Python - Rust)/|Rust|")


if __name__ == "__main__":
    main()
