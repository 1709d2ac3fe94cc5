//! A lab material file (`materials/corn.toml`): the grain's contact parameters, its grain-steel
//! contact, the grain's shape and size, the test boxes' sizes and the values the lab compares
//! with. It is written into each test's scenario as `[[materials]]`, `[[pairs]]`, `[[clumps]]`,
//! `[[bonds]]` and `[[particles]]`, so that a lab test is a scenario a user can run and edit.

use crate::scenario::{self, BondSection, KeyPath, MaterialSpec, SizeSpec};
use crate::Error;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A whole lab material file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabMaterial {
    /// The grain's material, with the keys of a scenario's `[[materials]]` entry.
    pub material: MaterialSpec,
    /// The grain-steel contact of every box wall, lid and tool.
    pub steel: SteelSpec,
    /// The grain's shape and size.
    pub grain: GrainSpec,
    /// Simulation settings shared by every test.
    #[serde(default)]
    pub simulation: LabSimulation,
    /// The values the lab compares with (calibration.json's `target`), by quantity name.
    #[serde(default)]
    pub targets: BTreeMap<String, Target>,
    /// Further columns shown in the report (e.g. `experimental`, `simulated`): name -> values.
    #[serde(default)]
    pub reference: BTreeMap<String, BTreeMap<String, Target>>,
    /// The bulk-density and packing test.
    #[serde(default)]
    pub density: DensitySpec,
    /// The confined-compression (oedometer) test.
    #[serde(default)]
    pub oedometer: OedometerSpec,
    /// The direct shear box (grain on grain, and grain on a steel plate).
    #[serde(default)]
    pub shear_box: ShearBoxSpec,
    /// The angle of repose.
    #[serde(default)]
    pub repose: ReposeSpec,
    /// The automatic fit (`granular calibrate` fits these parameters first).
    pub fit: Option<super::fit::FitSpec>,
    /// A bond between the grains (the keys of a scenario's `[[bonds]]` entry without `name`
    /// and `materials`): a cemented material. The oedometer and the shear box bond their
    /// packed samples at the start of the loading (the oedometer's first loading, the shear);
    /// the density and repose tests run unbonded.
    pub bond: Option<BondSection>,
}

/// `[steel]`: the grain-steel contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteelSpec {
    /// The steel entity's normal stiffness [N/m] (in series with the grain's; 0: the grain's alone).
    #[serde(default)]
    pub kn: f64,
    /// The steel entity's shear stiffness [N/m].
    #[serde(default)]
    pub ks: f64,
    /// Grain-steel friction coefficient (a per-pair value, not PFC's smaller of the two).
    pub friction: f64,
}

/// `[grain]`: a clump template with a scale distribution, or single disks with a radius one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainSpec {
    /// The clump's disks `[[x, y, r], ...]` [m] in the template frame.
    pub clump: Option<Vec<[f64; 3]>>,
    /// The clump's scale distribution.
    pub scale: Option<SizeSpec>,
    /// Single disks: the radius distribution [m].
    pub radius: Option<SizeSpec>,
}

/// `[simulation]` of a lab material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LabSimulation {
    /// Out-of-plane thickness [m] (the rig's 0.2 m).
    pub thickness: f64,
    /// PFC local damping.
    pub local_damping: f64,
    /// Time-step safety factor.
    pub safety_factor: f64,
    /// Base seed of the tests' samples.
    pub seed: u64,
    /// Mean unbalanced-force ratio of a settled sample.
    pub settle_ratio: f64,
    /// The grain's friction while the density, oedometer and shear-box samples are rained and
    /// packed (PFC practice for a denser packing); each test then runs at the grain's own
    /// friction (the heap, formed by flow, always at its own). None: packed at its own.
    pub fill_friction: Option<f64>,
}

impl Default for LabSimulation {
    fn default() -> Self {
        LabSimulation {
            thickness: 0.2,
            local_damping: 0.7,
            safety_factor: 0.8,
            seed: 1,
            settle_ratio: 1e-4,
            fill_friction: None,
        }
    }
}

/// A target: a value, or a band `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Target {
    /// One value.
    Value(f64),
    /// A band.
    Band([f64; 2]),
}

impl Target {
    /// How far `x` lies from the target (0 inside a band).
    pub fn miss(&self, x: f64) -> f64 {
        match *self {
            Target::Value(t) => x - t,
            Target::Band([lo, hi]) => {
                if x < lo {
                    x - lo
                } else if x > hi {
                    x - hi
                } else {
                    0.0
                }
            }
        }
    }
}

/// `[density]`: a box filled by rain and settled, measured inside; with a `bulk_density` target
/// the particle density is rescaled and the box re-settled until the bulk density is within
/// `tolerance` (the thesis's iteration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DensitySpec {
    /// Box width [m].
    pub width: f64,
    /// Settled bed height aimed at [m].
    pub height: f64,
    /// Bulk-density tolerance of the iteration [kg/m^3].
    pub tolerance: f64,
    /// Most iterations.
    pub max_iterations: usize,
}

impl Default for DensitySpec {
    fn default() -> Self {
        DensitySpec {
            width: 0.25,
            height: 0.15,
            tolerance: 0.1,
            max_iterations: 8,
        }
    }
}

/// `[oedometer]`: the thesis's confined compression (Sec. 4.4): a box `width` wide, a specimen
/// `height` high, a servo lid loading to `max_stress` and unloading to `min_stress` `cycles`
/// times; E' = (s_max - s_min) / (e_max - e_min) from the reloading of the 2nd and later loops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OedometerSpec {
    /// Box width [m].
    pub width: f64,
    /// Specimen height [m].
    pub height: f64,
    /// Upper stress of the loops [Pa].
    pub max_stress: f64,
    /// Lower stress of the loops [Pa].
    pub min_stress: f64,
    /// Load-unload cycles.
    pub cycles: usize,
    /// The lid's largest speed [m/s].
    pub lid_speed: f64,
}

impl Default for OedometerSpec {
    fn default() -> Self {
        OedometerSpec {
            width: 0.25,
            height: 0.08,
            max_stress: 80e3,
            min_stress: 10e3,
            cycles: 3,
            lid_speed: 0.02,
        }
    }
}

/// `[shear_box]`: the direct shear box (BS 1377; Sec. 4.5): two halves `length` long holding
/// `height` of material, a servo lid holding each normal stress, the upper half moved
/// `displacement` at `speed`; the steel variant has a steel plate for the lower half.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShearBoxSpec {
    /// Length of the halves [m].
    pub length: f64,
    /// Material height [m] (the shear plane at half of it; the steel variant holds the upper half).
    pub height: f64,
    /// The normal stresses of the envelope [Pa] (at least three).
    pub normal_stresses: Vec<f64>,
    /// Shear displacement [m].
    pub displacement: f64,
    /// Shear speed [m/s].
    pub speed: f64,
    /// The lid servo's velocity memory, 0 <= m < 1 (`granular_core::wall::Servo`): a
    /// proportional servo lags the dilating sample, the memory cuts that lag by 1 - m.
    pub lid_memory: f64,
    /// Whether to run the steel variant (the material-steel friction angle).
    pub steel: bool,
    /// Seeds of the grain-on-grain samples, one test per seed at each normal stress (empty: the
    /// one sample of `simulation.seed`): one sample's secant scatters by about a degree.
    pub seeds: Vec<u64>,
}

impl ShearBoxSpec {
    /// The seeds of the grain-on-grain samples: `seeds`, or `simulation_seed` alone.
    pub fn sample_seeds(&self, simulation_seed: u64) -> Vec<u64> {
        if self.seeds.is_empty() {
            vec![simulation_seed]
        } else {
            self.seeds.clone()
        }
    }
}

impl Default for ShearBoxSpec {
    fn default() -> Self {
        ShearBoxSpec {
            length: 0.375,
            height: 0.175,
            normal_stresses: vec![1e3, 2e3, 3e3],
            displacement: 0.018,
            speed: 0.0075,
            lid_memory: 0.9,
            steel: true,
            seeds: Vec::new(),
        }
    }
}

/// `[repose]`: the angle of repose of a heap against a vertical wall, made one of two ways:
/// `draw_down`, a column held by a gate, settled and let out as the gate lifts at `gate_speed`
/// (the thesis's lifted-cylinder variant), or `poured`, a stream `pour_width` wide falling
/// against the wall onto the growing heap (the thesis's method: grains added against a wall).
/// The angle is the least-squares slope of the free surface between 20 % and 80 % of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReposeSpec {
    /// How the heap is made.
    pub method: ReposeMethod,
    /// Number of grains (the thesis: 1,000).
    pub count: usize,
    /// Width of the column behind the gate [m] (draw-down).
    pub width: f64,
    /// The gate's lifting speed [m/s] (draw-down).
    pub gate_speed: f64,
    /// Width of the stream against the wall [m] (poured).
    pub pour_width: f64,
    /// Seeds of the heaps (the scatter over seeds is reported).
    pub seeds: Vec<u64>,
}

/// How a heap is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReposeMethod {
    /// A column let out by lifting a gate.
    DrawDown,
    /// A stream poured against the wall.
    Poured,
}

impl Default for ReposeSpec {
    fn default() -> Self {
        ReposeSpec {
            method: ReposeMethod::DrawDown,
            count: 1000,
            width: 0.2,
            gate_speed: 0.1,
            pour_width: 0.05,
            seeds: vec![1, 2, 3],
        }
    }
}

/// The grain's size statistics the generators size their boxes with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainSize {
    /// Length of the largest grain (the largest distance across two of its disks) [m].
    pub max_length: f64,
    /// Smallest disk radius [m].
    pub min_radius: f64,
    /// Mean grain area [m^2] (the union of the clump's disks at the mean scale squared).
    pub mean_area: f64,
}

/// Reads and checks a lab material file; errors are located `FILE:LINE:COL: key: ...`.
pub fn parse(file: &str, text: &str) -> Result<LabMaterial, Error> {
    let m: LabMaterial = toml::from_str(text)
        .map_err(|e| Error::Input(scenario::serde_error(file, text, &e).to_string()))?;
    m.check().map_err(|(path, msg)| {
        Error::Input(scenario::located(file, text, &path, &msg).to_string())
    })?;
    Ok(m)
}

type Bad = (KeyPath, String);

fn need(ok: bool, path: KeyPath, msg: impl Into<String>) -> Result<(), Bad> {
    if ok {
        Ok(())
    } else {
        Err((path, msg.into()))
    }
}

/// A count within [lo, hi]; `what` follows the range in the message.
fn count_in(path: KeyPath, v: usize, lo: usize, hi: usize, what: &str) -> Result<(), Bad> {
    need(
        (lo..=hi).contains(&v),
        path,
        format!("{v} is invalid: expected {lo} to {hi}{what}"),
    )
}

fn positive(path: KeyPath, v: f64, what: &str) -> Result<(), Bad> {
    need(
        v.is_finite() && v > 0.0,
        path,
        format!("{v} is invalid: expected {what} > 0"),
    )
}

/// The quantity names of calibration.json, with their units.
pub const QUANTITIES: [(&str, &str); 9] = [
    ("bulk_density", "kg/m^3"),
    ("porosity", "1"),
    ("coordination", "contacts per grain"),
    ("confined_modulus", "Pa"),
    ("friction_angle", "deg"),
    ("friction_angle_secant", "deg"),
    ("cohesion", "Pa"),
    ("wall_friction_angle", "deg"),
    ("repose_angle", "deg"),
];

impl LabMaterial {
    /// The checks a scenario's validation does not make (the material itself is checked again
    /// as each test's scenario, by the scenario's rules).
    fn check(&self) -> Result<(), Bad> {
        let r = scenario::root;
        if let Some(b) = &self.bond {
            need(
                b.name.is_empty(),
                r("bond").k("name"),
                "not allowed here: the lab names the grain's bond",
            )?;
            need(
                b.materials.iter().all(|m| m.is_empty()),
                r("bond").k("materials"),
                "not allowed here: the lab bonds the grain with itself",
            )?;
            scenario::check_bond_keys(r("bond"), b)?;
            need(
                b.model != granular_core::bond::BondKind::Contact
                    || self.material.law == granular_core::contact::LawKind::Linear,
                r("bond").k("model"),
                "\"contact\" is invalid with the grain's law: a contact bond needs the linear law",
            )?;
        }
        need(
            !self.material.rigid,
            r("material").k("rigid"),
            "true is invalid: expected the grain's (non-rigid) material",
        )?;
        need(
            self.material.name != "steel",
            r("material").k("name"),
            "\"steel\" is the walls' material: expected another name",
        )?;
        need(
            self.material
                .density
                .is_some_and(|d| d.is_finite() && d > 0.0),
            r("material").k("density"),
            "missing or not positive: expected the particle density [kg/m^3] > 0",
        )?;
        let st = r("steel");
        need(
            self.steel.friction.is_finite() && self.steel.friction >= 0.0,
            st.k("friction"),
            format!(
                "{} is invalid: expected a coefficient >= 0",
                self.steel.friction
            ),
        )?;
        for (k, v) in [("kn", self.steel.kn), ("ks", self.steel.ks)] {
            need(
                v.is_finite() && v >= 0.0,
                st.k(k),
                format!("{v} is invalid: expected a stiffness [N/m] >= 0"),
            )?;
        }
        let g = r("grain");
        match (&self.grain.clump, &self.grain.radius) {
            (Some(disks), None) => {
                need(
                    !disks.is_empty(),
                    g.k("clump"),
                    "[] is invalid: expected at least one disk",
                )?;
                for (i, d) in disks.iter().enumerate() {
                    positive(g.k("clump").i(i).i(2), d[2], "a radius [m]")?;
                    for (c, x) in d.iter().enumerate() {
                        need(
                            x.is_finite(),
                            g.k("clump").i(i).i(c),
                            "expected a finite number",
                        )?;
                    }
                }
                let scale = self.grain.scale.as_ref().ok_or((
                    g.k("scale"),
                    "missing: a clump needs scale = { distribution, min, max }".to_string(),
                ))?;
                size(g.k("scale"), scale)?;
            }
            (None, Some(radius)) => {
                need(
                    self.grain.scale.is_none(),
                    g.k("scale"),
                    "given with radius: expected scale only with clump",
                )?;
                size(g.k("radius"), radius)?;
            }
            (Some(_), Some(_)) => {
                return Err((
                    g.k("radius"),
                    "give clump (with scale) or radius, not both".into(),
                ))
            }
            (None, None) => {
                return Err((
                    g,
                    "missing: clump = [[x, y, r], ...] with scale, or radius".into(),
                ))
            }
        }
        let s = &self.simulation;
        let sp = r("simulation");
        positive(sp.k("thickness"), s.thickness, "a thickness [m]")?;
        need(
            (0.0..1.0).contains(&s.local_damping),
            sp.k("local_damping"),
            format!(
                "{} is invalid: expected 0 <= local_damping < 1",
                s.local_damping
            ),
        )?;
        need(
            s.safety_factor > 0.0 && s.safety_factor <= 1.0,
            sp.k("safety_factor"),
            format!(
                "{} is invalid: expected 0 < safety_factor <= 1",
                s.safety_factor
            ),
        )?;
        need(
            s.settle_ratio > 0.0 && s.settle_ratio < 1.0,
            sp.k("settle_ratio"),
            format!(
                "{} is invalid: expected 0 < settle_ratio < 1",
                s.settle_ratio
            ),
        )?;
        if let Some(f) = s.fill_friction {
            need(
                f.is_finite() && f >= 0.0,
                sp.k("fill_friction"),
                format!("{f} is invalid: expected a friction coefficient >= 0"),
            )?;
        }
        let names: Vec<&str> = QUANTITIES.iter().map(|q| q.0).collect();
        let targets = std::iter::once((r("targets"), &self.targets))
            .chain(self.reference.iter().map(|(k, v)| (r("reference").k(k), v)));
        for (p, t) in targets {
            for (k, v) in t {
                need(
                    names.contains(&k.as_str()),
                    p.k(k),
                    format!(
                        "unknown quantity \"{k}\": expected one of {}",
                        names.join(", ")
                    ),
                )?;
                let ok = match v {
                    Target::Value(x) => x.is_finite(),
                    Target::Band([lo, hi]) => lo.is_finite() && hi.is_finite() && lo <= hi,
                };
                need(
                    ok,
                    p.k(k),
                    "expected a finite value or a band [low, high] with low <= high",
                )?;
            }
        }
        self.check_boxes()?;
        self.check_fit()
    }

    fn check_fit(&self) -> Result<(), Bad> {
        let Some(f) = &self.fit else { return Ok(()) };
        let p = scenario::root("fit");
        need(
            !f.free.is_empty(),
            p.k("free"),
            "[] is invalid: expected at least one parameter",
        )?;
        count_in(p.k("max_evaluations"), f.max_evaluations, 2, 50, "")?;
        for (i, free) in f.free.iter().enumerate() {
            let q = free.quantity(self);
            if let Some(other) = f.free[..i]
                .iter()
                .find(|e| *e != free && e.quantity(self) == q)
            {
                return Err((
                    p.k("free").i(i),
                    format!(
                        "{free:?} and {other:?} are both fitted against {q}: expected one of them"
                    ),
                ));
            }
            need(
                f.free[..i].iter().all(|e| e != free),
                p.k("free").i(i),
                format!("{free:?} is given twice: expected each parameter once"),
            )?;
            let Some(Target::Value(t)) = self.targets.get(q) else {
                return Err((
                    p.k("free").i(i),
                    format!("fitting {free:?} needs targets.{q} = a value (not a band)"),
                ));
            };
            // What the parameter's range can reach at all: an angle of friction below 90 deg,
            // a repose between the flat and the vertical, a positive modulus.
            let reachable = match q {
                "confined_modulus" => *t > 0.0,
                _ => *t > 0.0 && *t < 60.0,
            };
            need(
                reachable,
                scenario::root("targets").k(q),
                format!(
                    "{t} is out of reach of the fit: expected {}",
                    if q == "confined_modulus" {
                        "a modulus [Pa] > 0"
                    } else {
                        "an angle between 0 and 60 deg"
                    }
                ),
            )?;
        }
        if f.free.contains(&super::fit::Free::Kn) {
            need(
                self.material.kn.is_some(),
                p.k("free"),
                "kn is free but [material] has no kn: expected a linear material",
            )?;
        }
        Ok(())
    }

    fn check_boxes(&self) -> Result<(), Bad> {
        let r = scenario::root;
        let d = self.grain_size().max_length;
        // A box a few grains across measures its walls, not the material.
        let fits = |p: KeyPath, v: f64, grains: f64| -> Result<(), Bad> {
            positive(p.clone(), v, "a length [m]")?;
            need(
                v >= grains * d,
                p,
                format!(
                    "{v} m is too small for the grains: expected at least {grains} grain lengths ({:.4} m)",
                    grains * d
                ),
            )
        };
        let dn = &self.density;
        fits(r("density").k("width"), dn.width, 8.0)?;
        fits(r("density").k("height"), dn.height, 6.0)?;
        positive(
            r("density").k("tolerance"),
            dn.tolerance,
            "a tolerance [kg/m^3]",
        )?;
        count_in(
            r("density").k("max_iterations"),
            dn.max_iterations,
            1,
            50,
            "",
        )?;
        let o = &self.oedometer;
        let op = r("oedometer");
        fits(op.k("width"), o.width, 8.0)?;
        fits(op.k("height"), o.height, 4.0)?;
        positive(op.k("min_stress"), o.min_stress, "a stress [Pa]")?;
        positive(op.k("lid_speed"), o.lid_speed, "a speed [m/s]")?;
        need(
            o.max_stress.is_finite() && o.max_stress > o.min_stress,
            op.k("max_stress"),
            format!(
                "{} is invalid: expected more than min_stress ({})",
                o.max_stress, o.min_stress
            ),
        )?;
        let why = " (E' is read from the 2nd loop on)";
        count_in(op.k("cycles"), o.cycles, 2, 10, why)?;
        let b = &self.shear_box;
        let bp = r("shear_box");
        fits(bp.k("length"), b.length, 8.0)?;
        fits(bp.k("height"), b.height, 4.0)?;
        positive(bp.k("speed"), b.speed, "a speed [m/s]")?;
        need(
            (0.0..1.0).contains(&b.lid_memory),
            bp.k("lid_memory"),
            format!(
                "{} is invalid: expected 0 <= lid_memory < 1 (the fraction of the lid's last velocity carried over)",
                b.lid_memory
            ),
        )?;
        positive(bp.k("displacement"), b.displacement, "a displacement [m]")?;
        for (k, seed) in b.seeds.iter().enumerate() {
            need(
                !b.seeds[..k].contains(seed),
                bp.k("seeds").i(k),
                format!("{seed} is listed twice: expected distinct seeds"),
            )?;
        }
        need(
            b.displacement <= 0.25 * b.length,
            bp.k("displacement"),
            format!(
                "{} is invalid: expected at most a quarter of the length",
                b.displacement
            ),
        )?;
        need(
            b.normal_stresses.len() >= 3,
            bp.k("normal_stresses"),
            format!(
                "{} stresses: expected at least three for the envelope",
                b.normal_stresses.len()
            ),
        )?;
        for (i, s) in b.normal_stresses.iter().enumerate() {
            positive(bp.k("normal_stresses").i(i), *s, "a normal stress [Pa]")?;
            need(
                i == 0 || *s > b.normal_stresses[i - 1],
                bp.k("normal_stresses").i(i),
                "expected increasing stresses",
            )?;
        }
        let rp = r("repose");
        let rs = &self.repose;
        count_in(rp.k("count"), rs.count, 50, 100_000, " grains")?;
        fits(rp.k("width"), rs.width, 6.0)?;
        fits(rp.k("pour_width"), rs.pour_width, 3.0)?;
        positive(rp.k("gate_speed"), rs.gate_speed, "a speed [m/s]")?;
        need(
            !rs.seeds.is_empty(),
            rp.k("seeds"),
            "[] is invalid: expected at least one seed",
        )?;
        Ok(())
    }

    /// The grain's size statistics.
    pub fn grain_size(&self) -> GrainSize {
        match (&self.grain.clump, &self.grain.radius) {
            (Some(disks), _) => {
                let s = self.grain.scale.as_ref().expect("checked");
                // The grain's length: the largest distance across two of its disks.
                let length = disks
                    .iter()
                    .flat_map(|a| {
                        disks
                            .iter()
                            .map(move |b| ((a[0] - b[0]).hypot(a[1] - b[1])) + a[2] + b[2])
                    })
                    .fold(0.0, f64::max);
                let union = granular_core::body::clump::union_properties(
                    &disks
                        .iter()
                        .map(|d| (granular_core::math::Vec2::new(d[0], d[1]), d[2]))
                        .collect::<Vec<_>>(),
                );
                let mean = mean_of(s);
                GrainSize {
                    max_length: length * s.max,
                    min_radius: disks.iter().map(|d| d[2]).fold(f64::MAX, f64::min) * s.min,
                    mean_area: union.area * (mean * mean + variance_of(s)),
                }
            }
            (None, Some(r)) => {
                let mean = mean_of(r);
                GrainSize {
                    max_length: 2.0 * r.max,
                    min_radius: r.min,
                    mean_area: std::f64::consts::PI * (mean * mean + variance_of(r)),
                }
            }
            _ => unreachable!("checked"),
        }
    }

    /// The grain's particle density [kg/m^3].
    pub fn density(&self) -> f64 {
        self.material.density.expect("checked")
    }

    /// The scenario sections of the material: `[simulation]` (with `extra` lines), the grain
    /// and steel `[[materials]]`, the grain-steel `[[pairs]]`, the `[[clumps]]` template and
    /// the grain's `[[bonds]]` kind ("bond").
    pub fn sections(&self, seed: u64, extra: &str) -> String {
        let s = &self.simulation;
        let m = toml::to_string(&self.material).expect("a material serialises");
        let mut t = format!(
            "[simulation]\nsafety_factor = {:?}\nthickness = {:?}\nlocal_damping = {:?}\nseed = {seed}\n{extra}\n[[materials]]\n{m}\n",
            s.safety_factor, s.thickness, s.local_damping
        );
        t += &format!(
            "[[materials]]\nname = \"steel\"\nrigid = true\nkn = {:?}\nks = {:?}\nfriction = {:?}\n\n",
            self.steel.kn, self.steel.ks, self.steel.friction
        );
        t += &format!(
            "[[pairs]]\nmaterials = [\"{}\", \"steel\"]\nfriction = {:?}\n\n",
            self.material.name, self.steel.friction
        );
        if let Some(disks) = &self.grain.clump {
            let d: Vec<String> = disks
                .iter()
                .map(|d| format!("[{:?}, {:?}, {:?}]", d[0], d[1], d[2]))
                .collect();
            t += &format!(
                "[[clumps]]\nname = \"grain\"\ndisks = [{}]\n\n",
                d.join(", ")
            );
        }
        if let Some(b) = &self.bond {
            let mut b = b.clone();
            b.name = "bond".into();
            b.materials = [self.material.name.clone(), self.material.name.clone()];
            t += &format!(
                "[[bonds]]\n{}\n",
                toml::to_string(&b).expect("a bond serialises")
            );
        }
        t
    }

    /// The material a sample is rained and packed with: the grain's friction at
    /// `simulation.fill_friction` when it is given.
    pub fn packing(&self) -> LabMaterial {
        let mut p = self.clone();
        if let Some(f) = self.simulation.fill_friction {
            p.material.friction = f;
        }
        p
    }

    /// The `[[stages.materials]]` entry that gives a packed sample the grain's own friction
    /// back from a stage on (empty without a fill friction).
    pub fn unpacking(&self) -> String {
        match self.simulation.fill_friction {
            Some(_) => format!(
                "  [[stages.materials]]\n  name = \"{}\"\n  friction = {:?}\n",
                self.material.name, self.material.friction
            ),
            None => String::new(),
        }
    }

    /// The loading stage's entries: [`LabMaterial::unpacking`], and with a `[bond]` the
    /// `[[stages.install_bonds]]` that bonds the packed sample.
    pub fn loading(&self) -> String {
        let mut t = self.unpacking();
        if self.bond.is_some() {
            t += "  [[stages.install_bonds]]\n  bond = \"bond\"\n";
        }
        t
    }

    /// A `[[particles]]` entry raining `count` grains into `region` (with its own seed).
    pub fn rain(&self, region: [[f64; 2]; 2], count: usize, seed: Option<u64>) -> String {
        let shape = match (&self.grain.clump, &self.grain.radius) {
            (Some(_), _) => format!(
                "clump = \"grain\"\nscale = {}\n",
                size_text(self.grain.scale.as_ref().expect("checked"))
            ),
            (None, Some(r)) => format!("radius = {}\n", size_text(r)),
            _ => unreachable!("checked"),
        };
        let seed = seed.map(|s| format!("seed = {s}\n")).unwrap_or_default();
        format!(
            "[[particles]]\nmaterial = \"{}\"\nmethod = \"rain\"\nregion = [[{:?}, {:?}], [{:?}, {:?}]]\ncount = {count}\n{shape}{seed}attempts = 20000\n\n",
            self.material.name, region[0][0], region[0][1], region[1][0], region[1][1]
        )
    }
}

fn size_text(s: &SizeSpec) -> String {
    match (s.mean, s.std_dev) {
        (Some(m), Some(sd)) => format!(
            "{{ distribution = \"{}\", mean = {m:?}, std_dev = {sd:?}, min = {:?}, max = {:?} }}",
            s.distribution, s.min, s.max
        ),
        _ => format!(
            "{{ distribution = \"{}\", min = {:?}, max = {:?} }}",
            s.distribution, s.min, s.max
        ),
    }
}

fn size(p: KeyPath, s: &SizeSpec) -> Result<(), Bad> {
    positive(p.k("min"), s.min, "a size")?;
    need(
        s.max.is_finite() && s.max >= s.min,
        p.k("max"),
        format!("{} is invalid: expected max >= min ({})", s.max, s.min),
    )
}

fn mean_of(s: &SizeSpec) -> f64 {
    s.mean.unwrap_or(0.5 * (s.min + s.max))
}

fn variance_of(s: &SizeSpec) -> f64 {
    match s.std_dev {
        Some(sd) => sd * sd,
        None => (s.max - s.min).powi(2) / 12.0,
    }
}
