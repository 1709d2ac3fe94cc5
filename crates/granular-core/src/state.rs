//! The simulation state: every set the pipeline touches, apart from the stateless pipeline.

use crate::body::{MassModel, Particles};
use crate::contact::{ContactStore, MaterialTable};
use crate::energy::EnergyLedger;
use crate::error::{check_non_negative, check_positive, GranularError, Result};
use crate::math::{Real, Vec2};
use crate::wall::WallSet;
use serde::{Deserialize, Serialize};

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TimeStep {
    /// A fixed step [s].
    Fixed(Real),
    /// PFC's critical-step estimate times a safety factor, re-evaluated as contacts change.
    Auto {
        /// Safety factor (PFC's default is 0.8).
        safety: Real,
    },
    /// The coupled bound on the critical step
    /// ([`coupled_critical_time_step`](crate::integrate::coupled_critical_time_step): 2 /
    /// omega_max, each body's translations and rotation coupled) times a safety factor,
    /// re-evaluated as contacts change: a step below the bound is stable, where PFC's estimate
    /// keeps a margin of sqrt 2 to 2 that the safety factor then adds to.
    Coupled {
        /// Safety factor (0 < safety <= 1).
        safety: Real,
    },
}

/// Damping applied to the bodies' equations of motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct BodyDamping {
    /// PFC local non-viscous damping coefficient alpha (0 = none; the thesis uses 0.7).
    pub local: Real,
    /// Mass-proportional viscous damping rate c: F = -c m v, M = -c I omega [1/s].
    pub viscous_rate: Real,
}

/// Global parameters of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Gravity [m/s^2].
    pub gravity: Vec2,
    /// Time-step rule.
    pub time_step: TimeStep,
    /// Allow a fixed step above the critical estimate.
    pub allow_unstable_time_step: bool,
    /// Neighbour-list skin [m].
    pub skin: Real,
    /// Body damping.
    pub damping: BodyDamping,
    /// Mass model of the disks (thickness).
    pub mass_model: MassModel,
    /// Steps between re-evaluations of the automatic time step.
    pub time_step_interval: u64,
    /// Track the energy ledger (a few percent of run time).
    pub track_energy: bool,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            gravity: Vec2::new(0.0, -9.81),
            time_step: TimeStep::Auto { safety: 0.8 },
            allow_unstable_time_step: false,
            skin: 0.0,
            damping: BodyDamping {
                local: 0.7,
                viscous_rate: 0.0,
            },
            mass_model: MassModel::Disk { thickness: 1.0 },
            time_step_interval: 100,
            track_energy: true,
        }
    }
}

impl SimParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        crate::error::check_finite("gravity.x", self.gravity.x)?;
        crate::error::check_finite("gravity.y", self.gravity.y)?;
        match self.time_step {
            TimeStep::Fixed(dt) => check_positive("time_step", dt)?,
            TimeStep::Auto { safety } | TimeStep::Coupled { safety } => {
                if !(safety > 0.0 && safety <= 1.0) {
                    return Err(GranularError::invalid(
                        "safety_factor",
                        safety,
                        "0 < safety <= 1",
                    ));
                }
            }
        }
        check_non_negative("skin", self.skin)?;
        let alpha = self.damping.local;
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            return Err(GranularError::invalid(
                "local_damping",
                alpha,
                "0 <= alpha < 1",
            ));
        }
        check_non_negative("viscous_damping_rate", self.damping.viscous_rate)?;
        check_positive("thickness", self.mass_model.thickness())?;
        if self.time_step_interval == 0 {
            return Err(GranularError::invalid(
                "time_step_interval",
                0,
                "at least 1 step",
            ));
        }
        Ok(())
    }
}

/// Everything that defines a running simulation; a checkpoint is this, serialized.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Global parameters.
    pub params: SimParams,
    /// Materials and the pair table.
    pub materials: MaterialTable,
    /// Bodies and pebbles.
    pub particles: Particles,
    /// Walls.
    pub walls: WallSet,
    /// Contacts with their history.
    pub contacts: ContactStore,
    /// The energy ledger.
    pub energy: EnergyLedger,
    /// Simulated time [s].
    pub time: Real,
    /// Steps taken.
    pub step: u64,
    /// Current time step [s] (0 before the first estimate).
    pub dt: Real,
}

impl State {
    /// An empty state with the given parameters and materials.
    pub fn new(params: SimParams, materials: MaterialTable) -> Result<Self> {
        params.validate()?;
        Ok(State {
            params,
            materials,
            particles: Particles::default(),
            walls: WallSet::default(),
            contacts: ContactStore {
                skin: params.skin,
                stale: true,
                ..Default::default()
            },
            energy: EnergyLedger::default(),
            time: 0.0,
            step: 0,
            dt: 0.0,
        })
    }

    /// A hash of the full dynamic state: body poses and velocities, wall poses and velocities,
    /// contact histories (by pair), every energy term, time and time step. Equal hashes mean
    /// bitwise-equal runs; the hash does not depend on the neighbour-list rebuild schedule.
    /// The algorithm is fixed (XXH3-64 over the little-endian words, in the order below), so
    /// that hashes recorded by one build compare with another's (std's `DefaultHasher` is
    /// unspecified across Rust releases).
    pub fn state_hash(&self) -> u64 {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        let b = &self.particles.bodies;
        for k in 0..b.len() {
            for v in [
                b.pos[k].x, b.pos[k].y, b.vel[k].x, b.vel[k].y, b.angle[k], b.omega[k],
            ] {
                h.update(&v.to_bits().to_le_bytes());
            }
        }
        for w in &self.walls.bodies {
            for v in [w.pos.x, w.pos.y, w.angle, w.vel.x, w.vel.y, w.omega] {
                h.update(&v.to_bits().to_le_bytes());
            }
        }
        // Contact histories, keyed by the pair (not the slot, whose position depends on the
        // rebuild schedule); pairs without history are skipped for the same reason.
        let pairs = &self.contacts.pairs;
        for i in 0..pairs.start.len().saturating_sub(1) {
            for s in pairs.row(i) {
                let slot = &pairs.slots[s];
                if slot.history != Default::default() {
                    h.update(&(i as u64).to_le_bytes());
                    h.update(&slot.other.to_le_bytes());
                    h.update(&(slot.history.shear_force.to_bits()).to_le_bytes());
                    h.update(&(slot.history.rolling_moment.to_bits()).to_le_bytes());
                }
            }
        }
        let walls = &self.contacts.walls;
        for i in 0..walls.start.len().saturating_sub(1) {
            for s in walls.row(i) {
                let slot = &walls.slots[s];
                if slot.history != Default::default() {
                    h.update(&(i as u64).to_le_bytes());
                    h.update(&slot.element.to_le_bytes());
                    h.update(&(slot.history.shear_force.to_bits()).to_le_bytes());
                    h.update(&(slot.history.rolling_moment.to_bits()).to_le_bytes());
                }
            }
        }
        // The bonds (only where there are or were some: the hashes of runs without bonds are
        // those recorded before bonds existed).
        let bonds = &self.contacts.bonds;
        if !bonds.bonds.is_empty() || !bonds.breaks.is_empty() {
            for b in &bonds.bonds {
                h.update(&b.i.to_le_bytes());
                h.update(&b.j.to_le_bytes());
                for v in [b.force.normal, b.force.shear, b.force.moment] {
                    h.update(&v.to_bits().to_le_bytes());
                }
            }
            h.update(&(bonds.breaks.len() as u64).to_le_bytes());
            for v in [self.energy.strain_bond, self.energy.bond_breakage] {
                h.update(&v.to_bits().to_le_bytes());
            }
        }
        let e = &self.energy;
        for part in &e.boundary {
            h.update(&(part[0].to_bits()).to_le_bytes());
            h.update(&(part[1].to_bits()).to_le_bytes());
        }
        for v in [
            self.time,
            self.dt,
            e.body,
            e.applied,
            e.strain_normal,
            e.strain_shear,
            e.kinetic_translation,
            e.kinetic_rotation,
            e.friction_particle_particle,
            e.friction_particle_wall,
            e.damping_local,
            e.damping_viscous,
            e.removed,
            e.initial,
        ] {
            h.update(&v.to_bits().to_le_bytes());
        }
        h.digest()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::MassModel;
    use crate::contact::Material;
    use crate::math::Vec2;

    /// The state hash is XXH3-64 of the documented little-endian words, whatever the Rust
    /// release (std's `DefaultHasher` was not): a one-disk state's hash, computed here from its
    /// words, equals `state_hash`.
    #[test]
    fn the_state_hash_is_xxh3_of_the_documented_words() {
        let grain = Material::linear("grain", 870.0, 1e5, 1e5, 0.3);
        let table = MaterialTable::new(vec![grain], vec![]).unwrap();
        let mut state = State::new(SimParams::default(), table).unwrap();
        let pos = Vec2::new(0.25, -1.5);
        state
            .particles
            .add_disk(&state.materials, 0, pos, 0.01, MassModel::default())
            .unwrap();
        state.particles.bodies.vel[0] = Vec2::new(0.5, 2.0);
        state.particles.bodies.omega[0] = -3.0;
        state.time = 0.125;
        state.dt = 1e-5;
        state.energy.body = 7.0;
        let mut words: Vec<f64> = vec![pos.x, pos.y, 0.5, 2.0, 0.0, -3.0];
        // No walls, no contacts; time, dt, then the ledger's 12 terms.
        words.extend([0.125, 1e-5, 7.0]);
        words.extend([0.0; 11]);
        let bytes: Vec<u8> = words
            .iter()
            .flat_map(|w| w.to_bits().to_le_bytes())
            .collect();
        assert_eq!(state.state_hash(), xxhash_rust::xxh3::xxh3_64(&bytes));
    }
}
