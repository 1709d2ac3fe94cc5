//! run.h5 (HDF5: the series, the frames, the scenario and the summary), behind the cargo
//! feature `hdf5` (on by default; it links the system's libhdf5). A build without it refuses a
//! scenario that asks for run.h5 (`output.hdf5 = true`, the default) before it runs
//! ([`check_available`]), so that no file a user asked for is silently missing.

use crate::scenario::{self, Scenario};
use crate::CliError;
#[cfg(feature = "hdf5")]
use {
    crate::output::{io_err, Frame},
    std::path::Path,
};

/// Whether this build writes (and `inspect` reads) run.h5.
pub const AVAILABLE: bool = cfg!(feature = "hdf5");

/// Refuses, before anything runs, a scenario that asks for run.h5 from a build without the
/// HDF5 writer (located at `output.hdf5`, exit 2).
pub fn check_available(s: &Scenario, text: &str, file: &str) -> Result<(), CliError> {
    check_writer(s, text, file, AVAILABLE)
}

fn check_writer(s: &Scenario, text: &str, file: &str, available: bool) -> Result<(), CliError> {
    if s.output.hdf5 && !available {
        let key = scenario::root("output").k("hdf5");
        let why = "asks for run.h5 (true is the default), but this build has no HDF5 writer \
                   (the cargo feature `hdf5`, which links libhdf5): set output.hdf5 = false, or \
                   use a build with the feature";
        return Err(CliError::Input(
            scenario::located(file, text, &key, why).to_string(),
        ));
    }
    Ok(())
}

#[cfg(feature = "hdf5")]
/// What run.h5 gets beside the series and frames.
pub struct H5Meta<'a> {
    /// The scenario text.
    pub scenario: &'a str,
    /// Scenario format version.
    pub version: u32,
    /// summary.json text.
    pub summary: &'a str,
    /// The bonds' breaks (scenarios with bonds).
    pub breaks: Option<&'a [granular_core::bond::BondBreak]>,
    /// Per stage: name, type, start step, end step, start time, end time.
    pub stages: Vec<(String, String, u64, u64, f64, f64)>,
}

#[cfg(feature = "hdf5")]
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

#[cfg(feature = "hdf5")]
fn str_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v: hdf5::types::VarLenUnicode = value
        .parse()
        .map_err(|e| hdf5::Error::from(format!("{e:?}")))?;
    loc.new_attr::<hdf5::types::VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&v)
}

#[cfg(feature = "hdf5")]
fn num_attr<T: hdf5::H5Type>(loc: &hdf5::Location, name: &str, value: T) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(())
        .create(name)?
        .write_scalar(&value)
}

#[cfg(feature = "hdf5")]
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

#[cfg(feature = "hdf5")]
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
        if meta.breaks.is_some() {
            dataset(&g, "bond_pebbles", &fr.bond_pebbles, 2)?;
            dataset(&g, "bond_force", &fr.bond_force, 2)?;
            dataset(&g, "bond_moment", &fr.bond_moment, 1)?;
        }
    }
    if let Some(breaks) = meta.breaks {
        // Every break of the run: time, point, mode (0 tension, 1 shear), model (1 parallel,
        // 0 contact), the stable ids of the two bodies and the energy set free.
        let g = f.create_group("bond_breaks")?;
        let time: Vec<f64> = breaks.iter().map(|b| b.time).collect();
        let position: Vec<f64> = breaks
            .iter()
            .flat_map(|b| [b.position.x, b.position.y])
            .collect();
        let mode: Vec<u8> = breaks
            .iter()
            .map(|b| crate::output::break_code(b.mode))
            .collect();
        let parallel: Vec<u8> = breaks.iter().map(|b| u8::from(b.parallel)).collect();
        let bodies: Vec<u64> = breaks.iter().flat_map(|b| b.bodies).collect();
        let energy: Vec<f64> = breaks.iter().map(|b| b.energy).collect();
        dataset(&g, "time", &time, 1)?;
        dataset(&g, "position", &position, 2)?;
        dataset(&g, "mode", &mode, 1)?;
        dataset(&g, "parallel", &parallel, 1)?;
        dataset(&g, "bodies", &bodies, 2)?;
        dataset(&g, "energy", &energy, 1)?;
    }
    // HDF5 buffers its writes: without a flush here a full disk surfaces only when the handles
    // are dropped, where the error is lost (a run.h5 that does not read back, exit 0).
    f.flush()?;
    f.close()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_build_without_the_writer_refuses_a_scenario_that_asks_for_run_h5() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/good/tiny_push.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let s = scenario::parse("tiny_push.toml", &text).unwrap();
        assert!(
            s.output.hdf5,
            "the fixture takes the default, output.hdf5 = true"
        );
        let e = check_writer(&s, &text, "tiny_push.toml", false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("output.hdf5: asks for run.h5 (true is the default), but this build has no HDF5 writer"),
            "{e}"
        );
        assert!(check_writer(&s, &text, "tiny_push.toml", true).is_ok());
        let off = scenario::with_overrides(&text, &["output.hdf5=false".into()]).unwrap();
        let s = scenario::parse("tiny_push.toml", &off).unwrap();
        assert!(check_writer(&s, &off, "tiny_push.toml", false).is_ok());
    }
}
