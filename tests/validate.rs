//! `granular validate`: the thesis's claims held against stored results.
//!
//! * With no stored results every lab and run claim is missing (measured null, the command that
//!   makes it named), never passed; the theories' claims are computed (Coulomb at alpha 90,
//!   delta 0 is Rankine to 1e-6; the smallest Coulomb draft at 29 and 32 deg within 0.5 deg).
//! * Stored results with known values (a calibration report, blade runs whose drafts grow
//!   exactly as h^2 at alpha 90 and as h^1.5 at alpha 60, an energy table) give the measured
//!   values back exactly and each claim the status its check implies; a report of another
//!   material file, a run of another scenario and an unfinished run are missing, not judged.

use crate::cli_common::{root, run, scratch, text};
use granular::validate::{self, Claim, Sources, Status};
use serde_json::{json, Value};
use std::path::Path;

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

fn find<'a>(claims: &'a [Claim], text: &str) -> &'a Claim {
    let hits: Vec<&Claim> = claims.iter().filter(|c| c.claim.contains(text)).collect();
    assert_eq!(hits.len(), 1, "{text}: {} claims match", hits.len());
    hits[0]
}

#[test]
fn with_no_results_every_stored_claim_is_missing_and_the_theories_are_computed() {
    let dir = scratch("validate_empty");
    let results = dir.join("results");
    std::fs::create_dir_all(&results).unwrap();
    let out = dir.join("report");
    let r = root();
    let o = run(&[
        "validate",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
        "--scenarios",
        r.join("scenarios/thesis").to_str().unwrap(),
        "--materials",
        r.join("materials").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: Value =
        serde_json::from_slice(&std::fs::read(out.join("validate.json")).unwrap()).unwrap();
    let claims = v.as_array().unwrap();
    assert!(claims.len() >= 60, "{} claims", claims.len());
    for c in claims {
        for k in ["claim", "source", "thesis", "measured", "status"] {
            assert!(c.get(k).is_some(), "{k} missing in {c}");
        }
        let theory = c["group"].as_str().unwrap().starts_with("Soil mechanics");
        if !theory {
            assert_eq!(c["status"], "missing", "{c}");
            assert!(c["measured"].is_null(), "{c}");
        } else {
            assert_ne!(c["status"], "missing", "{c}");
        }
    }
    let status_of = |text: &str| {
        let hits: Vec<&Value> = claims
            .iter()
            .filter(|c| c["claim"].as_str().unwrap().contains(text))
            .collect();
        assert_eq!(hits.len(), 1, "{text}");
        hits[0].clone()
    };
    let rankine = status_of("gives Rankine's force");
    assert_eq!(rankine["status"], "pass");
    assert!((rankine["measured"].as_f64().unwrap() - 1.0).abs() < 1e-6);
    for grain in ["corn", "wheat"] {
        let c = status_of(&format!("smallest Coulomb draft, {grain}"));
        assert_eq!(c["status"], "pass", "{c}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Missing results, and how to make them"));
    assert!(
        md.contains("granular run ") && md.contains("blade_corn_a90_h200.toml --out "),
        "{md}"
    );
    assert!(md.contains("granular calibrate ") && md.contains("corn.toml --out "));
    assert!(out.join("plots/theories_draft_vs_rake.png").is_file());
    assert!(!out.join("plots/blade_draft_vs_depth.png").exists());
    // Bad input: exit 2, naming the flag, the value and what was expected.
    let file = dir.join("not_a_directory");
    std::fs::write(&file, "x").unwrap();
    for flag in ["--results", "--out"] {
        let other = if flag == "--out" {
            "--results"
        } else {
            "--out"
        };
        let o = run(&[
            "validate",
            "--quick",
            flag,
            file.to_str().unwrap(),
            other,
            results.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains(&format!(
                "{flag} {}: is a file: expected a directory",
                file.display()
            )),
            "{}",
            text(&o)
        );
    }
}

/// A finished run directory of the shipped case `case` with the given analysis summary and a
/// series whose blade draft is `fx` over the whole travel.
fn fake_run(results: &Path, case: &str, analysis: Value, fx: f64) {
    let dir = results.join("runs").join(case);
    let shipped =
        std::fs::read_to_string(root().join(format!("scenarios/thesis/{case}.toml"))).unwrap();
    write(&dir.join("scenario.toml"), &shipped);
    write(
        &dir.join("summary.json"),
        &json!({"complete": true}).to_string(),
    );
    write(&dir.join("analysis/summary.json"), &analysis.to_string());
    let mut series = String::from("time,blade.dx,blade.fx,blade.fy\n");
    for k in 0..=40 {
        series += &format!("{},{},{fx},{}\n", k as f64, 0.01 * k as f64, -0.3 * fx);
    }
    write(&dir.join("series.csv"), &series);
}

#[test]
fn stored_results_are_read_back_and_held_against_the_thesis() {
    let dir = scratch("validate_stored");
    let results = dir.join("results");
    let r = root();
    // The corn lab's report, made (as its report.md says) from materials/corn.toml.
    let corn = std::fs::read_to_string(r.join("materials/corn.toml")).unwrap();
    let cal = results.join("calibration/corn");
    write(
        &cal.join("report.md"),
        &format!("# Calibration of corn\n\n```toml\n{corn}```\n"),
    );
    let q = |x: f64| json!({"measured": x});
    write(
        &cal.join("calibration.json"),
        &json!({
            "quantities": {
                "friction_angle_secant": q(25.0),
                "repose_angle": q(30.0),
                "confined_modulus": q(0.9e6),
                "bulk_density": q(778.05),
                "wall_friction_angle": q(14.3),
                "coordination": q(5.1),
                "porosity": q(0.17),
            },
            "oedometer": {"global_over_kn": 0.9},
        })
        .to_string(),
    );
    // The wheat lab's report from another material file: not judged.
    let wheat = results.join("calibration/wheat");
    write(
        &wheat.join("report.md"),
        "# Calibration of wheat\n\n```toml\n[material]\n```\n",
    );
    write(&wheat.join("calibration.json"), "{}");
    // Corn blades: the draft as 3000 h^2 at alpha 90 and as 3000 h^1.5 at alpha 60.
    let analysis = json!({
        "application_point": {"mean_height_over_depth_second_half": 0.40},
        "energy": {"shares": {"kinetic": 1e-5, "body": 0.27, "friction": 0.60,
                   "wall_share_of_friction": 0.03}},
    });
    for h in [100, 200, 300] {
        let m = h as f64 / 1e3;
        fake_run(
            &results,
            &format!("blade_corn_a90_h{h}"),
            analysis.clone(),
            3000.0 * m * m,
        );
        fake_run(
            &results,
            &format!("blade_corn_a60_h{h}"),
            analysis.clone(),
            3000.0 * m.powf(1.5),
        );
    }
    write(
        &results.join("runs/blade_corn_a90_h200/analysis/energy.csv"),
        "travel,strain_share\n0,\n0.1,0.3\n0.2,0.04\n0.4,0.02\n",
    );
    write(
        &results.join("runs/blade_corn_a60_h200/analysis/energy.csv"),
        "travel,strain_share\n0,\n0.1,0.3\n0.2,0.06\n0.4,0.02\n",
    );
    // Constant depth: a draft of 200 N against the characteristics' ~90 N.
    fake_run(
        &results,
        "blade_corn_a90_h200_constant_depth",
        analysis.clone(),
        200.0,
    );
    // A run of another scenario under a case's name, and an unfinished run.
    fake_run(&results, "blade_wheat_a90_h200", analysis.clone(), 100.0);
    let other =
        std::fs::read_to_string(r.join("scenarios/thesis/blade_corn_a90_h200.toml")).unwrap();
    write(
        &results.join("runs/blade_wheat_a90_h200/scenario.toml"),
        &other,
    );
    fake_run(&results, "bucket_corn_b10_w138p3", json!({}), 1.0);
    write(
        &results.join("runs/bucket_corn_b10_w138p3/summary.json"),
        &json!({"complete": false}).to_string(),
    );

    // Buckets: the fill at two bucket lengths from the analysis (beta 0), and an analysis
    // without it (beta 20: an older analysis or a short run).
    fake_run(
        &results,
        "bucket_corn_b0_w138p3",
        json!({"fill_over_travel": {"two_lengths": {"reduced_percent": 30.0},
               "two_lengths_travel": 0.44, "full_at_bucket_lengths": 1.9}}),
        1.0,
    );
    fake_run(&results, "bucket_corn_b20_w138p3", json!({}), 1.0);

    let src = Sources {
        results: &results,
        scenarios: &r.join("scenarios/thesis"),
        materials: &r.join("materials"),
    };
    // The stored results' claims (the theories' are the other test's).
    let mut claims = validate::lab_claims::claims(&src);
    claims.extend(validate::run_claims::claims(&src));
    let is = |text: &str, status: Status, measured: Option<f64>| {
        let c = find(&claims, text);
        assert_eq!(c.status, status, "{c:?}");
        match (measured, c.measured) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{c:?}"),
            (None, None) => {}
            _ => panic!("{c:?}"),
        }
        c
    };
    // Table 4.1, corn simulated: 2 deg, the thesis's repose scatter of 1 deg, 25 %, 0.1 kg/m^3,
    // the bands.
    let group = "Table 4.1, corn, simulated";
    let lab = |what: &str| {
        claims
            .iter()
            .find(|c| c.group.starts_with(group) && c.claim.starts_with(what))
            .unwrap_or_else(|| panic!("{what}"))
            .clone()
    };
    for (what, status, x) in [
        ("internal friction angle", Status::Pass, 25.0),
        ("angle of repose", Status::Fail, 30.0),
        ("confined modulus", Status::Fail, 0.9),
        ("bulk density", Status::Pass, 778.05),
        ("material-steel", Status::Pass, 14.3),
        ("coordination", Status::Fail, 5.1),
        ("2D porosity", Status::Pass, 0.17),
        ("the oedometer's global stiffness", Status::Pass, 0.9),
    ] {
        let c = lab(what);
        assert_eq!(c.status, status, "{c:?}");
        assert!((c.measured.unwrap() - x).abs() <= 1e-12 * x, "{c:?}");
    }
    for c in claims
        .iter()
        .filter(|c| c.group.starts_with("Table 4.1, wheat, simulated"))
    {
        assert_eq!(c.status, Status::Missing, "{c:?}");
        assert!(c.evidence.contains("another material file"), "{c:?}");
    }
    // Blades.
    is(
        "blade_corn_a90_h100: the application point",
        Status::Pass,
        Some(0.40),
    );
    is("alpha 90: the draft grows as h^n", Status::Pass, Some(2.0));
    is("alpha 60: the draft grows as h^n", Status::Fail, Some(1.5));
    is(
        "blade_corn_a90_h200: the kinetic energy",
        Status::Pass,
        Some(1e-3),
    );
    is(
        "blade_corn_a90_h200: the strain energy after 150 mm",
        Status::Pass,
        Some(4.0),
    );
    is(
        "blade_corn_a60_h200: the strain energy after 150 mm",
        Status::Fail,
        Some(6.0),
    );
    is(
        "blade_corn_a90_h200: the body work",
        Status::Pass,
        Some(27.0),
    );
    // At alpha 60 the thesis's body work is 35 %: 27 is 8 points off.
    is(
        "blade_corn_a60_h200: the body work",
        Status::Fail,
        Some(27.0),
    );
    is(
        "blade_corn_a90_h200: the frictional work",
        Status::Fail,
        Some(60.0),
    );
    is(
        "blade_corn_a90_h200: the friction at particle-wall",
        Status::Pass,
        Some(3.0),
    );
    is(
        "blade_corn_a60_h200: the friction at particle-wall",
        Status::Fail,
        Some(3.0),
    );
    let p = granular::soil_mech::SoilParams {
        density: 778.0,
        ..granular::soil_mech::SoilParams::granular(26.4, 14.3, 90.0, 0.2)
    };
    let theory = granular::soil_mech::Method::Characteristics
        .force(&p)
        .unwrap()
        .fx;
    is(
        "constant_depth: the DEM draft",
        Status::Pass,
        Some(200.0 / theory),
    );
    // The rupture analysis is not in the fake summary: missing, naming the key.
    let c = is(
        "blade_corn_a60_h200: the rupture line",
        Status::Missing,
        None,
    );
    assert!(c.evidence.contains("particles/rupture/angle_deg"), "{c:?}");
    let c = is(
        "blade_wheat_a90_h200: the application point",
        Status::Missing,
        None,
    );
    assert!(c.evidence.contains("not of the case"), "{c:?}");
    let c = is("bucket_corn_b10_w138p3: the tooth", Status::Missing, None);
    assert!(c.evidence.contains("has not finished"), "{c:?}");
    // 27 % +/- 6 at beta 0; the analysis without it is missing, naming the command to redo it.
    is(
        "bucket_corn_b0_w138p3: the reduced fill after two bucket lengths",
        Status::Pass,
        Some(30.0),
    );
    // Full at 1.9 bucket lengths, against 2.25 +/- 0.25.
    is(
        "bucket_corn_b0_w138p3: the bucket is full",
        Status::Fail,
        Some(1.9),
    );
    let c = is(
        "bucket_corn_b20_w138p3: the reduced fill after two bucket lengths",
        Status::Missing,
        None,
    );
    assert!(c.evidence.contains("granular analyse"), "{c:?}");
    let (pass, fail, missing) = validate::tally(&claims);
    assert_eq!(pass + fail + missing, claims.len());
    // A run of an older version of the case (another box) is not the case's, though its title is.
    let file = results.join("runs/bucket_corn_b0_w138p3/scenario.toml");
    let older = std::fs::read_to_string(&file).unwrap();
    assert!(older.contains("hi = [2.2, 1.2]"));
    write(&file, &older.replace("hi = [2.2, 1.2]", "hi = [2.0, 1.2]"));
    let claims = validate::run_claims::claims(&src);
    let c = find(
        &claims,
        "bucket_corn_b0_w138p3: the reduced fill after two bucket lengths",
    );
    assert_eq!(c.status, Status::Missing, "{c:?}");
    assert!(c.evidence.contains("older or edited version"), "{c:?}");
}
