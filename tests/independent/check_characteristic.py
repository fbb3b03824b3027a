#!/usr/bin/env python3
"""Independent check of the `study` tool's static characteristic (characteristic.csv).

Written from the model specification only (its content is documented in docs/model.md §1-§2),
the ACC 2008 paper and the parameter documentation (the study-file keys, see studies/README.md),
without reading the Rust sources.

Usage:  check_characteristic.py STUDY.toml DIR/characteristic.csv [--tol 1e-9] [--floor 1e-6]

Every column is recomputed at every row from the formulas; for each column the maximum relative
error |got - expected| / max(|expected|, floor_col) is reported, where
floor_col = floor * max_rows |expected| (a small per-column floor, so that values that are zero
or result from cancellation, e.g. the clamp load next to the kiss point, are judged against the
column's scale). Exits 1 if any column exceeds --tol, 2 on a structural problem.

Pure Python 3.11 standard library (numpy is not needed).
"""

import argparse
import bisect
import csv
import math
import os
import sys
import tomllib

COLUMNS = [
    "x_mm", "bearing_load_n", "clamp_load_n",
    "torque_uniform_pressure_nm", "torque_uniform_wear_nm",
    "torque_contact_linear_nm", "torque_contact_convex_nm", "torque_contact_concave_nm",
    "inner_radius_linear_mm", "inner_radius_convex_mm", "inner_radius_concave_mm",
    "k_linear_n_per_m4", "k_convex_n_per_m4", "k_concave_n_per_m4",
]
EVOLUTIONS = ["linear", "convex", "concave"]

DIAPHRAGM_DEFAULTS = dict(
    youngs_modulus=206e9, poisson=0.3, thickness=2.6e-3, cone_height=4.42e-3,
    outer_diameter=0.22, inner_diameter=0.17, finger_ratio=1.15, band=0.08,
)


# ----------------------------------------------------------------------------- spring laws

def almen_laszlo(d):
    """Return F(s) of the Almen-Laszlo law for diaphragm parameters d."""
    E, nu, t, h0 = d["youngs_modulus"], d["poisson"], d["thickness"], d["cone_height"]
    De, Di = d["outer_diameter"], d["inner_diameter"]
    delta = De / Di
    K1 = (1.0 / math.pi) * ((delta - 1.0) / delta) ** 2 / (
        (delta + 1.0) / (delta - 1.0) - 2.0 / math.log(delta))
    c = 4.0 * E / ((1.0 - nu * nu) * K1 * De * De)

    def F(s):
        return c * (t * s * (h0 - s) * (h0 - s / 2.0) + t ** 3 * s)
    return F


def linear_interp(xs, ys):
    def f(x):
        if x <= xs[0]:
            return ys[0]
        if x >= xs[-1]:
            return ys[-1]
        k = bisect.bisect_right(xs, x) - 1
        k = min(max(k, 0), len(xs) - 2)
        h = xs[k + 1] - xs[k]
        return ys[k] + (ys[k + 1] - ys[k]) * (x - xs[k]) / h
    return f


def pchip_interp(xs, ys):
    """Monotone piecewise cubic Hermite (Fritsch-Carlson form with Fritsch-Butland weighted
    harmonic-mean interior slopes, as scipy's PchipInterpolator). End slopes: the one-sided
    secant of the first/last interval (as read from the parameter documentation; scipy's end rule differs)."""
    n = len(xs)
    h = [xs[k + 1] - xs[k] for k in range(n - 1)]
    dl = [(ys[k + 1] - ys[k]) / h[k] for k in range(n - 1)]
    m = [0.0] * n
    if n == 2:
        m = [dl[0], dl[0]]
    else:
        for k in range(1, n - 1):
            d0, d1 = dl[k - 1], dl[k]
            if d0 == 0.0 or d1 == 0.0 or (d0 > 0) != (d1 > 0):
                m[k] = 0.0
            else:
                w1 = 2.0 * h[k] + h[k - 1]
                w2 = h[k] + 2.0 * h[k - 1]
                m[k] = (w1 + w2) / (w1 / d0 + w2 / d1)
        m[0] = dl[0]
        m[-1] = dl[-1]

    def f(x):
        if x <= xs[0]:
            return ys[0]
        if x >= xs[-1]:
            return ys[-1]
        k = bisect.bisect_right(xs, x) - 1
        k = min(max(k, 0), n - 2)
        hk = h[k]
        t = (x - xs[k]) / hk
        t2, t3 = t * t, t * t * t
        h00 = 2 * t3 - 3 * t2 + 1
        h10 = t3 - 2 * t2 + t
        h01 = -2 * t3 + 3 * t2
        h11 = t3 - t2
        return h00 * ys[k] + h10 * hk * m[k] + h01 * ys[k + 1] + h11 * hk * m[k + 1]
    return f


class Model:
    def __init__(self, study_path):
        with open(study_path, "rb") as fh:
            st = tomllib.load(fh)
        self.study = st
        cl = st["clutch"]
        pad = cl["pad"]
        self.mu = float(cl["mu"])
        self.rho_b = float(cl["rho_b"])
        self.fn0_new = float(cl["fn0"])
        self.r1, self.r2, self.r0 = float(pad["r1"]), float(pad["r2"]), float(pad["r0"])
        self.f_full = float(pad["f_full"])
        self.faces = float(pad.get("faces", 2))

        spring = cl.get("spring", {})
        dia = dict(DIAPHRAGM_DEFAULTS)
        dia.update({k: float(v) for k, v in spring.get("diaphragm", {}).items()})
        self.dia = dia
        self.F = almen_laszlo(dia)
        self.width = float(spring.get("hysteresis", {}).get("width", 1.0))

        wear = spring.get("wear", {})
        self.w = float(wear.get("wear", 0.0))
        self.installed_fraction = float(wear.get("installed_fraction", 1.0))
        self.shift_ratio = float(wear.get("bearing_shift_ratio", 0.0))
        s_inst = self.installed_fraction * dia["cone_height"]
        self.fn0 = self.fn0_new * self.F(s_inst - self.w) / self.F(s_inst)

        bearing = spring.get("bearing", {})
        self.source = bearing.get("source", "diaphragm")
        self.knots = None
        if self.source == "table":
            if "csv" in bearing:
                path = os.path.join(os.path.dirname(os.path.abspath(study_path)), bearing["csv"])
                xs, cs, os_ = [], [], []
                with open(path, newline="") as fh:
                    rd = csv.DictReader(fh)
                    for row in rd:
                        xs.append(float(row["x_mm"]) / 1000.0)
                        cs.append(float(row["closing_n"]))
                        os_.append(float(row["opening_n"]))
            else:
                xs = [float(v) for v in bearing["x"]]
                cs = [float(v) for v in bearing["closing"]]
                os_ = [float(v) for v in bearing["opening"]]
            assert xs[0] == 0.0 and all(b > a for a, b in zip(xs, xs[1:])), "bad table x"
            mids = [(o + c) / 2.0 for o, c in zip(os_, cs)]
            halfs = [self.width * (o - c) / 2.0 for o, c in zip(os_, cs)]
            closing = [m - d for m, d in zip(mids, halfs)]
            interp = bearing.get("interp", "linear")
            if interp == "linear":
                self._closing = linear_interp(xs, closing)
            elif interp == "monotone-cubic":
                self._closing = pchip_interp(xs, closing)
            else:
                raise SystemExit(f"unknown interp {interp!r}")
            self.knots = xs
        elif self.source == "diaphragm":
            rf, band = dia["finger_ratio"], dia["band"]
            F = self.F
            self._closing = lambda x: (1.0 - self.width * band) * (F(x / rf) / rf)
        else:
            raise SystemExit(f"unknown bearing source {self.source!r}")

        ch = st.get("characteristic", {})
        self.points = int(ch["points"]) if "points" in ch else None
        self.x_max_given = float(ch["x_max"]) if "x_max" in ch else None

    # bearing load on the closing branch at position x (wear shifts the bearing curve)
    def bearing(self, x):
        return self._closing(x + self.shift_ratio * self.w)

    def fn(self, x):
        return self.fn0 - self.rho_b * self.bearing(x)

    def kiss_point(self):
        """Smallest x with Fn(x) <= 0: coarse scan for the first sign change, then bisection
        down to adjacent floating-point numbers."""
        if self.fn(0.0) <= 0.0:
            return 0.0
        if self.knots is not None:
            # Piecewise linear / piecewise monotone: extrema at knots (shifted by the wear shift).
            off = self.shift_ratio * self.w
            cand = sorted({k - off for k in self.knots if k - off > 0.0})
            grid = [0.0] + cand
            # refine each segment too (harmless, and covers monotone-cubic safety)
            fine = []
            for a, b in zip(grid, grid[1:]):
                for j in range(64):
                    fine.append(a + (b - a) * j / 64)
            fine.append(grid[-1])
            grid = fine
        else:
            xlim = 3.0 * self.dia["cone_height"] * self.dia["finger_ratio"]
            n = 200000
            grid = [xlim * i / n for i in range(n + 1)]
        prev = grid[0]
        for x in grid[1:]:
            if self.fn(x) <= 0.0:
                lo, hi = prev, x
                while True:
                    mid = 0.5 * (lo + hi)
                    if mid <= lo or mid >= hi:
                        break
                    if self.fn(mid) <= 0.0:
                        hi = mid
                    else:
                        lo = mid
                return hi
            prev = x
        raise SystemExit("no kiss point: Fn never reaches 0 on the closing branch")

    def ri(self, evo, fe):
        s = min(max(fe / self.f_full, 0.0), 1.0)
        r0, r1 = self.r0, self.r1
        if evo == "linear":
            return r0 - (r0 - r1) * s
        if evo == "convex":
            return r1 + (r0 - r1) * (1.0 - s) ** 3
        if evo == "concave":
            return r0 - (r0 - r1) * s ** 3
        raise ValueError(evo)

    def row(self, x, kiss):
        r1, r2 = self.r1, self.r2
        fto = self.bearing(x)
        fe = max(self.fn(x), 0.0) if x < kiss else 0.0
        out = {"x_mm": x * 1000.0, "bearing_load_n": fto, "clamp_load_n": fe}
        r_up = 2.0 / 3.0 * (r2 ** 3 - r1 ** 3) / (r2 ** 2 - r1 ** 2)
        r_uw = (r1 + r2) / 2.0
        out["torque_uniform_pressure_nm"] = self.faces * self.mu * r_up * fe
        out["torque_uniform_wear_nm"] = self.faces * self.mu * r_uw * fe
        for e in EVOLUTIONS:
            a = self.ri(e, fe)
            r_c = (3 * r2 ** 2 + 4 * a * r2 + 3 * a ** 2) / (5 * (a + r2))
            out[f"torque_contact_{e}_nm"] = self.faces * self.mu * r_c * fe
            out[f"inner_radius_{e}_mm"] = a * 1000.0
            out[f"k_{e}_n_per_m4"] = (6 * fe / (math.pi * (r2 - a) ** 3 * (r2 + a))) if fe != 0.0 else 0.0
        return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("study")
    ap.add_argument("csv")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--floor", type=float, default=1e-6,
                    help="per-column floor as a fraction of the column's max |expected|")
    ap.add_argument("--show", type=int, default=0, help="print the N worst rows per failing column")
    args = ap.parse_args()

    model = Model(args.study)
    kiss = model.kiss_point()
    x_max = model.x_max_given if model.x_max_given is not None else 1.25 * kiss

    with open(args.csv, newline="") as fh:
        rd = csv.reader(fh)
        header = next(rd)
        rows = [[float(v) for v in r] for r in rd if r]
    status = 0
    if header != COLUMNS:
        print(f"HEADER MISMATCH:\n  got      {header}\n  expected {COLUMNS}")
        return 2
    n = len(rows)
    if model.points is not None and n != model.points:
        print(f"ROW COUNT MISMATCH: got {n}, study points = {model.points}")
        status = 2

    expected = [model.row(x_max * i / (n - 1), kiss) for i in range(n)]

    print(f"study {args.study}")
    print(f"  source={model.source} faces={model.faces:g} mu={model.mu:g} rho_b={model.rho_b:g} "
          f"width={model.width:g} wear={model.w:g} m")
    print(f"  Fn0(w) = {model.fn0:.12g} N   kiss point = {kiss * 1000:.15g} mm   "
          f"x_max = {x_max * 1000:.15g} mm   rows = {n}")
    print(f"  {'column':<28} {'max rel err':>12} {'row':>5} {'got':>24} {'expected':>24}")
    worst_overall = 0.0
    for j, col in enumerate(COLUMNS):
        exp_col = [e[col] for e in expected]
        got_col = [r[j] for r in rows]
        scale = max(abs(v) for v in exp_col)
        floor = max(args.floor * scale, 1e-300)
        errs = [abs(g - e) / max(abs(e), floor) for g, e in zip(got_col, exp_col)]
        i = max(range(n), key=lambda k: errs[k])
        flag = "" if errs[i] <= args.tol else "   <-- FAIL"
        print(f"  {col:<28} {errs[i]:12.3e} {i:5d} {got_col[i]:24.17g} {exp_col[i]:24.17g}{flag}")
        worst_overall = max(worst_overall, errs[i])
        if errs[i] > args.tol:
            status = max(status, 1)
            if args.show:
                bad = sorted(range(n), key=lambda k: -errs[k])[:args.show]
                for k in sorted(bad):
                    print(f"      row {k:4d} x={rows[k][0]:.12g} mm  got {got_col[k]:.17g}  "
                          f"expected {exp_col[k]:.17g}  rel {errs[k]:.3e}")
    print(f"  worst column error {worst_overall:.3e} (tol {args.tol:g}) -> "
          f"{'OK' if status == 0 else 'FAIL'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
