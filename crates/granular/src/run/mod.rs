//! A step-wise run of a scenario: [`Run::new`] builds the state (errors located in the file),
//! [`Run::advance`] steps through the stages (strike-offs, motions, settle checks, the
//! constant-depth mode, side friction) and tells an [`Observer`] of stage starts and ends,
//! steps, frames and due checkpoints; [`Run::complete`] takes the last row and frame, and
//! [`Run::summary`] says what the run did. The caller writes what it wants (the CLI: the series,
//! HDF5, VTK, plots; the Python package: nothing, it reads the arrays).
//!
//! Every decision depends only on the state and the [`Progress`], never on wall-clock time or
//! on where the run was paused or interrupted: a resumed or paused run continues bitwise.

mod bed;
mod checkpoint;
mod loads;
mod progress;
mod stages;

pub use bed::{bed_key, describe_bed, stored_bed, BedPlan, BedStatus, BED_MAGIC};
pub use checkpoint::{read_checkpoint, write_checkpoint, CHECKPOINT_FILE};
pub use loads::{apply_side_friction, remove_excess};
pub use progress::{text_hash, Progress, RemovalLog, StageLog};
pub use stages::{
    apply_stage_materials, apply_stage_motions, install_stage_bonds, place_blades, stage_len,
    stage_state, StageState,
};

use crate::build::build_state;
use crate::frame::frame_of;
use crate::samples;
use crate::scenario::{self, Named, Scenario, StageType};
use crate::series::{columns, row};
use crate::stepper::Stepper;
use crate::Error;
use granular_core::backend::{tool_loads_of, Backend};
use granular_core::measure::unbalanced_force_ratios;
use granular_core::state::State;
use stages::install_bonds;
use std::path::Path;
use std::time::Instant;

/// Reads and validates a scenario file.
pub fn load_scenario(file: &Path) -> Result<(Scenario, String), Error> {
    load_scenario_with(file, &[])
}

/// Reads a scenario file, applies `KEY=VALUE` overrides ([`scenario::with_overrides`]) and
/// validates the result; the text returned is what a run records as its scenario.
pub fn load_scenario_with(file: &Path, overrides: &[String]) -> Result<(Scenario, String), Error> {
    let bytes = std::fs::read(file)
        .map_err(|e| Error::Input(format!("{}: cannot read the scenario: {e}", file.display())))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        // Located at the first byte that is not UTF-8.
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let valid = std::str::from_utf8(valid).unwrap_or_default();
        let line = valid.matches('\n').count() + 1;
        let col = valid.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Error::Input(format!(
            "{}:{line}:{col}: the file is not UTF-8 text: expected a TOML file (UTF-8)",
            file.display()
        ))
    })?;
    let text = scenario::with_overrides(&text, overrides)
        .map_err(|e| Error::Input(format!("{}: {e}", file.display())))?;
    let name = file.display().to_string();
    let s = scenario::parse(&name, &text).map_err(|e| Error::Input(e.to_string()))?;
    Ok((s, text))
}

/// Builds the initial state, with build errors located in the file.
pub fn initial_state(s: &Scenario, text: &str, file: &str) -> Result<State, Error> {
    let state = build_state(s).map_err(|(path, msg)| {
        Error::Input(scenario::located(file, text, &path, &msg).to_string())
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
        return Err(Error::Input(
            scenario::located(file, text, &key, &e.to_string()).to_string(),
        ));
    }
    Ok(state)
}

/// A backend's name: "cpu" or "gpu".
pub fn check_backend(name: &str) -> Result<(), Error> {
    if name != "cpu" && name != "gpu" {
        return Err(Error::Input(format!(
            "backend = {name} is invalid: expected {}",
            crate::stepper::BACKENDS
        )));
    }
    Ok(())
}

/// What an observer of a run sees: the scenario, the progress and the current state.
pub struct View<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The progress (stage logs, series rows, frames so far).
    pub progress: &'a Progress,
    /// The current state.
    pub state: &'a State,
}

/// Told of what happens while a run advances; every method has a default that does nothing.
pub trait Observer {
    /// A stage started: its motions are applied, its blades placed and its strike-off done (the
    /// last of `progress.stages`, with `placed` and `struck_off`).
    fn stage_started(&mut self, _view: &View) {}
    /// A stage ended (the last of `progress.stages`).
    fn stage_finished(&mut self, _view: &View) {}
    /// Steps were taken (after every chunk of steps).
    fn stepped(&mut self, _view: &View) {}
    /// A frame was taken: the last of `progress.frames`, of `state`.
    fn frame(&mut self, _view: &View) -> Result<(), Error> {
        Ok(())
    }
    /// A checkpoint is due: periodically (`output.checkpoint_every`), and before the run
    /// stops on [`Observer::stop`].
    fn checkpoint(&mut self, _view: &View) -> Result<(), Error> {
        Ok(())
    }
    /// Whether to stop now (e.g. on Ctrl-C); asked after every chunk of steps.
    fn stop(&self) -> bool {
        false
    }
    /// Whether to pause when a stage (not the last) ends, before the next one starts.
    fn pause_at_stage_end(&self) -> bool {
        false
    }
}

/// An observer that does nothing.
pub struct Quiet;

impl Observer for Quiet {}

/// How [`Run::advance`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advance {
    /// All stages are done.
    Finished,
    /// The observer asked to stop (a checkpoint was due first).
    Stopped,
    /// The step asked for was reached.
    Paused,
    /// A stage ended and the observer asked to pause there ([`Observer::pause_at_stage_end`]);
    /// the next advance starts the next stage.
    StageEnded,
}

/// A run of a scenario on a backend.
pub struct Run {
    scenario: Scenario,
    text: String,
    stepper: Stepper,
    /// The state until its first upload to the backend (a run is built, checkpointed and
    /// framed at step 0 from the generated state itself).
    pending: Option<State>,
    progress: Progress,
}

impl Run {
    /// A new run of `scenario` (whose text is `text`, read from `file`, for the located
    /// errors) on `backend` ("cpu" or "gpu") with `threads` CPU threads and the GPU's
    /// `precision`. Frame 0 (the generated sample) is taken when the scenario asks for frames.
    pub fn new(
        scenario: Scenario,
        text: String,
        file: &str,
        backend: &str,
        threads: usize,
        precision: &str,
    ) -> Result<Run, Error> {
        check_backend(backend)?;
        let state = initial_state(&scenario, &text, file)?;
        let stepper = Stepper::new(backend, threads, precision)?;
        let bed = match &scenario.bed {
            Some(spec) => Some(bed::plan(&scenario, spec, file, backend, precision)?),
            None => None,
        };
        if let Some(plan) = bed.as_ref().filter(|p| Path::new(&p.path).exists()) {
            let (progress, state) = bed::start_from_bed(&scenario, &text, &state, plan)?;
            return Ok(Run::pending(scenario, text, stepper, state, progress));
        }
        let o = &scenario.output;
        let mut progress = Progress {
            scenario_hash: text_hash(&text),
            stage: 0,
            stage_started: false,
            stages: Vec::new(),
            last_ratio: None,
            next_record: o.record_every,
            next_frame: if o.frame_every > 0 {
                o.frame_every
            } else {
                u64::MAX
            },
            columns: columns(&scenario, &state),
            rows: Vec::new(),
            frames: Vec::new(),
            finished: false,
            wall_clock_s: 0.0,
            analysis: Vec::new(),
            removed: RemovalLog::default(),
            bed,
        };
        if o.frame_every > 0 {
            progress.frames.push(frame_of(&state, 0, 0));
        }
        Ok(Run::pending(scenario, text, stepper, state, progress))
    }

    /// A run whose `state` is uploaded at its first advance.
    fn pending(
        scenario: Scenario,
        text: String,
        stepper: Stepper,
        state: State,
        progress: Progress,
    ) -> Run {
        Run {
            scenario,
            text,
            stepper,
            pending: Some(state),
            progress,
        }
    }

    /// A run continued from a checkpoint's progress and state; refused when the progress
    /// belongs to another scenario text or does not fit this one.
    pub fn resume(
        scenario: Scenario,
        text: String,
        progress: Progress,
        state: State,
        backend: &str,
        threads: usize,
        precision: &str,
    ) -> Result<Run, Error> {
        if progress.scenario_hash != text_hash(&text) {
            return Err(Error::Input(
                "the scenario differs from the one the checkpoint was written with".into(),
            ));
        }
        progress.check_against(&scenario).map_err(|e| {
            Error::Input(format!(
                "the checkpoint is damaged ({e}): it cannot be resumed; rerun the scenario with --force"
            ))
        })?;
        let stepper = Stepper::new(backend, threads, precision)?;
        Ok(Run::pending(scenario, text, stepper, state, progress))
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scenario's text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The progress.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// The backend.
    pub fn stepper(&self) -> &Stepper {
        &self.stepper
    }

    /// The current state.
    pub fn state(&self) -> &State {
        match &self.pending {
            Some(state) => state,
            None => self.stepper.state().expect("uploaded"),
        }
    }

    /// Bonds the current state now, as a stage's `[[stages.install_bonds]]` entry does at the
    /// stage's start (`install`: a `[[bonds]]` name with an optional gap, region and seed; the
    /// seed defaults to the simulation's). Bad input names the key under `install_bonds`.
    /// Returns how many bonds were installed.
    pub fn install_bonds(
        &mut self,
        install: &crate::scenario::InstallBondsSpec,
    ) -> Result<usize, Error> {
        crate::scenario::install_entry(
            &self.scenario,
            install,
            crate::scenario::root("install_bonds"),
        )
        .map_err(|(path, message)| Error::Input(format!("{path}: {message}")))?;
        let seed = self.scenario.simulation.seed;
        let scenario = self.scenario.clone();
        install_bonds(&scenario, install, seed, "install_bonds", self.state_mut())
    }

    /// The current state, to change between advances (a body removed, gravity or a wall's
    /// velocity set): the GPU backend uploads the change before its next step.
    pub fn state_mut(&mut self) -> &mut State {
        match &mut self.pending {
            Some(state) => state,
            None => self.stepper.state_mut().expect("uploaded"),
        }
    }

    /// What an observer sees now.
    pub fn view(&self) -> View<'_> {
        View {
            scenario: &self.scenario,
            progress: &self.progress,
            state: self.state(),
        }
    }

    fn upload(&mut self) -> Result<(), Error> {
        if let Some(state) = self.pending.take() {
            self.stepper
                .upload(&state)
                .map_err(|e| Error::Run(e.to_string()))?;
        }
        Ok(())
    }

    /// Steps through the stages until all are done, the observer asks to stop, or (with
    /// `pause_at`) the state reaches that step.
    pub fn advance(
        &mut self,
        observer: &mut dyn Observer,
        pause_at: Option<u64>,
    ) -> Result<Advance, Error> {
        self.upload()?;
        if self.progress.finished {
            return Ok(Advance::Finished);
        }
        drive(
            &self.scenario,
            &mut self.stepper,
            &mut self.progress,
            observer,
            pause_at,
        )
    }

    /// Ends a finished run: the final series row and frame, unless the last ones were of this
    /// step. Returns whether a frame was taken (the observer's writers may want it).
    pub fn complete(&mut self) -> Result<bool, Error> {
        self.upload()?;
        let s = &self.scenario;
        let p = &mut self.progress;
        let state = self.stepper.state().expect("uploaded");
        if p.rows.last().is_none_or(|r| r[1] != state.step as f64) {
            p.rows.push(row(s, state, s.stages.len() - 1, &p.removed));
        }
        if p.frames.last().is_none_or(|f| f.step != state.step) {
            // Of the last stage, as the final row is (`p.stage` is one past it once finished:
            // the last HDF5 frame's stage differed from the series', issue 17).
            let last = p.stage.min(s.stages.len() - 1);
            p.frames.push(frame_of(state, p.frames.len(), last));
            return Ok(true);
        }
        Ok(false)
    }

    /// What the run did (summary.json): counts, times, the backend, the state hash, the
    /// stages, the energy ledger, the constant-depth removals and the tool loads.
    pub fn summary(&self) -> serde_json::Value {
        let s = &self.scenario;
        let p = &self.progress;
        let state = self.state();
        let cpu = &self.stepper;
        let particles = state.particles.bodies.len();
        let steps = state.step;
        serde_json::json!({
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
            "bed": p.bed.as_ref().map(|b| serde_json::json!({
                "file": b.path,
                "after_stage": s.stages[b.after].name,
                "started_from_it": b.status == BedStatus::Loaded,
            })),
            "energy": energy_json(&state.energy),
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
            "tools": tool_loads_of(state).iter().map(|b| serde_json::json!({
                "name": b.name,
                "force": [b.force.x, b.force.y],
                "moment": b.moment,
                "displacement": [b.displacement.x, b.displacement.y],
            })).collect::<Vec<_>>(),
        })
    }
}

/// The energy ledger's totals as summary.json gives them [J].
pub fn energy_json(e: &granular_core::energy::EnergyLedger) -> serde_json::Value {
    serde_json::json!({
        "boundary": e.boundary_total(),
        "body": e.body,
        "strain": e.strain(),
        "kinetic": e.kinetic(),
        "friction": e.friction(),
        "friction_particle_wall": e.friction_particle_wall,
        "damping": e.damping(),
        "removed": e.removed,
        "strain_bond": e.strain_bond,
        "bond_breakage": e.bond_breakage,
        "residual": e.residual(),
    })
}

/// The stage loop.
fn drive(
    s: &Scenario,
    cpu: &mut Stepper,
    p: &mut Progress,
    obs: &mut dyn Observer,
    pause_at: Option<u64>,
) -> Result<Advance, Error> {
    let o = &s.output;
    let started = Instant::now();
    let clock0 = p.wall_clock_s;
    let next_checkpoint = |step: u64| (step / o.checkpoint_every + 1) * o.checkpoint_every;
    macro_rules! view {
        () => {
            &View {
                scenario: s,
                progress: p,
                state: cpu.state().expect("uploaded"),
            }
        };
    }
    loop {
        if p.stage >= s.stages.len() {
            p.finished = true;
            break;
        }
        if !p.stage_started {
            let state = cpu.state_mut().expect("uploaded");
            apply_stage_motions(s, p.stage, state)?;
            apply_stage_materials(s, p.stage, state)?;
            let placed = place_blades(s, p.stage, state)?;
            let bonded = install_stage_bonds(s, p.stage, state)?;
            let struck_off = match s.stages[p.stage].strike_off {
                Some(level) => {
                    let strike = rig::constant_depth::ConstantDepth {
                        level,
                        x_min: None,
                        x_max: None,
                    };
                    let r = strike.remove_excess(state).map_err(|e| {
                        Error::Run(format!("stages.{}.strike_off: {e}", s.stages[p.stage].name))
                    })?;
                    Some(r.bodies)
                }
                None => None,
            };
            p.stages.push(StageLog {
                name: s.stages[p.stage].name.clone(),
                kind: s.stages[p.stage].kind.name().to_string(),
                start_step: state.step,
                end_step: state.step,
                start_time: state.time,
                end_time: state.time,
                ratio: None,
                converged: None,
                struck_off,
                placed,
                bonded,
            });
            p.stage_started = true;
            p.last_ratio = None;
            samples::capture(s, state, p.stage, &mut p.analysis, true);
            obs.stage_started(view!());
        }
        let state = cpu.state().expect("uploaded");
        let todo = match stage_state(s, p, state) {
            StageState::Done { ratio, converged } => {
                let log = p.stages.last_mut().unwrap();
                log.end_step = state.step;
                log.end_time = state.time;
                log.ratio = ratio;
                log.converged = converged;
                obs.stage_finished(view!());
                p.stage += 1;
                p.stage_started = false;
                // The bed is stored at its stage's end, as a run from it starts, with the
                // wall-clock time it took (a run from it counts it).
                p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
                if let Some(plan) = p
                    .bed
                    .as_ref()
                    .filter(|b| b.status == BedStatus::ToStore && b.after + 1 == p.stage)
                {
                    bed::write_bed(s, plan, cpu.state().expect("uploaded"), p)?;
                    p.bed.as_mut().unwrap().status = BedStatus::Stored;
                }
                if obs.pause_at_stage_end() && p.stage < s.stages.len() {
                    p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
                    return Ok(Advance::StageEnded);
                }
                continue;
            }
            StageState::Steps(n) => n,
        };
        let step = state.step;
        if pause_at.is_some_and(|at| step >= at) {
            p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
            return Ok(Advance::Paused);
        }
        let mut chunk = todo
            .min(p.next_record - step)
            .min(next_checkpoint(step) - step);
        if let Some(at) = pause_at {
            chunk = chunk.min(at - step);
        }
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
        cpu.step(chunk).map_err(|e| Error::Run(e.to_string()))?;
        let state = cpu.state().expect("uploaded");
        let step = state.step;
        let st = &s.stages[p.stage];
        if st.kind == StageType::Settle {
            let done = step - p.stages.last().unwrap().start_step;
            if done.is_multiple_of(st.check_every) || done >= st.max_steps.unwrap_or(0) {
                p.last_ratio = Some(unbalanced_force_ratios(state).mean);
            }
        }
        if step >= p.next_record {
            p.rows.push(row(s, state, p.stage, &p.removed));
            p.next_record = (step / o.record_every + 1) * o.record_every;
            samples::capture(s, state, p.stage, &mut p.analysis, false);
        }
        if p.next_frame != u64::MAX && step >= p.next_frame {
            p.frames.push(frame_of(state, p.frames.len(), p.stage));
            p.next_frame = (step / o.frame_every + 1) * o.frame_every;
            obs.frame(view!())?;
        }
        obs.stepped(view!());
        let stop = obs.stop();
        if step.is_multiple_of(o.checkpoint_every) || stop {
            p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
            obs.checkpoint(view!())?;
        }
        if stop {
            return Ok(Advance::Stopped);
        }
    }
    p.wall_clock_s = clock0 + started.elapsed().as_secs_f64();
    Ok(Advance::Finished)
}

#[cfg(test)]
mod tests;
