//! How wall bodies move: prescribed velocity profiles, free (dynamic) degrees of freedom, servos.

use crate::error::{check_finite, check_positive, GranularError, Result};
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// A prescribed velocity (vx, vy, omega) as a function of time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum VelocityProfile {
    /// Constant velocity.
    Constant {
        /// [m/s]
        vx: Real,
        /// [m/s]
        vy: Real,
        /// [rad/s] about the body's reference point.
        omega: Real,
    },
    /// Linear interpolation between `(t, vx, vy, omega)` points, held at the end values
    /// outside the given times (times strictly increasing).
    PiecewiseLinear(Vec<[Real; 4]>),
}

impl Default for VelocityProfile {
    fn default() -> Self {
        VelocityProfile::Constant {
            vx: 0.0,
            vy: 0.0,
            omega: 0.0,
        }
    }
}

impl VelocityProfile {
    /// Velocity at time `t`.
    pub fn at(&self, t: Real) -> [Real; 3] {
        match self {
            VelocityProfile::Constant { vx, vy, omega } => [*vx, *vy, *omega],
            VelocityProfile::PiecewiseLinear(points) => {
                let first = points[0];
                let last = points[points.len() - 1];
                if t <= first[0] {
                    return [first[1], first[2], first[3]];
                }
                if t >= last[0] {
                    return [last[1], last[2], last[3]];
                }
                let k = points.partition_point(|p| p[0] <= t);
                let (a, b) = (points[k - 1], points[k]);
                let w = (t - a[0]) / (b[0] - a[0]);
                [
                    a[1] + w * (b[1] - a[1]),
                    a[2] + w * (b[2] - a[2]),
                    a[3] + w * (b[3] - a[3]),
                ]
            }
        }
    }

    /// Checks the profile.
    pub fn validate(&self, name: &str) -> Result<()> {
        match self {
            VelocityProfile::Constant { vx, vy, omega } => {
                check_finite(&format!("{name}.vx"), *vx)?;
                check_finite(&format!("{name}.vy"), *vy)?;
                check_finite(&format!("{name}.omega"), *omega)?;
            }
            VelocityProfile::PiecewiseLinear(points) => {
                if points.is_empty() {
                    return Err(GranularError::invalid(
                        format!("{name}.points"),
                        "[]",
                        "at least one point",
                    ));
                }
                for (k, p) in points.iter().enumerate() {
                    for v in p {
                        check_finite(&format!("{name}.points[{k}]"), *v)?;
                    }
                    if k > 0 && p[0] <= points[k - 1][0] {
                        return Err(GranularError::invalid(
                            format!("{name}.points[{k}].t"),
                            p[0],
                            "times strictly increasing",
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// A servo on a translational degree of freedom that holds a normal stress on the material
/// (PFC's servo: v = G (sigma_target - sigma), G = alpha A / (sum kn dt)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Servo {
    /// Target compressive stress [Pa].
    pub target_stress: Real,
    /// Loaded length of the wall [m] (stress = force / (length x thickness)).
    pub length: Real,
    /// Out-of-plane thickness [m].
    pub thickness: Real,
    /// +1 or -1: the direction along the axis in which the wall pushes into the material.
    pub direction: Real,
    /// Relaxation factor alpha (0 < alpha <= 1; PFC uses 0.5).
    pub relaxation: Real,
    /// Largest speed the servo may command [m/s].
    pub max_speed: Real,
}

impl Servo {
    /// Checks the servo parameters.
    pub fn validate(&self, name: &str) -> Result<()> {
        check_positive(&format!("{name}.target_stress"), self.target_stress)?;
        check_positive(&format!("{name}.length"), self.length)?;
        check_positive(&format!("{name}.thickness"), self.thickness)?;
        check_positive(&format!("{name}.max_speed"), self.max_speed)?;
        if self.direction != 1.0 && self.direction != -1.0 {
            return Err(GranularError::invalid(
                format!("{name}.direction"),
                self.direction,
                "+1 or -1",
            ));
        }
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(GranularError::invalid(
                format!("{name}.relaxation"),
                self.relaxation,
                "0 < alpha <= 1",
            ));
        }
        Ok(())
    }
}

/// How one degree of freedom of a wall body moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum DofMode {
    /// Follows the velocity profile.
    #[default]
    Prescribed,
    /// Integrated from the reaction of the material, the applied load and gravity.
    Free,
    /// Servo-controlled to hold a stress (translational degrees of freedom only).
    Servo(Servo),
}

/// The motion of a wall body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct WallMotion {
    /// Prescribed velocity (for prescribed degrees of freedom).
    pub profile: VelocityProfile,
    /// x translation.
    pub x: DofMode,
    /// y translation.
    pub y: DofMode,
    /// Rotation about the reference point.
    pub rotation: DofMode,
}

impl WallMotion {
    /// A body that never moves.
    pub fn fixed() -> Self {
        WallMotion::default()
    }
    /// A body moving at constant velocity.
    pub fn constant(vx: Real, vy: Real, omega: Real) -> Self {
        WallMotion {
            profile: VelocityProfile::Constant { vx, vy, omega },
            ..Default::default()
        }
    }
    /// Whether any degree of freedom is free (needs mass properties).
    pub fn has_free_dof(&self) -> bool {
        matches!(self.x, DofMode::Free)
            || matches!(self.y, DofMode::Free)
            || matches!(self.rotation, DofMode::Free)
    }
}
