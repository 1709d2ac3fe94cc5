//! Stored beds (`[bed]`): the state at the end of a stage (a filled and settled bed), written
//! once and started from by every run whose scenario shares what shaped it, so that the 48
//! blade cases of a material fill and settle once, not 48 times.
//!
//! What shaped a bed is its key ([`bed_key`]): the scenario without what only observes or comes
//! later (title, output, compare, analysis, measurements, the stages after the bed's, the
//! blades that enter the bed after it, a constant-depth mode or side friction that starts after
//! it, the thread count), with the backend and precision it ran on. A run from a bed takes the
//! bed's grains, contacts, energy ledger, time and stage logs, and its own scenario's walls: the
//! walls that were in the box by then from the bed (they may have moved), the blades still
//! waiting from its own scenario; a bed with a grain next to a wall that is not in both is
//! refused.
//!
//! The file: the format tag, the header (bincode, with its length: the key, the stage, the wall
//! bodies in the bed, the progress), the engine's checkpoint of the state, and a CRC-32 of
//! everything after the tag. A file of another format version, a damaged one, or one of
//! another key is refused with a message that names it and says how to make it again.

use super::checkpoint::{framed, unframed};
use super::{text_hash, Progress};
use crate::scenario::{BedSpec, Input, OutputSpec, Scenario};
use crate::series::columns;
use crate::Error;
use granular_core::checkpoint;
use granular_core::state::State;
use granular_core::wall::WallSet;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The format tag of a bed file (its version in the last two characters).
pub const BED_MAGIC: &[u8; 8] = b"GRNBED02";

/// Where a run's bed is and what it must match; kept in the progress, so that a run resumed
/// before the bed's stage ended still stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BedPlan {
    /// The bed file (absolute).
    pub path: String,
    /// The key of what shaped it ([`bed_key`]).
    pub key: u64,
    /// The stage whose end state it is.
    pub after: usize,
    /// Where the run stands with it.
    pub status: BedStatus,
}

/// Whether a run still has to store its bed, stored it, or started from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BedStatus {
    /// Stored at the end of the plan's stage (the file did not exist when the run started).
    ToStore,
    /// Stored by this run.
    Stored,
    /// The run started from it.
    Loaded,
}

/// What a bed file holds besides the state.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct BedHeader {
    key: u64,
    after: usize,
    /// The wall bodies in the box by then (all but the blades that enter later).
    walls: Vec<String>,
    progress: Progress,
}

/// The names of the blades that enter the bed after stage `after` (they wait above it until
/// then, and are not part of what shaped it).
fn later_blades(s: &Scenario, after: usize) -> Vec<&str> {
    s.blades
        .iter()
        .filter(|b| {
            b.placed_at
                .as_ref()
                .and_then(|st| s.stages.iter().position(|x| &x.name == st))
                .is_some_and(|i| i > after)
        })
        .map(|b| b.name.as_str())
        .collect()
}

/// The key of what shapes the state at the end of stage `after` of `s` run on `backend` at
/// `precision`: the hash (FNV-1a, stable across builds) of the scenario's JSON without what only
/// observes or comes later.
pub fn bed_key(s: &Scenario, after: usize, backend: &str, precision: &str) -> Result<u64, Error> {
    let mut k = s.clone();
    k.input = Input {
        version: s.input.version,
        title: String::new(),
        description: String::new(),
    };
    k.output = OutputSpec::default();
    (k.compare, k.analysis, k.bed) = (None, None, None);
    k.measurements.clear();
    k.stages.truncate(after + 1);
    let later = later_blades(s, after);
    k.blades.retain(|b| !later.contains(&b.name.as_str()));
    k.simulation.threads = 0;
    // The constant-depth mode and the side friction shape the bed only from their first stage.
    if s.constant_depth
        .as_ref()
        .is_none_or(|c| c.first_stage(s).is_none_or(|i| i > after))
    {
        k.constant_depth = None;
    }
    let from = |st: &Option<String>| {
        st.as_ref()
            .and_then(|n| s.stages.iter().position(|x| &x.name == n))
    };
    if s.side_friction
        .as_ref()
        .is_some_and(|f| from(&f.from_stage).is_some_and(|i| i > after))
    {
        k.side_friction = None;
    }
    let json = serde_json::to_string(&k)
        .map_err(|e| Error::Input(format!("bed: the scenario cannot be keyed: {e}")))?;
    Ok(text_hash(&format!("{backend} {precision} {json}")))
}

/// The plan of a run of `s` (read from `file`) with a `[bed]`.
pub fn plan(
    s: &Scenario,
    spec: &BedSpec,
    file: &str,
    backend: &str,
    precision: &str,
) -> Result<BedPlan, Error> {
    let dir = Path::new(file).parent().unwrap_or(Path::new(""));
    let path = std::path::absolute(dir.join(&spec.file)).map_err(|e| {
        Error::Input(format!(
            "bed.file = \"{}\": not a usable path: {e}",
            spec.file
        ))
    })?;
    let after = s
        .stages
        .iter()
        .position(|x| x.name == spec.after)
        .ok_or_else(|| Error::Input(format!("bed.after = \"{}\" is not a stage", spec.after)))?;
    Ok(BedPlan {
        path: path.display().to_string(),
        key: bed_key(s, after, backend, precision)?,
        after,
        status: BedStatus::ToStore,
    })
}

/// Writes the bed of a run of `s` atomically (its folder created): the state and progress at
/// the end of the plan's stage.
pub fn write_bed(
    s: &Scenario,
    plan: &BedPlan,
    state: &State,
    progress: &Progress,
) -> Result<(), Error> {
    let path = PathBuf::from(&plan.path);
    let fail = |e: String| Error::Run(format!("bed.file {}: cannot store the bed: {e}", plan.path));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    }
    let header = BedHeader {
        key: plan.key,
        after: plan.after,
        walls: {
            let later = later_blades(s, plan.after);
            let names = state.walls.bodies.iter().map(|b| b.name.clone());
            names.filter(|n| !later.contains(&n.as_str())).collect()
        },
        progress: progress.clone(),
    };
    let header = bincode::serialize(&header).map_err(|e| fail(e.to_string()))?;
    let bytes = framed(BED_MAGIC, &header, state).map_err(|e| fail(e.to_string()))?;
    checkpoint::write_atomic(&path, &bytes).map_err(|e| fail(e.to_string()))
}

/// Reads a bed file.
fn read_bed(path: &str) -> Result<(BedHeader, State), Error> {
    let bytes = std::fs::read(path)
        .map_err(|e| Error::Input(format!("bed.file {path}: cannot read the bed: {e}")))?;
    let remake = "delete it, and the next run stores it again";
    if bytes.len() >= 8 && bytes.starts_with(b"GRNBED") && &bytes[..8] != BED_MAGIC {
        return Err(Error::Input(format!(
            "bed.file {path}: a bed of format {} (another granular); this version reads format {}: {remake}",
            String::from_utf8_lossy(&bytes[6..8]),
            String::from_utf8_lossy(&BED_MAGIC[6..8])
        )));
    }
    if bytes.len() < 8 || &bytes[..8] != BED_MAGIC {
        return Err(Error::Input(format!(
            "bed.file {path}: not a granular bed file (expected the tag {}): {remake}",
            String::from_utf8_lossy(BED_MAGIC)
        )));
    }
    let damaged = || {
        Error::Input(format!(
            "bed.file {path}: the bed is damaged (its checksum does not match): {remake}"
        ))
    };
    let (header, state) = unframed(&bytes[8..]).ok_or_else(damaged)?;
    let header: BedHeader = bincode::deserialize(header).map_err(|_| damaged())?;
    Ok((header, state))
}

/// The plan's bed file, refused unless it was made for the plan's key and stage.
fn read_matching_bed(s: &Scenario, plan: &BedPlan) -> Result<(BedHeader, State), Error> {
    let (header, state) = read_bed(&plan.path)?;
    if header.key != plan.key || header.after != plan.after {
        return Err(Error::Input(format!(
            "bed.file {}: the bed was made by a scenario that differs from this one in what \
             shapes it up to stage \"{}\" (simulation, materials, pairs, clumps, walls, particles, \
             side friction, constant depth, those stages, or the blades in the box by then; key \
             {:016x}, this scenario's {:016x}): delete it, or give this scenario its own bed.file",
            plan.path, s.stages[plan.after].name, header.key, plan.key
        )));
    }
    Ok((header, state))
}

/// The progress and state a run of `s` (text `text`, its own initial state `fresh`) starts
/// from when its plan's bed file exists: the bed's, with this scenario's waiting blades.
pub fn start_from_bed(
    s: &Scenario,
    text: &str,
    fresh: &State,
    plan: &BedPlan,
) -> Result<(Progress, State), Error> {
    let (header, mut state) = read_matching_bed(s, plan)?;
    let path = &plan.path;
    graft_walls(&mut state, fresh, &header.walls)
        .map_err(|e| Error::Input(format!("bed.file {path}: {e}")))?;
    let mut p = header.progress;
    p.scenario_hash = text_hash(text);
    p.stage = plan.after + 1;
    p.stage_started = false;
    p.finished = false;
    p.last_ratio = None;
    // The bed's rows where this scenario records the same columns; its frames' files and its
    // analysis samples belong to the run that made it.
    let cols = columns(s, &state);
    if cols != p.columns {
        (p.columns, p.rows) = (cols, Vec::new());
    }
    let o = &s.output;
    p.next_record = (state.step / o.record_every + 1) * o.record_every;
    p.frames.clear();
    p.next_frame = match state.step.checked_div(o.frame_every) {
        Some(q) => {
            p.frames
                .push(crate::frame::frame_of(&state, 0, plan.after + 1));
            (q + 1) * o.frame_every
        }
        None => u64::MAX,
    };
    p.analysis.clear();
    p.bed = Some(BedPlan {
        status: BedStatus::Loaded,
        ..plan.clone()
    });
    p.check_against(s)
        .map_err(|e| Error::Input(format!("bed.file {path}: the bed does not fit: {e}")))?;
    Ok((p, state))
}

/// Gives the bed's `state` the walls of `fresh` (this scenario's), with the bodies that were in
/// the bed (`in_bed`) as the bed left them: they must sit at the same indices with the same
/// elements, and every wall contact of the bed must be with one of them.
fn graft_walls(state: &mut State, fresh: &State, in_bed: &[String]) -> Result<(), String> {
    let bed_walls = &state.walls;
    let mut walls: WallSet = fresh.walls.clone();
    let kept = |name: &str| in_bed.iter().any(|n| n == name);
    for (i, body) in walls.bodies.iter_mut().enumerate() {
        if !kept(&body.name) {
            continue;
        }
        match bed_walls.bodies.get(i) {
            Some(b) if b.name == body.name => *body = b.clone(),
            _ => {
                return Err(format!(
                    "wall \"{}\" is wall body {i} here but not in the bed: list the walls in the \
                     order of the scenario that made it",
                    body.name
                ))
            }
        }
    }
    walls.update_world();
    let is_kept = |e: usize| kept(&walls.bodies[walls.elements[e].body as usize].name);
    for (e, element) in walls.elements.iter().enumerate() {
        if is_kept(e) && bed_walls.elements.get(e) != Some(element) {
            return Err(format!(
                "wall element {e} (of \"{}\") differs from the bed's",
                walls.bodies[element.body as usize].name
            ));
        }
    }
    if let Some(slot) = state.contacts.walls.slots.iter().find(|w| {
        let e = w.element as usize;
        e >= walls.elements.len() || !is_kept(e)
    }) {
        return Err(format!(
            "a grain of the bed is next to wall element {} of a wall that is not in this \
             scenario's box by then",
            slot.element
        ));
    }
    let mut boundary = vec![[0.0; 2]; walls.bodies.len()];
    for (i, w) in state.energy.boundary.iter().enumerate() {
        let name = &bed_walls.bodies[i].name;
        match walls.bodies.iter().position(|b| &b.name == name) {
            Some(j) if kept(name) => boundary[j] = *w,
            _ if *w == [0.0; 2] => {}
            _ => {
                return Err(format!(
                    "wall \"{name}\" did work on the bed but is not in it"
                ))
            }
        }
    }
    let changed = walls != state.walls;
    state.energy.boundary = boundary;
    state.walls = walls;
    // This scenario's waiting blades differ from the maker's: find their neighbours afresh.
    if changed {
        state.contacts.stale = true;
    }
    Ok(())
}

/// What `granular check` says of a scenario's bed: where it is and whether runs start from it
/// (`stored`: the bed [`stored_bed`] read, which refuses one a run would refuse).
pub fn describe_bed(
    s: &Scenario,
    file: &str,
    backend: &str,
    precision: &str,
    stored: Option<&State>,
) -> Result<Option<String>, Error> {
    let Some(spec) = &s.bed else {
        return Ok(None);
    };
    let plan = plan(s, spec, file, backend, precision)?;
    let after = &s.stages[plan.after].name;
    let Some(state) = stored else {
        return Ok(Some(format!(
            "{} (not stored yet: the first run stores it at the end of stage \"{after}\")",
            plan.path
        )));
    };
    Ok(Some(format!(
        "{} (stored: {} bodies at step {}, t = {:.4} s; runs start there, at stage \"{}\")",
        plan.path,
        state.particles.bodies.len(),
        state.step,
        state.time,
        s.stages[plan.after + 1].name
    )))
}

/// The stored bed a run of `s` would start from (the index of the stage it ends, and its
/// state), or None without a `[bed]` or before the first run stores it.
pub fn stored_bed(
    s: &Scenario,
    file: &str,
    backend: &str,
    precision: &str,
) -> Result<Option<(usize, State)>, Error> {
    let Some(spec) = &s.bed else {
        return Ok(None);
    };
    let plan = plan(s, spec, file, backend, precision)?;
    if !Path::new(&plan.path).exists() {
        return Ok(None);
    }
    let (_, state) = read_matching_bed(s, &plan)?;
    Ok(Some((plan.after, state)))
}
