//! Analytical bucket energy breakdown (App. G, after Rowlands 1991).
//!
//! Payload enters at a constant rate over the drag `x_fill`; material purely frictional.
//! * potential: `Ep = (Wb + Wp/2) x_fill sin(beta)` (Eqs. G.1-G.3)
//! * acceleration: `Ea = (Wb + Wp) Vx^2 / (2 g)` (Eq. G.5)
//! * bottom, outside: `tan(delta) cos(beta) (Wb + Wp/2) x_fill` (Eqs. G.6-G.7)
//! * bottom, inside: payload only, over the first half of the drag:
//!   `tan(delta) cos(beta) Wp x_fill / 8`
//! * sides, outside (two): `N = 0.5 gamma L (H x / x_fill)^2 Kc` with the Coulomb vertical-wall
//!   coefficient `Kc = [cos(phi) / (sqrt(cos delta) - sqrt(sin(phi + delta) sin(phi)))]^2`
//!   (Eq. G.8-G.9): `2 tan(delta) 0.5 gamma L H^2 Kc x_fill / 3`
//! * sides, inside (two): L and H halved (factor 1/8)
//! * teeth: `N = gamma B Kr (H x / x_fill)^2` (Eq. G.11): `tan(delta) gamma B Kr H^2 x_fill / 3`
//! * material-material friction: the remainder of the given total.

use crate::error::SoilError;
use serde::{Deserialize, Serialize};

/// Parameters of Table G.1 (defaults = the thesis values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BucketEnergyParams {
    /// Total boundary energy from the simulation [J].
    pub total_energy: f64,
    /// Total drag (fill) distance [m].
    pub x_fill: f64,
    /// Drag angle [deg].
    pub beta_deg: f64,
    /// Bucket weight [N].
    pub wb: f64,
    /// Bulk density [kg/m^3].
    pub density: f64,
    /// Total bucket volume [m^3] (payload Wp = rho g Vol).
    pub volume: f64,
    /// Drag speed [m/s].
    pub vx: f64,
    /// Material-bucket friction angle [deg].
    pub delta_deg: f64,
    /// Internal friction angle [deg].
    pub phi_deg: f64,
    /// Bucket length L [m].
    pub length: f64,
    /// Bucket (tooth and lip) width B [m].
    pub width: f64,
    /// Bucket height H [m].
    pub height: f64,
    /// Tooth length [m] (informative; the Hettiaratchi-Reece form uses the depth).
    pub tooth_length: f64,
    /// Tooth rake (attack) angle [deg].
    pub tooth_angle_deg: f64,
    /// Tooth factor Kr of `F = gamma B Kr d^2`; `None` = Coulomb `Kp/2` at the tooth angle.
    pub kr: Option<f64>,
    /// Gravity [m/s^2].
    pub gravity: f64,
}

impl Default for BucketEnergyParams {
    fn default() -> Self {
        BucketEnergyParams {
            total_energy: 100.0,
            x_fill: 0.8,
            beta_deg: 10.0,
            wb: 0.0,
            density: 778.0,
            volume: 13.1e-3,
            vx: 0.01,
            delta_deg: 14.3,
            phi_deg: 23.6,
            length: 0.22,
            width: 0.2,
            height: 0.22,
            tooth_length: 0.042,
            tooth_angle_deg: 40.0,
            kr: None,
            gravity: crate::params::G_STD,
        }
    }
}

/// Energy breakdown [J].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BucketEnergy {
    /// Maximum payload Wp = rho g Vol [N].
    pub payload: f64,
    /// Potential energy.
    pub potential: f64,
    /// Acceleration (kinetic) energy.
    pub acceleration: f64,
    /// Friction, outside bottom.
    pub friction_bottom_outside: f64,
    /// Friction, inside bottom.
    pub friction_bottom_inside: f64,
    /// Friction, both outer sides.
    pub friction_sides_outside: f64,
    /// Friction, both inner sides.
    pub friction_sides_inside: f64,
    /// Friction on the teeth and lip.
    pub friction_teeth: f64,
    /// Sum of the bucket-material friction terms.
    pub friction_bucket_material: f64,
    /// Material-material friction = total - the rest.
    pub friction_material_material: f64,
    /// Kr used for the teeth.
    pub kr: f64,
}

/// App. G breakdown. Errors if an input is out of range or the remainder is negative.
pub fn bucket_energy_breakdown(b: &BucketEnergyParams) -> Result<BucketEnergy, SoilError> {
    let pos = |name: &'static str, v: f64, unit: &'static str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SoilError::range(name, v, unit, format!("{name} > 0")))
        }
    };
    pos("total_energy", b.total_energy, " J")?;
    pos("x_fill", b.x_fill, " m")?;
    pos("density", b.density, " kg/m^3")?;
    pos("volume", b.volume, " m^3")?;
    pos("length", b.length, " m")?;
    pos("width", b.width, " m")?;
    pos("height", b.height, " m")?;
    pos("gravity", b.gravity, " m/s^2")?;
    if !(b.wb.is_finite() && b.wb >= 0.0) {
        return Err(SoilError::range("wb", b.wb, " N", "wb >= 0"));
    }
    if !(b.beta_deg.is_finite() && b.beta_deg >= 0.0 && b.beta_deg < 90.0) {
        return Err(SoilError::range(
            "beta",
            b.beta_deg,
            " deg",
            "0 <= beta < 90",
        ));
    }
    let p = crate::params::SoilParams::granular(b.phi_deg, b.delta_deg, b.tooth_angle_deg, 1.0);
    p.validate(90.0)?;
    let kr = match b.kr {
        Some(k) if k.is_finite() && k >= 0.0 => k,
        Some(k) => return Err(SoilError::range("kr", k, "", "kr >= 0")),
        None => {
            crate::wedge::coulomb_kp_closed_form(b.phi_deg, b.delta_deg, b.tooth_angle_deg)? / 2.0
        }
    };
    let gam = b.density * b.gravity;
    let wp = gam * b.volume;
    let (beta, d, ph) = (
        b.beta_deg.to_radians(),
        b.delta_deg.to_radians(),
        b.phi_deg.to_radians(),
    );
    let td = d.tan();
    let potential = (b.wb + 0.5 * wp) * b.x_fill * beta.sin();
    let acceleration = (b.wb + wp) / b.gravity * b.vx * b.vx / 2.0;
    let fbo = td * beta.cos() * (b.wb + 0.5 * wp) * b.x_fill;
    let fbi = td * beta.cos() * wp * b.x_fill / 8.0;
    let kc = (ph.cos() / (d.cos().sqrt() - ((ph + d).sin() * ph.sin()).sqrt())).powi(2);
    let side = td * 0.5 * gam * b.length * b.height * b.height * kc * b.x_fill / 3.0;
    let fso = 2.0 * side;
    let fsi = 2.0 * side / 8.0;
    let ft = td * gam * b.width * kr * b.height * b.height * b.x_fill / 3.0;
    let fbm = fbo + fbi + fso + fsi + ft;
    let mm = b.total_energy - potential - acceleration - fbm;
    if mm < 0.0 {
        return Err(SoilError::NoSolution(format!(
            "the analytical terms ({:.3} J) exceed the total energy {} J",
            potential + acceleration + fbm,
            b.total_energy
        )));
    }
    Ok(BucketEnergy {
        payload: wp,
        potential,
        acceleration,
        friction_bottom_outside: fbo,
        friction_bottom_inside: fbi,
        friction_sides_outside: fso,
        friction_sides_inside: fsi,
        friction_teeth: ft,
        friction_bucket_material: fbm,
        friction_material_material: mm,
        kr,
    })
}
