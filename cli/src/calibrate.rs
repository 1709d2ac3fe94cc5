//! `granular calibrate MATERIAL.toml`: the calibration lab's suite (the library's `lab`), with a
//! progress line per run and the report directory: calibration.json, report.md, every test's
//! scenario (runnable with `granular run`), its series as CSV, its settled sample for ParaView
//! and the plots.

use crate::output::{write_csv, write_file, write_particles_vtp, write_walls_vtp};
use crate::plot::{line_plot, palette, Series};
use crate::CliError;
use clap::Args;
use granular::frame::frame_of;
use granular::lab::{self, material, run::LabRun, Calibration};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `granular calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    /// The lab material file (e.g. materials/corn.toml).
    pub material: PathBuf,
    /// Report directory (default: calibration/<file stem>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Lab workers, one run each (0: one per core); results are bitwise the same for any count.
    #[arg(long, default_value_t = 0, value_parser = crate::runner::threads_parser())]
    pub threads: usize,
    /// Replace a report directory that holds a report (only the files a report writes).
    #[arg(long)]
    pub force: bool,
    /// Write the tests' scenarios into OUT/scenarios/ and stop (at the file's particle density,
    /// the boxes sized for a porosity of 0.2), to read, edit or run them one by one.
    #[arg(long)]
    pub scenarios_only: bool,
    /// With a [fit] section: fit, write fit.json and fitted.toml, and stop before the suite.
    #[arg(long)]
    pub fit_only: bool,
}

/// The report's top-level files and folders (what `--force` replaces).
const REPORT_FILES: [&str; 5] = [
    "calibration.json",
    "report.md",
    "fit.json",
    "fitted.toml",
    FIT_MEMO,
];
const REPORT_DIRS: [&str; 4] = ["scenarios", "series", "samples", "plots"];

/// Runs the command.
pub fn run(args: &CalibrateArgs) -> Result<(), CliError> {
    let file = args.material.display().to_string();
    let text = std::fs::read(&args.material)
        .map_err(|e| CliError::Input(format!("{file}: cannot read the material file: {e}")))?;
    let text = String::from_utf8(text)
        .map_err(|e| CliError::Input(format!("{file}: not UTF-8 text: {e}")))?;
    let m = material::parse(&file, &text)?;
    let stem = args
        .material
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "material".into());
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("calibration").join(&stem));
    if args.scenarios_only {
        let sub = dir.join("scenarios");
        std::fs::create_dir_all(&sub)
            .map_err(|e| CliError::Run(format!("cannot create {}: {e}", sub.display())))?;
        for (name, text) in lab::scenarios(&m, lab::density::PACKED_POROSITY) {
            let path = sub.join(format!("{name}.toml"));
            write_file(&path, text.as_bytes()).map_err(CliError::Run)?;
            println!("{}", path.display());
        }
        return Ok(());
    }
    prepare(&dir, args.force)?;
    let total = 1 + lab::job_count(&m);
    eprintln!(
        "calibrating {} ({}): the density test{}, then {} runs on {} workers -> {}",
        m.material.name,
        file,
        if m.targets.contains_key("bulk_density") {
            " with the density iteration"
        } else {
            ""
        },
        total - 1,
        if args.threads == 0 {
            "all cores'".to_string()
        } else {
            args.threads.to_string()
        },
        dir.display()
    );
    let started = Instant::now();
    let done = Mutex::new((0usize, Vec::<String>::new()));
    let on_finished = |name: &str, r: &LabRun| {
        let mut d = done.lock().expect("the report lock");
        if let Err(e) = write_run(&dir, name, r) {
            d.1.push(e);
        }
        if name != "density" {
            d.0 += 1;
        }
        eprintln!(
            "  [{:>2}/{}] {name}: {} grains, {} steps, {:.0} s ({:.0} s in all)",
            d.0 + 1,
            total,
            r.state.particles.bodies.len(),
            r.state.step,
            r.wall_clock_s,
            started.elapsed().as_secs_f64()
        );
    };
    let (m, fit_density) = match &m.fit {
        Some(spec) => fit(&dir, &m, spec, args.threads, &on_finished)?,
        None if args.fit_only => {
            return Err(CliError::Input(format!(
                "--fit-only: {file} has no [fit] section: expected one (free = [...])"
            )))
        }
        None => (m, None),
    };
    if args.fit_only {
        eprintln!("wrote {}", dir.join("fitted.toml").display());
        return Ok(());
    }
    // After a fit the suite's samples are the fit's: its density test, not another.
    let cal = match fit_density {
        Some(dens) => lab::suite(&m, dens, args.threads, &on_finished)?,
        None => lab::calibrate(&m, args.threads, &on_finished)?,
    };
    let errors = done.into_inner().expect("the report lock").1;
    if let Some(e) = errors.first() {
        return Err(CliError::Run(e.clone()));
    }
    write_report(&dir, &cal, &text).map_err(CliError::Run)?;
    print!("{}", table(&cal));
    eprintln!(
        "wrote {} ({:.0} s)",
        dir.join("calibration.json").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The memo of a fit's evaluations in the report directory: a fit interrupted and started
/// again (without --force) repeats none of them.
const FIT_MEMO: &str = "fit_memo.json";

/// Runs the fit, writes fit.json and fitted.toml, and returns the fitted material and the
/// density test the fit measured at.
fn fit(
    dir: &Path,
    m: &material::LabMaterial,
    spec: &lab::fit::FitSpec,
    threads: usize,
    finished: lab::Finished,
) -> Result<(material::LabMaterial, Option<lab::density::DensityResult>), CliError> {
    let memo_path = dir.join(FIT_MEMO);
    let mut memo: lab::fit::Memo = match std::fs::read(&memo_path) {
        Ok(bytes) => serde_json::from_slice(&bytes).map_err(|e| {
            CliError::Input(format!(
                "{}: not a fit memo ({e}): remove it or give --force",
                memo_path.display()
            ))
        })?,
        Err(_) => Default::default(),
    };
    eprintln!(
        "fitting {:?} ({} evaluations kept from an earlier start)",
        spec.free,
        memo.len()
    );
    let mut failed = None;
    let mut save = |memo: &lab::fit::Memo| {
        eprintln!("  fit: evaluation {} done", memo.len());
        let bytes = serde_json::to_vec_pretty(memo).expect("a memo serialises");
        if let Err(e) = write_file(&memo_path, &bytes) {
            failed = Some(e);
        }
    };
    let (fitted, results, density) =
        lab::fit::fit(m, spec, threads, &mut memo, &mut save, finished)?;
    if let Some(e) = failed {
        return Err(CliError::Run(e));
    }
    for r in &results {
        eprintln!(
            "  {:?} = {:.6e}: {} {:.4} against {:.4} ({}, {} evaluations)",
            r.parameter,
            r.value,
            r.parameter.quantity(m),
            r.measured,
            r.target,
            if r.met { "met" } else { "NOT met" },
            r.evaluations.len()
        );
    }
    let json = serde_json::to_vec_pretty(&results).expect("fit results serialise");
    write_file(&dir.join("fit.json"), &json).map_err(CliError::Run)?;
    let toml = toml::to_string(&fitted).map_err(|e| CliError::Run(e.to_string()))?;
    write_file(
        &dir.join("fitted.toml"),
        format!(
            "# The fitted material of `granular calibrate` (fit.json: every evaluation).\n{toml}"
        )
        .as_bytes(),
    )
    .map_err(CliError::Run)?;
    Ok((fitted, density))
}

/// Makes the report directory, refusing one with another report unless `force`.
fn prepare(dir: &Path, force: bool) -> Result<(), CliError> {
    if dir.join("calibration.json").exists() && !force {
        return Err(CliError::Input(format!(
            "{}: holds a report (calibration.json): give --force to replace it, or another --out",
            dir.display()
        )));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: is a file: expected a directory",
            dir.display()
        )));
    }
    if force {
        for f in REPORT_FILES {
            let _ = std::fs::remove_file(dir.join(f));
        }
        for d in REPORT_DIRS {
            let _ = std::fs::remove_dir_all(dir.join(d));
        }
    }
    for d in REPORT_DIRS {
        std::fs::create_dir_all(dir.join(d))
            .map_err(|e| CliError::Run(format!("cannot create {}: {e}", dir.join(d).display())))?;
    }
    Ok(())
}

/// A finished run's scenario, series and settled sample.
fn write_run(dir: &Path, name: &str, r: &LabRun) -> Result<(), String> {
    write_file(
        &dir.join("scenarios").join(format!("{name}.toml")),
        r.text.as_bytes(),
    )?;
    write_csv(
        &dir.join("series").join(format!("{name}.csv")),
        &r.columns,
        &r.rows,
    )?;
    let frame = frame_of(&r.state, 0, r.stages.len().saturating_sub(1));
    write_particles_vtp(
        &dir.join("samples").join(format!("{name}_particles.vtp")),
        &frame,
    )?;
    write_walls_vtp(
        &dir.join("samples").join(format!("{name}_walls.vtp")),
        &r.state,
    )
}

/// calibration.json, report.md and the plots.
fn write_report(dir: &Path, cal: &Calibration, material_text: &str) -> Result<(), String> {
    let json = serde_json::to_string_pretty(cal).map_err(|e| e.to_string())?;
    write_file(&dir.join("calibration.json"), json.as_bytes())?;
    let mut md = format!(
        "# Calibration of {}\n\nParticle density after the density iteration: {:.2} kg/m^3.\n\n```\n{}```\n\n",
        cal.material,
        cal.particle_density,
        table(cal)
    );
    md += &details(cal);
    md += &format!("\n## The material file\n\n```toml\n{material_text}```\n");
    write_file(&dir.join("report.md"), md.as_bytes())?;
    plots(dir, cal)
}

fn show(unit: &str, v: f64) -> String {
    match unit {
        "Pa" if v.abs() >= 1e5 => format!("{:.3} MPa", v / 1e6),
        "Pa" => format!("{:.1} Pa", v),
        "deg" => format!("{v:.1} deg"),
        "kg/m^3" => format!("{v:.1} kg/m^3"),
        "1" => format!("{v:.3}"),
        _ => format!("{v:.2}"),
    }
}

fn show_target(unit: &str, t: &material::Target) -> String {
    match t {
        material::Target::Value(v) => show(unit, *v),
        material::Target::Band([a, b]) => format!("{} - {}", show(unit, *a), show(unit, *b)),
    }
}

/// The measured-against-target table.
pub fn table(cal: &Calibration) -> String {
    let mut columns: Vec<String> = cal
        .quantities
        .values()
        .flat_map(|q| q.reference.keys().cloned())
        .collect();
    columns.sort();
    columns.dedup();
    let mut t = format!("{:<22} {:>16} {:>22}", "quantity", "measured", "target");
    for c in &columns {
        t += &format!(" {c:>16}");
    }
    t += "\n";
    for (k, _) in material::QUANTITIES {
        let Some(q) = cal.quantities.get(k) else {
            continue;
        };
        let u = q.unit.as_str();
        t += &format!(
            "{:<22} {:>16} {:>22}",
            k,
            show(u, q.measured),
            q.target
                .as_ref()
                .map(|x| show_target(u, x))
                .unwrap_or("-".into())
        );
        for c in &columns {
            t += &format!(
                " {:>16}",
                q.reference
                    .get(c)
                    .map(|x| show_target(u, x))
                    .unwrap_or("-".into())
            );
        }
        t += "\n";
    }
    t
}

fn details(cal: &Calibration) -> String {
    let mut s = String::from("## Density iteration\n\n| round | particle density | bulk density | porosity | coordination (pebble contacts) | (grain contacts) | settled |\n|---|---|---|---|---|---|---|\n");
    for (k, r) in cal.density.rounds.iter().enumerate() {
        s += &format!(
            "| {k} | {:.2} | {:.2} | {:.4} | {:.2} | {:.2} | {} |\n",
            r.particle_density,
            r.bulk_density,
            r.porosity,
            r.coordination,
            r.coordination_grains,
            r.settled
        );
    }
    let o = &cal.oedometer;
    s += &format!(
        "\n## Oedometer\n\nSpecimen {:.4} m high, {} grains. E' per loop: {} MPa; E' = {:.3} MPa (loops 2 on). \
         Global stiffness E'A/L0 = {:.0} N/m = {:.2} kn (the thesis: 0.83 kn).\n\n| stage | stress [Pa] | strain | settled |\n|---|---|---|---|\n",
        o.specimen_height,
        o.grains,
        o.loop_moduli.iter().map(|e| format!("{:.3}", e / 1e6)).collect::<Vec<_>>().join(", "),
        o.confined_modulus / 1e6,
        o.global_stiffness,
        o.global_over_kn
    );
    for p in &o.points {
        s += &format!(
            "| {} | {:.1} | {:.5} | {} |\n",
            p.stage, p.stress, p.strain, p.settled
        );
    }
    for r in std::iter::once(&cal.shear).chain(cal.shear_steel.as_ref()) {
        s += &format!(
            "\n## Shear box ({})\n\nEnvelope of the peak shear stress against the normal stress on the shear plane: phi = {:.2} deg, intercept {:.1} Pa. \
             Secant on the applied (lid's) stress, as BS 1377 and the thesis take it: {:.2} deg (the mean over the tests; {:.2} deg the standard deviation over the samples' seeds of each seed's mean). \
             Servo: the lid's stress (moving mean over 0.5 mm of travel) against its target, and the recorded rows themselves.\n\n\
             | lid stress [Pa] | seed | on the plane [Pa] | peak shear [Pa] | at [mm] | angle on the plane [deg] | secant on the lid's [deg] | servo error (mean / rows) | grains | consolidated |\n|---|---|---|---|---|---|---|---|---|---|\n",
            r.variant, r.friction_angle_deg, r.cohesion, r.secant_angle_deg, r.secant_scatter_deg
        );
        for t in &r.tests {
            s += &format!(
                "| {:.0} | {} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} % / {:.2} % | {} | {} |\n",
                t.normal_stress,
                t.seed,
                t.plane_normal_stress,
                t.peak_shear_stress,
                1e3 * t.peak_displacement,
                t.peak_angle_deg,
                t.nominal_angle_deg,
                100.0 * t.servo_max_error,
                100.0 * t.servo_max_raw_error,
                t.grains,
                t.consolidated
            );
        }
    }
    s += &format!(
        "\n## Angle of repose\n\n{:.2} +/- {:.2} deg over {} heaps.\n\n| seed | angle [deg] | fitted from [m] | to [m] | toe [m] | settled |\n|---|---|---|---|---|---|\n",
        cal.repose.angle_deg,
        cal.repose.scatter_deg,
        cal.repose.heaps.len()
    );
    for h in &cal.repose.heaps {
        s += &format!(
            "| {} | {:.2} | {:.3} | {:.3} | {:.3} | {} |\n",
            h.seed, h.angle_deg, h.fit_from, h.fit_to, h.toe, h.settled
        );
    }
    s
}

fn plots(dir: &Path, cal: &Calibration) -> Result<(), String> {
    let p = dir.join("plots");
    let e = |r: Result<(), crate::plot::PlotError>| r.map_err(|e| e.to_string());
    let o = &cal.oedometer;
    e(line_plot(
        &p.join("oedometer.png"),
        "confined compression: equilibrium of each load and unload step",
        "axial strain",
        "stress [kPa]",
        &[Series {
            label: format!("E' = {:.2} MPa", o.confined_modulus / 1e6),
            points: o
                .points
                .iter()
                .map(|q| (q.strain, q.stress / 1e3))
                .collect(),
            color: palette(0),
        }],
    ))?;
    for r in std::iter::once(&cal.shear).chain(cal.shear_steel.as_ref()) {
        // One curve per normal stress: displacement [mm] against `y` of a curve row.
        let seeded = r.tests.iter().any(|t| t.seed != r.tests[0].seed);
        let per_test = |y: &dyn Fn(&[f64; 4], f64) -> f64| -> Vec<Series> {
            r.tests
                .iter()
                .enumerate()
                .map(|(k, t)| Series {
                    label: if seeded {
                        format!("{:.0} Pa, seed {}", t.normal_stress, t.seed)
                    } else {
                        format!("{:.0} Pa", t.normal_stress)
                    },
                    points: t
                        .curve
                        .iter()
                        .map(|c| (1e3 * c[0], y(c, t.normal_stress)))
                        .collect(),
                    color: palette(k),
                })
                .collect()
        };
        let curves = per_test(&|c, _| c[1]);
        e(line_plot(
            &p.join(format!("shear_{}.png", r.variant)),
            &format!("shear box ({}): shear stress", r.variant),
            "shear displacement [mm]",
            "shear stress [Pa]",
            &curves,
        ))?;
        let servo = per_test(&|c, sigma| c[2] / sigma);
        e(line_plot(
            &p.join(format!("servo_{}.png", r.variant)),
            &format!("shear box ({}): normal stress over its target", r.variant),
            "shear displacement [mm]",
            "sigma / sigma target",
            &servo,
        ))?;
        let smax = r
            .tests
            .iter()
            .map(|t| t.plane_normal_stress)
            .fold(0.0, f64::max);
        let slope = r.friction_angle_deg.to_radians().tan();
        e(line_plot(
            &p.join(format!("envelope_{}.png", r.variant)),
            &format!(
                "Mohr-Coulomb envelope ({}): phi {:.1} deg",
                r.variant, r.friction_angle_deg
            ),
            "normal stress on the shear plane [Pa]",
            "peak shear stress [Pa]",
            &[
                Series {
                    label: "peaks".into(),
                    points: r
                        .tests
                        .iter()
                        .map(|t| (t.plane_normal_stress, t.peak_shear_stress))
                        .collect(),
                    color: palette(0),
                },
                Series {
                    label: "least squares".into(),
                    points: vec![(0.0, r.cohesion), (smax, r.cohesion + slope * smax)],
                    color: palette(1),
                },
            ],
        ))?;
    }
    let mut heaps = Vec::new();
    for (k, h) in cal.repose.heaps.iter().enumerate() {
        heaps.push(Series {
            label: format!("seed {}: {:.1} deg", h.seed, h.angle_deg),
            points: h.surface.iter().map(|s| (s[0], s[1])).collect(),
            color: palette(k),
        });
        heaps.push(Series {
            label: String::new(),
            points: [h.fit_from, h.fit_to]
                .iter()
                .map(|x| (*x, h.line[0] + h.line[1] * x))
                .collect(),
            color: palette(k),
        });
    }
    e(line_plot(
        &p.join("repose.png"),
        "angle of repose: heap surfaces and fitted lines (20-80 % of the run)",
        "x [m]",
        "surface height [m]",
        &heaps,
    ))?;
    e(line_plot(
        &p.join("density.png"),
        "density iteration",
        "round",
        "bulk density [kg/m^3]",
        &[Series {
            label: "bulk density".into(),
            points: cal
                .density
                .rounds
                .iter()
                .enumerate()
                .map(|(k, r)| (k as f64, r.bulk_density))
                .collect(),
            color: palette(0),
        }],
    ))
}
