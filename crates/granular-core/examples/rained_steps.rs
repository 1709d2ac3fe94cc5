//! Times the steps of a rained bed (10,000 disks of the benchmark's material and sizes rained
//! into a 0.25 m box by `generate::rain_fill`, settled 20,000 steps at 2 threads, energy ledger
//! off) at 1 and 2 threads, twice each. The benchmark bed is poured from a lattice, whose
//! pebble order is spatial; a rained bed's order is the order the grains were drawn in, random
//! in space, and the sweep's strips then read partners written by the other core (session 9:
//! ~58-73 ns per particle-step at 1 thread, ~52-54 at 2, against ~45 / ~25 on the benchmark
//! bed; with the grains numbered in rows ~51-57 / ~30-41). Each run is timed as rained, sorted
//! by `State::sort_bodies_spatially` once placed (as `[simulation] sort_bodies` does) and
//! settled, and sorted after settling, alternately. Run:
//! `cargo run --release -p granular-core --example rained_steps`.

use granular_core::backend::{Backend, CpuBackend};
use granular_core::generate::{rain_fill, Grain, RainFill, SizeDistribution};
use granular_core::prelude::*;
use granular_core::presets::settle_bed;

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut state = settle_bed(10, 1)?;
    state.particles = Default::default();
    let w = 0.25;
    let spec = RainFill {
        lo: Vec2::new(0.0, 0.0),
        hi: Vec2::new(w, 0.5),
        count: 10_000,
        material: "grain".into(),
        grain: Grain::Disk(SizeDistribution::Uniform {
            min: 1.0e-3,
            max: 1.5e-3,
        }),
        seed: 7,
        attempts: 1000,
        keep_out: Vec::new(),
    };
    // The settle box is only as high as its 10-disk lattice: a taller one.
    state.walls = Default::default();
    let wall = state.materials.id("wall")?;
    let b = state
        .walls
        .add_body("box", Vec2::zeros(), WallMotion::fixed())?;
    state
        .walls
        .add_box(b, wall, Vec2::zeros(), Vec2::new(w, 0.6), false)?;
    rain_fill(&mut state, &spec)?;
    state.params.track_energy = false;
    let settle = |mut state: State| -> std::result::Result<State, Box<dyn std::error::Error>> {
        let mut cpu = CpuBackend::new(2)?;
        cpu.upload(&state)?;
        cpu.step(20_000)?;
        cpu.download(&mut state)?;
        Ok(state)
    };
    // Sorted once placed (what `[simulation] sort_bodies` does), then settled ...
    let mut placed_sorted = state.clone();
    placed_sorted.sort_bodies_spatially()?;
    let placed_sorted = settle(placed_sorted)?;
    // ... and sorted after settling.
    let state = settle(state)?;
    let mut sorted = state.clone();
    sorted.sort_bodies_spatially()?;
    for threads in [1, 2, 1, 2, 1, 2] {
        for (name, bed) in [
            ("as rained", &state),
            ("sorted once placed", &placed_sorted),
            ("sorted after settling", &sorted),
        ] {
            let mut cpu = CpuBackend::new(threads)?;
            cpu.upload(bed)?;
            let t = std::time::Instant::now();
            cpu.step(1000)?;
            println!(
                "{name}, threads {threads}: {:.1} ns per particle-step",
                t.elapsed().as_secs_f64() / 1000.0 / 1e4 * 1e9
            );
        }
    }
    Ok(())
}
