//! Running one lab test: its scenario text through the library's [`Run`] on the CPU, with the
//! series and every stage's end kept for the analysis.

use crate::run::{Observer, Run, View};
use crate::scenario;
use crate::Error;
use granular_core::backend::tool_loads_of;
use granular_core::state::State;

/// A wall body's load and displacement at one moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallReading {
    /// Force of the wall on the material [N].
    pub force: [f64; 2],
    /// Displacement of the wall from its start [m].
    pub displacement: [f64; 2],
}

/// The end of one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageEnd {
    /// The stage's name.
    pub name: String,
    /// Step at its end.
    pub step: u64,
    /// Whether a settle stage reached its ratio (None for a run stage).
    pub converged: Option<bool>,
    /// The walls by name at the stage's end.
    pub walls: Vec<(String, WallReading)>,
}

impl StageEnd {
    /// The reading of wall `name`.
    pub fn wall(&self, name: &str) -> WallReading {
        self.walls
            .iter()
            .find(|w| w.0 == name)
            .map(|w| w.1)
            .unwrap_or_else(|| panic!("the lab scenario has the wall {name}"))
    }
}

/// A finished lab run.
pub struct LabRun {
    /// The scenario text it ran.
    pub text: String,
    /// The scenario parsed from it.
    pub scenario: crate::scenario::Scenario,
    /// The series' column names.
    pub columns: Vec<String>,
    /// The series' rows.
    pub rows: Vec<Vec<f64>>,
    /// Every stage's end, in order.
    pub stages: Vec<StageEnd>,
    /// The final state.
    pub state: State,
    /// Wall-clock seconds of stepping.
    pub wall_clock_s: f64,
}

impl LabRun {
    /// The series column `name` (panics on a name the generator did not write: a bug).
    pub fn column(&self, name: &str) -> Vec<f64> {
        let k = self
            .columns
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("the lab scenario records {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }

    /// The end of stage `name`.
    pub fn stage(&self, name: &str) -> &StageEnd {
        self.stages
            .iter()
            .find(|s| s.name == name)
            .unwrap_or_else(|| panic!("the lab scenario has the stage {name}"))
    }
}

struct Ends(Vec<StageEnd>);

impl Observer for Ends {
    fn stage_finished(&mut self, v: &View) {
        let log = v.progress.stages.last().expect("a stage ended");
        let walls = tool_loads_of(v.state)
            .into_iter()
            .map(|b| {
                (
                    b.name.clone(),
                    WallReading {
                        force: [b.force.x, b.force.y],
                        displacement: [b.displacement.x, b.displacement.y],
                    },
                )
            })
            .collect();
        self.0.push(StageEnd {
            name: log.name.clone(),
            step: v.state.step,
            converged: log.converged,
            walls,
        });
    }
}

/// Runs the scenario `text` (named `name` in messages) to its end on one CPU thread: the lab
/// spreads its runs over the cores, one run a thread, so results do not depend on the count.
pub fn run_lab(name: &str, text: String) -> Result<LabRun, Error> {
    let s = scenario::parse(name, &text).map_err(|e| Error::Input(e.to_string()))?;
    let mut run = Run::new(s, text.clone(), name, "cpu", 1, "f64")?;
    let mut ends = Ends(Vec::new());
    run.advance(&mut ends, None)?;
    run.complete()?;
    let p = run.progress();
    Ok(LabRun {
        text,
        scenario: run.scenario().clone(),
        columns: p.columns.clone(),
        rows: p.rows.clone(),
        stages: ends.0,
        wall_clock_s: p.wall_clock_s,
        state: run.state().clone(),
    })
}

/// Ordinary least-squares line y = a + b x through the points: (a, b). (The envelope and the
/// heap regress height or strength on x; `rig::analysis::fit_line` is the total least squares
/// of the rupture line, a different fit.)
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

/// The top of the bed: the median over columns `bin` wide across [x0, x1] of the highest pebble
/// top in each (empty columns left out).
pub fn bed_surface(state: &State, x0: f64, x1: f64, bin: f64) -> Option<f64> {
    let tops = column_tops(state, x0, x1, bin);
    let mut t: Vec<f64> = tops.into_iter().flatten().collect();
    if t.is_empty() {
        return None;
    }
    t.sort_by(f64::total_cmp);
    Some(t[t.len() / 2])
}

/// The highest pebble top in each column `bin` wide across [x0, x1] (None: no pebble).
pub fn column_tops(state: &State, x0: f64, x1: f64, bin: f64) -> Vec<Option<f64>> {
    let n = (((x1 - x0) / bin).floor() as usize).max(1);
    let mut tops = vec![None::<f64>; n];
    let p = &state.particles.pebbles;
    for k in 0..p.len() {
        let x = p.pos[k].x;
        if x < x0 || x >= x1 {
            continue;
        }
        let c = (((x - x0) / bin) as usize).min(n - 1);
        let top = p.pos[k].y + p.radius[k];
        tops[c] = Some(tops[c].map_or(top, |t: f64| t.max(top)));
    }
    tops
}
