//! Region measurements: porosity, coordination number, average stress.

use super::area::{disk_circle_overlap, disk_rect_overlap};
use crate::math::{Real, Vec2};
use crate::state::State;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A measurement region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Region {
    /// Axis-aligned rectangle.
    Rect {
        /// Lower-left corner.
        lo: Vec2,
        /// Upper-right corner.
        hi: Vec2,
    },
    /// Circle (PFC's measurement circle).
    Circle {
        /// Centre.
        centre: Vec2,
        /// Radius.
        radius: Real,
    },
}

impl Region {
    /// Area [m^2].
    pub fn area(&self) -> Real {
        match *self {
            Region::Rect { lo, hi } => (hi.x - lo.x) * (hi.y - lo.y),
            Region::Circle { radius, .. } => PI * radius * radius,
        }
    }
    /// Whether a point is inside.
    pub fn contains(&self, p: Vec2) -> bool {
        match *self {
            Region::Rect { lo, hi } => p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y,
            Region::Circle { centre, radius } => (p - centre).norm_squared() <= radius * radius,
        }
    }
    /// Exact area of a disk inside the region.
    pub fn disk_overlap(&self, c: Vec2, r: Real) -> Real {
        match *self {
            Region::Rect { lo, hi } => disk_rect_overlap(c, r, lo, hi),
            Region::Circle { centre, radius } => disk_circle_overlap(c, r, centre, radius),
        }
    }
    /// Whether a disk lies entirely inside (or entirely outside: `Some(false)`).
    fn classify(&self, c: Vec2, r: Real) -> Option<bool> {
        match *self {
            Region::Rect { lo, hi } => {
                if c.x - r >= lo.x && c.x + r <= hi.x && c.y - r >= lo.y && c.y + r <= hi.y {
                    Some(true)
                } else if c.x + r <= lo.x || c.x - r >= hi.x || c.y + r <= lo.y || c.y - r >= hi.y {
                    Some(false)
                } else {
                    None
                }
            }
            Region::Circle { centre, radius } => {
                let d = (c - centre).norm();
                if d + r <= radius {
                    Some(true)
                } else if d >= r + radius {
                    Some(false)
                } else {
                    None
                }
            }
        }
    }
    /// Area of the lens of two disks inside the region: exact when the lens is wholly in or out,
    /// otherwise integrated over 512 strips in which each chord is clipped exactly.
    fn lens_overlap(&self, c1: Vec2, r1: Real, c2: Vec2, r2: Real) -> Real {
        let lens = disk_circle_overlap(c1, r1, c2, r2);
        if lens == 0.0 {
            return 0.0;
        }
        match (self.classify(c1, r1), self.classify(c2, r2)) {
            (Some(true), _) | (_, Some(true)) => return lens,
            (Some(false), _) | (_, Some(false)) => return 0.0,
            _ => {}
        }
        let x0 = (c1.x - r1).max(c2.x - r2);
        let x1 = (c1.x + r1).min(c2.x + r2);
        let strips = 512;
        let h = (x1 - x0) / strips as Real;
        let mut area = 0.0;
        for k in 0..strips {
            let x = x0 + (k as Real + 0.5) * h;
            let chord = |c: Vec2, r: Real| {
                let s = (r * r - (x - c.x).powi(2)).max(0.0).sqrt();
                (c.y - s, c.y + s)
            };
            let (a0, a1) = chord(c1, r1);
            let (b0, b1) = chord(c2, r2);
            let (mut y0, mut y1) = (a0.max(b0), a1.min(b1));
            match *self {
                Region::Rect { lo, hi } => {
                    if x < lo.x || x > hi.x {
                        continue;
                    }
                    y0 = y0.max(lo.y);
                    y1 = y1.min(hi.y);
                }
                Region::Circle { centre, radius } => {
                    let s = (radius * radius - (x - centre.x).powi(2)).max(0.0).sqrt();
                    y0 = y0.max(centre.y - s);
                    y1 = y1.min(centre.y + s);
                }
            }
            area += (y1 - y0).max(0.0) * h;
        }
        area
    }
}

/// Porosity n = 1 - (solid area in the region) / (region area). Single disks are exact; a clump
/// counts the union of its pebbles (inclusion-exclusion over pebble pairs, exact for clumps in
/// which no point lies in three pebbles, such as the two-disk grains of the thesis).
pub fn porosity(state: &State, region: &Region) -> Real {
    let b = &state.particles.bodies;
    let p = &state.particles.pebbles;
    let mut solid = 0.0;
    for body in 0..b.len() {
        let range = b.pebbles(body);
        for k in range.clone() {
            solid += region.disk_overlap(p.pos[k], p.radius[k]);
            for l in k + 1..range.end {
                solid -= region.lens_overlap(p.pos[k], p.radius[k], p.pos[l], p.radius[l]);
            }
        }
    }
    1.0 - solid / region.area()
}

/// Coordination numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordination {
    /// Mean number of contacts per body (clump), particle-particle and particle-wall; several
    /// pebble contacts between the same two bodies count once.
    pub per_body: Real,
    /// Mean number of pebble contacts per body (PFC's count for clumps: every ball-ball and
    /// ball-wall contact of the clump's pebbles; the thesis's 5.7-6.2 for corn).
    pub per_body_all_contacts: Real,
    /// Mean per body over the bodies with at least two contacts (rattlers left out).
    pub per_body_without_rattlers: Real,
    /// Mean number of contacts per pebble.
    pub per_pebble: Real,
}

/// Coordination number of the bodies whose centre lies in `region` (all bodies for `None`).
/// Several pebble contacts between the same two bodies count as one contact.
pub fn coordination_number(state: &State, region: Option<&Region>) -> Coordination {
    let b = &state.particles.bodies;
    let p = &state.particles.pebbles;
    let c = &state.contacts;
    let mut partners: Vec<Vec<u64>> = vec![Vec::new(); b.len()];
    let mut pebble_count = vec![0u32; p.len()];
    for i in 0..p.len() {
        for s in c.pairs.row(i) {
            let slot = &c.pairs.slots[s];
            let j = slot.other as usize;
            let d = p.pos[i] - p.pos[j];
            if d.norm() < p.radius[i] + p.radius[j] {
                pebble_count[i] += 1;
                pebble_count[j] += 1;
                let (bi, bj) = (p.body[i] as usize, p.body[j] as usize);
                partners[bi].push(bj as u64);
                partners[bj].push(bi as u64);
            }
        }
        for s in c.walls.row(i) {
            let slot = &c.walls.slots[s];
            if slot.normal_stiffness > 0.0 {
                pebble_count[i] += 1;
                partners[p.body[i] as usize].push(u64::MAX - slot.element as u64);
            }
        }
    }
    let (mut n_bodies, mut total, mut n_active, mut total_active) =
        (0usize, 0usize, 0usize, 0usize);
    let (mut n_pebbles, mut total_pebbles, mut total_all) = (0usize, 0usize, 0usize);
    for body in 0..b.len() {
        if let Some(r) = region {
            if !r.contains(b.pos[body]) {
                continue;
            }
        }
        let list = &mut partners[body];
        list.sort_unstable();
        list.dedup();
        n_bodies += 1;
        total += list.len();
        if list.len() >= 2 {
            n_active += 1;
            total_active += list.len();
        }
        for k in b.pebbles(body) {
            n_pebbles += 1;
            total_pebbles += pebble_count[k] as usize;
            total_all += pebble_count[k] as usize;
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as Real / b as Real };
    Coordination {
        per_body: ratio(total, n_bodies),
        per_body_all_contacts: ratio(total_all, n_bodies),
        per_body_without_rattlers: ratio(total_active, n_active),
        per_pebble: ratio(total_pebbles, n_pebbles),
    }
}

/// Average stress tensor [[sxx, sxy], [syx, syy]] in a region [Pa], from the bodies whose centre
/// lies in it: sigma = (1 / V) sum_bodies sum_contacts (x_c - x_b) (x) F_c, V = area x thickness.
/// PFC's sign convention: compression negative. The tensor is symmetrised.
pub fn average_stress(state: &State, region: &Region) -> [[Real; 2]; 2] {
    let b = &state.particles.bodies;
    let p = &state.particles.pebbles;
    let c = &state.contacts;
    let mut s = [[0.0; 2]; 2];
    let mut add = |arm: Vec2, f: Vec2| {
        s[0][0] += arm.x * f.x;
        s[0][1] += arm.x * f.y;
        s[1][0] += arm.y * f.x;
        s[1][1] += arm.y * f.y;
    };
    for i in 0..p.len() {
        let bi = p.body[i] as usize;
        let in_i = region.contains(b.pos[bi]);
        for sl in c.pairs.row(i) {
            let slot = &c.pairs.slots[sl];
            if slot.force == Vec2::zeros() {
                continue;
            }
            let j = slot.other as usize;
            let bj = p.body[j] as usize;
            let d = p.pos[i] - p.pos[j];
            let dist = d.norm();
            let overlap = p.radius[i] + p.radius[j] - dist;
            let point = p.pos[i] - d / dist * (p.radius[i] - 0.5 * overlap);
            if in_i {
                add(point - b.pos[bi], slot.force);
            }
            if region.contains(b.pos[bj]) {
                add(point - b.pos[bj], -slot.force);
            }
        }
        if in_i {
            for sl in c.walls.row(i) {
                let slot = &c.walls.slots[sl];
                if slot.normal_stiffness > 0.0 {
                    add(slot.point - b.pos[bi], slot.force);
                }
            }
        }
    }
    let v = region.area() * state.params.mass_model.thickness();
    let off = 0.5 * (s[0][1] + s[1][0]) / v;
    [[s[0][0] / v, off], [off, s[1][1] / v]]
}
