//! Kill-and-resume: `granular run` is interrupted mid-stage (SIGKILL after a checkpoint, and
//! Ctrl-C = SIGINT, and SIGTERM, what a batch scheduler sends before its kill), `granular resume`
//! continues, and the result is bitwise the same as an
//! uninterrupted run: the same series.csv bytes, state hash and energies.

#[path = "cli_common.rs"]
mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SCENARIO: &str = "tests/good/resume_bed.toml";

fn reference() -> &'static (String, serde_json::Value) {
    static R: std::sync::OnceLock<(String, serde_json::Value)> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        // One reference per process: cargo-nextest runs each test in its own process, side by
        // side, and a shared directory would be removed under a run still writing it.
        let out = scratch(&format!("resume-reference-{}", std::process::id())).join("run");
        let o = run(&["run", SCENARIO, "--out", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        read(&out)
    })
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
