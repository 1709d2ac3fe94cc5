//! The thesis's claims about its materials (Table 4.1, Sec. 4.3-4.4), held against the
//! calibration lab's reports: `RESULTS/calibration/<stem>/calibration.json` of
//! `granular calibrate materials/<stem>.toml --out RESULTS/calibration/<stem>`.
//!
//! The thesis's simulated corn and wheat as they are (`corn`, `wheat`) against Table 4.1's
//! simulated column, within the bars of issue 19 (2 deg, 25 %, the stated bands, the thesis's
//! repose scatter); the calibrated ones (`corn_calibrated`, `wheat_calibrated`) against the
//! experimental column, within issue 19's calibration tolerances.

use super::stored::{json, number_at};
use super::{Claim, Expect, Sources, Spec};
use std::path::Path;

/// One material report and the column of Table 4.1 it is held against.
struct Column {
    stem: &'static str,
    group: &'static str,
    /// (quantity of calibration.json, what, thesis, check, whose tolerance, unit, scale to the
    /// thesis's unit).
    rows: Vec<Row>,
}

type Row = (
    &'static str,
    &'static str,
    Expect,
    &'static str,
    &'static str,
    f64,
);

const SIM: &str = "issue 19's bar for a miss";
const SCATTER: &str = "the thesis's scatter";
const BAND: &str = "Sec. 4.3's band";
const ITERATION: &str = "the thesis's density iteration";
const CALIBRATED: &str = "issue 19's calibration tolerance";

/// The quantities of Table 4.1's two columns: calibration.json's name, what, unit, the scale to
/// the thesis's unit.
const QUANTITIES: [(&str, &str, &str, f64); 5] = [
    (
        "friction_angle_secant",
        "internal friction angle (peak shear over the applied stress)",
        "deg",
        1.0,
    ),
    ("repose_angle", "angle of repose", "deg", 1.0),
    (
        "confined_modulus",
        "confined modulus E' (loops 2-3, 10-80 kPa)",
        "MPa",
        1e-6,
    ),
    (
        "bulk_density",
        "bulk density after the density iteration",
        "kg/m^3",
        1.0,
    ),
    (
        "wall_friction_angle",
        "material-steel friction angle (shear box on a steel plate)",
        "deg",
        1.0,
    ),
];

/// The rows of a column: the thesis's values of [`QUANTITIES`] with their checks.
fn rows(expects: [(Expect, &'static str); 5]) -> Vec<Row> {
    QUANTITIES
        .iter()
        .zip(expects)
        .map(|(&(key, what, unit, scale), (expect, whose))| (key, what, expect, whose, unit, scale))
        .collect()
}

/// Table 4.1's simulated column, and Sec. 4.3's packing bands.
fn simulated(phi: f64, repose: f64, modulus: f64, bulk: f64, steel: f64) -> Vec<Row> {
    let mut r = rows([
        (Expect::Near(phi, 2.0), SIM),
        (Expect::Near(repose, 1.0), SCATTER),
        (Expect::Relative(modulus, 0.25), SIM),
        (Expect::Near(bulk, 0.1), ITERATION),
        (Expect::Near(steel, 2.0), SIM),
    ]);
    for (key, what, band) in [
        ("coordination", "coordination number", [5.7, 6.2]),
        ("porosity", "2D porosity (Eq. 4.8)", [0.160, 0.195]),
    ] {
        r.push((key, what, Expect::Band(band), BAND, "1", 1.0));
    }
    r
}

/// Table 4.1's experimental column.
fn calibrated(phi: f64, repose: f64, modulus: f64, bulk: f64, steel: f64) -> Vec<Row> {
    rows([
        (Expect::Near(phi, 1.0), CALIBRATED),
        (Expect::Near(repose, 2.0), CALIBRATED),
        (Expect::Relative(modulus, 0.15), CALIBRATED),
        (Expect::Near(bulk, 0.1), CALIBRATED),
        (Expect::Near(steel, 1.0), CALIBRATED),
    ])
}

fn columns() -> Vec<Column> {
    vec![
        Column {
            stem: "corn",
            group: "Table 4.1, corn, simulated: the thesis's parameters measured here",
            rows: simulated(23.6, 28.0, 2.05, 778.0, 14.3),
        },
        Column {
            stem: "wheat",
            group: "Table 4.1, wheat, simulated: the thesis's parameters measured here",
            rows: simulated(23.4, 24.0, 1.52, 703.0, 15.8),
        },
        Column {
            stem: "corn_calibrated",
            group: "Table 4.1, corn, experiment: the corn calibrated here",
            rows: calibrated(26.4, 27.0, 3.07, 778.0, 14.3),
        },
        Column {
            stem: "wheat_calibrated",
            group: "Table 4.1, wheat, experiment: the wheat calibrated here",
            rows: calibrated(23.0, 25.0, 1.60, 703.0, 15.8),
        },
    ]
}

/// The calibration report of `stem` under the results directory.
pub fn report_dir(src: &Sources, stem: &str) -> std::path::PathBuf {
    src.results.join("calibration").join(stem)
}

/// Whether the report in `dir` was made from the shipped material file `stem`: its report.md
/// holds the file's text (`granular calibrate` writes it there).
fn same_material(src: &Sources, stem: &str, dir: &Path) -> Result<(), String> {
    let file = src.materials.join(format!("{stem}.toml"));
    let text = std::fs::read_to_string(&file).map_err(|e| {
        format!(
            "{}: {e}: the material file is needed to check the report",
            file.display()
        )
    })?;
    let report = dir.join("report.md");
    let md = std::fs::read_to_string(&report).map_err(|e| format!("{}: {e}", report.display()))?;
    if md.contains(&text) {
        Ok(())
    } else {
        Err(format!(
            "{} was made from another material file than {}: granular calibrate {} --out {} --force",
            dir.display(),
            file.display(),
            file.display(),
            dir.display()
        ))
    }
}

/// The claims.
pub fn claims(src: &Sources) -> Vec<Claim> {
    let mut out = Vec::new();
    for col in columns() {
        let dir = report_dir(src, col.stem);
        let file = dir.join("calibration.json");
        let make = format!(
            "no {}: granular calibrate {} --out {}",
            file.display(),
            src.materials.join(format!("{}.toml", col.stem)).display(),
            dir.display()
        );
        let report = if file.is_file() {
            same_material(src, col.stem, &dir).and_then(|()| json(&file))
        } else {
            Err(make)
        };
        for (key, what, expect, whose, unit, scale) in &col.rows {
            let m = report.clone().and_then(|v| {
                let x = number_at(&v, &format!("quantities/{key}/measured"), &file)?;
                Ok((x * scale, format!("{}: {key}", file.display())))
            });
            out.push(
                Spec::new(col.group, *what, "Table 4.1, Sec. 4.3", *expect, unit)
                    .tolerance_of(whose)
                    .judge(m),
            );
        }
        if col.stem == "corn" || col.stem == "wheat" {
            let m = report.clone().and_then(|v| {
                let x = number_at(&v, "oedometer/global_over_kn", &file)?;
                Ok((x, format!("{}: oedometer.global_over_kn", file.display())))
            });
            out.push(
                Spec::new(
                    col.group,
                    "the oedometer's global stiffness E' A / L over kn",
                    "Sec. 4.4",
                    Expect::Relative(0.83, 0.25),
                    "1",
                )
                .tolerance_of(SIM)
                .judge(m),
            );
        }
    }
    out
}
