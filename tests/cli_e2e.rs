//! End to end through the real binary: `granular run` on a small scenario, then `run.h5` is read
//! back with Python's h5py and the `.vtp` frames with VTK's own XML reader, and checked against
//! `series.csv` and `summary.json` (tests/python/check_run.py); `granular inspect` reports it.

use crate::cli_common::*;
use std::process::Command;

#[test]
fn run_writes_outputs_that_h5py_and_vtk_read_back_consistently() {
    let dir = scratch("e2e");
    let out = dir.join("run");
    let o = run(&[
        "run",
        "tests/good/tiny_push.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    for f in [
        "summary.json",
        "series.csv",
        "run.h5",
        "checkpoint.bin",
        "scenario.toml",
        "frames/particles.pvd",
        "frames/particles_00000.vtp",
        "frames/walls_00000.vtp",
        "plots/force_blade.png",
        "plots/energy.png",
    ] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    // No temporary files left behind.
    for e in walk(&out) {
        let name = e.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            !name.contains(".tmp"),
            "temporary file left: {}",
            e.display()
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "particles",
        "steps",
        "simulated_time_s",
        "wall_clock_s",
        "particle_steps_per_s",
        "backend",
        "threads",
    ] {
        assert!(!summary[k].is_null(), "summary lacks {k}");
    }
    for k in [
        "boundary",
        "body",
        "strain",
        "kinetic",
        "friction",
        "friction_particle_wall",
        "damping",
        "residual",
    ] {
        assert!(summary["energy"][k].is_f64(), "summary.energy lacks {k}");
    }
    assert_eq!(summary["particles"], 150);
    assert_eq!(summary["threads"], 2);
    // The blade moved 0.2 m/s for 3000 steps of 2e-5 s and pushes the material forward.
    let blade = &summary["tools"][1];
    assert_eq!(blade["name"], "blade");
    let dx = blade["displacement"][0].as_f64().unwrap();
    assert!((dx - 0.012).abs() < 1e-9, "blade displacement {dx}");
    assert!(
        blade["force"][0].as_f64().unwrap() > 0.0,
        "blade force {blade}"
    );

    let py = Command::new(python())
        .arg(root().join("tests/python/check_run.py"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(py.status.success(), "check_run.py: {}", text(&py));
    assert!(text(&py).starts_with("ok:"), "{}", text(&py));

    let o = run(&["inspect", out.to_str().unwrap()]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    for want in [
        "stages:",
        "fill (settle)",
        "push (run)",
        "series:",
        "frames:",
        "residual",
        "wall body blade",
    ] {
        assert!(t.contains(want), "inspect lacks '{want}': {t}");
    }
    let o = run(&["inspect", out.join("run.h5").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = run(&["inspect", dir.join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn shipped_incline_verification_rolls_at_two_thirds_g_sin_theta() {
    let out = scratch("incline").join("run");
    let o = run(&[
        "run",
        "scenarios/verification/incline_roll.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let py = Command::new(python())
        .arg(root().join("tests/python/check_incline.py"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(py.status.success(), "check_incline.py: {}", text(&py));
}

#[test]
fn every_input_kind_runs_a_dynamic_lid_lands_and_a_stage_profile_starts_at_the_stage() {
    let out = scratch("all-features").join("run");
    let o = run(&[
        "run",
        "tests/good/all_features.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["particles"], 84);
    assert_eq!(s["pebbles"], 60 + 2 * 24);
    let tool = |name: &str| {
        s["tools"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == name)
            .unwrap()
            .clone()
    };
    // The lid (free in y, under its weight and a load) came down onto the bed and rests on it.
    let lid_dy = tool("lid")["displacement"][1].as_f64().unwrap();
    assert!((-0.06..-0.02).contains(&lid_dy), "lid dy {lid_dy}");
    assert!(tool("lid")["force"][1].as_f64().unwrap() < 0.0);
    // Ramp 0 -> 0.1 m/s over the stage's first 10 ms, then 0.1 m/s: 1.5 mm in 20 ms (to a step).
    let dx = tool("blade")["displacement"][0].as_f64().unwrap();
    let dt = s["time_step_s"].as_f64().unwrap();
    assert!((dx - 0.0015).abs() < 0.1 * dt + 1e-9, "blade dx {dx}");
    let py = Command::new(python())
        .arg(root().join("tests/python/check_run.py"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(py.status.success(), "check_run.py: {}", text(&py));
}

/// scenarios/settle_box.toml is the benchmark bed of `granular bench`: running it gives bitwise
/// the state of `granular_core::presets::settle_bed(1000, 1)` after the same 20,000 steps.
#[test]
fn settle_box_scenario_is_the_benchmark_preset_bitwise() {
    use granular_core::prelude::*;
    let out = scratch("settle-box").join("run");
    let o = run(&[
        "run",
        "scenarios/settle_box.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mut state = granular_core::presets::settle_bed(1000, 1).unwrap();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&state).unwrap();
    cpu.step(granular_core::presets::SETTLE_STEPS).unwrap();
    cpu.download(&mut state).unwrap();
    assert_eq!(s["steps"], granular_core::presets::SETTLE_STEPS);
    assert_eq!(
        s["state_hash"].as_str().unwrap(),
        format!("{:016x}", state.state_hash()),
        "the scenario's bed differs from the preset's"
    );
}

#[test]
fn output_dir_of_the_scenario_is_used_unless_out_is_given() {
    let dir = scratch("output-dir");
    let src = std::fs::read_to_string(root().join("tests/good/tiny_push.toml")).unwrap();
    let src = src.replace("[output]\n", "[output]\ndir = \"here/run1\"\n");
    std::fs::write(dir.join("s.toml"), src).unwrap();
    let o = Command::new(granular())
        .current_dir(&dir)
        .args(["run", "s.toml", "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(dir.join("here/run1/summary.json").exists());
    let o = Command::new(granular())
        .current_dir(&dir)
        .args(["run", "s.toml", "--quiet", "--out", "elsewhere"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(dir.join("elsewhere/summary.json").exists());
}

fn series(dir: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let csv = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

/// A `[[blades]]` blade (built by the rig crate) cut through a tiny bed, then `granular compare`:
/// its parts are in series.csv and sum to the body; the DEM mean it prints is the mean of
/// series.csv's blade.fx over the second half of the travel, and every prediction it prints is
/// `granular soil METHOD`'s (soil-mech's functions) for the same phi, delta, alpha, h, B, density.
#[test]
fn blade_run_compares_with_the_soil_mechanics_predictions() {
    let out = scratch("compare").join("run");
    let o = run(&[
        "run",
        "tests/good/tiny_blade.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let (header, rows) = series(&out);
    let col = |n: &str| {
        let k = header
            .iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("no column {n}"));
        rows.iter().map(|r| r[k]).collect::<Vec<f64>>()
    };
    // The rig's four parts, like any wall body's parts; they add up to the body's force.
    let (fx, dx) = (col("blade.fx"), col("blade.dx"));
    let parts: Vec<Vec<f64>> = ["front", "top", "back", "bottom"]
        .iter()
        .map(|p| col(&format!("blade.{p}.fx")))
        .collect();
    for k in 0..rows.len() {
        let sum: f64 = parts.iter().map(|p| p[k]).sum();
        assert!(
            (sum - fx[k]).abs() <= 1e-9 * fx[k].abs().max(1.0),
            "row {k}"
        );
    }
    assert!(
        col("blade.dy").iter().all(|&v| v == 0.0),
        "the arm is locked"
    );
    // 2500 steps of 2e-5 s at 0.2 m/s.
    let max_dx = dx.iter().copied().fold(f64::MIN, f64::max);
    assert!((max_dx - 0.01).abs() < 1e-9, "{max_dx}");

    let o = run(&["compare", out.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The DEM mean from series.csv: rows with dx in [max/2, max], in row order.
    let sel: Vec<usize> = (0..dx.len())
        .filter(|&k| dx[k] >= 0.5 * max_dx && dx[k] <= max_dx)
        .collect();
    let mean = sel.iter().map(|&k| fx[k]).sum::<f64>() / sel.len() as f64;
    assert_eq!(v["dem"]["rows"], sel.len());
    assert_eq!(v["dem"]["mean_fx"].as_f64().unwrap(), mean);
    // The peak: the largest Fx of the rows the blade has moved forward in.
    let peak = (0..dx.len())
        .filter(|&k| dx[k] > 0.0)
        .map(|k| fx[k])
        .fold(f64::MIN, f64::max);
    assert_eq!(v["dem"]["peak_fx"].as_f64().unwrap(), peak);
    assert_eq!(v["params"]["width"].as_f64().unwrap(), 0.2);
    let preds = v["predictions"].as_array().unwrap();
    let names: Vec<&str> = preds
        .iter()
        .map(|p| p["method"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["coulomb", "characteristics", "logspiral", "rankine"]
    );
    for p in &preds[..3] {
        let m = p["method"].as_str().unwrap();
        assert_eq!(p["valid"], true, "{m}");
        let s = soil_of_tiny_blade(m, &[]);
        for k in ["Fx", "Fy", "F", "Kp", "application_height"] {
            assert_eq!(p[k].as_f64().unwrap(), s[k].as_f64().unwrap(), "{m} {k}");
        }
        assert_eq!(
            p["dem_over_Fx"].as_f64().unwrap(),
            mean / s["Fx"].as_f64().unwrap()
        );
    }
    // Rankine needs a smooth wall: delta = 14.3 deg is outside its range, and it says so.
    assert_eq!(preds[3]["valid"], false);
    assert!(preds[3]["reason"].as_str().unwrap().contains("delta = 0"));
    assert!(out.join("compare_blade.csv").metadata().unwrap().len() > 0);
    assert!(
        out.join("plots/compare_blade.png")
            .metadata()
            .unwrap()
            .len()
            > 0
    );
    let csv = std::fs::read_to_string(out.join("compare_blade.csv")).unwrap();
    assert!(csv.starts_with("method,valid,Fx,"), "{csv}");
    assert_eq!(csv.lines().count(), 7, "{csv}");
    assert!(csv.contains("\ndem_peak,true,"), "{csv}");

    // The table, and the FILE.toml --run-dir form, print the same numbers.
    let o = run(&[
        "compare",
        "tests/good/tiny_blade.toml",
        "--run-dir",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains(&format!("mean Fx = {mean:.4} N")), "{t}");
    let coulomb = preds[0]["Fx"].as_f64().unwrap();
    assert!(t.contains(&format!("{coulomb:.4}")), "{t}");
    assert!(t.contains("rankine          not valid here"), "{t}");
    // A scenario file without --run-dir is refused (exit 2).
    let o = run(&["compare", "tests/good/tiny_blade.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // `granular compare --json` of the run with more flags (exit 0), its JSON.
    let compare_json = |flags: &[&str]| -> serde_json::Value {
        let mut args = vec!["compare", out.to_str().unwrap(), "--json"];
        args.extend_from_slice(flags);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    // --depth evaluates the theories at another h: Coulomb's draft scales with h^2 (c = q = 0).
    let deeper = compare_json(&["--depth", "0.04"]);
    let ratio = deeper["predictions"][0]["Fx"].as_f64().unwrap() / coulomb;
    assert!((ratio - 4.0).abs() < 1e-9, "{ratio}");
    // --cohesion: the theories with c, as `granular soil` computes them.
    let cohesive = compare_json(&["--cohesion", "500"]);
    assert_eq!(cohesive["params"]["cohesion"].as_f64(), Some(500.0));
    let soil = soil_of_tiny_blade("coulomb", &["--cohesion", "500"]);
    let with_c = cohesive["predictions"][0]["Fx"].as_f64().unwrap();
    assert_eq!(with_c, soil["Fx"].as_f64().unwrap());
    assert!(
        with_c > 2.0 * coulomb,
        "{with_c} against {coulomb} without c"
    );
    for bad in ["-5", "nan"] {
        let o = run(&[
            "compare",
            out.to_str().unwrap(),
            &format!("--cohesion={bad}"),
        ]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(
            t.contains("--cohesion") && t.contains("expected cohesion >= 0"),
            "{t}"
        );
    }
    for bad in ["0", "-0.1", "nan"] {
        let o = run(&["compare", out.to_str().unwrap(), &format!("--depth={bad}")]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(
            t.contains("--depth") && t.contains("expected an immersed depth > 0"),
            "{t}"
        );
    }
}

/// `granular soil METHOD --json` for tests/good/tiny_blade.toml's blade and `[compare]` (phi
/// 26.4, delta 14.3, alpha 90, h 0.02 m, B 0.2 m, 778 kg/m^3), with `extra` flags.
fn soil_of_tiny_blade(method: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "soil",
        method,
        "--phi",
        "26.4",
        "--delta",
        "14.3",
        "--alpha",
        "90",
        "--depth",
        "0.02",
        "--width",
        "0.2",
        "--density",
        "778",
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A `[[buckets]]` bucket on its free vertical arm in a tilted rig: its eight parts are in
/// series.csv, the arm's x follows the trolley and its y is free (it settles onto the bed).
#[test]
fn bucket_on_its_free_arm_runs_with_its_parts_in_the_series() {
    let out = scratch("bucket").join("run");
    let o = run(&[
        "run",
        "tests/good/tiny_bucket.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let (header, rows) = series(&out);
    for p in [
        "bottom",
        "tooth",
        "top",
        "inner curve",
        "front",
        "rim",
        "back",
        "outer curve",
    ] {
        for q in ["fx", "fy", "m"] {
            let n = format!("bucket.{p}.{q}");
            assert!(header.contains(&n), "no column {n}");
        }
    }
    let k = |n: &str| header.iter().position(|h| h == n).unwrap();
    let last = rows.last().unwrap();
    // 2000 steps of 4e-5 s at 0.1 m/s after the fill; the weight lowered the bucket onto the bed.
    assert!(
        (last[k("bucket.dx")] - 0.008).abs() < 1e-9,
        "{}",
        last[k("bucket.dx")]
    );
    assert!(last[k("bucket.dy")] < -1e-3, "{}", last[k("bucket.dy")]);
    assert!(out.join("plots/force_bucket.png").exists());
}

/// `bench --preset blade-corn-10k` (a short one): the corn bed of 10,000 two-disk clumps, the
/// blade put in (the clumps it displaced removed), the cut timed with the ledger on; the blade
/// travels exactly v n dt, particle-steps count disks. A blade preset on the GPU is refused.
#[test]
fn blade_bench_times_the_cut_of_a_corn_bed() {
    let dir = scratch("blade_bench");
    let scenario = dir.join("blade-corn-10k.toml");
    let o = run(&[
        "bench",
        "--write-scenario",
        scenario.to_str().unwrap(),
        "--preset",
        "blade-corn-10k",
        "--settle",
        "500",
        "--steps",
        "20",
        "--threads",
        "2",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let b: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (clumps, removed) = (
        b["clumps"].as_u64().unwrap(),
        b["removed_for_the_blade"].as_u64().unwrap(),
    );
    assert!(removed > 0 && clumps + removed == 10_000, "{b}");
    assert_eq!(b["particles"].as_u64().unwrap(), 2 * clumps);
    assert_eq!(b["energy_tracking"], true);
    assert_eq!(
        b["settle_steps"].as_u64().unwrap(),
        1000,
        "500 fill + 500 round the blade"
    );
    let dt = b["time_step_s"].as_f64().unwrap();
    let travel = b["blade_travel_m"].as_f64().unwrap();
    assert!((travel - 0.01 * 20.0 * dt).abs() < 1e-15, "{b}");
    // The benchmark times what `granular run` of its scenario does: the same end state.
    let o = run_scenario(
        scenario.to_str().unwrap(),
        &dir.join("run"),
        &["--threads", "2"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["state_hash"], b["state_hash"], "{b}");
    assert_eq!(summary["steps"].as_u64().unwrap(), 1020);
    let o = run(&["bench", "--preset", "blade-corn-10k", "--backend", "gpu"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected cpu (the blade presets run on the CPU backend)"));
    let o = run(&[
        "bench",
        "--preset",
        "settle-10k",
        "--write-scenario",
        "x.toml",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected a blade preset"), "{}", text(&o));
    let o = run(&["bench", "--preset", "blade-corn-1k"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("blade-corn-10k"), "{}", text(&o));
}
