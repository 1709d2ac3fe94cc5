//! The contact store: a Verlet neighbour list with a skin, in compressed rows by pebble, whose
//! slots carry the contact history. Rows are sorted by partner index, so the history of a pair is
//! found again by a merge when the list is rebuilt, and every per-pebble sum runs in partner order
//! (bitwise reproducible for any thread count and any rebuild schedule).

use super::response::{ContactHistory, DeferredWork};
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// One potential disk-disk contact (i, j) with j > i, stored in row i. Kept small (48 bytes):
/// the energy-only deferred work lives apart, in [`PairList::deferred`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PairSlot {
    /// The partner pebble j (> i).
    pub other: u32,
    /// The pebble i whose row holds the slot (in what was padding: a pass over a chunk's slots
    /// finds it without a search).
    pub owner: u32,
    /// Contact history.
    pub history: ContactHistory,
    /// Force on pebble i this step [N] (pebble j gets the opposite).
    pub force: Vec2,
    /// Moment on pebble j about its centre this step [N m].
    pub torque_other: Real,
}

/// One potential disk-wall contact, stored in the pebble's row.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WallSlot {
    /// The wall element.
    pub element: u32,
    /// The pebble whose row holds the slot (in what was padding).
    pub owner: u32,
    /// Contact history.
    pub history: ContactHistory,
    /// Force of the wall on the pebble this step [N].
    pub force: Vec2,
    /// Contact point this step.
    pub point: Vec2,
    /// Normal tangent stiffness this step (0 when not touching) [N/m].
    pub normal_stiffness: Real,
    /// Contact normal (wall to pebble) of the last contact.
    pub normal: Vec2,
    /// This step's work, settled at the next step (energy tracking).
    pub deferred: DeferredWork,
}

const _: () = assert!(std::mem::size_of::<PairSlot>() == 48);
const _: () = assert!(std::mem::size_of::<WallSlot>() == 104);

/// Disk-disk neighbour list.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PairList {
    /// Row starts (len = pebbles + 1).
    pub start: Vec<u32>,
    /// Slots, row by row, partners ascending.
    pub slots: Vec<PairSlot>,
    /// Each slot's work of the last step, settled at the next step (energy tracking): either
    /// empty (no work pending, as after a step without energy tracking) or one per slot.
    pub deferred: Vec<DeferredWork>,
    /// For each pebble j, the slots (i, j) with i < j, ascending in i (compressed rows).
    pub lower_start: Vec<u32>,
    /// Slot indices of the lower incidence.
    pub lower_slot: Vec<u32>,
}

/// Disk-wall candidate list.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WallContactList {
    /// Row starts (len = pebbles + 1).
    pub start: Vec<u32>,
    /// Slots, row by row, elements ascending.
    pub slots: Vec<WallSlot>,
}

/// All contacts and the state of the neighbour list.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactStore {
    /// Disk-disk pairs.
    pub pairs: PairList,
    /// Disk-wall pairs.
    pub walls: WallContactList,
    /// Skin distance of the neighbour list [m].
    pub skin: Real,
    /// Pebble positions when the list was built.
    pub pos_at_build: Vec<Vec2>,
    /// Wall body poses (pos, angle) when the list was built.
    pub wall_pose_at_build: Vec<(Vec2, Real)>,
    /// Number of rebuilds so far.
    pub rebuilds: u64,
    /// Whether the list must be rebuilt before the next force evaluation.
    pub stale: bool,
    /// The time step of the last step (for settling the deferred work).
    pub dt_previous: Real,
    /// Largest pebble displacement since the list was built, as of the last step [m].
    pub max_displacement: Real,
}

impl PairList {
    /// The slot range of pebble i's own row.
    #[inline(always)]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.start[i] as usize..self.start[i + 1] as usize
    }

    /// Rebuilds the lower incidence from the rows.
    pub fn build_lower(&mut self, n: usize) {
        let mut count = vec![0u32; n + 1];
        for s in &self.slots {
            count[s.other as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut lower = vec![0u32; self.slots.len()];
        for i in 0..n {
            for s in self.row(i) {
                let j = self.slots[s].other as usize;
                lower[fill[j] as usize] = s as u32;
                fill[j] += 1;
            }
        }
        self.lower_start = count;
        self.lower_slot = lower;
    }
}

impl WallContactList {
    /// The slot range of pebble i.
    #[inline(always)]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.start[i] as usize..self.start[i + 1] as usize
    }
}

/// Calls `found(a, b)` for every slot `b` of the `new` rows whose key is in the same row of the
/// `old` rows, at slot `a` (both sorted by key within each row).
pub(crate) fn match_rows(
    old_start: &[u32],
    old_key: impl Fn(usize) -> u32,
    new_start: &[u32],
    new_key: impl Fn(usize) -> u32,
    mut found: impl FnMut(usize, usize),
) {
    let rows = new_start
        .len()
        .saturating_sub(1)
        .min(old_start.len().saturating_sub(1));
    for i in 0..rows {
        let (mut a, a_end) = (old_start[i] as usize, old_start[i + 1] as usize);
        for s in new_start[i] as usize..new_start[i + 1] as usize {
            let k = new_key(s);
            while a < a_end && old_key(a) < k {
                a += 1;
            }
            if a < a_end && old_key(a) == k {
                found(a, s);
            }
        }
    }
}
