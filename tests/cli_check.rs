//! `granular check` on the fixtures: every good file and every shipped scenario passes; every bad
//! file exits 2 with its expected message (first line `# expect: ...`), at FILE:LINE:COL, and
//! never panics.

use crate::cli_common::*;

fn toml_files(dir: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// A thesis case's kind: its file name without the parameter fields (`a60`, `h100`, `b0`,
/// `w49p1`), e.g. `blade_corn_constant_depth`.
fn thesis_kind(path: &std::path::Path) -> String {
    let stem = path.file_stem().unwrap().to_str().unwrap();
    let parameter = |f: &str| {
        let mut c = f.chars();
        matches!(c.next(), Some('a' | 'h' | 'b' | 'w'))
            && c.next().is_some_and(|d| d.is_ascii_digit())
    };
    let fields: Vec<&str> = stem.split('_').filter(|f| !parameter(f)).collect();
    fields.join("_")
}

/// The first and the last file (in name order) of each kind.
fn first_and_last_of_each_kind(files: &[std::path::PathBuf]) -> Vec<std::path::PathBuf> {
    let mut kinds: std::collections::BTreeMap<String, Vec<&std::path::PathBuf>> =
        Default::default();
    for f in files {
        kinds.entry(thesis_kind(f)).or_default().push(f);
    }
    let mut picked = Vec::new();
    for group in kinds.values() {
        picked.push(group[0].clone());
        if group.len() > 1 {
            picked.push(group[group.len() - 1].clone());
        }
    }
    picked
}

#[test]
fn thesis_kinds_are_the_generators() {
    let kinds: std::collections::BTreeSet<String> = toml_files("scenarios/thesis")
        .iter()
        .map(|f| thesis_kind(f))
        .collect();
    let expected = [
        "blade_corn",
        "blade_corn_box1300",
        "blade_corn_box1300_constant_depth",
        "blade_corn_calibrated_box1300_constant_depth",
        "blade_corn_constant_depth",
        "blade_corn_fast",
        "blade_wheat",
        "blade_wheat_constant_depth",
        "bucket_corn",
        "bucket_wheat",
    ];
    assert_eq!(kinds, expected.iter().map(|k| k.to_string()).collect());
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
    // The 120 thesis cases come from one generator in a few kinds (tool, material, heap or
    // constant depth); checking the first and last case of each kind (the smallest and largest
    // rake, depth or weight) proves the generator's output in CI in a twentieth of the time;
    // `make verify` (GRANULAR_VERIFY=full) checks every file.
    if std::env::var("GRANULAR_VERIFY").is_ok_and(|v| v == "full") {
        files.extend(thesis);
    } else {
        files.extend(first_and_last_of_each_kind(&thesis));
    }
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
    let mut files = toml_files("tests/bad");
    assert!(files.len() >= 20, "bad fixtures missing");
    // The hostile-input pass of issue 18 (tests/hostile/README.md).
    let hostile = toml_files("tests/hostile");
    assert!(hostile.len() >= 200, "hostile fixtures missing");
    files.extend(hostile);
    for f in files {
        // Lossy: one hostile fixture is not UTF-8 on purpose.
        let src = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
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
                let r = std::panic::catch_unwind(|| granular::scenario::parse("m.toml", &text));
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
                // The box (generate.py's blade_box_length): the far wall at least 3 h beyond
                // the tip's last position (0.3 m + 0.4 m of travel), where the passive zone
                // reaches ~1.6 h; at least 1.3 m, at most the rig's 2.2 m.
                let length: f64 = s
                    .split("hi = [")
                    .nth(1)
                    .and_then(|r| r.split(',').next())
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or_else(|| panic!("{}: no box", f.display()));
                let h_m = h as f64 / 1000.0;
                assert!(
                    length >= (0.7 + 3.0 * h_m).max(1.3) - 1e-9 && length <= 2.2,
                    "{}: box {length} m for h {h_m} m",
                    f.display()
                );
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

/// Validation stays linear in the number of entries (issue 18: name uniqueness scanned a list,
/// so 20,000 `[[measurements]]` took 6.6 s to check and 50,000 took 53 s; 100,000 would take
/// minutes): 100,000 entries parse and validate in seconds, and a repeated name among them is
/// still found at its entry.
#[test]
fn validating_a_hundred_thousand_measurements_stays_linear() {
    use std::fmt::Write;
    let mut text = std::fs::read_to_string(root().join("tests/good/tiny_push.toml")).unwrap();
    let entry = |text: &mut String, name: &str| {
        write!(
            text,
            "\n[[measurements]]\nname = \"{name}\"\nrect = [[0.02, 0.0], [0.11, 0.02]]\n\
             record = [\"porosity\"]\n"
        )
        .unwrap();
    };
    for k in 0..100_000 {
        entry(&mut text, &format!("m{k}"));
    }
    let t0 = std::time::Instant::now();
    let s = granular::scenario::parse("many.toml", &text).unwrap();
    let took = t0.elapsed();
    assert_eq!(s.measurements.len(), 100_001);
    // Quadratic, this is ~5e9 name comparisons (minutes); linear, ~1 s on a slow machine.
    assert!(took.as_secs_f64() < 30.0, "100,000 entries took {took:?}");
    entry(&mut text, "m77");
    let e = granular::scenario::parse("many.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("measurements[100001].name") && e.contains("\"m77\" is used twice"),
        "{e}"
    );
}

/// Standard output that fails (issue 18): a closed pipe (`granular check ... | head -1`) ends the
/// program quietly with 141 (a process killed by SIGPIPE), a full device is an error message on
/// stderr with exit 1 - never a panic (exit 101, "failed printing to stdout"). For `check`,
/// `inspect` and `soil`, the commands that print to stdout.
#[test]
fn a_closed_pipe_ends_quietly_and_a_full_stdout_is_an_error() {
    let dir = scratch("stdout_failures").join("run");
    let o = run(&[
        "run",
        "tests/good/tiny_push.toml",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let commands: [&[&str]; 3] = [
        &["check", "--no-timing", "tests/good/tiny_push.toml"],
        &[
            "soil", "coulomb", "--phi", "26.4", "--delta", "14.3", "--alpha", "90",
        ],
        &["inspect", dir.to_str().unwrap()],
    ];
    // The exit code and stderr of `granular ARGS` with stdout going to `stdout`.
    let run_into = |args: &[&str], stdout: std::process::Stdio| {
        let o = std::process::Command::new(granular())
            .current_dir(root())
            .args(args)
            .stdout(stdout)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        (o.status.code(), err)
    };
    for args in commands {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let (code, err) = run_into(args, writer.into());
        assert_eq!(code, Some(141), "{args:?} into a closed pipe: {err}");
        assert!(err.is_empty(), "{args:?}: quiet, not: {err}");
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let (code, err) = run_into(args, full.into());
        assert_eq!(code, Some(1), "{args:?} into /dev/full: {err}");
        assert!(
            err.contains("error: writing to standard output: No space left on device"),
            "{args:?}: {err}"
        );
    }
}

/// Soil options are checked before anything is computed (issue 18: `soil chart --alpha 0` was
/// accepted and computed for 30 s, and `--phi -5` was read by clap as a flag): out-of-range,
/// negative and NaN values are exit 2 with the value and the expected range, for the methods
/// and for the sweeps that replace alpha themselves.
#[test]
fn soil_options_out_of_range_are_refused_with_their_range() {
    let out = scratch("soil_bad_options");
    let chart_out = out.join("chart");
    let cases: [(&[&str], &str); 7] = [
        (
            &[
                "chart",
                "--alpha",
                "0",
                "--out",
                chart_out.to_str().unwrap(),
            ],
            "alpha = 0 deg is out of range: expected 0 < alpha <= 180",
        ),
        (
            &[
                "chart",
                "--alpha",
                "180.5",
                "--out",
                chart_out.to_str().unwrap(),
            ],
            "alpha = 180.5 deg is out of range",
        ),
        (
            &["optimum-rake", "--alpha", "-30"],
            "alpha = -30 deg is out of range",
        ),
        (
            &["coulomb", "--phi", "-5"],
            "phi = -5 deg is out of range: expected 0 < phi < 90",
        ),
        (
            &["coulomb", "--phi", "NaN"],
            "phi = NaN deg is out of range: expected a finite number",
        ),
        (
            &["rankine", "--depth", "-0.1"],
            "depth = -0.1 m is out of range: expected depth > 0",
        ),
        (
            &["coulomb", "--delta", "-2"],
            "delta = -2 deg is out of range",
        ),
    ];
    for (args, expected) in cases {
        let mut all = vec!["soil"];
        all.extend_from_slice(args);
        let o = run(&all);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains(expected), "{args:?}: {t}");
    }
    assert!(
        !chart_out.exists(),
        "nothing is written for refused options"
    );
}

/// `--threads` beyond the bound is refused by the argument parser (issue 18: `run --threads
/// 100000` hung spawning threads), exit 2, before anything is built or written.
#[test]
fn threads_beyond_the_bound_are_refused() {
    let out = scratch("threads_bound").join("run");
    for args in [
        vec![
            "run",
            "tests/good/tiny_push.toml",
            "--threads",
            "100000",
            "--out",
            out.to_str().unwrap(),
        ],
        vec!["bench", "--threads", "1000000000"],
    ] {
        let o = run(&args);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains("is not in 0..=1024"), "{args:?}: {t}");
    }
    assert!(!out.exists(), "nothing written");
}

/// `--set KEY=VALUE` overrides a key, checked like the file's own (issue 17: a sweep should not
/// have to write files): a stage's steps by the stage's name, the seed, an inline table's
/// member; a bad value or an entry that does not exist is exit 2 naming it; `run` records the
/// overridden text as the run's scenario.toml.
#[test]
fn set_overrides_keys_checked_like_the_files_own() {
    let o = run(&[
        "check",
        "--no-timing",
        "tests/good/tiny_push.toml",
        "--set",
        "stages[push].steps=10",
        "--set",
        "simulation.seed=3",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("push: run 10 steps"), "{t}");
    for (set, expect) in [
        ("simulation.seed=-3", "tiny_push.toml:"),
        ("simulation.sed=3", "unknown field `sed`"),
        (
            "simulation.backend=gpux",
            "simulation.backend: \"gpux\" is not known",
        ),
        (
            "stages[9].steps=1",
            "stages[9] is out of range: the scenario has 2 [[stages]] entries",
        ),
        (
            "materials[wood].kn=1",
            "no [[materials]] entry is named \"wood\"",
        ),
        ("seed", "--set seed is invalid: expected KEY=VALUE"),
    ] {
        let o = run(&["check", "tests/good/tiny_push.toml", "--set", set]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {t}");
        assert!(t.contains(expect) && !t.contains("panicked"), "{set}: {t}");
    }
    let out = scratch("set-override").join("run");
    let o = run_scenario(
        "tests/good/tiny_push.toml",
        &out,
        &["--set", "stages[push].steps=500"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let recorded = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(recorded.contains("steps = 500"), "{recorded}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let push = &summary["stages"][1];
    assert_eq!(
        push["end_step"].as_u64().unwrap() - push["start_step"].as_u64().unwrap(),
        500
    );
}

/// What a new user ran into with `granular soil` (issue 17): `chart --alpha 45` drew 60-90 deg
/// and ignored it (now: only 45), `optimum-rake` listed an `--alpha` it did not use and a
/// chart a `--depth` it sweeps (now refused, exit 2), and `--delta` defaulted to a smooth blade
/// while `--phi` defaulted to corn (now corn on steel, 14.3 deg, for both).
#[test]
fn soil_flags_say_what_they_do() {
    let out = scratch("soil_flags").join("chart");
    let o = run(&[
        "soil",
        "chart",
        "--alpha",
        "45",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("chart.csv")).unwrap();
    let angles: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(angles.into_iter().collect::<Vec<_>>(), ["45"], "{csv}");
    for (args, expected) in [
        (
            vec!["soil", "optimum-rake", "--alpha", "45"],
            "--alpha 45 is not used: optimum-rake finds the rake angle itself",
        ),
        (
            vec![
                "soil",
                "chart",
                "--depth",
                "0.1",
                "--out",
                out.to_str().unwrap(),
            ],
            "--depth 0.1 is not used: the chart sweeps h / H",
        ),
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(expected), "{args:?}: {}", text(&o));
    }
    let fx = |extra: &[&str]| -> f64 {
        let mut args = vec!["soil", "coulomb", "--json"];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        let v: serde_json::Value =
            serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
        v["Fx"].as_f64().unwrap()
    };
    assert_eq!(fx(&[]), fx(&["--delta", "14.3"]));
    assert!(
        fx(&[]) > fx(&["--delta", "0"]),
        "a rough blade pushes harder"
    );
    // The log-spiral's degenerate minimum (a plane, sweep 0.013 deg, radius 283 m at alpha 45
    // for corn on steel) is flagged; a vertical blade's spiral (24 deg) is not; the method's
    // optimum rake at the edge of its range (45 - phi/2) is flagged, Coulomb's is not.
    let json_of = |args: &[&str]| -> (serde_json::Value, String) {
        let o = run(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
        let v = serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
        (v, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (v, note) = json_of(&["soil", "logspiral", "--alpha", "45", "--json"]);
    assert_eq!(v["plane_limit"], true, "{v}");
    assert!(
        note.contains("degenerated to a plane at alpha = 45 deg"),
        "{note}"
    );
    let (v, note) = json_of(&["soil", "logspiral", "--alpha", "90", "--json"]);
    assert_eq!(v["plane_limit"], false, "{v}");
    assert!(note.is_empty(), "{note}");
    let (v, note) = json_of(&["soil", "optimum-rake", "--method", "logspiral", "--json"]);
    assert_eq!(v["at_range_edge"], true, "{v}");
    assert!(
        (v["alpha_deg"].as_f64().unwrap() - (45.0 - 26.4 / 2.0)).abs() < 1e-3,
        "{v}"
    );
    assert!(
        note.contains("edge of the logspiral method's range"),
        "{note}"
    );
    let (v, _) = json_of(&["soil", "optimum-rake", "--json"]);
    assert_eq!(v["at_range_edge"], false, "{v}");
}
