//! Cost per particle-step of the CPU pipeline against the bed size, to see the cache at work:
//! the `settle-10k` bed (`granular_core::presets::settle_bed`) at 2,500, 10,000 and 40,000
//! disks, settled 30,000 steps, then the best of three runs of 1,000 steps on 1 thread without
//! the energy ledger. Run: `cargo run --release -p granular-core --example cost_per_particle`.

use granular_core::backend::{Backend, CpuBackend};
use granular_core::presets::settle_bed;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for n in [2_500usize, 10_000, 40_000] {
        let mut state = settle_bed(n, 1)?;
        state.params.track_energy = false;
        let mut cpu = CpuBackend::new(1)?;
        cpu.upload(&state)?;
        cpu.step(30_000)?;
        let mut best = f64::MAX;
        for _ in 0..3 {
            let start = std::time::Instant::now();
            cpu.step(1_000)?;
            best = best.min(start.elapsed().as_secs_f64());
        }
        println!(
            "{n} disks: {:.1} ns per particle-step",
            best / 1_000.0 / n as f64 * 1e9
        );
    }
    Ok(())
}
