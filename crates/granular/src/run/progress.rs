//! A run's progress: the stage, the stage logs, the record and frame counters, the series and the
//! frames so far. It is checkpointed beside the engine state, so that a resumed run continues
//! bitwise: every decision of the loop depends only on the state and the progress, never on
//! wall-clock time or on where the run was interrupted.

use crate::frame::Frame;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};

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
    /// Bodies removed at its start to make room for the blades put into the bed then
    /// (`[[blades]] placed_at`).
    pub placed: Option<usize>,
    /// Bonds installed at its start (`[[stages.install_bonds]]`).
    #[serde(default)]
    pub bonded: Option<usize>,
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
    pub analysis: Vec<crate::samples::AnalysisSnapshot>,
    /// What the constant-depth mode removed so far.
    pub removed: RemovalLog,
    /// The stored bed (`[bed]`) the run started from or stores.
    pub bed: Option<super::bed::BedPlan>,
}

impl Progress {
    /// The invariants the stage loop indexes by, against the scenario the run belongs to: a
    /// progress record crafted or damaged past its checksum is refused, not panicked on.
    pub fn check_against(&self, s: &Scenario) -> Result<(), String> {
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

/// The hash of a scenario text a checkpoint records (FNV-1a: stable across builds and
/// platforms): `resume` refuses a run whose scenario.toml was edited since.
pub fn text_hash(text: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}
