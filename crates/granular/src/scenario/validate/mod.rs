//! Semantic validation of a parsed scenario, a file per section; each check names the offending
//! key by its path (`Invalid`), which `parse` locates in the text.

use super::*;

mod analysis;
pub(super) mod bonds;
mod checks;
mod materials;
mod output;
mod particles;
mod stages;
mod tools;
mod walls;

use analysis::*;
use bonds::*;
use checks::*;
use materials::*;
use output::*;
use particles::*;
use stages::*;
use tools::*;
use walls::*;

/// The most worker threads a scenario or `--threads` may ask for (more only waits on each
/// other, and 10^9 hung spawning them).
pub const MAX_THREADS: usize = 1024;

/// The smallest fixed time step [s]: 10^-12 s still advances a clock of 10^3 s in f64 (whose
/// resolution there is 1.1e-13 s).
pub const MIN_TIME_STEP: f64 = 1e-12;

/// The most cells of the analysis's velocity grid (1000 x 1000: finer than one grain a cell for
/// any bed this tool runs).
pub const MAX_VELOCITY_CELLS: usize = 1_000_000;

/// Checks values and cross-references, section by section in the order of the file's
/// documentation (the first problem found is the one reported).
pub fn validate(s: &Scenario) -> Result<(), Invalid> {
    input(s)?;
    simulation(s)?;
    materials(s)?;
    pairs(s)?;
    clumps(s)?;
    bonds(s)?;
    particles(s)?;
    walls(s)?;
    measurements(s)?;
    stages(s)?;
    output(s)?;
    optional_sections(s)
}

/// A lookup of the scenario's materials by name, whose miss names the defined ones.
pub(super) fn material_of<'a>(
    s: &'a Scenario,
) -> impl Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid> + 'a {
    move |path: KeyPath, name: &str| {
        s.materials.iter().find(|m| m.name == name).map_or_else(
            || {
                bad(
                    path,
                    format!(
                        "material \"{name}\" is not defined: expected one of {}",
                        s.materials
                            .iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            },
            Ok,
        )
    }
}

/// The `[input]` table: the format version.
pub(super) fn input(s: &Scenario) -> Result<(), Invalid> {
    if s.input.version != FORMAT_VERSION {
        return bad(
            root("input").k("version"),
            format!(
                "{} is not supported: expected version = {FORMAT_VERSION}",
                s.input.version
            ),
        );
    }
    Ok(())
}

/// `[simulation]`: the time step, gravity or tilt, threads, backend, damping.
pub(super) fn simulation(s: &Scenario) -> Result<(), Invalid> {
    let sim = &s.simulation;
    let p = root("simulation");
    match (sim.time_step, sim.safety_factor) {
        (Some(_), Some(_)) => {
            return bad(
                p.k("safety_factor"),
                "give either time_step or safety_factor, not both",
            )
        }
        (Some(dt), None) => {
            positive(p.k("time_step"), dt, "a time step [s]")?;
            if let Some(e) = sim.time_step_estimate {
                return bad(
                    p.k("time_step_estimate"),
                    format!(
                        "\"{}\" is for the automatic time step: give either time_step or time_step_estimate, not both",
                        e.name()
                    ),
                );
            }
            // Below this, time would stop advancing (t + dt == t) within the first seconds,
            // and a stage's step count overflows (hostile pass D10: 5e-324 was accepted).
            if dt < MIN_TIME_STEP {
                return bad(
                    p.k("time_step"),
                    format!("{dt:e} is invalid: expected a time step >= {MIN_TIME_STEP:e} s"),
                );
            }
        }
        (None, Some(f)) => {
            if !(f > 0.0 && f <= 1.0) {
                return bad(
                    p.k("safety_factor"),
                    format!("{f} is invalid: expected 0 < safety_factor <= 1"),
                );
            }
        }
        (None, None) => {}
    }
    if sim.gravity.is_some() && sim.tilt.is_some() {
        return bad(p.k("tilt"), "give either gravity or tilt, not both");
    }
    if let Some(g) = sim.gravity {
        point(p.k("gravity"), g)?;
    }
    if let Some(t) = sim.tilt {
        finite(p.k("tilt"), t)?;
    }
    if let Some(b) = sim.rig_tilt_deg {
        if sim.gravity.is_some() || sim.tilt.is_some() {
            return bad(
                p.k("rig_tilt_deg"),
                "give one of gravity, tilt and rig_tilt_deg",
            );
        }
        if !(b.is_finite() && (-90.0..=90.0).contains(&b)) {
            return bad(
                p.k("rig_tilt_deg"),
                format!("{b} is invalid: expected -90 <= rig_tilt_deg <= 90 [deg]"),
            );
        }
    }
    non_negative(
        p.k("gravity_magnitude"),
        sim.gravity_magnitude,
        "gravity_magnitude",
    )?;
    if sim.threads > MAX_THREADS {
        return bad(
            p.k("threads"),
            format!(
                "{} is invalid: expected 0 (one per core) to {MAX_THREADS} worker threads",
                sim.threads
            ),
        );
    }
    if let Some(skin) = sim.skin {
        non_negative(p.k("skin"), skin, "skin")?;
    }
    positive(p.k("thickness"), sim.thickness, "thickness [m]")?;
    if !(sim.local_damping.is_finite() && (0.0..1.0).contains(&sim.local_damping)) {
        return bad(
            p.k("local_damping"),
            format!(
                "{} is invalid: expected 0 <= local_damping < 1",
                sim.local_damping
            ),
        );
    }
    non_negative(
        p.k("viscous_damping_rate"),
        sim.viscous_damping_rate,
        "viscous_damping_rate",
    )?;
    if sim.time_step_interval == 0 {
        return bad(
            p.k("time_step_interval"),
            "0 is invalid: expected at least 1 step",
        );
    }
    Ok(())
}
