//! `granular soil ...`: soil-tool force models of the `soil-mech` crate.
//!
//! `granular soil METHOD [--phi DEG --delta DEG --alpha DEG --depth M --width M
//! --density KG_M3 --cohesion PA --adhesion PA --surcharge PA --velocity M_S --heave M
//! --k K] [--json]` with METHOD one of rankine, coulomb, perumpral, logspiral,
//! characteristics, dynamic; `optimum-rake`, `chart`, `slip-lines`.

use crate::plot::{line_plot, palette, PlotError, Series};
use granular::soil::{predict, Model, Prediction, ALPHA_MAX_DEG};
use soil_mech::{
    characteristics_with, dimensionless_force, optimum_rake_angle, CharOptions, Method, SoilError,
    SoilParams,
};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `granular soil`.
#[derive(clap::Args, Debug, Clone)]
pub struct SoilArgs {
    /// What to compute.
    #[command(subcommand)]
    pub cmd: SoilCmd,
}

/// Sub-commands of `granular soil`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum SoilCmd {
    /// Rankine passive state (smooth vertical blade).
    Rankine(ParamArgs),
    /// Coulomb wedge, minimum over the rupture angle.
    Coulomb(ParamArgs),
    /// Perumpral et al. (1983), side wedges, cohesion, adhesion, heave (+ inertia if --velocity).
    Perumpral(ParamArgs),
    /// Ohde's logarithmic spiral.
    Logspiral(ParamArgs),
    /// Method of characteristics (slip-line field).
    Characteristics(ParamArgs),
    /// Coulomb with McKyes' inertial force; Bohatier-Nouguier split for vertical blades.
    Dynamic(ParamArgs),
    /// Rake angle minimising the draft force.
    OptimumRake {
        /// Soil and blade parameters.
        #[command(flatten)]
        p: ParamArgs,
        /// coulomb, perumpral, logspiral or characteristics.
        #[arg(long, default_value = "coulomb")]
        method: String,
    },
    /// Fig. 5.14-style charts: F/(gamma B H^2) versus h/H (PNG per method + CSV).
    Chart {
        /// Soil and blade parameters (alpha: only that angle; depth: swept).
        #[command(flatten)]
        p: ParamArgs,
        /// Blade height H [m].
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.5)]
        blade_height: f64,
        /// Output directory.
        #[arg(long, default_value = "soil-chart")]
        out: PathBuf,
    },
    /// Slip-line field of the method of characteristics (CSV + PNG).
    SlipLines {
        /// Soil and blade parameters.
        #[command(flatten)]
        p: ParamArgs,
        /// Number of eta lines.
        #[arg(long, default_value_t = 30)]
        n: usize,
        /// Output directory.
        #[arg(long, default_value = "soil-slip-lines")]
        out: PathBuf,
    },
}

/// Soil and blade parameters (SI units, angles in degrees).
#[derive(clap::Args, Debug, Clone)]
pub struct ParamArgs {
    /// Internal friction angle [deg].
    #[arg(long, allow_negative_numbers = true, default_value_t = 26.4)]
    pub phi: f64,
    /// Blade-material friction angle [deg] (default: corn on steel, as phi's default is corn's;
    /// a smooth blade is --delta 0).
    #[arg(long, allow_negative_numbers = true, default_value_t = 14.3)]
    pub delta: f64,
    /// Rake angle from the horizontal [deg] (default 90 = vertical; chart: only this angle
    /// instead of 60, 70, 80 and 90; optimum-rake finds it and takes none).
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: Option<f64>,
    /// Immersed depth h [m] (default 0.2; chart sweeps h / H and takes none).
    #[arg(long, allow_negative_numbers = true)]
    pub depth: Option<f64>,
    /// Blade width B [m].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.2)]
    pub width: f64,
    /// Bulk density [kg/m^3].
    #[arg(long, allow_negative_numbers = true, default_value_t = 778.0)]
    pub density: f64,
    /// Cohesion c [Pa].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub cohesion: f64,
    /// Adhesion ca [Pa].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub adhesion: f64,
    /// Surcharge q [Pa].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub surcharge: f64,
    /// Blade speed V [m/s].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub velocity: f64,
    /// Heave G [m] (Perumpral).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub heave: f64,
    /// Lateral coefficient K (Perumpral; default 1 - sin(phi)).
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

impl ParamArgs {
    /// Convert to the library parameter struct.
    pub fn params(&self) -> SoilParams {
        SoilParams {
            phi_deg: self.phi,
            delta_deg: self.delta,
            alpha_deg: self.alpha.unwrap_or(DEFAULT_ALPHA_DEG),
            depth: self.depth.unwrap_or(DEFAULT_DEPTH_M),
            width: self.width,
            density: self.density,
            cohesion: self.cohesion,
            adhesion: self.adhesion,
            surcharge: self.surcharge,
            velocity: self.velocity,
            heave: self.heave,
            k_lateral: self.k,
            gravity: 9.81,
        }
    }
}

/// Error of `granular soil` (one line).
#[derive(Debug, thiserror::Error)]
pub enum SoilCliError {
    /// Model error (bad input or no solution).
    #[error("{0}")]
    Soil(#[from] SoilError),
    /// Plot error.
    #[error("{0}")]
    Plot(#[from] PlotError),
    /// Bad CLI value.
    #[error("{0}")]
    Usage(String),
    /// I/O error.
    #[error("{path}: {err}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        err: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SoilCliError + '_ {
    move |err| SoilCliError::Io {
        path: path.display().to_string(),
        err,
    }
}

fn print_force(got: &Prediction, json: bool) {
    let f = &got.force;
    if json {
        println!("{}", got.to_json());
    } else {
        println!("method: {}", f.method);
        println!("Fx = {:.6} N, Fy = {:.6} N, F = {:.6} N", f.fx, f.fy, f.f);
        println!(
            "Fn = {:.6} N, Fs = {:.6} N, Kp = {:.6}",
            f.fn_normal, f.fs_tangential, f.kp
        );
        if let Some(b) = f.rupture_angle_deg {
            println!("rupture angle = {b:.4} deg");
        }
        println!(
            "application height = {:.6} m above the tip",
            f.application_height
        );
        for (k, v) in &got.extra {
            println!("{k} = {v}");
        }
    }
}

fn method(name: &str) -> Result<Method, SoilCliError> {
    Method::from_name(name).ok_or_else(|| {
        SoilCliError::Usage(format!(
            "unknown method '{name}': expected rankine, coulomb, perumpral, logspiral or characteristics"
        ))
    })
}

fn write_atomic(path: &Path, text: &str) -> Result<(), SoilCliError> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp))?;
    f.write_all(text.as_bytes()).map_err(io_err(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

impl SoilCmd {
    /// The blade and material parameters of the sub-command.
    fn param_args(&self) -> &ParamArgs {
        match self {
            SoilCmd::Rankine(a)
            | SoilCmd::Coulomb(a)
            | SoilCmd::Perumpral(a)
            | SoilCmd::Logspiral(a)
            | SoilCmd::Characteristics(a)
            | SoilCmd::Dynamic(a) => a,
            SoilCmd::OptimumRake { p, .. }
            | SoilCmd::Chart { p, .. }
            | SoilCmd::SlipLines { p, .. } => p,
        }
    }

    /// The force model of the sub-command, if it is one.
    fn model(&self) -> Option<Model> {
        Some(match self {
            SoilCmd::Rankine(_) => Model::Rankine,
            SoilCmd::Coulomb(_) => Model::Coulomb,
            SoilCmd::Perumpral(_) => Model::Perumpral,
            SoilCmd::Logspiral(_) => Model::Logspiral,
            SoilCmd::Characteristics(_) => Model::Characteristics,
            SoilCmd::Dynamic(_) => Model::Dynamic,
            _ => return None,
        })
    }
}

/// The rake angle without --alpha [deg]: a vertical blade.
const DEFAULT_ALPHA_DEG: f64 = 90.0;

/// The immersed depth without --depth [m].
const DEFAULT_DEPTH_M: f64 = 0.2;

/// Run `granular soil ...`.
pub fn run(args: &SoilArgs) -> Result<(), SoilCliError> {
    use serde_json::json;
    // Every value is checked before anything is computed, also those a sweep (chart,
    // optimum-rake) replaces, so that `--alpha 0` or `--phi=NaN` is an error, not 30 s of work.
    args.cmd.param_args().params().validate(ALPHA_MAX_DEG)?;
    match &args.cmd {
        SoilCmd::Rankine(a)
        | SoilCmd::Coulomb(a)
        | SoilCmd::Perumpral(a)
        | SoilCmd::Logspiral(a)
        | SoilCmd::Characteristics(a)
        | SoilCmd::Dynamic(a) => {
            let got = predict(
                args.cmd.model().expect("a force model's command"),
                &a.params(),
            )?;
            if let Some(note) = &got.note {
                eprintln!("note: {note}");
            }
            print_force(&got, a.json)
        }
        SoilCmd::OptimumRake { p, method: name } => {
            // The sweep finds the angle: a given one was listed and silently unused (issue 17).
            if let Some(alpha) = p.alpha {
                return Err(SoilCliError::Usage(format!(
                    "--alpha {alpha} is not used: optimum-rake finds the rake angle itself"
                )));
            }
            let m = method(name)?;
            let (alpha, fx) = optimum_rake_angle(m, &p.params())?;
            // A minimum on the edge of the method's range (the log-spiral's alpha > 45 - phi/2)
            // is no optimum: the draft still falls beyond it (issue 17).
            let below = SoilParams {
                alpha_deg: alpha - 0.05,
                ..p.params()
            };
            let at_edge = m.force(&below).is_err();
            if p.json {
                println!(
                    "{}",
                    json!({"method": m.name(), "alpha_deg": alpha, "Fx": fx, "at_range_edge": at_edge})
                );
            } else {
                println!(
                    "optimum rake angle ({}) = {alpha:.4} deg, Fx = {fx:.6} N",
                    m.name()
                );
            }
            if at_edge {
                eprintln!(
                    "note: {alpha:.4} deg is the edge of the {} method's range: the draft still \
                     falls below it, where the method does not apply",
                    m.name()
                );
            }
        }
        SoilCmd::Chart {
            p,
            blade_height,
            out,
        } => chart(p, *blade_height, out)?,
        SoilCmd::SlipLines { p, n, out } => slip_lines(p, *n, out)?,
    }
    Ok(())
}

fn chart(a: &ParamArgs, hh: f64, out: &Path) -> Result<(), SoilCliError> {
    if !(hh.is_finite() && hh > 0.0) {
        return Err(SoilCliError::Usage(format!(
            "blade height = {hh} m: expected > 0"
        )));
    }
    if let Some(depth) = a.depth {
        return Err(SoilCliError::Usage(format!(
            "--depth {depth} is not used: the chart sweeps h / H from 0.1 to 0.75"
        )));
    }
    // The asked rake angle, or the thesis's four (issue 17: --alpha was silently ignored).
    let angles = match a.alpha {
        Some(alpha) => vec![alpha],
        None => vec![60.0, 70.0, 80.0, 90.0],
    };
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let base = a.params();
    let mut csv = String::from("method,alpha_deg,h_over_H,F_over_gamma_B_H2,Fx_over_gamma_B_H2\n");
    for m in [Method::Coulomb, Method::LogSpiral, Method::Characteristics] {
        let mut series = Vec::new();
        for (i, &alpha) in angles.iter().enumerate() {
            let mut pts = Vec::new();
            for k in 1..=14 {
                let d = 0.05 * k as f64 + 0.05;
                let p = SoilParams {
                    alpha_deg: alpha,
                    depth: d * hh,
                    ..base
                };
                let f = m.force(&p)?;
                let g = p.gamma() * p.width * hh * hh;
                let v = dimensionless_force(m, &p, hh)?;
                csv += &format!("{},{alpha},{d},{v},{}\n", m.name(), f.fx / g);
                pts.push((d, v));
            }
            series.push(Series {
                label: format!("alpha = {alpha} deg"),
                points: pts,
                color: palette(i),
            });
        }
        let title = format!(
            "{}: phi = {} deg, delta = {} deg",
            m.name(),
            base.phi_deg,
            base.delta_deg
        );
        line_plot(
            &out.join(format!("chart_{}.png", m.name())),
            &title,
            "h / H",
            "F / (gamma B H^2)",
            &series,
        )?;
    }
    write_atomic(&out.join("chart.csv"), &csv)?;
    println!("wrote {}", out.display());
    Ok(())
}

fn slip_lines(a: &ParamArgs, n: usize, out: &Path) -> Result<(), SoilCliError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let p = a.params();
    let o = CharOptions {
        n: n.max(2),
        n_fan: (n / 2).max(1),
        keep_field: true,
        ..CharOptions::default()
    };
    let s = characteristics_with(&p, &o)?;
    let mut csv = String::from("family,line,x,y\n");
    let mut series = Vec::new();
    for (fam, lines, col) in [
        ("xi", &s.xi_lines, (31, 119, 180)),
        ("eta", &s.eta_lines, (214, 39, 40)),
    ] {
        for (i, l) in lines.iter().enumerate() {
            for q in l {
                csv += &format!("{fam},{i},{},{}\n", q[0], q[1]);
            }
            series.push(Series {
                label: if i == 0 {
                    format!("{fam} lines")
                } else {
                    String::new()
                },
                points: l.iter().map(|q| (q[0], q[1])).collect(),
                color: col,
            });
        }
    }
    for q in &s.force.rupture_line {
        csv += &format!("rupture,0,{},{}\n", q[0], q[1]);
    }
    let h = p.depth;
    let xt = -h / p.alpha().tan();
    series.push(Series {
        label: "blade".into(),
        points: vec![(0.0, 0.0), (xt, h)],
        color: (0, 0, 0),
    });
    series.push(Series {
        label: "rupture line".into(),
        points: s.force.rupture_line.iter().map(|q| (q[0], q[1])).collect(),
        color: (44, 160, 44),
    });
    write_atomic(&out.join("slip_lines.csv"), &csv)?;
    let title = format!(
        "slip lines ({}): phi {} delta {} alpha {} h {} m, Kp {:.3}",
        s.regime, p.phi_deg, p.delta_deg, p.alpha_deg, h, s.force.kp
    );
    line_plot(
        &out.join("slip_lines.png"),
        &title,
        "x from tip [m]",
        "y from tip [m]",
        &series,
    )?;
    println!("wrote {}", out.display());
    Ok(())
}
