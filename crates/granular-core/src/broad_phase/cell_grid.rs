//! The cell grid and the neighbour-list rebuild.

use crate::body::PebbleSet;
use crate::contact::store::{ContactStore, PairList, PairSlot, WallSlot};
use crate::contact::DeferredWork;
use crate::integrate::bodies::two_largest_keeping_nan;
use crate::math::{Real, Vec2};
use crate::narrow_phase::element_distance;
use crate::slices::split_at_ends;
use crate::wall::WallSet;
use rayon::prelude::*;

/// Pebbles per parallel work item when building rows.
const ROW_CHUNK: usize = 512;

/// Whether a pebble or a wall may have moved far enough for a pair to come into contact that is
/// not in the list: the two largest pebble displacements together, or the largest and the
/// wall's, more than the skin (the test [`needs_rebuild_after_step`] makes, from the pebbles'
/// positions instead of the last step's maxima).
pub fn needs_rebuild(store: &ContactStore, pebbles: &PebbleSet, walls: &WallSet) -> bool {
    list_holds(store, pebbles, walls).is_none()
}

/// [`needs_rebuild`]'s test, with what it found: the largest and the second largest pebble
/// displacement since the list was built [m] where the list holds (bitwise what the body stage
/// finds after a step), `None` where it must be rebuilt.
pub fn list_holds(
    store: &ContactStore,
    pebbles: &PebbleSet,
    walls: &WallSet,
) -> Option<(Real, Real)> {
    let (pos, built) = (&pebbles.pos, &store.pos_at_build);
    if store.stale || built.len() != pos.len() {
        return None;
    }
    let (first, second) = two_largest_keeping_nan(pos, built, |p, b| (p - b).norm_squared());
    let (max_pebble, second) = (first.sqrt(), second.sqrt());
    let max_wall = max_wall_displacement(store, walls)?;
    holds(store.skin, max_pebble, second, max_wall).then_some((max_pebble, second))
}

/// Whether a list built with `skin` still holds every pair that can touch after the pebbles
/// moved by at most `largest` and `second` (two different pebbles) and the walls by
/// `wall` [m]: a pair of pebbles closes by at most the two largest displacements together, a
/// pebble and a wall by the largest and the wall's. Written so that a NaN asks for a rebuild.
fn holds(skin: Real, largest: Real, second: Real, wall: Real) -> bool {
    largest + second <= skin && largest + wall <= skin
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
/// with it the second largest (`second_pebble`, of another pebble): a pair of pebbles can have
/// closed by at most the two largest displacements together, so the list holds while they add
/// up to no more than the skin (less often rebuilt than on twice the largest, where one pebble
/// moves much more than the rest).
pub fn needs_rebuild_after_step(
    store: &ContactStore,
    walls: &WallSet,
    second_pebble: Real,
) -> bool {
    if store.stale || !store.max_displacement.is_finite() {
        return true;
    }
    let Some(max_wall) = max_wall_displacement(store, walls) else {
        return true;
    };
    !holds(store.skin, store.max_displacement, second_pebble, max_wall)
}

/// Memory that a rebuild reuses from the last one (the pipeline keeps it between rebuilds): the
/// grid's arrays, the pieces' rows, and the slot arrays of the list before the last, whose
/// pages are already in memory (a fresh megabyte would be faulted in page by page, sequentially,
/// at every rebuild).
#[derive(Debug, Default)]
pub struct RebuildScratch {
    cells: Vec<u32>,
    cell_start: Vec<u32>,
    fill: Vec<u32>,
    binned: Vec<Binned>,
    pieces: Vec<RowPiece>,
    pair_slots: Vec<PairSlot>,
    deferred: Vec<DeferredWork>,
    wall_slots: Vec<WallSlot>,
}

/// A pebble as the candidate search reads it, in cell order: a cell's neighbours lie in three
/// runs of this array (one per row of cells), read in order, not scattered over the pebbles.
#[derive(Debug, Clone, Copy, Default)]
struct Binned {
    pos: Vec2,
    radius: Real,
    index: u32,
    body: u32,
}

/// One parallel piece of a rebuild ([`ROW_CHUNK`] pebbles): each pebble's partners (ascending)
/// and wall elements (ascending), as row lengths and entries.
#[derive(Debug, Default)]
struct RowPiece {
    pair_counts: Vec<u32>,
    partners: Vec<u32>,
    wall_counts: Vec<u32>,
    elements: Vec<u32>,
    /// The search's buffer for one pebble.
    candidates: Vec<u32>,
}

/// Rebuilds the neighbour lists, carrying the contact histories over (with memory of its own;
/// see [`rebuild_with`]).
pub fn rebuild(store: &mut ContactStore, pebbles: &PebbleSet, walls: &WallSet) {
    rebuild_with(store, pebbles, walls, &mut RebuildScratch::default());
}

/// Rebuilds the neighbour lists, carrying the contact histories over, in `scratch`'s memory.
///
/// Two parallel passes over pieces of pebbles: the first finds each pebble's partners (j > i,
/// another body, within the radii and the skin, or still owing last step's work; not a
/// contact-bonded pair) and wall
/// elements; after the row starts are known, the second writes each piece's slots into its
/// part of the new list, with the histories of the old one (a merge of the old and the new row,
/// both ascending).
pub fn rebuild_with(
    store: &mut ContactStore,
    pebbles: &PebbleSet,
    walls: &WallSet,
    scratch: &mut RebuildScratch,
) {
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
    // Counting sort of the pebbles by cell (stable: ascending pebble index within a cell), into
    // the binned copies.
    let RebuildScratch {
        cells,
        cell_start,
        fill,
        binned,
        pieces,
        pair_slots: spare_pairs,
        deferred: spare_deferred,
        wall_slots: spare_walls,
    } = scratch;
    cells.clear();
    cells.par_extend(pebbles.pos.par_iter().with_min_len(2048).map(|p| {
        let (cx, cy) = cell_of(p);
        (cy * nx + cx) as u32
    }));
    cell_start.clear();
    cell_start.resize(nx * ny + 1, 0);
    for &c in cells.iter() {
        cell_start[c as usize + 1] += 1;
    }
    for c in 0..nx * ny {
        cell_start[c + 1] += cell_start[c];
    }
    fill.clone_from(cell_start);
    binned.clear();
    binned.resize(n, Binned::default());
    let (pos, radius, body) = (&pebbles.pos, &pebbles.radius, &pebbles.body);
    for (i, &c) in cells.iter().enumerate() {
        binned[fill[c as usize] as usize] = Binned {
            pos: pos[i],
            radius: radius[i],
            index: i as u32,
            body: body[i],
        };
        fill[c as usize] += 1;
    }

    // First pass: each piece's rows.
    let old_pairs = &store.pairs;
    let old_walls = &store.walls;
    let carry_deferred = !old_pairs.deferred.is_empty();
    // The pairs of the contact bonds: their bond is their contact while it holds (the work a
    // contact owed from its last step is not settled: a bond is installed between stages).
    let bonded = store.bonds.contact_bonded_pairs();
    // Pebble i's rows in the old lists (none for a pebble they did not have).
    let old_pair_row = |i: usize| {
        if i + 1 < old_pairs.start.len() {
            old_pairs.row(i)
        } else {
            0..0
        }
    };
    let old_wall_row = |i: usize| {
        if i + 1 < old_walls.start.len() {
            old_walls.row(i)
        } else {
            0..0
        }
    };
    let elements = &walls.elements;
    let (cells, cell_start, binned) = (&*cells, &*cell_start, &*binned);
    pieces.resize_with(n.div_ceil(ROW_CHUNK), RowPiece::default);
    pieces.par_iter_mut().enumerate().for_each(|(k, piece)| {
        let RowPiece {
            pair_counts,
            partners,
            wall_counts,
            elements: piece_elements,
            candidates,
        } = piece;
        pair_counts.clear();
        partners.clear();
        wall_counts.clear();
        piece_elements.clear();
        for i in k * ROW_CHUNK..((k + 1) * ROW_CHUNK).min(n) {
            let (p_i, r_i, body_i) = (pos[i], radius[i], body[i]);
            let c = cells[i] as usize;
            let (cx, cy) = (c % nx, c / nx);
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(nx - 1));
            // Every candidate is written, the count advanced only for a partner (no branch
            // on the test, which goes either way).
            let runs = cy.saturating_sub(1)..(cy + 2).min(ny);
            let most: usize = runs
                .clone()
                .map(|gy| (cell_start[gy * nx + x1 + 1] - cell_start[gy * nx + x0]) as usize)
                .sum();
            candidates.clear();
            candidates.resize(most + 1, 0);
            let mut found = 0;
            for gy in runs {
                let run = cell_start[gy * nx + x0] as usize..cell_start[gy * nx + x1 + 1] as usize;
                for b in &binned[run] {
                    let reach = r_i + b.radius + skin;
                    let partner = b.index as usize > i
                        && b.body != body_i
                        && (b.pos - p_i).norm_squared() < reach * reach;
                    candidates[found] = b.index;
                    found += usize::from(partner);
                }
            }
            candidates.truncate(found);
            let old_row = old_pair_row(i);
            // Keep pairs whose last step's work is still to be settled (they touched in the
            // last step and may have moved apart by more than the skin since).
            if carry_deferred {
                for s in old_row {
                    if old_pairs.deferred[s].active {
                        candidates.push(old_pairs.slots[s].other);
                    }
                }
            }
            candidates.sort_unstable();
            candidates.dedup();
            if !bonded.is_empty() {
                candidates.retain(|&j| bonded.binary_search(&(i as u32, j)).is_err());
            }
            pair_counts.push(candidates.len() as u32);
            partners.extend_from_slice(candidates);

            // Wall elements within r + skin of the pebble (either side), or still owing last
            // step's work.
            let old_row = old_wall_row(i);
            let before = piece_elements.len();
            for (e, element) in elements.iter().enumerate() {
                let pending = old_row.clone().any(|s| {
                    let slot = &old_walls.slots[s];
                    slot.element as usize == e && slot.deferred.active
                });
                if pending || element_distance(element, p_i) < r_i + skin {
                    piece_elements.push(e as u32);
                }
            }
            wall_counts.push((piece_elements.len() - before) as u32);
        }
    });

    // Row starts, and each piece's share of the slots.
    let row_starts = |count: &dyn Fn(&RowPiece) -> &[u32]| -> Vec<u32> {
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        for piece in pieces.iter() {
            for &c in count(piece) {
                start.push(start[start.len() - 1] + c);
            }
        }
        start
    };
    let start = row_starts(&|p| &p.pair_counts);
    let wall_start = row_starts(&|p| &p.wall_counts);
    let piece_ends = |start: &[u32]| -> Vec<usize> {
        (1..=pieces.len())
            .map(|k| start[(k * ROW_CHUNK).min(n)] as usize)
            .collect()
    };
    let (pair_ends, wall_ends) = (piece_ends(&start), piece_ends(&wall_start));

    // Second pass: the slots, with the histories carried over, into the spares (cleared in
    // parallel: a megabyte).
    let mut slots: Vec<PairSlot> = reuse(spare_pairs, start[n] as usize);
    let mut deferred: Vec<DeferredWork> = reuse(
        spare_deferred,
        if carry_deferred { start[n] as usize } else { 0 },
    );
    let mut wall_slots: Vec<WallSlot> = reuse(spare_walls, wall_start[n] as usize);
    let no_deferred = vec![0; pieces.len()];
    let work: Vec<_> = split_at_ends(&mut slots, &pair_ends)
        .into_iter()
        .zip(split_at_ends(
            &mut deferred,
            if carry_deferred {
                &pair_ends
            } else {
                &no_deferred
            },
        ))
        .zip(split_at_ends(&mut wall_slots, &wall_ends))
        .collect();
    let pieces = &*pieces;
    work.into_par_iter()
        .enumerate()
        .for_each(|(k, ((slots, deferred), wall_slots))| {
            let piece = &pieces[k];
            let (mut next_pair, mut next_wall) = (0, 0);
            for (row, i) in (k * ROW_CHUNK..((k + 1) * ROW_CHUNK).min(n)).enumerate() {
                let old_row = old_pair_row(i);
                let count = piece.pair_counts[row] as usize;
                let mut a = old_row.start;
                for _ in 0..count {
                    let j = piece.partners[next_pair];
                    while a < old_row.end && old_pairs.slots[a].other < j {
                        a += 1;
                    }
                    let old = (a < old_row.end && old_pairs.slots[a].other == j).then_some(a);
                    slots[next_pair] = PairSlot {
                        other: j,
                        owner: i as u32,
                        history: old.map_or_else(Default::default, |a| old_pairs.slots[a].history),
                        ..Default::default()
                    };
                    if carry_deferred {
                        // The pending work (energy tracking) moves with the history.
                        deferred[next_pair] =
                            old.map_or_else(Default::default, |a| old_pairs.deferred[a]);
                    }
                    next_pair += 1;
                }
                let old_row = old_wall_row(i);
                for _ in 0..piece.wall_counts[row] {
                    let e = piece.elements[next_wall];
                    let mut slot = WallSlot {
                        element: e,
                        owner: i as u32,
                        ..Default::default()
                    };
                    if let Some(s) = old_row.clone().find(|&s| old_walls.slots[s].element == e) {
                        let from = &old_walls.slots[s];
                        slot.history = from.history;
                        slot.deferred = from.deferred;
                        slot.normal = from.normal;
                    }
                    wall_slots[next_wall] = slot;
                    next_wall += 1;
                }
            }
        });

    // The old list's slot arrays become the spares of the next rebuild.
    let old = std::mem::replace(
        &mut store.pairs,
        PairList {
            start,
            slots,
            deferred,
            ..PairList::default()
        },
    );
    (*spare_pairs, *spare_deferred) = (old.slots, old.deferred);
    store.pairs.build_lower(n);
    store.walls.start = wall_start;
    *spare_walls = std::mem::replace(&mut store.walls.slots, wall_slots);

    store.pos_at_build.clone_from(&pebbles.pos);
    store.max_displacement = 0.0;
    store.wall_pose_at_build = walls.bodies.iter().map(|b| (b.pos, b.angle)).collect();
    store.rebuilds += 1;
    store.stale = false;
}

/// `spare`'s memory as a vector of `len` default values, written in parallel.
fn reuse<T: Default + Clone + Send + Sync>(spare: &mut Vec<T>, len: usize) -> Vec<T> {
    let mut v = std::mem::take(spare);
    v.clear();
    v.par_extend(rayon::iter::repeat_n(T::default(), len));
    v
}
