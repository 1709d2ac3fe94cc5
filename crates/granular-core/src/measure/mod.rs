//! Measurements in the manner of PFC's: porosity from exact disk-area overlaps, coordination
//! number, the average stress tensor in a region, unbalanced-force ratios, and cycling to
//! equilibrium.

pub mod area;
pub mod equilibrium;
pub mod region;

pub use area::{disk_circle_overlap, disk_rect_overlap};
pub use equilibrium::{cycle_to_equilibrium, unbalanced_force_ratios, UnbalancedRatios};
pub use region::{average_stress, coordination_number, porosity, Coordination, Region};
