//! The contact store: a Verlet neighbour list with a skin, in compressed rows by pebble, whose
//! slots carry the contact history. Rows are sorted by partner index, so the history of a pair is
//! found again by a merge when the list is rebuilt, and every per-pebble sum runs in partner order
//! (bitwise reproducible for any thread count and any rebuild schedule).

use super::response::{ContactHistory, DeferredWork};
use crate::bond::BondSet;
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
    /// For each pebble p (len = pebbles + 1): the largest partner in the rows of the pebbles
    /// before p (0 for none). Derived from the rows with the lower incidence (not saved: a
    /// loaded list gets it anew); lets the sweep see in O(1) whether rows before a strip refer
    /// to a chunk of it, instead of a look at every pebble of the strip each step.
    #[serde(skip)]
    pub reach: Vec<u32>,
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
    /// The bonds (a contact-bonded pair is kept out of the pair list while its bond holds).
    pub bonds: BondSet,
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
        self.build_reach();
    }

    /// Rebuilds [`PairList::reach`] from the rows (none for a list never built, so that such a
    /// list equals itself after a checkpoint round trip).
    pub fn build_reach(&mut self) {
        if self.start.is_empty() {
            self.reach = Vec::new();
            return;
        }
        let n = self.start.len() - 1;
        let mut reach = Vec::with_capacity(n + 1);
        reach.push(0u32);
        for i in 0..n {
            let row = self.row(i);
            let last = if row.is_empty() {
                0
            } else {
                self.slots[row.end - 1].other
            };
            reach.push(reach[i].max(last));
        }
        self.reach = reach;
    }
}

impl WallContactList {
    /// The slot range of pebble i.
    #[inline(always)]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.start[i] as usize..self.start[i + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::{PairList, PairSlot};

    /// A list of rows (pebble i's partners, ascending, each > i).
    fn list(rows: &[&[u32]]) -> PairList {
        let mut pairs = PairList {
            start: vec![0],
            ..PairList::default()
        };
        for (i, row) in rows.iter().enumerate() {
            pairs.slots.extend(row.iter().map(|&other| PairSlot {
                other,
                owner: i as u32,
                ..PairSlot::default()
            }));
            pairs.start.push(pairs.slots.len() as u32);
        }
        pairs.build_lower(rows.len());
        pairs
    }

    /// `reach[p]` is the largest partner in the rows before p; wherever a slot of a row before
    /// p0 has its partner in a range of pebbles at or after p0, `reach[p0]` reaches the range
    /// (what the sweep relies on to find the chunks it must leave for its second pass).
    #[test]
    fn reach_is_the_largest_partner_of_the_rows_before() {
        let pairs = list(&[&[2, 5], &[], &[3], &[4, 7], &[], &[6], &[], &[]]);
        assert_eq!(pairs.reach, vec![0, 5, 5, 5, 7, 7, 7, 7, 7]);
        let mut never_built = PairList::default();
        never_built.build_reach();
        assert_eq!(never_built, PairList::default());
        let n = 8;
        for p0 in 0..n {
            for pa in p0..n {
                for pb in pa + 1..=n {
                    let referred = (pa..pb).any(|q| {
                        let lower =
                            pairs.lower_start[q] as usize..pairs.lower_start[q + 1] as usize;
                        pairs.lower_slot[lower]
                            .iter()
                            .any(|&s| (pairs.slots[s as usize].owner as usize) < p0)
                    });
                    assert!(
                        !referred || pairs.reach[p0] as usize >= pa,
                        "rows before {p0} refer to {pa}..{pb}"
                    );
                }
            }
        }
    }
}
