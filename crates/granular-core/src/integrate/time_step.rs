//! PFC's critical time-step estimate (thesis Eq. B.59-B.65): per degree of freedom
//! t_crit = sqrt(m / k_tran), sqrt(I / k_rot), with k_11 = (Kn - Ks) n1^2 + Ks,
//! k_22 = (Kn - Ks) n2^2 + Ks and k_rot = Kn (r x n)^2 + Ks (r x t)^2 summed over the body's
//! contacts; a body with no contact is given the stiffness of one contact with its stiffest
//! partner, so that the estimate also holds for the first impact. Strong dashpots shorten it
//! further ([`dashpot_factor`]).

use crate::body::Particles;
use crate::contact::ContactStore;
use crate::contact::{ContactGeometry, MaterialTable};
use crate::math::{cross, perp, Real, Vec2};
use crate::narrow_phase::wall_hit;
use crate::wall::WallSet;

#[derive(Clone, Copy, Default)]
struct Stiffness {
    kx: Real,
    ky: Real,
    krot: Real,
}

fn add(s: &mut Stiffness, kn: Real, ks: Real, n: Vec2, arm: Vec2) {
    s.kx += (kn - ks) * n.x * n.x + ks;
    s.ky += (kn - ks) * n.y * n.y + ks;
    let t = perp(n);
    s.krot += kn * cross(arm, n).powi(2) + ks * cross(arm, t).powi(2);
}

/// Stiffness of a single contact of a disk of radius r with a partner of the given pair
/// parameters (Hertz: at an overlap of 1 % of r).
fn single_contact(materials: &MaterialTable, a: u32, b: u32, r: Real) -> (Real, Real) {
    let p = materials.pair(a, b);
    let g = ContactGeometry {
        overlap: 0.01 * r,
        hertz_radius: r,
    };
    let normal = p.law.normal(p, &g);
    let ks = p.law.shear_stiffness(p, &g, normal.force);
    (normal.tangent_stiffness, ks)
}

/// How much the dashpots shorten the stable step, at most 1. A spring-dashpot of damping
/// ratio beta, integrated by the central difference, is stable up to
/// (2 / omega) (sqrt(1 + beta^2) - beta) (Belytschko & Hughes); PFC's per-body estimate
/// sqrt(m / k) is 2 / omega with a margin of 2 against a wall (omega^2 = k / m) and of sqrt 2
/// between equal bodies (omega^2 = 2 k / m). The margin covers beta up to 0.75 and 0.35; a
/// stiffer dashpot (issue 18: beta = 50 was stepped at the undamped estimate, blew up and was
/// reported complete) scales the estimate down by margin (sqrt(1 + beta^2) - beta).
pub fn dashpot_factor(materials: &MaterialTable) -> Real {
    let n = materials.len() as u32;
    let mut factor: Real = 1.0;
    for a in 0..n {
        for b in a..n {
            let rigid = [a, b].map(|m| materials.materials[m as usize].rigid);
            if rigid[0] && rigid[1] {
                continue;
            }
            let margin: Real = if rigid[0] || rigid[1] {
                2.0
            } else {
                Real::sqrt(2.0)
            };
            let p = materials.pair(a, b);
            for beta in [p.normal_damping, p.shear_damping] {
                factor = factor.min(margin * ((1.0 + beta * beta).sqrt() - beta));
            }
        }
    }
    factor
}

/// The critical time step of the current configuration (without safety factor) [s];
/// infinite when there are no particles.
pub fn critical_time_step(
    particles: &Particles,
    materials: &MaterialTable,
    walls: &WallSet,
    store: &ContactStore,
) -> Real {
    let pebbles = &particles.pebbles;
    let bodies = &particles.bodies;
    let mut k = vec![Stiffness::default(); bodies.len()];
    let mut touching = vec![false; bodies.len()];
    for i in 0..pebbles.len() {
        let bi = pebbles.body[i] as usize;
        for s in store.pairs.row(i) {
            let j = store.pairs.slots[s].other as usize;
            let bj = pebbles.body[j] as usize;
            let d = pebbles.pos[i] - pebbles.pos[j];
            let rsum = pebbles.radius[i] + pebbles.radius[j];
            let dist = d.norm();
            if dist >= rsum || dist == 0.0 {
                continue;
            }
            let n = d / dist;
            let p = materials.pair(pebbles.material[i], pebbles.material[j]);
            let g = ContactGeometry {
                overlap: rsum - dist,
                hertz_radius: 2.0 * pebbles.radius[i] * pebbles.radius[j] / rsum,
            };
            let normal = p.law.normal(p, &g);
            let ks = p.law.shear_stiffness(p, &g, normal.force);
            let point = pebbles.pos[i] - n * (pebbles.radius[i] - 0.5 * g.overlap);
            add(
                &mut k[bi],
                normal.tangent_stiffness,
                ks,
                n,
                point - bodies.pos[bi],
            );
            add(
                &mut k[bj],
                normal.tangent_stiffness,
                ks,
                n,
                point - bodies.pos[bj],
            );
            touching[bi] = true;
            touching[bj] = true;
        }
        for s in store.walls.row(i) {
            let slot = &store.walls.slots[s];
            let e = slot.element as usize;
            let Some(hit) = wall_hit(&walls.elements, e, pebbles.pos[i], pebbles.radius[i]) else {
                continue;
            };
            let p = materials.pair(pebbles.material[i], walls.elements[e].material);
            let g = ContactGeometry {
                overlap: pebbles.radius[i] - hit.distance,
                hertz_radius: pebbles.radius[i],
            };
            let normal = p.law.normal(p, &g);
            let ks = p.law.shear_stiffness(p, &g, normal.force);
            let point = pebbles.pos[i] - hit.normal * (pebbles.radius[i] - 0.5 * g.overlap);
            add(
                &mut k[bi],
                normal.tangent_stiffness,
                ks,
                hit.normal,
                point - bodies.pos[bi],
            );
            touching[bi] = true;
        }
    }
    // The stiffest single contact each material can make (with any material, walls included).
    let n_mat = materials.len() as u32;
    let mut dt: Real = Real::INFINITY;
    for b in 0..bodies.len() {
        let mut s = k[b];
        for p in bodies.pebbles(b) {
            let r = pebbles.radius[p];
            let mut kn_max: Real = 0.0;
            let mut ks_max: Real = 0.0;
            for other in 0..n_mat {
                let (kn, ks) = single_contact(materials, pebbles.material[p], other, r);
                kn_max = kn_max.max(kn);
                ks_max = ks_max.max(ks);
            }
            // A single disk turns against the shear spring at arm r; a clump's pebble may load
            // either spring at up to its full distance from the centre of mass plus r.
            let offset = (pebbles.pos[p] - bodies.pos[b]).norm();
            let krot = if offset == 0.0 {
                ks_max * r * r
            } else {
                kn_max.max(ks_max) * (offset + r).powi(2)
            };
            let single = Stiffness {
                kx: kn_max.max(ks_max),
                ky: kn_max.max(ks_max),
                krot,
            };
            if !touching[b] {
                s = single;
            } else {
                s.kx = s.kx.max(single.kx);
                s.ky = s.ky.max(single.ky);
                s.krot = s.krot.max(single.krot);
            }
        }
        let m = bodies.mass[b];
        let inertia = bodies.inertia[b];
        for (mass, stiffness) in [(m, s.kx), (m, s.ky), (inertia, s.krot)] {
            if stiffness > 0.0 {
                dt = dt.min((mass / stiffness).sqrt());
            }
        }
    }
    dt * dashpot_factor(materials)
}
