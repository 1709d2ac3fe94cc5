//! Stored beds (`[bed]`): the run that makes a bed and a run from it end bitwise the same; a
//! case with another blade (entering the bed later) starts from it; a bed of another scenario,
//! of another format version, or damaged, is refused with a message naming the file.

use crate::cli_common::{run, scratch, text};
use granular::run::{load_scenario, Advance, Quiet, Run, BED_MAGIC};
use std::path::Path;

/// A 0.3 m box filled with ~250 disks, a blade of rake `alpha` put in at the "place" stage and
/// pushed at 0.1 m/s; the bed is stored after "fill".
fn case(alpha: f64, solid_fraction: f64) -> String {
    format!(
        r#"[input]
version = 1
[simulation]
time_step = 2e-5
seed = 3
thickness = 0.2
local_damping = 0.7
[[materials]]
name = "grain"
density = 855.0
kn = 4.2e5
ks = 4.2e5
friction = 0.3
[[materials]]
name = "steel"
rigid = true
friction = 0.2
[[walls]]
name = "box"
  [[walls.elements]]
  type = "box"
  material = "steel"
  lo = [0.0, 0.0]
  hi = [0.3, 0.3]
[[blades]]
name = "blade"
material = "steel"
height = 0.15
alpha_deg = {alpha}
depth = 0.04
thickness = 0.01
tip_x = 0.1
surface_y = 0.08
placed_at = "place"
[[particles]]
material = "grain"
region = [[0.002, 0.002], [0.298, 0.12]]
solid_fraction = {solid_fraction}
radius = {{ min = 2.5e-3, max = 3.5e-3 }}
[[stages]]
name = "fill"
type = "settle"
ratio = 1e-2
check_every = 250
max_steps = 4000
[[stages]]
name = "place"
type = "run"
steps = 500
[[stages]]
name = "cut"
type = "run"
steps = 1000
  [[stages.motion]]
  wall = "blade"
  velocity = [0.1, 0.0, 0.0]
[bed]
file = "beds/box.bed"
after = "fill"
[output]
record_every = 250
"#
    )
}

/// A run of `text` written to `dir/name`, built (from the bed when it exists).
fn new_run(dir: &Path, name: &str, text: &str) -> Result<Run, granular::Error> {
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    let (s, text) = load_scenario(&file).unwrap();
    Run::new(s, text, &file.display().to_string(), "cpu", 1, "f64")
}

fn finish(mut run: Run) -> Run {
    assert_eq!(run.advance(&mut Quiet, None).unwrap(), Advance::Finished);
    run
}

/// `granular check` counts only the stages after a stored bed, at the bed's time step, times
/// the step on the bed and says so (it counted the fill again, at the generated sample's step).
#[test]
fn check_counts_the_stages_after_a_stored_bed() {
    let dir = scratch("stored_bed_check");
    let file = dir.join("a.toml");
    std::fs::write(&file, case(90.0, 0.4)).unwrap();
    let f = file.to_str().unwrap();
    let o = run(&["check", f]);
    let before = text(&o);
    assert_eq!(o.status.code(), Some(0), "{before}");
    assert!(before.contains("not stored yet"), "{before}");
    assert!(before.contains("steps:      1750 to 5500"), "{before}");
    let o = run(&[
        "run",
        f,
        "--out",
        dir.join("out").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = run(&["check", f]);
    let after = text(&o);
    assert_eq!(o.status.code(), Some(0), "{after}");
    assert!(
        after.contains(
            "fill: settle to ratio 0.01 (at most 4000 steps) (in the stored bed: not run again)"
        ),
        "{after}"
    );
    assert!(after.contains("steps:      1500 to 1500"), "{after}");
    assert!(
        after.contains("s in the stored bed") && after.contains("timed on the stored bed"),
        "{after}"
    );
}

#[test]
fn a_run_from_a_stored_bed_ends_bitwise_as_the_run_that_made_it() {
    let dir = scratch("stored_bed_bitwise");
    let text = case(90.0, 0.4);
    let bed = dir.join("beds/box.bed");
    let maker = new_run(&dir, "a.toml", &text).unwrap();
    assert_eq!(
        maker.state().step,
        0,
        "no bed yet: the run starts from the rain"
    );
    let maker = finish(maker);
    assert!(bed.exists(), "the bed is stored at the end of \"fill\"");
    let fill = &maker.progress().stages[0];
    assert!(
        fill.end_step > 1000,
        "the fill settled for {} steps",
        fill.end_step
    );

    let from_bed = new_run(&dir, "a.toml", &text).unwrap();
    assert_eq!(
        from_bed.state().step,
        fill.end_step,
        "starts at the bed's end"
    );
    assert_eq!(from_bed.progress().stage, 1);
    let from_bed = finish(from_bed);
    let (a, b) = (maker.state(), from_bed.state());
    assert_eq!(a.step, b.step);
    assert_eq!(
        a.state_hash(),
        b.state_hash(),
        "bitwise the same continuation"
    );
    assert_eq!(a.energy, b.energy);
    let bits = |r: &Run| -> Vec<Vec<u64>> {
        let rows = &r.progress().rows;
        rows.iter()
            .map(|row| row.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&maker), bits(&from_bed), "the series, bit for bit");
    assert_eq!(maker.progress().stages, from_bed.progress().stages);
}

#[test]
fn a_bed_is_shared_by_another_blade_and_refused_by_another_scenario() {
    let dir = scratch("stored_bed_shared");
    let maker = finish(new_run(&dir, "a90.toml", &case(90.0, 0.4)).unwrap());
    let bed_end = maker.progress().stages[0].end_step;

    // Another blade (rake 60 deg), entering at "place": the same bed, its own blade.
    let raked = new_run(&dir, "a60.toml", &case(60.0, 0.4)).unwrap();
    assert_eq!(
        raked.state().step,
        bed_end,
        "the 60 deg case starts from the 90 deg case's bed"
    );
    let raked = finish(raked);
    let blade = granular_core::backend::tool_loads_of(raked.state())
        .into_iter()
        .find(|t| t.name == "blade")
        .unwrap();
    assert!(
        blade.force.x > 0.1,
        "the raked blade pushes the bed's grains: {} N",
        blade.force.x
    );
    assert!(
        (blade.displacement.x - 0.1 * 1000.0 * 2e-5).abs() < 1e-12,
        "and moved its own stroke from its own pose: {}",
        blade.displacement.x
    );
    assert!(raked.progress().stages[1].placed.is_some());

    // Another fill (a different solid fraction) is refused, naming the file.
    let err = new_run(&dir, "denser.toml", &case(90.0, 0.45))
        .err()
        .expect("a bed of another fill is refused")
        .to_string();
    assert!(
        err.contains("bed.file") && err.contains("box.bed") && err.contains("differs"),
        "{err}"
    );

    // Another format version, and a damaged file.
    let path = dir.join("beds/box.bed");
    let good = std::fs::read(&path).unwrap();
    let mut other = good.clone();
    other[..8].copy_from_slice(b"GRNBED00");
    std::fs::write(&path, &other).unwrap();
    let err = new_run(&dir, "a90.toml", &case(90.0, 0.4))
        .err()
        .expect("another format is refused")
        .to_string();
    let version = String::from_utf8_lossy(&BED_MAGIC[6..8]).to_string();
    assert!(
        err.contains("format 00") && err.contains(&format!("reads format {version}")),
        "{err}"
    );
    let mut damaged = good.clone();
    let mid = damaged.len() / 2;
    damaged[mid] ^= 1;
    std::fs::write(&path, &damaged).unwrap();
    let err = new_run(&dir, "a90.toml", &case(90.0, 0.4))
        .err()
        .expect("a damaged bed is refused")
        .to_string();
    assert!(err.contains("damaged") && err.contains("box.bed"), "{err}");
}

/// The shipped blade cases of a material in one box share one bed: every rake, the depths of
/// that box and the constant-depth mode have the same key (they differ only after the fill); a
/// longer box (deeper cuts) and the other grain have their own.
#[test]
fn the_thesis_blade_cases_of_a_material_share_one_bed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/thesis");
    let key = |name: &str| {
        let (s, _) = load_scenario(&root.join(name)).unwrap();
        let spec = s.bed.as_ref().expect("a [bed]");
        let after = s.stages.iter().position(|x| x.name == spec.after).unwrap();
        (
            spec.file.clone(),
            granular::run::bed_key(&s, after, "cpu", "f64").unwrap(),
        )
    };
    let corn = key("blade_corn_a90_h200.toml");
    for other in [
        "blade_corn_a60_h100.toml",
        "blade_corn_a70_h150.toml",
        "blade_corn_a90_h200_constant_depth.toml",
    ] {
        assert_eq!(key(other), corn, "{other} shares the corn bed");
    }
    let deep = key("blade_corn_a70_h350.toml");
    assert_eq!(key("blade_corn_a90_h350_constant_depth.toml"), deep);
    assert_ne!(deep.0, corn.0, "a longer box is another bed file");
    assert_ne!(deep.1, corn.1, "and another key");
    let wheat = key("blade_wheat_a90_h200.toml");
    assert_ne!(wheat.0, corn.0);
    assert_ne!(wheat.1, corn.1);
    assert_ne!(
        key("blade_corn_a90_h200.toml").1,
        {
            let (s, _) = load_scenario(&root.join("blade_corn_a90_h200.toml")).unwrap();
            granular::run::bed_key(&s, 0, "gpu", "f32").unwrap()
        },
        "a GPU bed is another bed"
    );
}
