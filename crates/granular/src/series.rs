//! The series of a run: its columns (time, stage, every wall body's and part's load and
//! displacement, the energy ledger, the constant-depth removals, the measurements) and one row
//! of them, and the tools whose force-displacement is plotted.

use crate::build;
use crate::run::RemovalLog;
use crate::scenario::{ArmName, Recorded, Scenario};
use granular_core::backend::tool_loads_of;
use granular_core::bond::BreakMode;
use granular_core::measure::{
    average_stress, coordination_number, porosity, unbalanced_force_ratios,
};
use granular_core::state::State;

/// Bodies whose force-displacement is plotted.
pub fn tools(s: &Scenario) -> Vec<String> {
    if let Some(t) = &s.output.tools {
        return t.clone();
    }
    let staged = |name: &str| {
        s.stages.iter().any(|st| {
            st.motion.iter().any(|m| {
                m.wall == name && (m.profile.is_some() || m.velocity.is_some_and(|v| v != [0.0; 3]))
            })
        })
    };
    let moves = |v: &Option<[f64; 3]>, p: &Option<Vec<[f64; 4]>>| {
        v.is_some_and(|v| v != [0.0; 3]) || p.is_some()
    };
    s.walls
        .iter()
        .filter(|w| !w.free.is_empty() || moves(&w.velocity, &w.profile) || staged(&w.name))
        .map(|w| w.name.clone())
        .chain(
            s.blades
                .iter()
                .filter(|b| moves(&b.velocity, &b.profile) || staged(&b.name))
                .map(|b| b.name.clone()),
        )
        .chain(
            s.buckets
                .iter()
                .filter(|b| {
                    b.arm != ArmName::Prescribed
                        || moves(&b.velocity, &b.profile)
                        || staged(&b.name)
                })
                .map(|b| b.name.clone()),
        )
        .collect()
}

/// The series' column names for this scenario and state.
pub fn columns(s: &Scenario, state: &State) -> Vec<String> {
    let mut c: Vec<String> = ["time", "step", "stage", "dt", "unbalanced_ratio"]
        .iter()
        .map(|x| x.to_string())
        .collect();
    for b in &state.walls.bodies {
        for q in ["fx", "fy", "m", "dx", "dy", "angle"] {
            c.push(format!("{}.{q}", b.name));
        }
    }
    for p in &state.walls.parts {
        let body = &state.walls.bodies[p.body as usize].name;
        for q in ["fx", "fy", "m"] {
            c.push(format!("{body}.{}.{q}", p.name));
        }
    }
    for e in ENERGY_TERMS {
        c.push(format!("energy.{e}"));
    }
    if s.constant_depth.is_some() {
        c.push("removed.bodies".into());
        c.push("removed.mass".into());
    }
    if !s.bonds.is_empty() {
        c.extend(BOND_COLUMNS.iter().map(|x| x.to_string()));
    }
    for m in &s.measurements {
        for r in &m.record {
            match r {
                Recorded::Stress => {
                    for q in ["sxx", "syy", "sxy"] {
                        c.push(format!("{}.{q}", m.name));
                    }
                }
                other => c.push(format!("{}.{other}", m.name)),
            }
        }
    }
    c
}

/// The bonds' columns (scenarios with `[[bonds]]`): their stored and set-free energy, the
/// intact bonds, the breaks by mode.
pub const BOND_COLUMNS: [&str; 5] = [
    "energy.strain_bond",
    "energy.bond_breakage",
    "bonds.intact",
    "bonds.broken_tension",
    "bonds.broken_shear",
];

/// The energy ledger's columns (`energy.TERM`).
pub const ENERGY_TERMS: [&str; 10] = [
    "boundary",
    "applied",
    "body",
    "strain",
    "kinetic",
    "friction",
    "friction_particle_wall",
    "damping",
    "removed",
    "residual",
];

/// The ledger's values, in the order of [`ENERGY_TERMS`].
pub fn energy_values(state: &State) -> [f64; 10] {
    let e = &state.energy;
    [
        e.boundary_total(),
        e.applied,
        e.body,
        e.strain(),
        e.kinetic(),
        e.friction(),
        e.friction_particle_wall,
        e.damping(),
        e.removed,
        e.residual(),
    ]
}

/// One row of the series, of the state at `stage`.
pub fn row(s: &Scenario, state: &State, stage: usize, removed: &RemovalLog) -> Vec<f64> {
    let ub = unbalanced_force_ratios(state).mean;
    let mut r = vec![
        state.time,
        state.step as f64,
        stage as f64,
        state.dt,
        if ub.is_finite() { ub } else { f64::NAN },
    ];
    for b in tool_loads_of(state) {
        r.extend([
            b.force.x,
            b.force.y,
            b.moment,
            b.displacement.x,
            b.displacement.y,
        ]);
        r.push(
            state
                .walls
                .bodies
                .iter()
                .find(|w| w.name == b.name)
                .map(|w| w.angle)
                .unwrap_or(0.0),
        );
    }
    for p in &state.walls.parts {
        r.extend([p.force.x, p.force.y, p.moment]);
    }
    r.extend(energy_values(state));
    if s.constant_depth.is_some() {
        r.extend([removed.bodies as f64, removed.mass]);
    }
    if !s.bonds.is_empty() {
        let b = &state.contacts.bonds;
        r.extend([
            state.energy.strain_bond,
            state.energy.bond_breakage,
            b.len() as f64,
            b.broken(BreakMode::Tension) as f64,
            b.broken(BreakMode::Shear) as f64,
        ]);
    }
    for m in &s.measurements {
        let region = build::region(m);
        for q in &m.record {
            match q {
                Recorded::Porosity => r.push(porosity(state, &region)),
                Recorded::Coordination => {
                    r.push(coordination_number(state, Some(&region)).per_body)
                }
                Recorded::Stress => {
                    let st = average_stress(state, &region);
                    r.extend([st[0][0], st[1][1], st[0][1]]);
                }
            }
        }
    }
    r
}
