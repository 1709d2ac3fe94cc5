//! Criterion benchmarks of the engine on the standard `settle-10k` bed (see
//! `granular_core::presets`): one group times 100 steps of the settled pile at 1 and 2 threads,
//! one the neighbour-list rebuild. `granular bench` is the end-to-end counterpart with JSON
//! output; the LAMMPS yardstick is `benches/lammps/run.sh`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use granular_core::backend::{Backend, CpuBackend};
use granular_core::broad_phase::rebuild;
use granular_core::presets::settle_bed;
use granular_core::state::State;

fn settled() -> State {
    // A shorter settle than the preset's 20,000 steps keeps the bench start-up reasonable; the
    // pile is in contact by then, which is what the per-step cost depends on.
    let state = settle_bed(10_000, 1).expect("preset");
    let mut cpu = CpuBackend::new(0).expect("pool");
    cpu.upload(&state).expect("upload");
    cpu.step(8_000).expect("settle");
    let mut out = state.clone();
    cpu.download(&mut out).expect("download");
    out
}

fn step(c: &mut Criterion) {
    let state = settled();
    let mut group = c.benchmark_group("settle-10k");
    group.sample_size(10);
    group.throughput(Throughput::Elements(10_000 * 100));
    for threads in [1usize, 2] {
        let mut cpu = CpuBackend::new(threads).expect("pool");
        group.bench_function(format!("100 steps, {threads} thread(s)"), |b| {
            b.iter_custom(|iterations| {
                let mut total = std::time::Duration::ZERO;
                for _ in 0..iterations {
                    cpu.upload(&state).expect("upload");
                    let start = std::time::Instant::now();
                    cpu.step(100).expect("step");
                    total += start.elapsed();
                }
                total
            })
        });
    }
    group.finish();
}

fn broad_phase(c: &mut Criterion) {
    let state = settled();
    c.bench_function("settle-10k rebuild", |b| {
        b.iter_batched(
            || state.contacts.clone(),
            |mut store| rebuild(&mut store, &state.particles.pebbles, &state.walls),
            BatchSize::LargeInput,
        )
    });
}

criterion_group!(benches, step, broad_phase);
criterion_main!(benches);
