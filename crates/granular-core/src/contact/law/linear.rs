//! PFC's linear contact model: Fn = kn U, shear stiffness ks constant. For two entities the
//! stiffnesses act in series, kn = kn_i kn_j / (kn_i + kn_j) (resolved in the pair table).

use super::{ContactGeometry, NormalResponse};
use crate::contact::PairParams;
use crate::math::Real;

/// Elastic normal response Fn = kn U, energy kn U^2 / 2.
#[inline(always)]
pub fn normal(p: &PairParams, g: &ContactGeometry) -> NormalResponse {
    let force = p.kn * g.overlap;
    NormalResponse {
        force,
        tangent_stiffness: p.kn,
        strain_energy: 0.5 * force * g.overlap,
    }
}

/// Constant shear stiffness ks.
#[inline(always)]
pub fn shear_stiffness(p: &PairParams, _g: &ContactGeometry, _fn_elastic: Real) -> Real {
    p.ks
}
