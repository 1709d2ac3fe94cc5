//! `granular check` on the fixtures: every good file and every shipped scenario passes; every bad
//! file exits 2 with its expected message (first line `# expect: ...`), at FILE:LINE:COL, and
//! never panics.

#[path = "cli_common.rs"]
mod common;
use common::*;

fn toml_files(dir: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn good_fixtures_and_shipped_scenarios_pass_check() {
    let mut files = toml_files("tests/good");
    files.extend(toml_files("scenarios"));
    files.extend(toml_files("scenarios/verification"));
    let thesis = toml_files("scenarios/thesis");
    assert!(
        thesis.len() >= 120,
        "scenarios/thesis: {} files",
        thesis.len()
    );
    files.extend(thesis);
    assert!(files.len() >= 6, "fixtures missing: {files:?}");
    // One check builds the whole bed (1-2 s for a thesis case): spread them over the cores.
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let per_worker = files.len().div_ceil(workers);
    std::thread::scope(|scope| {
        for part in files.chunks(per_worker) {
            scope.spawn(move || {
                for f in part {
                    let o = run(&["check", "--no-timing", f.to_str().unwrap()]);
                    let t = text(&o);
                    assert_eq!(o.status.code(), Some(0), "{}: {t}", f.display());
                    assert!(t.contains(": ok (format version 1)"), "{t}");
                    assert!(t.contains("time step:") && t.contains("particles:"), "{t}");
                }
            });
        }
    });
}

#[test]
fn bad_fixtures_exit_2_with_their_message_and_location() {
    let files = toml_files("tests/bad");
    assert!(files.len() >= 20, "bad fixtures missing");
    for f in files {
        let src = std::fs::read_to_string(&f).unwrap();
        let expect = src
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be '# expect: ...'", f.display()));
        let rel = f
            .strip_prefix(root())
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        let o = run(&["check", "--no-timing", &rel]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{rel}: expected exit 2, got: {t}");
        assert!(!t.contains("panicked"), "{rel}: {t}");
        assert!(t.contains(expect), "{rel}: expected '{expect}' in: {t}");
        // FILE:LINE:COL with a real line number.
        let loc = t
            .strip_prefix("error: ")
            .and_then(|r| r.strip_prefix(&format!("{rel}:")))
            .unwrap_or_else(|| panic!("{rel}: no FILE:LINE:COL in: {t}"));
        let mut parts = loc.splitn(3, ':');
        let line: usize = parts.next().unwrap().parse().unwrap_or(0);
        let col: usize = parts.next().unwrap().parse().unwrap_or(0);
        assert!(line >= 1 && col >= 1, "{rel}: bad location in {t}");
        assert!(
            line <= src.lines().count() + 1,
            "{rel}: line {line} past the end"
        );
    }
}

#[test]
fn check_summarises_particles_bodies_time_step_steps_and_run_time() {
    let o = run(&["check", "tests/good/tiny_push.toml"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    for want in [
        "particles:  150 bodies (150 disks)",
        "walls:      2 bodies, 4 parts, 4 elements",
        "time step:  2.000e-5 s (fixed)",
        "stage:      fill: settle to ratio 0.02 (at most 20000 steps)",
        "stage:      push: run 3000 steps; moves blade at [0.2, 0.0, 0.0]",
        "steps:      8000 to 23000",
        "run time:",
    ] {
        assert!(t.contains(want), "check output lacks '{want}': {t}");
    }
    assert!(t.lines().count() <= 24, "more than one screen: {t}");
}

#[test]
fn run_refuses_an_unknown_backend_and_a_missing_file_with_exit_2() {
    let o = run(&[
        "run",
        "tests/good/tiny_push.toml",
        "--backend",
        "tpu",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("expected cpu or gpu"), "{}", text(&o));
    let o = run(&["check", "tests/good/does_not_exist.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// `--backend gpu` runs a scenario end to end on the GPU backend (lavapipe in CI): the settle
/// and push of `tiny_push.toml` in f64 give the CPU's final blade force and energies to 1e-6
/// (same algorithm and order of sums; the chaotic bed amplifies round-off differences only
/// slowly over these 8,000 steps), the summary names the backend.
#[test]
fn run_with_the_gpu_backend_matches_the_cpu_run() {
    if granular_tests::gpu_backend(granular_core::backend::GpuPrecision::F64).is_none() {
        return;
    }
    let summary = |backend: &str| -> serde_json::Value {
        let out = scratch(&format!("gpu_run_{backend}"));
        let o = run(&[
            "run",
            "tests/good/tiny_push.toml",
            "--backend",
            backend,
            "--precision",
            "f64",
            "--out",
            out.to_str().unwrap(),
            "--force",
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{backend}: {}", text(&o));
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let (cpu, gpu) = (summary("cpu"), summary("gpu"));
    assert_eq!(gpu["backend"], "gpu");
    assert!(
        gpu["device"].as_str().unwrap().contains("F64"),
        "{}",
        gpu["device"]
    );
    assert_eq!(cpu["steps"], gpu["steps"]);
    let close = |a: &serde_json::Value, b: &serde_json::Value, what: &str| {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-6 * a.abs().max(1e-9),
            "{what}: cpu {a} gpu {b}"
        );
    };
    close(&cpu["energy"]["body"], &gpu["energy"]["body"], "body work");
    close(
        &cpu["energy"]["boundary"],
        &gpu["energy"]["boundary"],
        "boundary work",
    );
    close(
        &cpu["tools"][1]["force"][0],
        &gpu["tools"][1]["force"][0],
        "blade force x",
    );
}

/// A deterministic stand-in for the cargo-fuzz target (fuzz/), run on stable: truncations and
/// byte substitutions of every fixture must parse or fail with a message, never panic.
#[test]
fn mutated_fixtures_never_panic_the_parser() {
    let mut files = toml_files("tests/good");
    files.extend(toml_files("tests/bad"));
    files.extend(toml_files("scenarios"));
    let subs: [&[u8]; 8] = [
        b"",
        b"=",
        b"[",
        b"]",
        b"\"",
        b"-1e999",
        b"\n[[walls]]\n",
        b"x",
    ];
    let mut cases = 0;
    let mut rng: u64 = 0x9e3779b97f4a7c15;
    for f in files {
        let src = std::fs::read(&f).unwrap();
        for k in 0..40 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let at = (rng as usize) % src.len().max(1);
            let mut m = src.clone();
            if k % 2 == 0 {
                m.truncate(at);
            } else {
                let sub = subs[(rng >> 32) as usize % subs.len()];
                let end = (at + 1 + (rng >> 40) as usize % 8).min(m.len());
                m.splice(at..end, sub.iter().copied());
            }
            if let Ok(text) = String::from_utf8(m) {
                let r = std::panic::catch_unwind(|| granular_cli::scenario::parse("m.toml", &text));
                assert!(
                    r.is_ok(),
                    "parser panicked on a mutation of {}",
                    f.display()
                );
                if let Ok(Err(e)) = r {
                    assert!(!e.message.is_empty());
                }
                cases += 1;
            }
        }
    }
    assert!(cases > 500);
}

/// The annotated example of scenarios/README.md is a valid, complete scenario.
#[test]
fn readme_annotated_example_passes_check() {
    let readme = std::fs::read_to_string(root().join("scenarios/README.md")).unwrap();
    let start = readme.find("## Annotated example").expect("section");
    let block = &readme[start..];
    let a = block.find("```toml\n").unwrap() + 8;
    let b = a + block[a..].find("```").unwrap();
    let file = scratch("readme").join("example.toml");
    std::fs::write(&file, &block[a..b]).unwrap();
    let o = run(&["check", "--no-timing", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

/// scenarios/thesis holds the whole run matrix: blades alpha 60/70/80/90 x h 100..350 mm in corn
/// and wheat, with the heap (10 mm/s) and at constant depth (0.5 mm/s, Sec. 5.3), buckets beta
/// 0/10/20 x Wb 49.1/93.2/138.3/202.1 N in corn and wheat; each blade run carries the Table 4.1
/// comparison parameters and each bucket run its Wb and tilt.
#[test]
fn thesis_run_matrix_is_shipped() {
    let dir = root().join("scenarios/thesis");
    for (m, phi, delta, rho) in [
        ("corn", "26.4", "14.3", "778"),
        ("wheat", "23", "15.8", "703"),
    ] {
        for a in [60, 70, 80, 90] {
            for (h, suffix) in [100, 150, 200, 250, 300, 350]
                .into_iter()
                .flat_map(|h| [(h, ""), (h, "_constant_depth")])
            {
                let f = dir.join(format!("blade_{m}_a{a}_h{h}{suffix}.toml"));
                let s = std::fs::read_to_string(&f)
                    .unwrap_or_else(|_| panic!("{} missing", f.display()));
                for want in [
                    format!("alpha_deg = {a}.0"),
                    format!("depth = {:.3}", h as f64 / 1000.0),
                    format!("phi_deg = {phi}"),
                    format!("delta_deg = {delta}"),
                    format!("bulk_density = {rho}"),
                ] {
                    assert!(s.contains(&want), "{}: lacks {want}", f.display());
                }
                let (speed, cut) = if suffix.is_empty() {
                    ("0.01", "duration = 40.0")
                } else {
                    ("0.0005", "duration = 500.0")
                };
                assert!(
                    s.contains(&format!("velocity = [{speed}, 0.0, 0.0]")) && s.contains(cut),
                    "{}: {speed} m/s, {cut}",
                    f.display()
                );
                assert_eq!(
                    s.contains("[constant_depth]"),
                    !suffix.is_empty(),
                    "{}",
                    f.display()
                );
            }
        }
    }
    for (m, b) in ["corn", "wheat"]
        .into_iter()
        .flat_map(|m| [0, 10, 20].map(|b| (m, b)))
    {
        for w in ["49.1", "93.2", "138.3", "202.1"] {
            let f = dir.join(format!("bucket_{m}_b{b}_w{}.toml", w.replace('.', "p")));
            let s =
                std::fs::read_to_string(&f).unwrap_or_else(|_| panic!("{} missing", f.display()));
            assert!(
                s.contains(&format!("rig_tilt_deg = {b}.0")),
                "{}",
                f.display()
            );
            assert!(s.contains(&format!("weight = {w}")), "{}", f.display());
        }
    }
}
