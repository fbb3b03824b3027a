#!/usr/bin/env python3
"""Coverage of the robustness intervals on the launch (the experiment of issue 16).

For each design (monte-carlo, latin-hypercube, sobol) and each of SEEDS seeds, runs the
launch-robustness uncertainty with N samples (no Sobol' indices) and reads the 95 % intervals of
the mean, p50 and p95 of three metrics from summary.json; a reference run of REF samples (Sobol',
another seed) gives the "true" values. Prints, per design and statistic, the coverage (share of
seeds whose interval holds the reference) and the ratio of the mean interval width to the real
spread of the estimates (2 × 1.96 × their standard deviation across seeds).

Usage: scripts/coverage-launch.py [SEEDS=120] [N=256] [REF=400000]   (needs target/release/study)
DESIGNS=sobol,latin-hypercube limits the designs; the reference run is cached in the temp folder.
Writes only under a temporary folder.
"""
import json, os, re, statistics, subprocess, sys, tempfile

seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 120
n = int(sys.argv[2]) if len(sys.argv) > 2 else 256
ref_n = int(sys.argv[3]) if len(sys.argv) > 3 else 400000
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
binary = os.path.join(root, "target", "release", "study")
base = open(os.path.join(root, "studies", "launch-robustness.toml")).read()
base = base.replace("sobol_indices = true", "sobol_indices = false")
metrics = ["slip_time_s", "engine_dip_rpm", "jerk_peak_m_s3"]
stats = ["mean", "p50", "p95"]
tmp = tempfile.mkdtemp(prefix="coverage-launch-")

def run(design, seed, samples):
    text = re.sub(r'design = "[a-z-]+"', f'design = "{design}"', base)
    f = os.path.join(tmp, f"{design}.toml")
    open(f, "w").write(text)
    out = os.path.join(tmp, f"out-{design}-{seed}-{samples}")
    subprocess.run([binary, "run", f, "--out", out, "--samples", str(samples), "--seed", str(seed), "--quiet"],
                   check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    s = json.load(open(os.path.join(out, "summary.json")))
    subprocess.run(["rm", "-rf", out])
    return s

# The reference is cached between runs of the script (same build, same reference size).
cache = os.path.join(tempfile.gettempdir(), f"coverage-launch-reference-{ref_n}.json")
if os.path.exists(cache):
    ref = json.load(open(cache))
else:
    ref = run("sobol", 999_999, ref_n)
    json.dump(ref, open(cache, "w"))
truth = {(m, st): ref["metrics"][m][st] for m in metrics for st in stats}
print(f"reference: {ref_n} Sobol' samples; N = {n}, {seeds} seeds; 95 % intervals")
print(f"{'design':16s} {'metric':16s} {'stat':5s} {'coverage':>9s} {'width/spread':>13s}")
designs = os.environ.get("DESIGNS", "monte-carlo,latin-hypercube,sobol").split(",")
for design in designs:
    runs = [run(design, 1000 + k, n) for k in range(seeds)]
    for m in metrics:
        for st in stats:
            est = [r["metrics"][m][st] for r in runs]
            ci = [r["metrics"][m]["ci95"][st] for r in runs]
            ok = [c for c in ci if c is not None]
            cover = sum(1 for c in ok if c[0] <= truth[(m, st)] <= c[1]) / len(runs)
            width = statistics.mean(c[1] - c[0] for c in ok) if ok else float("nan")
            spread = 2 * 1.96 * statistics.stdev(est)
            print(f"{design:16s} {m:16s} {st:5s} {cover:9.3f} {width / spread:13.2f}")
