//! The cell grid and the neighbour-list rebuild.

use crate::body::PebbleSet;
use crate::contact::store::{ContactStore, PairList, PairSlot, WallSlot};
use crate::contact::DeferredWork;
use crate::math::{Real, Vec2};
use crate::narrow_phase::element_distance;
use crate::wall::WallSet;
use rayon::prelude::*;

/// Pebbles per parallel work item when building rows.
const ROW_CHUNK: usize = 512;

/// Whether a pebble or a wall may have moved far enough for a pair to come into contact that is
/// not in the list: 2 max|dx_pebble| > skin, or max|dx_pebble| + max|dx_wall| > skin.
pub fn needs_rebuild(store: &ContactStore, pebbles: &PebbleSet, walls: &WallSet) -> bool {
    if store.stale || store.pos_at_build.len() != pebbles.len() {
        return true;
    }
    let max_pebble = pebbles
        .pos
        .par_iter()
        .zip(store.pos_at_build.par_iter())
        .with_min_len(4096)
        .map(|(p, q)| (p - q).norm_squared())
        .reduce(|| 0.0, Real::max)
        .sqrt();
    let Some(max_wall) = max_wall_displacement(store, walls) else {
        return true;
    };
    2.0 * max_pebble > store.skin || max_pebble + max_wall > store.skin
}

fn max_wall_displacement(store: &ContactStore, walls: &WallSet) -> Option<Real> {
    let mut max_wall: Real = 0.0;
    for (k, b) in walls.bodies.iter().enumerate() {
        let &(pos0, angle0) = store.wall_pose_at_build.get(k)?;
        if b.pos == pos0 && b.angle == angle0 {
            continue;
        }
        let extent = walls
            .elements
            .iter()
            .filter(|e| e.body as usize == k)
            .map(|e| e.local.extent())
            .fold(0.0, Real::max);
        max_wall = max_wall.max((b.pos - pos0).norm() + (b.angle - angle0).abs() * extent);
    }
    Some(max_wall)
}

/// [`needs_rebuild`] inside the step loop: the pebble displacement comes from the body
/// integration of the last step (`store.max_displacement`) instead of a pass of its own, and
/// with it the second largest (`second_pebble`, of another pebble, when known; else the
/// largest again): a pair of pebbles can have closed by at most the two largest displacements
/// together, so the list holds while they add up to no more than the skin (less often rebuilt
/// than on twice the largest, where one pebble moves much more than the rest).
pub fn needs_rebuild_after_step(
    store: &ContactStore,
    walls: &WallSet,
    second_pebble: Option<Real>,
) -> bool {
    if store.stale || !store.max_displacement.is_finite() {
        return true;
    }
    let Some(max_wall) = max_wall_displacement(store, walls) else {
        return true;
    };
    let max_pebble = store.max_displacement;
    let second = second_pebble.unwrap_or(max_pebble);
    // Written so that a NaN asks for a rebuild.
    !(max_pebble + second <= store.skin && max_pebble + max_wall <= store.skin)
}

/// One parallel piece of a rebuild: the row lengths of a run of pebbles and their slots (and,
/// for the pairs, the slots' pending work).
struct RowChunk<T> {
    counts: Vec<u32>,
    slots: Vec<T>,
    extra: Vec<DeferredWork>,
}

impl<T> RowChunk<T> {
    fn with_capacity(rows: usize, slots: usize) -> Self {
        RowChunk {
            counts: Vec::with_capacity(rows),
            slots: Vec::with_capacity(slots),
            extra: Vec::new(),
        }
    }
}

/// The pieces in order as compressed rows: row starts, slots, pending work.
fn concatenate<T: Copy>(chunks: Vec<RowChunk<T>>) -> (Vec<u32>, Vec<T>, Vec<DeferredWork>) {
    let rows: usize = chunks.iter().map(|c| c.counts.len()).sum();
    let n_slots: usize = chunks.iter().map(|c| c.slots.len()).sum();
    let n_extra: usize = chunks.iter().map(|c| c.extra.len()).sum();
    let mut start = Vec::with_capacity(rows + 1);
    let mut slots = Vec::with_capacity(n_slots);
    let mut extra = Vec::with_capacity(n_extra);
    start.push(0u32);
    for c in &chunks {
        for &count in &c.counts {
            start.push(start[start.len() - 1] + count);
        }
        slots.extend_from_slice(&c.slots);
        extra.extend_from_slice(&c.extra);
    }
    (start, slots, extra)
}

/// Rebuilds the neighbour lists, carrying the contact histories over.
pub fn rebuild(store: &mut ContactStore, pebbles: &PebbleSet, walls: &WallSet) {
    let n = pebbles.len();
    let skin = store.skin;
    let r_max = pebbles.radius.iter().copied().fold(0.0, Real::max);
    let cell = (2.0 * r_max + skin).max(1e-12);
    let (mut lo, mut hi) = (
        Vec2::repeat(Real::INFINITY),
        Vec2::repeat(Real::NEG_INFINITY),
    );
    for p in &pebbles.pos {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if n == 0 {
        lo = Vec2::zeros();
        hi = Vec2::zeros();
    }
    // Cap the number of cells near 2N so that a few far-flung pebbles cannot blow the grid up.
    let mut cell = cell;
    let span = hi - lo;
    while ((span.x / cell).floor() + 1.0) * ((span.y / cell).floor() + 1.0) > (2 * n + 16) as Real {
        cell *= 1.5;
    }
    let nx = (span.x / cell).floor() as usize + 1;
    let ny = (span.y / cell).floor() as usize + 1;
    let cell_of = |p: &Vec2| -> (usize, usize) {
        let cx = (((p.x - lo.x) / cell) as usize).min(nx - 1);
        let cy = (((p.y - lo.y) / cell) as usize).min(ny - 1);
        (cx, cy)
    };
    // Counting sort of pebbles by cell (stable: ascending pebble index within a cell).
    let mut cell_start = vec![0u32; nx * ny + 1];
    let cells: Vec<u32> = pebbles
        .pos
        .iter()
        .map(|p| {
            let (cx, cy) = cell_of(p);
            (cy * nx + cx) as u32
        })
        .collect();
    for &c in &cells {
        cell_start[c as usize + 1] += 1;
    }
    for c in 0..nx * ny {
        cell_start[c + 1] += cell_start[c];
    }
    let mut fill = cell_start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &c) in cells.iter().enumerate() {
        sorted[fill[c as usize] as usize] = i as u32;
        fill[c as usize] += 1;
    }

    // Rows of pebble chunks, built in parallel, each slot with its history carried over from
    // the old list (a merge of the old and the new row, both ascending in the partner), and
    // concatenated in order.
    let old_pairs = &store.pairs;
    let carry_deferred = !old_pairs.deferred.is_empty();
    let pos = &pebbles.pos;
    let radius = &pebbles.radius;
    let body = &pebbles.body;
    let pair_chunks: Vec<RowChunk<PairSlot>> = (0..n.div_ceil(ROW_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = RowChunk::with_capacity(ROW_CHUNK, ROW_CHUNK * 4);
            let mut deferred = Vec::with_capacity(if carry_deferred { ROW_CHUNK * 4 } else { 0 });
            let mut row = Vec::with_capacity(16);
            for i in c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(n) {
                row.clear();
                let (p_i, r_i, body_i) = (pos[i], radius[i], body[i]);
                let (cx, cy) = cell_of(&p_i);
                for gy in cy.saturating_sub(1)..(cy + 2).min(ny) {
                    for gx in cx.saturating_sub(1)..(cx + 2).min(nx) {
                        let g = gy * nx + gx;
                        for &j in &sorted[cell_start[g] as usize..cell_start[g + 1] as usize] {
                            let j = j as usize;
                            if j <= i || body[j] == body_i {
                                continue;
                            }
                            let reach = r_i + radius[j] + skin;
                            if (pos[j] - p_i).norm_squared() < reach * reach {
                                row.push(j as u32);
                            }
                        }
                    }
                }
                let old_row = if i + 1 < old_pairs.start.len() {
                    old_pairs.row(i)
                } else {
                    0..0
                };
                // Keep pairs whose last step's work is still to be settled (they touched in the
                // last step and may have moved apart by more than the skin since).
                if carry_deferred {
                    for s in old_row.clone() {
                        if old_pairs.deferred[s].active {
                            row.push(old_pairs.slots[s].other);
                        }
                    }
                }
                row.sort_unstable();
                row.dedup();
                out.counts.push(row.len() as u32);
                let mut a = old_row.start;
                for &j in &row {
                    while a < old_row.end && old_pairs.slots[a].other < j {
                        a += 1;
                    }
                    let old = (a < old_row.end && old_pairs.slots[a].other == j).then_some(a);
                    out.slots.push(PairSlot {
                        other: j,
                        owner: i as u32,
                        history: old.map_or_else(Default::default, |a| old_pairs.slots[a].history),
                        ..Default::default()
                    });
                    if carry_deferred {
                        // The pending work (energy tracking) moves with the history.
                        deferred.push(old.map_or_else(Default::default, |a| old_pairs.deferred[a]));
                    }
                }
            }
            out.extra = deferred;
            out
        })
        .collect();
    let (start, slots, deferred) = concatenate(pair_chunks);
    store.pairs = PairList {
        start,
        slots,
        deferred: if carry_deferred { deferred } else { Vec::new() },
        ..PairList::default()
    };
    store.pairs.build_lower(n);

    // Wall candidates: elements within r + skin of the pebble (either side), or still owing
    // last step's work; histories carried over as for the pairs.
    let elements = &walls.elements;
    let old_walls = &store.walls;
    let wall_chunks: Vec<RowChunk<WallSlot>> = (0..n.div_ceil(ROW_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = RowChunk::with_capacity(ROW_CHUNK, ROW_CHUNK);
            for i in c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(n) {
                let old_row = if i + 1 < old_walls.start.len() {
                    old_walls.row(i)
                } else {
                    0..0
                };
                let old_slot = |e: usize| {
                    old_row
                        .clone()
                        .find(|&s| old_walls.slots[s].element as usize == e)
                };
                let before = out.slots.len();
                for e in 0..elements.len() {
                    let old = old_slot(e);
                    let pending = old.is_some_and(|s| old_walls.slots[s].deferred.active);
                    if element_distance(&elements[e], pos[i]) < radius[i] + skin || pending {
                        let mut slot = WallSlot {
                            element: e as u32,
                            owner: i as u32,
                            ..Default::default()
                        };
                        if let Some(s) = old {
                            let from = &old_walls.slots[s];
                            slot.history = from.history;
                            slot.deferred = from.deferred;
                            slot.normal = from.normal;
                        }
                        out.slots.push(slot);
                    }
                }
                out.counts.push((out.slots.len() - before) as u32);
            }
            out
        })
        .collect();
    let (wstart, wslots, _) = concatenate(wall_chunks);
    store.walls.start = wstart;
    store.walls.slots = wslots;

    store.pos_at_build = pebbles.pos.clone();
    store.max_displacement = 0.0;
    store.wall_pose_at_build = walls.bodies.iter().map(|b| (b.pos, b.angle)).collect();
    store.rebuilds += 1;
    store.stale = false;
}
