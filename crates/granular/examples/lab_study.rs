//! One calibration-lab test of a material file, with keys of the file changed on the command
//! line: the tool behind the measurements of `docs/calibration.md` ("why the thesis's corn
//! misses"), where one test is run for many variants of one material.
//!
//! ```sh
//! cargo run --release -p granular --example lab_study -- materials/corn.toml oedometer \
//!     --set material.kn=840e3 --set steel.kn=840e3 --porosity 0.158
//! ```
//!
//! Tests: `density` (one round at the file's particle density), `oedometer`, `shear` (grain on
//! grain over `shear_box.normal_stresses`, or at `--stress` alone), `shear-steel`, `repose`
//! (over `repose.seeds`). The other tests are sized with `--porosity` (default: the file's
//! packed porosity 0.2, as `granular calibrate --scenarios-only` sizes them). `--set` takes the
//! keys of `granular run --set` (`scenario::with_overrides`). Prints the test's result as JSON
//! (the same fields as calibration.json's details).

use granular::lab::{density, material, oedometer, repose, shear_box};
use rayon::prelude::*;
use std::process::ExitCode;

fn main() -> ExitCode {
    match study() {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn study() -> Result<String, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: lab_study MATERIAL.toml density|oedometer|shear|shear-steel|repose \
                 [--set KEY=VALUE]... [--porosity P] [--stress PA]";
    let (file, test) = match (args.first(), args.get(1)) {
        (Some(f), Some(t)) => (f.clone(), t.clone()),
        _ => return Err(usage.into()),
    };
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{file}: {e}"))?;
    let mut porosity = density::PACKED_POROSITY;
    let mut stress: Option<f64> = None;
    let mut sets = Vec::new();
    let mut rest = args[2..].iter();
    while let Some(a) = rest.next() {
        let value = rest
            .next()
            .ok_or_else(|| format!("{a}: expected a value after it; {usage}"))?;
        match a.as_str() {
            "--set" => sets.push(value.clone()),
            "--porosity" => {
                porosity = value
                    .parse()
                    .ok()
                    .filter(|p: &f64| *p > 0.0 && *p < 1.0)
                    .ok_or_else(|| format!("--porosity: {value} is invalid: expected 0 < P < 1"))?
            }
            "--stress" => {
                stress = Some(
                    value
                        .parse()
                        .ok()
                        .filter(|s: &f64| *s > 0.0)
                        .ok_or_else(|| format!("--stress: {value} is invalid: expected Pa > 0"))?,
                )
            }
            other => return Err(format!("{other}: unknown option; {usage}")),
        }
    }
    // The CLI's `--set` on the material file's text (dotted keys, TOML values).
    let text = granular::scenario::with_overrides(&text, &sets)?;
    let m = material::parse(&file, &text).map_err(|e| e.to_string())?;
    let out = match test.as_str() {
        "density" => json(&density::density_test(&m, None, &mut |_, _| {}).map_err(s)?),
        "oedometer" => json(&oedometer::oedometer_test(&m, porosity).map_err(s)?.0),
        "shear" | "shear-steel" => {
            let steel = test == "shear-steel";
            let stresses = stress.map_or(m.shear_box.normal_stresses.clone(), |s| vec![s]);
            let tests = stresses
                .par_iter()
                .map(|&sigma| shear_box::shear_test(&m, sigma, steel, porosity).map(|t| t.0))
                .collect::<Result<Vec<_>, _>>()
                .map_err(s)?;
            // One stress (or one repeated over seeds) has no envelope: the tests alone.
            let envelope = shear_box::envelope(&test, tests.clone()).ok();
            json(&serde_json::json!({ "tests": tests, "envelope": envelope }))
        }
        "repose" => {
            let heaps = m
                .repose
                .seeds
                .par_iter()
                .map(|&seed| repose::heap(&m, seed).map(|h| h.0))
                .collect::<Result<Vec<_>, _>>()
                .map_err(s)?;
            json(&repose::summarise(heaps))
        }
        other => return Err(format!("{other}: unknown test; {usage}")),
    };
    Ok(out)
}

fn s(e: granular::Error) -> String {
    e.to_string()
}

/// A result as pretty JSON.
fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("a result serialises")
}
