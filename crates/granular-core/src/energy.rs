//! The energy ledger (PFC's energy tracking, thesis Sec. 5.3), per step and cumulative.
//!
//! Sign conventions: `boundary` is the work done by each wall body on the material (x and y
//! parts); `body` is the work done *against* gravity (the potential energy gained); `friction`
//! and `damping` are energies dissipated (>= 0 in the sum); `strain` and `kinetic` are the
//! current stored energies. The balance is
//! `boundary + applied + initial = body + strain + kinetic + friction + damping + removed`
//! `+ bond_breakage`
//! (`applied`: the work of external loads put on the bodies, zero unless some are; `removed`:
//! the kinetic and strain energy carried away by bodies taken out of the run, as the rig's
//! constant-depth mode does), and
//! [`EnergyLedger::residual`] is the left side minus the right side.
//!
//! Discretisation: every work increment uses the mid-step velocity (v(t - dt/2) + v(t + dt/2)) / 2,
//! so the kinetic energy at the half step changes by exactly the sum of the works of all forces;
//! the residual left is the O(dt^2), non-accumulating difference between the spring work and the
//! stored strain energy.

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Cumulative and current energies [J].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Work of each wall body on the material, [x part, y part].
    pub boundary: Vec<[Real; 2]>,
    /// Work done against gravity (potential energy gained).
    pub body: Real,
    /// Work of external loads applied to the bodies (e.g. the rig's side-panel friction).
    #[serde(default)]
    pub applied: Real,
    /// Current strain energy in the normal springs.
    pub strain_normal: Real,
    /// Current strain energy in the shear (and rolling) springs.
    pub strain_shear: Real,
    /// Current translational kinetic energy.
    pub kinetic_translation: Real,
    /// Current rotational kinetic energy.
    pub kinetic_rotation: Real,
    /// Energy dissipated by slip at particle-particle contacts.
    pub friction_particle_particle: Real,
    /// Energy dissipated by slip at particle-wall contacts.
    pub friction_particle_wall: Real,
    /// Energy dissipated by local (non-viscous) damping.
    pub damping_local: Real,
    /// Energy dissipated by viscous damping (contact dashpots and body viscous damping).
    pub damping_viscous: Real,
    /// Kinetic energy of removed bodies and strain energy of their contacts and bonds at
    /// removal.
    #[serde(default)]
    pub removed: Real,
    /// Current strain energy in the bonds (normal, shear and bending springs).
    #[serde(default)]
    pub strain_bond: Real,
    /// Strain energy set free by bonds that broke.
    #[serde(default)]
    pub bond_breakage: Real,
    /// Strain + kinetic energy when tracking started.
    pub initial: Real,
    /// Whether `initial` has been set.
    pub started: bool,
}

impl EnergyLedger {
    /// Total boundary work.
    pub fn boundary_total(&self) -> Real {
        self.boundary.iter().map(|b| b[0] + b[1]).sum()
    }
    /// Current strain energy (contacts and bonds).
    pub fn strain(&self) -> Real {
        self.strain_normal + self.strain_shear + self.strain_bond
    }
    /// Current kinetic energy.
    pub fn kinetic(&self) -> Real {
        self.kinetic_translation + self.kinetic_rotation
    }
    /// Total frictional work.
    pub fn friction(&self) -> Real {
        self.friction_particle_particle + self.friction_particle_wall
    }
    /// Total damping work.
    pub fn damping(&self) -> Real {
        self.damping_local + self.damping_viscous
    }
    /// boundary + applied + initial - (body + strain + kinetic + friction + damping + removed
    /// + bond_breakage).
    pub fn residual(&self) -> Real {
        self.boundary_total() + self.applied + self.initial
            - (self.body
                + self.strain()
                + self.kinetic()
                + self.friction()
                + self.damping()
                + self.removed
                + self.bond_breakage)
    }
    /// The largest magnitude among the terms, a scale for the residual.
    pub fn scale(&self) -> Real {
        [
            self.boundary_total().abs(),
            self.applied.abs(),
            self.initial.abs(),
            self.body.abs(),
            self.strain(),
            self.kinetic(),
            self.friction(),
            self.damping(),
            self.removed,
            self.bond_breakage,
        ]
        .into_iter()
        .fold(0.0, Real::max)
    }
}
