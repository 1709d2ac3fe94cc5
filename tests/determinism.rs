//! Bitwise determinism: equal state hashes for 1, 2 and 4 threads, and a checkpoint-restart equals
//! an uninterrupted run (in memory and through a file).

use granular_core::checkpoint;
use granular_core::prelude::*;
use granular_tests::*;

fn mixed_bed() -> State {
    mixed_bed_of(600, 40)
}

/// A rained bed of `disks` disks and `clumps` two-disk clumps, with a blade moving in.
fn mixed_bed_of(disks: usize, clumps: usize) -> State {
    let mut state = rained_bed(disks, 0.2, 0.002, 0.004, 0.3, 0.7, 42);
    let g = state.materials.id("grain").unwrap();
    let t = two_disk_clump();
    for k in 0..clumps {
        let x = 0.02 + 0.004 * (k % 40) as f64 * 1.0;
        state
            .particles
            .add_clump(
                &state.materials,
                g,
                &t,
                Vec2::new(x, 0.5),
                0.1 * k as f64,
                1.0,
                MassModel::default(),
            )
            .unwrap();
    }
    state.materials.materials[0].normal_damping = 0.1;
    state.materials.materials[0].rolling_friction = 0.05;
    state.materials.resolve().unwrap();
    let steel = state.materials.id("steel").unwrap();
    let blade = state
        .walls
        .add_body(
            "blade",
            Vec2::new(0.2, 0.05),
            WallMotion::constant(-0.2, 0.0, 0.1),
        )
        .unwrap();
    state
        .walls
        .add_segment(
            blade,
            "face",
            steel,
            Vec2::new(0.195, 0.0),
            Vec2::new(0.195, 0.1),
            true,
        )
        .unwrap();
    state
}

/// Runs `state` 3,000 steps on 1, 2 and 4 threads and asserts equal state hashes (and that the
/// run did something).
fn assert_bitwise_for_1_2_and_4_threads(state: &State) {
    let hashes: Vec<u64> = [1, 2, 4]
        .iter()
        .map(|&t| run_cpu(state, t, 3_000).state_hash())
        .collect();
    assert_eq!(hashes[0], hashes[1], "1 vs 2 threads");
    assert_eq!(hashes[0], hashes[2], "1 vs 4 threads");
    assert_ne!(hashes[0], state.state_hash());
}

#[test]
fn results_are_bitwise_identical_for_1_2_and_4_threads() {
    assert_bitwise_for_1_2_and_4_threads(&mixed_bed());
}

/// The same without the energy ledger (the batched kernel's other variant), and the sweep's
/// strips (640 bodies = 3 chunks: at 2 threads they trade rows, at 4 (3 strips, not one per
/// thread) chunks 1 and 2 are left to the second pass).
#[test]
fn results_without_the_energy_ledger_are_bitwise_identical_for_1_2_and_4_threads() {
    let mut state = mixed_bed();
    state.params.track_energy = false;
    assert_bitwise_for_1_2_and_4_threads(&state);
}

/// Strips that trade rows (one strip per thread: the previous strip hands the next the rows
/// that refer to its first chunks, whose body stage it runs itself at its end): a bed of 2,600
/// disks (11 chunks of 256) settling in a narrow box (rows reach ~2 chunks ahead), with and
/// without the ledger, on 1, 2, 3 and 11 threads (11: one chunk per strip, so a head chunk is
/// also reached from two strips back and goes to the second pass) - the same bits.
#[test]
fn strips_that_trade_rows_give_the_same_bits() {
    for track_energy in [true, false] {
        let mut state = rained_bed(2_600, 0.12, 0.001, 0.0015, 0.3, 0.7, 7);
        state.params.track_energy = track_energy;
        let hashes: Vec<u64> = [1, 2, 3, 11]
            .iter()
            .map(|&t| run_cpu(&state, t, 1_500).state_hash())
            .collect();
        assert!(
            hashes.iter().all(|&h| h == hashes[0]),
            "ledger {track_energy}: {hashes:x?}"
        );
        assert_ne!(hashes[0], state.state_hash());
    }
}

#[test]
fn checkpoint_restart_equals_an_uninterrupted_run() {
    let state = mixed_bed();
    let straight = run_cpu(&state, 2, 2_000);
    let half = run_cpu(&state, 1, 1_000);
    // In memory.
    let restored = checkpoint::from_bytes(&checkpoint::to_bytes(&half).unwrap()).unwrap();
    assert_eq!(restored, half);
    let resumed = run_cpu(&restored, 4, 1_000);
    assert_eq!(resumed.state_hash(), straight.state_hash());
    assert_eq!(resumed.particles, straight.particles);
    // Through a file, written atomically.
    let dir = std::env::temp_dir().join(format!("granular-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    checkpoint::save(&half, &path).unwrap();
    let loaded = checkpoint::load(&path).unwrap();
    assert_eq!(
        run_cpu(&loaded, 1, 1_000).state_hash(),
        straight.state_hash()
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Regression (session 8's review): the first step of each `step` call decided on a rebuild
/// from twice the largest displacement (the second largest was not known yet), a resumed run
/// from the loaded maximum, so the rebuild schedule - not the results - depended on how the
/// steps were split into calls. Now the same rebuilds at the same steps, however split and
/// through a checkpoint.
#[test]
fn the_rebuild_schedule_does_not_depend_on_how_the_steps_are_split() {
    let state = mixed_bed();
    let straight = run_cpu(&state, 2, 1_500);
    assert!(
        straight.contacts.rebuilds > 5,
        "{} rebuilds",
        straight.contacts.rebuilds
    );
    let mut cpu = CpuBackend::new(2).unwrap();
    cpu.upload(&state).unwrap();
    let mut taken = 0;
    for (k, n) in [1u64, 7, 1, 50, 3, 200, 1, 1, 90]
        .iter()
        .cycle()
        .enumerate()
    {
        let n = (*n).min(1_500 - taken);
        if n == 0 {
            break;
        }
        if k == 5 {
            // Through a checkpoint.
            let mut mid = state.clone();
            cpu.download(&mut mid).unwrap();
            let loaded = checkpoint::from_bytes(&checkpoint::to_bytes(&mid).unwrap()).unwrap();
            cpu = CpuBackend::new(1).unwrap();
            cpu.upload(&loaded).unwrap();
        }
        cpu.step(n).unwrap();
        taken += n;
    }
    let mut split = state.clone();
    cpu.download(&mut split).unwrap();
    assert_eq!(split.contacts.rebuilds, straight.contacts.rebuilds);
    assert_eq!(split.contacts.pos_at_build, straight.contacts.pos_at_build);
    assert_eq!(split.contacts.pairs, straight.contacts.pairs);
    assert_eq!(split.state_hash(), straight.state_hash());
}

#[test]
fn a_corrupt_checkpoint_is_an_error_not_a_panic() {
    let err = checkpoint::from_bytes(b"GRNCKPT5garbage")
        .unwrap_err()
        .to_string();
    assert!(err.contains("corrupt checkpoint"), "{err}");
    // Checkpoints of the formats before the ledger's `removed` term, before the slots' owners,
    // before the checksum and before the bonds.
    for format in [1, 2, 3, 4] {
        let err = checkpoint::from_bytes(format!("GRNCKPT{format}garbage").as_bytes())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(&format!("format {format}")) && err.contains("rerun"),
            "{err}"
        );
    }
    let err = checkpoint::from_bytes(b"hello").unwrap_err().to_string();
    assert!(err.contains("not a granular checkpoint"), "{err}");
}

/// One flipped bit anywhere in a checkpoint is an error, never a panic or a silently different
/// state (issue 18: a flipped byte was resumed with another result, or panicked in the pair
/// batch); the intact bytes load back to the same state.
#[test]
fn a_flipped_bit_anywhere_in_a_checkpoint_is_refused() {
    let state = run_cpu(&mixed_bed(), 1, 200);
    let bytes = checkpoint::to_bytes(&state).unwrap();
    let back = checkpoint::from_bytes(&bytes).unwrap();
    assert_eq!(back.state_hash(), state.state_hash());
    for k in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[k] ^= 1 << (k % 8);
        let err = checkpoint::from_bytes(&bad).expect_err("a damaged checkpoint is refused");
        let err = err.to_string();
        assert!(
            err.contains("corrupt checkpoint") || err.contains("not a granular checkpoint"),
            "byte {k}: {err}"
        );
    }
    let cut = checkpoint::from_bytes(&bytes[..bytes.len() - 1]).unwrap_err();
    assert!(cut.to_string().contains("corrupt checkpoint"), "{cut}");
}

/// A checkpoint whose checksum matches but whose contents break the state's invariants (crafted,
/// or damaged and summed again) is refused with the broken invariant named, never stepped into a
/// panic on an out-of-range index (issue 18: `pair_batch.rs:183` index out of bounds).
#[test]
fn a_checkpoint_with_a_valid_checksum_but_broken_indices_is_refused() {
    let state = run_cpu(&mixed_bed(), 1, 400);
    assert!(!state.contacts.pairs.slots.is_empty() && !state.contacts.walls.slots.is_empty());
    type Break = fn(&mut State);
    let cases: [(&str, Break); 12] = [
        ("pebbles.material[3]", |s| {
            s.particles.pebbles.material[3] = 99
        }),
        ("pebbles.body[5]", |s| {
            s.particles.pebbles.body[5] = 1_000_000
        }),
        ("pebbles.body[5]", |s| s.particles.pebbles.body[5] = 6),
        ("contacts.pairs.other[0]", |s| {
            s.contacts.pairs.slots[0].other = u32::MAX
        }),
        ("contacts.pairs slot 0", |s| {
            s.contacts.pairs.slots[0].owner += 1
        }),
        ("contacts.walls.element", |s| {
            s.contacts.walls.slots[0].element = 4_000
        }),
        ("bodies.pebble.start", |s| {
            s.particles.bodies.pebble_start[2] = 1_000_000
        }),
        ("bodies.mass[0]", |s| s.particles.bodies.mass[0] = -1.0),
        ("bodies.pos[0]", |s| s.particles.bodies.pos[0].x = f64::NAN),
        ("walls.elements.part[0]", |s| s.walls.elements[0].part = 7),
        ("bodies.angle", |s| {
            s.particles.bodies.angle.pop();
        }),
        ("the material pair table", |s| {
            s.materials.pairs.pop();
        }),
    ];
    for (what, break_it) in cases {
        let mut bad = state.clone();
        break_it(&mut bad);
        let bytes = checkpoint::to_bytes(&bad).unwrap();
        let err = checkpoint::from_bytes(&bytes).expect_err(what).to_string();
        assert!(
            err.contains("corrupt checkpoint") && err.contains(what),
            "{what}: {err}"
        );
    }
}

/// Bytes changed anywhere in a checkpoint and the checksum summed again (the worst a damaged or
/// crafted file can do): each is refused, or decodes to a state that steps without a panic.
#[test]
fn a_resummed_damaged_checkpoint_never_panics() {
    let state = run_cpu(&mixed_bed_of(30, 6), 1, 3_000);
    assert!(!state.contacts.pairs.slots.is_empty() && !state.contacts.walls.slots.is_empty());
    let bytes = checkpoint::to_bytes(&state).unwrap();
    let payload = &bytes[8..bytes.len() - 4];
    let (mut refused, mut stepped) = (0, 0);
    // Every third byte, three values each: a stride through every field of the file.
    for k in (0..payload.len()).step_by(3) {
        for value in [0x00, 0xff, payload[k] ^ 0x10] {
            let mut bad = payload.to_vec();
            bad[k] = value;
            let mut file = bytes[..8].to_vec();
            file.extend(&bad);
            file.extend(checkpoint::checksum(&bad));
            let Ok(loaded) = checkpoint::from_bytes(&file) else {
                refused += 1;
                continue;
            };
            let outcome = std::panic::catch_unwind(|| {
                let mut cpu = CpuBackend::new(1).unwrap();
                cpu.upload(&loaded).and_then(|_| cpu.step(20)).is_ok()
            });
            assert!(outcome.is_ok(), "byte {k} = {value:#x} panicked");
            stepped += 1;
        }
    }
    eprintln!(
        "{} bytes: {refused} refused, {stepped} stepped",
        payload.len()
    );
    assert!(
        refused > 0 && stepped > 0,
        "{refused} refused, {stepped} stepped"
    );
}

/// The contact history survives neighbour-list rebuilds: the rebuild schedule is invisible in the
/// results, so a skin that forces a rebuild almost every step and one that rarely rebuilds give
/// bitwise-equal states (a lost shear force would change the trajectory at once).
#[test]
fn rebuild_schedule_does_not_change_results() {
    let mut tight = mixed_bed();
    tight.params.skin = 2e-5;
    let mut loose = mixed_bed();
    loose.params.skin = 2e-3;
    let a = run_cpu(&tight, 1, 2_000);
    let b = run_cpu(&loose, 2, 2_000);
    assert!(
        a.contacts.rebuilds > 3 * b.contacts.rebuilds,
        "{} vs {} rebuilds",
        a.contacts.rebuilds,
        b.contacts.rebuilds
    );
    assert_eq!(a.state_hash(), b.state_hash());
    // Contacts with shear history existed.
    assert!(a
        .contacts
        .pairs
        .slots
        .iter()
        .any(|s| s.history.shear_force != 0.0));
}

/// Regression: the energy ledger, too, is independent of the rebuild schedule - a pair or wall
/// contact that separates by more than the skin in one step is kept until its last step's work is
/// settled, and a wall slot keeps its contact normal across a rebuild.
#[test]
fn rebuild_schedule_does_not_change_the_energy_ledger() {
    let base = rained_bed(300, 0.2, 0.002, 0.004, 0.3, 0.7, 42);
    let mut tight = base.clone();
    tight.params.skin = 2e-5;
    let mut loose = base;
    loose.params.skin = 2e-3;
    let a = run_cpu(&tight, 1, 1_000);
    let b = run_cpu(&loose, 1, 1_000);
    assert_eq!(a.particles, b.particles);
    assert_eq!(a.energy, b.energy);
}
