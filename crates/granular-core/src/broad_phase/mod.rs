//! Broad phase: a uniform cell grid (counting sort of pebbles by cell) that builds the Verlet
//! neighbour list with a skin in O(N) for polydisperse systems, and the disk-wall candidate lists.

pub mod cell_grid;

pub use cell_grid::{
    list_holds, needs_rebuild, needs_rebuild_after_step, rebuild, rebuild_with, RebuildScratch,
};
