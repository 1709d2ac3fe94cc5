//! The GPU backend against the CPU on a settling bed and a wall pushed through it. Granular
//! flow is chaotic: trajectories computed in a different summation order (or in f32) part
//! after a few hundred steps, so the comparison is statistical - packing height of the settled
//! bed and the mean draft force over the push - and the energy ledger must close on every
//! backend. The CI case has 400 disks settled for 6,000 steps of 4e-5 s and pushed for 2,250
//! (18 mm); `make verify` (`--run-ignored all`) runs the 1,000-disk case (15,000 + 10,000 steps of
//! 2e-5 s, minutes on lavapipe) and the 10,000-disk case.
//!
//! Tolerances, stated per quantity: settled packing height 1 %; mean draft force over the push
//! 5 % for 400 and 1,000 disks (measured on lavapipe at 1,000: f64 equal to the CPU's to the printed
//! digits, f32 +1.8 %: the margin is for f32's chaotic divergence, which no bound predicts), 2 % for
//! 10,000 (f64 measured equal; its f32 half not yet run to the end); ledger residual 1e-3 of
//! the boundary work for f64, 2e-2 for f32 (energy sums accumulated in f32; measured 4.7e-4).

use granular_core::prelude::*;
use granular_tests::*;

/// Mean pebble top height of a settled bed [m].
fn mean_height(s: &State) -> f64 {
    let p = &s.particles.pebbles;
    (0..p.len()).map(|k| p.pos[k].y).sum::<f64>() / p.len() as f64
}

struct Outcome {
    height: f64,
    draft: f64,
    closure: f64,
}

fn settle_and_push(backend: &mut dyn Backend, bed: &State, settle: u64, push: u64) -> Outcome {
    backend.upload(bed).unwrap();
    backend.step(settle).unwrap();
    let mut s = bed.clone();
    backend.download(&mut s).unwrap();
    let height = mean_height(&s);
    // A vertical blade enters from the left wall at 0.2 m/s.
    add_pushing_blade(&mut s, 0.2, 0.3);
    s.energy = Default::default();
    s.contacts.stale = true;
    backend.upload(&s).unwrap();
    let records = 50;
    let mut draft = 0.0;
    for _ in 0..records {
        backend.step(push / records).unwrap();
        draft += backend.tool_loads().unwrap()[1].force.x;
    }
    let e = backend.energy().unwrap();
    let work = e.boundary[1][0] + e.boundary[1][1];
    Outcome {
        height,
        draft: draft / records as f64,
        closure: e.residual().abs() / work,
    }
}

/// `n` disks rained into a box `width` wide, settled and pushed for the given numbers of steps
/// of `dt`; the CPU, GPU f64 and GPU f32 results compared.
fn agreement(n: usize, width: f64, dt: f64, (settle, push): (u64, u64), draft_tol: f64) {
    let mut bed = rained_bed(n, width, 0.002, 0.003, 0.3, 0.7, 5);
    bed.params.time_step = TimeStep::Fixed(dt);
    let mut results = Vec::new();
    for backend in backends().iter_mut() {
        let o = settle_and_push(backend.as_mut(), &bed, settle, push);
        let tol = tolerance(backend.as_ref(), 1e-3, 2e-2);
        eprintln!(
            "{} {:?}: height {:.6} m, draft {:.4} N, closure {:.2e}",
            backend.name(),
            backend.capabilities().precision,
            o.height,
            o.draft,
            o.closure
        );
        assert!(o.draft > 0.0, "the blade pushes in +x: {}", o.draft);
        assert!(o.closure < tol, "ledger residual {:e} > {tol:e}", o.closure);
        results.push((backend.name(), o));
    }
    let cpu = &results[0].1;
    for (name, o) in &results[1..] {
        assert!(
            rel(o.height, cpu.height) < 0.01,
            "{name}: height {} vs cpu {}",
            o.height,
            cpu.height
        );
        assert!(
            rel(o.draft, cpu.draft) < draft_tol,
            "{name}: draft {} vs cpu {}",
            o.draft,
            cpu.draft
        );
    }
}

#[test]
fn gpu_settles_and_pushes_like_the_cpu_400() {
    // 4e-5 s is a tenth of the smallest disk's sqrt(m / kn) = 4.4e-4 s: the 0.24 s settle and
    // the 18 mm push in half the steps of 2e-5 s (lavapipe's cost is per step; the ledger's
    // O(dt^2) residual four times larger, still under its tolerance: measured below).
    agreement(400, 0.1, 4e-5, (6_000, 2_250), 0.05);
}

#[test]
#[ignore = "1,000 disks: minutes on lavapipe; make verify runs it"]
fn gpu_settles_and_pushes_like_the_cpu_1k() {
    agreement(1_000, 0.15, 2e-5, (15_000, 10_000), 0.05);
}

#[test]
#[ignore = "10,000 disks: an hour on lavapipe; make verify runs it"]
fn gpu_settles_and_pushes_like_the_cpu_10k() {
    agreement(10_000, 0.5, 2e-5, (15_000, 10_000), 0.02);
}

/// The GPU backend is deterministic run to run (rows sorted by partner, fixed reduction trees,
/// no float atomics), and a download followed by a fresh upload - what a checkpoint, a stage
/// change or the CLI's host copy does - continues bitwise as if never interrupted.
#[test]
fn gpu_runs_are_deterministic_and_survive_a_round_trip_through_the_host() {
    let mut bed = rained_bed(300, 0.08, 0.002, 0.003, 0.3, 0.7, 9);
    bed.params.time_step = TimeStep::Fixed(2e-5);
    for precision in [GpuPrecision::F32, GpuPrecision::F64] {
        let Some(mut gpu) = gpu_backend(precision) else {
            return;
        };
        let straight = |gpu: &mut GpuBackend| {
            gpu.upload(&bed).unwrap();
            gpu.step(3_000).unwrap();
            let mut s = bed.clone();
            gpu.download(&mut s).unwrap();
            s
        };
        let a = straight(&mut gpu);
        let b = straight(&mut gpu);
        assert_eq!(a.state_hash(), b.state_hash(), "{precision:?}: run to run");
        gpu.upload(&bed).unwrap();
        gpu.step(1_000).unwrap();
        let mut half = bed.clone();
        gpu.download(&mut half).unwrap();
        gpu.upload(&half).unwrap();
        gpu.step(2_000).unwrap();
        let mut c = bed.clone();
        gpu.download(&mut c).unwrap();
        let p = &c.particles.bodies;
        let q = &a.particles.bodies;
        assert!(
            (0..p.len()).all(|k| p.pos[k] == q.pos[k] && p.vel[k] == q.vel[k]),
            "{precision:?}: round trip changed the trajectories"
        );
        assert!(a.energy.body < 0.0, "the bed fell");
    }
}

/// A servo-controlled lid (the shear box's and oedometer's wall) on every backend: the GPU's
/// wall stage (reduced contact stiffness, servo gain and velocity memory 0.5, clamped speed)
/// follows the CPU's - to
/// round-off in f64 (1e-6), within 2 % in f32 (whose bed rearranges differently under the
/// lid: 0.8 % in height measured) - and holds the target stress within 5 %. The full case
/// runs the lid for 20,000 steps, the short one (the GPU's in CI) for 12,000; each GPU run is
/// compared with the CPU run of its size.
#[test]
fn gpu_servo_lid_follows_the_cpu() {
    let mut bed = rained_bed(150, 0.08, 0.002, 0.003, 0.5, 0.7, 4);
    bed.params.time_step = TimeStep::Fixed(2e-5);
    let mut state = run_cpu(&bed, 1, 20_000);
    let target = 2000.0;
    add_servo_lid(&mut state, 0.08, target, 0.5);
    let mut results = Vec::new();
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        backend.upload(&state).unwrap();
        backend.step(size.pick(20_000, 12_000)).unwrap();
        let loads = backend.tool_loads().unwrap();
        let stress = -loads[1].force.y / 0.08;
        let y = loads[1].position.y;
        eprintln!("{name}: lid stress {stress} Pa at y = {y}");
        assert!(rel(stress, target) < 0.05, "{name}: {stress}");
        let reference = backend.name() == "cpu";
        let tol = tolerance(backend.as_ref(), 1e-6, 2e-2);
        results.push((name, *size, reference, tol, stress, y));
    }
    for (name, size, _, tol, s, y) in results.iter().filter(|r| !r.2) {
        let (_, _, _, _, s0, y0) = results
            .iter()
            .find(|r| r.2 && r.1 == *size)
            .expect("the CPU runs every size");
        assert!(rel(*s, *s0) < *tol, "{name}: stress {s} vs cpu {s0}");
        assert!(rel(*y, *y0) < *tol, "{name}: lid at {y} vs cpu {y0}");
    }
}
