//! `granular check`, `run` and `resume`: the stage loop with records, frames and checkpoints.
//!
//! The run's progress (stage, stage start, record counters, the series and frames so far) is
//! checkpointed beside the engine state, so `resume` continues bitwise: every decision of the loop
//! depends only on the state and the progress, never on wall-clock time or on where the run was
//! interrupted.

use crate::build::{self, build_state};
use crate::output::{self, Frame};
use crate::run_lock::{RunLock, LOCK_FILE};
use crate::scenario::{self, Scenario};
use crate::stepper::Stepper;
use crate::CliError;
use granular_core::backend::{tool_loads_of, Backend};
use granular_core::checkpoint;
use granular_core::measure::{
    average_stress, coordination_number, porosity, unbalanced_force_ratios,
};
use granular_core::state::State;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Set by the Ctrl-C handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

const RUN_MAGIC: &[u8; 8] = b"GRNRUN03";

/// Arguments of `granular check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    file: PathBuf,
    /// Skip the short timing run used for the run-time estimate.
    #[arg(long)]
    no_timing: bool,
}

/// Arguments of `granular run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    file: PathBuf,
    /// Output directory (default: output.dir of the scenario, else runs/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: simulation.threads; 0: one per core; at most 1024).
    #[arg(long, value_parser = threads_parser())]
    threads: Option<usize>,
    /// Backend: cpu or gpu (default: simulation.backend).
    #[arg(long)]
    backend: Option<String>,
    /// GPU precision: f32 or f64 (default: simulation.precision; checked on the CPU backend
    /// too, which always runs f64).
    #[arg(long, value_parser = ["f32", "f64"])]
    precision: Option<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Overwrite a directory that already holds a run.
    #[arg(long)]
    force: bool,
}

/// Arguments of `granular resume`.
#[derive(clap::Args)]
pub struct ResumeArgs {
    /// Run directory.
    dir: PathBuf,
    /// Worker threads (default: simulation.threads; at most 1024).
    #[arg(long, value_parser = threads_parser())]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// One finished (or running) stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageLog {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: String,
    /// First step.
    pub start_step: u64,
    /// Step at its end.
    pub end_step: u64,
    /// Time at its start [s].
    pub start_time: f64,
    /// Time at its end [s].
    pub end_time: f64,
    /// Settle stages: the last unbalanced-force ratio.
    pub ratio: Option<f64>,
    /// Settle stages: whether the ratio was reached (else max_steps ended it).
    pub converged: Option<bool>,
    /// Bodies removed by the stage's `strike_off` at its start.
    pub struck_off: Option<usize>,
}

/// The run's progress, checkpointed with the state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Hash of the scenario text the run was started from.
    pub scenario_hash: u64,
    /// Current stage.
    pub stage: usize,
    /// Whether the current stage's motions were applied.
    pub stage_started: bool,
    /// Finished and current stages.
    pub stages: Vec<StageLog>,
    /// Last settle check of the current stage.
    pub last_ratio: Option<f64>,
    /// Next step with a series row.
    pub next_record: u64,
    /// Next step with a frame (u64::MAX: none).
    pub next_frame: u64,
    /// Series columns.
    pub columns: Vec<String>,
    /// Series rows.
    pub rows: Vec<Vec<f64>>,
    /// Frames so far.
    pub frames: Vec<Frame>,
    /// All stages done.
    pub finished: bool,
    /// Wall-clock seconds of stepping so far (all sessions).
    pub wall_clock_s: f64,
    /// The particle samples kept for the rig analyses (`[analysis]`).
    pub analysis: Vec<crate::analyse::AnalysisSnapshot>,
    /// What the constant-depth mode removed so far.
    pub removed: RemovalLog,
}

impl Progress {
    /// The invariants the stage loop indexes by, against the scenario the run belongs to: a
    /// progress record crafted or damaged past its checksum is refused, not panicked on.
    fn check_against(&self, s: &Scenario) -> Result<(), String> {
        let stages = s.stages.len();
        if self.stage > stages || self.stages.len() > stages {
            return Err(format!(
                "stage {} (with {} logged) of a scenario with {stages} stages",
                self.stage,
                self.stages.len()
            ));
        }
        if let Some(k) = self.rows.iter().position(|r| r.len() != self.columns.len()) {
            return Err(format!(
                "series row {k} has {} values for {} columns",
                self.rows[k].len(),
                self.columns.len()
            ));
        }
        if let Some(f) = self.frames.iter().find(|f| f.stage > stages) {
            return Err(format!("frame {} is of stage {}", f.index, f.stage));
        }
        if let Some(a) = self.analysis.iter().find(|a| a.frame.stage > stages) {
            return Err(format!("an analysis sample is of stage {}", a.frame.stage));
        }
        Ok(())
    }
}

/// The running totals of the constant-depth mode's removals (`[constant_depth]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RemovalLog {
    /// Removals that took something away.
    pub removals: u64,
    /// Bodies removed.
    pub bodies: u64,
    /// Their mass [kg].
    pub mass: f64,
    /// The kinetic and strain energy they took away [J].
    pub energy: f64,
    /// The step of the first removal.
    pub first_step: Option<u64>,
    /// The step of the last removal.
    pub last_step: Option<u64>,
}

fn text_hash(text: &str) -> u64 {
    // FNV-1a: stable across builds and platforms.
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Reads and validates a scenario file.
pub fn load_scenario(file: &Path) -> Result<(Scenario, String), CliError> {
    let bytes = std::fs::read(file).map_err(|e| {
        CliError::Input(format!("{}: cannot read the scenario: {e}", file.display()))
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        // Located at the first byte that is not UTF-8.
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let valid = std::str::from_utf8(valid).unwrap_or_default();
        let line = valid.matches('\n').count() + 1;
        let col = valid.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        CliError::Input(format!(
            "{}:{line}:{col}: the file is not UTF-8 text: expected a TOML file (UTF-8)",
            file.display()
        ))
    })?;
    let name = file.display().to_string();
    let s = scenario::parse(&name, &text).map_err(|e| CliError::Input(e.to_string()))?;
    Ok((s, text))
}

/// Builds the initial state, with build errors located in the file.
pub fn initial_state(s: &Scenario, text: &str, file: &str) -> Result<State, CliError> {
    let state = build_state(s).map_err(|(path, msg)| {
        CliError::Input(scenario::located(file, text, &path, &msg).to_string())
    })?;
    // Preparing the state for stepping checks the time step against the critical estimate.
    let mut probe = granular_core::backend::CpuBackend::new(1)?;
    if let Err(e) = probe.upload(&state) {
        let key = match &e {
            granular_core::error::GranularError::InvalidParameter { name, .. }
                if name == "time_step" =>
            {
                if s.simulation.time_step.is_some() {
                    scenario::root("simulation").k("time_step")
                } else {
                    scenario::root("simulation").k("safety_factor")
                }
            }
            _ => scenario::root("simulation"),
        };
        return Err(CliError::Input(
            scenario::located(file, text, &key, &e.to_string()).to_string(),
        ));
    }
    Ok(state)
}

fn check_backend(name: &str) -> Result<(), CliError> {
    if name != "cpu" && name != "gpu" {
        return Err(CliError::Input(format!(
            "backend = {name} is invalid: expected {}",
            crate::stepper::BACKENDS
        )));
    }
    Ok(())
}

/// The scenario's backend, with the error located at `simulation.backend`.
fn scenario_backend(s: &Scenario, text: &str, file: &str) -> Result<(), CliError> {
    check_backend(&s.simulation.backend).map_err(|e| match e {
        CliError::Input(m) => CliError::Input(
            scenario::located(file, text, &scenario::root("simulation").k("backend"), &m)
                .to_string(),
        ),
        other => other,
    })
}

fn new_backend(sess_backend: &str, threads: usize, precision: &str) -> Result<Stepper, CliError> {
    Stepper::new(sess_backend, threads, precision)
}

/// Bodies whose force-displacement is plotted.
fn tools(s: &Scenario) -> Vec<String> {
    if let Some(t) = &s.output.tools {
        return t.clone();
    }
    let staged = |name: &str| {
        s.stages.iter().any(|st| {
            st.motion.iter().any(|m| {
                m.wall == name && (m.profile.is_some() || m.velocity.is_some_and(|v| v != [0.0; 3]))
            })
        })
    };
    let moves = |v: &Option<[f64; 3]>, p: &Option<Vec<[f64; 4]>>| {
        v.is_some_and(|v| v != [0.0; 3]) || p.is_some()
    };
    s.walls
        .iter()
        .filter(|w| !w.free.is_empty() || moves(&w.velocity, &w.profile) || staged(&w.name))
        .map(|w| w.name.clone())
        .chain(
            s.blades
                .iter()
                .filter(|b| moves(&b.velocity, &b.profile) || staged(&b.name))
                .map(|b| b.name.clone()),
        )
        .chain(
            s.buckets
                .iter()
                .filter(|b| {
                    b.arm != "prescribed" || moves(&b.velocity, &b.profile) || staged(&b.name)
                })
                .map(|b| b.name.clone()),
        )
        .collect()
}

fn columns(s: &Scenario, state: &State) -> Vec<String> {
    let mut c: Vec<String> = ["time", "step", "stage", "dt", "unbalanced_ratio"]
        .iter()
        .map(|x| x.to_string())
        .collect();
    for b in &state.walls.bodies {
        for q in ["fx", "fy", "m", "dx", "dy", "angle"] {
            c.push(format!("{}.{q}", b.name));
        }
    }
    for p in &state.walls.parts {
        let body = &state.walls.bodies[p.body as usize].name;
        for q in ["fx", "fy", "m"] {
            c.push(format!("{body}.{}.{q}", p.name));
        }
    }
    for e in ENERGY_TERMS {
        c.push(format!("energy.{e}"));
    }
    if s.constant_depth.is_some() {
        c.push("removed.bodies".into());
        c.push("removed.mass".into());
    }
    for m in &s.measurements {
        for r in &m.record {
            match r.as_str() {
                "stress" => {
                    for q in ["sxx", "syy", "sxy"] {
                        c.push(format!("{}.{q}", m.name));
                    }
                }
                other => c.push(format!("{}.{other}", m.name)),
            }
        }
    }
    c
}

const ENERGY_TERMS: [&str; 10] = [
    "boundary",
    "applied",
    "body",
    "strain",
    "kinetic",
    "friction",
    "friction_particle_wall",
    "damping",
    "removed",
    "residual",
];

fn energy_values(state: &State) -> [f64; 10] {
    let e = &state.energy;
    [
        e.boundary_total(),
        e.applied,
        e.body,
        e.strain(),
        e.kinetic(),
        e.friction(),
        e.friction_particle_wall,
        e.damping(),
        e.removed,
        e.residual(),
    ]
}

fn row(s: &Scenario, state: &State, stage: usize, removed: &RemovalLog) -> Vec<f64> {
    let ub = unbalanced_force_ratios(state).mean;
    let mut r = vec![
        state.time,
        state.step as f64,
        stage as f64,
        state.dt,
        if ub.is_finite() { ub } else { f64::NAN },
    ];
    for b in tool_loads_of(state) {
        r.extend([
            b.force.x,
            b.force.y,
            b.moment,
            b.displacement.x,
            b.displacement.y,
        ]);
        r.push(
            state
                .walls
                .bodies
                .iter()
                .find(|w| w.name == b.name)
                .map(|w| w.angle)
                .unwrap_or(0.0),
        );
    }
    for p in &state.walls.parts {
        r.extend([p.force.x, p.force.y, p.moment]);
    }
    r.extend(energy_values(state));
    if s.constant_depth.is_some() {
        r.extend([removed.bodies as f64, removed.mass]);
    }
    for m in &s.measurements {
        let region = build::region(m);
        for q in &m.record {
            match q.as_str() {
                "porosity" => r.push(porosity(state, &region)),
                "coordination" => r.push(coordination_number(state, Some(&region)).per_body),
                _ => {
                    let st = average_stress(state, &region);
                    r.extend([st[0][0], st[1][1], st[0][1]]);
                }
            }
        }
    }
    r
}

/// `granular check FILE`.
pub fn check(args: &CheckArgs) -> Result<(), CliError> {
    let (s, text) = load_scenario(&args.file)?;
    let file = args.file.display().to_string();
    scenario_backend(&s, &text, &file)?;
    let state = initial_state(&s, &text, &file)?;
    let mut cpu = new_backend(
        &s.simulation.backend,
        s.simulation.threads,
        &s.simulation.precision,
    )?;
    cpu.upload(&state)
        .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
    let dt = cpu.state().map(|s| s.dt).unwrap_or(0.0);
    let n = state.particles.bodies.len();
    let pebbles = state.particles.pebbles.len();
    println!("{file}: ok (format version {})", s.input.version);
    if !s.input.title.is_empty() {
        // Control characters escaped: a title must not drive the terminal (hostile pass D12).
        let title: String = s
            .input
            .title
            .chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_default().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect();
        println!("  title:      {title}");
    }
    println!(
        "  particles:  {n} bodies ({pebbles} disks) from {} generation request(s), {} material(s), {} clump template(s)",
        s.particles.len(),
        s.materials.len(),
        s.clumps.len()
    );
    for (k, g) in s.particles.iter().enumerate() {
        let shape = g
            .clump
            .as_deref()
            .map_or("disks".to_string(), |c| format!("clumps \"{c}\""));
        println!(
            "              [{k}] {} {shape} of \"{}\" by {}",
            build::grain_count(&s, k),
            g.material,
            g.method
        );
    }
    println!(
        "  walls:      {} bodies, {} parts, {} elements",
        state.walls.bodies.len(),
        state.walls.parts.len(),
        state.walls.elements.len()
    );
    for w in &s.walls {
        let motion = if !w.free.is_empty() {
            format!("dynamic (free {})", w.free.join(", "))
        } else if w.profile.is_some() {
            "piecewise-linear velocity".into()
        } else if let Some(v) = w.velocity {
            format!("velocity {v:?}")
        } else {
            "fixed".into()
        };
        println!("              {}: {motion}", w.name);
    }
    let tool_motion = |v: &Option<[f64; 3]>, p: &Option<Vec<[f64; 4]>>| match (v, p) {
        (_, Some(_)) => "piecewise-linear velocity".to_string(),
        (Some(v), None) => format!("velocity {v:?}"),
        (None, None) => "at rest".to_string(),
    };
    for b in &s.blades {
        println!(
            "              {}: blade H {} m, alpha {} deg, h {} m, tip at ({}, {}); locked arm, {}",
            b.name,
            b.height,
            b.alpha_deg,
            b.depth,
            b.tip_x,
            b.surface_y - b.depth,
            tool_motion(&b.velocity, &b.profile)
        );
    }
    for b in &s.buckets {
        let arm = if b.arm == "prescribed" {
            "prescribed arm".to_string()
        } else {
            format!(
                "free vertical arm, Wb {} N, rig tilt {:.2} deg",
                b.weight.unwrap_or(0.0),
                build::rig_tilt(&s).to_degrees()
            )
        };
        println!(
            "              {}: bucket (Table G.1) arc centre {:?}; {arm}, {}",
            b.name,
            b.arc_centre,
            tool_motion(&b.velocity, &b.profile)
        );
    }
    let kind = match (s.simulation.time_step, s.simulation.safety_factor) {
        (Some(_), _) => "fixed".to_string(),
        (None, f) => format!("automatic, safety factor {}", f.unwrap_or(0.8)),
    };
    println!("  time step:  {dt:.3e} s ({kind})");
    let mut lo = 0u64;
    let mut hi = 0u64;
    for st in &s.stages {
        let (a, b, what) = match st.kind.as_str() {
            "settle" => (
                st.check_every.max(st.min_steps.unwrap_or(0)),
                st.max_steps.unwrap_or(0),
                format!(
                    "settle to ratio {} (at most {} steps)",
                    st.ratio.unwrap_or(0.0),
                    st.max_steps.unwrap_or(0)
                ),
            ),
            _ => {
                let steps = st
                    .steps
                    .unwrap_or_else(|| (st.duration.unwrap_or(0.0) / dt).ceil() as u64);
                let what = match st.duration {
                    Some(d) => format!("run {d} s (~{steps} steps)"),
                    None => format!("run {steps} steps"),
                };
                (steps, steps, what)
            }
        };
        // Saturating: a stage of 10^300 s or two of 2^63 steps wrapped the total (hostile pass D2).
        lo = lo.saturating_add(a);
        hi = hi.saturating_add(b);
        let what = match st.strike_off {
            Some(y) => format!("strike off the bodies above y = {y} m, then {what}"),
            None => what,
        };
        let motions: Vec<String> = st
            .motion
            .iter()
            .map(|m| match m.velocity {
                Some(v) => format!("{} at {v:?}", m.wall),
                None => format!("{} on a profile", m.wall),
            })
            .collect();
        let motions = if motions.is_empty() {
            String::new()
        } else {
            format!("; moves {}", motions.join(", "))
        };
        println!("  stage:      {}: {what}{motions}", st.name);
    }
    println!("  steps:      {lo} to {hi} (settle stages end at equilibrium)");
    if !args.no_timing && n > 0 {
        let t0 = Instant::now();
        let probe = 20u64;
        cpu.step(probe)
            .map_err(|e| CliError::Run(format!("{file}: {e}")))?;
        let per_step = t0.elapsed().as_secs_f64() / probe as f64;
        println!(
            "  run time:   ~{:.0} s to ~{:.0} s on {} ({:.2} ms/step timed on the generated sample; a settled, denser bed with more contacts runs up to a few times slower)",
            per_step * lo as f64,
            per_step * hi as f64,
            cpu.device(),
            per_step * 1e3,
        );
    }
    println!(
        "  output:     series every {} steps, {}, checkpoint every {} steps",
        s.output.record_every,
        if s.output.frame_every > 0 {
            format!("a frame every {} steps", s.output.frame_every)
        } else {
            "a final frame".into()
        },
        s.output.checkpoint_every
    );
    Ok(())
}

struct Session<'a> {
    s: &'a Scenario,
    text: &'a str,
    dir: PathBuf,
    quiet: bool,
    threads: usize,
    backend: String,
    precision: String,
}

fn write_checkpoint(dir: &Path, state: &State, p: &Progress) -> Result<(), CliError> {
    let prog = bincode::serialize(p).map_err(|e| CliError::Run(e.to_string()))?;
    let st = checkpoint::to_bytes(state)?;
    let mut bytes = RUN_MAGIC.to_vec();
    bytes.extend((prog.len() as u64).to_le_bytes());
    bytes.extend(prog);
    bytes.extend(st);
    // The progress is covered too (the state has its own): a damaged file is refused on resume.
    let sum = checkpoint::checksum(&bytes[RUN_MAGIC.len()..]);
    bytes.extend(sum);
    checkpoint::write_atomic(&dir.join("checkpoint.bin"), &bytes)?;
    output::write_csv(&dir.join("series.csv"), &p.columns, &p.rows).map_err(CliError::Run)
}

/// Reads DIR/checkpoint.bin.
pub fn read_checkpoint(dir: &Path) -> Result<(Progress, State), CliError> {
    let path = dir.join("checkpoint.bin");
    let bytes = std::fs::read(&path).map_err(|e| {
        CliError::Input(format!(
            "{}: no checkpoint to resume from: {e}",
            path.display()
        ))
    })?;
    let bad = || CliError::Input(format!("{}: not a granular run checkpoint", path.display()));
    if bytes.starts_with(b"GRNRUN01") || bytes.starts_with(b"GRNRUN02") {
        return Err(CliError::Input(format!(
            "{}: a checkpoint of an older granular (without a checksum): rerun the scenario with --force",
            path.display()
        )));
    }
    if bytes.len() < 8 || &bytes[..8] != RUN_MAGIC {
        return Err(bad());
    }
    let damaged = || {
        CliError::Input(format!(
            "{}: the checkpoint is damaged (its checksum does not match): it cannot be resumed; \
             rerun the scenario with --force",
            path.display()
        ))
    };
    let body = checkpoint::verified(&bytes[8..]).ok_or_else(damaged)?;
    if body.len() < 8 {
        return Err(damaged());
    }
    let n = u64::from_le_bytes(body[..8].try_into().unwrap());
    let n = usize::try_from(n)
        .ok()
        .filter(|&n| n <= body.len() - 8)
        .ok_or_else(damaged)?;
    let p: Progress = bincode::deserialize(&body[8..8 + n]).map_err(|_| damaged())?;
    let st = checkpoint::from_bytes(&body[8 + n..]).map_err(|_| damaged())?;
    Ok((p, st))
}

fn apply_stage_motions(s: &Scenario, stage: usize, state: &mut State) -> Result<(), CliError> {
    let t0 = state.time;
    for m in &s.stages[stage].motion {
        let id = state.walls.body_id(&m.wall)?;
        let b = &mut state.walls.bodies[id as usize];
        b.motion.profile = build::profile(m.velocity, m.profile.as_ref(), t0);
    }
    Ok(())
}

enum StageState {
    Done {
        ratio: Option<f64>,
        converged: Option<bool>,
    },
    /// Steps to the next decision point.
    Steps(u64),
}

fn stage_state(s: &Scenario, p: &Progress, state: &State) -> StageState {
    let st = &s.stages[p.stage];
    let log = p.stages.last().expect("stage started");
    let done = state.step - log.start_step;
    match st.kind.as_str() {
        "settle" => {
            let max = st.max_steps.unwrap_or(0);
            if done > 0 && done % st.check_every == 0 || done >= max {
                let r = p.last_ratio.unwrap_or(f64::INFINITY);
                let converged = r < st.ratio.unwrap_or(0.0) && done >= st.min_steps.unwrap_or(0);
                if converged || done >= max {
                    return StageState::Done {
                        ratio: p.last_ratio,
                        converged: Some(converged),
                    };
                }
            }
            let to_check = st.check_every - done % st.check_every;
            StageState::Steps(to_check.min(max - done))
        }
        _ => match (st.steps, st.duration) {
            (Some(n), _) => {
                if done >= n {
                    StageState::Done {
                        ratio: None,
                        converged: None,
                    }
                } else {
                    StageState::Steps(n - done)
                }
            }
            (None, Some(d)) => {
                let elapsed = state.time - log.start_time;
                let dt = state.dt.max(f64::MIN_POSITIVE);
                if elapsed >= d - 0.5 * dt {
                    StageState::Done {
                        ratio: None,
                        converged: None,
                    }
                } else {
                    StageState::Steps((((d - elapsed) / dt).round() as u64).max(1))
                }
            }
            _ => StageState::Done {
                ratio: None,
                converged: None,
            },
        },
    }
}

fn stage_len(s: &Scenario, stage: usize, dt: f64) -> u64 {
    let st = &s.stages[stage];
    match (st.kind.as_str(), st.steps, st.duration) {
        ("settle", _, _) => st.max_steps.unwrap_or(0),
        (_, Some(n), _) => n,
        (_, None, Some(d)) => (d / dt.max(f64::MIN_POSITIVE)).round() as u64,
        _ => 0,
    }
}

fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::with_draw_target(
        Some(0),
        indicatif::ProgressDrawTarget::stderr_with_hz(4),
    );
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} steps  {msg}  ETA {eta}",
        )
        .expect("template")
        .progress_chars("=> "),
    );
    pb
}

/// The stage loop. Returns Ok(true) when finished, Ok(false) when interrupted.
fn drive(sess: &Session, cpu: &mut Stepper, p: &mut Progress) -> Result<bool, CliError> {
    let s = sess.s;
    let o = &s.output;
    let pb = progress_bar(sess.quiet);
    let mut bar_stage = usize::MAX;
    let started = Instant::now();
    let clock0 = p.wall_clock_s;
    let mut rate_t = Instant::now();
    let mut rate_step = cpu.state().map(|s| s.step).unwrap_or(0);
    let mut rate = 0.0;
    let next_checkpoint = |step: u64| (step / o.checkpoint_every + 1) * o.checkpoint_every;
    loop {
        if p.stage >= s.stages.len() {
            p.finished = true;
            break;
        }
        if !p.stage_started {
            let state = cpu.state_mut().expect("uploaded");
            apply_stage_motions(s, p.stage, state)?;
            let struck_off = match s.stages[p.stage].strike_off {
                Some(level) => {
                    let strike = rig::constant_depth::ConstantDepth {
                        level,
                        x_min: None,
                        x_max: None,
                    };
                    let r = strike.remove_excess(state).map_err(|e| {
                        CliError::Run(format!("stages.{}.strike_off: {e}", s.stages[p.stage].name))
                    })?;
                    if !sess.quiet {
                        eprintln!(
                            "stage {}: struck off {} bodies ({:.3} kg) above y = {level} m",
                            s.stages[p.stage].name, r.bodies, r.mass
                        );
                    }
                    Some(r.bodies)
                }
                None => None,
            };
            p.stages.push(StageLog {
                name: s.stages[p.stage].name.clone(),
                kind: s.stages[p.stage].kind.clone(),
                start_step: state.step,
                end_step: state.step,
                start_time: state.time,
                end_time: state.time,
                ratio: None,
                converged: None,
                struck_off,
            });
            p.stage_started = true;
            p.last_ratio = None;
            crate::analyse::capture(s, state, p.stage, &mut p.analysis, true);
        }
        let state = cpu.state().expect("uploaded");
        let todo = match stage_state(s, p, state) {
            StageState::Done { ratio, converged } => {
                let log = p.stages.last_mut().unwrap();
                log.end_step = state.step;
                log.end_time = state.time;
                log.ratio = ratio;
                log.converged = converged;
                if !sess.quiet {
                    let extra = match (ratio, converged) {
                        (Some(r), Some(true)) => format!(", settled (ratio {r:.2e})"),
                        (Some(r), _) => format!(", NOT settled at max_steps (ratio {r:.2e})"),
                        _ => String::new(),
                    };
                    pb.suspend(|| {
                        eprintln!(
                            "stage {}: {} steps, t = {:.4} s{extra}",
                            log.name,
                            log.end_step - log.start_step,
                            log.end_time
                        )
                    });
                }
                p.stage += 1;
                p.stage_started = false;
                continue;
            }
            StageState::Steps(n) => n,
        };
        if bar_stage != p.stage {
            bar_stage = p.stage;
            pb.set_prefix(s.stages[p.stage].name.clone());
            pb.set_length(stage_len(s, p.stage, state.dt));
            pb.set_position(state.step - p.stages.last().unwrap().start_step);
            pb.reset_eta();
        }
        let step = state.step;
        let mut chunk = todo
            .min(p.next_record - step)
            .min(next_checkpoint(step) - step);
        if p.next_frame != u64::MAX {
            chunk = chunk.min(p.next_frame - step);
        }
        if let Some(cd) = &s.constant_depth {
            if cd.first_stage(s).is_some_and(|first| first <= p.stage) {
                let step = cpu.state().expect("uploaded").step;
                if step.is_multiple_of(cd.every) {
                    remove_excess(s, cd, cpu, &mut p.removed)?;
                }
                chunk = chunk.min(cd.every - step % cd.every);
            }
        }
        let side = s.side_friction.as_ref().filter(|sf| {
            sf.from_stage.as_ref().is_none_or(|st| {
                s.stages.iter().position(|x| &x.name == st).unwrap_or(0) <= p.stage
            })
        });
        if let Some(sf) = side {
            let state = cpu.state_mut().expect("uploaded");
            if state.step.is_multiple_of(sf.update_every) {
                apply_side_friction(sf, state)?;
            }
            chunk = chunk.min(sf.update_every - state.step % sf.update_every);
        }
        let chunk = chunk.max(1);
        cpu.step(chunk).map_err(|e| CliError::Run(e.to_string()))?;
        let state = cpu.state().expect("uploaded");
        let step = state.step;
        let st = &s.stages[p.stage];
        if st.kind == "settle" {
            let done = step - p.stages.last().unwrap().start_step;
            if done % st.check_every == 0 || done >= st.max_steps.unwrap_or(0) {
                p.last_ratio = Some(unbalanced_force_ratios(state).mean);
            }
        }
        if step >= p.next_record {
            p.rows.push(row(s, state, p.stage, &p.removed));
            p.next_record = (step / o.record_every + 1) * o.record_every;
            crate::analyse::capture(s, state, p.stage, &mut p.analysis, false);
        }
        if p.next_frame != u64::MAX && step >= p.next_frame {
            save_frame(sess, state, p)?;
            p.next_frame = (step / o.frame_every + 1) * o.frame_every;
        }
        let dt_wall = rate_t.elapsed().as_secs_f64();
        if dt_wall > 0.5 {
            rate = (step - rate_step) as f64 / dt_wall;
            rate_t = Instant::now();
            rate_step = step;
        }
        pb.set_position(step - p.stages.last().unwrap().start_step);
        pb.set_message(format!("t = {:.4} s, {:.0} steps/s", state.time, rate));
        let interrupted = INTERRUPTED.load(Ordering::SeqCst);
        if step % o.checkpoint_every == 0 || interrupted {
            p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
            write_checkpoint(&sess.dir, state, p)?;
        }
        if interrupted {
            pb.finish_and_clear();
            return Ok(false);
        }
    }
    pb.finish_and_clear();
    p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
    Ok(true)
}

/// The constant-depth mode: removes the bodies above the level (only touching the backend's
/// state when there are some, so that a GPU run re-uploads only then).
fn remove_excess(
    s: &Scenario,
    cd: &crate::scenario::ConstantDepthSpec,
    cpu: &mut Stepper,
    log: &mut RemovalLog,
) -> Result<(), CliError> {
    let rule = cd.rule(s);
    let state = cpu.state().expect("uploaded");
    let flags = rule.excess(state);
    if !flags.contains(&true) {
        return Ok(());
    }
    let state = cpu.state_mut().expect("uploaded");
    let r = state
        .remove_bodies(&flags)
        .map_err(|e| CliError::Run(format!("constant_depth: {e}")))?;
    log.removals += 1;
    log.bodies += r.bodies as u64;
    log.mass += r.mass;
    log.energy += r.energy;
    log.first_step.get_or_insert(state.step);
    log.last_step = Some(state.step);
    Ok(())
}

/// Sets the side-panel friction of `[side_friction]` as the bodies' applied loads.
fn apply_side_friction(
    sf: &crate::scenario::SideFrictionSpec,
    state: &mut State,
) -> Result<(), CliError> {
    use rig::side_friction::{SidePanelFriction, VerticalStress};
    let b = &state.particles.bodies;
    if b.is_empty() {
        return Ok(());
    }
    let model = SidePanelFriction {
        friction_deg: sf.glass_friction_deg,
        lateral_ratio: sf.lateral_ratio,
        thickness: match state.params.mass_model {
            granular_core::body::MassModel::Disk { thickness } => thickness,
            granular_core::body::MassModel::Sphere => 1.0,
        },
        solid_fraction: sf.solid_fraction,
        velocity_scale: sf.velocity_scale,
    };
    let source = match sf.vertical_stress.as_str() {
        "overburden" => VerticalStress::Overburden {
            column_width: sf.column_width,
        },
        "measured" => {
            let p = &state.particles.pebbles;
            let (mut lo, mut hi) = (
                granular_core::math::Vec2::repeat(f64::INFINITY),
                granular_core::math::Vec2::repeat(f64::NEG_INFINITY),
            );
            for k in 0..p.len() {
                let r = granular_core::math::Vec2::repeat(p.radius[k]);
                lo = lo.inf(&(p.pos[k] - r));
                hi = hi.sup(&(p.pos[k] + r));
            }
            let n = |a: f64, b: f64| (((b - a) / sf.column_width).ceil() as usize).max(1);
            VerticalStress::Measured {
                lo,
                hi,
                nx: n(lo.x, hi.x),
                ny: n(lo.y, hi.y),
            }
        }
        _ => VerticalStress::Janssen {
            column_width: sf.column_width,
        },
    };
    rig::side_friction::apply_side_friction(state, &model, &source)
        .map_err(|e| CliError::Run(format!("side_friction: {e}")))?;
    Ok(())
}

fn save_frame(sess: &Session, state: &State, p: &mut Progress) -> Result<(), CliError> {
    let index = p.frames.len();
    let f = output::frame_of(state, index, p.stage);
    if sess.s.output.vtk {
        let dir = sess.dir.join("frames");
        std::fs::create_dir_all(&dir)
            .map_err(|e| CliError::Run(format!("{}: {e}", dir.display())))?;
        output::write_particles_vtp(&dir.join(format!("particles_{index:05}.vtp")), &f)
            .map_err(CliError::Run)?;
        output::write_walls_vtp(&dir.join(format!("walls_{index:05}.vtp")), state)
            .map_err(CliError::Run)?;
    }
    p.frames.push(f);
    Ok(())
}

fn finish(sess: &Session, cpu: &mut Stepper, p: &mut Progress) -> Result<(), CliError> {
    let s = sess.s;
    let state = cpu.state().expect("uploaded").clone();
    // The final row and frame, unless the last record already was at this step.
    if p.rows.last().is_none_or(|r| r[1] != state.step as f64) {
        p.rows.push(row(s, &state, s.stages.len() - 1, &p.removed));
    }
    if p.frames.last().is_none_or(|f| f.step != state.step) {
        save_frame(sess, &state, p)?;
    }
    write_checkpoint(&sess.dir, &state, p)?;
    let particles = state.particles.bodies.len();
    let steps = state.step;
    let e = &state.energy;
    let summary = serde_json::json!({
        "scenario": s.input.title,
        "scenario_version": s.input.version,
        "complete": true,
        "particles": particles,
        "pebbles": state.particles.pebbles.len(),
        "steps": steps,
        "simulated_time_s": state.time,
        "time_step_s": state.dt,
        "wall_clock_s": p.wall_clock_s,
        "particle_steps_per_s": if p.wall_clock_s > 0.0 { particles as f64 * steps as f64 / p.wall_clock_s } else { 0.0 },
        "backend": cpu.name(),
        "device": cpu.device(),
        "threads": cpu.threads(),
        "state_hash": format!("{:016x}", state.state_hash()),
        "rows": p.rows.len(),
        "frames": p.frames.len(),
        "stages": p.stages,
        "energy": {
            "boundary": e.boundary_total(),
            "body": e.body,
            "strain": e.strain(),
            "kinetic": e.kinetic(),
            "friction": e.friction(),
            "friction_particle_wall": e.friction_particle_wall,
            "damping": e.damping(),
            "removed": e.removed,
            "residual": e.residual(),
        },
        "constant_depth": s.constant_depth.as_ref().map(|cd| serde_json::json!({
            "level_m": cd.rule(s).level,
            "every": cd.every,
            "removals": p.removed.removals,
            "bodies_removed": p.removed.bodies,
            "mass_removed_kg": p.removed.mass,
            "energy_removed_j": p.removed.energy,
            "first_step": p.removed.first_step,
            "last_step": p.removed.last_step,
        })),
        "tools": tool_loads_of(&state).iter().map(|b| serde_json::json!({
            "name": b.name,
            "force": [b.force.x, b.force.y],
            "moment": b.moment,
            "displacement": [b.displacement.x, b.displacement.y],
        })).collect::<Vec<_>>(),
    });
    // summary.json is written last (below): its `complete: true` says that every other file
    // of the run is written; run.h5 carries this text as its `summary` attribute.
    let mut summary_value = summary;
    let summary = serde_json::to_string_pretty(&summary_value).unwrap();
    if s.output.vtk {
        let frames: Vec<(usize, f64)> = p.frames.iter().map(|f| (f.index, f.time)).collect();
        let dir = sess.dir.join("frames");
        output::write_pvd(&dir.join("particles.pvd"), "particles", &frames)
            .map_err(CliError::Run)?;
        output::write_pvd(&dir.join("walls.pvd"), "walls", &frames).map_err(CliError::Run)?;
    }
    if s.output.hdf5 {
        let meta = output::H5Meta {
            scenario: sess.text,
            version: s.input.version,
            summary: &summary,
            stages: p
                .stages
                .iter()
                .map(|l| {
                    (
                        l.name.clone(),
                        l.kind.clone(),
                        l.start_step,
                        l.end_step,
                        l.start_time,
                        l.end_time,
                    )
                })
                .collect(),
        };
        output::write_h5(
            &sess.dir.join("run.h5"),
            &meta,
            &p.columns,
            &p.rows,
            &p.frames,
        )
        .map_err(CliError::Run)?;
    }
    let mut plots = Vec::new();
    if s.output.plots {
        plots = output::write_plots(&sess.dir.join("plots"), &p.columns, &p.rows, &tools(s))
            .map_err(CliError::Run)?;
    }
    let analysis = crate::analyse::write_all(
        &sess.dir,
        &crate::analyse::Inputs {
            s,
            columns: &p.columns,
            rows: &p.rows,
            snapshots: &p.analysis,
            state: &state,
        },
    )
    .map_err(|e| CliError::Run(format!("analysis: {e}")))?;
    if let Some(a) = &analysis {
        summary_value["analysis"] = a.clone();
    }
    let summary_text = serde_json::to_string_pretty(&summary_value).unwrap();
    output::write_file(&sess.dir.join("summary.json"), summary_text.as_bytes())
        .map_err(CliError::Run)?;
    if !sess.quiet {
        eprintln!(
            "done: {particles} particles, {steps} steps, t = {:.4} s in {:.1} s ({:.3e} particle-steps/s)",
            state.time,
            p.wall_clock_s,
            particles as f64 * steps as f64 / p.wall_clock_s.max(1e-9)
        );
        eprintln!("results in {}", sess.dir.display());
        for pl in plots {
            eprintln!("  {pl}");
        }
    }
    Ok(())
}

/// `--threads`: 0 (one per core) to `scenario::MAX_THREADS`, refused by clap (exit 2) beyond.
pub fn threads_parser() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(0..=scenario::MAX_THREADS as u64)
}

fn install_ctrlc() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    });
}

fn execute(sess: &Session, state: State, mut p: Progress) -> Result<(), CliError> {
    let mut cpu = new_backend(&sess.backend, sess.threads, &sess.precision)?;
    cpu.upload(&state)
        .map_err(|e| CliError::Run(e.to_string()))?;
    install_ctrlc();
    if !p.finished && !drive(sess, &mut cpu, &mut p)? {
        return Err(CliError::Run(format!(
            "interrupted at step {}: checkpoint written; continue with `granular resume {}`",
            cpu.state().map(|s| s.step).unwrap_or(0),
            sess.dir.display()
        )));
    }
    finish(sess, &mut cpu, &mut p)
}

/// `granular run FILE`.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let (s, text) = load_scenario(&args.file)?;
    let file = args.file.display().to_string();
    match &args.backend {
        Some(b) => check_backend(b)?,
        None => scenario_backend(&s, &text, &file)?,
    }
    let backend = args
        .backend
        .clone()
        .unwrap_or_else(|| s.simulation.backend.clone());
    let precision = args
        .precision
        .clone()
        .unwrap_or_else(|| s.simulation.precision.clone());
    let dir = args
        .out
        .clone()
        .or_else(|| s.output.dir.as_ref().map(PathBuf::from))
        .unwrap_or_else(|| {
            let stem = args
                .file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            PathBuf::from("runs").join(stem)
        });
    // "File exists (os error 17)" said nothing of what was wrong (hostile pass D17).
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Input(format!(
            "--out {} is invalid: it exists and is not a directory",
            dir.display()
        )));
    }
    if dir.join("checkpoint.bin").exists() && !args.force {
        return Err(CliError::Input(format!(
            "{} already holds a run: continue it with `granular resume {}`, or pass --force to start over",
            dir.display(),
            dir.display()
        )));
    }
    if !args.force && holds_anything(&dir) {
        return Err(CliError::Input(format!(
            "{} is not empty and holds no run: choose another --out, or pass --force (which \
             replaces only the files a run writes)",
            dir.display()
        )));
    }
    let state = initial_state(&s, &text, &file)?;
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Run(format!("{}: {e}", dir.display())))?;
    // Held until the run returns: a second run into this directory is refused meanwhile.
    let _lock = RunLock::acquire(&dir, args.quiet)?;
    remove_run_files(&dir);
    output::write_file(&dir.join("scenario.toml"), text.as_bytes()).map_err(CliError::Run)?;
    let threads = args.threads.unwrap_or(s.simulation.threads);
    let p = Progress {
        scenario_hash: text_hash(&text),
        stage: 0,
        stage_started: false,
        stages: Vec::new(),
        last_ratio: None,
        next_record: s.output.record_every,
        next_frame: if s.output.frame_every > 0 {
            s.output.frame_every
        } else {
            u64::MAX
        },
        columns: columns(&s, &state),
        rows: Vec::new(),
        frames: Vec::new(),
        finished: false,
        wall_clock_s: 0.0,
        analysis: Vec::new(),
        removed: RemovalLog::default(),
    };
    let sess = Session {
        s: &s,
        text: &text,
        dir,
        quiet: args.quiet,
        threads,
        backend,
        precision,
    };
    // Frame 0: the generated sample.
    let mut p = p;
    if s.output.frame_every > 0 {
        save_frame(&sess, &state, &mut p)?;
    }
    // A checkpoint at step 0: a run killed before its first periodic checkpoint can resume.
    write_checkpoint(&sess.dir, &state, &p)?;
    execute(&sess, state, p)
}

/// Whether `dir` exists and holds any entry but a run's lock.
fn holds_anything(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|rd| rd.flatten().any(|e| e.file_name() != LOCK_FILE))
}

/// Removes the files an earlier run wrote into `dir` (`--force`), and nothing else: the run's
/// top-level files, its frames and plots (`output::is_run_file`) and the analysis files its
/// `analysis/summary.json` lists. A user's own files there (a figure, notes, photos) stay.
fn remove_run_files(dir: &Path) {
    let analysis = dir.join("analysis").join("summary.json");
    if let Some(listed) = std::fs::read_to_string(&analysis)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    {
        for f in listed["files"].as_array().into_iter().flatten() {
            // Only plain names under analysis/: a damaged list must not reach outside.
            if let Some(name) = f.as_str().and_then(|f| f.strip_prefix("analysis/")) {
                if !name.contains('/') && !name.contains("..") {
                    let _ = std::fs::remove_file(dir.join("analysis").join(name));
                }
            }
        }
        let _ = std::fs::remove_file(&analysis);
    }
    for name in output::RUN_FILES {
        let _ = std::fs::remove_file(dir.join(name));
    }
    for sub in ["frames", "plots"] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            if output::is_run_file(sub, &e.file_name().to_string_lossy()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    remove_stale_temporaries(dir);
}

/// Removes the temporary files a killed run may have left mid-write (`*.tmp*`, `.*.tmp*`).
fn remove_stale_temporaries(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("frames"), dir.join("plots")] {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().contains(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// `granular resume DIR`.
pub fn resume(args: &ResumeArgs) -> Result<(), CliError> {
    let file = args.dir.join("scenario.toml");
    let (s, text) = load_scenario(&file)?;
    let _lock = RunLock::acquire(&args.dir, args.quiet)?;
    let (p, state) = read_checkpoint(&args.dir)?;
    remove_stale_temporaries(&args.dir);
    if p.scenario_hash != text_hash(&text) {
        return Err(CliError::Input(format!(
            "{}: the scenario differs from the one the checkpoint was written with",
            file.display()
        )));
    }
    p.check_against(&s).map_err(|e| {
        CliError::Input(format!(
            "{}: the checkpoint is damaged ({e}): it cannot be resumed; rerun the scenario with --force",
            args.dir.join("checkpoint.bin").display()
        ))
    })?;
    let sess = Session {
        s: &s,
        text: &text,
        dir: args.dir.clone(),
        quiet: args.quiet,
        threads: args.threads.unwrap_or(s.simulation.threads),
        backend: s.simulation.backend.clone(),
        precision: s.simulation.precision.clone(),
    };
    if !args.quiet {
        eprintln!(
            "resuming {} at step {} (stage {} of {})",
            args.dir.display(),
            state.step,
            (p.stage + 1).min(s.stages.len()),
            s.stages.len()
        );
    }
    execute(&sess, state, p)
}
