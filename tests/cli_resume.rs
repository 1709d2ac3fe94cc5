//! Kill-and-resume: `granular run` is interrupted mid-stage (SIGKILL after a checkpoint, and
//! Ctrl-C = SIGINT, and SIGTERM, what a batch scheduler sends before its kill), `granular resume`
//! continues, and the result is bitwise the same as an
//! uninterrupted run: the same series.csv bytes, state hash and energies.

use crate::cli_common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SCENARIO: &str = "tests/good/resume_bed.toml";

fn reference() -> &'static (String, serde_json::Value) {
    static R: std::sync::OnceLock<(String, serde_json::Value)> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        // One reference run per build of the binary and version of the scenario, shared by the
        // test processes (cargo-nextest runs each test in its own process, side by side): each
        // process that finds none runs its own in a directory of its own and renames it into
        // place when complete; a rename that loses the race leaves the winner's untouched, and
        // the loser reads its own. A shared directory is never written once it exists.
        let shared = scratch_path(&format!("resume-reference-{}", build_key()));
        if shared.join("summary.json").exists() {
            return read(&shared);
        }
        let mine = scratch(&format!("resume-reference-{}", std::process::id())).join("run");
        let o = run(&["run", SCENARIO, "--out", mine.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        match std::fs::rename(&mine, &shared) {
            Ok(()) => read(&shared),
            Err(_) => read(&mine),
        }
    })
}

/// The binary's size and modification time and the scenario's bytes, hashed: a new build or an
/// edited scenario makes a new reference.
fn build_key() -> String {
    use std::hash::{Hash, Hasher};
    let meta = std::fs::metadata(granular()).unwrap();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    meta.len().hash(&mut h);
    meta.modified().unwrap().hash(&mut h);
    std::fs::read(root().join(SCENARIO)).unwrap().hash(&mut h);
    format!("{:016x}", h.finish())
}

fn read(dir: &Path) -> (String, serde_json::Value) {
    let csv = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    (csv, s)
}

fn interrupted_run(name: &str, signal: &str) -> std::path::PathBuf {
    let out = scratch(name).join("run");
    let mut child = Command::new(granular())
        .current_dir(root())
        .args([
            "run",
            SCENARIO,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--threads",
            "2",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the second stage's first checkpoint (mid-run, mid-stage), then interrupt.
    let t0 = Instant::now();
    loop {
        let progressed = std::fs::read_to_string(out.join("series.csv"))
            .map(|s| s.lines().count() > 25)
            .unwrap_or(false);
        if progressed {
            break;
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("the run ended ({st}) before it could be interrupted: make the scenario longer");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = child.id().to_string();
    let st = Command::new("kill").args([signal, &pid]).status().unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the run finished before the signal arrived"
    );
    assert!(
        !out.join("summary.json").exists(),
        "an interrupted run has no summary"
    );
    assert!(out.join("checkpoint.bin").exists());
    if signal == "-INT" || signal == "-TERM" {
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(err.contains("interrupted at step"), "{err}");
        assert_eq!(status.code(), Some(1), "{err}");
    }
    out
}

fn resume_and_compare(out: &Path) {
    let o = run(&["resume", out.to_str().unwrap(), "--quiet", "--threads", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    for d in [out.to_path_buf(), out.join("frames"), out.join("plots")] {
        for e in std::fs::read_dir(&d).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().to_string();
            assert!(!name.contains(".tmp"), "temporary file left: {name}");
        }
    }
    let (csv, summary) = read(out);
    let (ref_csv, ref_summary) = reference();
    assert_eq!(
        &csv, ref_csv,
        "series.csv differs from the uninterrupted run"
    );
    assert_eq!(summary["state_hash"], ref_summary["state_hash"]);
    assert_eq!(summary["energy"], ref_summary["energy"]);
    assert_eq!(summary["steps"], ref_summary["steps"]);
    assert_eq!(summary["stages"], ref_summary["stages"]);
    assert_eq!(summary["frames"], ref_summary["frames"]);
}

#[test]
fn killed_run_resumes_bitwise() {
    let out = interrupted_run("resume-kill", "-KILL");
    resume_and_compare(&out);
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_resume_continues_bitwise() {
    let out = interrupted_run("resume-int", "-INT");
    let o = run(&["inspect", out.to_str().unwrap()]);
    assert!(text(&o).contains("unfinished run"), "{}", text(&o));
    resume_and_compare(&out);
    // A finished directory is not started over by accident.
    let o = run(&["run", SCENARIO, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("already holds a run"));
}

/// Batch schedulers (SLURM, PBS) send SIGTERM before the kill: it checkpoints as Ctrl-C does
/// and exits 1, and resume continues bitwise (issue 18; before, SIGTERM killed the run at once).
#[test]
fn sigterm_writes_a_checkpoint_and_resume_continues_bitwise() {
    let out = interrupted_run("resume-term", "-TERM");
    resume_and_compare(&out);
}

/// A user's files are never deleted (issue 18: `run` into a directory without a checkpoint
/// removed `plots/`, `frames/` and `summary.json` whatever they held, exit 0). Without `--force`
/// a non-empty directory that holds no run is refused (exit 2) and left as it was; with
/// `--force` only the files a run writes are replaced: the user's figure, photo and notes stay.
#[test]
fn a_users_files_in_the_output_directory_are_never_deleted() {
    let out = scratch("users-files").join("run");
    let mine = [
        ("plots/figure.png", "my figure"),
        ("frames/photo_00001.jpg", "my photo"),
        ("notes.txt", "my notes"),
        ("summary.json", "{\"mine\": true}"),
    ];
    for (name, text) in mine {
        let p = out.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
    }
    let o = run_scenario("tests/good/tiny_push.toml", &out, &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("is not empty and holds no run"), "{t}");
    for (name, text) in mine {
        assert_eq!(
            std::fs::read_to_string(out.join(name)).unwrap(),
            text,
            "{name}"
        );
    }
    let forced_run = || {
        let o = run_scenario("tests/good/tiny_push.toml", &out, &["--force"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        for (name, text) in &mine[..3] {
            assert_eq!(
                &std::fs::read_to_string(out.join(name)).unwrap(),
                text,
                "{name} kept"
            );
        }
    };
    forced_run();
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("state_hash"),
        "the run's summary replaced the file of that name"
    );
    // A second --force run replaces the first run's files, and only those.
    let entries = |d: &Path| std::fs::read_dir(d).unwrap().flatten().count();
    let first_plots = entries(&out.join("plots"));
    forced_run();
    assert_eq!(
        entries(&out.join("plots")),
        first_plots,
        "the same plots, none left over or lost"
    );
}

/// One run per output directory (issue 18: two runs started together into one `--out` both
/// exited 0 and left a directory that mixed them). While a run holds `granular.lock`, a second
/// `run --force` or a `resume` there is refused, exit 2, naming the holder; once the holder is
/// killed (SIGKILL leaves its lock behind), `resume` takes the stale lock over with a message and
/// finishes bitwise as the uninterrupted run.
#[test]
fn one_run_per_output_directory_and_a_stale_lock_is_taken_over() {
    let out = scratch("locked").join("run");
    let dir = out.to_str().unwrap();
    let mut first = Command::new(granular())
        .current_dir(root())
        .args(["run", SCENARIO, "--out", dir, "--quiet", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !std::fs::read_to_string(out.join("series.csv")).is_ok_and(|s| s.lines().count() > 5) {
        assert!(
            first.try_wait().unwrap().is_none(),
            "the first run ended too soon"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the first run wrote nothing"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let holder = format!("in use by granular process {}", first.id());
    for args in [
        vec!["run", SCENARIO, "--out", dir, "--quiet", "--force"],
        vec!["resume", dir, "--quiet"],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(&holder), "{args:?}: {}", text(&o));
    }
    let pid = first.id();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(
        out.join("granular.lock").exists(),
        "SIGKILL leaves the lock"
    );
    let o = run(&["resume", dir, "--threads", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("taking over"))
            && text(&o).contains(&format!("process {pid}, which no longer runs")),
        "{}",
        text(&o)
    );
    assert!(!out.join("granular.lock").exists(), "released at the end");
    let (csv, summary) = read(&out);
    let (ref_csv, ref_summary) = reference();
    assert_eq!(
        &csv, ref_csv,
        "series.csv differs from the uninterrupted run"
    );
    assert_eq!(summary["state_hash"], ref_summary["state_hash"]);
}

/// A damaged checkpoint is a clear error, exit 2 (issue 18: one flipped byte in
/// `checkpoint.bin` was resumed with exit 0 and a different result, or panicked in the pair
/// batch, or was reported as an instability). Bytes flipped across the file - the format tag,
/// the progress, the state, the checksum - are each refused, and the intact file still resumes.
#[test]
fn a_damaged_checkpoint_is_refused_and_never_resumed() {
    let out = interrupted_run("resume-damaged", "-KILL");
    let path = out.join("checkpoint.bin");
    let intact = std::fs::read(&path).unwrap();
    let n = intact.len();
    let positions = [
        0,
        5,
        9,
        16,
        40,
        n / 4,
        n / 3,
        n / 2,
        2 * n / 3,
        n - 40,
        n - 5,
        n - 1,
    ];
    for k in positions {
        let mut bad = intact.clone();
        bad[k] ^= 0x10;
        std::fs::write(&path, &bad).unwrap();
        let o = run(&["resume", out.to_str().unwrap(), "--quiet"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "byte {k} of {n}: {t}");
        assert!(!t.contains("panicked"), "byte {k}: {t}");
        assert!(
            t.contains("the checkpoint is damaged") || t.contains("not a granular run checkpoint"),
            "byte {k}: {t}"
        );
    }
    std::fs::write(&path, &intact[..n - 100]).unwrap();
    let o = run(&["resume", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "cut short: {}", text(&o));
    std::fs::write(&path, &intact).unwrap();
    resume_and_compare(&out);
}

/// A run checkpoint whose checksum matches but whose progress does not fit the scenario (crafted,
/// or damaged and summed again: a stage beyond the last, a series row of the wrong width) is
/// refused with exit 2 before any stepping, never indexed into a panic.
#[test]
fn a_resummed_checkpoint_with_an_impossible_progress_is_refused() {
    use granular_cli::runner::Progress;
    let out = interrupted_run("resume-impossible", "-KILL");
    let path = out.join("checkpoint.bin");
    let intact = std::fs::read(&path).unwrap();
    let n = u64::from_le_bytes(intact[8..16].try_into().unwrap()) as usize;
    let progress: Progress = bincode::deserialize(&intact[16..16 + n]).unwrap();
    let state = &intact[16 + n..intact.len() - 4];
    type Break = fn(&mut Progress);
    let cases: [(&str, Break); 3] = [
        ("stage 99", |p| p.stage = 99),
        ("series row 0 has", |p| p.rows[0].push(1.0)),
        ("frame 0 is of stage 77", |p| p.frames[0].stage = 77),
    ];
    for (what, break_it) in cases {
        let mut bad = progress.clone();
        break_it(&mut bad);
        let encoded = bincode::serialize(&bad).unwrap();
        let mut file = intact[..8].to_vec();
        file.extend((encoded.len() as u64).to_le_bytes());
        file.extend(encoded);
        file.extend(state);
        let sum = granular_core::checkpoint::checksum(&file[8..]);
        file.extend(sum);
        std::fs::write(&path, &file).unwrap();
        let o = run(&["resume", out.to_str().unwrap(), "--quiet"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {t}");
        assert!(
            t.contains("the checkpoint is damaged") && t.contains(what) && !t.contains("panicked"),
            "{what}: {t}"
        );
    }
    std::fs::write(&path, &intact).unwrap();
    resume_and_compare(&out);
}

/// Unmounts a tmpfs when dropped (also when an assertion fails).
struct Mounted(std::path::PathBuf);

impl Drop for Mounted {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A full disk is an error, not a corrupt success (issue 18: on a tmpfs of 2.3-3.4 MB `run`
/// exited 0 with a `run.h5` that did not read back, HDF5's write errors lost, and `summary.json`
/// said `complete: true` before `run.h5`, the plots and the analysis were written). On tmpfs
/// file systems from 64 KiB to 16 MiB each run either completes with a `run.h5` that reads back,
/// or fails with exit 1 naming its directory, with no `summary.json` and no temporary file left.
#[test]
fn a_full_disk_is_an_error_and_leaves_no_summary() {
    let base = scratch("full-disk");
    let (mut failed, mut completed) = (0, 0);
    for kib in [64, 256, 1024, 2048, 2560, 3072, 16384] {
        let mnt = base.join(format!("fs{kib}"));
        std::fs::create_dir_all(&mnt).unwrap();
        let size = format!("size={kib}k");
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &size, "tmpfs"])
            .arg(&mnt)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            assert!(
                std::env::var("CI").map_or(true, |v| v != "true"),
                "CI=true: mounting a tmpfs failed (the test needs root)"
            );
            eprintln!("note: skipped: cannot mount a tmpfs (needs root)");
            return;
        }
        let _guard = Mounted(mnt.clone());
        let out = mnt.join("run");
        let o = run_scenario("tests/good/tiny_push.toml", &out, &[]);
        let t = text(&o);
        assert!(!t.contains("panicked"), "{kib} KiB: {t}");
        match o.status.code() {
            Some(0) => {
                completed += 1;
                let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
                assert!(
                    summary.contains("\"complete\": true"),
                    "{kib} KiB: {summary}"
                );
                let h5 = run(&["inspect", out.join("run.h5").to_str().unwrap()]);
                assert_eq!(
                    h5.status.code(),
                    Some(0),
                    "{kib} KiB: run.h5: {}",
                    text(&h5)
                );
            }
            Some(1) => {
                failed += 1;
                assert!(
                    t.contains(out.to_str().unwrap()),
                    "{kib} KiB: the path: {t}"
                );
                assert!(
                    !out.join("summary.json").exists(),
                    "{kib} KiB: a failed run has no summary"
                );
            }
            other => panic!("{kib} KiB: exit {other:?}: {t}"),
        }
        for d in [
            out.clone(),
            out.join("frames"),
            out.join("plots"),
            out.join("analysis"),
        ] {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                assert!(
                    !name.contains(".tmp"),
                    "{kib} KiB: temporary file left: {name}"
                );
            }
        }
    }
    assert!(
        failed > 0 && completed > 0,
        "{failed} sizes failed, {completed} completed"
    );
}
