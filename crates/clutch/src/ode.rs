//! Adaptive Dormand–Prince 5(4) integrator ("DOPRI5") with dense output and event location.
//!
//! * **Method**: the explicit 7-stage, FSAL Runge–Kutta pair of Dormand & Prince (1980),
//!   "A family of embedded Runge–Kutta formulae", J. Comp. Appl. Math. 6; tableau, error
//!   weights and continuous extension as in Hairer, Nørsett & Wanner, *Solving Ordinary
//!   Differential Equations I*, 2nd ed., §II.5 (Table 5.2) and §II.6 (dense output), and their
//!   code `dopri5.f`. The step is advanced with the 5th-order solution (local extrapolation);
//!   the embedded 4th-order solution only gives the error estimate. The last stage is f at the
//!   new point and is reused as the first stage of the next step (FSAL): 6 rhs calls per try.
//! * **Error norm**: `err = sqrt(mean_i (e_i / (atol_i + rtol·max(|y_i|, |y_new_i|)))²)`, the mean
//!   over the error-controlled components; a step is accepted when `err <= 1`. `atol_i` is
//!   [`Options::atol`] for every component unless [`Dopri5::with_atol`] gives one per component;
//!   an infinite `atol_i` leaves component i out of error control (a quadrature whose accuracy
//!   follows from the steps the others need, as `errconQ = false` in SUNDIALS CVODES).
//! * **Controller**: Hairer's PI controller, `h_new = h · clamp(0.9 · err^-(0.2-0.75β) ·
//!   err_prev^β, 0.2, 10)` with β = 0.04 (evaluated as one `exp` of logarithms, `err_prev` kept
//!   as its `ln`), and no growth right after a rejection (as `dopri5.f`). A rejected
//!   try shrinks by `max(0.2, 0.9·err^-(0.2-0.75β))`; a non-finite state or error counts as a
//!   rejection with factor 0.2, so a NaN ends in [`OdeError::StepSizeTooSmall`], never in a loop.
//!   The automatic initial step is Hairer's `hinit` (one extra rhs call).
//! * **Events**: [`Dopri5::locate_root`] samples g on the dense output of the last step at
//!   [`ROOT_SCAN`] sub-intervals, takes the first sign change and refines it with the Illinois
//!   (modified regula falsi) method, safeguarded so the bracket always shrinks; the bracket end
//!   past the root is returned, so the event has surely happened at the reported time.
//!
//! Integration runs forward in time only. All state is fixed-size (`SVector`), nothing is
//! allocated per step.

use nalgebra::SVector;

/// A right-hand side dy/dt = f(t, y).
pub trait System<const N: usize> {
    /// Write f(t, y) into `dy` (t in s; every component of `dy` must be written).
    fn rhs(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>);
}

/// Integration options.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Relative tolerance (dimensionless). Default 1e-8: ~8 significant digits, far below model
    /// uncertainty yet cheap for a 5th-order method.
    pub rtol: f64,
    /// Absolute tolerance, in the units of the state components. Default 1e-10: only matters
    /// where a component passes through zero, keeps the relative test meaningful there.
    pub atol: f64,
    /// Initial step size in s; `0` (default) selects it automatically with Hairer's algorithm.
    pub h_init: f64,
    /// Smallest allowed step in s. Default 1e-14: a few ulps at t ≈ 100 s; below that the
    /// problem is singular (or NaN-producing) and the step fails with an error.
    pub h_min: f64,
    /// Largest allowed step in s. Default `INFINITY`: no limit beyond accuracy; set it so short
    /// excitations (pulses, switching) cannot be stepped over.
    pub h_max: f64,
    /// Maximum number of step tries (accepted + rejected) over the solver's life. Default 1e6:
    /// a guard against runaway integrations, not a normal limit.
    pub max_steps: u64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            h_init: 0.0,
            h_min: 1e-14,
            h_max: f64::INFINITY,
            max_steps: 1_000_000,
        }
    }
}

/// Work counters. With this FSAL bookkeeping, exactly:
/// `rhs_evals = 6·(steps + rejected) + 1 (initial stage) + [1 if h_init == 0]
/// + one per [`Dopri5::reset`] + one per [`Dopri5::truncate_at`] not followed by a reset`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Accepted steps (including [`Dopri5::fixed_step`] steps).
    pub steps: u64,
    /// Rejected step tries (error too large or non-finite).
    pub rejected: u64,
    /// Calls of [`System::rhs`].
    pub rhs_evals: u64,
    /// Events, i.e. calls of [`Dopri5::truncate_at`].
    pub events: u64,
}

/// Integration failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The controller wanted a step below `h_min` (or below the time resolution at t).
    #[error("step size {h:e} s fell below the minimum at t = {t} s")]
    StepSizeTooSmall {
        /// Time of the failure, s.
        t: f64,
        /// Offending step size, s.
        h: f64,
    },
    /// `max_steps` tries were used up.
    #[error("more than {max_steps} steps before t = {t} s")]
    TooManySteps {
        /// Time reached, s.
        t: f64,
        /// The configured limit.
        max_steps: u64,
    },
    /// The current state or its derivative is not finite, so no step size can help.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time of the non-finite state, s.
        t: f64,
    },
}

/// The dense output of the last step at one time ([`Dopri5::dense_at`]), with the powers of θ
/// that every component shares computed once.
pub struct DenseAt<'a, const N: usize> {
    s: &'a Dopri5<N>,
    /// Whether the dense output is the constant state (before the first step, after a reset).
    constant: bool,
    th: f64,
    /// 1 − θ, 1 − 2θ and θ (1 − θ).
    th1: f64,
    d: f64,
    th_th1: f64,
}

impl<const N: usize> DenseAt<'_, N> {
    /// Component i of the state: r1 + (r2 + (r3 + (r4 + r5 θ1) θ) θ1) θ, θ1 = 1 − θ.
    pub fn value(&self, i: usize) -> f64 {
        let [r1, r2, r3, r4, r5] = &self.s.dense;
        if self.constant {
            return r1[i];
        }
        let (th, th1) = (self.th, self.th1);
        r1[i] + (r2[i] + (r3[i] + (r4[i] + r5[i] * th1) * th) * th1) * th
    }

    /// Component i of the state's derivative: (r2 + q d + (r4 + r5 d) θ θ1) / h with
    /// q = r3 + (r4 + r5 θ1) θ, d = 1 − 2θ. It equals f exactly at both ends of the step (the
    /// interpolant is C¹ across steps).
    pub fn derivative(&self, i: usize) -> f64 {
        if self.constant {
            return self.s.k[0][i];
        }
        let [_, r2, r3, r4, r5] = &self.s.dense;
        let q = r3[i] + (r4[i] + r5[i] * self.th1) * self.th;
        (r2[i] + q * self.d + (r4[i] + r5[i] * self.d) * self.th_th1) / self.s.h_dense
    }
}

/// Number of sub-intervals of a step sampled by [`Dopri5::locate_root`].
pub const ROOT_SCAN: usize = 8;

#[rustfmt::skip]
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
#[rustfmt::skip]
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    // last row = 5th-order weights b (stage 7 is evaluated at y_new: FSAL)
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// b − b̂: 5th minus embedded 4th-order weights.
#[rustfmt::skip]
const E: [f64; 7] = [
    71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0,
];
/// Dense-output weights (Hairer's `d1..d7` in `dopri5.f`).
#[rustfmt::skip]
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0, -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0,
];
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
/// No growth right after a rejection: the step that follows an accepted retry is at most that
/// retry's (`dopri5.f`: `IF (REJECT) HNEW = MIN(ABS(HNEW), ABS(H))`). Near a kink a retry that
/// lands just short of it has a tiny error, and a larger growth steps straight back across it.
const FAC_MAX_AFTER_REJECT: f64 = 1.0;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - 0.75 * BETA;
/// ln 1e-4: the PI controller's memory of an error never goes below 1e-4 (`dopri5.f`'s `facold`).
const LN_ERR_MIN: f64 = -9.210340371976182;

/// Dormand–Prince 5(4) integrator state.
#[derive(Clone, Debug)]
pub struct Dopri5<const N: usize> {
    t: f64,
    y: SVector<f64, N>,
    h: f64,
    /// Stage buffers; `k[0]` = f(t, y) (FSAL) when `fsal_valid`.
    k: [SVector<f64, N>; 7],
    fsal_valid: bool,
    t_prev: f64,
    /// Length of the step the dense output belongs to (0 = no step: constant output).
    h_dense: f64,
    /// Dense-output coefficients `rcont1..5` of `dopri5.f`.
    dense: [SVector<f64, N>; 5],
    /// ln of the last accepted step's error (at least 1e-4): the PI controller's memory, kept as
    /// a logarithm so a step costs one `ln` and one `exp`, not two `powf`.
    ln_err_prev: f64,
    counters: Counters,
    opts: Options,
    /// Absolute tolerance per component (infinite: not error-controlled).
    atol: SVector<f64, N>,
    /// Number of error-controlled components.
    controlled: usize,
}

impl<const N: usize> Dopri5<N> {
    /// Start at (t0, y0): evaluates f(t0, y0) and, if `opts.h_init == 0`, the initial step;
    /// every component has the absolute tolerance `opts.atol`.
    pub fn new(sys: &impl System<N>, t0: f64, y0: SVector<f64, N>, opts: Options) -> Self {
        Self::with_atol(sys, t0, y0, opts, SVector::repeat(opts.atol))
    }

    /// [`Dopri5::new`] with an absolute tolerance per component, in the components' units (the
    /// automatic initial step is chosen with them too). An infinite one takes the component out
    /// of error control; at least one must stay finite.
    pub fn with_atol(
        sys: &impl System<N>,
        t0: f64,
        y0: SVector<f64, N>,
        opts: Options,
        atol: SVector<f64, N>,
    ) -> Self {
        assert!(atol.iter().all(|&a| a > 0.0), "absolute tolerances must be positive");
        let controlled = atol.iter().filter(|a| a.is_finite()).count();
        assert!(controlled > 0, "at least one component must be error-controlled");
        let z = SVector::zeros();
        let mut s = Self {
            t: t0,
            y: y0,
            h: 0.0,
            k: [z; 7],
            fsal_valid: false,
            t_prev: t0,
            h_dense: 0.0,
            dense: [y0, z, z, z, z],
            ln_err_prev: LN_ERR_MIN,
            counters: Counters::default(),
            opts,
            atol,
            controlled,
        };
        s.eval_k1(sys);
        s.h = if opts.h_init > 0.0 { opts.h_init.min(opts.h_max) } else { s.initial_step(sys) };
        s
    }

    /// Take ONE accepted step (retrying rejected ones internally), never stepping past t_stop
    /// (the last step is shortened to land exactly on t_stop). Returns the new time.
    /// If `t_stop <= t` nothing happens and `t` is returned.
    pub fn step(&mut self, sys: &impl System<N>, t_stop: f64) -> Result<f64, OdeError> {
        if t_stop.is_nan() || t_stop <= self.t {
            return Ok(self.t);
        }
        self.ensure_fsal(sys)?;
        let (h_guess, mut rejected_here) = (self.h, false);
        loop {
            let (t, h_prop) = (self.t, self.h);
            if self.counters.steps + self.counters.rejected >= self.opts.max_steps {
                return Err(OdeError::TooManySteps { t, max_steps: self.opts.max_steps });
            }
            if h_prop < self.opts.h_min || t + h_prop == t {
                return Err(OdeError::StepSizeTooSmall { t, h: h_prop });
            }
            let rem = t_stop - t;
            let clipped = 1.01 * h_prop >= rem && rem <= self.opts.h_max;
            let h = if clipped { rem } else { h_prop };
            let (y_new, err) = self.attempt(sys, h);
            let finite = err.is_finite() && all_finite(&y_new) && all_finite(&self.k[6]);
            if finite && err <= 1.0 {
                let fac_max = if rejected_here { FAC_MAX_AFTER_REJECT } else { FAC_MAX };
                // err^-EXPO1 · err_prev^BETA = exp(BETA ln err_prev − EXPO1 ln err)
                let ln_err = err.ln();
                let fac = (SAFETY * (BETA * self.ln_err_prev - EXPO1 * ln_err).exp()).clamp(FAC_MIN, fac_max);
                self.ln_err_prev = ln_err.max(LN_ERR_MIN);
                let mut h_next = (h * fac).min(self.opts.h_max);
                if clipped && !rejected_here {
                    h_next = h_next.max(h_guess); // a shortened last step says nothing bad about h
                }
                self.accept(y_new, h, if clipped { t_stop } else { t + h });
                self.h = h_next;
                return Ok(self.t);
            }
            self.counters.rejected += 1;
            rejected_here = true;
            self.h = h * if finite { (SAFETY * err.powf(-EXPO1)).max(FAC_MIN) } else { FAC_MIN };
        }
    }

    /// Take one step of exactly `h` without error control (for convergence studies and
    /// fixed-rate co-simulation). Counts as an accepted step; the step-size guess is unchanged.
    pub fn fixed_step(&mut self, sys: &impl System<N>, h: f64) -> Result<f64, OdeError> {
        self.ensure_fsal(sys)?;
        let (y_new, _) = self.attempt(sys, h);
        if !(all_finite(&y_new) && all_finite(&self.k[6])) {
            return Err(OdeError::NonFinite { t: self.t + h });
        }
        self.accept(y_new, h, self.t + h);
        Ok(self.t)
    }

    /// Current time, s.
    pub fn t(&self) -> f64 {
        self.t
    }
    /// Current state.
    pub fn y(&self) -> &SVector<f64, N> {
        &self.y
    }
    /// Time at the start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }
    /// Work counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }
    /// Current step size guess, s.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Dense output (the standard 4th-order continuous extension of DOPRI5, Hairer–Nørsett–Wanner)
    /// on [t_prev, t]; it extrapolates outside. Before the first step or right after a reset it
    /// returns the current state.
    pub fn interpolate(&self, t: f64) -> SVector<f64, N> {
        let at = self.dense_at(t);
        SVector::from_fn(|i, _| at.value(i))
    }

    /// The dense output at t, to read a few components and derivatives there (probes): the
    /// values of [`Dopri5::interpolate`] and [`Dopri5::interpolate_derivative`], bit for bit.
    pub fn dense_at(&self, t: f64) -> DenseAt<'_, N> {
        let th = (t - self.t_prev) / self.h_dense;
        let th1 = 1.0 - th;
        DenseAt { s: self, constant: self.h_dense == 0.0, th, th1, d: 1.0 - 2.0 * th, th_th1: th * th1 }
    }

    /// Derivative of the dense output at t in [t_prev, t] (needed for jerk = d(accel)/dt etc.).
    /// It equals f exactly at both ends of the step (the interpolant is C¹ across steps).
    pub fn interpolate_derivative(&self, t: f64) -> SVector<f64, N> {
        let at = self.dense_at(t);
        SVector::from_fn(|i, _| at.derivative(i))
    }

    /// Locate the FIRST root of g(t, y(t)) on the last step [t_prev, t] using the dense output:
    /// `g_prev` = g at t_prev, `g_now` = g at t. g is sampled at [`ROOT_SCAN`] sub-intervals
    /// (so of several roots in a step whose ends straddle one, the first is found; a pair with
    /// ends of the same sign is the caller's to look for); the first sign change (or exact zero)
    /// is refined with the safeguarded Illinois method to a bracket of width <= `tol_t`, whose
    /// end past the root is returned. A zero at t_prev (a previous event) is not reported again:
    /// the left sign is then taken 0.1 % of the step (at least `tol_t`) after t_prev.
    /// Returns None if no sign change is found.
    pub fn locate_root(
        &self,
        g: impl Fn(f64, &SVector<f64, N>) -> f64,
        g_prev: f64,
        g_now: f64,
        tol_t: f64,
    ) -> Option<f64> {
        let (t0, t1) = (self.t_prev, self.t);
        if t1 <= t0 {
            return None;
        }
        let tol = tol_t.max(4.0 * f64::EPSILON * t0.abs().max(t1.abs()));
        let (mut a, mut ga) = (t0, g_prev);
        if ga == 0.0 || ga.is_nan() {
            // a zero at t_prev is the previous event: take the sign just after it
            a = t0 + tol.max(1e-3 * (t1 - t0)).min(0.5 * (t1 - t0));
            ga = g(a, &self.interpolate(a));
        }
        for i in 1..=ROOT_SCAN {
            let b = if i == ROOT_SCAN { t1 } else { t0 + (t1 - t0) * i as f64 / ROOT_SCAN as f64 };
            let gb = if i == ROOT_SCAN { g_now } else { g(b, &self.interpolate(b)) };
            if gb.is_nan() {
                continue;
            }
            if ga != 0.0 && !ga.is_nan() {
                if gb == 0.0 {
                    return Some(b);
                }
                if ga.signum() != gb.signum() {
                    return Some(self.illinois(&g, (a, ga), (b, gb), tol));
                }
            }
            (a, ga) = (b, gb);
        }
        None
    }

    /// A root of g(t, y(t)) bracketed in [a, b] inside the last step (`ga` g at a, or a positive
    /// stand-in for a guard sitting at its root there; `gb` g at b, of the other sign or 0), refined as by [`Dopri5::locate_root`] to a bracket of width
    /// <= `tol_t`, whose end past the root is returned (a bracket found by sampling g elsewhere,
    /// e.g. at a caller's probes).
    pub fn refine_root(
        &self,
        g: impl Fn(f64, &SVector<f64, N>) -> f64,
        (a, ga): (f64, f64),
        (b, gb): (f64, f64),
        tol_t: f64,
    ) -> f64 {
        if gb == 0.0 {
            return b;
        }
        let tol = tol_t.max(4.0 * f64::EPSILON * a.abs().max(b.abs()));
        self.illinois(&g, (a, ga), (b, gb), tol)
    }

    /// Illinois iteration on a bracket [a, b] with g(a)·g(b) < 0; returns b once b − a <= tol.
    fn illinois(
        &self,
        g: &impl Fn(f64, &SVector<f64, N>) -> f64,
        (mut a, mut ga): (f64, f64),
        (mut b, mut gb): (f64, f64),
        tol: f64,
    ) -> f64 {
        let mut side = 0;
        for _ in 0..200 {
            if b - a <= tol {
                break;
            }
            let m = 0.25 * tol; // keep c inside by m: the bracket shrinks every iteration
            let c = a - ga * (b - a) / (gb - ga);
            let c = if c.is_nan() { 0.5 * (a + b) } else { c.clamp(a + m, b - m) };
            let gc = g(c, &self.interpolate(c));
            if gc == 0.0 {
                return c;
            }
            if gc.signum() == gb.signum() {
                (b, gb) = (c, gc);
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            } else {
                (a, ga) = (c, gc);
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            }
        }
        b
    }

    /// Cut the current step back to t_event in [t_prev, t]: state becomes the interpolated state
    /// there. Counts an event. f at the new point is evaluated lazily by the next step (or by a
    /// [`reset`](Self::reset)); the dense output stays valid on [t_prev, t_event].
    pub fn truncate_at(&mut self, t_event: f64) {
        let te = t_event.clamp(self.t_prev, self.t);
        self.y = self.interpolate(te);
        self.t = te;
        self.fsal_valid = false;
        self.counters.events += 1;
    }

    /// Replace the state (after a discrete mode switch / jump) and restart the FSAL stage: one rhs
    /// evaluation, keeps the current step size guess. Afterwards t_prev = t and the dense output is
    /// the constant y until the next step.
    pub fn reset(&mut self, sys: &impl System<N>, t: f64, y: SVector<f64, N>) {
        (self.t, self.y, self.t_prev, self.h_dense) = (t, y, t, 0.0);
        self.dense[0] = y;
        self.eval_k1(sys);
    }

    fn eval_k1(&mut self, sys: &impl System<N>) {
        sys.rhs(self.t, &self.y, &mut self.k[0]);
        self.counters.rhs_evals += 1;
        self.fsal_valid = true;
    }

    fn ensure_fsal(&mut self, sys: &impl System<N>) -> Result<(), OdeError> {
        if !self.fsal_valid {
            self.eval_k1(sys);
        }
        if all_finite(&self.y) && all_finite(&self.k[0]) {
            Ok(())
        } else {
            Err(OdeError::NonFinite { t: self.t })
        }
    }

    /// Mixed RMS norm of `v` with scale atol_i + rtol·max(|y_i|, |z_i|), over the controlled
    /// components (an infinite atol_i makes a finite term 0; a NaN stays NaN).
    fn norm(&self, v: &SVector<f64, N>, y: &SVector<f64, N>, z: &SVector<f64, N>) -> f64 {
        let rtol = self.opts.rtol;
        let sum: f64 =
            (0..N).map(|i| (v[i] / (self.atol[i] + rtol * y[i].abs().max(z[i].abs()))).powi(2)).sum();
        (sum / self.controlled.max(1) as f64).sqrt()
    }

    /// Hairer's `hinit` for order 5 (one rhs evaluation).
    fn initial_step(&mut self, sys: &impl System<N>) -> f64 {
        let (y0, f0, h_max) = (self.y, self.k[0], self.opts.h_max);
        let (d0, d1) = (self.norm(&y0, &y0, &y0), self.norm(&f0, &y0, &y0));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 }.min(h_max);
        let mut f1 = SVector::zeros();
        sys.rhs(self.t + h0, &(y0 + f0 * h0), &mut f1);
        self.counters.rhs_evals += 1;
        let der12 = d1.max(self.norm(&(f1 - f0), &y0, &y0) / h0);
        let h1 = if der12 <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / der12).powf(0.2) };
        let h = (100.0 * h0).min(h1).min(h_max);
        if h.is_finite() && h > 0.0 { h } else { 1e-6_f64.min(h_max) }
    }

    /// One try of size h: fills k[1..7], returns (5th-order y_new, error norm).
    fn attempt(&mut self, sys: &impl System<N>, h: f64) -> (SVector<f64, N>, f64) {
        // Stage s at y + h Σ_j a_sj k_j, the zero a_61 left out (as `dopri5.f`).
        let (t, y) = (self.t, self.y);
        let a = |s: usize, j: usize| A[s][j] * h;
        let yi = combine(&y, [&self.k[0]], [a(1, 0)]);
        sys.rhs(t + C[1] * h, &yi, &mut self.k[1]);
        let yi = combine(&y, [&self.k[0], &self.k[1]], [a(2, 0), a(2, 1)]);
        sys.rhs(t + C[2] * h, &yi, &mut self.k[2]);
        let k = &self.k;
        let yi = combine(&y, [&k[0], &k[1], &k[2]], [a(3, 0), a(3, 1), a(3, 2)]);
        sys.rhs(t + C[3] * h, &yi, &mut self.k[3]);
        let k = &self.k;
        let yi = combine(&y, [&k[0], &k[1], &k[2], &k[3]], [a(4, 0), a(4, 1), a(4, 2), a(4, 3)]);
        sys.rhs(t + C[4] * h, &yi, &mut self.k[4]);
        let k = &self.k;
        let yi =
            combine(&y, [&k[0], &k[1], &k[2], &k[3], &k[4]], [a(5, 0), a(5, 1), a(5, 2), a(5, 3), a(5, 4)]);
        sys.rhs(t + C[5] * h, &yi, &mut self.k[5]);
        let k = &self.k;
        let y_new =
            combine(&y, [&k[0], &k[2], &k[3], &k[4], &k[5]], [a(6, 0), a(6, 2), a(6, 3), a(6, 4), a(6, 5)]);
        sys.rhs(t + C[6] * h, &y_new, &mut self.k[6]);
        self.counters.rhs_evals += 6;
        let k = &self.k;
        let e = combine(
            &SVector::zeros(),
            [&k[0], &k[2], &k[3], &k[4], &k[5], &k[6]],
            [E[0] * h, E[2] * h, E[3] * h, E[4] * h, E[5] * h, E[6] * h],
        );
        (y_new, self.norm(&e, &self.y, &y_new))
    }

    /// Accept the try in `k`: build the dense output, advance, move k7 to k1 (FSAL).
    fn accept(&mut self, y_new: SVector<f64, N>, h: f64, t_new: f64) {
        let k = &self.k;
        let ydiff = y_new - self.y;
        let bspl = k[0] * h - ydiff;
        let r5 = combine(
            &SVector::zeros(),
            [&k[0], &k[2], &k[3], &k[4], &k[5], &k[6]],
            [D[0] * h, D[2] * h, D[3] * h, D[4] * h, D[5] * h, D[6] * h],
        );
        self.dense = [self.y, ydiff, bspl, ydiff - k[6] * h - bspl, r5];
        (self.t_prev, self.h_dense, self.t, self.y) = (self.t, h, t_new, y_new);
        self.k[0] = self.k[6];
        self.counters.steps += 1;
    }
}

/// `start + Σ_j ks[j] · c[j]`, adding the terms in order in each component: the roundings of
/// `y += x * c` term after term, in one pass over the components (no temporaries; the compiler
/// vectorises across components). The tableau's zero weights (a_61, e_2, d_2) are left out by
/// the callers: adding `k · 0` changes no finite sum.
fn combine<const N: usize, const M: usize>(
    start: &SVector<f64, N>,
    ks: [&SVector<f64, N>; M],
    c: [f64; M],
) -> SVector<f64, N> {
    let mut out = [0.0; N];
    for (i, o) in out.iter_mut().enumerate() {
        let mut v = start[i];
        for j in 0..M {
            v += ks[j][i] * c[j];
        }
        *o = v;
    }
    SVector::from(out)
}

fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    type V1 = SVector<f64, 1>;
    type V2 = SVector<f64, 2>;

    /// Closure-backed test system.
    struct F<G>(G);
    impl<const N: usize, G: Fn(f64, &SVector<f64, N>) -> SVector<f64, N>> System<N> for F<G> {
        fn rhs(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
            *dy = (self.0)(t, y);
        }
    }
    fn osc() -> F<impl Fn(f64, &V2) -> V2> {
        F(|_, y: &V2| V2::new(y[1], -y[0]))
    }
    fn cos_growth() -> F<impl Fn(f64, &V1) -> V1> {
        F(|t: f64, y: &V1| y * t.cos()) // y = exp(sin t)
    }
    fn tol(rtol: f64) -> Options {
        Options { rtol, atol: rtol, ..Options::default() }
    }
    fn run<const N: usize>(s: &mut Dopri5<N>, sys: &impl System<N>, t_end: f64) -> Result<(), OdeError> {
        while s.t() < t_end {
            s.step(sys, t_end)?;
        }
        Ok(())
    }
    /// The stage, error and dense-output sums leave out the tableau's zero weights.
    #[test]
    fn weights_left_out_are_zero() {
        assert_eq!((A[6][1], E[1], D[1]), (0.0, 0.0, 0.0));
    }

    /// A component with an infinite absolute tolerance is out of error control: y = exp(sin t)
    /// with the quadrature q = ∫ y² dt beside it takes exactly the steps of y alone, with a given
    /// first step and with the automatic one (chosen with the per-component tolerances), and q is
    /// still accurate.
    #[test]
    fn quadrature_out_of_error_control_takes_the_steps_of_the_rest() {
        for h_init in [1e-3, 0.0] {
            let opts = Options { h_init, ..tol(1e-8) };
            let alone = cos_growth();
            let mut a = Dopri5::new(&alone, 0.0, V1::new(1.0), opts);
            run(&mut a, &alone, 10.0).unwrap();
            let with_q = F(|t: f64, y: &V2| V2::new(y[0] * t.cos(), y[0] * y[0]));
            let atol = V2::new(1e-8, f64::INFINITY);
            let mut b = Dopri5::with_atol(&with_q, 0.0, V2::new(1.0, 0.0), opts, atol);
            run(&mut b, &with_q, 10.0).unwrap();
            let (ca, cb) = (a.counters(), b.counters());
            assert_eq!((ca.steps, ca.rejected), (cb.steps, cb.rejected), "h_init {h_init}");
            assert_eq!(a.y()[0], b.y()[0]);
            check_quadrature(b.y()[1]);
        }
    }

    fn check_quadrature(found: f64) {
        // q(10) = ∫0^10 exp(2 sin t) dt, by composite Simpson on 20000 panels (error ~1e-14).
        let n = 20_000;
        let f = |t: f64| (2.0 * t.sin()).exp();
        let h = 10.0 / n as f64;
        let q: f64 = (0..=n)
            .map(|i| {
                f(i as f64 * h)
                    * if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    }
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert_relative_eq!(found, q, max_relative = 1e-6);
    }

    /// Max error at mid-step (value, derivative) and final error of n fixed steps over [0, 2].
    fn fixed_run(n: usize) -> (f64, f64, f64) {
        let (sys, h) = (cos_growth(), 2.0 / n as f64);
        let mut s = Dopri5::new(&sys, 0.0, V1::new(1.0), Options::default());
        let (mut e_mid, mut e_der) = (0.0_f64, 0.0_f64);
        for _ in 0..n {
            s.fixed_step(&sys, h).unwrap();
            let tm = s.t_prev() + 0.5 * h;
            e_mid = e_mid.max((s.interpolate(tm)[0] - tm.sin().exp()).abs());
            e_der = e_der.max((s.interpolate_derivative(tm)[0] - tm.cos() * tm.sin().exp()).abs());
        }
        (e_mid, e_der, (s.y()[0] - 2f64.sin().exp()).abs())
    }

    #[test]
    fn closed_form_decay_and_oscillator() {
        let decay = F(|_, y: &V1| -y);
        let mut s = Dopri5::new(&decay, 0.0, V1::new(1.0), Options { atol: 1e-14, ..tol(1e-10) });
        run(&mut s, &decay, 10.0).unwrap();
        assert_eq!(s.t(), 10.0, "last step must land exactly on t_stop");
        assert_relative_eq!(s.y()[0], (-10f64).exp(), max_relative = 1e-8);
        let mut s = Dopri5::new(&osc(), 0.0, V2::new(1.0, 0.0), tol(1e-10));
        run(&mut s, &osc(), 20.0).unwrap();
        let err = (s.y() - V2::new(20f64.cos(), -20f64.sin())).norm();
        println!("oscillator t=20, rtol=1e-10: error {err:.2e}, {:?}", s.counters());
        assert!(err < 1e-8, "{err}");
    }

    #[test]
    fn fixed_step_convergence_order_is_five() {
        let errs: Vec<f64> = [10, 20, 40, 80].map(|n| fixed_run(n).2).to_vec();
        for w in errs.windows(2) {
            let p = (w[0] / w[1]).log2();
            println!("y' = y cos t, fixed step: {:.3e} -> {:.3e}, observed order {p:.3}", w[0], w[1]);
            assert!((4.7..5.3).contains(&p), "order {p}");
        }
    }

    #[test]
    fn dense_output_order_and_hermite_ends() {
        let r: Vec<_> = [10, 20, 40, 80].map(fixed_run).to_vec();
        for w in r.windows(2) {
            let (p, pd) = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
            println!(
                "dense mid-step: err {:.2e} -> {:.2e}, order {p:.2}; derivative order {pd:.2}",
                w[0].0, w[1].0
            );
            assert!(p >= 4.5, "dense order {p}");
            assert!(pd >= 3.7, "derivative order {pd}");
        }
        // ends: value and slope match the step's end points exactly (C¹ dense output)
        let sys = cos_growth();
        let mut s = Dopri5::new(&sys, 0.3, V1::new(0.3f64.sin().exp()), Options::default());
        let y0 = *s.y();
        s.fixed_step(&sys, 0.5).unwrap();
        let (mut f0, mut f1) = (V1::zeros(), V1::zeros());
        sys.rhs(0.3, &y0, &mut f0);
        sys.rhs(0.8, s.y(), &mut f1);
        assert_relative_eq!(s.interpolate(0.3), y0, epsilon = 1e-15);
        assert_relative_eq!(s.interpolate(0.8), *s.y(), epsilon = 1e-15);
        assert_relative_eq!(s.interpolate_derivative(0.3), f0, epsilon = 1e-13);
        assert_relative_eq!(s.interpolate_derivative(0.8), f1, epsilon = 1e-13);
    }

    #[test]
    fn bouncing_ball_events_and_counters() {
        let (g, e) = (9.81, 0.8);
        let ball = F(move |_, y: &V2| V2::new(y[1], -g));
        let mut s = Dopri5::new(&ball, 0.0, V2::new(1.0, 10.0), Options::default());
        // analytic impacts: first from x0 = 1, v0 = 10, then flights of 2·e·|v|/g
        let t1 = (10.0 + (100.0 + 2.0 * g).sqrt()) / g;
        let mut exact = vec![t1];
        let mut v = e * (10.0 - g * t1).abs();
        for _ in 0..3 {
            exact.push(exact.last().unwrap() + 2.0 * v / g);
            v *= e;
        }
        let (mut g_prev, mut hits) = (1.0, Vec::new());
        while hits.len() < exact.len() {
            s.step(&ball, 100.0).unwrap();
            let g_now = s.y()[0];
            if let Some(te) = s.locate_root(|_, y| y[0], g_prev, g_now, 1e-13) {
                s.truncate_at(te);
                let v_impact = s.y()[1];
                s.reset(&ball, te, V2::new(0.0, -e * v_impact));
                hits.push(te);
                g_prev = 0.0;
            } else {
                assert!(s.t() < 100.0, "impact missed");
                g_prev = g_now;
            }
        }
        let worst = hits.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("ball impacts {hits:?}: worst |dt| = {worst:.2e}");
        assert!(worst < 1e-10, "{worst}");
        let c = s.counters();
        assert_eq!(c.events, 4);
        assert_eq!(c.rhs_evals, 6 * (c.steps + c.rejected) + 2 + c.events);
    }

    #[test]
    fn roots_on_oscillator_interpolant() {
        let sys = osc();
        let opts = Options { h_max: 0.5, ..tol(1e-10) };
        let mut s = Dopri5::new(&sys, 0.0, V2::new(1.0, 0.0), opts);
        let (mut g_prev, mut roots) = (1.0, Vec::new());
        while s.t() < 12.0 {
            s.step(&sys, 12.0).unwrap();
            assert!(s.t() - s.t_prev() <= 0.5);
            roots.extend(s.locate_root(|_, y| y[0], g_prev, s.y()[0], 1e-13));
            g_prev = s.y()[0];
        }
        assert_eq!(roots.len(), 4);
        let worst =
            (0..4).map(|k| (roots[k] - (k as f64 + 0.5) * std::f64::consts::PI).abs()).fold(0.0, f64::max);
        println!("oscillator roots, rtol 1e-10: worst |dt| = {worst:.2e}");
        assert!(worst < 1e-9, "{worst}");
        // two roots inside one big step, same sign at both ends: the scan finds the first one
        let mut s = Dopri5::new(&sys, -0.5, V2::new(0.5f64.cos(), 0.5f64.sin()), opts);
        s.fixed_step(&sys, 1.0).unwrap();
        let g = |_: f64, y: &V2| y[0] - 0.95;
        let (gp, gn) = (0.5f64.cos() - 0.95, s.y()[0] - 0.95);
        assert!(gp < 0.0 && gn < 0.0);
        let r = s.locate_root(g, gp, gn, 1e-12).unwrap();
        assert!((r + 0.95f64.acos()).abs() < 1e-3, "{r}");
        assert_eq!(s.locate_root(|_, y| y[0] + 2.0, 1.0, 1.0, 1e-12), None);
    }

    #[test]
    fn counters_identity_with_rejections_and_truncation() {
        let sys = F(|_, y: &V1| y * -50.0);
        let mut s = Dopri5::new(&sys, 0.0, V1::new(1.0), Options { h_init: 1.0, ..Options::default() });
        run(&mut s, &sys, 1.0).unwrap();
        let c = s.counters();
        assert!(c.rejected > 0, "a 1 s first step on a 50/s decay must be rejected");
        assert_eq!(c.rhs_evals, 6 * (c.steps + c.rejected) + 1);
        let te = 0.5 * (s.t_prev() + s.t());
        s.truncate_at(te);
        assert_eq!(s.t(), te);
        assert!((s.y()[0] - (-50.0 * te).exp()).abs() < 1e-10);
        run(&mut s, &sys, 2.0).unwrap();
        let c = s.counters();
        assert_eq!((c.events, s.t()), (1, 2.0));
        assert_eq!(c.rhs_evals, 6 * (c.steps + c.rejected) + 2); // + lazy FSAL restart
    }

    #[test]
    fn nan_rhs_returns_error_not_hang() {
        // f is NaN for t > 1: the step shrinks towards t = 1 and must then give up
        let sys = F(|t: f64, _: &V1| V1::new((1.0 - t).sqrt()));
        for h_min in [1e-14, 0.0] {
            let mut s = Dopri5::new(&sys, 0.0, V1::new(0.0), Options { h_min, ..Options::default() });
            match run(&mut s, &sys, 2.0) {
                Err(OdeError::StepSizeTooSmall { t, h }) => {
                    println!("NaN rhs, h_min {h_min:e}: stopped at t = {t}, h = {h:e}, {:?}", s.counters());
                    assert!((0.99..=1.0).contains(&t), "{t}");
                }
                other => panic!("expected StepSizeTooSmall, got {other:?}"),
            }
            assert!(s.counters().rhs_evals < 100_000);
            assert!(all_finite(s.y()));
        }
        let nan = F(|_, _: &V1| V1::new(f64::NAN));
        let mut s = Dopri5::new(&nan, 0.0, V1::new(1.0), Options::default());
        assert_eq!(s.step(&nan, 1.0), Err(OdeError::NonFinite { t: 0.0 }));
        let decay = F(|_, y: &V1| -y);
        let mut s = Dopri5::new(&decay, 0.0, V1::new(1.0), Options::default());
        s.reset(&decay, 0.5, V1::new(f64::NAN));
        assert_eq!(s.step(&decay, 1.0), Err(OdeError::NonFinite { t: 0.5 }));
    }

    #[test]
    fn too_many_steps() {
        let mut s = Dopri5::new(&osc(), 0.0, V2::new(1.0, 0.0), Options { max_steps: 10, ..tol(1e-10) });
        assert!(matches!(run(&mut s, &osc(), 100.0), Err(OdeError::TooManySteps { max_steps: 10, .. })));
        assert_eq!(s.counters().steps + s.counters().rejected, 10);
    }

    #[test]
    fn global_error_shrinks_with_rtol() {
        let errs = [1e-5, 1e-7, 1e-9, 1e-11].map(|rtol| {
            let mut s = Dopri5::new(&osc(), 0.0, V2::new(1.0, 0.0), tol(rtol));
            run(&mut s, &osc(), 10.0).unwrap();
            (s.y() - V2::new(10f64.cos(), -10f64.sin())).norm()
        });
        println!("oscillator t=10, rtol 1e-5..1e-11: errors {:?}", errs.map(|e| format!("{e:.2e}")));
        for w in errs.windows(2) {
            assert!(w[1] < w[0] / 10.0, "{errs:?}");
        }
    }
}
