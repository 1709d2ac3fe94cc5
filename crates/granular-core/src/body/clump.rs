//! Clump templates and the mass properties of a union of overlapping disks, computed from the true
//! union (not the sum of the overlapping pebbles) with Green's theorem on the uncovered boundary
//! arcs: exact up to round-off (each arc is integrated by Gauss-Legendre quadrature on pieces of at
//! most pi/8, where the trigonometric integrands are resolved to machine precision).

use crate::error::{check_finite, check_positive, GranularError, Result};
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Area, centroid and polar second moment of a planar region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnionProperties {
    /// Area [m^2].
    pub area: Real,
    /// Centroid.
    pub centroid: Vec2,
    /// Polar second moment of area about the centroid, integral of |x - c|^2 dA [m^4].
    pub polar_moment: Real,
}

/// A rigid grain shape: overlapping disks given in a template frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClumpTemplate {
    /// Name of the template.
    pub name: String,
    /// Disk centres in the template frame [m].
    pub centres: Vec<Vec2>,
    /// Disk radii [m].
    pub radii: Vec<Real>,
}

impl ClumpTemplate {
    /// A template from disks.
    pub fn new(name: &str, disks: &[(Vec2, Real)]) -> Result<Self> {
        let t = ClumpTemplate {
            name: name.to_string(),
            centres: disks.iter().map(|d| d.0).collect(),
            radii: disks.iter().map(|d| d.1).collect(),
        };
        t.validate()?;
        Ok(t)
    }

    /// Checks the template: at least one disk, positive radii, finite centres.
    pub fn validate(&self) -> Result<()> {
        if self.radii.is_empty() {
            return Err(GranularError::invalid(
                format!("clumps[{}].disks", self.name),
                "[]",
                "at least one disk",
            ));
        }
        for (k, (c, r)) in self.centres.iter().zip(&self.radii).enumerate() {
            check_positive(&format!("clumps[{}].disks[{k}].radius", self.name), *r)?;
            check_finite(&format!("clumps[{}].disks[{k}].x", self.name), c.x)?;
            check_finite(&format!("clumps[{}].disks[{k}].y", self.name), c.y)?;
        }
        Ok(())
    }

    /// Mass properties of the union of the template's disks.
    pub fn properties(&self) -> UnionProperties {
        let disks: Vec<(Vec2, Real)> = self
            .centres
            .iter()
            .copied()
            .zip(self.radii.iter().copied())
            .collect();
        union_properties(&disks)
    }
}

// 8-point Gauss-Legendre nodes and weights on [-1, 1].
const GL_NODES: [Real; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL_WEIGHTS: [Real; 8] = [
    0.101_228_536_290_376_26,
    0.222_381_034_453_374_47,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_47,
    0.101_228_536_290_376_26,
];

/// Contributions of one counter-clockwise arc to (area, first moments, polar moment about the
/// origin), by Green's theorem: A = 1/2 (x dy - y dx), Sx = x^2/2 dy, Sy = -y^2/2 dx,
/// J = (x^3 dy - y^3 dx)/3.
fn arc_integrals(c: Vec2, r: Real, t0: Real, t1: Real) -> [Real; 4] {
    let mut acc = [0.0; 4];
    let pieces = (((t1 - t0) / (PI / 8.0)).ceil() as usize).max(1);
    let h = (t1 - t0) / pieces as Real;
    for piece in 0..pieces {
        let a = t0 + piece as Real * h;
        let mid = a + 0.5 * h;
        for (node, weight) in GL_NODES.iter().zip(GL_WEIGHTS.iter()) {
            let t = mid + 0.5 * h * node;
            let (s, co) = t.sin_cos();
            let x = c.x + r * co;
            let y = c.y + r * s;
            let dx = -r * s;
            let dy = r * co;
            let w = 0.5 * h * weight;
            acc[0] += w * 0.5 * (x * dy - y * dx);
            acc[1] += w * 0.5 * x * x * dy;
            acc[2] += w * -0.5 * y * y * dx;
            acc[3] += w * (x * x * x * dy - y * y * y * dx) / 3.0;
        }
    }
    acc
}

/// Exact area, centroid and polar moment of the union of disks `(centre, radius)`.
pub fn union_properties(disks: &[(Vec2, Real)]) -> UnionProperties {
    let mut total = [0.0; 4];
    for (i, &(ci, ri)) in disks.iter().enumerate() {
        // Angular intervals of circle i covered by the other disks.
        let mut covered: Vec<(Real, Real)> = Vec::new();
        let mut fully_covered = false;
        for (j, &(cj, rj)) in disks.iter().enumerate() {
            if i == j {
                continue;
            }
            let d = (cj - ci).norm();
            if d >= ri + rj {
                continue;
            }
            // Identical disks: keep the first one's boundary only.
            let identical = d == 0.0 && ri == rj;
            if (identical && j < i) || (!identical && d + ri <= rj) {
                fully_covered = true;
                break;
            }
            if identical || d + rj <= ri {
                continue;
            }
            let phi = (cj.y - ci.y).atan2(cj.x - ci.x);
            let cos_gamma = ((ri * ri + d * d - rj * rj) / (2.0 * ri * d)).clamp(-1.0, 1.0);
            let gamma = cos_gamma.acos();
            // Normalise to [0, 2 pi), splitting intervals that wrap.
            let start = (phi - gamma).rem_euclid(2.0 * PI);
            let end = start + 2.0 * gamma;
            if end > 2.0 * PI {
                covered.push((start, 2.0 * PI));
                covered.push((0.0, end - 2.0 * PI));
            } else {
                covered.push((start, end));
            }
        }
        if fully_covered {
            continue;
        }
        covered.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut cursor = 0.0;
        let mut add_arc = |t0: Real, t1: Real| {
            if t1 > t0 {
                let a = arc_integrals(ci, ri, t0, t1);
                for k in 0..4 {
                    total[k] += a[k];
                }
            }
        };
        for (s, e) in covered {
            if s > cursor {
                add_arc(cursor, s);
            }
            cursor = cursor.max(e);
        }
        if cursor < 2.0 * PI {
            add_arc(cursor, 2.0 * PI);
        }
    }
    let area = total[0];
    let centroid = Vec2::new(total[1] / area, total[2] / area);
    let polar_moment = total[3] - area * centroid.norm_squared();
    UnionProperties {
        area,
        centroid,
        polar_moment,
    }
}
