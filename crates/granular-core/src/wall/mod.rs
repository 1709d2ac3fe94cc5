//! Walls: line segments (PFC's one-sided semantics and end-point contacts) and circular arcs,
//! grouped into rigid wall bodies (tools) with named parts. A wall body's pose follows a prescribed
//! velocity, or it is dynamic (mass, free degrees of freedom, applied loads), or servo-controlled.

pub mod body;
pub mod element;
pub mod motion;

pub use body::{Part, WallBody, WallSet};
pub use element::{Shape, WallElement};
pub use motion::{DofMode, Servo, VelocityProfile, WallMotion};
