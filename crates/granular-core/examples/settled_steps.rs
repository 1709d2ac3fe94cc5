//! Steps the settled `settle-10k` bed, for profilers (cachegrind's instruction counts are
//! deterministic, a good yardstick on a noisy machine): the first run settles the bed (20,000
//! steps) and saves it as a checkpoint at the given path; later runs load it and only time the
//! steps. Run: `cargo run --release -p granular-core --example settled_steps -- PATH STEPS
//! THREADS ENERGY(true|false)`, e.g. `valgrind --tool=cachegrind --cache-sim=no
//! target/release/examples/settled_steps /tmp/settled.ckpt 200 1 false`.

use granular_core::backend::{Backend, CpuBackend};
use granular_core::checkpoint;
use granular_core::presets::{settle_bed, SETTLE_STEPS};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: settled_steps PATH STEPS THREADS ENERGY(true|false)";
    let [_, path, steps, threads, energy] = args.as_slice() else {
        return Err(usage.into());
    };
    let (steps, threads, energy): (u64, usize, bool) =
        (steps.parse()?, threads.parse()?, energy.parse()?);
    let path = Path::new(path);
    let mut state = if path.exists() {
        checkpoint::load(path)?
    } else {
        let mut state = settle_bed(10_000, 1)?;
        let mut cpu = CpuBackend::new(threads)?;
        cpu.upload(&state)?;
        cpu.step(SETTLE_STEPS)?;
        cpu.download(&mut state)?;
        checkpoint::save(&state, path)?;
        state
    };
    state.params.track_energy = energy;
    let mut cpu = CpuBackend::new(threads)?;
    cpu.upload(&state)?;
    let start = std::time::Instant::now();
    cpu.step(steps)?;
    let seconds = start.elapsed().as_secs_f64();
    let stages = cpu.with_state(|_, p| p.stage_times)?;
    cpu.download(&mut state)?;
    println!(
        "{steps} steps: {:.1} ns per particle-step, state hash {:016x}; us per step: neighbours \
         {:.1}, forces and bodies {:.1}, second pass {:.1}, walls {:.1}",
        seconds / steps as f64 / state.particles.pebbles.len() as f64 * 1e9,
        state.state_hash(),
        stages.neighbours / steps as f64 * 1e6,
        stages.forces_and_bodies / steps as f64 * 1e6,
        stages.deferred_bodies / steps as f64 * 1e6,
        stages.walls / steps as f64 * 1e6,
    );
    Ok(())
}
