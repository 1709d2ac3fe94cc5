//! The rig analyses through the real binary (`[analysis]`, `granular analyse`, `[side_friction]`,
//! `granular compare` for a bucket), on small runs of a few seconds each.
//!
//! * `tests/good/analysis_blade.toml`: a vertical blade cut 35 mm through a 40 mm deep bed
//!   (reset at 15 mm, 5 mm window): every analysis file is written, and the physics in them holds
//!   (PDR far ahead ~0 and ~1 at the blade, the moving zone's boundary rises ahead of the tip and
//!   reaches the surface within 0.5-3 h, the transducer's reconstructed Fn equals the simulated
//!   force within its noise, the energy shares sum to 1 and the ledger closes, the application
//!   point lies at 25-60 % of h, psi in (0, 1)); `granular analyse` writes the same summary again.
//! * side-panel friction from the cut stage on: the settle is bitwise the same, the panels take
//!   work out of the material (applied work < 0) of the size of the Janssen estimate.
//! * a bucket run: BVR, fill, application point, transducer; `granular compare` beside App. G.
//! * the constant-depth mode (`[constant_depth]`): the heap is removed, the draft levels off
//!   while the heaped one keeps rising, and the ledger closes with `energy.removed`.

use crate::cli_common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut l = t.lines();
    let h = l.next().unwrap().split(',').map(String::from).collect();
    (
        h,
        l.map(|r| r.split(',').map(String::from).collect())
            .collect(),
    )
}

fn column(path: &Path, name: &str) -> Vec<f64> {
    let (h, rows) = read_csv(path);
    let k = h
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no {name}"));
    rows.iter().filter_map(|r| r[k].parse().ok()).collect()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn run_scenario(file: &str, out: &Path) {
    let o = run(&[
        "run",
        file,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn blade_run_writes_every_analysis_with_the_right_physics() {
    let out = scratch("analysis_blade").join("run");
    run_scenario("tests/good/analysis_blade.toml", &out);
    let a = out.join("analysis");
    let summary = json(&a.join("summary.json"));
    assert_eq!(summary["version"], 1);
    assert_eq!(summary["skipped"].as_array().unwrap().len(), 0, "{summary}");
    for f in [
        "forces.csv",
        "draft_parts.png",
        "vertical_parts.png",
        "moment_parts.png",
        "energy.csv",
        "energy_shares.png",
        "application_point.csv",
        "application_point.png",
        "transducer.csv",
        "transducer.png",
        "surface.csv",
        "surface.png",
        "pdr.csv",
        "pdr_total.png",
        "pdr_y.png",
        "rupture_marked.csv",
        "rupture_front.csv",
        "rupture_zone_front.csv",
        "rupture.png",
        "velocity_field.csv",
        "velocity_field.png",
        "force_chains.csv",
        "force_chains.png",
    ] {
        let len = a.join(f).metadata().map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "analysis/{f} missing or empty");
        assert!(
            summary["files"]
                .as_array()
                .unwrap()
                .iter()
                .any(|x| x == &format!("analysis/{f}")),
            "{f} not listed"
        );
    }
    // The run's summary.json carries the same analysis object.
    assert_eq!(json(&out.join("summary.json"))["analysis"], summary);

    // Energies: the shares of the input work sum to 1 on every row and the ledger closes to 1e-3;
    // the area under Fx(dx) is the boundary work (locked arm: no y work), within 2 %.
    let e = &summary["energy"];
    let sum = column(&a.join("energy.csv"), "sum_of_shares");
    assert!(sum.len() > 300 && sum.iter().all(|s| (s - 1.0).abs() < 1e-9));
    let sh = &e["shares"];
    assert!((sh["sum"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(sh["residual"].as_f64().unwrap().abs() < 1e-3, "{sh}");
    assert!(sh["kinetic"].as_f64().unwrap() < 0.01, "{sh}");
    assert!(
        (e["tool_work_over_boundary_work"].as_f64().unwrap() - 1.0).abs() < 0.02,
        "{e}"
    );
    assert_eq!(e["vertical_work"].as_f64().unwrap(), 0.0);
    // The parts add up to the body in forces.csv.
    let f = a.join("forces.csv");
    let total = column(&f, "total.fx");
    let parts: Vec<Vec<f64>> = ["front", "top", "back", "bottom"]
        .iter()
        .map(|p| column(&f, &format!("{p}.fx")))
        .collect();
    for k in 0..total.len() {
        let s: f64 = parts.iter().map(|p| p[k]).sum();
        assert!((s - total[k]).abs() <= 1e-9 * total[k].abs().max(1.0));
    }
    // The resultant acts at 25-60 % of h (thesis: 30-50 %).
    let b = summary["application_point"]["mean_height_over_depth_second_half"]
        .as_f64()
        .unwrap();
    assert!((0.25..=0.6).contains(&b), "a / h = {b}");
    // psi: the bed is compressible but heaves (0 < psi < 1).
    let psi = summary["compressibility"]["psi"].as_f64().unwrap();
    assert!(psi > 0.0 && psi < 1.0, "psi = {psi}");

    // Transducer: bearing friction 2 N cancelled by zeroing, gauge noise 2e-9: the second
    // method's Fn (= Fx at alpha 90) equals the simulated Fn within 6 standard deviations of the
    // propagated noise on every row.
    let t = &summary["transducer"];
    let sigma = t["noise_std"]["draft"].as_f64().unwrap();
    assert!(sigma > 0.0);
    let tf = a.join("transducer.csv");
    let (rec, sim) = (column(&tf, "Fn"), column(&tf, "Fn_simulated"));
    assert_eq!(rec.len(), sim.len());
    let worst = rec
        .iter()
        .zip(&sim)
        .map(|(r, s)| (r - s).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 6.0 * sigma, "{worst} vs sigma {sigma}");
    assert!(worst > 0.0, "the noise is applied");
    let draft_max = sim.iter().copied().fold(0.0, f64::max);
    assert!(draft_max > 1.0, "{draft_max}");

    // PDR: grains far ahead of the blade (more than 3 h beyond the tip) hardly move, the grains
    // at the face move with it.
    let p = a.join("pdr.csv");
    let (x, y, r) = (column(&p, "x"), column(&p, "y"), column(&p, "pdr_total"));
    let median = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v[v.len() / 2]
    };
    let tip = 0.05 + 0.015; // tip x at the reset; depth 0.04, tip y 0.03
    let far: Vec<f64> = (0..x.len())
        .filter(|&k| x[k] > tip + 3.0 * 0.04 && y[k] > 0.03)
        .map(|k| r[k])
        .collect();
    let near: Vec<f64> = (0..x.len())
        .filter(|&k| x[k] > tip && x[k] < tip + 0.01 && y[k] > 0.035)
        .map(|k| r[k])
        .collect();
    assert!(far.len() > 50 && near.len() > 5);
    let (mf, mn) = (median(far), median(near));
    assert!(mf < 0.06, "median PDR far ahead {mf}");
    assert!(mn > 0.6, "median PDR at the face {mn}");
    // The moving zone (PDR >= 0.25) rises ahead of the tip and reaches the surface 0.5-3 h
    // ahead (Rankine: h / tan(45 - phi/2) = 1.6 h for phi = 26 deg).
    let z = &summary["particles"]["rupture"]["moving_zone"];
    let ang = z["angle_deg"].as_f64().unwrap();
    let reach = z["distance_ahead_at_surface_m"].as_f64().unwrap();
    assert!(ang > 20.0 && ang < 75.0, "{z}");
    assert!(reach > 0.5 * 0.04 && reach < 3.0 * 0.04, "{z}");
    assert!(
        summary["particles"]["rupture"]["marked_pairs"]
            .as_u64()
            .unwrap()
            > 20
    );
    // The theories' rupture lines for this blade (alpha 90, delta 14.3, phi 26.4, h 40 mm): the
    // soil-mechanics crate's angles, each surfacing h / tan(angle) ahead of the tip; with wall
    // friction both lie below Rankine's 45 - phi/2 = 31.8 deg.
    let t = &summary["particles"]["rupture"]["theories"];
    let p = granular::soil_mech::SoilParams {
        width: 0.2,
        density: 778.0,
        ..granular::soil_mech::SoilParams::granular(26.4, 14.3, 90.0, 0.04)
    };
    let coulomb = granular::soil_mech::coulomb(&p)
        .unwrap()
        .force
        .rupture_angle_deg
        .unwrap();
    let chars = granular::soil_mech::characteristics(&p)
        .unwrap()
        .force
        .rupture_angle_deg
        .unwrap();
    for (name, expected) in [("Coulomb", coulomb), ("characteristics", chars)] {
        let angle = t[name]["angle_deg"].as_f64().unwrap();
        let ahead = t[name]["surfaces_ahead_of_tip_m"].as_f64().unwrap();
        assert!(
            (angle - expected).abs() < 1e-9 && angle < 31.8,
            "{name}: {t}"
        );
        assert!(
            (ahead - 0.04 / angle.to_radians().tan()).abs() < 1e-12,
            "{name}: {t}"
        );
    }
    // The velocity field: no tracer faster than a few times the blade.
    let v = &summary["particles"]["velocity_field"];
    assert!((v["tool_speed_m_s"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert!(v["largest_speed_m_s"].as_f64().unwrap() < 0.5);
    let vf = a.join("velocity_field.csv");
    assert_eq!(column(&vf, "vx").len(), 24 * 10);
    // Force chains: every drawn contact carries at least the mean normal force.
    let rel = column(&a.join("force_chains.csv"), "relative");
    assert!(!rel.is_empty() && rel.iter().all(|&r| r >= 1.0));

    // `granular analyse` from the checkpoint writes the same summary.
    let o = run(&["analyse", out.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let again: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(again, summary);
    let o = run(&["analyse", "tests/good"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

fn with_table(src: &str, table: &str, cut_steps: u64) -> String {
    let text = std::fs::read_to_string(root().join(src)).unwrap();
    text.replace("steps = 17500", &format!("steps = {cut_steps}"))
        .replace("[output]", &format!("{table}\n[output]"))
}

#[test]
fn side_panel_friction_takes_work_out_of_the_cut_of_the_janssen_size() {
    let dir = scratch("side_friction");
    let plain = dir.join("plain.toml");
    let panels = dir.join("panels.toml");
    std::fs::write(
        &plain,
        with_table("tests/good/analysis_blade.toml", "", 2000),
    )
    .unwrap();
    std::fs::write(
        &panels,
        with_table(
            "tests/good/analysis_blade.toml",
            "[side_friction]\nglass_friction_deg = 20.0\nlateral_ratio = 1.0\nsolid_fraction = 0.82\nvertical_stress = \"janssen\"\ncolumn_width = 0.02\nupdate_every = 10\nfrom_stage = \"cut\"\n",
            2000,
        ),
    )
    .unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    run_scenario(plain.to_str().unwrap(), &a);
    run_scenario(panels.to_str().unwrap(), &b);
    // The settle is the same bit for bit (the panels act from the cut on).
    let sa = std::fs::read_to_string(a.join("series.csv")).unwrap();
    let sb = std::fs::read_to_string(b.join("series.csv")).unwrap();
    let fill_rows = |s: &str| -> Vec<String> {
        s.lines()
            .skip(1)
            .filter(|l| l.split(',').nth(2) == Some("0e0"))
            .map(String::from)
            .collect()
    };
    assert!(fill_rows(&sa).len() > 100);
    assert_eq!(fill_rows(&sa), fill_rows(&sb));
    let ea = &json(&a.join("analysis/summary.json"))["energy"];
    let eb = &json(&b.join("analysis/summary.json"))["energy"];
    assert_eq!(ea["applied_work"].as_f64().unwrap(), 0.0);
    let w = eb["applied_work"].as_f64().unwrap();
    // Sign: the panels resist the motion, they only take energy out.
    assert!(w < 0.0, "{w}");
    // The ledger closes with the applied work in it.
    assert!(
        eb["shares"]["residual"].as_f64().unwrap().abs() < 1e-3,
        "{eb}"
    );
    // Size: the Janssen-type estimate for the passive wedge of depth h = 40 mm, surface length
    // L = h / tan(45 - phi/2) (phi = 26.4 deg): the panel friction on it is
    // 2 mu K gamma (integral of z over the wedge) = 2 mu K gamma L h^2 / 6, its work over the
    // 4 mm travel at a mean PDR of about 0.7. The whole bed's grains creep too: within a factor
    // 0.3 to 6 of the estimate.
    let (h, mu, k, gamma) = (0.04f64, 20f64.to_radians().tan(), 1.0, 778.0 * 9.81);
    let l = h / (45f64 - 13.2).to_radians().tan();
    let estimate = 2.0 * mu * k * gamma * l * h * h / 6.0 * 0.004 * 0.7;
    let ratio = -w / estimate;
    eprintln!("applied work {w:.3e} J, Janssen estimate {estimate:.3e} J, ratio {ratio:.2}; draft energy {} vs {}", ea["draft_energy"], eb["draft_energy"]);
    assert!(ratio > 0.3 && ratio < 6.0, "ratio {ratio}");
    // It is small against the draft energy in a bed this shallow (L_Janssen = T / (2 mu K) =
    // 0.27 m >> h): below 5 %.
    assert!(-w < 0.05 * eb["boundary_work"].as_f64().unwrap());
}

/// Runs `tests/good/tiny_bucket.toml` with `tables` put before its `[output]` (and a frame
/// every 500 steps) in a scratch directory `name`; the run directory.
fn run_tiny_bucket(name: &str, tables: &str) -> PathBuf {
    let dir = scratch(name);
    let file = dir.join("bucket.toml");
    let src = std::fs::read_to_string(root().join("tests/good/tiny_bucket.toml")).unwrap();
    let output = format!("{tables}[output]\nframe_every = 500");
    std::fs::write(&file, src.replace("[output]", &output)).unwrap();
    let out = dir.join("run");
    run_scenario(file.to_str().unwrap(), &out);
    out
}

#[test]
fn bucket_run_analyses_and_compares_with_app_g() {
    let out = run_tiny_bucket(
        "analysis_bucket",
        "[compare]\nphi_deg = 23.6\ndelta_deg = 14.3\nbulk_density = 778.0\n\n",
    );
    let s = json(&out.join("analysis/summary.json"));
    assert_eq!(s["kind"], "bucket");
    // 8 mm of drag: too short for the particle fields (reset at 150 mm), and it says so.
    let skipped = s["skipped"].as_array().unwrap();
    assert!(
        skipped
            .iter()
            .any(|x| x.as_str().unwrap().contains("shear zones")),
        "{s}"
    );
    // BVR fitted over the clipped window; the bucket sinks as it is dragged (BVR > 0 here).
    assert_eq!(s["bvr"]["clipped_to_travel"], true);
    assert!(s["bvr"]["bvr"].as_f64().unwrap().is_finite());
    let fill = &s["fill"];
    assert!(fill["total_percent"].as_f64().unwrap() >= fill["reduced_percent"].as_f64().unwrap());
    assert!(
        (fill["inner_area_m2"].as_f64().unwrap()
            - (0.22 * 0.22 - 0.06f64.powi(2) * (1.0 - std::f64::consts::FRAC_PI_4)))
            .abs()
            < 1e-12
    );
    // The fill over the drag, at the frames: the last frame is the final state, so its fill
    // (the bucket's pose from the series) is the state's to rounding; the drag is far shorter
    // than two bucket lengths, and the summary says so.
    let over = &s["fill_over_travel"];
    assert!(over["frames"].as_u64().unwrap() >= 3, "{over}");
    let fill_csv = out.join("analysis/fill.csv");
    let (total, reduced) = (
        column(&fill_csv, "total_percent"),
        column(&fill_csv, "reduced_percent"),
    );
    for (got, want) in [
        (
            *total.last().unwrap(),
            fill["total_percent"].as_f64().unwrap(),
        ),
        (
            *reduced.last().unwrap(),
            fill["reduced_percent"].as_f64().unwrap(),
        ),
    ] {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "{got} vs {want}"
        );
    }
    let travel = column(&fill_csv, "travel");
    assert!(
        travel.windows(2).all(|w| w[1] >= w[0]) && travel[0] < 1e-12,
        "{travel:?}"
    );
    assert!(over.get("two_lengths").is_none(), "{over}");
    // Full where the total fill first reaches 100 %, if it does.
    match over.get("full_at_travel") {
        Some(x) => {
            let x = x.as_f64().unwrap();
            let k = total.iter().position(|&t| t >= 100.0).unwrap();
            assert!(k > 0 && travel[k - 1] <= x && x <= travel[k], "{over}");
        }
        None => assert!(total.iter().all(|&t| t < 100.0), "{total:?}"),
    }
    assert!(
        skipped
            .iter()
            .any(|x| x.as_str().unwrap().contains("fill at two bucket lengths")),
        "{s}"
    );
    // The drag's energy: the shares close, the tool work is the boundary work.
    let e = &s["energy"];
    assert!((e["shares"]["sum"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(
        (e["tool_work_over_boundary_work"].as_f64().unwrap() - 1.0).abs() < 0.02,
        "{e}"
    );
    for f in [
        "application_point.csv",
        "transducer.csv",
        "forces.csv",
        "energy.csv",
        "force_chains.png",
    ] {
        assert!(out.join("analysis").join(f).exists(), "{f}");
    }

    // compare: the DEM side from series.csv over the drag, App. G for the same inputs.
    let o = run(&["compare", out.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["bucket"], "bucket");
    let d = &v["dem"];
    assert!((d["x_fill"].as_f64().unwrap() - 0.008).abs() < 1e-9);
    assert_eq!(d["boundary_work"], e["boundary_work"]);
    assert_eq!(d["engaging_energy"], e["engaging_energy"]);
    let shares = &d["shares"];
    let sum: f64 = ["potential", "friction_bucket_material", "material"]
        .iter()
        .map(|k| shares[k].as_f64().unwrap())
        .sum();
    assert!((sum - 1.0).abs() < 1e-12);
    let p = &v["params"];
    assert!((p["beta_deg"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    assert_eq!(p["wb"].as_f64().unwrap(), 49.1);
    assert_eq!(p["total_energy"], d["boundary_work"]);
    // 8 mm of drag do far less work than App. G's friction terms: not valid, and it says why.
    assert_eq!(v["app_g"]["valid"], false);
    assert!(v["app_g"]["reason"]
        .as_str()
        .unwrap()
        .contains("exceed the total energy"));
    assert!(out.join("compare_bucket.csv").exists());
    // The table.
    let o = run(&["compare", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("friction_bucket_material"));
}

/// Regression: the blade's rupture-line estimator ran on buckets too (a line from the tooth tip
/// to the surface: 3 deg at beta 20, meaningless). A bucket's particle fields give the shear
/// zones and the Dead Load Rupture Line instead, and say the blade's line is skipped.
#[test]
fn bucket_fields_give_the_dead_load_line_not_a_blades_rupture_line() {
    // The particle fields over the 8 mm drag: reset at 2 mm, 5 mm window.
    let out = run_tiny_bucket(
        "analysis_bucket_fields",
        "[analysis]\nreset_displacement = 0.002\nwindow = 0.005\n\n",
    );
    let s = json(&out.join("analysis/summary.json"));
    let skipped = s["skipped"].to_string();
    assert!(
        skipped.contains("rupture line ahead of the tool"),
        "{skipped}"
    );
    assert!(!skipped.contains("shear zones"), "{skipped}");
    let p = &s["particles"];
    assert!(p.get("rupture").is_none(), "{p}");
    assert!(!out.join("analysis/rupture.png").exists());
    let zones = &p["shear_zones"];
    let bodies: u64 = zones
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert!(bodies > 0, "{zones}");
    let dead = &p["dead_load_line"];
    assert_eq!(dead["bodies"], zones["dead load"], "{p}");
    let (_, rows) = read_csv(&out.join("analysis/dead_load_front.csv"));
    assert_eq!(
        rows.len() as u64,
        dead["front_points"].as_u64().unwrap(),
        "{dead}"
    );
    match dead["angle_to_bottom_deg"].as_f64() {
        Some(a) => assert!(a > 0.0 && a < 180.0 && rows.len() >= 3, "{dead}"),
        None => assert!(
            rows.len() < 3 || dead["bodies"].as_u64().unwrap() < 30,
            "{dead}"
        ),
    }
    assert!(out.join("analysis/shear_zones.png").exists());
}

/// The mean of `blade.fx` over blade displacements in (lo, hi] [m] of a run's series.
fn mean_draft(run: &Path, lo: f64, hi: f64) -> f64 {
    let series = run.join("series.csv");
    let (dx, fx) = (column(&series, "blade.dx"), column(&series, "blade.fx"));
    let v: Vec<f64> = dx
        .iter()
        .zip(&fx)
        .filter(|(d, _)| **d > lo && **d <= hi)
        .map(|(_, f)| *f)
        .collect();
    assert!(
        v.len() >= 10,
        "{}: {} rows in ({lo}, {hi}]",
        run.display(),
        v.len()
    );
    v.iter().sum::<f64>() / v.len() as f64
}

/// The constant-depth mode (the thesis's Sec. 5.3 special experiments): with the material rising
/// above h removed, the draft levels off once the compression stage is over, while with the heap
/// it keeps rising; the ledger still closes with the removed energy booked.
#[test]
fn constant_depth_removes_the_heap_and_the_draft_levels_off() {
    let dir = scratch("constant_depth");
    let src = std::fs::read_to_string(root().join("tests/good/analysis_blade.toml")).unwrap();
    let file = dir.join("constant_depth.toml");
    std::fs::write(
        &file,
        src.replace("[output]", "[constant_depth]\nevery = 100\n\n[output]"),
    )
    .unwrap();
    let (plain, kept) = (dir.join("plain"), dir.join("kept"));
    run_scenario("tests/good/analysis_blade.toml", &plain);
    run_scenario(file.to_str().unwrap(), &kept);

    let s = json(&kept.join("summary.json"));
    let cd = &s["constant_depth"];
    assert_eq!(cd["level_m"].as_f64(), Some(0.07), "the blade's surface_y");
    assert!(cd["removals"].as_u64().unwrap() >= 10, "{cd}");
    assert!(cd["bodies_removed"].as_u64().unwrap() >= 20, "{cd}");
    assert_eq!(
        s["particles"].as_u64().unwrap() + cd["bodies_removed"].as_u64().unwrap(),
        json(&plain.join("summary.json"))["particles"]
            .as_u64()
            .unwrap()
    );
    // Measured: with the heap 25.9 N over 10-20 mm and 40.3 N over 25-35 mm (x 1.55); constant
    // depth 24.3 N and 25.4 N (x 1.05), 0.63 of the heaped draft at the end.
    let (plain_mid, plain_end) = (
        mean_draft(&plain, 0.01, 0.02),
        mean_draft(&plain, 0.025, 0.035),
    );
    let (kept_mid, kept_end) = (
        mean_draft(&kept, 0.01, 0.02),
        mean_draft(&kept, 0.025, 0.035),
    );
    assert!(
        plain_end > 1.3 * plain_mid,
        "the heap grows: {plain_mid} -> {plain_end} N"
    );
    assert!(
        (kept_end / kept_mid - 1.0).abs() < 0.2,
        "constant depth levels off: {kept_mid} -> {kept_end} N"
    );
    assert!(kept_end < 0.8 * plain_end, "{kept_end} vs {plain_end} N");
    // The ledger over the cut, with the removed energy on the books.
    let series = kept.join("series.csv");
    let (dx, boundary, removed, residual) = (
        column(&series, "blade.dx"),
        column(&series, "energy.boundary"),
        column(&series, "energy.removed"),
        column(&series, "energy.residual"),
    );
    let k0 = dx.iter().position(|d| *d > 0.0).unwrap() - 1;
    let last = dx.len() - 1;
    let w = boundary[last] - boundary[k0];
    let closure = (residual[last] - residual[k0]).abs() / w;
    assert!(
        removed[last] > 0.0 && closure < 2e-3,
        "residual {closure:e} of the cut's work"
    );
    // The displacement fields match the grains of the two samples by id; psi is not defined.
    assert!(kept.join("analysis/pdr.csv").exists());
    let skipped = s["analysis"]["skipped"].to_string();
    assert!(skipped.contains("compressibility"), "{skipped}");
}

/// A stage's `strike_off` levels the bed: the grains with centres above the height are removed
/// at the stage start, and the bed the blade then meets has its surface there (the measured
/// immersed depth of the analysis follows it).
#[test]
fn strike_off_levels_the_bed_to_the_given_height() {
    let dir = scratch("strike_off");
    let level = 0.062;
    let text = with_table("tests/good/analysis_blade.toml", "", 200).replace(
        "[[stages]]\nname = \"cut\"",
        &format!(
            "[[stages]]\nname = \"level\"\ntype = \"settle\"\nstrike_off = {level}\nmin_steps = 2000\nratio = 0.01\ncheck_every = 500\nmax_steps = 10000\n\n[[stages]]\nname = \"cut\""
        ),
    );
    let file = dir.join("strike_off.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("run");
    run_scenario(file.to_str().unwrap(), &out);
    let s = json(&out.join("summary.json"));
    let stage = s["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "level")
        .unwrap();
    let struck = stage["struck_off"].as_u64().unwrap();
    // The bed settles at about 0.070 m (the fixture's surface): a layer of ~2 grain diameters.
    assert!(struck > 50, "{stage}");
    let d = &s["analysis"]["immersed_depth"];
    let surface = d["bed_surface_m"].as_f64().unwrap();
    // The profile is the top of the highest grain per 3 mm bin; the centres left are below the
    // level and the loosened top settles again: measured 2.4 mm (0.7 grain diameters) below the
    // level. Within one diameter (4 mm) of it.
    assert!(
        (surface - level).abs() < 0.004,
        "surface {surface} vs strike-off level {level}"
    );
    assert!((d["measured_m"].as_f64().unwrap() - (surface - 0.03)).abs() < 1e-12);
}
