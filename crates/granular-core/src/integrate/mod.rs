//! Integration: PFC's centred finite differences (leapfrog) with local or viscous damping for the
//! bodies, the motion of wall bodies, and the critical time-step estimate.

pub mod bodies;
pub mod time_step;
pub mod walls;

pub use bodies::BodyEnergy;
pub(crate) use bodies::{BodyChunk, BodyStage, HandedSlot};
pub use time_step::{coupled_critical_time_step, critical_time_step};
pub use walls::{wall_stage, WallEnergy};
