//! The particle samples the rig analyses need, kept while a run goes (deterministic: at stage
//! starts and at series rows, so a resumed run takes the same ones): `start` (the tool has not
//! moved yet), `reset` (the tool's x displacement, the trolley's travel, first reached
//! `reset_displacement`) and `window_end` (`window` further).

use crate::frame::{frame_of, Frame};
use crate::scenario::{self, AnalysisSpec, Scenario, ToolKind};
use granular_core::backend::tool_loads_of;
use granular_core::math::Vec2;
use granular_core::state::State;
use serde::{Deserialize, Serialize};

/// A sample of the particles kept for the analyses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisSnapshot {
    /// "start", "reset" or "window_end".
    pub label: String,
    /// The tool's displacement then [m].
    pub displacement: [f64; 2],
    /// The particles and contacts.
    pub frame: Frame,
}

/// The analysed tool.
pub struct Resolved {
    /// The `[analysis]` settings (defaults if the table is absent).
    pub spec: AnalysisSpec,
    /// Its name.
    pub tool: String,
    /// Blade or bucket.
    pub kind: ToolKind,
}

/// The tool to analyse, if the analyses are on and there is one.
pub fn resolve(s: &Scenario) -> Option<Resolved> {
    let spec = s.analysis.clone().unwrap_or_default();
    if !spec.enabled {
        return None;
    }
    let tool = match &spec.tool {
        Some(t) => t.clone(),
        None => {
            let names: Vec<&String> = s
                .blades
                .iter()
                .map(|b| &b.name)
                .chain(s.buckets.iter().map(|b| &b.name))
                .collect();
            if names.len() != 1 {
                return None;
            }
            names[0].clone()
        }
    };
    let kind = scenario::tool_kind(s, &tool)?;
    Some(Resolved { spec, tool, kind })
}

/// The displacement of the tool named `tool`, if there is one.
pub fn displacement_of(state: &State, tool: &str) -> Option<Vec2> {
    tool_loads_of(state)
        .iter()
        .find(|b| b.name == tool)
        .map(|b| b.displacement)
}

/// Takes the analysis snapshots due at this moment (`stage_start`: the start of a stage, before
/// its first step; else a series row).
pub fn capture(
    s: &Scenario,
    state: &State,
    stage: usize,
    snaps: &mut Vec<AnalysisSnapshot>,
    stage_start: bool,
) {
    let Some(r) = resolve(s) else { return };
    let Some(d) = displacement_of(state, &r.tool) else {
        return;
    };
    let has = |snaps: &[AnalysisSnapshot], l: &str| snaps.iter().any(|x| x.label == l);
    let take = |label: &str| AnalysisSnapshot {
        label: label.into(),
        displacement: [d.x, d.y],
        frame: frame_of(state, 0, stage),
    };
    // The travel of the trolley: the x displacement (a free bucket arm also moves in y while
    // it settles onto the bed).
    let moved = d.x.abs();
    if stage_start && moved == 0.0 {
        snaps.retain(|x| x.label != "start");
        snaps.push(take("start"));
        return;
    }
    if !has(snaps, "start") && moved > 0.0 {
        snaps.push(take("start"));
    }
    if !has(snaps, "reset") && moved >= r.spec.reset_displacement {
        snaps.push(take("reset"));
    } else if let Some(reset) = snaps.iter().find(|x| x.label == "reset") {
        let at = reset.displacement[0].abs();
        if !has(snaps, "window_end") && moved >= at + r.spec.window {
            snaps.push(take("window_end"));
        }
    }
}
