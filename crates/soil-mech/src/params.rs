//! Input parameters and the common result type.

use crate::error::SoilError;
use serde::{Deserialize, Serialize};

/// Standard gravity used by default [m/s^2].
pub const G_STD: f64 = 9.81;

/// Plain parameter struct shared by all blade models. Angles in degrees, SI otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SoilParams {
    /// Internal friction angle phi [deg], 0 < phi < 90.
    pub phi_deg: f64,
    /// Blade-material friction angle delta [deg], 0 <= delta <= phi.
    pub delta_deg: f64,
    /// Rake angle alpha of the blade face from the horizontal [deg] (90 = vertical).
    pub alpha_deg: f64,
    /// Immersed depth h of the blade tip below the free surface [m], > 0.
    pub depth: f64,
    /// Blade width B [m], > 0.
    pub width: f64,
    /// Bulk density rho [kg/m^3], > 0.
    pub density: f64,
    /// Cohesion c [Pa], >= 0.
    pub cohesion: f64,
    /// Blade-material adhesion ca [Pa], >= 0.
    pub adhesion: f64,
    /// Surcharge q on the free surface [Pa], >= 0.
    pub surcharge: f64,
    /// Blade speed V [m/s], >= 0 (used by the inertial / dynamic models).
    pub velocity: f64,
    /// Heave height G above the original surface at the blade [m], >= 0 (Perumpral).
    pub heave: f64,
    /// Lateral earth-pressure coefficient K (Perumpral side wedges); `None` = Jaky's
    /// at-rest value `1 - sin(phi)`.
    pub k_lateral: Option<f64>,
    /// Gravitational acceleration [m/s^2], > 0.
    pub gravity: f64,
}

impl Default for SoilParams {
    /// Corn of the thesis (Table 4.1) against a vertical steel blade, h = 200 mm, B = 200 mm.
    fn default() -> Self {
        SoilParams {
            phi_deg: 26.4,
            delta_deg: 14.3,
            alpha_deg: 90.0,
            depth: 0.2,
            width: 0.2,
            density: 778.0,
            cohesion: 0.0,
            adhesion: 0.0,
            surcharge: 0.0,
            velocity: 0.0,
            heave: 0.0,
            k_lateral: None,
            gravity: G_STD,
        }
    }
}

impl SoilParams {
    /// Cohesionless soil with the given angles (deg) and depth, other fields default.
    pub fn granular(phi_deg: f64, delta_deg: f64, alpha_deg: f64, depth: f64) -> Self {
        SoilParams {
            phi_deg,
            delta_deg,
            alpha_deg,
            depth,
            ..Default::default()
        }
    }

    /// phi in radians.
    pub fn phi(&self) -> f64 {
        self.phi_deg.to_radians()
    }
    /// delta in radians.
    pub fn delta(&self) -> f64 {
        self.delta_deg.to_radians()
    }
    /// alpha in radians.
    pub fn alpha(&self) -> f64 {
        self.alpha_deg.to_radians()
    }
    /// Unit weight gamma = rho g [N/m^3].
    pub fn gamma(&self) -> f64 {
        self.density * self.gravity
    }
    /// Blade length wetted by the material, h / sin(alpha) [m].
    pub fn blade_length(&self) -> f64 {
        self.depth / self.alpha().sin()
    }
    /// Lateral coefficient K (Jaky's 1 - sin(phi) by default).
    pub fn k(&self) -> f64 {
        self.k_lateral.unwrap_or(1.0 - self.phi().sin())
    }
    /// Rankine passive coefficient Np = tan^2(45 + phi/2).
    pub fn np(&self) -> f64 {
        let t = (std::f64::consts::FRAC_PI_4 + 0.5 * self.phi()).tan();
        t * t
    }
    /// Reference force 0.5 gamma h^2 B used to define Kp [N].
    pub fn kp_reference(&self) -> f64 {
        0.5 * self.gamma() * self.depth * self.depth * self.width
    }

    /// Validate the common ranges; `alpha_max_deg` is the method's largest rake angle.
    pub fn validate(&self, alpha_max_deg: f64) -> Result<(), SoilError> {
        let fin = |name: &'static str, v: f64, unit: &'static str| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(SoilError::range(name, v, unit, "a finite number"))
            }
        };
        fin("phi", self.phi_deg, " deg")?;
        fin("delta", self.delta_deg, " deg")?;
        fin("alpha", self.alpha_deg, " deg")?;
        fin("depth", self.depth, " m")?;
        fin("width", self.width, " m")?;
        fin("density", self.density, " kg/m^3")?;
        fin("cohesion", self.cohesion, " Pa")?;
        fin("adhesion", self.adhesion, " Pa")?;
        fin("surcharge", self.surcharge, " Pa")?;
        fin("velocity", self.velocity, " m/s")?;
        fin("heave", self.heave, " m")?;
        fin("gravity", self.gravity, " m/s^2")?;
        if !(self.phi_deg > 0.0 && self.phi_deg < 90.0) {
            return Err(SoilError::range(
                "phi",
                self.phi_deg,
                " deg",
                "0 < phi < 90",
            ));
        }
        if !(self.delta_deg >= 0.0 && self.delta_deg <= self.phi_deg) {
            return Err(SoilError::range(
                "delta",
                self.delta_deg,
                " deg",
                format!("0 <= delta <= phi = {}", self.phi_deg),
            ));
        }
        if !(self.alpha_deg > 0.0 && self.alpha_deg <= alpha_max_deg) {
            return Err(SoilError::range(
                "alpha",
                self.alpha_deg,
                " deg",
                format!("0 < alpha <= {alpha_max_deg}"),
            ));
        }
        let pos = |name: &'static str, v: f64, unit: &'static str| {
            if v > 0.0 {
                Ok(())
            } else {
                Err(SoilError::range(name, v, unit, format!("{name} > 0")))
            }
        };
        let nonneg = |name: &'static str, v: f64, unit: &'static str| {
            if v >= 0.0 {
                Ok(())
            } else {
                Err(SoilError::range(name, v, unit, format!("{name} >= 0")))
            }
        };
        pos("depth", self.depth, " m")?;
        pos("width", self.width, " m")?;
        pos("density", self.density, " kg/m^3")?;
        pos("gravity", self.gravity, " m/s^2")?;
        nonneg("cohesion", self.cohesion, " Pa")?;
        nonneg("adhesion", self.adhesion, " Pa")?;
        nonneg("surcharge", self.surcharge, " Pa")?;
        nonneg("velocity", self.velocity, " m/s")?;
        nonneg("heave", self.heave, " m")?;
        if let Some(k) = self.k_lateral {
            if !(k.is_finite() && k >= 0.0) {
                return Err(SoilError::range("K", k, "", "a finite K >= 0"));
            }
        }
        Ok(())
    }
}

/// Blade force returned by every model (force of the blade on the material).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BladeForce {
    /// Model name.
    pub method: String,
    /// Horizontal component along the direction of travel [N].
    #[serde(rename = "Fx")]
    pub fx: f64,
    /// Vertical component, + up [N].
    #[serde(rename = "Fy")]
    pub fy: f64,
    /// Magnitude of the total blade force [N].
    #[serde(rename = "F")]
    pub f: f64,
    /// Component normal to the blade face, into the material [N].
    #[serde(rename = "Fn")]
    pub fn_normal: f64,
    /// Component along the blade face, + towards the tip (down the face) [N].
    #[serde(rename = "Fs")]
    pub fs_tangential: f64,
    /// Dimensionless coefficient F / (0.5 gamma h^2 B).
    #[serde(rename = "Kp")]
    pub kp: f64,
    /// Rupture angle from the horizontal [deg] (planar methods: the plane through the tip;
    /// curved methods: the chord from the tip to where the rupture line meets the surface).
    pub rupture_angle_deg: Option<f64>,
    /// Height of the point of application above the blade tip [m].
    pub application_height: f64,
    /// Rupture line in the tip frame (x forward, y up), from the tip to the free surface [m].
    pub rupture_line: Vec<[f64; 2]>,
}

impl BladeForce {
    /// Build from the normal and tangential (down-the-face) components on a blade of rake
    /// angle `alpha` [rad].
    pub(crate) fn from_normal_shear(
        method: &str,
        p: &SoilParams,
        fnorm: f64,
        fshear: f64,
        application_height: f64,
        rupture_angle_deg: Option<f64>,
        rupture_line: Vec<[f64; 2]>,
    ) -> Result<Self, SoilError> {
        let a = p.alpha();
        // Normal into the material (forward-up) and down-the-face unit vectors, y up.
        let (nx, ny) = (a.sin(), a.cos());
        let (tx, ty) = (a.cos(), -a.sin());
        let fx = fnorm * nx + fshear * tx;
        let fy = fnorm * ny + fshear * ty;
        let f = fx.hypot(fy);
        let out = BladeForce {
            method: method.to_string(),
            fx: crate::error::finite(fx, "Fx")?,
            fy: crate::error::finite(fy, "Fy")?,
            f: crate::error::finite(f, "F")?,
            fn_normal: fnorm,
            fs_tangential: fshear,
            kp: crate::error::finite(f / p.kp_reference(), "Kp")?,
            rupture_angle_deg,
            application_height: crate::error::finite(application_height, "application height")?,
            rupture_line,
        };
        if out.fn_normal < 0.0 {
            return Err(SoilError::NoSolution(format!(
                "{method}: negative normal force {:.4e} N on the blade",
                out.fn_normal
            )));
        }
        Ok(out)
    }
}
