//! The cell grid and the neighbour-list rebuild.

use crate::body::PebbleSet;
use crate::contact::store::{match_rows, ContactStore, PairSlot, WallSlot};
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

    let old_pairs = &store.pairs;
    // Rows of pebble chunks, built in parallel and concatenated in order.
    let pos = &pebbles.pos;
    let radius = &pebbles.radius;
    let body = &pebbles.body;
    let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(ROW_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut counts = Vec::with_capacity(ROW_CHUNK);
            let mut others = Vec::with_capacity(ROW_CHUNK * 4);
            let mut row = Vec::with_capacity(16);
            for i in c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(n) {
                row.clear();
                let (cx, cy) = cell_of(&pos[i]);
                for gy in cy.saturating_sub(1)..(cy + 2).min(ny) {
                    for gx in cx.saturating_sub(1)..(cx + 2).min(nx) {
                        let g = gy * nx + gx;
                        for &j in &sorted[cell_start[g] as usize..cell_start[g + 1] as usize] {
                            let j = j as usize;
                            if j <= i || body[j] == body[i] {
                                continue;
                            }
                            let reach = radius[i] + radius[j] + skin;
                            if (pos[j] - pos[i]).norm_squared() < reach * reach {
                                row.push(j as u32);
                            }
                        }
                    }
                }
                // Keep pairs whose last step's work is still to be settled (they touched in the
                // last step and may have moved apart by more than the skin since).
                if i + 1 < old_pairs.start.len() && !old_pairs.deferred.is_empty() {
                    for s in old_pairs.row(i) {
                        if old_pairs.deferred[s].active {
                            row.push(old_pairs.slots[s].other);
                        }
                    }
                }
                row.sort_unstable();
                row.dedup();
                counts.push(row.len() as u32);
                others.extend_from_slice(&row);
            }
            (counts, others)
        })
        .collect();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    let mut slots: Vec<PairSlot> = Vec::with_capacity(chunks.iter().map(|c| c.1.len()).sum());
    for (c, (counts, others)) in chunks.iter().enumerate() {
        let mut partners = others.iter();
        for (k, &count) in counts.iter().enumerate() {
            start.push(start.last().unwrap() + count);
            let owner = (c * ROW_CHUNK + k) as u32;
            slots.extend(partners.by_ref().take(count as usize).map(|&j| PairSlot {
                other: j,
                owner,
                ..Default::default()
            }));
        }
    }
    let old = std::mem::take(&mut store.pairs);
    // The pending work (energy tracking) moves with the history.
    let mut deferred = if old.deferred.is_empty() {
        Vec::new()
    } else {
        vec![DeferredWork::default(); slots.len()]
    };
    let keys: Vec<u32> = slots.iter().map(|s| s.other).collect();
    match_rows(
        &old.start,
        |a| old.slots[a].other,
        &start,
        |b| keys[b],
        |a, b| {
            slots[b].history = old.slots[a].history;
            if !deferred.is_empty() {
                deferred[b] = old.deferred[a];
            }
        },
    );
    store.pairs.start = start;
    store.pairs.slots = slots;
    store.pairs.deferred = deferred;
    store.pairs.build_lower(n);

    // Wall candidates: elements within r + skin of the pebble (either side).
    let elements = &walls.elements;
    let rows: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .with_min_len(ROW_CHUNK)
        .map(|i| {
            let old = &store.walls;
            let pending = |e: usize| {
                i + 1 < old.start.len()
                    && old
                        .row(i)
                        .any(|s| old.slots[s].element as usize == e && old.slots[s].deferred.active)
            };
            (0..elements.len())
                .filter(|&e| {
                    element_distance(&elements[e], pos[i]) < radius[i] + skin || pending(e)
                })
                .map(|e| e as u32)
                .collect()
        })
        .collect();
    let mut wstart = Vec::with_capacity(n + 1);
    wstart.push(0u32);
    let mut wslots = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        wslots.extend(row.iter().map(|&e| WallSlot {
            element: e,
            owner: i as u32,
            ..Default::default()
        }));
        wstart.push(wslots.len() as u32);
    }
    let old = std::mem::take(&mut store.walls);
    let new_keys: Vec<u32> = wslots.iter().map(|s| s.element).collect();
    match_rows(
        &old.start,
        |a| old.slots[a].element,
        &wstart,
        |s| new_keys[s],
        |a, s| {
            let (from, to) = (&old.slots[a], &mut wslots[s]);
            to.history = from.history;
            to.deferred = from.deferred;
            to.normal = from.normal;
        },
    );
    store.walls.start = wstart;
    store.walls.slots = wslots;

    store.pos_at_build = pebbles.pos.clone();
    store.max_displacement = 0.0;
    store.wall_pose_at_build = walls.bodies.iter().map(|b| (b.pos, b.angle)).collect();
    store.rebuilds += 1;
    store.stale = false;
}
