//! `granular bench`: the settle benchmark (see `granular_core::presets`).

use crate::CliError;
use granular_core::backend::{Backend, CpuBackend, GpuBackend, GpuOptions, GpuPrecision};
use granular_core::measure::coordination_number;
use granular_core::presets::{preset_particles, settle_bed, SETTLE_STEPS, TIMED_STEPS};
use std::time::Instant;

/// Arguments of `granular bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// The standard system: settle-10k, settle-100k or settle-1m.
    #[arg(long, default_value = "settle-10k")]
    preset: String,
    /// Worker threads (0: one per core; at most 1024).
    #[arg(long, default_value_t = 1, value_parser = crate::runner::threads_parser())]
    threads: usize,
    /// Backend: cpu (gpu comes with the GPU backend).
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// Device precision of the GPU backend: f32 or f64.
    #[arg(long, default_value = "f32", value_parser = ["f32", "f64"])]
    precision: String,
    /// Pair slots per pebble of the GPU backend.
    #[arg(long, default_value_t = GpuOptions::default().max_neighbours)]
    gpu_max_neighbours: u32,
    /// Untimed settling steps.
    #[arg(long, default_value_t = SETTLE_STEPS)]
    settle: u64,
    /// Timed steps.
    #[arg(long, default_value_t = TIMED_STEPS)]
    steps: u64,
    /// Track the energy ledger (settling and timed section). Off by default: the benchmark is
    /// the system LAMMPS runs, which keeps no energy ledger (`true` adds ours, ~1.5x the cost).
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    energy: bool,
    /// Random seed of the radii and jitter.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// `granular bench`: time the chosen preset and print particle-steps per second.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let n = preset_particles(&args.preset)?;
    if args.backend != "cpu" && args.backend != "gpu" {
        return Err(CliError::Input(format!(
            "--backend = {} is invalid: expected cpu or gpu",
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
    if args.backend == "gpu" {
        return gpu(args, n, state);
    }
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
    let mut out = report(args, n, &state, wall_clock_s, settle_s);
    out["threads"] = cpu.threads().into();
    out["rebuilds_in_timed_section"] = (state.contacts.rebuilds - rebuilds_before).into();
    out["stage_seconds"] = serde_json::json!({
        "neighbours": stages.neighbours,
        "forces_and_bodies": stages.forces_and_bodies,
        "deferred_bodies": stages.deferred_bodies,
        "walls": stages.walls,
        "bookkeeping": stages.bookkeeping,
    });
    print(args, &out);
    Ok(())
}

/// The same benchmark on the GPU backend; the timed section ends with a read of the tool loads,
/// so that it includes the device's completion.
fn gpu(args: &BenchArgs, n: usize, mut state: granular_core::state::State) -> Result<(), CliError> {
    let precision = match args.precision.as_str() {
        "f32" => GpuPrecision::F32,
        "f64" => GpuPrecision::F64,
        other => {
            return Err(CliError::Input(format!(
                "--precision = {other} is invalid: expected f32 or f64"
            )))
        }
    };
    let mut gpu = GpuBackend::new(GpuOptions {
        precision,
        max_neighbours: args.gpu_max_neighbours,
        ..GpuOptions::default()
    })?;
    let t0 = Instant::now();
    gpu.upload(&state)?;
    let mut rebuilds_before = 0;
    if args.settle > 0 {
        rebuilds_before = gpu.step(args.settle)?.rebuilds;
    }
    let settle_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let report_timed = gpu.step(args.steps)?;
    gpu.tool_loads()?;
    let wall_clock_s = t1.elapsed().as_secs_f64();
    gpu.download(&mut state)?;
    let mut out = report(args, n, &state, wall_clock_s, settle_s);
    out["threads"] = 0.into();
    out["backend"] = "gpu".into();
    out["precision"] = args.precision.clone().into();
    out["adapter"] = gpu.adapter().into();
    out["rebuilds_in_timed_section"] = (report_timed.rebuilds - rebuilds_before).into();
    print(args, &out);
    Ok(())
}

/// The fields both backends report.
fn report(
    args: &BenchArgs,
    n: usize,
    state: &granular_core::state::State,
    wall_clock_s: f64,
    settle_s: f64,
) -> serde_json::Value {
    let rate = n as f64 * args.steps as f64 / wall_clock_s;
    let coordination = coordination_number(state, None);
    let height = (0..state.particles.pebbles.len())
        .map(|k| state.particles.pebbles.pos[k].y + state.particles.pebbles.radius[k])
        .fold(0.0, f64::max);
    serde_json::json!({
        "code": "granular",
        "preset": args.preset,
        "particles": n,
        "steps": args.steps,
        "backend": "cpu",
        "precision": "f64",
        "energy_tracking": args.energy,
        "wall_clock_s": wall_clock_s,
        "particle_steps_per_s": rate,
        "settle_steps": args.settle,
        "settle_wall_clock_s": settle_s,
        "kinetic_energy_j": state.energy.kinetic(),
        "pile_height_m": height,
        "coordination_per_disk": coordination.per_pebble,
        "pair_slots_per_disk": state.contacts.pairs.slots.len() as f64 / state.particles.pebbles.len().max(1) as f64,
        "state_hash": format!("{:016x}", state.state_hash()),
    })
}

fn print(args: &BenchArgs, out: &serde_json::Value) {
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(out).unwrap());
    }
}
