//! Unbalanced-force ratios and cycling to equilibrium.

use crate::backend::CpuBackend;
use crate::error::{GranularError, Result};
use crate::math::Real;
use crate::state::State;

/// PFC's unbalanced-force ratios.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnbalancedRatios {
    /// Mean unbalanced force over bodies / mean contact force over contacts.
    pub mean: Real,
    /// Max unbalanced force / max contact force.
    pub max: Real,
    /// Number of contacts with a force.
    pub contacts: usize,
}

/// The unbalanced-force ratios of the last step (unbalanced force = contact resultant + weight +
/// applied load;
/// bodies with a fixed degree of freedom are left out).
pub fn unbalanced_force_ratios(state: &State) -> UnbalancedRatios {
    let b = &state.particles.bodies;
    let g = state.params.gravity;
    let (mut sum_unbalanced, mut max_unbalanced, mut n_bodies) = (0.0, 0.0 as Real, 0usize);
    for k in 0..b.len() {
        if b.fixed[k] != 0 {
            continue;
        }
        let f = (b.force[k] + b.mass[k] * g + b.applied_force[k]).norm();
        sum_unbalanced += f;
        max_unbalanced = max_unbalanced.max(f);
        n_bodies += 1;
    }
    let (mut sum_contact, mut max_contact, mut n_contacts) = (0.0, 0.0 as Real, 0usize);
    for f in state.contacts.pairs.slots.iter().map(|s| s.force).chain(
        state
            .contacts
            .walls
            .slots
            .iter()
            .filter(|s| s.normal_stiffness > 0.0)
            .map(|s| s.force),
    ) {
        let m = f.norm();
        if m > 0.0 {
            sum_contact += m;
            max_contact = max_contact.max(m);
            n_contacts += 1;
        }
    }
    if n_contacts == 0 || n_bodies == 0 {
        return UnbalancedRatios {
            mean: Real::INFINITY,
            max: Real::INFINITY,
            contacts: 0,
        };
    }
    UnbalancedRatios {
        mean: (sum_unbalanced / n_bodies as Real) / (sum_contact / n_contacts as Real),
        max: max_unbalanced / max_contact,
        contacts: n_contacts,
    }
}

/// Steps until the mean unbalanced-force ratio falls below `threshold` (checked every
/// `check_every` steps), at most `max_steps`. Returns the steps taken and the final ratios.
pub fn cycle_to_equilibrium(
    backend: &mut CpuBackend,
    threshold: Real,
    check_every: u64,
    max_steps: u64,
) -> Result<(u64, UnbalancedRatios)> {
    if !(threshold > 0.0 && threshold.is_finite()) {
        return Err(GranularError::invalid(
            "equilibrium.ratio",
            threshold,
            "a ratio > 0",
        ));
    }
    if check_every == 0 {
        return Err(GranularError::invalid(
            "equilibrium.check_every",
            0,
            "at least 1 step",
        ));
    }
    let mut steps = 0;
    loop {
        let n = check_every.min(max_steps - steps);
        backend.with_state(|s, p| p.step(s, n))??;
        steps += n;
        let ratios = unbalanced_force_ratios(backend.state().expect("uploaded"));
        if ratios.mean < threshold || steps >= max_steps {
            return Ok((steps, ratios));
        }
    }
}
