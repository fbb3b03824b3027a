#!/usr/bin/env python3
"""Independent Python/SciPy model of one closed-loop dry-clutch vehicle launch.

Written from the model specification only (its content is documented in docs/model.md), the
paper, and the module / field documentation of the Rust crate `clutch`, without reading the Rust
function bodies, so that it can cross-check the Rust implementation and serve as a speed
baseline.

Model (defaults = the Rust defaults):
  * clutch characteristic: Fn = Fn0 - rhoB Fto(x, z), kiss point xbar on the closing branch,
    Fn_eff = max(Fn, 0) for x < xbar else 0, Tf = faces mu Rmu(Fn_eff) Fn_eff, parabolic pressure
    with linear inner-radius evolution;
  * Belleville bearing load: Almen-Laszlo law seen through the finger lever, hysteresis band
    +-band*load, Dahl law dz/dt = (xdot - z |xdot|)/xh;
  * driveline: full model (1)-(2) or reduced model (3)-(4) of the paper, Table I;
  * decoupling launch controller with back-calculation anti-windup, first-order actuator and
    engine-torque lag, hysteresis observer zhat; post-lock phase with bumpless transfer;
  * hybrid stick/slip with located events (scipy solve_ivp, terminal events, restart).

CLI:  python3 launch.py [--model full|reduced] [--mu 0.28] [--repeat N] [--rtol ..] [--atol ..]
prints the metrics as JSON; with --repeat N it also times N launches (median s per launch).
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

RPM = math.pi / 30.0  # rpm -> rad/s


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClutchParams:
    r1: float = 0.074
    r2: float = 0.108
    r0: float = math.sqrt(0.108**2 - 0.1 * (0.108**2 - 0.074**2))
    f_full: float = 1500.0  # F^, full-contact load
    faces: int = 2
    mu: float = 0.28
    mu_s: float = 0.28
    rho_b: float = 1.1
    fn0: float = 3000.0
    # diaphragm (Almen-Laszlo) + finger lever
    e: float = 206e9
    nu: float = 0.3
    t: float = 2.6e-3
    h0: float = 4.42e-3
    de: float = 0.22
    di: float = 0.17
    rho_f: float = 1.15
    band: float = 0.08
    # hysteresis
    width: float = 1.0
    xh: float = 2e-4


@dataclass(frozen=True)
class DrivelineParams:
    model: str = "full"  # "full" | "reduced"
    je: float = 0.2
    jc: float = 0.1
    jeq: float = 0.670
    jw: float = 133.0
    kds: float = 60.0
    kmw: float = 6200.0
    ig: float = 3.08
    id: float = 3.94
    bmw: float = 295.0
    be: float = 0.03
    tl: float = 40.0
    rw: float = 0.3
    w_eps: float = 0.05

    @property
    def ratio(self) -> float:
        return self.ig * self.id

    @property
    def jv(self) -> float:
        return self.jc + self.jeq + self.jw / self.ratio**2


@dataclass(frozen=True)
class ControllerParams:
    kp_c: float = 40.0
    ki_c: float = 200.0
    kp_e: float = 8.0
    ki_e: float = 60.0
    tt: float = 0.05
    tau_a: float = 0.03
    x_min: float = 0.0
    x_max: float = 3e-3
    tau_e: float = 0.05
    te_min: float = 0.0
    te_max: float = 150.0


@dataclass(frozen=True)
class Manoeuvre:
    we0_rpm: float = 1500.0
    wc0_rpm: float = 0.0
    wf_rpm: float = 1000.0
    duration: float = 2.0
    delta_rpm: float = 10.0
    lock_deadline: float = 3.0
    settle: float = 1.0
    stall_rpm: float = 400.0
    max_switches: int = 50


@dataclass(frozen=True)
class SolverParams:
    method: str = "RK45"
    rtol: float = 1e-8
    atol: float = 1e-10
    sample_dt: float = 5e-4  # metric sampling grid [s]
    refine: bool = True  # refine each sampled maximum on the dense output


# --------------------------------------------------------------------------------------------
# Clutch characteristic
# --------------------------------------------------------------------------------------------
class Clutch:
    """Static characteristic x, z -> clamp load -> torque, and its inverse."""

    def __init__(self, p: ClutchParams):
        self.p = p
        d = p.de / p.di
        k1 = (1.0 / math.pi) * ((d - 1.0) / d) ** 2 / ((d + 1.0) / (d - 1.0) - 2.0 / math.log(d))
        self.c = 4.0 * p.e / ((1.0 - p.nu**2) * k1 * p.de**2)
        # F(s) = C t (0.5 s^3 - 1.5 h0 s^2 + (h0^2 + t^2) s)
        self.ct = self.c * p.t
        disc = 3.0 * p.h0**2 - 6.0 * p.t**2
        if disc <= 0:
            raise ValueError("spring has no load maximum")
        self.s_peak = p.h0 - math.sqrt(disc) / 3.0
        self.x_peak = p.rho_f * self.s_peak
        self.bw = p.band * p.width  # half band as a fraction of the mid-line load
        # Rmu at full contact
        self.rmu_full = self.rmu_of_a(p.r1)
        # kiss point on the closing branch: Fn0 - rhoB m(x)(1 - bw) = 0
        target_m = p.fn0 / (p.rho_b * (1.0 - self.bw))
        if target_m >= self.m(self.x_peak):
            raise ValueError("clutch cannot open")
        self.xbar = self.x_of_m(target_m)

    # --- spring ---------------------------------------------------------------------------
    def f_spring(self, s: float) -> float:
        p = self.p
        return self.ct * (0.5 * s**3 - 1.5 * p.h0 * s * s + (p.h0 * p.h0 + p.t * p.t) * s)

    def df_spring(self, s: float) -> float:
        p = self.p
        return self.ct * (1.5 * s * s - 3.0 * p.h0 * s + (p.h0 * p.h0 + p.t * p.t))

    def m(self, x: float) -> float:
        """Mid-line bearing load Fto_mid(x) = F(x/rho_f)/rho_f [N]."""
        rf = self.p.rho_f
        return self.f_spring(x / rf) / rf

    def dm(self, x: float) -> float:
        rf = self.p.rho_f
        return self.df_spring(x / rf) / (rf * rf)

    def x_of_m(self, mt: float) -> float:
        """x in [0, x_peak] with m(x) = mt (Newton from the left: F concave increasing there)."""
        ft = mt * self.p.rho_f
        s = 0.0
        for _ in range(100):
            ds = (ft - self.f_spring(s)) / self.df_spring(s)
            s += ds
            if abs(ds) <= 1e-16 * self.p.h0:
                break
        return self.p.rho_f * s

    # --- clamp load -----------------------------------------------------------------------
    def fn_raw(self, x: float, z: float) -> float:
        """(10) Fn0 - rhoB Fto(x, z), before the cut-off (11)."""
        p = self.p
        return p.fn0 - p.rho_b * self.m(x) * (1.0 + z * self.bw)

    def fn_eff(self, x: float, z: float) -> float:
        if x >= self.xbar:
            return 0.0
        f = self.fn_raw(x, z)
        return f if f > 0.0 else 0.0

    # --- friction radius ------------------------------------------------------------------
    def rmu_of_a(self, a: float) -> float:
        r2 = self.p.r2
        return (3.0 * r2 * r2 + 4.0 * a * r2 + 3.0 * a * a) / (5.0 * (a + r2))

    def drmu_da(self, a: float) -> float:
        r2 = self.p.r2
        return (3.0 * a * a + 6.0 * a * r2 + r2 * r2) / (5.0 * (a + r2) ** 2)

    def a_of_f(self, f: float) -> float:
        p = self.p
        s = f / p.f_full
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        return p.r0 - (p.r0 - p.r1) * s

    def g(self, f: float) -> float:
        """Rmu(F) F [N m] (per face, per unit mu)."""
        return self.rmu_of_a(self.a_of_f(f)) * f

    def dg(self, f: float) -> float:
        p = self.p
        a = self.a_of_f(f)
        if f < p.f_full:
            return self.rmu_of_a(a) - f * self.drmu_da(a) * (p.r0 - p.r1) / p.f_full
        return self.rmu_of_a(a)

    def torque_of_f(self, f: float, mu: float) -> float:
        return self.p.faces * mu * self.g(f)

    def torque(self, x: float, z: float, mu: float) -> float:
        return self.p.faces * mu * self.g(self.fn_eff(x, z))

    def torque_grad(self, x: float, z: float, mu: float):
        """(dTf/dx, dTf/dz) of the characteristic at (x, z) (0 where Fn_eff = 0)."""
        f = self.fn_eff(x, z)
        if f <= 0.0:
            return 0.0, 0.0
        p = self.p
        k = p.faces * mu * self.dg(f)
        dfdx = -p.rho_b * self.dm(x) * (1.0 + z * self.bw)
        dfdz = -p.rho_b * self.m(x) * self.bw
        return k * dfdx, k * dfdz

    def f_of_torque(self, tq: float, mu: float) -> float:
        """Clamp load with faces mu Rmu(F) F = tq, tq > 0 (safeguarded Newton)."""
        p = self.p
        tg = tq / (p.faces * mu)
        if tg >= self.rmu_full * p.f_full:
            return tg / self.rmu_full
        lo, hi = 0.0, p.f_full
        f = tg / self.rmu_of_a(p.r0)  # Rmu is largest at r0: f starts left of the root
        for _ in range(100):
            r = self.g(f) - tg
            if r > 0.0:
                hi = f
            else:
                lo = f
            fn = f - r / self.dg(f)
            if not (lo < fn < hi):
                fn = 0.5 * (lo + hi)
            if abs(fn - f) <= 1e-15 * p.f_full:
                f = fn
                break
            f = fn
        return f

    def position_for_torque(self, tq: float, z: float, mu: float) -> float:
        """Inverse of torque(x, z, mu) on [0, xbar]: tq <= 0 -> the lift-off position of state z
        (where Fn(x, z) = 0, the limit of the inverse as tq -> 0+; xbar on the closing branch),
        tq >= Tf(0, z) -> 0."""
        if tq <= 0.0:
            f = 0.0
        elif tq >= self.torque(0.0, z, mu):
            return 0.0
        else:
            f = self.f_of_torque(tq, mu)
        p = self.p
        mt = (p.fn0 - f) / (p.rho_b * (1.0 + z * self.bw))
        x = self.x_of_m(mt)
        return min(max(x, 0.0), self.xbar)


# --------------------------------------------------------------------------------------------
# Launch
# --------------------------------------------------------------------------------------------
# state slots
WE, WC, THCM, WM, DTHMW, WW, X, Z, TE, IC, IE, EF, ZH = range(13)
NSTATE = 13
FWD, BWD, LOCK = 1, -1, 0


def smoothstep(t: float, T: float):
    u = t / T
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u) / T


@dataclass
class Result:
    status: str
    metrics: dict
    t_end: float
    nfev: int = 0
    nsteps: int = 0
    events: list = field(default_factory=list)


class Launch:
    def __init__(self, plant: ClutchParams = ClutchParams(), nominal: ClutchParams = ClutchParams(),
                 driveline: DrivelineParams = DrivelineParams(),
                 nominal_driveline: DrivelineParams | None = None,
                 controller: ControllerParams = ControllerParams(),
                 manoeuvre: Manoeuvre = Manoeuvre(), solver: SolverParams = SolverParams()):
        self.pl = Clutch(plant)
        self.nom = Clutch(nominal)
        self.d = driveline
        self.nd = nominal_driveline or driveline
        self.c = controller
        self.man = manoeuvre
        self.s = solver
        self.reduced = driveline.model == "reduced"
        m = manoeuvre
        self.we0 = m.we0_rpm * RPM
        self.wc0 = m.wc0_rpm * RPM
        self.wf = m.wf_rpm * RPM
        self.dlt = m.delta_rpm * RPM

    # --- references and road load ---------------------------------------------------------
    def refs(self, t: float):
        S, Sd = smoothstep(t, self.man.duration)
        de = self.wf - self.we0
        dc = self.wf + self.dlt - self.wc0
        return self.we0 + de * S, de * Sd, self.wc0 + dc * S, dc * Sd

    def tl(self, ww: float) -> float:
        r = ww / self.d.w_eps
        r = -1.0 if r < -1.0 else (1.0 if r > 1.0 else r)
        return self.d.tl * r

    def dtl(self, ww: float) -> float:
        return self.d.tl / self.d.w_eps if abs(ww) < self.d.w_eps else 0.0

    # --- controller -------------------------------------------------------------------------
    def control(self, t, y, phase):
        """Returns (x_ref, te_ref_sat, dIc, dIe, te_ref_unsat)."""
        c, nd, nom = self.c, self.nd, self.nom
        we_ref, dwe_ref, wc_ref, dwc_ref = self.refs(t)
        we, wc, x, zh = y[WE], y[WC], y[X], y[ZH]
        ee = we_ref - we
        tl_ff = nd.tl / nd.ratio
        if phase == 0:  # slip (decoupling) phase
            ec = wc_ref - wc
            u_c = nd.jv * dwc_ref + tl_ff + c.kp_c * ec + y[IC]
            tmax = nom.torque(c.x_min, zh, nom.p.mu)
            s_c = 0.0 if u_c < 0.0 else (tmax if u_c > tmax else u_c)
            dic = c.ki_c * ec + (s_c - u_c) / c.tt
            x_ref = nom.position_for_torque(s_c, zh, nom.p.mu)
            x_ref = c.x_min if x_ref < c.x_min else (c.x_max if x_ref > c.x_max else x_ref)
            u_e = nom.torque(x, zh, nom.p.mu) + nd.je * dwe_ref + nd.be * we + c.kp_e * ee + y[IE]
        else:  # post-lock
            dic = 0.0
            x_ref = c.x_min
            u_e = (nd.je + nd.jv) * dwe_ref + tl_ff + nd.be * we + c.kp_e * ee + y[IE]
        s_e = c.te_min if u_e < c.te_min else (c.te_max if u_e > c.te_max else u_e)
        die = c.ki_e * ee + (s_e - u_e) / c.tt
        return x_ref, s_e, dic, die, u_e

    # --- plant ------------------------------------------------------------------------------
    def rhs(self, t, y, mode, phase):
        d, pl, c = self.d, self.pl, self.c
        dy = [0.0] * NSTATE
        x_ref, te_sat, dic, die, _ = self.control(t, y, phase)
        xd = (x_ref - y[X]) / c.tau_a
        dy[X] = xd
        xh = pl.p.xh
        dy[Z] = (xd - y[Z] * abs(xd)) / xh
        dy[ZH] = (xd - y[ZH] * abs(xd)) / self.nom.p.xh
        dy[TE] = (te_sat - y[TE]) / c.tau_e
        dy[IC] = dic
        dy[IE] = die
        we, wc, te = y[WE], y[WC], y[TE]
        r = d.ratio
        if self.reduced:
            ww = wc / r
            tlr = self.tl(ww) / r
            if mode == LOCK:
                acc = (te - d.be * we - tlr) / (d.je + d.jv)
                dwe = dwc = acc
            else:
                tf = mode * pl.torque(y[X], y[Z], pl.p.mu)
                dwe = (te - d.be * we - tf) / d.je
                dwc = (tf - tlr) / d.jv
                dy[EF] = abs(tf * (we - wc))
            dy[WE], dy[WC], dy[WM], dy[WW] = dwe, dwc, dwc, dwc / r
            return dy
        tds = d.kds * y[THCM]
        wm, ww = y[WM], y[WW]
        slip_mw = wm / r - ww
        tm = (d.kmw * y[DTHMW] + d.bmw * slip_mw) / r
        if mode == LOCK:
            acc = (te - d.be * we - tds) / (d.je + d.jc)
            dwe = dwc = acc
        else:
            tf = mode * pl.torque(y[X], y[Z], pl.p.mu)
            dwe = (te - d.be * we - tf) / d.je
            dwc = (tf - tds) / d.jc
            dy[EF] = abs(tf * (we - wc))
        dy[WE] = dwe
        dy[WC] = dwc
        dy[THCM] = wc - wm
        dy[WM] = (tds - tm) / d.jeq
        dy[DTHMW] = slip_mw
        dy[WW] = (r * tm - self.tl(ww)) / d.jw
        return dy

    def hold(self, t, y, phase):
        """Holding torque of the locked clutch [N m] (Te from the state)."""
        d = self.d
        te_net = y[TE] - d.be * y[WE]
        if self.reduced:
            tlr = self.tl(y[WC] / d.ratio) / d.ratio
            return (d.jv * te_net + d.je * tlr) / (d.je + d.jv)
        return (d.jc * te_net + d.je * d.kds * y[THCM]) / (d.je + d.jc)

    def capacity(self, y):
        return self.pl.torque(y[X], y[Z], self.pl.p.mu_s)

    def dwc(self, t, y, mode, phase):
        return self.rhs(t, y, mode, phase)[WC]

    # --- jerk -------------------------------------------------------------------------------
    def jerk_full_vec(self, Y):
        """Vehicle jerk rw * d2(ww)/dt2 of the full model on an array of states (13 x N)."""
        d = self.d
        r = d.ratio
        thcm, wm, dth, ww = Y[THCM], Y[WM], Y[DTHMW], Y[WW]
        slip = wm / r - ww
        tm = (d.kmw * dth + d.bmw * slip) / r
        dwm = (d.kds * thcm - tm) / d.jeq
        tl = d.tl * np.clip(ww / d.w_eps, -1.0, 1.0)
        dww = (r * tm - tl) / d.jw
        dtm = (d.kmw * slip + d.bmw * (dwm / r - dww)) / r
        dtl = np.where(np.abs(ww) < d.w_eps, d.tl / d.w_eps, 0.0)
        return d.rw * (r * dtm - dtl * dww) / d.jw

    def jerk_reduced(self, t, y, mode, phase):
        d, pl = self.d, self.pl
        r = d.ratio
        dy = self.rhs(t, y, mode, phase)
        dwc = dy[WC]
        dtl = self.dtl(y[WC] / r)
        if mode == LOCK:
            dd = (dy[TE] - d.be * dwc - dtl * dwc / r**2) / (d.je + d.jv)
        else:
            gx, gz = pl.torque_grad(y[X], y[Z], pl.p.mu)
            dtf = mode * (gx * dy[X] + gz * dy[Z])
            dd = (dtf - dtl * dwc / r**2) / d.jv
        return d.rw * dd / r

    # --- simulation -------------------------------------------------------------------------
    def initial_state(self):
        y = np.zeros(NSTATE)
        y[WE] = self.we0
        y[WC] = self.wc0
        y[WM] = self.wc0
        y[WW] = self.wc0 / self.d.ratio
        y[X] = self.c.x_max
        y[Z] = -1.0
        y[ZH] = -1.0
        y[TE] = self.d.be * self.we0
        return y

    def _peak(self, best, ts, vals, fun):
        """Running maximum: the largest sample, refined on the dense output between its
        neighbours (bounded Brent search) when it beats the running best."""
        i = int(np.argmax(vals))
        v = float(vals[i])
        if not v > best:
            return best
        if self.s.refine and len(ts) > 1:
            lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
            if hi > lo:
                r = minimize_scalar(lambda tt: -fun(tt), bounds=(lo, hi), method="bounded",
                                    options={"xatol": 1e-10})
                v = max(v, -float(r.fun))
        return v

    def simulate(self, record=None) -> Result:
        s, man, d = self.s, self.man, self.d
        t = 0.0
        y = self.initial_state()
        mode, phase = FWD, 0
        t_tx = math.nan
        t_lock = math.nan
        lurch = math.nan
        t_end = man.lock_deadline
        switches = 0
        status = None
        nfev = nsteps = 0
        ev_log = []
        w_stall = man.stall_rpm * RPM
        # running metrics
        jerk_peak = 0.0
        over = 0.0
        dip = 0.0
        we_min = math.inf
        wc_max_after = -math.inf
        xbar = self.pl.xbar

        while True:
            # events of the current mode
            def ev_mode(tt, yy, mode=mode):
                if mode == LOCK:
                    return self.capacity(yy) - abs(self.hold(tt, yy, phase))
                return mode * (yy[WE] - yy[WC])
            ev_mode.terminal = True
            ev_mode.direction = -1

            def ev_stall(tt, yy):
                return yy[WE] - w_stall
            ev_stall.terminal = True
            ev_stall.direction = -1
            events = [ev_mode, ev_stall]
            if math.isnan(t_tx):
                K = 1e6  # N/m: keeps the function negative past xbar, continuous at xbar
                pl = self.pl

                def ev_tx(tt, yy):
                    xx = yy[X]
                    if xx < xbar:
                        return pl.fn_raw(xx, yy[Z])
                    return pl.fn_raw(xbar, yy[Z]) - K * (xx - xbar)
                ev_tx.terminal = True
                ev_tx.direction = 1
                events.append(ev_tx)

            fun = (lambda tt, yy, mode=mode, phase=phase: self.rhs(tt, yy, mode, phase))
            sol = solve_ivp(fun, (t, t_end), y, method=s.method, rtol=s.rtol, atol=s.atol,
                            dense_output=True, events=events)
            nfev += sol.nfev
            nsteps += len(sol.t) - 1
            if sol.status < 0:
                status = "failed"
                break
            t1 = sol.t[-1]
            # ---- sample the segment [t, t1] for the metrics
            k0 = math.floor(t / s.sample_dt) + 1
            k1 = math.ceil(t1 / s.sample_dt)
            grid = np.arange(k0, k1) * s.sample_dt
            ts = np.unique(np.concatenate(([t], grid[(grid > t) & (grid < t1)], sol.t, [t1])))
            Y = sol.sol(ts)
            Y[:, 0] = y
            Y[:, -1] = sol.y[:, -1]
            def jerk_at(tt, mode=mode, phase=phase, sol=sol):
                yy = sol.sol(tt)
                if self.reduced:
                    return self.jerk_reduced(tt, yy, mode, phase)
                return float(self.jerk_full_vec(yy[:, None])[0])
            if self.reduced:
                jk = np.array([self.jerk_reduced(ts[i], Y[:, i], mode, phase)
                               for i in range(len(ts))])
            else:
                jk = self.jerk_full_vec(Y)
            jerk_peak = self._peak(jerk_peak, ts, np.abs(jk), lambda tt: abs(jerk_at(tt)))
            we_min = -self._peak(-we_min, ts, -Y[WE], lambda tt: -sol.sol(tt)[WE])
            if phase == 0:
                def err(tt, sol=sol):
                    return sol.sol(tt)[WE] - self.refs(tt)[0]
                S = np.clip(ts / man.duration, 0.0, 1.0)
                we_ref = self.we0 + (self.wf - self.we0) * S * S * (3.0 - 2.0 * S)
                e = Y[WE] - we_ref
                over = self._peak(over, ts, e, err)
                dip = self._peak(dip, ts, -e, lambda tt: -err(tt))
            else:
                wc_max_after = self._peak(wc_max_after, ts, Y[WC], lambda tt: sol.sol(tt)[WC])
            if record is not None:
                record(ts, Y, mode, phase)
            t = t1
            y = sol.y[:, -1].copy()
            if sol.status == 0:  # reached t_end
                status = "no-lock-up" if phase == 0 else "locked"
                break
            # which event fired at t1
            fired = [i for i, te in enumerate(sol.t_events) if len(te) and te[-1] == t1]
            i = fired[0] if fired else 0
            if i == 1:
                status = "stalled"
                break
            if i == 2:  # first torque transmission
                t_tx = t
                ev_log.append(("transmission", t))
                continue
            # mode event
            switches += 1
            if switches > man.max_switches:
                status = "failed"
                break
            if mode != LOCK:
                # slip speed reached zero: lock if the holding torque is within the capacity
                ym = y.copy()
                w = (d.je * y[WE] + (d.jv if self.reduced else d.jc) * y[WC]) / \
                    (d.je + (d.jv if self.reduced else d.jc))
                ym[WE] = ym[WC] = w
                if self.reduced:
                    ym[WM] = w
                    ym[WW] = w / d.ratio
                h = self.hold(t, ym, phase)
                if abs(h) <= self.capacity(ym):
                    dwc_minus = self.dwc(t, y, mode, phase)
                    y = ym
                    new_phase = phase
                    if phase == 0:
                        # bumpless transfer: re-set Ie so that Te_ref is continuous
                        _, _, _, _, u_old = self.control(t, y, 0)
                        y_tmp = y.copy()
                        y_tmp[IE] = 0.0
                        _, _, _, _, u_new0 = self.control(t, y_tmp, 1)
                        y[IE] = u_old - u_new0
                        new_phase = 1
                    dwc_plus = self.dwc(t, y, LOCK, new_phase)
                    if math.isnan(t_lock):
                        t_lock = t
                        lurch = d.rw * abs(dwc_plus - dwc_minus) / d.ratio
                        t_end = t_lock + man.settle
                    # jerk right after the lock (new mode / phase)
                    mode, phase = LOCK, new_phase
                    ev_log.append(("lock", t))
                else:
                    mode = -mode
                    ev_log.append(("reverse", t))
            else:
                h = self.hold(t, y, phase)
                mode = FWD if h > 0 else BWD
                ev_log.append(("break-away", t))

        wf = self.wf
        metrics = {
            "slip_time_s": t_lock - t_tx,
            "lock_time_s": t_lock,
            "jerk_peak_m_s3": jerk_peak,
            "lurch_m_s2": lurch,
            "engine_overshoot_rpm": over / RPM,
            "engine_dip_rpm": dip / RPM,
            "min_engine_speed_rpm": we_min / RPM,
            "driveline_overshoot_pct": (100.0 * max(wc_max_after - wf, 0.0) / wf
                                        if not math.isnan(t_lock) else math.nan),
            "friction_energy_j": float(y[EF]),
        }
        return Result(status, metrics, t, nfev, nsteps, ev_log)


METRIC_NAMES = ["slip_time_s", "lock_time_s", "jerk_peak_m_s3", "lurch_m_s2",
                "engine_overshoot_rpm", "engine_dip_rpm", "min_engine_speed_rpm",
                "driveline_overshoot_pct", "friction_energy_j"]


def make_launch(model="full", mu=0.28, rtol=1e-8, atol=1e-10, method="RK45", sample_dt=5e-4,
                refine=True):
    plant = replace(ClutchParams(), mu=mu, mu_s=mu)
    d = DrivelineParams(model=model)
    return Launch(plant=plant, nominal=ClutchParams(), driveline=d, nominal_driveline=d,
                  solver=SolverParams(method=method, rtol=rtol, atol=atol, sample_dt=sample_dt,
                                      refine=refine))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", choices=["full", "reduced"], default="full")
    ap.add_argument("--mu", type=float, default=0.28, help="plant mu = mu_s (controller: 0.28)")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--method", default="RK45", choices=["RK45", "DOP853"])
    ap.add_argument("--sample-dt", type=float, default=5e-4, help="metric sampling grid [s]")
    ap.add_argument("--no-refine", action="store_true",
                    help="report the largest sample instead of refining each maximum")
    ap.add_argument("--repeat", type=int, default=0, help="time N launches, print median s/launch")
    a = ap.parse_args(argv)
    la = make_launch(a.model, a.mu, a.rtol, a.atol, a.method, a.sample_dt, not a.no_refine)
    r = la.simulate()
    out = {"model": a.model, "mu": a.mu, "status": r.status, "t_end": r.t_end,
           "kiss_point_m": la.pl.xbar, "nfev": r.nfev, "steps": r.nsteps,
           "events": r.events, "metrics": r.metrics}
    if a.repeat > 0:
        times = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            make_launch(a.model, a.mu, a.rtol, a.atol, a.method, a.sample_dt, not a.no_refine).simulate()
            times.append(time.perf_counter() - t0)
        out["median_s_per_launch"] = statistics.median(times)
        out["repeat"] = a.repeat
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
