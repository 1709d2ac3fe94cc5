//! What the rig does to the bed beside the tools while a run goes: the constant-depth mode's
//! removal of the bodies above the level, and the glass side panels' friction as applied loads.

use super::RemovalLog;
use crate::scenario::{Scenario, VerticalStressName};
use crate::stepper::Stepper;
use crate::Error;
use granular_core::state::State;

/// The constant-depth mode: removes the bodies above the level (only touching the backend's
/// state when there are some, so that a GPU run re-uploads only then).
pub fn remove_excess(
    s: &Scenario,
    cd: &crate::scenario::ConstantDepthSpec,
    cpu: &mut Stepper,
    log: &mut RemovalLog,
) -> Result<(), Error> {
    let rule = cd.rule(s);
    let state = cpu.state().expect("uploaded");
    let flags = rule.excess(state);
    if !flags.contains(&true) {
        return Ok(());
    }
    let state = cpu.state_mut().expect("uploaded");
    let r = state
        .remove_bodies(&flags)
        .map_err(|e| Error::Run(format!("constant_depth: {e}")))?;
    log.removals += 1;
    log.bodies += r.bodies as u64;
    log.mass += r.mass;
    log.energy += r.energy;
    log.first_step.get_or_insert(state.step);
    log.last_step = Some(state.step);
    Ok(())
}

/// Sets the side-panel friction of `[side_friction]` as the bodies' applied loads.
pub fn apply_side_friction(
    sf: &crate::scenario::SideFrictionSpec,
    state: &mut State,
) -> Result<(), Error> {
    use rig::side_friction::{SidePanelFriction, VerticalStress};
    let b = &state.particles.bodies;
    if b.is_empty() {
        return Ok(());
    }
    let model = SidePanelFriction {
        friction_deg: sf.glass_friction_deg,
        lateral_ratio: sf.lateral_ratio,
        thickness: match state.params.mass_model {
            granular_core::body::MassModel::Disk { thickness } => thickness,
            granular_core::body::MassModel::Sphere => 1.0,
        },
        solid_fraction: sf.solid_fraction,
        velocity_scale: sf.velocity_scale,
    };
    let source = match sf.vertical_stress {
        VerticalStressName::Overburden => VerticalStress::Overburden {
            column_width: sf.column_width,
        },
        VerticalStressName::Measured => {
            let p = &state.particles.pebbles;
            let (mut lo, mut hi) = (
                granular_core::math::Vec2::repeat(f64::INFINITY),
                granular_core::math::Vec2::repeat(f64::NEG_INFINITY),
            );
            for k in 0..p.len() {
                let r = granular_core::math::Vec2::repeat(p.radius[k]);
                lo = lo.inf(&(p.pos[k] - r));
                hi = hi.sup(&(p.pos[k] + r));
            }
            let n = |a: f64, b: f64| (((b - a) / sf.column_width).ceil() as usize).max(1);
            VerticalStress::Measured {
                lo,
                hi,
                nx: n(lo.x, hi.x),
                ny: n(lo.y, hi.y),
            }
        }
        VerticalStressName::Janssen => VerticalStress::Janssen {
            column_width: sf.column_width,
        },
    };
    rig::side_friction::apply_side_friction(state, &model, &source)
        .map_err(|e| Error::Run(format!("side_friction: {e}")))?;
    Ok(())
}
