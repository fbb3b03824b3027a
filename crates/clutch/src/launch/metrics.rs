//! The metrics of a launch (docs/model.md §5), their table, the running maxima and minima the probes
//! update, and how a launch ended.

use serde::{Deserialize, Serialize};

use crate::controller::{Manoeuvre, Phase, RPM};
use crate::driveline::Driveline;

/// How a launch ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Locked up within the horizon, settling window done.
    Locked,
    /// No lock-up before the horizon.
    NoLockUp,
    /// Engine speed fell below the stall speed.
    Stalled,
    /// The simulation failed (integration error, chatter guard); see the reason.
    Failed,
}

impl Status {
    /// Every status, in output order (status counts, charts, tables iterate this).
    pub const ALL: [Status; 4] = [Status::Locked, Status::NoLockUp, Status::Stalled, Status::Failed];

    /// Name used in every output.
    pub fn name(self) -> &'static str {
        match self {
            Status::Locked => "locked",
            Status::NoLockUp => "no-lock-up",
            Status::Stalled => "stalled",
            Status::Failed => "failed",
        }
    }

    /// The status of a name written by [`Status::name`].
    pub fn from_name(name: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether the launch did not lock up cleanly (anything but `locked`).
    pub fn failed(self) -> bool {
        self != Status::Locked
    }
}

/// The metrics of one start-up (docs/model.md §5). NaN where undefined.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// First torque transmission to lock-up \[s\].
    pub slip_time_s: f64,
    /// Lock-up time from the manoeuvre start \[s\].
    pub lock_time_s: f64,
    /// Peak |vehicle jerk| \[m/s³\].
    pub jerk_peak_m_s3: f64,
    /// Vehicle-equivalent acceleration step at lock-up \[m/s²\].
    pub lurch_m_s2: f64,
    /// Max engine speed above its reference during slip \[rpm\].
    pub engine_overshoot_rpm: f64,
    /// Max engine speed below its reference during slip \[rpm\].
    pub engine_dip_rpm: f64,
    /// Minimum engine speed \[rpm\].
    pub min_engine_speed_rpm: f64,
    /// Post-lock driveline speed overshoot \[%\].
    pub driveline_overshoot_pct: f64,
    /// Friction energy dissipated \[J\].
    pub friction_energy_j: f64,
}

/// One metric of [`Metrics`]: its name in every output, its unit and what it measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricInfo {
    /// Name in CSV headers, JSON keys, gate files and chart file names.
    pub name: &'static str,
    /// Name shown on charts and tables ("engine dip").
    pub label: &'static str,
    /// Unit as shown on chart axes.
    pub unit: &'static str,
    /// A short description.
    pub what: &'static str,
    /// Whether a smaller value is the better launch (false: larger is better).
    pub lower_is_better: bool,
}

impl Metrics {
    /// Number of metrics.
    pub const COUNT: usize = 9;

    /// The metrics, in output order: every writer iterates this table.
    pub const TABLE: [MetricInfo; Metrics::COUNT] = [
        MetricInfo {
            name: "slip_time_s",
            label: "slip time",
            unit: "s",
            what: "first torque transmission to lock-up",
            lower_is_better: true,
        },
        MetricInfo {
            name: "lock_time_s",
            label: "lock-up time",
            unit: "s",
            what: "lock-up time from the manoeuvre start",
            lower_is_better: true,
        },
        MetricInfo {
            name: "jerk_peak_m_s3",
            label: "peak jerk",
            unit: "m/s³",
            what: "peak |vehicle jerk|",
            lower_is_better: true,
        },
        MetricInfo {
            name: "lurch_m_s2",
            label: "lock-up lurch",
            unit: "m/s²",
            what: "vehicle acceleration step at lock-up",
            lower_is_better: true,
        },
        MetricInfo {
            name: "engine_overshoot_rpm",
            label: "engine overshoot",
            unit: "rpm",
            what: "engine speed above its reference during slip",
            lower_is_better: true,
        },
        MetricInfo {
            name: "engine_dip_rpm",
            label: "engine dip",
            unit: "rpm",
            what: "engine speed below its reference during slip",
            lower_is_better: true,
        },
        MetricInfo {
            name: "min_engine_speed_rpm",
            label: "minimum engine speed",
            unit: "rpm",
            what: "minimum engine speed",
            lower_is_better: false,
        },
        MetricInfo {
            name: "driveline_overshoot_pct",
            label: "driveline overshoot",
            unit: "%",
            what: "post-lock driveline speed overshoot",
            lower_is_better: true,
        },
        MetricInfo {
            name: "friction_energy_j",
            label: "friction energy",
            unit: "J",
            what: "friction energy dissipated",
            lower_is_better: true,
        },
    ];

    /// Metric names, in output order (the names of [`Metrics::TABLE`]).
    pub const NAMES: [&'static str; Metrics::COUNT] = {
        let mut n = [""; Metrics::COUNT];
        let mut i = 0;
        while i < Metrics::COUNT {
            n[i] = Metrics::TABLE[i].name;
            i += 1;
        }
        n
    };

    /// Values in the order of [`Metrics::TABLE`].
    pub fn values(&self) -> [f64; Metrics::COUNT] {
        [
            self.slip_time_s,
            self.lock_time_s,
            self.jerk_peak_m_s3,
            self.lurch_m_s2,
            self.engine_overshoot_rpm,
            self.engine_dip_rpm,
            self.min_engine_speed_rpm,
            self.driveline_overshoot_pct,
            self.friction_energy_j,
        ]
    }

    /// Every metric undefined (NaN): a launch that did not run.
    pub fn undefined() -> Metrics {
        let nan = f64::NAN;
        Metrics {
            slip_time_s: nan,
            lock_time_s: nan,
            jerk_peak_m_s3: nan,
            lurch_m_s2: nan,
            engine_overshoot_rpm: nan,
            engine_dip_rpm: nan,
            min_engine_speed_rpm: nan,
            driveline_overshoot_pct: nan,
            friction_energy_j: nan,
        }
    }

    /// Index of a metric by name.
    pub fn index(name: &str) -> Option<usize> {
        Metrics::NAMES.iter().position(|m| *m == name)
    }
}

/// The running metrics of a launch: maxima and minima over the probes, the lurch at lock-ups.
#[derive(Clone, Copy, Debug)]
pub(super) struct Running {
    /// Max |jerk| \[m/s³\].
    jerk_peak: f64,
    /// Max vehicle acceleration step at a lock-up \[m/s²\].
    lurch: f64,
    /// Max ωe − ωe_ref during slip \[rad/s\].
    over: f64,
    /// Max ωe_ref − ωe during slip \[rad/s\].
    dip: f64,
    /// Min ωe \[rad/s\].
    min_we: f64,
    /// Max (ωc − ωf)/ωf after lock-up \[-\].
    drive_over: f64,
}

impl Running {
    /// Nothing probed yet.
    pub(super) fn new() -> Running {
        Running { jerk_peak: 0.0, lurch: 0.0, over: 0.0, dip: 0.0, min_we: f64::INFINITY, drive_over: 0.0 }
    }

    /// Running maxima and minima at a point in `phase` with its engine and clutch speeds, its
    /// jerk and the engine speed reference.
    #[inline]
    pub(super) fn update(&mut self, m: &Manoeuvre, phase: Phase, we: f64, wc: f64, jerk: f64, we_ref: f64) {
        if jerk.is_finite() {
            self.jerk_peak = self.jerk_peak.max(jerk.abs());
        }
        self.min_we = self.min_we.min(we);
        match phase {
            Phase::Slip => {
                self.over = self.over.max(we - we_ref);
                self.dip = self.dip.max(we_ref - we);
            }
            Phase::PostLock => {
                let wf = m.final_rpm * RPM;
                self.drive_over = self.drive_over.max((wc - wf) / wf);
            }
        }
    }

    /// A lock-up with clutch-side accelerations ω̇c `before` and `after` \[rad/s²\]: the lurch
    /// `rw |ω̇c(t⁺) − ω̇c(t⁻)| / (ig id)`.
    pub(super) fn lock_up(&mut self, d: &Driveline, before: f64, after: f64) {
        self.lurch = self.lurch.max(d.wheel_radius * (after - before).abs() / d.ratio());
    }

    /// The metrics of a run with first transmission at `t_first`, lock-up at `t_lock` \[s\] and
    /// friction loss `e_fric` \[J\].
    pub(super) fn metrics(&self, t_first: Option<f64>, t_lock: Option<f64>, e_fric: f64) -> Metrics {
        let nan = f64::NAN;
        Metrics {
            slip_time_s: match (t_first, t_lock) {
                (Some(a), Some(b)) => b - a,
                _ => nan,
            },
            lock_time_s: t_lock.unwrap_or(nan),
            jerk_peak_m_s3: self.jerk_peak,
            lurch_m_s2: if t_lock.is_some() { self.lurch } else { nan },
            engine_overshoot_rpm: self.over / RPM,
            engine_dip_rpm: self.dip / RPM,
            min_engine_speed_rpm: self.min_we / RPM,
            driveline_overshoot_pct: if t_lock.is_some() { 100.0 * self.drive_over.max(0.0) } else { nan },
            friction_energy_j: e_fric,
        }
    }
}
