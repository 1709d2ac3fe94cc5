//! `granular check`, `run` and `resume`: the output directory (its lock, what `--force`
//! replaces), the progress bar and messages, and the run's files. The stage loop, the progress
//! and the checkpoint are the library's ([`granular::run`]); this module observes a run and
//! writes what it asks for.

use crate::build;
use crate::output;
use crate::run_lock::{RunLock, LOCK_FILE};
use crate::scenario::{self, ArmName, Named, StageType, TimeStepEstimate};
use crate::stepper::Stepper;
use crate::CliError;
pub use granular::run::{
    check_backend, initial_state, load_scenario, load_scenario_with, read_checkpoint, Progress,
    RemovalLog, StageLog,
};
use granular::run::{Advance, Observer, Run, View};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Set by the Ctrl-C handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Arguments of `granular check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    file: PathBuf,
    /// Skip the short timing run used for the run-time estimate.
    #[arg(long)]
    no_timing: bool,
    /// Override a key of the scenario, checked like the file's own (repeatable), e.g.
    /// `--set simulation.seed=3`, `--set materials[corn].friction=0.3`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Arguments of `granular run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    pub file: PathBuf,
    /// Output directory (default: output.dir of the scenario, else runs/<scenario name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: simulation.threads; 0: one per core; at most 1024).
    #[arg(long, value_parser = threads_parser())]
    pub threads: Option<usize>,
    /// Backend: cpu or gpu (default: simulation.backend).
    #[arg(long)]
    pub backend: Option<String>,
    /// GPU precision: f32 or f64 (default: simulation.precision; checked on the CPU backend
    /// too, which always runs f64).
    #[arg(long, value_parser = ["f32", "f64"])]
    pub precision: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Overwrite a directory that already holds a run.
    #[arg(long)]
    pub force: bool,
    /// Override a key of the scenario, checked like the file's own (repeatable); the run's
    /// scenario.toml records the result.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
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

/// `granular check FILE`.
pub fn check(args: &CheckArgs) -> Result<(), CliError> {
    let (s, text) = load_scenario_with(&args.file, &args.set)?;
    let file = args.file.display().to_string();
    crate::h5::check_available(&s, &text, &file)?;
    let state = initial_state(&s, &text, &file)?;
    let mut cpu = Stepper::new(
        s.simulation.backend.name(),
        s.simulation.threads,
        s.simulation.precision.name(),
    )?;
    cpu.upload(&state)
        .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
    let dt = cpu.state().map(|s| s.dt).unwrap_or(0.0);
    // A stored bed: the stages it holds do not run again, and the others step from its settled,
    // denser state, whose time step is the run's (about half the generated sample's).
    let (backend, precision) = (s.simulation.backend.name(), s.simulation.precision.name());
    let bed = granular::run::stored_bed(&s, &file, backend, precision)?;
    let mut bed_stepper = match &bed {
        Some((_, bed_state)) => {
            let mut b = Stepper::new(backend, s.simulation.threads, precision)?;
            b.upload(bed_state)
                .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
            Some(b)
        }
        None => None,
    };
    let dt_run = bed_stepper
        .as_ref()
        .and_then(|b| b.state().map(|s| s.dt))
        .unwrap_or(dt);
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
            format!(
                "dynamic (free {})",
                w.free
                    .iter()
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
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
            short(b.surface_y - b.depth),
            tool_motion(&b.velocity, &b.profile)
        );
    }
    for b in &s.buckets {
        let arm = if b.arm == ArmName::Prescribed {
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
        (None, f) => format!(
            "automatic, {} x {}",
            f.unwrap_or(0.8),
            match s.simulation.time_step_estimate {
                Some(TimeStepEstimate::Coupled) => "the coupled bound",
                _ => "PFC's estimate",
            }
        ),
    };
    if bed.is_some() {
        println!("  time step:  {dt:.3e} s ({kind}); {dt_run:.3e} s in the stored bed");
    } else {
        println!("  time step:  {dt:.3e} s ({kind})");
    }
    let mut lo = 0u64;
    let mut hi = 0u64;
    for (k, st) in s.stages.iter().enumerate() {
        let stored = bed.as_ref().is_some_and(|(after, _)| k <= *after);
        let (a, b, what) = match st.kind {
            StageType::Settle => (
                st.check_every.max(st.min_steps.unwrap_or(0)),
                st.max_steps.unwrap_or(0),
                format!(
                    "settle to ratio {} (at most {} steps)",
                    st.ratio.unwrap_or(0.0),
                    st.max_steps.unwrap_or(0)
                ),
            ),
            StageType::Run => {
                let steps = st
                    .steps
                    .unwrap_or_else(|| (st.duration.unwrap_or(0.0) / dt_run).ceil() as u64);
                let what = match st.duration {
                    Some(d) => format!("run {d} s (~{steps} steps)"),
                    None => format!("run {steps} steps"),
                };
                (steps, steps, what)
            }
        };
        let (a, b, what) = if stored {
            (0, 0, format!("{what} (in the stored bed: not run again)"))
        } else {
            (a, b, what)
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
        let changes: Vec<String> = st
            .materials
            .iter()
            .map(|m| {
                let mut c = Vec::new();
                if let Some(f) = m.friction {
                    c.push(format!("friction {f}"));
                }
                if let Some(f) = m.rolling_friction {
                    c.push(format!("rolling friction {f}"));
                }
                format!("{} {}", m.name, c.join(", "))
            })
            .collect();
        let changes = if changes.is_empty() {
            String::new()
        } else {
            format!("; sets {}", changes.join("; "))
        };
        let bonds: Vec<String> = st
            .install_bonds
            .iter()
            .map(|b| match b.gap {
                Some(gap) => format!("{} within {gap} m", b.bond),
                None => b.bond.clone(),
            })
            .collect();
        let bonds = if bonds.is_empty() {
            String::new()
        } else {
            format!("; bonds {}", bonds.join(", "))
        };
        println!("  stage:      {}: {what}{motions}{changes}{bonds}", st.name);
    }
    // The bed read once, above: described from the same state.
    let stored = bed.as_ref().map(|(_, state)| state);
    if let Some(bed) = granular::run::describe_bed(&s, &file, backend, precision, stored)? {
        println!("  bed:        {bed}");
    }
    println!("  steps:      {lo} to {hi} (settle stages end at equilibrium)");
    if !args.no_timing && n > 0 {
        let (timed, on) = match bed_stepper.as_mut() {
            Some(b) => (b, "the stored bed"),
            None => (
                &mut cpu,
                "the generated sample; a settled, denser bed with more contacts runs up to a few times slower",
            ),
        };
        let t0 = Instant::now();
        let probe = 20u64;
        timed
            .step(probe)
            .map_err(|e| CliError::Run(format!("{file}: {e}")))?;
        let per_step = t0.elapsed().as_secs_f64() / probe as f64;
        println!(
            "  run time:   ~{:.0} s to ~{:.0} s on {} ({:.2} ms/step timed on {on})",
            per_step * lo as f64,
            per_step * hi as f64,
            timed.device(),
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

/// A computed length as a reader wants it: 12 decimals at most, trailing zeros dropped (issue
/// 17: `check` printed the blade tip at `0.05000000000000002`).
fn short(v: f64) -> String {
    let s = format!("{v:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// Where and how a run's files are written.
struct Session {
    dir: PathBuf,
    quiet: bool,
}

/// The CLI's observer of a run: the progress bar, the stage messages, the frames' VTK files and
/// the checkpoints (with series.csv beside them).
struct Writer<'a> {
    sess: &'a Session,
    hooks: &'a RunHooks<'a>,
    pb: indicatif::ProgressBar,
    bar_stage: usize,
    rate_t: Instant,
    rate_step: u64,
    rate: f64,
}

impl Observer for Writer<'_> {
    fn stage_started(&mut self, v: &View) {
        let log = v.progress.stages.last().expect("started");
        if let (Some(n), false) = (log.placed, self.sess.quiet) {
            self.pb.suspend(|| {
                eprintln!(
                    "stage {}: blades put into the bed, {n} bodies removed from their outlines",
                    log.name
                )
            });
        }
        if let (Some(n), false) = (log.struck_off, self.sess.quiet) {
            let level = v.scenario.stages[v.progress.stage]
                .strike_off
                .unwrap_or(0.0);
            self.pb.suspend(|| {
                eprintln!(
                    "stage {}: struck off {n} bodies above y = {level} m",
                    log.name
                )
            });
        }
    }

    fn stage_finished(&mut self, v: &View) {
        let log = v.progress.stages.last().expect("started");
        if !self.sess.quiet {
            let extra = match (log.ratio, log.converged) {
                (Some(r), Some(true)) => format!(", settled (ratio {r:.2e})"),
                (Some(r), _) => format!(", NOT settled at max_steps (ratio {r:.2e})"),
                _ => String::new(),
            };
            self.pb.suspend(|| {
                eprintln!(
                    "stage {}: {} steps, t = {:.4} s{extra}",
                    log.name,
                    log.end_step - log.start_step,
                    log.end_time
                )
            });
        }
    }

    fn stepped(&mut self, v: &View) {
        let (p, state) = (v.progress, v.state);
        let start = p.stages.last().map_or(0, |l| l.start_step);
        if self.bar_stage != p.stage {
            self.bar_stage = p.stage;
            self.pb.set_prefix(v.scenario.stages[p.stage].name.clone());
            self.pb
                .set_length(granular::run::stage_len(v.scenario, p.stage, state.dt));
            self.pb.reset_eta();
        }
        let dt_wall = self.rate_t.elapsed().as_secs_f64();
        if dt_wall > 0.5 {
            self.rate = (state.step - self.rate_step) as f64 / dt_wall;
            self.rate_t = Instant::now();
            self.rate_step = state.step;
        }
        self.pb.set_position(state.step - start);
        self.pb
            .set_message(format!("t = {:.4} s, {:.0} steps/s", state.time, self.rate));
        (self.hooks.stepped)(v);
    }

    fn frame(&mut self, v: &View) -> Result<(), CliError> {
        write_frame_files(self.sess, v)
    }

    fn checkpoint(&mut self, v: &View) -> Result<(), CliError> {
        write_checkpoint(&self.sess.dir, v.state, v.progress)
    }

    fn stop(&self) -> bool {
        (self.hooks.interrupted)()
    }
}

/// The checkpoint, and series.csv beside it.
fn write_checkpoint(
    dir: &Path,
    state: &granular_core::state::State,
    p: &Progress,
) -> Result<(), CliError> {
    granular::run::write_checkpoint(dir, state, p)?;
    output::write_csv(&dir.join("series.csv"), &p.columns, &p.rows).map_err(CliError::Run)
}

/// The VTK files of the last frame taken (`output.vtk`).
fn write_frame_files(sess: &Session, v: &View) -> Result<(), CliError> {
    if !v.scenario.output.vtk {
        return Ok(());
    }
    let f = v.progress.frames.last().expect("a frame");
    let index = f.index;
    let dir = sess.dir.join("frames");
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Run(format!("{}: {e}", dir.display())))?;
    output::write_particles_vtp(&dir.join(format!("particles_{index:05}.vtp")), f)
        .map_err(CliError::Run)?;
    output::write_walls_vtp(&dir.join(format!("walls_{index:05}.vtp")), v.state)
        .map_err(CliError::Run)?;
    if !v.scenario.bonds.is_empty() {
        output::write_bonds_vtp(&dir.join(format!("bonds_{index:05}.vtp")), f)
            .map_err(CliError::Run)?;
    }
    Ok(())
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

/// The end of a finished run: the last row and frame, the checkpoint and series, then the
/// frames' index, run.h5, the plots, the analyses and, last, summary.json.
fn finish(sess: &Session, run: &mut Run) -> Result<(), CliError> {
    if run.complete()? {
        write_frame_files(sess, &run.view())?;
    }
    let (s, p, state) = (run.scenario(), run.progress(), run.state());
    write_checkpoint(&sess.dir, state, p)?;
    let (particles, steps) = (state.particles.bodies.len(), state.step);
    let summary = run.summary();
    // summary.json is written last (below): its `complete: true` says that every other file
    // of the run is written; run.h5 carries this text as its `summary` attribute.
    let mut summary_value = summary;
    if s.output.vtk {
        let frames: Vec<(usize, f64)> = p.frames.iter().map(|f| (f.index, f.time)).collect();
        let dir = sess.dir.join("frames");
        output::write_pvd(&dir.join("particles.pvd"), "particles", &frames)
            .map_err(CliError::Run)?;
        output::write_pvd(&dir.join("walls.pvd"), "walls", &frames).map_err(CliError::Run)?;
        if !s.bonds.is_empty() {
            output::write_pvd(&dir.join("bonds.pvd"), "bonds", &frames).map_err(CliError::Run)?;
            output::write_breaks_vtp(&dir.join("breaks.vtp"), &state.contacts.bonds.breaks)
                .map_err(CliError::Run)?;
        }
    }
    // A build without the writer refused a scenario asking for run.h5 before it ran.
    #[cfg(feature = "hdf5")]
    if s.output.hdf5 {
        let summary = serde_json::to_string_pretty(&summary_value).unwrap();
        let meta = crate::h5::H5Meta {
            scenario: run.text(),
            version: s.input.version,
            summary: &summary,
            breaks: (!s.bonds.is_empty()).then_some(&state.contacts.bonds.breaks[..]),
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
        crate::h5::write_h5(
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
        plots = output::write_plots(
            &sess.dir.join("plots"),
            &p.columns,
            &p.rows,
            &granular::series::tools(s),
        )
        .map_err(CliError::Run)?;
        if !s.bonds.is_empty() {
            let path = sess.dir.join("plots").join("cracks.png");
            let frame = p.frames.last().cloned().unwrap_or_else(|| {
                granular::frame::frame_of(state, 0, p.stage.min(s.stages.len() - 1))
            });
            output::write_crack_plot(&path, &frame, &state.contacts.bonds.breaks, state)
                .map_err(CliError::Run)?;
            plots.push(path.display().to_string());
        }
    }
    let analysis = crate::analyse::write_all(
        &sess.dir,
        &crate::analyse::Inputs {
            s,
            columns: &p.columns,
            rows: &p.rows,
            snapshots: &p.analysis,
            state,
            frames: &p.frames,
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

/// Whether Ctrl-C (or SIGTERM, SIGHUP) was pressed since the handler was installed.
fn ctrl_c() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

fn execute(sess: &Session, mut run: Run, hooks: &RunHooks) -> Result<(), CliError> {
    let mut writer = Writer {
        sess,
        hooks,
        pb: progress_bar(sess.quiet),
        bar_stage: usize::MAX,
        rate_t: Instant::now(),
        rate_step: run.state().step,
        rate: 0.0,
    };
    let advanced = run.advance(&mut writer, None);
    writer.pb.finish_and_clear();
    if advanced? == Advance::Stopped {
        return Err(CliError::Run(format!(
            "interrupted at step {}: checkpoint written; continue with `granular resume {}`",
            run.state().step,
            sess.dir.display()
        )));
    }
    finish(sess, &mut run)
}

/// What a caller of [`run_with`] is asked and told between chunks of steps.
pub struct RunHooks<'a> {
    /// Whether to stop now: the run writes its checkpoint and stops with an error naming
    /// `granular resume`.
    pub interrupted: &'a (dyn Fn() -> bool + Sync),
    /// Told after every chunk of steps (beside the progress bar, when there is one).
    pub stepped: &'a (dyn Fn(&View) + Sync),
}

/// The CLI's hooks: Ctrl-C (SIGTERM, SIGHUP) stops, nothing else is told.
const CLI_HOOKS: RunHooks = RunHooks {
    interrupted: &ctrl_c,
    stepped: &|_| {},
};

/// `granular run FILE`: Ctrl-C checkpoints and stops the run.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    install_ctrlc();
    run_with(args, &CLI_HOOKS).map(|_| ())
}

/// `granular run FILE` for a caller with its own interruption and progress display (the Python
/// package checks its signals and draws its own bar in Jupyter). Returns the run directory.
pub fn run_with(args: &RunArgs, hooks: &RunHooks) -> Result<PathBuf, CliError> {
    let (s, text) = load_scenario_with(&args.file, &args.set)?;
    let file = args.file.display().to_string();
    crate::h5::check_available(&s, &text, &file)?;
    if let Some(b) = &args.backend {
        check_backend(b)?;
    }
    let backend = args
        .backend
        .clone()
        .unwrap_or_else(|| s.simulation.backend.name().to_string());
    let precision = args
        .precision
        .clone()
        .unwrap_or_else(|| s.simulation.precision.name().to_string());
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
    let threads = args.threads.unwrap_or(s.simulation.threads);
    // Frame 0 (the generated sample) is taken here, when the scenario asks for frames.
    let run = Run::new(s, text, &file, &backend, threads, &precision)?;
    if let Some(bed) = run
        .progress()
        .bed
        .as_ref()
        .filter(|b| b.status == granular::run::BedStatus::Loaded)
    {
        if !args.quiet {
            eprintln!(
                "starting from the stored bed {} at step {} (stage \"{}\")",
                bed.path,
                run.state().step,
                run.scenario().stages[bed.after + 1].name
            );
        }
    }
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Run(format!("{}: {e}", dir.display())))?;
    // Held until the run returns: a second run into this directory is refused meanwhile.
    let _lock = RunLock::acquire(&dir, args.quiet)?;
    remove_run_files(&dir);
    output::write_file(&dir.join("scenario.toml"), run.text().as_bytes()).map_err(CliError::Run)?;
    let sess = Session {
        dir,
        quiet: args.quiet,
    };
    if !run.progress().frames.is_empty() {
        write_frame_files(&sess, &run.view())?;
    }
    // A checkpoint at step 0: a run killed before its first periodic checkpoint can resume.
    write_checkpoint(&sess.dir, run.state(), run.progress())?;
    execute(&sess, run, hooks)?;
    Ok(sess.dir)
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
    crate::h5::check_available(&s, &text, &file.display().to_string())?;
    let _lock = RunLock::acquire(&args.dir, args.quiet)?;
    let (p, state) = read_checkpoint(&args.dir)?;
    remove_stale_temporaries(&args.dir);
    let (step, stage) = (state.step, p.stage);
    let threads = args.threads.unwrap_or(s.simulation.threads);
    let (backend, precision) = (s.simulation.backend.name(), s.simulation.precision.name());
    let stages = s.stages.len();
    let run = Run::resume(s, text, p, state, backend, threads, precision).map_err(|e| match e {
        CliError::Input(m) => CliError::Input(format!(
            "{}: {m}",
            args.dir.join("checkpoint.bin").display()
        )),
        other => other,
    })?;
    if !args.quiet {
        eprintln!(
            "resuming {} at step {step} (stage {} of {stages})",
            args.dir.display(),
            (stage + 1).min(stages),
        );
    }
    let sess = Session {
        dir: args.dir.clone(),
        quiet: args.quiet,
    };
    install_ctrlc();
    execute(&sess, run, &CLI_HOOKS)
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn computed_lengths_are_printed_short() {
        assert_eq!(0.1 + 0.2, 0.30000000000000004);
        assert_eq!(short(0.1 + 0.2), "0.3");
        assert_eq!(short(-1e-15), "0");
        assert_eq!(short(2.0), "2");
        assert_eq!(short(0.125), "0.125");
        assert_eq!(short(-3.5e-4), "-0.00035");
    }
}
