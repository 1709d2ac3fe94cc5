//! The contact response shared by every law: elastic normal force from the law, incremental
//! shear force with Coulomb slip (PFC Eq. B.31-B.35), optional viscous normal/shear dashpots given
//! as critical damping ratios (Cundall's dashpots, App. B.4), optional linear rolling resistance
//! (PFC's `rrlinear`: kr = ks R^2, |Mr| <= mu_r R Fn). Plain data in, plain data out, so a GPU
//! kernel can mirror it line by line.
//!
//! Conventions: the "receiver" is the body whose force is returned. `n` points from the other
//! entity to the receiver, `t = perp(n)`. `vn`, `vt` are the receiver's velocity relative to the
//! other entity at the contact point (vn > 0: separating). Forces are on the receiver.

use super::law::{ContactGeometry, LawKind};
use super::PairParams;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Kinematics of one contact at the current step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Geometry (overlap, Hertz radius).
    pub geometry: ContactGeometry,
    /// Relative normal velocity (> 0 separating) [m/s].
    pub normal_velocity: Real,
    /// Relative tangential velocity along t [m/s].
    pub tangential_velocity: Real,
    /// Receiver's angular velocity minus the other's [rad/s].
    pub relative_spin: Real,
    /// Rolling radius R = 1 / (1/Ri + 1/Rj) (Ri on a wall) [m].
    pub rolling_radius: Real,
    /// Effective mass m* = mi mj / (mi + mj) (mi on a wall) [kg].
    pub effective_mass: Real,
    /// Time step [s].
    pub dt: Real,
    /// Whether the energy terms (strain energy) are wanted.
    pub energy: bool,
}

/// The persistent state of one contact (PFC's incremental shear force). A bond (later issue) adds
/// its own fields next to these.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactHistory {
    /// Elastic shear force on the receiver along t [N].
    pub shear_force: Real,
    /// Elastic rolling moment on the receiver [N m].
    pub rolling_moment: Real,
}

/// What a contact does this step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactResponse {
    /// Total normal force on the receiver along n (elastic + dashpot) [N].
    pub normal_force: Real,
    /// Total shear force on the receiver along t (elastic + dashpot) [N].
    pub shear_force: Real,
    /// Rolling-resistance moment on the receiver [N m].
    pub rolling_moment: Real,
    /// Elastic energy stored now (normal + shear + rolling) [J]; the normal part only unless
    /// `energy` was asked for.
    pub strain_energy: Real,
    /// The normal spring's part of `strain_energy` [J].
    pub normal_strain_energy: Real,
    /// Normal tangent stiffness [N/m].
    pub normal_stiffness: Real,
    /// Shear stiffness [N/m].
    pub shear_stiffness: Real,
    /// Whether the contact slid this step.
    pub sliding: bool,
    /// Elastic shear force before this step's update [N].
    pub shear_elastic_old: Real,
    /// Elastic shear force after it [N].
    pub shear_elastic: Real,
    /// Rolling moment before this step's update [N m].
    pub rolling_old: Real,
    /// Rolling stiffness kr [N m / rad].
    pub rolling_stiffness: Real,
    /// Normal dashpot force (total normal force minus the elastic one) [N].
    pub normal_damping_force: Real,
    /// Shear dashpot force [N].
    pub shear_damping_force: Real,
}

/// Computes the contact response and updates the history. Only called for overlap > 0.
#[inline(always)]
pub fn contact_response(
    p: &PairParams,
    law: LawKind,
    k: &ContactKinematics,
    h: &mut ContactHistory,
) -> ContactResponse {
    let normal = law.normal(p, &k.geometry);
    let ks = law.shear_stiffness(p, &k.geometry, normal.force);
    let dt = k.dt;

    // Incremental shear force with the Coulomb limit on the elastic normal force.
    let shear_old = h.shear_force;
    let shear_trial = shear_old - ks * k.tangential_velocity * dt;
    let shear_limit = p.friction * normal.force;
    let sliding = shear_trial.abs() > shear_limit;
    let shear_new = if sliding {
        shear_limit.copysign(shear_trial)
    } else {
        shear_trial
    };
    h.shear_force = shear_new;
    let mut strain_energy = normal.strain_energy;
    if k.energy && ks > 0.0 {
        strain_energy += 0.5 * shear_new * shear_new / ks;
    }

    // Dashpots (critical damping ratios); the shear dashpot is off while sliding (PFC).
    let mut normal_force = normal.force;
    if p.normal_damping > 0.0 {
        let normal_damping =
            2.0 * p.normal_damping * (k.effective_mass * normal.tangent_stiffness).sqrt();
        normal_force -= normal_damping * k.normal_velocity;
    }
    if p.no_tension && normal_force < 0.0 {
        normal_force = 0.0;
    }
    let mut shear_force = shear_new;
    if p.shear_damping > 0.0 && !sliding {
        let shear_damping = 2.0 * p.shear_damping * (k.effective_mass * ks).sqrt();
        shear_force -= shear_damping * k.tangential_velocity;
    }

    // Rolling resistance (linear, PFC rrlinear).
    let mut rolling_moment = 0.0;
    let mut rolling_old = 0.0;
    let mut rolling_stiffness = 0.0;
    if p.rolling_friction > 0.0 {
        let kr = ks * k.rolling_radius * k.rolling_radius;
        let moment_old = h.rolling_moment;
        rolling_old = moment_old;
        rolling_stiffness = kr;
        let moment_trial = moment_old - kr * k.relative_spin * dt;
        let moment_limit = p.rolling_friction * k.rolling_radius * normal.force;
        let moment_new = if moment_trial.abs() > moment_limit {
            moment_limit.copysign(moment_trial)
        } else {
            moment_trial
        };
        if k.energy && kr > 0.0 {
            strain_energy += 0.5 * moment_new * moment_new / kr;
        }
        h.rolling_moment = moment_new;
        rolling_moment = moment_new;
    }

    ContactResponse {
        normal_force,
        shear_force,
        rolling_moment,
        strain_energy,
        normal_strain_energy: normal.strain_energy,
        normal_stiffness: normal.tangent_stiffness,
        shear_stiffness: ks,
        sliding,
        shear_elastic_old: shear_old,
        shear_elastic: shear_new,
        rolling_old,
        rolling_stiffness,
        normal_damping_force: normal_force - normal.force,
        shear_damping_force: shear_force - shear_new,
    }
}

/// The part of a contact's dissipation that needs the next half step's velocities, so that the
/// dissipation is the work of its forces over the mid-step velocity
/// (v(t - dt/2) + v(t + dt/2)) / 2 - the velocity whose change the kinetic energy sees. Using the
/// velocity the force was computed with instead would bias the ledger by O(dt) per collision.
///
/// Dashpot work = -(F_d,n vn_mid + F_d,t vt_mid) dt. Friction work = the work of the elastic
/// tangential force (and rolling moment) minus the change of the energy stored in the shear
/// (rolling) spring, the continuous-time identity of a spring-slider. Each splits into a half
/// known at the step ([`DeferredWork::record`]) and a half settled at the next step
/// ([`DeferredWork::settle`]), which also needs the elastic shear force and rolling moment of the
/// step - the contact history, still unchanged when the next step begins.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DeferredWork {
    /// Whether the contact was active in the last step.
    pub active: bool,
    /// Normal dashpot force of the last step.
    pub normal_damping_force: Real,
    /// Shear dashpot force of the last step.
    pub shear_damping_force: Real,
}

impl DeferredWork {
    /// Records a step's response; returns the deferred part and the (friction, dashpot) work
    /// known now.
    #[inline(always)]
    pub fn record(k: &ContactKinematics, r: &ContactResponse) -> (Self, Real, Real) {
        let half = 0.5 * k.dt;
        let damping = -(r.normal_damping_force * k.normal_velocity
            + r.shear_damping_force * k.tangential_velocity)
            * half;
        let mut friction = -r.shear_elastic * k.tangential_velocity * half;
        if r.shear_stiffness > 0.0 {
            friction -= (r.shear_elastic * r.shear_elastic
                - r.shear_elastic_old * r.shear_elastic_old)
                / (2.0 * r.shear_stiffness);
        }
        if r.rolling_stiffness > 0.0 {
            friction += -r.rolling_moment * k.relative_spin * half
                - (r.rolling_moment * r.rolling_moment - r.rolling_old * r.rolling_old)
                    / (2.0 * r.rolling_stiffness);
        }
        let deferred = DeferredWork {
            active: true,
            normal_damping_force: r.normal_damping_force,
            shear_damping_force: r.shear_damping_force,
        };
        (deferred, friction, damping)
    }

    /// The (friction, dashpot) work left of the recorded step, given this half step's relative
    /// velocities, the contact history as the recorded step left it, and that step's dt.
    #[inline(always)]
    pub fn settle(
        &self,
        history: &ContactHistory,
        normal_velocity: Real,
        tangential_velocity: Real,
        relative_spin: Real,
        dt: Real,
    ) -> (Real, Real) {
        if !self.active {
            return (0.0, 0.0);
        }
        let half = 0.5 * dt;
        let damping = -(self.normal_damping_force * normal_velocity
            + self.shear_damping_force * tangential_velocity)
            * half;
        let friction = -(history.shear_force * tangential_velocity
            + history.rolling_moment * relative_spin)
            * half;
        (friction, damping)
    }
}
