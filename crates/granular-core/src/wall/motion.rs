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
/// (PFC's servo: v = G (sigma_target - sigma), G = alpha A / (sum kn dt)), optionally with a
/// memory of its last velocity: v_new = G (sigma_target - sigma) + m v.
///
/// A proportional servo lags a material that dilates (or settles) at a steady rate v_d by
/// v_d / G; the memory m carries the wall's velocity over, so the lag falls to (1 - m) v_d / G
/// (a leaky integral action). On a spring the loop u' = (1 - alpha + m) u - m u_prev is stable
/// for 0 < alpha < 2 (1 + m), 0 <= m < 1: memory widens the stable range, never narrows it.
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
    /// Fraction m of the wall's last velocity along the axis carried into the next
    /// (0 <= m < 1; 0 is PFC's proportional servo).
    pub velocity_memory: Real,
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
        if !(self.velocity_memory >= 0.0 && self.velocity_memory < 1.0) {
            return Err(GranularError::invalid(
                format!("{name}.velocity_memory"),
                self.velocity_memory,
                "0 <= m < 1",
            ));
        }
        Ok(())
    }
}

/// How a servo is stored (checkpoints, beds): a servo without memory is written exactly as
/// format 5 wrote every servo, one with memory as a variant of its own appended after, so files
/// written before the memory read unchanged and a run without it writes the same bytes.
#[derive(Serialize, Deserialize)]
enum DofModeStored {
    Prescribed,
    Free,
    Servo(ServoStored),
    ServoWithMemory(ServoStored, Real),
}

/// [`Servo`]'s fields but the memory, in their order.
#[derive(Serialize, Deserialize)]
struct ServoStored {
    target_stress: Real,
    length: Real,
    thickness: Real,
    direction: Real,
    relaxation: Real,
    max_speed: Real,
}

impl From<DofMode> for DofModeStored {
    fn from(mode: DofMode) -> Self {
        match mode {
            DofMode::Prescribed => DofModeStored::Prescribed,
            DofMode::Free => DofModeStored::Free,
            DofMode::Servo(s) => {
                let stored = ServoStored {
                    target_stress: s.target_stress,
                    length: s.length,
                    thickness: s.thickness,
                    direction: s.direction,
                    relaxation: s.relaxation,
                    max_speed: s.max_speed,
                };
                if s.velocity_memory == 0.0 {
                    DofModeStored::Servo(stored)
                } else {
                    DofModeStored::ServoWithMemory(stored, s.velocity_memory)
                }
            }
        }
    }
}

impl From<DofModeStored> for DofMode {
    fn from(stored: DofModeStored) -> Self {
        let servo = |s: ServoStored, velocity_memory| {
            DofMode::Servo(Servo {
                target_stress: s.target_stress,
                length: s.length,
                thickness: s.thickness,
                direction: s.direction,
                relaxation: s.relaxation,
                max_speed: s.max_speed,
                velocity_memory,
            })
        };
        match stored {
            DofModeStored::Prescribed => DofMode::Prescribed,
            DofModeStored::Free => DofMode::Free,
            DofModeStored::Servo(s) => servo(s, 0.0),
            DofModeStored::ServoWithMemory(s, m) => servo(s, m),
        }
    }
}

/// How one degree of freedom of a wall body moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(from = "DofModeStored", into = "DofModeStored")]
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

#[cfg(test)]
mod stored_tests {
    use super::*;

    fn servo(velocity_memory: Real) -> DofMode {
        DofMode::Servo(Servo {
            target_stress: 2000.0,
            length: 0.375,
            thickness: 0.2,
            direction: -1.0,
            relaxation: 1.0,
            max_speed: 0.05,
            velocity_memory,
        })
    }

    /// A servo without memory is stored as format 5 stored every servo (variant 2, then its six
    /// numbers), so older checkpoints and beds read unchanged; one with memory round-trips.
    #[test]
    fn a_servo_without_memory_is_stored_as_before() {
        let bytes = bincode::serialize(&servo(0.0)).unwrap();
        let mut format5 = 2u32.to_le_bytes().to_vec();
        for x in [2000.0f64, 0.375, 0.2, -1.0, 1.0, 0.05] {
            format5.extend(x.to_le_bytes());
        }
        assert_eq!(bytes, format5);
        assert_eq!(
            bincode::deserialize::<DofMode>(&format5).unwrap(),
            servo(0.0)
        );
        let with = servo(0.9);
        let back: DofMode = bincode::deserialize(&bincode::serialize(&with).unwrap()).unwrap();
        assert_eq!(back, with);
        for mode in [DofMode::Prescribed, DofMode::Free] {
            let back: DofMode = bincode::deserialize(&bincode::serialize(&mode).unwrap()).unwrap();
            assert_eq!(back, mode);
        }
    }
}
