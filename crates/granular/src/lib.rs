//! # granular
//!
//! The library of the granular toolkit: what a scenario file says and how it is checked
//! ([`scenario`]), the simulation state it builds ([`build`]), the backend that steps it
//! ([`stepper`]), a step-wise run with its progress and checkpoint ([`run`]), its series
//! ([`series`]), frames ([`frame`]) and the particle samples of the rig analyses ([`samples`]). The `granular` command-line tool and
//! the Python package are shells around this API; the engine, the rig and the soil mechanics are
//! re-exported as [`core`], [`rig`] and [`soil_mech`].
//!
//! ```
//! let text = std::fs::read_to_string(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../../tests/good/tiny_push.toml"
//! ))
//! .unwrap();
//! let scenario = granular::scenario::parse("tiny_push.toml", &text).unwrap();
//! let state = granular::build::build_state(&scenario).unwrap();
//! assert!(state.particles.bodies.len() > 0);
//! ```
#![warn(missing_docs)]

pub mod build;
pub mod compare;
pub mod error;
pub mod frame;
pub mod lab;
pub mod presets;
pub mod run;
pub mod samples;
pub mod scenario;
pub mod series;
pub mod soil;
pub mod stepper;
pub mod validate;

pub use error::Error;
pub use granular_core as core;
pub use rig;
pub use soil_mech;
