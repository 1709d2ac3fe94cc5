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

fn add(s: &mut Stiffness, kn: Real, ks: Real, kr: Real, n: Vec2, arm: Vec2) {
    s.kx += (kn - ks) * n.x * n.x + ks;
    s.ky += (kn - ks) * n.y * n.y + ks;
    let t = perp(n);
    s.krot += kn * cross(arm, n).powi(2) + ks * cross(arm, t).powi(2) + kr;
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
    dashpot_factor_with(
        materials,
        |rigid_partner| if rigid_partner { 2.0 } else { Real::sqrt(2.0) },
    )
}

/// The exact factor by which the dashpots shorten a step that is itself the stability limit:
/// min over the pairs of (sqrt(1 + beta^2) - beta), at most 1.
fn exact_dashpot_factor(materials: &MaterialTable) -> Real {
    dashpot_factor_with(materials, |_| 1.0)
}

/// min over the pairs (not both rigid) of margin (sqrt(1 + beta^2) - beta), at most 1; the
/// margin depends on whether one side of the pair is rigid.
fn dashpot_factor_with(materials: &MaterialTable, margin: impl Fn(bool) -> Real) -> Real {
    let n = materials.len() as u32;
    let mut factor: Real = 1.0;
    for a in 0..n {
        for b in a..n {
            let rigid = [a, b].map(|m| materials.materials[m as usize].rigid);
            if rigid[0] && rigid[1] {
                continue;
            }
            let margin = margin(rigid[0] || rigid[1]);
            let p = materials.pair(a, b);
            for beta in [p.normal_damping, p.shear_damping] {
                factor = factor.min(margin * ((1.0 + beta * beta).sqrt() - beta));
            }
        }
    }
    factor
}

/// One contact of a body, as the estimates see it: the normal and shear stiffness, the unit
/// normal, the lever arm (contact point minus the body's centre of mass) and whether the
/// partner is another body (else a wall).
struct BodyContact {
    body: usize,
    kn: Real,
    ks: Real,
    n: Vec2,
    arm: Vec2,
    partner_is_body: bool,
    /// A rotational spring of its own (a parallel bond's bending stiffness kn_b I) [N m / rad].
    kr: Real,
}

/// Calls `visit` for both bodies of every touching pair slot and for the body of every touching
/// wall slot, with the tangent stiffness of the contact's law at its overlap.
fn for_each_contact(
    particles: &Particles,
    materials: &MaterialTable,
    walls: &WallSet,
    store: &ContactStore,
    mut visit: impl FnMut(BodyContact),
) {
    let pebbles = &particles.pebbles;
    let bodies = &particles.bodies;
    // A list not built yet (a state never stepped, e.g. bonded before its first step) has no
    // contacts to visit.
    let built = store.pairs.start.len() == pebbles.len() + 1
        && store.walls.start.len() == pebbles.len() + 1;
    for i in (0..pebbles.len()).filter(|_| built) {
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
            for b in [bi, bj] {
                visit(BodyContact {
                    body: b,
                    kn: normal.tangent_stiffness,
                    ks,
                    n,
                    arm: point - bodies.pos[b],
                    partner_is_body: true,
                    kr: 0.0,
                });
            }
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
            visit(BodyContact {
                body: bi,
                kn: normal.tangent_stiffness,
                ks,
                n: hit.normal,
                arm: point - bodies.pos[bi],
                partner_is_body: false,
                kr: 0.0,
            });
        }
    }
    // The bonds, stretched or not: a contact bond's springs are its pair's, a parallel bond's
    // kn_b A, ks_b A and kn_b I.
    for bond in &store.bonds.bonds {
        let (i, j) = (bond.i as usize, bond.j as usize);
        let d = pebbles.pos[i] - pebbles.pos[j];
        let dist = d.norm();
        if dist == 0.0 {
            continue;
        }
        let n = d / dist;
        let overlap = pebbles.radius[i] + pebbles.radius[j] - dist;
        let point = pebbles.pos[i] - n * (pebbles.radius[i] - 0.5 * overlap);
        let (kn, ks, kr) = bond.model.springs();
        for b in [pebbles.body[i] as usize, pebbles.body[j] as usize] {
            visit(BodyContact {
                body: b,
                kn,
                ks,
                n,
                arm: point - bodies.pos[b],
                partner_is_body: true,
                kr,
            });
        }
    }
}

/// The stiffest single contact pebble `p` can make (with any material, walls included), and
/// its largest lever arm about its body's centre of mass: its distance from it plus its radius.
fn stiffest_single_contact(
    particles: &Particles,
    materials: &MaterialTable,
    b: usize,
    p: usize,
) -> (Real, Real, Real) {
    let pebbles = &particles.pebbles;
    let r = pebbles.radius[p];
    let mut kn_max: Real = 0.0;
    let mut ks_max: Real = 0.0;
    for other in 0..materials.len() as u32 {
        let (kn, ks) = single_contact(materials, pebbles.material[p], other, r);
        kn_max = kn_max.max(kn);
        ks_max = ks_max.max(ks);
    }
    let offset = (pebbles.pos[p] - particles.bodies.pos[b]).norm();
    (kn_max, ks_max, offset)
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
    for_each_contact(particles, materials, walls, store, |c| {
        add(&mut k[c.body], c.kn, c.ks, c.kr, c.n, c.arm);
        touching[c.body] = true;
    });
    let mut dt: Real = Real::INFINITY;
    for b in 0..bodies.len() {
        let mut s = k[b];
        for p in bodies.pebbles(b) {
            let r = pebbles.radius[p];
            let (kn_max, ks_max, offset) = stiffest_single_contact(particles, materials, b, p);
            // A single disk turns against the shear spring at arm r; a clump's pebble may load
            // either spring at up to its full distance from the centre of mass plus r.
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

/// The coupled bound on the critical time step (without safety factor) [s]: 2 / omega_max of
/// the whole system's linearised contact stiffness, bounded from above body by body, so that a
/// step below it is stable (for the central difference, undamped) and not only by PFC's rule.
///
/// A contact between bodies i and j with generalised directions g_i = (d, arm_i x d) (d the
/// normal and the tangent, stiffness k_d) stores the energy 1/2 k_d (g_i . u_i - g_j . u_j)^2;
/// since (a - b)(a - b)^T <= 2 (a a^T + b b^T), the system's stiffness K is at most the block
/// diagonal of D_i = sum over i's contacts of c k_d g_i g_i^T (c = 2 against a body, 1 against
/// a wall), and omega_max^2 <= max over bodies of the largest eigenvalue of M_i^-1/2 D_i
/// M_i^-1/2 (M_i = diag(m, m, I)): the translations and the rotation coupled, as a clump's
/// contacts couple them. The bound is exact for a disk on a wall (omega^2 = k / m) and for two
/// equal disks (2 k / m); it is sqrt 2 above PFC's sqrt(m / k) where a body's degrees of
/// freedom do not couple. A body without contacts is given its stiffest single contact, at
/// its pebbles' largest arm, against a body, as PFC's estimate does (the first impact); dashpots
/// shorten it by (sqrt(1 + beta^2) - beta), the exact factor (Belytschko & Hughes), without the
/// margins PFC's estimate has.
pub fn coupled_critical_time_step(
    particles: &Particles,
    materials: &MaterialTable,
    walls: &WallSet,
    store: &ContactStore,
) -> Real {
    let bodies = &particles.bodies;
    let mut d = vec![nalgebra::Matrix3::<Real>::zeros(); bodies.len()];
    let mut touching = vec![false; bodies.len()];
    for_each_contact(particles, materials, walls, store, |c| {
        let weight = if c.partner_is_body { 2.0 } else { 1.0 };
        for (k, dir) in [(c.kn, c.n), (c.ks, perp(c.n))] {
            let g = nalgebra::Vector3::new(dir.x, dir.y, cross(c.arm, dir));
            d[c.body] += (weight * k) * g * g.transpose();
        }
        d[c.body][(2, 2)] += weight * c.kr;
        touching[c.body] = true;
    });
    // Body by body in parallel (3 x 3 eigenvalues: on one thread 3 % of a corn bed's step); the
    // largest of the bodies' values is the same whatever order they are compared in.
    use rayon::prelude::*;
    let omega_squared = (0..bodies.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|b| {
            let (m, inertia) = (bodies.mass[b], bodies.inertia[b]);
            // The stiffest single contact against a body (k g g^T, |g|^2 in the mass metric
            // 1 / m + arm^2 / I): a clump's pebble may load either spring at up to its distance
            // from the centre of mass plus its radius; a centred disk turns only against the
            // shear spring, at arm r.
            let mut single: Real = 0.0;
            for p in bodies.pebbles(b) {
                let r = particles.pebbles.radius[p];
                let (kn, ks, offset) = stiffest_single_contact(particles, materials, b, p);
                let per_inertia = |arm: Real| {
                    if inertia > 0.0 {
                        arm * arm / inertia
                    } else {
                        0.0
                    }
                };
                let lambda = if offset == 0.0 {
                    (kn / m).max(ks * (1.0 / m + per_inertia(r)))
                } else {
                    kn.max(ks) * (1.0 / m + per_inertia(offset + r))
                };
                single = single.max(2.0 * lambda);
            }
            let lambda = if touching[b] {
                let s = nalgebra::Vector3::new(m, m, inertia).map(|x| {
                    if x > 0.0 {
                        1.0 / x.sqrt()
                    } else {
                        0.0
                    }
                });
                let scaled = nalgebra::Matrix3::from_diagonal(&s)
                    * d[b]
                    * nalgebra::Matrix3::from_diagonal(&s);
                scaled.symmetric_eigenvalues().max()
            } else {
                0.0
            };
            lambda.max(single)
        })
        .reduce(|| 0.0, Real::max);
    if omega_squared > 0.0 {
        2.0 / omega_squared.sqrt() * exact_dashpot_factor(materials)
    } else {
        Real::INFINITY
    }
}
