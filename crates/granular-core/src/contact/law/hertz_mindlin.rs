//! PFC's simplified Hertz-Mindlin model (PFC2D manual, thesis Eq. B.74-B.77):
//! Kn = 2 G sqrt(2 R~) / (3 (1 - nu)) sqrt(U), so Fn = Kn U = c U^(3/2);
//! Ks = 2 (G^2 3 (1 - nu) R~)^(1/3) / (2 - nu) |Fn|^(1/3).
//! G and nu of the pair are resolved in the pair table (mean of the two entities; a wall uses the
//! particle's values, the wall being rigid).

use super::{ContactGeometry, NormalResponse};
use crate::contact::PairParams;
use crate::math::Real;

/// The coefficient c in Fn = c U^(3/2).
#[inline(always)]
pub fn normal_coefficient(p: &PairParams, g: &ContactGeometry) -> Real {
    2.0 * p.shear_modulus * (2.0 * g.hertz_radius).sqrt() / (3.0 * (1.0 - p.poisson))
}

/// Elastic normal response Fn = c U^(3/2), tangent stiffness 1.5 c U^(1/2), energy (2/5) Fn U.
#[inline(always)]
pub fn normal(p: &PairParams, g: &ContactGeometry) -> NormalResponse {
    let c = normal_coefficient(p, g);
    let root = g.overlap.sqrt();
    let force = c * g.overlap * root;
    NormalResponse {
        force,
        tangent_stiffness: 1.5 * c * root,
        strain_energy: 0.4 * force * g.overlap,
    }
}

/// Ks = 2 (G^2 3 (1 - nu) R~)^(1/3) / (2 - nu) |Fn|^(1/3).
#[inline(always)]
pub fn shear_stiffness(p: &PairParams, g: &ContactGeometry, fn_elastic: Real) -> Real {
    let g2 = p.shear_modulus * p.shear_modulus;
    2.0 * (g2 * 3.0 * (1.0 - p.poisson) * g.hertz_radius).cbrt() / (2.0 - p.poisson)
        * fn_elastic.abs().cbrt()
}
