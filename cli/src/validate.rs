//! `granular validate [--quick] --out DIR`: the thesis's numeric claims beside this project's
//! results (the library's `validate`): `DIR/validate.json`, `DIR/report.md` and its plots.
//!
//! The stored results are read from `--results` (calibration reports under `calibration/`,
//! thesis runs under `runs/`). Without `--quick` the short runs the results lack are made first,
//! into the results directory: the lab suite of the thesis's simulated corn (about 7 minutes on
//! two cores). The long ones (the wheat lab, the calibrated materials' fits, the blade and bucket
//! cases: hours each) are never started here: the report names the command for each.

use crate::calibrate::{self, CalibrateArgs};
use crate::output::write_file;
use crate::plot::{line_plot, palette, Series};
use crate::CliError;
use clap::Args;
use granular::validate::{self, lab_claims, report, run_claims, soil_claims, Sources};
use soil_mech::Method;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `granular validate`.
#[derive(Args)]
pub struct ValidateArgs {
    /// The report directory: validate.json, report.md, plots/.
    #[arg(long)]
    pub out: PathBuf,
    /// Read the stored results only (and compute the theories): seconds. Without it, the short
    /// runs the results lack are made first (the corn lab: minutes).
    #[arg(long)]
    pub quick: bool,
    /// The stored results: calibration/<material>/calibration.json, runs/<thesis case>/.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// The thesis's scenarios (named in the commands for missing runs).
    #[arg(long, default_value = "scenarios/thesis")]
    pub scenarios: PathBuf,
    /// The lab material files.
    #[arg(long, default_value = "materials")]
    pub materials: PathBuf,
    /// Workers of the runs made here (0: one per core); results are the same for any count.
    #[arg(long, default_value_t = 0, value_parser = crate::runner::threads_parser())]
    pub threads: usize,
}

/// The material files whose lab suites are short enough to run here (minutes on two cores).
const SHORT_LABS: [&str; 1] = ["corn"];

/// Runs the command.
pub fn run(args: &ValidateArgs) -> Result<(), CliError> {
    if args.out.exists() && !args.out.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: is a file: expected a directory",
            args.out.display()
        )));
    }
    if args.results.exists() && !args.results.is_dir() {
        return Err(CliError::Input(format!(
            "--results {}: is a file: expected a directory of stored results",
            args.results.display()
        )));
    }
    let src = Sources {
        results: &args.results,
        scenarios: &args.scenarios,
        materials: &args.materials,
    };
    let started = Instant::now();
    let mut ran = Vec::new();
    if !args.quick {
        for stem in SHORT_LABS {
            let dir = lab_claims::report_dir(&src, stem);
            if dir.join("calibration.json").is_file() {
                continue;
            }
            let material = args.materials.join(format!("{stem}.toml"));
            eprintln!(
                "validate: {} has no lab report: running it (minutes)",
                dir.display()
            );
            calibrate::run(&CalibrateArgs {
                material: material.clone(),
                out: Some(dir.clone()),
                threads: args.threads,
                force: false,
                scenarios_only: false,
                fit_only: false,
            })?;
            ran.push(format!(
                "`granular calibrate {} --out {}`",
                material.display(),
                dir.display()
            ));
        }
    }
    let claims = validate::claims(&src);
    let plots = args.out.join("plots");
    std::fs::create_dir_all(&plots)
        .map_err(|e| CliError::Run(format!("cannot create {}: {e}", plots.display())))?;
    let mut figures = vec![theory_plot(&plots)?];
    if let Some(f) = draft_plot(&src, &plots)? {
        figures.push(f);
    }
    let preamble = format!(
        "Results read from `{}` (calibration reports under `calibration/`, thesis runs under `runs/`); \
         {}. The thesis's values are the reference digest's (sections 3-6).",
        args.results.display(),
        if ran.is_empty() {
            "nothing was run".to_string()
        } else {
            format!("run here first: {}", ran.join(", "))
        }
    );
    let json = serde_json::to_string_pretty(&report::to_json(&claims))
        .map_err(|e| CliError::Run(e.to_string()))?;
    write_file(&args.out.join("validate.json"), json.as_bytes()).map_err(CliError::Run)?;
    let md = report::markdown(&claims, &preamble, &figures);
    write_file(&args.out.join("report.md"), md.as_bytes()).map_err(CliError::Run)?;
    let (pass, fail, missing) = validate::tally(&claims);
    println!(
        "{} claims: {pass} pass, {fail} fail, {missing} missing ({:.0} s)",
        claims.len(),
        started.elapsed().as_secs_f64()
    );
    for c in claims.iter().filter(|c| c.status == validate::Status::Fail) {
        println!(
            "  fail: {} ({}): thesis {}, measured {}",
            c.claim,
            c.source,
            serde_json::to_string(&c.thesis).unwrap_or_default(),
            c.measured.map(validate::number).unwrap_or_default()
        );
    }
    eprintln!("wrote {}", args.out.join("report.md").display());
    Ok(())
}

fn plot_error(e: crate::plot::PlotError) -> CliError {
    CliError::Run(e.to_string())
}

/// The draft coefficient Fx / (0.5 gamma h^2 B) of corn against the rake angle by Coulomb, the
/// log-spiral and the characteristics: the smallest Coulomb draft (29 deg) and where the
/// log-spiral crosses the characteristics (77 deg).
fn theory_plot(dir: &Path) -> Result<(String, String), CliError> {
    let corn = soil_claims::GRAINS[0];
    let mut series = Vec::new();
    for (k, m) in [Method::Coulomb, Method::LogSpiral, Method::Characteristics]
        .into_iter()
        .enumerate()
    {
        let points: Vec<(f64, f64)> = (20..=90)
            .step_by(2)
            .filter_map(|a| {
                let p = corn.blade(a as f64, 0.2);
                let f = m.force(&p).ok()?;
                Some((
                    a as f64,
                    f.fx / (0.5 * p.gamma() * p.depth.powi(2) * p.width),
                ))
            })
            .collect();
        series.push(Series {
            label: m.name().into(),
            points,
            color: palette(k),
        });
    }
    let name = "theories_draft_vs_rake.png";
    line_plot(
        &dir.join(name),
        "corn (phi 26.4, delta 14.3): draft coefficient against the rake angle",
        "rake angle alpha [deg]",
        "Fx / (0.5 gamma h^2 B)",
        &series,
    )
    .map_err(plot_error)?;
    Ok((
        format!("plots/{name}"),
        "The theories' draft coefficient of corn against the rake angle (the smallest Coulomb draft near 29 deg; the log-spiral crosses the characteristics near 77 deg)".into(),
    ))
}

/// The stored corn blade runs' mean draft against h, beside the characteristics' (h^2).
fn draft_plot(src: &Sources, dir: &Path) -> Result<Option<(String, String)>, CliError> {
    let corn = soil_claims::GRAINS[0];
    let mut series = Vec::new();
    for (k, alpha) in [60u32, 90].into_iter().enumerate() {
        let dem: Vec<(f64, f64)> = run_claims::stored_drafts(src, "corn", alpha)
            .into_iter()
            .flatten()
            .map(|(h, f)| (1e3 * h, f))
            .collect();
        if dem.is_empty() {
            continue;
        }
        let theory: Vec<(f64, f64)> = (5..=35)
            .filter_map(|h| {
                let p = corn.blade(alpha as f64, h as f64 / 100.0);
                Method::Characteristics
                    .force(&p)
                    .ok()
                    .map(|f| (10.0 * h as f64, f.fx))
            })
            .collect();
        series.push(Series {
            label: format!("DEM, alpha {alpha}"),
            points: dem,
            color: palette(2 * k),
        });
        series.push(Series {
            label: format!("characteristics, alpha {alpha}"),
            points: theory,
            color: palette(2 * k + 1),
        });
    }
    if series.is_empty() {
        return Ok(None);
    }
    let name = "blade_draft_vs_depth.png";
    line_plot(
        &dir.join(name),
        "corn blade: mean draft over the compare window against h",
        "immersed depth h [mm]",
        "draft Fx [N]",
        &series,
    )
    .map_err(plot_error)?;
    Ok(Some((
        format!("plots/{name}"),
        "The stored corn blade runs' mean draft against h beside the characteristics' (Eq. 5.4: h^2)".into(),
    )))
}
