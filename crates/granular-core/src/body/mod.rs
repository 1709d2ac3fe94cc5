//! Bodies: rigid particles made of one disk (a "ball") or of several overlapping disks (a clump),
//! stored as structure-of-arrays. Pebbles are the disks that take part in contacts; each belongs to
//! one body, whose pose moves it rigidly.

pub mod clump;
pub mod set;

pub use clump::{union_properties, ClumpTemplate, UnionProperties};
pub use set::{BodySet, MassModel, Particles, PebbleSet, DOF_ROT, DOF_X, DOF_Y};
