//! # vehicle_sim
//!
//! The oversteer control and collision avoidance benchmark of Lee & Kong ("Learning-
//! based Autonomous Oversteer Control and Collision Avoidance"), as a fast,
//! deterministic simulator: a car at 70 km/h crosses a kick plate on a road of half
//! the usual grip, starts to spin, and must regain grip while steering around static
//! obstacles it cannot brake for.
//!
//! - The car ([`vehicle`]) is a planar double-track model with four wheel spins,
//!   Pacejka Magic Formula tires with combined slip ([`tire`], CommonRoad's BMW 320i
//!   coefficients), quasi-static load transfer ([`chassis`]), rear-wheel drive and
//!   four brakes ([`powertrain`]), a rate-commanded steering actuator ([`steering`])
//!   and drag ([`aero`]), integrated at 1 ms with an implicit wheel update ([`wheel`]).
//! - The scenario ([`scenario`], [`road`], [`world`]) places the kick plate and
//!   obstacles; the sensor ([`sensor`]) casts 90 parry2d rays; [`reward`] and
//!   [`outcome`] are the paper's.
//! - [`Env`] runs one episode; [`BatchSim`] steps many in parallel with rayon,
//!   bit-identically for any thread count.
//!
//! Everything is configured by one [`SimConfig`]: its settings, whose `Default` is the
//! benchmark's, and its rules' version ([`Benchmark`]), which no override changes.
//!
//! ## Calibration
//!
//! See `CALIBRATION.md` beside this crate's manifest for the table (outcome shares
//! over 1,000 seeded scenarios with zero input and with [`controller::CounterSteer`])
//! and the command that makes it: `cargo run --release --example calibrate`.
#![warn(missing_docs)]

pub mod aero;
pub mod batch;
pub mod benchmark;
pub mod chassis;
pub mod config;
pub mod controller;
pub mod env;
pub mod error;
pub mod fastmath;
pub mod observation;
pub mod outcome;
pub mod powertrain;
pub mod ranges;
pub mod reward;
pub mod rng;
pub mod road;
pub mod scenario;
pub mod sensor;
pub mod simd;
pub mod steering;
pub mod tire;
pub mod vehicle;
pub mod wheel;
mod workers;
pub mod world;

pub use batch::{BatchSim, BatchSnapshot, StepBuffers, StepOutputs};
pub use benchmark::Benchmark;
pub use config::{SimConfig, ACTION_SIZE};
pub use env::{Env, Step};
pub use error::{Result, SimError};
pub use outcome::Outcome;
pub use scenario::{ObstaclePlacement, Scenario, ScenarioPin};
