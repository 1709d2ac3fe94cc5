//! Benchmark systems of what users run (`granular bench --preset blade-corn-10k`), beside the
//! core's `settle-*` beds of single disks: a thesis tool case at a size a laptop times in minutes.
//!
//! `blade-corn-N`: N two-disk corn clumps of `materials/corn.toml` (Table 4.1's simulated corn:
//! kn = ks = 420 kN/m per entity, 855 kg/m^3, mu 0.10, corn-steel 14.3 deg, 0.2 m thick, local
//! damping 0.7, PFC's time step with safety 0.8) rained over a steel box 1.3 m long (the README's
//! thesis case) at a solid fraction of 0.45, numbered in rows once placed (`sort_bodies`, as the
//! thesis scenarios are) and settled; a vertical blade (alpha 90, H 0.5 m,
//! 10 mm thick, tip 0.3 m from the left wall, h = 40 % of the bed's height) is then put into the
//! settled bed (`placed_at`) and cuts at 10 mm/s with the energy ledger on.
//! `blade-corn-cemented-N`: the same bed of `materials/corn_cemented.toml` (the corn with
//! its parallel bonds), bonded at the start of the cut.

use crate::lab::material;

/// The corn of the lab (the same file `granular calibrate` measures).
const CORN: &str = include_str!("../../../materials/corn.toml");
/// The same corn cemented by parallel bonds (`docs/bonds.md`).
const CORN_CEMENTED: &str = include_str!("../../../materials/corn_cemented.toml");

/// A blade preset: its name, clump count and material file (path, text).
pub struct BladePreset {
    /// `--preset` name.
    pub name: &'static str,
    /// Two-disk clumps rained.
    pub clumps: usize,
    /// The lab material file's path, as messages name it.
    pub material_file: &'static str,
    /// Its text.
    pub material: &'static str,
}

/// The blade presets: the corn, and the same bed of the corn cemented by parallel bonds
/// installed at the cut (the bonds' cost per particle-step against the unbonded bed).
pub const BLADE_PRESETS: &[BladePreset] = &[
    BladePreset {
        name: "blade-corn-10k",
        clumps: 10_000,
        material_file: "materials/corn.toml",
        material: CORN,
    },
    BladePreset {
        name: "blade-corn-cemented-10k",
        clumps: 10_000,
        material_file: "materials/corn_cemented.toml",
        material: CORN_CEMENTED,
    },
];

/// The box length [m].
const LENGTH: f64 = 1.3;
/// The rained layer's solid fraction (as the thesis matrix's beds).
const RAIN_FRACTION: f64 = 0.45;
/// The settled bed's expected porosity (measured in the lab: 0.158).
const BED_POROSITY: f64 = 0.16;

/// The blade preset of that name, or `None` for another name.
pub fn blade_preset(name: &str) -> Option<&'static BladePreset> {
    BLADE_PRESETS.iter().find(|p| p.name == name)
}

/// The scenario of `blade-corn-N` with `clumps` grains: stages "fill" (settle to 1e-3 within
/// `fill_steps`), "place" (the blade enters; settle to 1e-3 within [`place_steps`]) and "cut"
/// (`cut_steps` at 10 mm/s).
pub fn blade_corn_scenario(clumps: usize, seed: u64, fill_steps: u64, cut_steps: u64) -> String {
    blade_scenario(&BLADE_PRESETS[0], clumps, seed, fill_steps, cut_steps)
}

/// The scenario of a blade preset with `clumps` grains (see [`blade_corn_scenario`]); a bonded
/// material's bonds are installed at the start of the cut.
pub fn blade_scenario(
    preset: &BladePreset,
    clumps: usize,
    seed: u64,
    fill_steps: u64,
    cut_steps: u64,
) -> String {
    let corn = material::parse(preset.material_file, preset.material).expect("a shipped material");
    let area = clumps as f64 * corn.grain_size().mean_area;
    let rain_top = 0.003 + area / RAIN_FRACTION / (LENGTH - 0.006);
    let surface = area / (1.0 - BED_POROSITY) / LENGTH;
    let depth = 0.4 * surface;
    let mut t = format!(
        "[input]\nversion = 1\ntitle = \"blade-corn-{clumps}\"\n\n{}",
        corn.sections(seed, "sort_bodies = true\n")
    );
    t += &format!(
        r#"[[walls]]
name = "box"
  [[walls.elements]]
  type = "box"
  material = "steel"
  lo = [0.0, 0.0]
  hi = [{LENGTH:?}, {:?}]

[[blades]]
name = "blade"
material = "steel"
height = 0.5
alpha_deg = 90.0
depth = {depth:?}
thickness = 0.01
tip_x = 0.3
surface_y = {surface:?}
placed_at = "place"

"#,
        rain_top + 0.05
    );
    t += &corn.rain([[0.003, 0.003], [LENGTH - 0.003, rain_top]], clumps, None);
    let settle = |name: &str, max_steps: u64| {
        format!(
            "[[stages]]\nname = \"{name}\"\ntype = \"settle\"\nratio = 1e-3\ncheck_every = 1000\nmax_steps = {max_steps}\n\n"
        )
    };
    t += &settle("fill", fill_steps);
    t += &settle("place", place_steps(fill_steps));
    t += &format!(
        "[[stages]]\nname = \"cut\"\ntype = \"run\"\nsteps = {cut_steps}\n{}  [[stages.motion]]\n  wall = \"blade\"\n  velocity = [0.01, 0.0, 0.0]\n",
        if corn.bond.is_some() { corn.loading() } else { String::new() }
    );
    t
}

/// The most steps the bed settles for round the blade once it entered: 10,000, or the fill's
/// limit when that is smaller (a short benchmark).
pub fn place_steps(fill_steps: u64) -> u64 {
    fill_steps.min(10_000)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The preset is a valid scenario whose bed holds the clumps asked for (two disks each) and
    /// whose blade waits above the rain until the place stage.
    #[test]
    fn the_blade_preset_is_a_valid_scenario_of_its_size() {
        let text = blade_corn_scenario(300, 1, 1000, 100);
        let s = crate::scenario::parse("blade-corn.toml", &text).unwrap();
        let state = crate::build::build_state(&s).unwrap();
        assert_eq!(state.particles.bodies.len(), 300);
        assert_eq!(state.particles.pebbles.len(), 600);
        assert_eq!(s.blades[0].placed_at.as_deref(), Some("place"));
        assert!(state.params.track_energy);
        // Numbered in rows as the thesis scenarios are (a rained bed unsorted steps ~1.4x slower).
        assert!(s.simulation.sort_bodies);
    }

    /// The cemented preset is the same bed (the same grains from the same seed) with the bonds
    /// installed at the cut.
    #[test]
    fn the_cemented_preset_is_the_corn_bed_bonded_at_the_cut() {
        let plain = blade_scenario(&BLADE_PRESETS[0], 300, 1, 1000, 100);
        let text = blade_scenario(
            blade_preset("blade-corn-cemented-10k").unwrap(),
            300,
            1,
            1000,
            100,
        );
        let (a, b) = (
            crate::scenario::parse("a.toml", &plain).unwrap(),
            crate::scenario::parse("b.toml", &text).unwrap(),
        );
        let (sa, sb) = (
            crate::build::build_state(&a).unwrap(),
            crate::build::build_state(&b).unwrap(),
        );
        assert_eq!(sa.particles.bodies.pos, sb.particles.bodies.pos);
        assert!(a.bonds.is_empty() && a.stages[2].install_bonds.is_empty());
        assert_eq!(b.bonds.len(), 1);
        assert_eq!(b.stages[2].install_bonds.len(), 1);
    }
}
