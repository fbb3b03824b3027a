//! # clutch — dry-clutch torque transmissibility and vehicle launch
//!
//! The model of Taglialatela Scafati, Vasca, Iannelli and Senatore, "Modeling torque
//! transmissibility for automotive dry clutch engagement" (ACC 2008), as stated in the project's
//! `MODEL.md`. Physics only: no I/O.
//!
//! From the throwout-bearing position x to the torque the clutch transmits:
//! 1. the Belleville spring gives the bearing load Fto(x, z) with hysteresis state z and wear w
//!    ([`belleville`]);
//! 2. the lever ratio turns it into the clamp load Fn = Fn0(w) − ρB Fto (10), cut at the kiss
//!    point (11) ([`characteristic`]);
//! 3. a pressure distribution on a contact annulus whose inner radius may follow the load gives the
//!    friction radius and the torque Tf = faces µ Rµ(F̃n) F̃n (12)–(24) ([`friction`]).
//!
//! Units are SI throughout: m, N, N m, rad/s, kg m².

pub mod belleville;
pub mod characteristic;
pub mod controller;
pub mod driveline;
mod error;
pub mod friction;
mod hermite;
pub mod launch;
mod newton;
pub mod ode;

pub use belleville::{Bearing, Diaphragm, Hysteresis, Interp, Spring, SpringModel, Table, Wear};
pub use characteristic::{Clutch, ClutchParams};
pub use controller::{Controller, Decoupling, Manoeuvre};
pub use driveline::{Driveline, DrivelineModel};
pub use error::ParamError;
pub use friction::{ContactEvolution, FrictionModel, Pad, PressureModel};
pub use launch::{Launch, MetricInfo, Metrics, Mode, Outcome, Sample, Solver, Status};
