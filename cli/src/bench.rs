//! `granular bench`: the settle benchmark (see `granular_core::presets`).

use crate::CliError;
use granular_core::backend::{Backend, CpuBackend};
use granular_core::measure::coordination_number;
use granular_core::presets::{preset_particles, settle_bed, SETTLE_STEPS, TIMED_STEPS};
use std::time::Instant;

/// Arguments of `granular bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// The standard system: settle-10k, settle-100k or settle-1m.
    #[arg(long, default_value = "settle-10k")]
    preset: String,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Backend: cpu (gpu comes with the GPU backend).
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// Untimed settling steps.
    #[arg(long, default_value_t = SETTLE_STEPS)]
    settle: u64,
    /// Timed steps.
    #[arg(long, default_value_t = TIMED_STEPS)]
    steps: u64,
    /// Track the energy ledger during the timed section.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    energy: bool,
    /// Random seed of the radii and jitter.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let n = preset_particles(&args.preset)?;
    if args.backend != "cpu" {
        return Err(CliError::Input(format!(
            "--backend = {} is not available: expected cpu (the GPU backend is not part of this build)",
            args.backend
        )));
    }
    if args.steps == 0 {
        return Err(CliError::Input(
            "--steps = 0 is invalid: expected at least 1 timed step".into(),
        ));
    }
    let mut state = settle_bed(n, args.seed)?;
    state.params.track_energy = args.energy;
    let mut cpu = CpuBackend::new(args.threads)?;
    let t0 = Instant::now();
    cpu.upload(&state)?;
    if args.settle > 0 {
        cpu.step(args.settle)?;
    }
    let settle_s = t0.elapsed().as_secs_f64();
    let rebuilds_before = cpu.state().unwrap().contacts.rebuilds;
    cpu.with_state(|_, p| p.stage_times = Default::default())?;
    let t1 = Instant::now();
    cpu.step(args.steps)?;
    let wall_clock_s = t1.elapsed().as_secs_f64();
    let stages = cpu.with_state(|_, p| p.stage_times)?;
    cpu.download(&mut state)?;
    let rate = n as f64 * args.steps as f64 / wall_clock_s;
    let coordination = coordination_number(&state, None);
    let height = (0..state.particles.pebbles.len())
        .map(|k| state.particles.pebbles.pos[k].y + state.particles.pebbles.radius[k])
        .fold(0.0, f64::max);
    let out = serde_json::json!({
        "code": "granular",
        "preset": args.preset,
        "particles": n,
        "steps": args.steps,
        "threads": cpu.threads(),
        "backend": "cpu",
        "precision": "f64",
        "energy_tracking": args.energy,
        "wall_clock_s": wall_clock_s,
        "particle_steps_per_s": rate,
        "settle_steps": args.settle,
        "settle_wall_clock_s": settle_s,
        "rebuilds_in_timed_section": state.contacts.rebuilds - rebuilds_before,
        "kinetic_energy_j": state.energy.kinetic(),
        "pile_height_m": height,
        "coordination_per_disk": coordination.per_pebble,
        "stage_seconds": {
            "neighbours": stages.neighbours,
            "forces": stages.forces,
            "bodies": stages.bodies,
            "walls": stages.walls,
            "bookkeeping": stages.bookkeeping,
        },
    });
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out).unwrap());
    }
    Ok(())
}
