//! The linear contact law for a batch of pairs with one parameter set, W pairs at a time (8 with
//! the energy ledger, 4 without): every quantity is a `[f64; W]` of lanes, so that the compiler
//! emits packed SIMD (selects for the branches of the scalar kernel). The same IEEE operations as the scalar
//! kernel ([`super::PairFrame::new`], [`super::touching_pair`], [`crate::contact::contact_response`]
//! with [`crate::contact::law::linear`], and with the energy ledger
//! [`crate::contact::DeferredWork`]'s record and settle), in the same order, lane by lane: the
//! results are bitwise those of the scalar kernel (no fused multiply-add; `pair_batch`'s tests
//! check it).

use super::pair_batch::{Batch, Solved, BATCH};
use crate::contact::PairParams;
use crate::math::Real;

/// Lanes per group: 8 with the energy ledger, 4 without (measured: the 8-wide code without
/// the ledger spends more on shuffles than it gains, the 4-wide one with it more on overhead).
type Lanes<const W: usize> = [Real; W];

/// A lane vector from a function of the lane index.
#[inline(always)]
fn lanes<const W: usize>(f: impl Fn(usize) -> Real) -> Lanes<W> {
    std::array::from_fn(f)
}

/// Stores a lane vector at pairs `base..base + 8` of a batch array.
#[inline(always)]
fn put<const W: usize>(dst: &mut [Real; BATCH], base: usize, value: &Lanes<W>) {
    dst[base..base + W].copy_from_slice(value);
}

/// Solves pairs `0..len` of the batch with the linear law and parameters `pp`, with the energy
/// terms if `E`; lanes past `len` in the last group, and pairs in the batch only to settle
/// their work, compute on stale inputs and are not used. Compiled once more for AVX2 and
/// AVX-512 (`multiversion` picks the clone at run time; no FMA, so the results do not change).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(super) fn solve<const E: bool, const ALL: bool>(
    pp: &PairParams,
    b: &Batch,
    len: usize,
    dt: Real,
    dt_previous: Real,
    out: &mut Solved,
) {
    if E {
        for g in 0..len.div_ceil(8).min(BATCH / 8) {
            solve_group::<E, ALL, 8>(pp, b, g * 8, dt, dt_previous, out);
        }
    } else {
        for g in 0..len.div_ceil(4).min(BATCH / 4) {
            solve_group::<E, ALL, 4>(pp, b, g * 4, dt, dt_previous, out);
        }
    }
}

/// One group of lanes; `ALL`: the batch holds pairs that do not touch, which get zeros (force,
/// moments and history: what `clear_apart` leaves).
#[inline(always)]
fn solve_group<const E: bool, const ALL: bool, const W: usize>(
    pp: &PairParams,
    b: &Batch,
    base: usize,
    dt: Real,
    dt_previous: Real,
    out: &mut Solved,
) {
    let at = |a: &[Real; BATCH]| -> Lanes<W> { lanes::<W>(|l| a[base + l]) };
    let (dx, dy, ri, rj) = (at(&b.dx), at(&b.dy), at(&b.ri), at(&b.rj));
    // As the gather found them (Vec2::norm_squared: 0 + (x x + y y), the same bits).
    let dist2 = lanes::<W>(|l| dx[l] * dx[l] + dy[l] * dy[l]);
    let rsum = lanes::<W>(|l| ri[l] + rj[l]);
    let (vix, viy, wi) = (at(&b.vix), at(&b.viy), at(&b.wi));
    let (vjx, vjy, wj) = (at(&b.vjx), at(&b.vjy), at(&b.wj));

    // The pair frame (PairFrame::new).
    let dist = lanes::<W>(|l| dist2[l].sqrt());
    let inv = lanes::<W>(|l| 1.0 / dist[l]);
    let nx = lanes::<W>(|l| if dist[l] > 0.0 { dx[l] * inv[l] } else { 1.0 });
    let ny = lanes::<W>(|l| if dist[l] > 0.0 { dy[l] * inv[l] } else { 0.0 });
    let overlap = lanes::<W>(|l| rsum[l] - dist[l]);
    let lever_i = lanes::<W>(|l| ri[l] - 0.5 * overlap[l]);
    let lever_j = lanes::<W>(|l| rj[l] - 0.5 * overlap[l]);
    let arm_ix = lanes::<W>(|l| -nx[l] * lever_i[l]);
    let arm_iy = lanes::<W>(|l| -ny[l] * lever_i[l]);
    let arm_jx = lanes::<W>(|l| nx[l] * lever_j[l]);
    let arm_jy = lanes::<W>(|l| ny[l] * lever_j[l]);
    let vrx = lanes::<W>(|l| ((vix[l] + -wi[l] * arm_iy[l]) - vjx[l]) - -wj[l] * arm_jy[l]);
    let vry = lanes::<W>(|l| ((viy[l] + wi[l] * arm_ix[l]) - vjy[l]) - wj[l] * arm_jx[l]);
    let (tx, ty) = (lanes::<W>(|l| -ny[l]), nx);
    let vn = lanes::<W>(|l| vrx[l] * nx[l] + vry[l] * ny[l]);
    let vt = lanes::<W>(|l| vrx[l] * tx[l] + vry[l] * ty[l]);

    // The response (contact_response with the linear law).
    let elastic = lanes::<W>(|l| pp.kn * overlap[l]);
    let shear_old = at(&b.shear);
    let trial = lanes::<W>(|l| shear_old[l] - pp.ks * vt[l] * dt);
    let limit = lanes::<W>(|l| pp.friction * elastic[l]);
    let sliding: [bool; W] = std::array::from_fn(|l| trial[l].abs() > limit[l]);
    let shear_new = lanes::<W>(|l| {
        if sliding[l] {
            limit[l].copysign(trial[l])
        } else {
            trial[l]
        }
    });
    let (mi, mj) = (at(&b.mi), at(&b.mj));
    let effective_mass = lanes::<W>(|l| mi[l] * mj[l] / (mi[l] + mj[l]));
    let mut normal_force = elastic;
    if pp.normal_damping > 0.0 {
        normal_force = lanes::<W>(|l| {
            let c = 2.0 * pp.normal_damping * (effective_mass[l] * pp.kn).sqrt();
            normal_force[l] - c * vn[l]
        });
    }
    if pp.no_tension {
        normal_force = lanes::<W>(|l| {
            if normal_force[l] < 0.0 {
                0.0
            } else {
                normal_force[l]
            }
        });
    }
    let mut shear_force = shear_new;
    if pp.shear_damping > 0.0 {
        shear_force = lanes::<W>(|l| {
            let c = 2.0 * pp.shear_damping * (effective_mass[l] * pp.ks).sqrt();
            if sliding[l] {
                shear_force[l]
            } else {
                shear_force[l] - c * vt[l]
            }
        });
    }
    let mut rolling_moment = [0.0; W];
    let rolling_old = at(&b.rolling);
    let mut rolling_history = rolling_old;
    // The rolling stiffness (0 without rolling resistance, as the scalar response reports it).
    let mut kr = [0.0; W];
    if pp.rolling_friction > 0.0 {
        let rolling_radius = lanes::<W>(|l| ri[l] * rj[l] * (1.0 / rsum[l]));
        kr = lanes::<W>(|l| pp.ks * rolling_radius[l] * rolling_radius[l]);
        let m_trial = lanes::<W>(|l| rolling_history[l] - kr[l] * (wi[l] - wj[l]) * dt);
        let m_limit = lanes::<W>(|l| pp.rolling_friction * rolling_radius[l] * elastic[l]);
        rolling_moment = lanes::<W>(|l| {
            if m_trial[l].abs() > m_limit[l] {
                m_limit[l].copysign(m_trial[l])
            } else {
                m_trial[l]
            }
        });
        rolling_history = rolling_moment;
    }

    // Forces and moments (touching_pair).
    let fx = lanes::<W>(|l| normal_force[l] * nx[l] + shear_force[l] * tx[l]);
    let fy = lanes::<W>(|l| normal_force[l] * ny[l] + shear_force[l] * ty[l]);
    let torque_own = lanes::<W>(|l| (arm_ix[l] * fy[l] - arm_iy[l] * fx[l]) + rolling_moment[l]);
    let torque_other =
        lanes::<W>(|l| (arm_jx[l] * -fy[l] - arm_jy[l] * -fx[l]) - rolling_moment[l]);
    let (fx, fy, torque_own, torque_other, shear_new, rolling_history) = if ALL {
        let touching: [bool; W] = std::array::from_fn(|l| dist2[l] < rsum[l] * rsum[l]);
        let keep = |x: Lanes<W>| lanes::<W>(|l| if touching[l] { x[l] } else { 0.0 });
        (
            keep(fx),
            keep(fy),
            keep(torque_own),
            keep(torque_other),
            keep(shear_new),
            keep(rolling_history),
        )
    } else {
        (fx, fy, torque_own, torque_other, shear_new, rolling_history)
    };
    put(&mut out.fx, base, &fx);
    put(&mut out.fy, base, &fy);
    put(&mut out.torque_own, base, &torque_own);
    put(&mut out.torque_other, base, &torque_other);
    put(&mut out.shear, base, &shear_new);
    put(&mut out.rolling, base, &rolling_history);
    if !E {
        return;
    }

    // The energy terms (contact_response's strain energy, DeferredWork::settle and ::record).
    let spin = lanes::<W>(|l| wi[l] - wj[l]);
    let half_previous = 0.5 * dt_previous;
    let (deferred_normal, deferred_shear) = (at(&b.deferred_normal), at(&b.deferred_shear));
    let settle_damping =
        lanes::<W>(|l| -(deferred_normal[l] * vn[l] + deferred_shear[l] * vt[l]) * half_previous);
    let settle_friction =
        lanes::<W>(|l| -(shear_old[l] * vt[l] + rolling_old[l] * spin[l]) * half_previous);
    let strain_normal = lanes::<W>(|l| 0.5 * elastic[l] * overlap[l]);
    let mut strain = strain_normal;
    if pp.ks > 0.0 {
        strain = lanes::<W>(|l| strain[l] + 0.5 * shear_new[l] * shear_new[l] / pp.ks);
    }
    if pp.rolling_friction > 0.0 {
        strain = lanes::<W>(|l| {
            if kr[l] > 0.0 {
                strain[l] + 0.5 * rolling_moment[l] * rolling_moment[l] / kr[l]
            } else {
                strain[l]
            }
        });
    }
    let damping_normal = lanes::<W>(|l| normal_force[l] - elastic[l]);
    let damping_shear = lanes::<W>(|l| shear_force[l] - shear_new[l]);
    let half = 0.5 * dt;
    let record_damping =
        lanes::<W>(|l| -(damping_normal[l] * vn[l] + damping_shear[l] * vt[l]) * half);
    let mut record_friction = lanes::<W>(|l| -shear_new[l] * vt[l] * half);
    if pp.ks > 0.0 {
        record_friction = lanes::<W>(|l| {
            record_friction[l]
                - (shear_new[l] * shear_new[l] - shear_old[l] * shear_old[l]) / (2.0 * pp.ks)
        });
    }
    if pp.rolling_friction > 0.0 {
        record_friction = lanes::<W>(|l| {
            if kr[l] > 0.0 {
                let m = rolling_moment[l];
                let m_old = rolling_old[l];
                record_friction[l] + (-m * spin[l] * half - (m * m - m_old * m_old) / (2.0 * kr[l]))
            } else {
                record_friction[l]
            }
        });
    }
    let strain_shear = lanes::<W>(|l| strain[l] - strain_normal[l]);
    put(&mut out.settle_friction, base, &settle_friction);
    put(&mut out.settle_damping, base, &settle_damping);
    put(&mut out.record_friction, base, &record_friction);
    put(&mut out.record_damping, base, &record_damping);
    put(&mut out.damping_normal, base, &damping_normal);
    put(&mut out.damping_shear, base, &damping_shear);
    put(&mut out.strain_normal, base, &strain_normal);
    put(&mut out.strain_shear, base, &strain_shear);
}
