//! `granular inspect DIR|FILE.h5`: what a run holds.

use crate::runner::read_checkpoint;
use crate::CliError;
use std::path::{Path, PathBuf};

/// Arguments of `granular inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// A run directory or its run.h5.
    path: PathBuf,
}

#[cfg(feature = "hdf5")]
fn h5_str(loc: &hdf5::Location, name: &str) -> hdf5::Result<String> {
    let v: hdf5::types::VarLenUnicode = loc.attr(name)?.read_scalar()?;
    Ok(v.as_str().to_string())
}

/// Without the HDF5 reader (cargo feature `hdf5`): says so.
#[cfg(not(feature = "hdf5"))]
fn inspect_h5(path: &Path) -> Result<(), CliError> {
    Err(CliError::Input(format!(
        "{}: this build has no HDF5 reader (the cargo feature `hdf5`, which links libhdf5): \
         read the run's summary.json and series.csv, or use a build with the feature",
        path.display()
    )))
}

#[cfg(feature = "hdf5")]
fn inspect_h5(path: &Path) -> Result<(), CliError> {
    let err = |e: hdf5::Error| CliError::Input(format!("{}: {e}", path.display()));
    let f = hdf5::File::open(path).map_err(err)?;
    let version: u32 = f
        .attr("scenario_version")
        .and_then(|a| a.read_scalar())
        .map_err(err)?;
    let summary = h5_str(&f, "summary").map_err(err)?;
    let summary: serde_json::Value = serde_json::from_str(&summary)
        .map_err(|e| CliError::Input(format!("{}: summary: {e}", path.display())))?;
    let scenario = h5_str(&f, "scenario").map_err(err)?;
    println!(
        "{}: granular run (scenario format version {version})",
        path.display()
    );
    if let Some(t) = summary["scenario"].as_str().filter(|t| !t.is_empty()) {
        println!(
            "  scenario:   {t} ({} lines of TOML stored)",
            scenario.lines().count()
        );
    }
    println!(
        "  particles:  {} bodies ({} disks), {} steps, t = {:.4} s, backend {} x {} thread(s), {:.1} s wall clock",
        summary["particles"], summary["pebbles"], summary["steps"], summary["simulated_time_s"].as_f64().unwrap_or(0.0),
        summary["backend"].as_str().unwrap_or("?"), summary["threads"], summary["wall_clock_s"].as_f64().unwrap_or(0.0)
    );
    let stages = f.group("stages").map_err(err)?;
    let mut names = stages.member_names().map_err(err)?;
    names.sort();
    println!("  stages:     {}", names.len());
    for n in names {
        let g = stages.group(&n).map_err(err)?;
        let a: u64 = g
            .attr("start_step")
            .and_then(|a| a.read_scalar())
            .map_err(err)?;
        let b: u64 = g
            .attr("end_step")
            .and_then(|a| a.read_scalar())
            .map_err(err)?;
        let t: f64 = g
            .attr("end_time")
            .and_then(|a| a.read_scalar())
            .map_err(err)?;
        println!(
            "              {} ({}): steps {a}..{b}, ends at t = {t:.4} s",
            h5_str(&g, "name").map_err(err)?,
            h5_str(&g, "type").map_err(err)?
        );
    }
    let series = f.group("series").map_err(err)?;
    let cols = h5_str(&series, "columns").map_err(err)?;
    let cols: Vec<&str> = cols.split(',').collect();
    let rows = series
        .dataset(cols[0])
        .map(|d| d.shape().first().copied().unwrap_or(0))
        .map_err(err)?;
    println!("  series:     {rows} rows x {} columns", cols.len());
    let groups: Vec<&str> = {
        let mut seen: Vec<&str> = Vec::new();
        for c in &cols {
            let head = c.rsplit_once('.').map(|x| x.0).unwrap_or("");
            if !head.is_empty() && !seen.contains(&head) {
                seen.push(head);
            }
        }
        seen
    };
    for g in groups {
        let q: Vec<&str> = cols
            .iter()
            .filter_map(|c| c.rsplit_once('.').filter(|x| x.0 == g).map(|x| x.1))
            .collect();
        println!("              {g}: {}", q.join(", "));
    }
    let frames = f.group("frames").map_err(err)?;
    let mut fnames = frames.member_names().map_err(err)?;
    fnames.sort();
    let times: Vec<f64> = fnames
        .iter()
        .filter_map(|n| frames.group(n).ok()?.attr("time").ok()?.read_scalar().ok())
        .collect();
    match (times.first(), times.last()) {
        (Some(a), Some(b)) => println!(
            "  frames:     {} (t = {a:.4} s to {b:.4} s): position, angle, velocity, omega, radius, body_id, material, contacts",
            times.len()
        ),
        _ => println!("  frames:     0"),
    }
    println!("  final energies [J]:");
    if let Some(e) = summary["energy"].as_object() {
        for (k, v) in e {
            println!(
                "              {k:<24} {}",
                v.as_f64().map(|x| format!("{x:.6e}")).unwrap_or_default()
            );
        }
    }
    if let Some(tools) = summary["tools"].as_array() {
        for t in tools {
            println!(
                "  wall body {}: force on the material {} N, displacement {} m",
                t["name"].as_str().unwrap_or("?"),
                t["force"],
                t["displacement"]
            );
        }
    }
    Ok(())
}

/// `granular inspect`.
pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let p = &args.path;
    if p.is_dir() {
        let h5 = p.join("run.h5");
        if h5.exists() {
            return inspect_h5(&h5);
        }
        // An unfinished run: what its checkpoint holds.
        let (prog, state) = read_checkpoint(p)?;
        println!(
            "{}: unfinished run (no run.h5 yet); last checkpoint:",
            p.display()
        );
        println!(
            "  particles:  {} bodies, step {}, t = {:.4} s",
            state.particles.bodies.len(),
            state.step,
            state.time
        );
        for l in &prog.stages {
            println!(
                "  stage:      {} ({}) from step {}",
                l.name, l.kind, l.start_step
            );
        }
        println!(
            "  series:     {} rows x {} columns",
            prog.rows.len(),
            prog.columns.len()
        );
        println!("  frames:     {}", prog.frames.len());
        println!("  continue with: granular resume {}", p.display());
        return Ok(());
    }
    if !p.exists() {
        return Err(CliError::Input(format!(
            "{}: no such run directory or file",
            p.display()
        )));
    }
    inspect_h5(p)
}
