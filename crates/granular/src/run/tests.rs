//! The run loop on the small shipped bed `tests/good/tiny_push.toml` (a settle stage of 5,000
//! to 20,000 steps, then a 3,000-step push): stage transitions, a strike-off, pausing, the
//! checkpoint round trip and stopping.

use super::*;

fn tiny_push() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/good/tiny_push.toml"
    ))
    .unwrap()
}

fn new_run(text: &str) -> Run {
    let s = scenario::parse("tiny_push.toml", text).unwrap();
    Run::new(s, text.to_string(), "tiny_push.toml", "cpu", 1, "f64").unwrap()
}

/// Records what the observer is told.
#[derive(Default)]
struct Log {
    started: Vec<(String, u64, usize, f64)>,
    finished: Vec<String>,
    frames: usize,
    checkpoints: Vec<u64>,
    stop_after: Option<usize>,
    chunks: usize,
}

impl Observer for Log {
    fn stage_started(&mut self, v: &View) {
        let top = v
            .state
            .particles
            .bodies
            .pos
            .iter()
            .map(|p| p.y)
            .fold(f64::MIN, f64::max);
        let log = v.progress.stages.last().unwrap();
        self.started.push((
            log.name.clone(),
            v.state.step,
            v.state.particles.bodies.len(),
            top,
        ));
    }
    fn stage_finished(&mut self, v: &View) {
        self.finished
            .push(v.progress.stages.last().unwrap().name.clone());
    }
    fn stepped(&mut self, _v: &View) {
        self.chunks += 1;
    }
    fn frame(&mut self, _v: &View) -> Result<(), Error> {
        self.frames += 1;
        Ok(())
    }
    fn checkpoint(&mut self, v: &View) -> Result<(), Error> {
        self.checkpoints.push(v.state.step);
        Ok(())
    }
    fn stop(&self) -> bool {
        self.stop_after.is_some_and(|n| self.chunks >= n)
    }
}

/// Stages follow one another at the step the last ended; the settle stage ends settled (ratio
/// below 0.02, at least its 5,000 steps) or at its 20,000, the push after exactly 3,000 steps;
/// a checkpoint is due every 1,000 steps and a frame every 2,000.
#[test]
fn stages_follow_one_another_and_end_where_they_say() {
    let mut run = new_run(&tiny_push());
    let mut log = Log::default();
    assert_eq!(run.advance(&mut log, None).unwrap(), Advance::Finished);
    let p = run.progress();
    assert_eq!(log.finished, ["fill", "push"]);
    assert_eq!(p.stages.len(), 2);
    let (fill, push) = (&p.stages[0], &p.stages[1]);
    assert_eq!(fill.start_step, 0);
    let settled = fill.converged == Some(true);
    let fill_steps = fill.end_step - fill.start_step;
    assert!((5_000..=20_000).contains(&fill_steps), "{fill_steps}");
    assert!(settled == (fill.ratio.unwrap() < 0.02), "{fill:?}");
    assert!(settled || fill_steps == 20_000);
    assert_eq!(push.start_step, fill.end_step);
    assert_eq!(push.end_step - push.start_step, 3_000);
    assert_eq!(run.state().step, push.end_step);
    let every_1000: Vec<u64> = (1..=push.end_step / 1_000).map(|k| 1_000 * k).collect();
    assert_eq!(log.checkpoints, every_1000);
    // Frame 0 at the start, then every 2,000 steps.
    assert_eq!(p.frames.len(), 1 + log.frames);
    assert_eq!(log.frames as u64, push.end_step / 2_000);
    assert!(p.frames.iter().skip(1).all(|f| f.step % 2_000 == 0));
    // A row every 100 steps, each with every column.
    assert_eq!(p.rows.len() as u64, push.end_step / 100);
    assert!(p.rows.iter().all(|r| r.len() == p.columns.len()));
}

/// The final frame of a run that ends off the frame period is taken by `complete`, of the last
/// stage as the final row is (it was one past it: the last HDF5 frame's stage differed from
/// the series' numbering of the same stage).
#[test]
fn the_final_frame_is_of_the_last_stage() {
    // The fill ends on a multiple of 500 steps; 3,100 more never end on a frame (2,000).
    let mut run = new_run(&tiny_push().replace("steps = 3000", "steps = 3100"));
    run.advance(&mut Quiet, None).unwrap();
    assert!(run.complete().unwrap(), "a final frame is taken");
    let p = run.progress();
    let (frame, row) = (p.frames.last().unwrap(), p.rows.last().unwrap());
    assert_eq!(frame.step, run.state().step);
    assert_eq!(frame.stage, 1);
    assert_eq!(frame.stage as f64, row[2]);
}

/// A stage's strike-off removes every body whose centre is above the level before the stage's
/// first step, and the stage log counts them.
#[test]
fn a_strike_off_removes_the_bodies_above_its_level_at_the_stage_start() {
    let level = 0.012;
    let text = tiny_push().replace(
        "name = \"push\"\ntype = \"run\"",
        &format!("name = \"push\"\ntype = \"run\"\nstrike_off = {level}"),
    );
    assert!(text.contains("strike_off"));
    let mut run = new_run(&text);
    let mut log = Log::default();
    run.advance(&mut log, None).unwrap();
    let (fill, push) = (&log.started[0], &log.started[1]);
    let struck = run.progress().stages[1].struck_off.unwrap();
    assert!(struck > 0, "the settled bed reaches above {level} m");
    assert_eq!(push.2, fill.2 - struck);
    assert!(push.3 <= level, "highest centre {} above {level}", push.3);
    assert!(run.progress().stages[0].struck_off.is_none());
}

/// Pausing, checkpointing, reading the checkpoint back and resuming it on a new run gives the
/// bitwise state and series of the straight run.
#[test]
fn a_paused_checkpointed_and_resumed_run_is_the_straight_run() {
    let text = tiny_push();
    let mut straight = new_run(&text);
    straight.advance(&mut Quiet, None).unwrap();
    straight.complete().unwrap();

    let mut first = new_run(&text);
    assert_eq!(
        first.advance(&mut Quiet, Some(7_350)).unwrap(),
        Advance::Paused
    );
    assert_eq!(first.state().step, 7_350);
    let dir = std::env::temp_dir().join(format!("granular-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_checkpoint(&dir, first.state(), first.progress()).unwrap();
    let (progress, state) = read_checkpoint(&dir).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    // Bitwise (the series holds NaN ratios before the first contact, which == would refuse).
    let encoded = |p: &Progress| bincode::serialize(p).unwrap();
    assert_eq!(encoded(&progress), encoded(first.progress()));
    let s = scenario::parse("tiny_push.toml", &text).unwrap();
    let mut second = Run::resume(s, text.clone(), progress, state, "cpu", 2, "f64").unwrap();
    assert_eq!(second.advance(&mut Quiet, None).unwrap(), Advance::Finished);
    second.complete().unwrap();
    assert_eq!(second.state().state_hash(), straight.state().state_hash());
    let bits =
        |rows: &[Vec<f64>]| -> Vec<u64> { rows.iter().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(
        bits(&second.progress().rows),
        bits(&straight.progress().rows)
    );
    assert_eq!(second.progress().stages, straight.progress().stages);
}

/// A bonded run (`tests/good/tiny_bonded.toml`) paused mid-crush, with bonds intact and broken,
/// checkpointed and resumed on 2 threads ends bitwise as the straight run on 1: the state, the
/// bonds and their break log, the series.
#[test]
fn a_bonded_run_resumed_from_its_checkpoint_is_the_straight_run() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/good/tiny_bonded.toml"
    ))
    .unwrap();
    let s = || scenario::parse("tiny_bonded.toml", &text).unwrap();
    let mut straight = Run::new(s(), text.clone(), "tiny_bonded.toml", "cpu", 1, "f64").unwrap();
    straight.advance(&mut Quiet, None).unwrap();
    straight.complete().unwrap();
    let end = straight.state().step;
    let mut first = Run::new(s(), text.clone(), "tiny_bonded.toml", "cpu", 1, "f64").unwrap();
    assert_eq!(
        first.advance(&mut Quiet, Some(end - 600)).unwrap(),
        Advance::Paused
    );
    let bonds = &first.state().contacts.bonds;
    assert!(
        !bonds.is_empty() && !bonds.breaks.is_empty(),
        "paused mid-crush"
    );
    let dir = std::env::temp_dir().join(format!("granular-bonded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_checkpoint(&dir, first.state(), first.progress()).unwrap();
    let (progress, state) = read_checkpoint(&dir).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let mut second = Run::resume(s(), text.clone(), progress, state, "cpu", 2, "f64").unwrap();
    assert_eq!(second.advance(&mut Quiet, None).unwrap(), Advance::Finished);
    second.complete().unwrap();
    assert_eq!(second.state().state_hash(), straight.state().state_hash());
    assert_eq!(
        second.state().contacts.bonds,
        straight.state().contacts.bonds
    );
    let bits =
        |rows: &[Vec<f64>]| -> Vec<u64> { rows.iter().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(
        bits(&second.progress().rows),
        bits(&straight.progress().rows)
    );
}

/// An observer's stop ends the run after the chunk it was asked at, with a checkpoint due
/// first; a resume of another scenario text is refused.
#[test]
fn a_stop_is_checkpointed_and_another_scenario_is_not_resumed() {
    let text = tiny_push();
    let mut run = new_run(&text);
    let mut log = Log {
        stop_after: Some(3),
        ..Log::default()
    };
    assert_eq!(run.advance(&mut log, None).unwrap(), Advance::Stopped);
    assert_eq!(log.chunks, 3);
    assert_eq!(log.checkpoints.last(), Some(&run.state().step));
    let edited = text.replace("steps = 3000", "steps = 3001");
    let s = scenario::parse("tiny_push.toml", &edited).unwrap();
    let refused = Run::resume(
        s,
        edited,
        run.progress().clone(),
        run.state().clone(),
        "cpu",
        1,
        "f64",
    );
    assert!(matches!(refused, Err(Error::Input(m)) if m.contains("scenario differs")));
}

/// A checkpoint of the previous format (GRNRUN03: stage logs without `placed`) is refused with a
/// message naming its format, never misread.
#[test]
fn a_checkpoint_of_the_previous_format_is_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("granular_old_ckpt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut bytes = b"GRNRUN03".to_vec();
    bytes.extend([0u8; 64]);
    std::fs::write(dir.join(CHECKPOINT_FILE), bytes).unwrap();
    let e = read_checkpoint(&dir).unwrap_err().to_string();
    assert!(
        e.contains("older granular (format GRNRUN03") && e.contains("--force"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Pauses at every stage end.
struct StageByStage;

impl Observer for StageByStage {
    fn pause_at_stage_end(&self) -> bool {
        true
    }
}

/// A run paused at each stage's end stops exactly where the stage log says the stage ended,
/// before the next stage starts, and continues to the straight run's state bit for bit.
#[test]
fn a_run_paused_at_each_stage_end_is_the_straight_run() {
    let text = tiny_push();
    let mut straight = new_run(&text);
    straight.advance(&mut Quiet, None).unwrap();
    let mut staged = new_run(&text);
    assert_eq!(
        staged.advance(&mut StageByStage, None).unwrap(),
        Advance::StageEnded
    );
    let p = staged.progress();
    assert_eq!((p.stage, p.stage_started, p.stages.len()), (1, false, 1));
    assert_eq!(staged.state().step, p.stages[0].end_step);
    // The last stage's end is the run's end, not a pause.
    assert_eq!(
        staged.advance(&mut StageByStage, None).unwrap(),
        Advance::Finished
    );
    assert_eq!(staged.state().state_hash(), straight.state().state_hash());
}

/// A stage's material change acts from its first step: a two-disk clump lying on a floor under
/// gravity tilted 20 deg stays where friction 0.5 > tan 20 deg holds it, and once the next stage
/// sets its friction to 0 it slides without rotating at a = g sin 20 deg (no damping acts on
/// it then: the local damping is 0 and a frictionless slide keeps both contacts at rest
/// normally).
#[test]
fn a_stage_material_change_lets_a_held_clump_slide_at_g_sin_theta() {
    let theta = 20f64.to_radians();
    let g = 9.81;
    let text = format!(
        r#"[input]
version = 1
[simulation]
time_step = 1e-5
local_damping = 0.0
gravity = [{gx:?}, {gy:?}]
[[materials]]
name = "grain"
density = 1000.0
kn = 1.0e5
ks = 1.0e5
friction = 0.5
normal_damping = 0.5
shear_damping = 0.5
[[materials]]
name = "steel"
rigid = true
friction = 0.5
[[clumps]]
name = "pair"
disks = [[0.0, 0.0, 2.0e-3], [4.0e-3, 0.0, 2.0e-3]]
[[walls]]
name = "floor"
  [[walls.elements]]
  type = "segment"
  material = "steel"
  start = [1.0, 0.0]
  end = [-1.0, 0.0]
[[particles]]
material = "grain"
region = [[0.0, 0.0], [0.03, 0.009]]
count = 1
clump = "pair"
scale = {{ min = 1.0, max = 1.0 }}
[[stages]]
name = "hold"
type = "run"
steps = 20000
[[stages]]
name = "slide"
type = "run"
steps = 10000
  [[stages.materials]]
  name = "grain"
  friction = 0.0
[output]
record_every = 1000
"#,
        gx = g * theta.sin(),
        gy = -g * theta.cos()
    );
    let s = scenario::parse("slide.toml", &text).unwrap();
    let mut run = Run::new(s, text.clone(), "slide.toml", "cpu", 1, "f64").unwrap();
    #[derive(Default)]
    struct Starts(Vec<(f64, f64, f64, f64)>);
    impl Observer for Starts {
        fn stage_started(&mut self, v: &View) {
            let b = &v.state.particles.bodies;
            self.0
                .push((v.state.time, b.vel[0].x, b.pos[0].x, b.omega[0]));
        }
    }
    let mut starts = Starts::default();
    run.advance(&mut starts, None).unwrap();
    let (hold, slide) = (starts.0[0], starts.0[1]);
    let b = &run.state().particles.bodies;
    // Held: landed and at rest on the slope (friction 0.5 against the 0.36 it needs).
    assert!(
        slide.1.abs() < 1e-6,
        "still moving at the slide's start: {}",
        slide.1
    );
    assert!(
        (slide.2 - hold.2).abs() < 2e-3,
        "it moved {} m while held",
        slide.2 - hold.2
    );
    let t = run.state().time - slide.0;
    let a = (b.vel[0].x - slide.1) / t;
    let expected = g * theta.sin();
    assert!(
        (a / expected - 1.0).abs() < 1e-3,
        "slid at {a} m/s^2, expected g sin 20 = {expected}"
    );
    assert!(b.omega[0].abs() < 1e-6, "it rotated: {}", b.omega[0]);
    assert_eq!(run.state().materials.pair(0, 1).friction, 0.0);
}
