//! The files of a run directory: series.csv, summary.json, run.h5 (HDF5), frames/*.vtp (VTK
//! XML poly data for ParaView) and PNG plots. Every file is written to a temporary name first and
//! renamed into place, so a killed run leaves only complete files.

use crate::plot::{line_plot, palette, Series};
use granular_core::checkpoint::write_atomic;
use granular_core::math::Vec2;
use granular_core::state::State;
use granular_core::wall::Shape;
use std::path::Path;

pub use granular::frame::{frame_of, Frame};

fn io_err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("writing {}: {e}", path.display())
}

/// Writes bytes atomically.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    write_atomic(path, bytes).map_err(|e| e.to_string())
}

/// The top-level files of a run directory (what `run --force` replaces there).
pub const RUN_FILES: [&str; 5] = [
    "summary.json",
    "run.h5",
    "series.csv",
    "checkpoint.bin",
    "scenario.toml",
];

/// Whether `name` in a run directory's `sub` folder is a file a run writes, by the names formed
/// here and in `compare`: frames `particles_NNNNN.vtp`, `walls_NNNNN.vtp`, `particles.pvd`,
/// `walls.pvd`; plots `force_TOOL.png`, `energy.png`, `compare_TOOL.png`.
pub fn is_run_file(sub: &str, name: &str) -> bool {
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(".vtp"))
            .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
    };
    match sub {
        "frames" => {
            numbered("particles_")
                || numbered("walls_")
                || name == "particles.pvd"
                || name == "walls.pvd"
        }
        "plots" => {
            name == "energy.png"
                || (name.ends_with(".png")
                    && (name.starts_with("force_") || name.starts_with("compare_")))
        }
        _ => false,
    }
}

/// Formats a value so that it reads back bitwise (shortest round-trip representation).
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// series.csv: a header row naming every column, one row per record.
pub fn write_csv(path: &Path, columns: &[String], rows: &[Vec<f64>]) -> Result<(), String> {
    let mut s = columns.join(",");
    s.push('\n');
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| num(*v)).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    write_file(path, s.as_bytes())
}

/// What run.h5 gets beside the series and frames.
pub struct H5Meta<'a> {
    /// The scenario text.
    pub scenario: &'a str,
    /// Scenario format version.
    pub version: u32,
    /// summary.json text.
    pub summary: &'a str,
    /// Per stage: name, type, start step, end step, start time, end time.
    pub stages: Vec<(String, String, u64, u64, f64, f64)>,
}

/// Writes run.h5 (atomically).
pub fn write_h5(
    path: &Path,
    meta: &H5Meta,
    columns: &[String],
    rows: &[Vec<f64>],
    frames: &[Frame],
) -> Result<(), String> {
    let tmp = path.with_file_name(format!(".run.h5.tmp{}", std::process::id()));
    let r = write_h5_to(&tmp, meta, columns, rows, frames).map_err(|e| io_err(path, e));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return r;
    }
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

fn str_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v: hdf5::types::VarLenUnicode = value
        .parse()
        .map_err(|e| hdf5::Error::from(format!("{e:?}")))?;
    loc.new_attr::<hdf5::types::VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&v)
}

fn num_attr<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str, value: T) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(())
        .create(name)?
        .write_scalar(&value)
}

fn dataset<T: hdf5::H5Type + Copy>(
    g: &hdf5::Group,
    name: &str,
    data: &[T],
    cols: usize,
) -> hdf5::Result<()> {
    if cols == 1 {
        let ds = g.new_dataset::<T>().shape(data.len()).create(name)?;
        ds.write_raw(data)
    } else {
        let ds = g
            .new_dataset::<T>()
            .shape((data.len() / cols, cols))
            .create(name)?;
        ds.write_raw(data)
    }
}

fn write_h5_to(
    path: &Path,
    meta: &H5Meta,
    columns: &[String],
    rows: &[Vec<f64>],
    frames: &[Frame],
) -> hdf5::Result<()> {
    let f = hdf5::File::create(path)?;
    str_attr(&f, "scenario", meta.scenario)?;
    num_attr(&f, "scenario_version", meta.version)?;
    str_attr(&f, "granular_version", env!("CARGO_PKG_VERSION"))?;
    str_attr(&f, "summary", meta.summary)?;
    let series = f.create_group("series")?;
    str_attr(&series, "columns", &columns.join(","))?;
    for (k, c) in columns.iter().enumerate() {
        let col: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        dataset(&series, c, &col, 1)?;
    }
    let stages = f.create_group("stages")?;
    for (k, s) in meta.stages.iter().enumerate() {
        let g = stages.create_group(&format!("{k:02}_{}", s.0))?;
        str_attr(&g, "name", &s.0)?;
        str_attr(&g, "type", &s.1)?;
        num_attr(&g, "start_step", s.2)?;
        num_attr(&g, "end_step", s.3)?;
        num_attr(&g, "start_time", s.4)?;
        num_attr(&g, "end_time", s.5)?;
    }
    let fg = f.create_group("frames")?;
    for fr in frames {
        let g = fg.create_group(&format!("{:05}", fr.index))?;
        num_attr(&g, "time", fr.time)?;
        num_attr(&g, "step", fr.step)?;
        num_attr(&g, "stage", fr.stage as u64)?;
        dataset(&g, "position", &fr.position, 2)?;
        dataset(&g, "angle", &fr.angle, 1)?;
        dataset(&g, "velocity", &fr.velocity, 2)?;
        dataset(&g, "omega", &fr.omega, 1)?;
        dataset(&g, "radius", &fr.radius, 1)?;
        dataset(&g, "body", &fr.body, 1)?;
        dataset(&g, "body_id", &fr.body_id, 1)?;
        dataset(&g, "material", &fr.material, 1)?;
        dataset(&g, "contact_pebbles", &fr.contact_pebbles, 2)?;
        dataset(&g, "contact_force", &fr.contact_force, 2)?;
        dataset(&g, "contact_point", &fr.contact_point, 2)?;
        dataset(&g, "wall_contact_pebble", &fr.wall_contact_pebble, 1)?;
        dataset(&g, "wall_contact_element", &fr.wall_contact_element, 1)?;
        dataset(&g, "wall_contact_force", &fr.wall_contact_force, 2)?;
        dataset(&g, "wall_contact_point", &fr.wall_contact_point, 2)?;
    }
    // HDF5 buffers its writes: without a flush here a full disk surfaces only when the handles
    // are dropped, where the error is lost (a run.h5 that does not read back, exit 0).
    f.flush()?;
    f.close()
}

fn polydata(
    points: Vec<f64>,
    verts: Option<vtkio::model::VertexNumbers>,
    lines: Option<vtkio::model::VertexNumbers>,
    point_data: Vec<vtkio::model::Attribute>,
    cell_data: Vec<vtkio::model::Attribute>,
) -> vtkio::model::Vtk {
    use vtkio::model::*;
    Vtk {
        version: Version::new((1, 0)),
        title: String::from("granular"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: points.into(),
            verts,
            lines,
            polys: None,
            strips: None,
            data: Attributes {
                point: point_data,
                cell: cell_data,
            },
        }),
    }
}

fn vtk_bytes(vtk: vtkio::model::Vtk, path: &Path) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    vtk.write_xml(&mut out).map_err(|e| io_err(path, e))?;
    Ok(out)
}

/// frames/particles_NNNNN.vtp: one vertex per pebble with radius, body id, material, velocity,
/// angle and angular velocity as point data.
pub fn write_particles_vtp(path: &Path, f: &Frame) -> Result<(), String> {
    use vtkio::model::*;
    let n = f.radius.len();
    let mut pts = Vec::with_capacity(3 * n);
    let mut vel = Vec::with_capacity(3 * n);
    for k in 0..n {
        pts.extend([f.position[2 * k], f.position[2 * k + 1], 0.0]);
        vel.extend([f.velocity[2 * k], f.velocity[2 * k + 1], 0.0]);
    }
    let verts = VertexNumbers::XML {
        connectivity: (0..n as u64).collect(),
        offsets: (1..=n as u64).collect(),
    };
    let scal = |name: &str, v: Vec<f64>| Attribute::scalars(name, 1).with_data(v);
    let data = vec![
        scal("radius", f.radius.clone()),
        Attribute::scalars("body_id", 1).with_data(f.body_id.clone()),
        Attribute::scalars("material", 1).with_data(f.material.clone()),
        Attribute::vectors("velocity").with_data(vel),
        scal("angle", f.angle.clone()),
        scal("omega", f.omega.clone()),
    ];
    let vtk = polydata(pts, Some(verts), None, data, vec![]);
    write_file(path, &vtk_bytes(vtk, path)?)
}

/// frames/walls_NNNNN.vtp: wall elements as poly lines (arcs in 32 pieces), with the wall body
/// index and element index as cell data.
pub fn write_walls_vtp(path: &Path, state: &State) -> Result<(), String> {
    use vtkio::model::*;
    let mut pts: Vec<f64> = Vec::new();
    let mut conn = Vec::new();
    let mut offsets = Vec::new();
    let mut body = Vec::new();
    let mut element = Vec::new();
    let push = |p: Vec2, pts: &mut Vec<f64>, conn: &mut Vec<u64>| {
        conn.push((pts.len() / 3) as u64);
        pts.extend([p.x, p.y, 0.0]);
    };
    for (k, e) in state.walls.elements.iter().enumerate() {
        match e.world {
            Shape::Segment { start, end } => {
                push(start, &mut pts, &mut conn);
                push(end, &mut pts, &mut conn);
            }
            Shape::Arc {
                centre,
                radius,
                start_angle,
                sweep,
                ..
            } => {
                for s in 0..=32 {
                    let a = start_angle + sweep * s as f64 / 32.0;
                    push(
                        centre + radius * Vec2::new(a.cos(), a.sin()),
                        &mut pts,
                        &mut conn,
                    );
                }
            }
        }
        offsets.push(conn.len() as u64);
        body.push(e.body);
        element.push(k as u32);
    }
    let lines = VertexNumbers::XML {
        connectivity: conn,
        offsets,
    };
    let cells = vec![
        Attribute::scalars("wall_body", 1).with_data(body),
        Attribute::scalars("element", 1).with_data(element),
    ];
    let vtk = polydata(pts, None, Some(lines), vec![], cells);
    write_file(path, &vtk_bytes(vtk, path)?)
}

/// frames/*.pvd: the ParaView collection of the frames with their times.
pub fn write_pvd(path: &Path, prefix: &str, frames: &[(usize, f64)]) -> Result<(), String> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n",
    );
    for (k, t) in frames {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:e}\" part=\"0\" file=\"{prefix}_{k:05}.vtp\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_file(path, s.as_bytes())
}

/// plots/force_<tool>.png and plots/energy.png.
pub fn write_plots(
    dir: &Path,
    columns: &[String],
    rows: &[Vec<f64>],
    tools: &[String],
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let col = |name: &str| columns.iter().position(|c| c == name);
    let mut written = Vec::new();
    for tool in tools {
        let (Some(dx), Some(dy), Some(fx), Some(fy)) = (
            col(&format!("{tool}.dx")),
            col(&format!("{tool}.dy")),
            col(&format!("{tool}.fx")),
            col(&format!("{tool}.fy")),
        ) else {
            continue;
        };
        let d = |r: &Vec<f64>| (r[dx] * r[dx] + r[dy] * r[dy]).sqrt();
        let series = vec![
            Series {
                label: "Fx (horizontal)".into(),
                points: rows.iter().map(|r| (d(r) * 1e3, r[fx])).collect(),
                color: palette(0),
            },
            Series {
                label: "Fy (vertical)".into(),
                points: rows.iter().map(|r| (d(r) * 1e3, r[fy])).collect(),
                color: palette(1),
            },
        ];
        let path = dir.join(format!("force_{tool}.png"));
        line_plot(
            &path,
            &format!("Force of {tool} on the material"),
            "displacement of the tool [mm]",
            "force [N]",
            &series,
        )
        .map_err(|e| e.to_string())?;
        written.push(path.display().to_string());
    }
    if let Some(t) = col("time") {
        let terms = [
            "energy.boundary",
            "energy.body",
            "energy.strain",
            "energy.kinetic",
            "energy.friction",
            "energy.damping",
            "energy.residual",
        ];
        let series: Vec<Series> = terms
            .iter()
            .enumerate()
            .filter_map(|(k, name)| {
                col(name).map(|c| Series {
                    label: name.trim_start_matches("energy.").to_string(),
                    points: rows.iter().map(|r| (r[t], r[c])).collect(),
                    color: palette(k),
                })
            })
            .collect();
        if !series.is_empty() && !rows.is_empty() {
            let path = dir.join("energy.png");
            line_plot(&path, "Energy ledger", "time [s]", "energy [J]", &series)
                .map_err(|e| e.to_string())?;
            written.push(path.display().to_string());
        }
    }
    Ok(written)
}
