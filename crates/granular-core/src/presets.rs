//! Standard systems: the `settle-*` benchmark beds (issue: "Performance"), defined once here so
//! that `granular bench`, the criterion benches and the LAMMPS input in `benches/lammps/` describe
//! the same system.
//!
//! `settle-N`: N disks, r uniform in [1.0, 1.5] mm, density 870 kg/m^3, unit thickness
//! (m = rho pi r^2), linear contacts kn = 4.5e5 N/m, ks = (2/7) kn, mu = 0.12, normal dashpot
//! 0.3 of critical, no local damping, dt = 2e-5 s, g = 9.81 m/s^2, a floor and two side walls
//! W = 0.25 sqrt(N / 10^4) m apart, poured from a square lattice of spacing 3.1 mm (x jitter
//! +/- 50 um, as `benches/lammps/run.sh --jitter 5e-5`), neighbour skin 0.3 mm.

use crate::contact::{Material, MaterialTable, PairOverride};
use crate::error::{GranularError, Result};
use crate::generate::{lattice_fill, SizeDistribution};
use crate::math::{Real, Vec2};
use crate::state::{BodyDamping, SimParams, State, TimeStep};
use crate::wall::WallMotion;

/// Contact normal stiffness of the settle preset [N/m].
pub const SETTLE_KN: Real = 4.5e5;
/// Lattice spacing [m].
pub const SETTLE_SPACING: Real = 3.1e-3;
/// Lattice x jitter [m].
pub const SETTLE_JITTER: Real = 5e-5;
/// Untimed settling steps.
pub const SETTLE_STEPS: u64 = 20_000;
/// Timed steps.
pub const TIMED_STEPS: u64 = 2_000;

/// Names of the presets.
pub const PRESETS: &[(&str, usize)] = &[
    ("settle-10k", 10_000),
    ("settle-100k", 100_000),
    ("settle-1m", 1_000_000),
];

/// The particle count of a preset name.
pub fn preset_particles(name: &str) -> Result<usize> {
    PRESETS
        .iter()
        .find(|p| p.0 == name)
        .map(|p| p.1)
        .ok_or_else(|| {
            GranularError::invalid(
                "--preset",
                name,
                format!(
                    "one of {}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                ),
            )
        })
}

/// Builds the settle bed with `n` disks (not yet settled).
pub fn settle_bed(n: usize, seed: u64) -> Result<State> {
    let ks = 2.0 / 7.0 * SETTLE_KN;
    let mut grain = Material::linear("grain", 870.0, 2.0 * SETTLE_KN, 2.0 * ks, 0.12);
    grain.normal_damping = 0.3;
    let steel = Material::linear("wall", 0.0, 0.0, 0.0, 0.12).as_rigid();
    // Contact stiffnesses are given per contact (as LAMMPS's), not per entity.
    let pair = |a: &str, b: &str| PairOverride {
        a: a.into(),
        b: b.into(),
        kn: Some(SETTLE_KN),
        ks: Some(ks),
        ..Default::default()
    };
    let table = MaterialTable::new(
        vec![grain, steel],
        vec![pair("grain", "grain"), pair("grain", "wall")],
    )?;
    let params = SimParams {
        gravity: Vec2::new(0.0, -9.81),
        time_step: TimeStep::Fixed(2e-5),
        skin: 3e-4,
        damping: BodyDamping {
            local: 0.0,
            viscous_rate: 0.0,
        },
        ..SimParams::default()
    };
    let mut state = State::new(params, table)?;
    let width = 0.25 * (n as Real / 1e4).sqrt();
    let wall = state.materials.id("wall")?;
    let rows = n.div_ceil((width / SETTLE_SPACING).floor() as usize);
    let height = (rows as Real + 3.0) * SETTLE_SPACING;
    let b = state
        .walls
        .add_body("box", Vec2::zeros(), WallMotion::fixed())?;
    state
        .walls
        .add_box(b, wall, Vec2::zeros(), Vec2::new(width, height), false)?;
    lattice_fill(
        &mut state,
        "grain",
        0.0,
        width,
        0.0,
        SETTLE_SPACING,
        n,
        SizeDistribution::Uniform {
            min: 1.0e-3,
            max: 1.5e-3,
        },
        SETTLE_JITTER,
        seed,
    )?;
    Ok(state)
}
