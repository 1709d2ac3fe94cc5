//! Small-rake criterion, dimensionless forces (Fig. 5.14) and the optimum rake angle.

use crate::error::SoilError;
use crate::minimize::minimize_scan;
use crate::params::{BladeForce, SoilParams};
use serde::{Deserialize, Serialize};

/// A blade-force method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Rankine (smooth vertical blade only).
    Rankine,
    /// Coulomb wedge.
    Coulomb,
    /// Perumpral et al. (1983).
    Perumpral,
    /// Ohde's log spiral.
    LogSpiral,
    /// Method of characteristics (default options).
    Characteristics,
}

impl Method {
    /// Parse a CLI name.
    pub fn from_name(s: &str) -> Option<Method> {
        match s {
            "rankine" => Some(Method::Rankine),
            "coulomb" => Some(Method::Coulomb),
            "perumpral" => Some(Method::Perumpral),
            "logspiral" | "log-spiral" => Some(Method::LogSpiral),
            "characteristics" | "plasticity" => Some(Method::Characteristics),
            _ => None,
        }
    }
    /// CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rankine => "rankine",
            Method::Coulomb => "coulomb",
            Method::Perumpral => "perumpral",
            Method::LogSpiral => "logspiral",
            Method::Characteristics => "characteristics",
        }
    }
    /// Blade force by this method.
    pub fn force(&self, p: &SoilParams) -> Result<BladeForce, SoilError> {
        match self {
            Method::Rankine => crate::rankine::rankine(p),
            Method::Coulomb => crate::wedge::coulomb(p).map(|s| s.force),
            Method::Perumpral => crate::wedge::perumpral(p).map(|s| s.force),
            Method::LogSpiral => crate::logspiral::logspiral(p).map(|s| s.force),
            Method::Characteristics => crate::characteristics::characteristics(p).map(|s| s.force),
        }
    }
}

/// Largest "small" rake angle [deg]: `90 - (delta + asin(sin delta / sin phi))/2` (Eq. C.38);
/// at or below it the blade zone overlaps the Rankine zone and no fan exists at O.
pub fn small_rake_limit_deg(phi_deg: f64, delta_deg: f64) -> Result<f64, SoilError> {
    let p = SoilParams::granular(phi_deg, delta_deg, 90.0, 1.0);
    p.validate(90.0)?;
    let (ph, d) = (p.phi(), p.delta());
    Ok(90.0 - 0.5 * (d + (d.sin() / ph.sin()).clamp(-1.0, 1.0).asin()).to_degrees())
}

/// Whether `p.alpha_deg` is a small rake angle (`alpha <= small_rake_limit_deg`).
pub fn is_small_rake_angle(p: &SoilParams) -> Result<bool, SoilError> {
    Ok(p.alpha_deg <= small_rake_limit_deg(p.phi_deg, p.delta_deg)?)
}

/// Dimensionless force `F / (gamma B H^2)` for blade height `blade_height` (Eq. 5.4).
pub fn dimensionless_force(
    method: Method,
    p: &SoilParams,
    blade_height: f64,
) -> Result<f64, SoilError> {
    if !(blade_height.is_finite() && blade_height > 0.0) {
        return Err(SoilError::range("H", blade_height, " m", "H > 0"));
    }
    let f = method.force(p)?;
    Ok(f.f / (p.gamma() * p.width * blade_height * blade_height))
}

/// Rake angle [deg] that minimises the draft force `Fx` at fixed depth, searched on
/// `[1, 90]` (Coulomb and Perumpral: `[1, 175]`). Returns `(alpha_deg, Fx)`.
pub fn optimum_rake_angle(method: Method, p: &SoilParams) -> Result<(f64, f64), SoilError> {
    p.validate(179.0)?;
    let hi = match method {
        Method::Coulomb | Method::Perumpral => 175.0,
        _ => 90.0,
    };
    let obj = |a: f64| {
        let q = SoilParams { alpha_deg: a, ..*p };
        method.force(&q).map(|f| f.fx).unwrap_or(f64::INFINITY)
    };
    minimize_scan(obj, 1.0, hi, 90, 1e-9)
        .ok_or_else(|| SoilError::NoSolution("no rake angle gives a finite draft".into()))
}
