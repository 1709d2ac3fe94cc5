//! Rankine passive state against a smooth vertical blade (App. C.1.4).

use crate::error::SoilError;
use crate::params::{BladeForce, SoilParams};

fn check(p: &SoilParams) -> Result<(), SoilError> {
    p.validate(90.0)?;
    if (p.alpha_deg - 90.0).abs() > 1e-9 {
        return Err(SoilError::range(
            "alpha",
            p.alpha_deg,
            " deg",
            "alpha = 90 for Rankine (smooth vertical blade)",
        ));
    }
    if p.delta_deg != 0.0 {
        return Err(SoilError::range(
            "delta",
            p.delta_deg,
            " deg",
            "delta = 0 for Rankine (smooth vertical blade)",
        ));
    }
    if p.adhesion != 0.0 {
        return Err(SoilError::range(
            "adhesion",
            p.adhesion,
            " Pa",
            "adhesion = 0 for Rankine (smooth vertical blade)",
        ));
    }
    Ok(())
}

/// Horizontal passive pressure at depth `z` below the surface [Pa]:
/// `sigma = (gamma z + q) Np + 2 c sqrt(Np)`.
pub fn rankine_pressure(p: &SoilParams, z: f64) -> Result<f64, SoilError> {
    check(p)?;
    if !(z >= 0.0 && z <= p.depth) {
        return Err(SoilError::range(
            "z",
            z,
            " m",
            format!("0 <= z <= depth = {}", p.depth),
        ));
    }
    let np = p.np();
    Ok((p.gamma() * z + p.surcharge) * np + 2.0 * p.cohesion * np.sqrt())
}

/// `n + 1` samples `(z, sigma)` of the pressure distribution from the surface to the tip.
pub fn rankine_pressure_distribution(
    p: &SoilParams,
    n: usize,
) -> Result<Vec<(f64, f64)>, SoilError> {
    check(p)?;
    let n = n.max(1);
    (0..=n)
        .map(|i| {
            let z = p.depth * i as f64 / n as f64;
            rankine_pressure(p, z).map(|s| (z, s))
        })
        .collect()
}

/// Rankine passive force on a smooth vertical blade, with cohesion and surcharge.
/// `F = B [0.5 gamma h^2 Np + (q Np + 2 c sqrt(Np)) h]`; rupture plane at 45 - phi/2.
pub fn rankine(p: &SoilParams) -> Result<BladeForce, SoilError> {
    check(p)?;
    let np = p.np();
    let h = p.depth;
    let fg = 0.5 * p.gamma() * h * h * np * p.width;
    let fu = (p.surcharge * np + 2.0 * p.cohesion * np.sqrt()) * h * p.width;
    let f = fg + fu;
    // Triangular part acts at h/3 above the tip, uniform part at h/2.
    let a = (fg * h / 3.0 + fu * h / 2.0) / f;
    let beta = 45.0 - 0.5 * p.phi_deg;
    let x_e = h / beta.to_radians().tan();
    BladeForce::from_normal_shear(
        "rankine",
        p,
        f,
        0.0,
        a,
        Some(beta),
        vec![[0.0, 0.0], [x_e, h]],
    )
}
