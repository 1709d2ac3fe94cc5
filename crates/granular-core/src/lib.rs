//! # granular-core
//!
//! A 2D discrete element method engine in the manner of Itasca's PFC2D: rigid disks and clumps
//! with soft contacts and bonds, one-sided wall segments and arcs grouped into tools, linear and
//! Hertz-Mindlin laws with Coulomb slip, dashpots and rolling resistance, PFC's local damping and
//! leapfrog, an energy ledger and PFC's measurements. Results are bitwise identical for any
//! number of threads, and a checkpoint continues bitwise as an uninterrupted run.
//!
//! Units are SI. Tool forces are forces of the tool on the material (the thesis's convention).
//!
//! ```
//! use granular_core::prelude::*;
//! let steel = Material::linear("steel", 7800.0, 1e6, 1e6, 0.3).as_rigid();
//! let grain = Material::linear("grain", 870.0, 4.5e5, 4.5e5, 0.12);
//! let table = MaterialTable::new(vec![grain, steel], vec![]).unwrap();
//! let mut state = State::new(SimParams::default(), table).unwrap();
//! let grain = state.materials.id("grain").unwrap();
//! let steel = state.materials.id("steel").unwrap();
//! let floor = state.walls.add_body("floor", Vec2::zeros(), WallMotion::fixed()).unwrap();
//! state.walls.add_segment(floor, "top", steel, Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0), false).unwrap();
//! state.particles.add_disk(&state.materials, grain, Vec2::new(0.0, 0.01), 0.005, MassModel::default()).unwrap();
//! let mut cpu = CpuBackend::new(1).unwrap();
//! cpu.upload(&state).unwrap();
//! cpu.step(20_000).unwrap();
//! cpu.download(&mut state).unwrap();
//! // The disk rests on the floor, overlapping it by m g / kn.
//! let overlap = 0.005 - state.particles.bodies.pos[0].y;
//! let expected = state.particles.bodies.mass[0] * 9.81 / state.materials.pair(grain, steel).kn;
//! assert!((overlap - expected).abs() < 1e-3 * expected);
//! ```
#![warn(missing_docs)]

pub mod backend;
pub mod body;
pub mod bond;
pub mod broad_phase;
pub mod checkpoint;
pub mod consistency;
pub mod contact;
pub mod energy;
pub mod error;
pub mod forces;
pub mod generate;
pub mod integrate;
pub mod math;
pub mod measure;
pub mod narrow_phase;
pub mod pipeline;
pub mod presets;
pub mod removal;
pub mod renumber;
mod slices;
pub mod state;
mod sweep;
pub mod wall;

/// The names most programs need.
pub mod prelude {
    pub use crate::backend::{Backend, CpuBackend};
    #[cfg(feature = "gpu")]
    pub use crate::backend::{GpuBackend, GpuOptions, GpuPrecision};
    pub use crate::body::{ClumpTemplate, MassModel};
    pub use crate::bond::{BondSelection, BondSpec, BondStiffness, BreakMode, Strength};
    pub use crate::contact::{LawKind, Material, MaterialTable, PairOverride};
    pub use crate::error::{GranularError, Result};
    pub use crate::math::{Real, Vec2};
    pub use crate::state::{BodyDamping, SimParams, State, TimeStep};
    pub use crate::wall::{DofMode, Servo, VelocityProfile, WallMotion};
}
