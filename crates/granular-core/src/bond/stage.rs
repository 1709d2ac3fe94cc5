//! The bond stage of a step: every bond's response from the kinematics before the step (as the
//! contacts' force stage reads them), then its force and moment summed onto its two bodies in
//! bond order - no float accumulated in thread-arrival order, so the sums are bitwise the same
//! for any number of threads. The body stage adds them to the contact forces. Broken bonds
//! leave the set and their breaks go to its log.

use super::law::{bond_response, BondKinematics, BondStrain};
use super::set::{BondBreak, BondSet};
use crate::body::Particles;
use crate::forces::PairFrame;
use crate::math::{cross, Real, Vec2};
use rayon::prelude::*;

/// What the bonds did this step.
#[derive(Debug, Default)]
pub(crate) struct BondLoads {
    /// Force of the bonds on each body [N] (empty without bonds).
    pub force: Vec<Vec2>,
    /// Their moment on each body about its centre of mass [N m].
    pub torque: Vec<Real>,
    /// The energy the bonds store after this step [J].
    pub strain: BondStrain,
    /// The strain energy set free by this step's breaks [J].
    pub released: Real,
    /// Whether a contact bond broke (its pair returns to the contact list).
    pub contact_bond_broke: bool,
}

/// One bond's part: force on i, moments on the two bodies, and what it stored or set free.
struct BondPart {
    force: Vec2,
    torque_i: Real,
    torque_j: Real,
    strain: BondStrain,
    released: Real,
    point: Vec2,
    broken: Option<super::law::BreakMode>,
}

/// Steps every bond (see the module notes); `time` is the time at the start of the step.
pub(crate) fn bond_stage(
    set: &mut BondSet,
    particles: &Particles,
    dt: Real,
    time: Real,
    loads: &mut BondLoads,
) {
    let (p, b) = (&particles.pebbles, &particles.bodies);
    loads.force.clear();
    loads.torque.clear();
    loads.strain = BondStrain::default();
    loads.released = 0.0;
    loads.contact_bond_broke = false;
    if set.bonds.is_empty() {
        return;
    }
    let parts: Vec<BondPart> = set
        .bonds
        .par_iter_mut()
        .with_min_len(512)
        .map(|bond| {
            let (i, j) = (bond.i as usize, bond.j as usize);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let d = p.pos[i] - p.pos[j];
            let frame = PairFrame::new(
                d,
                d.norm_squared(),
                ri + rj,
                ri,
                rj,
                p.vel[i],
                p.omega[i],
                p.vel[j],
                p.omega[j],
            );
            let k = BondKinematics {
                overlap: frame.overlap,
                normal_velocity: frame.v_rel.dot(&frame.n),
                tangential_velocity: frame.v_rel.dot(&frame.t),
                relative_spin: p.omega[i] - p.omega[j],
                dt,
            };
            let r = bond_response(&bond.model, &k, &bond.force);
            bond.force = r.force;
            let force = frame.n * r.applied.normal + frame.t * r.applied.shear;
            let point = p.pos[i] + frame.arm_i;
            let (bi, bj) = (p.body[i] as usize, p.body[j] as usize);
            BondPart {
                force,
                torque_i: cross(point - b.pos[bi], force) + r.applied.moment,
                torque_j: cross(point - b.pos[bj], -force) - r.applied.moment,
                strain: r.strain,
                released: r.released,
                point,
                broken: r.broken,
            }
        })
        .collect();
    loads.force.resize(b.len(), Vec2::zeros());
    loads.torque.resize(b.len(), 0.0);
    let mut any_broken = false;
    for (bond, part) in set.bonds.iter().zip(&parts) {
        let (bi, bj) = (
            p.body[bond.i as usize] as usize,
            p.body[bond.j as usize] as usize,
        );
        loads.force[bi] += part.force;
        loads.force[bj] -= part.force;
        loads.torque[bi] += part.torque_i;
        loads.torque[bj] += part.torque_j;
        loads.strain = loads.strain + part.strain;
        if let Some(mode) = part.broken {
            any_broken = true;
            loads.released += part.released;
            loads.contact_bond_broke |= bond.is_contact_bond();
            set.breaks.push(BondBreak {
                time: time + dt,
                position: part.point,
                mode,
                parallel: !bond.is_contact_bond(),
                bodies: [b.id[bi], b.id[bj]],
                energy: part.released,
            });
        }
    }
    if any_broken {
        let mut k = 0;
        set.bonds.retain(|_| {
            k += 1;
            parts[k - 1].broken.is_none()
        });
    }
}
