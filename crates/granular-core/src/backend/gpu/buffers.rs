//! The device buffers' contents on the host: a [`State`] packed into the record layouts of
//! `kernels/common.wgsl` (one array per binding, in binding order) and unpacked back.

use super::kernels::WG;
use crate::bond::{section, BondBreak, BondForce, BondKind, BondModel, BreakMode};
use crate::contact::store::{PairSlot, WallSlot};
use crate::contact::{ContactHistory, DeferredWork};
use crate::error::{GranularError, Result};
use crate::math::{Real, Vec2};
use crate::state::State;
use crate::wall::{DofMode, Shape, VelocityProfile};

// Binding indices (common.wgsl).
pub(super) const SIM: usize = 0;
pub(super) const SIMU: usize = 1;
pub(super) const FLAGS: usize = 2;
pub(super) const PEB: usize = 3;
pub(super) const PEBU: usize = 4;
pub(super) const PACC: usize = 5;
pub(super) const BOD: usize = 6;
pub(super) const BACC: usize = 8;
pub(super) const PAIR_OTHER: usize = 9;
pub(super) const PAIR: usize = 10;
pub(super) const WALL_ELEM: usize = 14;
pub(super) const WALL: usize = 15;
pub(super) const WBODY: usize = 24;
pub(super) const TOTALS: usize = 28;
pub(super) const BOND: usize = 30;
/// The bindings that hold state (the rest is scratch of the rebuild and the reductions).
pub(super) const STATE_BINDINGS: &[usize] = &[
    SIM, SIMU, PEB, PEBU, BOD, PAIR_OTHER, PAIR, WALL_ELEM, WALL, WBODY, TOTALS, BOND,
];

// Strides (written into the kernels as constants: LAYOUT; the fields in common.wgsl).
const PS: usize = 16;
const PU: usize = 8;
const PA: usize = 8;
const BS: usize = 16;
const BU: usize = 4;
const BA: usize = 4;
const SR: usize = 8;
const WR: usize = 16;
const ES: usize = 16;
const EU: usize = 12;
pub(super) const WS: usize = 48;
const WU: usize = 8;
const MS: usize = 16;
pub(super) const NQ: usize = 6;
pub(super) const NE: usize = 13;
/// Where the bonds' u32 records start in `simu` (`BONDU` in common.wgsl).
const SIMU_BONDS: usize = 32 + MAX_PARTS;
const BR: usize = 24;
const BUS: usize = 8;
pub(super) const MAX_PARTS: usize = 64;
/// The record strides and offsets the kernels share with the host, written into the WGSL
/// source as constants (kernels.rs): one definition for both sides.
pub(super) const LAYOUT: &[(&str, usize)] = &[
    ("PS", PS),
    ("PU", PU),
    ("PA", PA),
    ("BS", BS),
    ("BU", BU),
    ("BA", BA),
    ("SR", SR),
    ("WR", WR),
    ("ES", ES),
    ("EU", EU),
    ("WS", WS),
    ("WU", WU),
    ("MS", MS),
    ("NQ", NQ),
    ("NE", NE),
    ("BR", BR),
    ("BUS", BUS),
    ("MAX_PARTS", MAX_PARTS),
    ("BONDU", SIMU_BONDS),
    ("BOND_INTACT", BOND_INTACT as usize),
    ("BOND_TENSION", BOND_TENSION as usize),
    ("BOND_SHEAR", BOND_SHEAR as usize),
];
/// A bond's status on the device (its u32 record's field 3).
const BOND_INTACT: u32 = 0;
const BOND_TENSION: u32 = 1;
const BOND_SHEAR: u32 = 2;
/// Offset of the energy sums in the totals buffer.
pub(super) const ENERGY_TOTALS: usize = MAX_PARTS * NQ;

/// The contents of one binding.
#[derive(Debug, Clone)]
pub(super) enum Data {
    Real(Vec<Real>),
    U32(Vec<u32>),
}

impl Data {
    pub fn len(&self) -> usize {
        match self {
            Data::Real(v) => v.len(),
            Data::U32(v) => v.len(),
        }
    }
    pub fn reals(&self) -> &[Real] {
        match self {
            Data::Real(v) => v,
            Data::U32(_) => panic!("binding holds u32"),
        }
    }
    pub fn u32s(&self) -> &[u32] {
        match self {
            Data::U32(v) => v,
            Data::Real(_) => panic!("binding holds reals"),
        }
    }
}

/// Sizes that the dispatches need.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Sizes {
    pub pebbles: u32,
    pub bodies: u32,
    pub cells: u32,
    pub scan_blocks: u32,
    pub bonds: u32,
}

/// Every binding's contents for `state` (prepared: world shapes placed, dt set).
pub(super) fn pack(
    state: &State,
    skin: Real,
    max_neighbours: usize,
    max_walls: usize,
) -> Result<(Vec<Data>, Sizes)> {
    let p = &state.particles.pebbles;
    let b = &state.particles.bodies;
    let w = &state.walls;
    let n = p.len();
    let nb = b.len();
    let ne = w.elements.len();
    let nw = w.bodies.len();
    let np = w.parts.len();
    let nm = state.materials.materials.len();
    if np > MAX_PARTS {
        return Err(GranularError::invalid(
            "walls.parts",
            np,
            format!("at most {MAX_PARTS} wall parts on the GPU backend"),
        ));
    }
    let cells = (2 * n).max(64).next_power_of_two();
    if cells / WG as usize > 65535 {
        return Err(GranularError::invalid(
            "pebbles",
            n,
            format!(
                "at most {} pebbles on the GPU backend",
                65535 * WG as usize / 2
            ),
        ));
    }
    let scan_blocks = cells.div_ceil(4 * WG as usize);
    let r_max = p.radius.iter().copied().fold(0.0, Real::max);
    let cell = (2.0 * r_max + skin).max(1e-12);
    let params = &state.params;

    let sim = vec![
        state.dt,
        state.contacts.dt_previous,
        state.time,
        params.gravity.x,
        params.gravity.y,
        params.damping.local,
        params.damping.viscous_rate,
        skin,
        cell,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ];
    let mut simu = vec![0u32; SIMU_BONDS];
    simu[0] = n as u32;
    simu[1] = nb as u32;
    simu[2] = ne as u32;
    simu[3] = nw as u32;
    simu[4] = np as u32;
    simu[5] = cells as u32;
    simu[6] = nm as u32;
    simu[7] = params.track_energy as u32;
    simu[9] = n.div_ceil(WG as usize) as u32;
    simu[11] = scan_blocks as u32;
    for (k, part) in w.parts.iter().enumerate() {
        simu[32 + k] = part.body;
    }
    // Rebuild before the first force evaluation (it also carries the uploaded history over).
    let flags = vec![1u32, 0, 0, 0, 0, 0, 0, 0];

    let mut peb = vec![0.0; n.max(1) * PS];
    let mut pebu = vec![0u32; n.max(1) * PU];
    for i in 0..n {
        let r = &mut peb[i * PS..(i + 1) * PS];
        r[0] = p.pos[i].x;
        r[1] = p.pos[i].y;
        r[2] = p.vel[i].x;
        r[3] = p.vel[i].y;
        r[4] = p.omega[i];
        r[5] = p.radius[i];
        r[6] = p.offset[i].x;
        r[7] = p.offset[i].y;
        r[11] = p.pos[i].x;
        r[12] = p.pos[i].y;
        pebu[i * PU] = p.material[i];
        pebu[i * PU + 1] = p.body[i];
    }
    let mut bod = vec![0.0; nb.max(1) * BS];
    let mut bodu = vec![0u32; nb.max(1) * BU];
    for k in 0..nb {
        let r = &mut bod[k * BS..(k + 1) * BS];
        r[0] = b.pos[k].x;
        r[1] = b.pos[k].y;
        r[2] = b.angle[k];
        r[3] = b.vel[k].x;
        r[4] = b.vel[k].y;
        r[5] = b.omega[k];
        r[6] = b.mass[k];
        r[7] = b.inertia[k];
        r[8] = b.applied_force[k].x;
        r[9] = b.applied_force[k].y;
        r[10] = b.applied_torque[k];
        bodu[k * BU] = b.fixed[k] as u32;
        bodu[k * BU + 1] = b.pebble_start[k];
        bodu[k * BU + 2] = b.pebble_start[k + 1];
    }

    // The uploaded contact rows become the "old" rows whose history the first rebuild carries.
    let mut pair_other = vec![0u32; n.max(1) * max_neighbours];
    let mut pair = vec![0.0; n.max(1) * max_neighbours * SR];
    let mut wall_elem = vec![0u32; n.max(1) * max_walls];
    let mut wall = vec![0.0; n.max(1) * max_walls * WR];
    let pairs = &state.contacts.pairs;
    if pairs.start.len() == n + 1 {
        for i in 0..n {
            let row = pairs.row(i);
            if row.len() > max_neighbours {
                return Err(capacity_error("max_neighbours", max_neighbours, row.len()));
            }
            for (k, s) in row.enumerate() {
                let slot = i * max_neighbours + k;
                let ps = &pairs.slots[s];
                pair_other[slot] = ps.other;
                pair[slot * SR] = ps.history.shear_force;
                pair[slot * SR + 1] = ps.history.rolling_moment;
                if let Some(d) = pairs.deferred.get(s) {
                    pair[slot * SR + 5] = d.active as u8 as Real;
                    pair[slot * SR + 6] = d.normal_damping_force;
                    pair[slot * SR + 7] = d.shear_damping_force;
                }
            }
            pebu[i * PU + 2] = pairs.row(i).len() as u32;
        }
    }
    let walls = &state.contacts.walls;
    if walls.start.len() == n + 1 {
        for i in 0..n {
            let row = walls.row(i);
            if row.len() > max_walls {
                return Err(capacity_error("max_wall_contacts", max_walls, row.len()));
            }
            for (k, s) in row.enumerate() {
                let slot = i * max_walls + k;
                let ws = &walls.slots[s];
                wall_elem[slot] = ws.element;
                let r = &mut wall[slot * WR..(slot + 1) * WR];
                r[0] = ws.history.shear_force;
                r[1] = ws.history.rolling_moment;
                r[7] = ws.normal.x;
                r[8] = ws.normal.y;
                r[9] = ws.deferred.active as u8 as Real;
                r[10] = ws.deferred.normal_damping_force;
                r[11] = ws.deferred.shear_damping_force;
            }
            pebu[i * PU + 3] = walls.row(i).len() as u32;
        }
    }

    let mut elem = vec![0.0; ne.max(1) * ES];
    let mut elemu = vec![0u32; ne.max(1) * EU];
    let mut extent = vec![0.0 as Real; nw];
    for (k, e) in w.elements.iter().enumerate() {
        let r = &mut elem[k * ES..(k + 1) * ES];
        let u = &mut elemu[k * EU..(k + 1) * EU];
        u[0] = e.body;
        u[1] = e.part;
        u[2] = e.material;
        u[4] = e.two_sided as u32;
        u[5] = e.owns_start as u32;
        u[6] = e.owns_end as u32;
        u[7] = e.start_neighbour.map_or(0, |x| x + 1);
        u[8] = e.end_neighbour.map_or(0, |x| x + 1);
        match (e.local, e.world) {
            (Shape::Segment { start, end }, Shape::Segment { start: s, end: t }) => {
                r[..4].copy_from_slice(&[start.x, start.y, end.x, end.y]);
                r[6..10].copy_from_slice(&[s.x, s.y, t.x, t.y]);
            }
            (
                Shape::Arc {
                    centre,
                    radius,
                    start_angle,
                    sweep,
                    inner,
                },
                Shape::Arc {
                    centre: c,
                    start_angle: a,
                    ..
                },
            ) => {
                u[3] = 1;
                u[9] = inner as u32;
                r[..5].copy_from_slice(&[centre.x, centre.y, radius, start_angle, sweep]);
                let (sa, ca) = a.sin_cos();
                let (sb, cb) = (a + sweep).sin_cos();
                r[6..15].copy_from_slice(&[c.x, c.y, radius, a, sweep, ca, sa, cb, sb]);
            }
            _ => unreachable!("an element's world shape has its local shape's kind"),
        }
        let x = e.local.extent();
        r[15] = x;
        extent[e.body as usize] = extent[e.body as usize].max(x);
    }

    let mut wbody = vec![0.0; nw.max(1) * WS];
    let mut wbodyu = vec![0u32; nw.max(1) * WU];
    let mut knots: Vec<Real> = Vec::new();
    for (k, wb) in w.bodies.iter().enumerate() {
        let r = &mut wbody[k * WS..(k + 1) * WS];
        let u = &mut wbodyu[k * WU..(k + 1) * WU];
        let head = [
            wb.pos.x,
            wb.pos.y,
            wb.angle,
            wb.vel.x,
            wb.vel.y,
            wb.omega,
            wb.vel_previous.x,
            wb.vel_previous.y,
            wb.omega_previous,
            wb.mass,
            wb.inertia,
            wb.applied_force.x,
            wb.applied_force.y,
            wb.applied_moment,
        ];
        r[..14].copy_from_slice(&head);
        r[18] = wb.displacement.x;
        r[19] = wb.displacement.y;
        r[20] = wb.pos.x;
        r[21] = wb.pos.y;
        r[22] = wb.angle;
        r[23] = extent[k];
        for (axis, mode) in [wb.motion.x, wb.motion.y].iter().enumerate() {
            u[axis] = match mode {
                DofMode::Prescribed => 0,
                DofMode::Free => 1,
                DofMode::Servo(s) => {
                    let o = 26 + 6 * axis;
                    r[o..o + 6].copy_from_slice(&[
                        s.target_stress,
                        s.length,
                        s.thickness,
                        s.direction,
                        s.relaxation,
                        s.max_speed,
                    ]);
                    r[41 + axis] = s.velocity_memory;
                    2
                }
            };
        }
        u[2] = matches!(wb.motion.rotation, DofMode::Free) as u32;
        u[3] = wb.gravity as u32;
        match &wb.motion.profile {
            VelocityProfile::Constant { vx, vy, omega } => {
                r[38..41].copy_from_slice(&[*vx, *vy, *omega]);
            }
            VelocityProfile::PiecewiseLinear(points) => {
                u[4] = 1;
                u[5] = (knots.len() / 4) as u32;
                u[6] = points.len() as u32;
                for pt in points {
                    knots.extend_from_slice(pt);
                }
            }
        }
    }
    if knots.is_empty() {
        knots.resize(4, 0.0);
    }

    let mut mat = vec![0.0; (nm * nm).max(1) * MS];
    for a in 0..nm {
        for c in 0..nm {
            let pp = state.materials.pair(a as u32, c as u32);
            let r = &mut mat[(a * nm + c) * MS..(a * nm + c + 1) * MS];
            r[..10].copy_from_slice(&[
                pp.law.code() as Real,
                pp.kn,
                pp.ks,
                pp.shear_modulus,
                pp.poisson,
                pp.friction,
                pp.normal_damping,
                pp.shear_damping,
                pp.rolling_friction,
                pp.no_tension as u8 as Real,
            ]);
        }
    }

    let (bond, bondu) = pack_bonds(state, &mut simu);
    simu.extend(bondu);
    let nbonds = state.contacts.bonds.len();
    let blocks = n.div_ceil(WG as usize).max(1);
    let energy_blocks = n.max(nb).max(nbonds).div_ceil(WG as usize).max(1);
    let partials = (blocks * np.max(1) * NQ).max(energy_blocks * NE);
    let data = vec![
        Data::Real(sim),
        Data::U32(simu),
        Data::U32(flags),
        Data::Real(peb),
        Data::U32(pebu),
        Data::Real(vec![0.0; n.max(1) * PA]),
        Data::Real(bod),
        Data::U32(bodu),
        Data::Real(vec![0.0; nb.max(1) * BA]),
        Data::U32(pair_other.clone()),
        Data::Real(pair.clone()),
        Data::U32(pair_other),
        Data::Real(pair),
        Data::U32(vec![0u32; n.max(1) * max_neighbours]),
        Data::U32(wall_elem.clone()),
        Data::Real(wall.clone()),
        Data::U32(wall_elem),
        Data::Real(wall),
        Data::U32(vec![0u32; cells]),
        Data::U32(vec![0u32; cells + 1]),
        Data::U32(vec![0u32; n.max(1)]),
        Data::U32(vec![0u32; scan_blocks]),
        Data::Real(elem),
        Data::U32(elemu),
        Data::Real(wbody),
        Data::U32(wbodyu),
        Data::Real(knots),
        Data::Real(vec![0.0; partials]),
        Data::Real(vec![0.0; ENERGY_TOTALS + NE]),
        Data::Real(mat),
        Data::Real(bond),
    ];
    let sizes = Sizes {
        pebbles: n as u32,
        bodies: nb as u32,
        cells: cells as u32,
        scan_blocks: scan_blocks as u32,
        bonds: nbonds as u32,
    };
    Ok((data, sizes))
}

/// The bond records of `bonds.wgsl` (the springs as the core computes them, so that both
/// backends use the same numbers) and their u32 part (records, the bodies' bond lists and the
/// pebbles' contact-bond lists, indices counted from its start), appended to `simu` by the
/// caller; their count and the lists' starts go into `simu`.
fn pack_bonds(state: &State, simu: &mut [u32]) -> (Vec<Real>, Vec<u32>) {
    let bonds = &state.contacts.bonds.bonds;
    let (n, nb) = (state.particles.pebbles.len(), state.particles.bodies.len());
    let body_of = &state.particles.pebbles.body;
    let mut bond = vec![0.0; bonds.len().max(1) * BR];
    let mut bondu = vec![0u32; bonds.len() * BUS];
    let mut body_lists = vec![Vec::new(); nb];
    let mut pebble_lists = vec![Vec::new(); n];
    for (k, b) in bonds.iter().enumerate() {
        let r = &mut bond[k * BR..(k + 1) * BR];
        let (kn, ks, kb) = b.model.springs();
        r[..3].copy_from_slice(&[kn, ks, kb]);
        let u = &mut bondu[k * BUS..(k + 1) * BUS];
        match &b.model {
            BondModel::Contact(p) => {
                r[6] = p.normal_strength;
                r[7] = p.shear_strength;
                pebble_lists[b.i as usize].push(k as u32);
            }
            BondModel::Parallel(p) => {
                let (area, inertia) = section(p.radius, p.thickness);
                r[3..10].copy_from_slice(&[
                    area,
                    inertia,
                    p.radius,
                    p.tensile_strength,
                    p.cohesion,
                    p.friction_angle.tan(),
                    p.moment_contribution,
                ]);
            }
        }
        u[2] = b.model.kind().code();
        r[10..13].copy_from_slice(&[b.force.normal, b.force.shear, b.force.moment]);
        let (bi, bj) = (body_of[b.i as usize], body_of[b.j as usize]);
        u[0] = b.i;
        u[1] = b.j;
        u[5] = bi;
        u[6] = bj;
        body_lists[bi as usize].push(2 * k as u32);
        body_lists[bj as usize].push(2 * k as u32 + 1);
    }
    simu[12] = bonds.len() as u32;
    for (slot, lists) in [(13, &body_lists), (14, &pebble_lists)] {
        simu[slot] = bondu.len() as u32;
        let start = bondu.len() + lists.len() + 1;
        let mut end = start as u32;
        bondu.push(end);
        for l in lists.iter() {
            end += l.len() as u32;
            bondu.push(end);
        }
        bondu.extend(lists.iter().flatten());
    }
    (bond, bondu)
}

/// The bonds after the device's steps (`state`: as uploaded, its time the upload's): the intact
/// ones with their springs, in their order; each broken one's break logged in the order of the
/// steps and, within a step, of the bonds (the CPU's order).
fn unpack_bonds(state: &mut State, bond: &[Real], bondu: &[u32]) {
    let (time, dt) = (state.time, state.dt);
    let set = &mut state.contacts.bonds;
    let ids = &state.particles.bodies.id;
    let mut breaks = Vec::new();
    for (k, b) in set.bonds.iter_mut().enumerate() {
        let r = &bond[k * BR..(k + 1) * BR];
        let u = &bondu[k * BUS..(k + 1) * BUS];
        b.force = BondForce {
            normal: r[10],
            shear: r[11],
            moment: r[12],
        };
        if u[3] != BOND_INTACT {
            breaks.push((
                u[4],
                k,
                BondBreak {
                    time: time + (u[4] as Real + 1.0) * dt,
                    position: Vec2::new(r[19], r[20]),
                    mode: if u[3] == BOND_TENSION {
                        BreakMode::Tension
                    } else {
                        debug_assert_eq!(u[3], BOND_SHEAR);
                        BreakMode::Shear
                    },
                    parallel: u[2] == BondKind::Parallel.code(),
                    bodies: [ids[u[5] as usize], ids[u[6] as usize]],
                    energy: r[18],
                },
            ));
        }
    }
    if breaks.is_empty() {
        return;
    }
    let mut k = 0;
    set.bonds.retain(|_| {
        k += 1;
        bondu[(k - 1) * BUS + 3] == BOND_INTACT
    });
    breaks.sort_by_key(|(step, k, _)| (*step, *k));
    set.breaks.extend(breaks.into_iter().map(|(_, _, b)| b));
}

fn capacity_error(key: &str, capacity: usize, needed: usize) -> GranularError {
    GranularError::invalid(
        format!("gpu.{key}"),
        capacity,
        format!("at least {needed} (a pebble has that many candidates)"),
    )
}

/// Writes the device contents back into `state` (which holds the uploaded state): bodies,
/// pebbles, wall bodies, part loads, the contact rows with their history, clock.
pub(super) fn unpack(
    state: &mut State,
    d: &[Data],
    max_neighbours: usize,
    max_walls: usize,
) -> Result<()> {
    let sim = d[SIM].reals();
    let simu = d[SIMU].u32s();
    unpack_bonds(state, d[BOND].reals(), &simu[SIMU_BONDS..]);
    let peb = d[PEB].reals();
    let pebu = d[PEBU].u32s();
    let bod = d[BOD].reals();
    let n = state.particles.pebbles.len();
    let p = &mut state.particles.pebbles;
    for i in 0..n {
        let r = &peb[i * PS..(i + 1) * PS];
        p.pos[i] = Vec2::new(r[0], r[1]);
        p.vel[i] = Vec2::new(r[2], r[3]);
        p.omega[i] = r[4];
        p.force[i] = Vec2::new(r[8], r[9]);
        p.torque[i] = r[10];
    }
    let b = &mut state.particles.bodies;
    for k in 0..b.len() {
        let r = &bod[k * BS..(k + 1) * BS];
        b.pos[k] = Vec2::new(r[0], r[1]);
        b.angle[k] = r[2];
        b.vel[k] = Vec2::new(r[3], r[4]);
        b.omega[k] = r[5];
        b.force[k] = Vec2::new(r[11], r[12]);
        b.torque[k] = r[13];
    }
    let wbody = d[WBODY].reals();
    for (k, wb) in state.walls.bodies.iter_mut().enumerate() {
        let r = &wbody[k * WS..(k + 1) * WS];
        wb.pos = Vec2::new(r[0], r[1]);
        wb.angle = r[2];
        wb.vel = Vec2::new(r[3], r[4]);
        wb.omega = r[5];
        wb.vel_previous = Vec2::new(r[6], r[7]);
        wb.omega_previous = r[8];
        wb.force = Vec2::new(r[14], r[15]);
        wb.moment = r[16];
        wb.contact_stiffness = r[17];
        wb.displacement = Vec2::new(r[18], r[19]);
    }
    let totals = d[TOTALS].reals();
    for (k, part) in state.walls.parts.iter_mut().enumerate() {
        part.force = Vec2::new(totals[k * NQ], totals[k * NQ + 1]);
        part.moment = totals[k * NQ + 2];
    }
    state.walls.update_world();

    // Contact rows (partners and elements ascending, as the CPU keeps them).
    let track_energy = state.params.track_energy;
    let (other, pair) = (d[PAIR_OTHER].u32s(), d[PAIR].reals());
    let store = &mut state.contacts;
    store.pairs.start = vec![0];
    store.pairs.slots.clear();
    store.pairs.deferred.clear();
    for i in 0..n {
        for k in 0..pebu[i * PU + 2] as usize {
            let slot = i * max_neighbours + k;
            let r = &pair[slot * SR..(slot + 1) * SR];
            store.pairs.slots.push(PairSlot {
                other: other[slot],
                owner: i as u32,
                history: ContactHistory {
                    shear_force: r[0],
                    rolling_moment: r[1],
                },
                force: Vec2::new(r[2], r[3]),
                torque_other: r[4],
            });
            if track_energy {
                store.pairs.deferred.push(DeferredWork {
                    active: r[5] != 0.0,
                    normal_damping_force: r[6],
                    shear_damping_force: r[7],
                });
            }
        }
        store.pairs.start.push(store.pairs.slots.len() as u32);
    }
    store.pairs.build_lower(n);
    let (elems, wall) = (d[WALL_ELEM].u32s(), d[WALL].reals());
    store.walls.start = vec![0];
    store.walls.slots.clear();
    for i in 0..n {
        for k in 0..pebu[i * PU + 3] as usize {
            let slot = i * max_walls + k;
            let r = &wall[slot * WR..(slot + 1) * WR];
            store.walls.slots.push(WallSlot {
                element: elems[slot],
                owner: i as u32,
                history: ContactHistory {
                    shear_force: r[0],
                    rolling_moment: r[1],
                },
                force: Vec2::new(r[2], r[3]),
                point: Vec2::new(r[4], r[5]),
                normal_stiffness: r[6],
                normal: Vec2::new(r[7], r[8]),
                deferred: DeferredWork {
                    active: r[9] != 0.0,
                    normal_damping_force: r[10],
                    shear_damping_force: r[11],
                },
            });
        }
        store.walls.start.push(store.walls.slots.len() as u32);
    }
    store.pos_at_build = (0..n)
        .map(|i| Vec2::new(peb[i * PS + 11], peb[i * PS + 12]))
        .collect();
    // The CPU's skin may be smaller than the device's: let a CPU continuation rebuild (the
    // history is carried by partner, so this changes no result).
    store.stale = true;
    store.dt_previous = sim[1];
    state.time += simu[8] as Real * state.dt;
    Ok(())
}
