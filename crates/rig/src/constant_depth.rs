//! The constant-depth mode of the thesis's special experiments (Sec. 5.3, after Osman 1964):
//! while the blade advances, the material rising above the immersed depth h is taken away, so no
//! heap forms and the draft can be compared with the theories, which know no heap. The rule: a
//! body whose centre of mass lies above `level` (the undisturbed surface, the blade's tip + h),
//! within an optional x window, is removed ([`State::remove_bodies`], which books the energy it
//! carries away in the ledger).

use crate::error::{finite, Result, RigError};
use granular_core::math::Real;
use granular_core::removal::Removal;
use granular_core::state::State;

/// Which material counts as risen above the immersed depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantDepth {
    /// The level above which material is removed [m] (rig axes).
    pub level: Real,
    /// Only bodies with centres in `x_min..=x_max` [m] (`None`: no bound).
    pub x_min: Option<Real>,
    /// See `x_min`.
    pub x_max: Option<Real>,
}

impl ConstantDepth {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        finite("constant_depth.level", self.level)?;
        if let (Some(lo), Some(hi)) = (self.x_min, self.x_max) {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(RigError::invalid(
                    "constant_depth.x_range",
                    format!("[{lo}, {hi}]"),
                    "finite bounds with x_min < x_max",
                ));
            }
        }
        Ok(())
    }

    /// One flag per body: whether its centre of mass lies above the level (within the window).
    pub fn excess(&self, state: &State) -> Vec<bool> {
        state
            .particles
            .bodies
            .pos
            .iter()
            .map(|p| {
                p.y > self.level
                    && self.x_min.is_none_or(|lo| p.x >= lo)
                    && self.x_max.is_none_or(|hi| p.x <= hi)
            })
            .collect()
    }

    /// Removes the excess material from `state` (between steps).
    pub fn remove_excess(&self, state: &mut State) -> Result<Removal> {
        self.validate()?;
        let flags = self.excess(state);
        Ok(state.remove_bodies(&flags)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use granular_core::prelude::*;

    /// A column of disks of radius 5 mm at x = 0.1, 0.2, 0.3, centres at y = 0.005 + 0.01 k.
    fn columns() -> State {
        let grain = Material::linear("grain", 1000.0, 1e5, 1e5, 0.3);
        let table = MaterialTable::new(vec![grain], vec![]).unwrap();
        let mut s = State::new(SimParams::default(), table).unwrap();
        for x in [0.1, 0.2, 0.3] {
            for k in 0..10 {
                let pos = Vec2::new(x, 0.005 + 0.01 * k as f64);
                s.particles
                    .add_disk(&s.materials, 0, pos, 0.005, MassModel::default())
                    .unwrap();
            }
        }
        s
    }

    #[test]
    fn removes_exactly_the_bodies_above_the_level_in_the_window() {
        let mut s = columns();
        let mass = s.particles.bodies.mass[0];
        // Level 0.07: centres at 0.075, 0.085, 0.095 are above it in each column.
        let all = ConstantDepth {
            level: 0.07,
            x_min: None,
            x_max: None,
        };
        assert_eq!(all.excess(&s).iter().filter(|&&f| f).count(), 9);
        let window = ConstantDepth {
            x_min: Some(0.15),
            x_max: Some(0.35),
            ..all
        };
        let r = window.remove_excess(&mut s).unwrap();
        assert_eq!(r.bodies, 6);
        assert!((r.mass - 6.0 * mass).abs() < 1e-15);
        let b = &s.particles.bodies;
        assert_eq!(b.len(), 24);
        let top = |x: f64| {
            b.pos
                .iter()
                .filter(|p| (p.x - x).abs() < 1e-9)
                .map(|p| p.y)
                .fold(0.0, f64::max)
        };
        assert!((top(0.1) - 0.095).abs() < 1e-12, "outside the window: kept");
        assert!((top(0.2) - 0.065).abs() < 1e-12 && (top(0.3) - 0.065).abs() < 1e-12);
        // Nothing is left above the level: a second pass removes nothing.
        assert_eq!(window.remove_excess(&mut s).unwrap().bodies, 0);
    }

    #[test]
    fn a_reversed_window_is_an_error() {
        let cd = ConstantDepth {
            level: 0.07,
            x_min: Some(0.3),
            x_max: Some(0.1),
        };
        let e = cd.remove_excess(&mut columns()).unwrap_err().to_string();
        assert!(
            e.contains("constant_depth.x_range") && e.contains("x_min < x_max"),
            "{e}"
        );
    }
}
