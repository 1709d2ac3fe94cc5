//! Scenario files: the TOML schema (serde, unknown keys rejected), semantic validation, and error
//! messages located at `FILE:LINE:COL` in the source text. See `scenarios/README.md`.
//!
//! Parsing is two steps: serde turns the text into the structs below (syntax errors, unknown
//! keys, wrong types and missing keys are reported with the span `toml` gives), then
//! [`validate`] checks values and cross-references and names the offending key by its path,
//! which is located in the text with `toml_edit`'s spans.

use granular_core::contact::LawKind;
use serde::{Deserialize, Serialize};
use std::fmt;

pub mod names;
pub use names::{
    ArmName, Axis, BackendName, DistributionName, Dof, ElementType, FillMethod, MassModelName,
    Named, PrecisionName, Recorded, StageType, TransducerMethodName, VerticalStressName,
};

/// The scenario-file format version this build reads.
pub const FORMAT_VERSION: u32 = 1;

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Format version and title.
    pub input: Input,
    /// Global simulation settings.
    #[serde(default)]
    pub simulation: Simulation,
    /// Materials of particles and walls.
    pub materials: Vec<MaterialSpec>,
    /// Per-material-pair overrides.
    #[serde(default)]
    pub pairs: Vec<PairSpec>,
    /// Clump templates.
    #[serde(default)]
    pub clumps: Vec<ClumpSpec>,
    /// Particle generation requests, in order.
    #[serde(default)]
    pub particles: Vec<ParticleSpec>,
    /// Wall bodies.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// The rig's flat blades (built with `rig::geometry::add_blade`).
    #[serde(default)]
    pub blades: Vec<BladeSection>,
    /// The rig's buckets of Table G.1 (built with `rig::geometry::add_bucket`).
    #[serde(default)]
    pub buckets: Vec<BucketSection>,
    /// Soil parameters for `granular compare`.
    pub compare: Option<CompareSpec>,
    /// The rig analyses written after a run with a blade or bucket (`analysis/`).
    pub analysis: Option<AnalysisSpec>,
    /// Friction of the glass side panels on the grains (off unless given).
    pub side_friction: Option<SideFrictionSpec>,
    /// The constant-depth mode: material rising above the immersed depth is removed.
    pub constant_depth: Option<ConstantDepthSpec>,
    /// Measurement regions.
    #[serde(default)]
    pub measurements: Vec<MeasurementSpec>,
    /// Stages, run in order.
    pub stages: Vec<StageSpec>,
    /// What is written, how often.
    #[serde(default)]
    pub output: OutputSpec,
}

/// `[input]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Input {
    /// Format version (1).
    pub version: u32,
    /// Short title.
    #[serde(default)]
    pub title: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
}

/// `[simulation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Simulation {
    /// Fixed time step [s] (else automatic).
    pub time_step: Option<f64>,
    /// Safety factor of the automatic time step (0, 1].
    pub safety_factor: Option<f64>,
    /// Gravity vector [m/s^2].
    pub gravity: Option<[f64; 2]>,
    /// Rig tilt [rad]: gravity of magnitude `gravity_magnitude` rotated by this angle.
    pub tilt: Option<f64>,
    /// Magnitude of gravity used with `tilt` [m/s^2].
    pub gravity_magnitude: f64,
    /// The rig's tilt beta [deg] (thesis convention): gravity = g (-sin beta, -cos beta) in rig
    /// axes; a bucket's weight Wb acts along it.
    pub rig_tilt_deg: Option<f64>,
    /// Base random seed.
    pub seed: u64,
    /// Backend: "cpu" or "gpu".
    pub backend: BackendName,
    /// Device precision of the GPU backend: "f32" or "f64" (adapters with SHADER_F64).
    pub precision: PrecisionName,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Neighbour-list skin [m] (default: 0.2 x the largest grain radius).
    pub skin: Option<f64>,
    /// Disk thickness for the mass model [m].
    pub thickness: f64,
    /// "disk" (cylinder of `thickness`) or "sphere".
    pub mass_model: MassModelName,
    /// PFC local damping coefficient [0, 1).
    pub local_damping: f64,
    /// Mass-proportional viscous damping rate [1/s].
    pub viscous_damping_rate: f64,
    /// Allow a fixed time step above the critical estimate.
    pub allow_unstable_time_step: bool,
    /// Steps between re-evaluations of the automatic time step.
    pub time_step_interval: u64,
    /// Track the energy ledger.
    pub track_energy: bool,
    /// Clip tensile dashpot forces (PFC's no-tension mode).
    pub no_tension: bool,
    /// Renumber the bodies in rows (bottom up, left to right) once the particles are placed,
    /// so that bodies near in space are near in memory: a rained bed, numbered in draw order,
    /// then steps as fast as a lattice-poured one (about twice as fast on two threads). The
    /// physics is the same; the order of the float sums, and so the run's bits, are not those
    /// of the unsorted run.
    pub sort_bodies: bool,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            time_step: None,
            safety_factor: None,
            gravity: None,
            tilt: None,
            gravity_magnitude: 9.81,
            rig_tilt_deg: None,
            seed: 1,
            backend: BackendName::Cpu,
            precision: PrecisionName::F32,
            threads: 1,
            skin: None,
            thickness: 1.0,
            mass_model: MassModelName::Disk,
            local_damping: 0.7,
            viscous_damping_rate: 0.0,
            allow_unstable_time_step: false,
            time_step_interval: 100,
            track_energy: true,
            no_tension: false,
            sort_bodies: false,
        }
    }
}

/// `[[materials]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Unique name.
    pub name: String,
    /// Particle density [kg/m^3] (not for rigid wall materials).
    pub density: Option<f64>,
    /// A law of the core's registry: "linear" or "hertz_mindlin".
    #[serde(default, with = "names")]
    pub law: LawKind,
    /// Linear: normal stiffness [N/m].
    pub kn: Option<f64>,
    /// Linear: shear stiffness [N/m].
    pub ks: Option<f64>,
    /// Hertz-Mindlin: shear modulus [Pa].
    pub shear_modulus: Option<f64>,
    /// Hertz-Mindlin: Poisson's ratio.
    pub poisson: Option<f64>,
    /// Friction coefficient.
    #[serde(default)]
    pub friction: f64,
    /// Normal dashpot, fraction of critical.
    #[serde(default)]
    pub normal_damping: f64,
    /// Shear dashpot, fraction of critical.
    #[serde(default)]
    pub shear_damping: f64,
    /// Rolling-resistance coefficient.
    #[serde(default)]
    pub rolling_friction: f64,
    /// A wall material.
    #[serde(default)]
    pub rigid: bool,
}

/// `[[pairs]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// The two material names.
    pub materials: [String; 2],
    /// Friction coefficient of the pair.
    pub friction: Option<f64>,
    /// Contact normal stiffness [N/m].
    pub kn: Option<f64>,
    /// Contact shear stiffness [N/m].
    pub ks: Option<f64>,
    /// Normal dashpot ratio.
    pub normal_damping: Option<f64>,
    /// Shear dashpot ratio.
    pub shear_damping: Option<f64>,
    /// Rolling-resistance coefficient.
    pub rolling_friction: Option<f64>,
}

/// `[[clumps]]`: a template of overlapping disks `[x, y, r]` [m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpSpec {
    /// Unique name.
    pub name: String,
    /// Disks `[x, y, radius]`.
    pub disks: Vec<[f64; 3]>,
}

/// A size distribution: `{ distribution = "uniform", min, max }` or
/// `{ distribution = "normal", mean, std_dev, min, max }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeSpec {
    /// "uniform" or "normal".
    #[serde(default = "default_distribution")]
    pub distribution: DistributionName,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean (normal).
    pub mean: Option<f64>,
    /// Standard deviation (normal).
    pub std_dev: Option<f64>,
}

fn default_distribution() -> DistributionName {
    DistributionName::Uniform
}

/// `[[particles]]`: one generation request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Particle material.
    pub material: String,
    /// "rain" (random non-overlapping placement) or "lattice".
    #[serde(default = "default_method")]
    pub method: FillMethod,
    /// Region `[[x0, y0], [x1, y1]]` [m] (lattice: x0..x1 across, rows upward from y0 + 1.5 spacing).
    pub region: [[f64; 2]; 2],
    /// Number of grains.
    pub count: Option<usize>,
    /// Alternative to `count`: solid area fraction of the region (rain only).
    pub solid_fraction: Option<f64>,
    /// Disk radius distribution [m].
    pub radius: Option<SizeSpec>,
    /// Clump template name (then `scale` is required).
    pub clump: Option<String>,
    /// Clump scale distribution.
    pub scale: Option<SizeSpec>,
    /// Random seed (default: simulation seed + index of this entry).
    pub seed: Option<u64>,
    /// Placement attempts per grain (rain).
    #[serde(default = "default_attempts")]
    pub attempts: usize,
    /// Lattice spacing [m].
    pub spacing: Option<f64>,
    /// Lattice x jitter [m].
    #[serde(default)]
    pub jitter: f64,
}

fn default_method() -> FillMethod {
    FillMethod::Rain
}
fn default_attempts() -> usize {
    2000
}

/// `[[walls]]`: a wall body and its elements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Unique name.
    pub name: String,
    /// Reference point (centre of rotation) [m].
    #[serde(default)]
    pub position: [f64; 2],
    /// Initial constant velocity `[vx, vy, omega]` [m/s, m/s, rad/s].
    pub velocity: Option<[f64; 3]>,
    /// Initial piecewise-linear velocity `[[t, vx, vy, omega], ...]` (t from the run start).
    pub profile: Option<Vec<[f64; 4]>>,
    /// Free degrees of freedom: any of "x", "y", "rotation".
    #[serde(default)]
    pub free: Vec<Dof>,
    /// Mass [kg] (bodies with free degrees of freedom).
    pub mass: Option<f64>,
    /// Moment of inertia about the reference point [kg m^2].
    pub inertia: Option<f64>,
    /// Applied load `[fx, fy, moment]` [N, N, N m].
    #[serde(default)]
    pub load: [f64; 3],
    /// Gravity acts on the body's mass.
    #[serde(default)]
    pub gravity: bool,
    /// A servo that holds a normal stress on the material along one axis (oedometer lid,
    /// shear-box top platen).
    pub servo: Option<ServoSpec>,
    /// Elements.
    pub elements: Vec<ElementSpec>,
}

/// `servo = { ... }` of a wall body: PFC's servo, v = G (sigma_target - sigma),
/// G = relaxation x length x thickness / (sum of contact kn x dt).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// "x" or "y".
    pub axis: Axis,
    /// Target compressive stress [Pa].
    pub target_stress: f64,
    /// Loaded length of the wall [m] (stress = force / (length x thickness)).
    pub length: f64,
    /// +1 or -1: the direction along the axis in which the wall pushes into the material.
    pub direction: f64,
    /// Relaxation factor, 0 < alpha <= 1 (PFC: 0.5).
    #[serde(default = "default_relaxation")]
    pub relaxation: f64,
    /// Largest speed the servo may command [m/s].
    pub max_speed: f64,
}

fn default_relaxation() -> f64 {
    0.5
}

/// `[[walls.elements]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    /// "segment", "arc", "polyline" or "box".
    #[serde(rename = "type")]
    pub kind: ElementType,
    /// Part name (loads are reported per part); boxes name theirs left/floor/right/top.
    pub part: Option<String>,
    /// Wall material.
    pub material: String,
    /// Segment start [m].
    pub start: Option<[f64; 2]>,
    /// Segment end [m].
    pub end: Option<[f64; 2]>,
    /// Arc centre [m].
    pub centre: Option<[f64; 2]>,
    /// Arc radius [m].
    pub radius: Option<f64>,
    /// Arc start angle [rad].
    pub start_angle: Option<f64>,
    /// Arc counter-clockwise sweep (0, 2 pi] [rad].
    pub sweep: Option<f64>,
    /// Arc active on its concave side.
    pub inner: Option<bool>,
    /// Polyline points [m].
    pub points: Option<Vec<[f64; 2]>>,
    /// Polyline closed.
    pub closed: Option<bool>,
    /// Box lower-left corner [m].
    pub lo: Option<[f64; 2]>,
    /// Box upper-right corner [m].
    pub hi: Option<[f64; 2]>,
    /// Box with a lid.
    pub lid: Option<bool>,
    /// Contacts on both sides.
    #[serde(default)]
    pub two_sided: bool,
}

/// `[[blades]]`: a flat blade of the rig (Sec. 3.3): a closed plate outline with the parts
/// "front", "top", "back", "bottom", on a locked arm (x prescribed, y and rotation held).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BladeSection {
    /// Unique name (among walls, blades and buckets).
    pub name: String,
    /// Wall material.
    pub material: String,
    /// Blade height H along the face [m].
    pub height: f64,
    /// Rake angle alpha of the face from the horizontal [deg] (90: vertical).
    pub alpha_deg: f64,
    /// Immersed depth h of the bottom edge below the free surface [m].
    pub depth: f64,
    /// Plate thickness [m].
    #[serde(default = "default_blade_thickness")]
    pub thickness: f64,
    /// x of the tip (front bottom corner) [m].
    pub tip_x: f64,
    /// Height of the free surface of the bed [m]: the tip is at `surface_y - depth`.
    pub surface_y: f64,
    /// Transducer point O: distance along the face direction above the top edge [m].
    #[serde(default = "default_standoff")]
    pub transducer_standoff: f64,
    /// Transducer point O: distance of the tube axis behind the front face [m].
    #[serde(default = "default_offset")]
    pub transducer_offset: f64,
    /// Initial constant velocity `[vx, 0, 0]` (the trolley; default at rest).
    pub velocity: Option<[f64; 3]>,
    /// Initial piecewise-linear velocity `[[t, vx, 0, 0], ...]`.
    pub profile: Option<Vec<[f64; 4]>>,
    /// The stage at whose start the blade is put into the bed (a tool placed into a settled
    /// sample, as PFC users do): until then it waits at rest above every particle region and
    /// touches nothing; at that stage's start the grains overlapping its outline are removed and
    /// it is moved to its pose (its displacement counts from there). Default: in place from the
    /// start.
    pub placed_at: Option<String>,
}

fn default_blade_thickness() -> f64 {
    0.01
}
fn default_standoff() -> f64 {
    0.1
}
fn default_offset() -> f64 {
    0.075
}

/// `[[buckets]]`: the dragline bucket of Table G.1 (parts "bottom", "tooth", "top",
/// "inner curve", "front", "rim", "back", "outer curve"), dragged in +x with its opening facing
/// +x; on a free vertical arm carrying the weight Wb, or with a prescribed velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BucketSection {
    /// Unique name (among walls, blades and buckets).
    pub name: String,
    /// Wall material.
    pub material: String,
    /// Centre of the inner arc [m] (the x'y' origin of Fig. 3.10).
    pub arc_centre: [f64; 2],
    /// L: inside length, back plate to tooth base [m] (Table G.1: 0.22).
    pub length: Option<f64>,
    /// H: inside height [m] (Table G.1: 0.22).
    pub height: Option<f64>,
    /// B: width [m] (Table G.1: 0.2).
    pub width: Option<f64>,
    /// Lt: tooth length [m] (Table G.1: 0.042).
    pub tooth_length: Option<f64>,
    /// at: tooth angle [deg] (Table G.1: 40).
    pub tooth_angle_deg: Option<f64>,
    /// Ri: inner radius of the arc [m] (default 0.06).
    pub inner_radius: Option<f64>,
    /// Plate thickness [m] (default 0.006).
    pub thickness: Option<f64>,
    /// Transducer point O in the arc-centre frame [m] (default [0.05, 0.26]).
    pub transducer_point: Option<[f64; 2]>,
    /// "free_vertical" (x prescribed, y free under Wb) or "prescribed".
    #[serde(default = "default_arm")]
    pub arm: ArmName,
    /// Free arm: the weight Wb hung on the arm [N], acting along gravity.
    pub weight: Option<f64>,
    /// Free arm: the moving mass [kg] (default Wb / 9.81).
    pub mass: Option<f64>,
    /// Initial constant velocity `[vx, vy, 0]` (free arm: vy = 0).
    pub velocity: Option<[f64; 3]>,
    /// Initial piecewise-linear velocity `[[t, vx, vy, 0], ...]`.
    pub profile: Option<Vec<[f64; 4]>>,
}

fn default_arm() -> ArmName {
    ArmName::FreeVertical
}

/// `[compare]`: what `granular compare` needs beyond the blade itself (or, in a scenario with
/// one bucket and no blade, the bucket's App. G comparison: phi, delta, bulk density).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// The blade compared (default: the only `[[blades]]` entry).
    pub blade: Option<String>,
    /// Internal friction angle phi of the bulk material [deg].
    pub phi_deg: f64,
    /// Material-blade friction angle delta [deg].
    pub delta_deg: f64,
    /// Bulk density [kg/m^3].
    pub bulk_density: f64,
    /// Blade width B [m] (default: simulation.thickness).
    pub width: Option<f64>,
    /// Displacement window [x0, x1] [m] of the DEM mean (default: the second half of the travel).
    pub window: Option<[f64; 2]>,
}

/// `[analysis]`: the rig analyses of the tool (Ch. 5 and 6) written into `analysis/` after the
/// run (and by `granular analyse RUN_DIR`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisSpec {
    /// Version of the analysis outputs this table asks for (this build writes 1).
    pub version: u32,
    /// Write the analyses (default true when the scenario has a blade or bucket).
    pub enabled: bool,
    /// The `[[blades]]` or `[[buckets]]` entry analysed (default: the only one).
    pub tool: Option<String>,
    /// Tool displacement at which the particle displacements are reset [m] (thesis: 0.15).
    pub reset_displacement: f64,
    /// Further tool displacement after the reset over which PDR, rupture line, velocity field
    /// and shear zones are measured [m] (thesis: 0.01).
    pub window: f64,
    /// Relative growth of the distance of initially touching grains that marks the rupture line.
    pub rupture_threshold: f64,
    /// Horizontal bands of the rupture line's front.
    pub rupture_bands: usize,
    /// Marked pairs count for the front only with at least this many other marked pairs within
    /// four grain radii (0: all).
    pub rupture_min_neighbours: usize,
    /// The front in each band is the marked point at this quantile of the band's x values (1:
    /// the farthest; 0.9 leaves out the stray tenth ahead of a diffuse zone).
    pub rupture_front_quantile: f64,
    /// The second rupture line: the boundary of the zone with a displacement ratio of at least
    /// this (0.25).
    pub moving_zone_pdr: f64,
    /// Cells [nx, ny] of the velocity field.
    pub velocity_cells: [usize; 2],
    /// Every k-th grain is a tracer of the velocity field.
    pub tracer_every: usize,
    /// Force chains: contacts drawn with a normal force of at least this times the mean.
    pub force_chain_min: f64,
    /// Bins of the free-surface profile (psi).
    pub surface_bins: usize,
    /// Bucket: angle of repose of the material for the reduced fill [deg] (corn: 28).
    pub repose_deg: f64,
    /// Bucket: solid fraction of the bed, bulk area = solid area / this (fill %).
    pub bed_solid_fraction: f64,
    /// Bucket: x-displacement window [x0, x1] of the BVR fit [m] (thesis: [0.1, 0.7]; clipped to
    /// the travel).
    pub bvr_window: [f64; 2],
    /// The virtual transducer's settings.
    pub transducer: TransducerSpec,
}

impl Default for AnalysisSpec {
    fn default() -> Self {
        AnalysisSpec {
            version: 1,
            enabled: true,
            tool: None,
            reset_displacement: 0.15,
            window: 0.01,
            rupture_threshold: 0.02,
            rupture_bands: 20,
            rupture_min_neighbours: 2,
            rupture_front_quantile: 0.9,
            moving_zone_pdr: 0.25,
            velocity_cells: [40, 20],
            tracer_every: 1,
            force_chain_min: 1.0,
            surface_bins: 100,
            repose_deg: 28.0,
            bed_solid_fraction: 0.82,
            bvr_window: [0.1, 0.7],
            transducer: TransducerSpec::default(),
        }
    }
}

/// `[analysis.transducer]`: gauge noise and the amplifier's low-pass of the virtual transducer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransducerSpec {
    /// Standard deviation of the gauge strain noise (0: none).
    pub strain_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Time constant of the amplifier's first-order low-pass [s] (0: none).
    pub filter_time_constant: f64,
    /// "first" (Fn from the normal-force bridge) or "second" (Fn from the trolley arms' Fx).
    pub method: TransducerMethodName,
    /// Bearing friction of the trolley [N] (cancelled by the zeroing).
    pub bearing_friction: f64,
}

impl Default for TransducerSpec {
    fn default() -> Self {
        TransducerSpec {
            strain_noise: 0.0,
            seed: 1,
            filter_time_constant: 0.0,
            method: TransducerMethodName::Second,
            bearing_friction: 0.0,
        }
    }
}

/// `[side_friction]`: the glass panels' friction on the grains (Janssen-type lateral pressure,
/// `rig::side_friction`), applied as body loads; off unless the table is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideFrictionSpec {
    /// Grain-glass friction angle [deg] (Table 4.1: corn 11.7, wheat 12.9).
    pub glass_friction_deg: f64,
    /// Lateral stress ratio K = sigma_h / sigma_v (Jaky: 1 - sin phi; corn 0.56).
    pub lateral_ratio: f64,
    /// 2D solid fraction of the bed (default 0.82).
    #[serde(default = "default_side_solid_fraction")]
    pub solid_fraction: f64,
    /// "janssen" (default), "overburden" or "measured" (PFC average stress in cells).
    #[serde(default = "default_vertical_stress")]
    pub vertical_stress: VerticalStressName,
    /// Column width (janssen, overburden) or cell size (measured) [m] (default 0.02).
    #[serde(default = "default_column_width")]
    pub column_width: f64,
    /// Speed below which the force is scaled down linearly [m/s] (default 1e-4).
    #[serde(default = "default_velocity_scale")]
    pub velocity_scale: f64,
    /// Steps between updates of the forces (held in between; default 10).
    #[serde(default = "default_update_every")]
    pub update_every: u64,
    /// The first stage with panel friction (default: all stages).
    pub from_stage: Option<String>,
}

/// `[constant_depth]`: the thesis's constant-depth experiments (Sec. 5.3): every `every` steps
/// from `from_stage` on, the bodies whose centre of mass rose above `level` are removed
/// (`rig::constant_depth`); the energy they take away is the ledger's `removed` term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantDepthSpec {
    /// The blade whose immersed depth is kept (default: the only `[[blades]]` entry); the level
    /// is its `surface_y` (tip + h) unless `level` is given.
    pub blade: Option<String>,
    /// The level above which material is removed [m] (default: the blade's `surface_y`).
    pub level: Option<f64>,
    /// Only bodies with centres in `[x_min, x_max]` [m] (default: everywhere).
    pub x_range: Option<[f64; 2]>,
    /// Steps between removals (default 500).
    #[serde(default = "default_removal_every")]
    pub every: u64,
    /// The first stage with removal (default: the first stage of type "run").
    pub from_stage: Option<String>,
}

fn default_removal_every() -> u64 {
    500
}

impl ConstantDepthSpec {
    /// The removal rule of a checked scenario (the check ensures the level or the blade).
    pub fn rule(&self, s: &Scenario) -> rig::constant_depth::ConstantDepth {
        let level = self.level.unwrap_or_else(|| {
            let blade = match &self.blade {
                Some(name) => s.blades.iter().find(|b| &b.name == name),
                None => s.blades.first(),
            };
            blade.expect("a checked scenario names the blade").surface_y
        });
        rig::constant_depth::ConstantDepth {
            level,
            x_min: self.x_range.map(|r| r[0]),
            x_max: self.x_range.map(|r| r[1]),
        }
    }

    /// The index of the first stage with removal (None: no stage of type "run").
    pub fn first_stage(&self, s: &Scenario) -> Option<usize> {
        match &self.from_stage {
            Some(name) => s.stages.iter().position(|x| &x.name == name),
            None => s.stages.iter().position(|x| x.kind == StageType::Run),
        }
    }
}

fn default_side_solid_fraction() -> f64 {
    0.82
}
fn default_vertical_stress() -> VerticalStressName {
    VerticalStressName::Janssen
}
fn default_column_width() -> f64 {
    0.02
}
fn default_velocity_scale() -> f64 {
    1e-4
}
fn default_update_every() -> u64 {
    10
}

/// `[[measurements]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementSpec {
    /// Unique name (column prefix).
    pub name: String,
    /// Rectangle `[[x0, y0], [x1, y1]]` [m].
    pub rect: Option<[[f64; 2]; 2]>,
    /// Circle centre [m].
    pub centre: Option<[f64; 2]>,
    /// Circle radius [m].
    pub radius: Option<f64>,
    /// Any of "porosity", "coordination", "stress".
    pub record: Vec<Recorded>,
}

/// `[[stages]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Unique name.
    pub name: String,
    /// "settle" (cycle to equilibrium) or "run" (a duration or a number of steps).
    #[serde(rename = "type")]
    pub kind: StageType,
    /// Run: simulated duration [s].
    pub duration: Option<f64>,
    /// Run: number of steps.
    pub steps: Option<u64>,
    /// Settle: mean unbalanced-force ratio to reach.
    pub ratio: Option<f64>,
    /// Settle: steps between checks.
    #[serde(default = "default_check_every")]
    pub check_every: u64,
    /// Settle: step limit.
    pub max_steps: Option<u64>,
    /// Settle: steps before the ratio may end the stage (rained grains must fall first: in free
    /// fall, impacts make the mean ratio small long before the bed is at rest).
    pub min_steps: Option<u64>,
    /// Strike the bed off at this height [m] at the start of the stage: the bodies whose centre
    /// of mass lies above it are removed, as the rig's box is levelled to the fill height D.
    pub strike_off: Option<f64>,
    /// Wall motions set at the start of the stage.
    #[serde(default)]
    pub motion: Vec<MotionSpec>,
}

fn default_check_every() -> u64 {
    500
}

/// `[[stages.motion]]`: the prescribed motion of a wall from the stage start on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// Wall body name.
    pub wall: String,
    /// Constant velocity `[vx, vy, omega]`.
    pub velocity: Option<[f64; 3]>,
    /// Piecewise-linear `[[t, vx, vy, omega], ...]`, t from the stage start.
    pub profile: Option<Vec<[f64; 4]>>,
    /// A servo wall's new target stress [Pa] from the stage start (the oedometer's load and
    /// unload steps); its other degrees of freedom keep their motion unless a velocity or a
    /// profile is given too.
    pub target_stress: Option<f64>,
    /// A servo wall's new speed limit [m/s] from the stage start (a quick approach, then a
    /// quasi-static load).
    pub max_speed: Option<f64>,
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Steps between rows of the series.
    pub record_every: u64,
    /// Steps between frames (0: only the final frame).
    pub frame_every: u64,
    /// Steps between checkpoints.
    pub checkpoint_every: u64,
    /// Write run.h5.
    pub hdf5: bool,
    /// Write frames/*.vtp.
    pub vtk: bool,
    /// Write PNG plots.
    pub plots: bool,
    /// Wall bodies whose force-displacement curve is plotted (default: those that move).
    pub tools: Option<Vec<String>>,
    /// Output directory, relative to the working directory (default: runs/<file stem>;
    /// `--out` overrides it).
    pub dir: Option<String>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            record_every: 100,
            frame_every: 0,
            checkpoint_every: 10_000,
            hdf5: true,
            vtk: true,
            plots: true,
            tools: None,
            dir: None,
        }
    }
}

/// One step of a key path (`materials[1].density`).
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    /// A key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A key path.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    /// `self.key`.
    pub fn k(&self, key: &str) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Seg::Key(key.to_string()));
        p
    }
    /// `self[i]`.
    pub fn i(&self, i: usize) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

/// A path from the root: `root("materials").i(0).k("density")`.
pub fn root(key: &str) -> KeyPath {
    KeyPath::default().k(key)
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, s) in self.0.iter().enumerate() {
            match s {
                Seg::Key(k) if n == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// A located error in a scenario file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// File name as given.
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub col: usize,
    /// What is wrong and what is expected.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.col, self.message
            )
        } else {
            write!(f, "{}: {}", self.file, self.message)
        }
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut off = offset;
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let before = &text[..off];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map(|p| p + 1).unwrap_or(0);
    (line, before[start..].chars().count() + 1)
}

/// The byte span of the deepest part of `path` found in the text (the key itself when present,
/// else the closest enclosing table or array element).
pub fn locate(text: &str, path: &KeyPath) -> Option<std::ops::Range<usize>> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    locate_in_table(doc.as_table(), &path.0, None)
}

/// The path of the deepest key or value whose span holds byte `at` (the key of a serde error,
/// which has a span only); None when the text does not parse or `at` is outside every key.
pub fn path_at(text: &str, at: usize) -> Option<KeyPath> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    path_in_table(doc.as_table(), at, &KeyPath::default())
}

fn holds(span: Option<std::ops::Range<usize>>, at: usize) -> bool {
    span.is_some_and(|s| s.contains(&at))
}

fn path_in_table(t: &toml_edit::Table, at: usize, here: &KeyPath) -> Option<KeyPath> {
    for (name, _) in t.iter() {
        let Some((key, item)) = t.get_key_value(name) else {
            continue;
        };
        let path = here.k(name);
        let found = match item {
            toml_edit::Item::Value(v) => path_in_value(v, at, &path),
            toml_edit::Item::Table(t2) => {
                path_in_table(t2, at, &path).or_else(|| holds(t2.span(), at).then(|| path.clone()))
            }
            toml_edit::Item::ArrayOfTables(a) => a.iter().enumerate().find_map(|(i, t2)| {
                let element = path.i(i);
                path_in_table(t2, at, &element).or_else(|| holds(t2.span(), at).then_some(element))
            }),
            toml_edit::Item::None => None,
        };
        if found.is_some() {
            return found;
        }
        if holds(key.span(), at) {
            return Some(path);
        }
    }
    None
}

fn path_in_value(v: &toml_edit::Value, at: usize, here: &KeyPath) -> Option<KeyPath> {
    let inner = match v {
        toml_edit::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, e)| path_in_value(e, at, &here.i(i))),
        toml_edit::Value::InlineTable(t) => t.iter().find_map(|(name, _)| {
            let (key, e) = t.get_key_value(name)?;
            let path = here.k(name);
            e.as_value()
                .and_then(|e| path_in_value(e, at, &path))
                .or_else(|| holds(key.span(), at).then_some(path))
        }),
        _ => None,
    };
    inner.or_else(|| holds(v.span(), at).then(|| here.clone()))
}

fn locate_in_table(
    t: &toml_edit::Table,
    rest: &[Seg],
    best: Option<std::ops::Range<usize>>,
) -> Option<std::ops::Range<usize>> {
    let Some((first, tail)) = rest.split_first() else {
        return best;
    };
    let Seg::Key(k) = first else {
        return best;
    };
    let Some((key, it)) = t.get_key_value(k) else {
        return best;
    };
    let best = key.span().or(best);
    if tail.is_empty() {
        return best;
    }
    // Build a throwaway document path for the nested item.
    match it {
        toml_edit::Item::ArrayOfTables(a) => {
            if let Some(Seg::Index(i)) = tail.first() {
                if let Some(t2) = a.get(*i) {
                    let b2 = t2.span().or(best);
                    return locate_in_table(t2, &tail[1..], b2);
                }
            }
            best
        }
        toml_edit::Item::Table(t2) => locate_in_table(t2, tail, best),
        toml_edit::Item::Value(v) => locate_in_value(v, tail, best),
        toml_edit::Item::None => best,
    }
}

fn locate_in_value(
    v: &toml_edit::Value,
    rest: &[Seg],
    best: Option<std::ops::Range<usize>>,
) -> Option<std::ops::Range<usize>> {
    let Some((first, tail)) = rest.split_first() else {
        return best;
    };
    match (first, v) {
        (Seg::Index(i), toml_edit::Value::Array(a)) => match a.get(*i) {
            Some(e) => locate_in_value(e, tail, e.span().or(best)),
            None => best,
        },
        (Seg::Key(k), toml_edit::Value::InlineTable(t)) => match t.get_key_value(k) {
            Some((key, e)) => match e.as_value() {
                Some(v) => locate_in_value(v, tail, key.span().or(best)),
                None => key.span().or(best),
            },
            None => best,
        },
        _ => best,
    }
}

/// A [`ScenarioError`] for an error of serde (syntax, unknown keys, types, names), located at
/// its span and, since serde's messages carry a span but not the key, prefixed by the key's path
/// as validation's are (`simulation.backend: "tpu" is not known: expected one of cpu, gpu`).
pub fn serde_error(file: &str, text: &str, e: &toml::de::Error) -> ScenarioError {
    let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
    let message = if e.message().trim().is_empty() {
        "invalid TOML: expected a key, a table header or a value".to_string()
    } else {
        e.message().trim().to_string()
    };
    let key = e.span().and_then(|s| path_at(text, s.start));
    ScenarioError {
        file: file.to_string(),
        line,
        col,
        message: match key {
            Some(key) if !message.starts_with(&key.to_string()) => format!("{key}: {message}"),
            _ => message,
        },
    }
}

/// Parses and validates scenario text; `file` names it in messages.
pub fn parse(file: &str, text: &str) -> Result<Scenario, ScenarioError> {
    let scenario: Scenario = toml::from_str(text).map_err(|e| serde_error(file, text, &e))?;
    let given: toml::Value = toml::from_str(text).map_err(|e| ScenarioError {
        file: file.to_string(),
        line: 0,
        col: 0,
        message: e.message().trim().to_string(),
    })?;
    if let Ok(parsed) = toml::Value::try_from(&scenario) {
        array_lengths(&given, &parsed, KeyPath::default())
            .map_err(|(path, message)| located(file, text, &path, &message))?;
    }
    validate(&scenario).map_err(|(path, message)| located(file, text, &path, &message))?;
    Ok(scenario)
}

/// Arrays of a fixed length (a point, a velocity, a pair of names) whose file gives more values
/// than the key takes are refused: serde reads the first N and dropped the rest silently (issue
/// 18, hostile pass D3). `given` is the file's value, `parsed` the scenario serialized back.
fn array_lengths(given: &toml::Value, parsed: &toml::Value, path: KeyPath) -> Result<(), Invalid> {
    match (given, parsed) {
        (toml::Value::Table(g), toml::Value::Table(p)) => {
            for (key, value) in g {
                if let Some(back) = p.get(key) {
                    array_lengths(value, back, path.k(key))?;
                }
            }
        }
        (toml::Value::Array(g), toml::Value::Array(p)) => {
            if g.len() != p.len() {
                return bad(
                    path,
                    format!(
                        "{given} is invalid: expected {} values, not {}",
                        p.len(),
                        g.len()
                    ),
                );
            }
            for (k, (value, back)) in g.iter().zip(p).enumerate() {
                array_lengths(value, back, path.i(k))?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// A [`ScenarioError`] for `path` with `message` (prefixed by the path).
pub fn located(file: &str, text: &str, path: &KeyPath, message: &str) -> ScenarioError {
    let (line, col) = locate(text, path)
        .map(|s| line_col(text, s.start))
        .unwrap_or((0, 0));
    ScenarioError {
        file: file.to_string(),
        line,
        col,
        message: format!("{path}: {message}"),
    }
}

/// A validation failure: the key and what is wrong with it.
pub type Invalid = (KeyPath, String);

fn bad<T>(path: KeyPath, message: impl Into<String>) -> Result<T, Invalid> {
    Err((path, message.into()))
}

fn finite(path: KeyPath, v: f64) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        bad(path, format!("{v} is not a finite number"))
    }
}

fn positive(path: KeyPath, v: f64, what: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(path, format!("{v} is invalid: expected {what} > 0"))
    }
}

fn non_negative(path: KeyPath, v: f64, what: &str) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        bad(path, format!("{v} is invalid: expected {what} >= 0"))
    }
}

fn point(path: KeyPath, p: [f64; 2]) -> Result<(), Invalid> {
    finite(path.i(0), p[0])?;
    finite(path.i(1), p[1])
}

fn unique<'a>(
    path: KeyPath,
    names: impl Iterator<Item = &'a str>,
    what: &str,
) -> Result<(), Invalid> {
    // A set: a file may hold 100,000 named entries (a list's `contains` made that quadratic).
    let mut seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
    for (i, n) in names.enumerate() {
        if n.is_empty() {
            return bad(
                path.i(i).k("name"),
                format!("expected a non-empty {what} name"),
            );
        }
        ident(path.i(i).k("name"), n)?;
        if !seen.insert(n) {
            return bad(
                path.i(i).k("name"),
                format!("\"{n}\" is used twice: expected unique {what} names"),
            );
        }
    }
    Ok(())
}

/// Names become column and dataset names: letters, digits, '_' and '-' only.
fn ident(path: KeyPath, name: &str) -> Result<(), Invalid> {
    if name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        Ok(())
    } else {
        bad(
            path,
            format!("\"{name}\" is invalid: expected a name of letters, digits, '_' and '-'"),
        )
    }
}

fn region(path: KeyPath, r: [[f64; 2]; 2]) -> Result<(), Invalid> {
    point(path.i(0), r[0])?;
    point(path.i(1), r[1])?;
    if !(r[1][0] > r[0][0] && r[1][1] > r[0][1]) {
        return bad(
            path,
            "expected [[x0, y0], [x1, y1]] with x1 > x0 and y1 > y0",
        );
    }
    Ok(())
}

/// The most worker threads a scenario or `--threads` may ask for (more only waits on each
/// other, and 10^9 hung spawning them).
pub const MAX_THREADS: usize = 1024;

/// The smallest fixed time step [s]: 10^-12 s still advances a clock of 10^3 s in f64 (whose
/// resolution there is 1.1e-13 s).
pub const MIN_TIME_STEP: f64 = 1e-12;

/// The most cells of the analysis's velocity grid (1000 x 1000: finer than one grain a cell for
/// any bed this tool runs).
pub const MAX_VELOCITY_CELLS: usize = 1_000_000;

/// Hexagonal packing, the densest of equal disks: pi / (2 sqrt 3).
const DENSEST_PACKING: f64 = 0.9069;

/// More rained grains than the region can hold, even at the densest packing of the smallest
/// grain's footprint, are refused before anything is allocated (10^12 aborted on allocation).
/// A clump's footprint is bounded below by its largest disk's.
fn grains_fit(
    path: KeyPath,
    count: usize,
    g: &ParticleSpec,
    clumps: &[ClumpSpec],
) -> Result<(), Invalid> {
    let radius = match (&g.radius, &g.clump, &g.scale) {
        (Some(r), _, _) => r.min,
        (None, Some(name), Some(scale)) => {
            let largest = clumps
                .iter()
                .find(|c| &c.name == name)
                .map(|c| c.disks.iter().map(|d| d[2]).fold(0.0, f64::max))
                .unwrap_or(0.0);
            largest * scale.min
        }
        _ => return Ok(()),
    };
    let [[x0, y0], [x1, y1]] = g.region;
    let area = (x1 - x0).abs() * (y1 - y0).abs();
    let footprint = std::f64::consts::PI * radius * radius;
    if footprint > 0.0 {
        let most = (DENSEST_PACKING * area / footprint).floor();
        if count as f64 > most {
            return bad(
                path,
                format!(
                    "{count} is invalid: at most {most} grains of the smallest size fit in the \
                     region at the densest packing (solid fraction 0.9069)"
                ),
            );
        }
    }
    Ok(())
}

/// Bytes one pebble takes at the least on the CPU: 125 in its body's arrays, 96 in its own, a
/// settled disk's three pair slots of 48 + 24 deferred + 4 lower-incidence bytes, 16 in the
/// neighbour list's reference positions; 400 rounds down, so that nothing that fits is refused.
const LEAST_BYTES_PER_PEBBLE: f64 = 400.0;

/// The machine's memory [bytes] (`MemTotal` of /proc/meminfo); `None` where it is not known.
fn machine_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// A sample whose pebbles cannot fit in the machine's memory, or beyond the engine's 32-bit
/// pebble indices, is refused before anything is allocated (issue 18: a lattice of 10^12
/// disks aborted on allocation). `pebbles` accumulates the least pebble count of the entries.
fn grains_fit_in_memory(
    path: KeyPath,
    g: &ParticleSpec,
    clumps: &[ClumpSpec],
    pebbles: &mut f64,
) -> Result<(), Invalid> {
    let shape = match (&g.radius, &g.clump, &g.scale) {
        (Some(r), None, None) => Some((1.0, std::f64::consts::PI * r.max * r.max)),
        (None, Some(name), Some(scale)) => clumps.iter().find(|c| &c.name == name).map(|c| {
            let area: f64 = c.disks.iter().map(|d| d[2] * d[2]).sum();
            (
                c.disks.len() as f64,
                std::f64::consts::PI * area * scale.max * scale.max,
            )
        }),
        _ => None,
    };
    let Some((disks, largest_footprint)) = shape else {
        return Ok(());
    };
    let (key, grains) = match (g.count, g.solid_fraction) {
        (Some(n), _) => ("count", n as f64),
        (None, Some(f)) if f > 0.0 && largest_footprint > 0.0 => {
            let [[x0, y0], [x1, y1]] = g.region;
            let area = (x1 - x0).abs() * (y1 - y0).abs();
            ("solid_fraction", (f * area / largest_footprint).floor())
        }
        _ => return Ok(()),
    };
    *pebbles += grains * disks;
    let value = match key {
        "count" => format!("{grains}"),
        _ => format!("{}", g.solid_fraction.unwrap_or(0.0)),
    };
    if *pebbles > u32::MAX as f64 {
        return bad(
            path.k(key),
            format!(
                "{value} is invalid: the sample would hold at least {:.3e} disks, beyond the \
                 engine's {} (32-bit indices)",
                *pebbles,
                u32::MAX
            ),
        );
    }
    if let Some(memory) = machine_memory() {
        let least = *pebbles * LEAST_BYTES_PER_PEBBLE;
        if least > memory {
            return bad(
                path.k(key),
                format!(
                    "{value} is invalid: the sample would hold at least {:.3e} disks, which need \
                     at least {:.1} GiB where this machine has {:.1} GiB",
                    *pebbles,
                    least / 2f64.powi(30),
                    memory / 2f64.powi(30)
                ),
            );
        }
    }
    Ok(())
}

fn size(path: KeyPath, s: &SizeSpec) -> Result<(), Invalid> {
    positive(path.k("min"), s.min, "min")?;
    positive(path.k("max"), s.max, "max")?;
    if s.max < s.min {
        return bad(
            path.k("max"),
            format!("{} is invalid: expected max >= min = {}", s.max, s.min),
        );
    }
    match s.distribution {
        DistributionName::Normal => {
            let Some(mean) = s.mean else {
                return bad(path, "a normal distribution needs mean (and std_dev)");
            };
            let Some(sd) = s.std_dev else {
                return bad(path, "a normal distribution needs std_dev");
            };
            if !(mean >= s.min && mean <= s.max) {
                return bad(
                    path.k("mean"),
                    format!("{mean} is invalid: expected min <= mean <= max"),
                );
            }
            non_negative(path.k("std_dev"), sd, "std_dev")?;
        }
        _ => {
            if s.mean.is_some() {
                return bad(path.k("mean"), "mean is for distribution = \"normal\" only");
            }
            if s.std_dev.is_some() {
                return bad(
                    path.k("std_dev"),
                    "std_dev is for distribution = \"normal\" only",
                );
            }
        }
    }
    Ok(())
}

fn profile(path: KeyPath, points: &[[f64; 4]]) -> Result<(), Invalid> {
    if points.is_empty() {
        return bad(path, "expected at least one point [t, vx, vy, omega]");
    }
    for (k, p) in points.iter().enumerate() {
        for (c, v) in p.iter().enumerate() {
            finite(path.i(k).i(c), *v)?;
        }
        if k > 0 && p[0] <= points[k - 1][0] {
            return bad(
                path.i(k).i(0),
                format!(
                    "t = {} is invalid: expected times strictly increasing",
                    p[0]
                ),
            );
        }
    }
    Ok(())
}

fn forbid<T>(path: KeyPath, v: &Option<T>, why: &str) -> Result<(), Invalid> {
    if v.is_some() {
        bad(path, format!("not allowed here: {why}"))
    } else {
        Ok(())
    }
}

fn need<T: Copy>(path: KeyPath, v: Option<T>, why: &str) -> Result<T, Invalid> {
    match v {
        Some(v) => Ok(v),
        None => bad(path, format!("missing: {why}")),
    }
}

/// Checks values and cross-references, section by section in the order of the file's
/// documentation (the first problem found is the one reported).
pub fn validate(s: &Scenario) -> Result<(), Invalid> {
    input(s)?;
    simulation(s)?;
    materials(s)?;
    pairs(s)?;
    clumps(s)?;
    particles(s)?;
    walls(s)?;
    measurements(s)?;
    stages(s)?;
    output(s)?;
    optional_sections(s)
}

/// A lookup of the scenario's materials by name, whose miss names the defined ones.
fn material_of<'a>(
    s: &'a Scenario,
) -> impl Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid> + 'a {
    move |path: KeyPath, name: &str| {
        s.materials.iter().find(|m| m.name == name).map_or_else(
            || {
                bad(
                    path,
                    format!(
                        "material \"{name}\" is not defined: expected one of {}",
                        s.materials
                            .iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            },
            Ok,
        )
    }
}

/// The `[input]` table: the format version.
fn input(s: &Scenario) -> Result<(), Invalid> {
    if s.input.version != FORMAT_VERSION {
        return bad(
            root("input").k("version"),
            format!(
                "{} is not supported: expected version = {FORMAT_VERSION}",
                s.input.version
            ),
        );
    }
    Ok(())
}

/// `[simulation]`: the time step, gravity or tilt, threads, backend, damping.
fn simulation(s: &Scenario) -> Result<(), Invalid> {
    let sim = &s.simulation;
    let p = root("simulation");
    match (sim.time_step, sim.safety_factor) {
        (Some(_), Some(_)) => {
            return bad(
                p.k("safety_factor"),
                "give either time_step or safety_factor, not both",
            )
        }
        (Some(dt), None) => {
            positive(p.k("time_step"), dt, "a time step [s]")?;
            // Below this, time would stop advancing (t + dt == t) within the first seconds,
            // and a stage's step count overflows (hostile pass D10: 5e-324 was accepted).
            if dt < MIN_TIME_STEP {
                return bad(
                    p.k("time_step"),
                    format!("{dt:e} is invalid: expected a time step >= {MIN_TIME_STEP:e} s"),
                );
            }
        }
        (None, Some(f)) => {
            if !(f > 0.0 && f <= 1.0) {
                return bad(
                    p.k("safety_factor"),
                    format!("{f} is invalid: expected 0 < safety_factor <= 1"),
                );
            }
        }
        (None, None) => {}
    }
    if sim.gravity.is_some() && sim.tilt.is_some() {
        return bad(p.k("tilt"), "give either gravity or tilt, not both");
    }
    if let Some(g) = sim.gravity {
        point(p.k("gravity"), g)?;
    }
    if let Some(t) = sim.tilt {
        finite(p.k("tilt"), t)?;
    }
    if let Some(b) = sim.rig_tilt_deg {
        if sim.gravity.is_some() || sim.tilt.is_some() {
            return bad(
                p.k("rig_tilt_deg"),
                "give one of gravity, tilt and rig_tilt_deg",
            );
        }
        if !(b.is_finite() && (-90.0..=90.0).contains(&b)) {
            return bad(
                p.k("rig_tilt_deg"),
                format!("{b} is invalid: expected -90 <= rig_tilt_deg <= 90 [deg]"),
            );
        }
    }
    non_negative(
        p.k("gravity_magnitude"),
        sim.gravity_magnitude,
        "gravity_magnitude",
    )?;
    if sim.threads > MAX_THREADS {
        return bad(
            p.k("threads"),
            format!(
                "{} is invalid: expected 0 (one per core) to {MAX_THREADS} worker threads",
                sim.threads
            ),
        );
    }
    if let Some(skin) = sim.skin {
        non_negative(p.k("skin"), skin, "skin")?;
    }
    positive(p.k("thickness"), sim.thickness, "thickness [m]")?;
    if !(sim.local_damping.is_finite() && (0.0..1.0).contains(&sim.local_damping)) {
        return bad(
            p.k("local_damping"),
            format!(
                "{} is invalid: expected 0 <= local_damping < 1",
                sim.local_damping
            ),
        );
    }
    non_negative(
        p.k("viscous_damping_rate"),
        sim.viscous_damping_rate,
        "viscous_damping_rate",
    )?;
    if sim.time_step_interval == 0 {
        return bad(
            p.k("time_step_interval"),
            "0 is invalid: expected at least 1 step",
        );
    }
    Ok(())
}

/// `[[materials]]`: names, laws (one for all particle materials), stiffness and density.
fn materials(s: &Scenario) -> Result<(), Invalid> {
    // Materials.
    let p = root("materials");
    if s.materials.is_empty() {
        return bad(p, "expected at least one [[materials]] entry");
    }
    unique(
        p.clone(),
        s.materials.iter().map(|m| m.name.as_str()),
        "material",
    )?;
    for (i, m) in s.materials.iter().enumerate() {
        let p = p.i(i);
        // The law is one of the core's registry (read by name: `names`).
        let law = m.law;
        if m.rigid {
            forbid(
                p.k("density"),
                &m.density,
                "a rigid (wall) material has no density",
            )?;
        } else {
            positive(
                p.k("density"),
                need(
                    p.clone(),
                    m.density,
                    "density [kg/m^3] of a particle material",
                )?,
                "density [kg/m^3]",
            )?;
        }
        match law {
            LawKind::Linear => {
                forbid(
                    p.k("shear_modulus"),
                    &m.shear_modulus,
                    "shear_modulus is for law = \"hertz_mindlin\"",
                )?;
                forbid(
                    p.k("poisson"),
                    &m.poisson,
                    "poisson is for law = \"hertz_mindlin\"",
                )?;
                if m.rigid {
                    non_negative(p.k("kn"), m.kn.unwrap_or(0.0), "kn [N/m]")?;
                    non_negative(p.k("ks"), m.ks.unwrap_or(0.0), "ks [N/m]")?;
                } else {
                    positive(
                        p.k("kn"),
                        need(p.clone(), m.kn, "kn [N/m] of a linear material")?,
                        "kn [N/m]",
                    )?;
                    positive(
                        p.k("ks"),
                        need(p.clone(), m.ks, "ks [N/m] of a linear material")?,
                        "ks [N/m]",
                    )?;
                }
            }
            LawKind::HertzMindlin => {
                forbid(p.k("kn"), &m.kn, "kn is for law = \"linear\"")?;
                forbid(p.k("ks"), &m.ks, "ks is for law = \"linear\"")?;
                if !m.rigid {
                    positive(
                        p.k("shear_modulus"),
                        need(
                            p.clone(),
                            m.shear_modulus,
                            "shear_modulus [Pa] of a Hertz-Mindlin material",
                        )?,
                        "shear_modulus [Pa]",
                    )?;
                    let nu = need(p.clone(), m.poisson, "poisson of a Hertz-Mindlin material")?;
                    if !(nu.is_finite() && (0.0..0.5).contains(&nu)) {
                        return bad(
                            p.k("poisson"),
                            format!("{nu} is invalid: expected 0 <= poisson < 0.5"),
                        );
                    }
                }
            }
        }
        non_negative(p.k("friction"), m.friction, "friction")?;
        non_negative(p.k("normal_damping"), m.normal_damping, "normal_damping")?;
        non_negative(p.k("shear_damping"), m.shear_damping, "shear_damping")?;
        non_negative(
            p.k("rolling_friction"),
            m.rolling_friction,
            "rolling_friction",
        )?;
    }
    let particle_laws: Vec<LawKind> = s
        .materials
        .iter()
        .filter(|m| !m.rigid)
        .map(|m| m.law)
        .collect();
    if particle_laws.windows(2).any(|w| w[0] != w[1]) {
        return bad(
            root("materials"),
            "all particle materials must use the same contact law",
        );
    }
    Ok(())
}

/// `[[pairs]]`: per-pair overrides, one entry per pair.
fn pairs(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    let mut pairs_seen = std::collections::HashSet::new();
    for (i, pr) in s.pairs.iter().enumerate() {
        let p = root("pairs").i(i);
        material(p.k("materials").i(0), &pr.materials[0])?;
        material(p.k("materials").i(1), &pr.materials[1])?;
        // One of two entries for a pair won silently (hostile pass D4).
        let [a, b] = &pr.materials;
        if !pairs_seen.insert(if a <= b { (a, b) } else { (b, a) }) {
            return bad(
                p.k("materials"),
                format!("[\"{a}\", \"{b}\"] is given twice: expected one [[pairs]] entry per pair"),
            );
        }
        for (k, v) in [
            ("friction", pr.friction),
            ("normal_damping", pr.normal_damping),
            ("shear_damping", pr.shear_damping),
            ("rolling_friction", pr.rolling_friction),
        ] {
            if let Some(v) = v {
                non_negative(p.k(k), v, k)?;
            }
        }
        for (k, v) in [("kn", pr.kn), ("ks", pr.ks)] {
            if let Some(v) = v {
                positive(p.k(k), v, k)?;
            }
        }
    }
    Ok(())
}

/// `[[clumps]]`: clump templates.
fn clumps(s: &Scenario) -> Result<(), Invalid> {
    unique(
        root("clumps"),
        s.clumps.iter().map(|c| c.name.as_str()),
        "clump",
    )?;
    for (i, c) in s.clumps.iter().enumerate() {
        let p = root("clumps").i(i).k("disks");
        if c.disks.is_empty() {
            return bad(p, "expected at least one disk [x, y, r]");
        }
        for (k, d) in c.disks.iter().enumerate() {
            finite(p.i(k).i(0), d[0])?;
            finite(p.i(k).i(1), d[1])?;
            positive(p.i(k).i(2), d[2], "a disk radius [m]")?;
        }
    }
    Ok(())
}

/// `[[particles]]`: generation requests, their counts against the region and the memory.
fn particles(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    // Pebbles of all [[particles]] entries so far (a lower bound), against the machine's memory.
    let mut pebbles = 0.0;
    for (i, g) in s.particles.iter().enumerate() {
        let p = root("particles").i(i);
        let m = material(p.k("material"), &g.material)?;
        if m.rigid {
            return bad(
                p.k("material"),
                format!(
                    "\"{}\" is a rigid wall material: expected a particle material",
                    m.name
                ),
            );
        }
        region(p.k("region"), g.region)?;
        match (&g.radius, &g.clump, &g.scale) {
            (Some(r), None, None) => size(p.k("radius"), r)?,
            (None, Some(name), Some(sc)) => {
                if !s.clumps.iter().any(|c| &c.name == name) {
                    return bad(
                        p.k("clump"),
                        format!("clump \"{name}\" is not defined in [[clumps]]"),
                    );
                }
                if g.method == FillMethod::Lattice {
                    return bad(
                        p.k("clump"),
                        "lattice filling places disks only: use method = \"rain\"",
                    );
                }
                if s.simulation.mass_model == MassModelName::Sphere {
                    return bad(p.k("clump"), "clumps need simulation.mass_model = \"disk\"");
                }
                size(p.k("scale"), sc)?;
            }
            (Some(_), Some(_), _) => {
                return bad(
                    p.k("radius"),
                    "give radius (disks) or clump + scale, not both",
                )
            }
            (None, Some(_), None) => {
                return bad(
                    p.k("clump"),
                    "a clump needs scale = { min, max } (the size factor)",
                )
            }
            (None, None, Some(_)) => {
                return bad(p.k("scale"), "scale is for clumps: add clump = \"NAME\"")
            }
            (Some(_), None, Some(_)) => {
                return bad(p.k("scale"), "scale is for clumps; disks take radius only")
            }
            (None, None, None) => {
                return bad(p, "missing: radius = { min, max } (disks) or clump + scale")
            }
        }
        match (g.count, g.solid_fraction) {
            (Some(_), Some(_)) => {
                return bad(
                    p.k("solid_fraction"),
                    "give count or solid_fraction, not both",
                )
            }
            (Some(0), None) => return bad(p.k("count"), "0 is invalid: expected at least 1 grain"),
            (Some(n), None) => {
                if g.method == FillMethod::Rain {
                    grains_fit(p.k("count"), n, g, &s.clumps)?;
                }
            }
            (None, Some(f)) => {
                if !(f > 0.0 && f < 0.9069) {
                    return bad(p.k("solid_fraction"), format!("{f} is invalid: expected 0 < solid_fraction < 0.9069 (hexagonal packing)"));
                }
                if g.method == FillMethod::Lattice {
                    return bad(p.k("solid_fraction"), "lattice filling takes count");
                }
            }
            (None, None) => return bad(p, "missing: count (or solid_fraction)"),
        }
        grains_fit_in_memory(p.clone(), g, &s.clumps, &mut pebbles)?;
        if g.attempts == 0 {
            return bad(p.k("attempts"), "0 is invalid: expected at least 1 attempt");
        }
        if g.method == FillMethod::Lattice {
            let sp = need(p.clone(), g.spacing, "spacing [m] of a lattice fill")?;
            positive(p.k("spacing"), sp, "spacing [m]")?;
            non_negative(p.k("jitter"), g.jitter, "jitter [m]")?;
            let rmax = g.radius.as_ref().map(|r| r.max).unwrap_or(0.0);
            if 2.0 * (rmax + g.jitter) > sp {
                return bad(
                    p.k("spacing"),
                    format!(
                        "{sp} is invalid: expected spacing >= 2 (radius.max + jitter) = {}",
                        2.0 * (rmax + g.jitter)
                    ),
                );
            }
        } else {
            forbid(
                p.k("spacing"),
                &g.spacing,
                "spacing is for method = \"lattice\"",
            )?;
            if g.jitter != 0.0 {
                return bad(p.k("jitter"), "jitter is for method = \"lattice\"");
            }
        }
    }
    Ok(())
}

/// `[[walls]]`, `[[blades]]` and `[[buckets]]`: bodies, elements, motions, the tools.
fn walls(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    unique(
        root("walls"),
        s.walls.iter().map(|w| w.name.as_str()),
        "wall",
    )?;
    for (i, w) in s.walls.iter().enumerate() {
        let p = root("walls").i(i);
        point(p.k("position"), w.position)?;
        if w.velocity.is_some() && w.profile.is_some() {
            return bad(p.k("profile"), "give velocity or profile, not both");
        }
        if let Some(v) = w.velocity {
            for (c, x) in v.iter().enumerate() {
                finite(p.k("velocity").i(c), *x)?;
            }
        }
        if let Some(pr) = &w.profile {
            profile(p.k("profile"), pr)?;
        }
        if let Some(sv) = &w.servo {
            let q = p.k("servo");
            if w.free.contains(&sv.axis.dof()) {
                return bad(q.k("axis"), format!("\"{}\" is also listed in free: a degree of freedom is free or servo-controlled, not both", sv.axis));
            }
            positive(q.k("target_stress"), sv.target_stress, "target stress [Pa]")?;
            positive(q.k("length"), sv.length, "loaded length [m]")?;
            positive(q.k("max_speed"), sv.max_speed, "largest speed [m/s]")?;
            if sv.direction != 1.0 && sv.direction != -1.0 {
                return bad(q.k("direction"), format!("direction = {} is invalid: expected +1 or -1 (the direction in which the wall pushes into the material)", sv.direction));
            }
            if !(sv.relaxation > 0.0 && sv.relaxation <= 1.0) {
                return bad(
                    q.k("relaxation"),
                    format!(
                        "relaxation = {} is invalid: expected 0 < relaxation <= 1",
                        sv.relaxation
                    ),
                );
            }
        }
        let mut seen = Vec::new();
        for (k, f) in w.free.iter().enumerate() {
            if seen.contains(&f) {
                return bad(p.k("free").i(k), format!("\"{f}\" is listed twice"));
            }
            seen.push(f);
        }
        if w.free.is_empty() {
            forbid(
                p.k("mass"),
                &w.mass,
                "mass is for bodies with free degrees of freedom (free = [...])",
            )?;
            forbid(
                p.k("inertia"),
                &w.inertia,
                "inertia is for bodies with a free rotation",
            )?;
            if w.load != [0.0; 3] {
                return bad(
                    p.k("load"),
                    "a load acts on free degrees of freedom only (free = [...])",
                );
            }
        } else {
            positive(
                p.k("mass"),
                need(
                    p.clone(),
                    w.mass,
                    "mass [kg] of a body with free degrees of freedom",
                )?,
                "mass [kg]",
            )?;
            if w.free.contains(&Dof::Rotation) {
                positive(
                    p.k("inertia"),
                    need(
                        p.clone(),
                        w.inertia,
                        "inertia [kg m^2] of a body free to rotate",
                    )?,
                    "inertia [kg m^2]",
                )?;
            } else if let Some(v) = w.inertia {
                non_negative(p.k("inertia"), v, "inertia")?;
            }
            for (c, x) in w.load.iter().enumerate() {
                finite(p.k("load").i(c), *x)?;
            }
        }
        if w.elements.is_empty() {
            return bad(
                p.k("elements"),
                "expected at least one [[walls.elements]] entry",
            );
        }
        for (k, e) in w.elements.iter().enumerate() {
            element(&p.k("elements").i(k), e, &material)?;
        }
    }

    tools(s, &material)?;
    Ok(())
}

/// `[[measurements]]`: regions and what they record.
fn measurements(s: &Scenario) -> Result<(), Invalid> {
    unique(
        root("measurements"),
        s.measurements.iter().map(|m| m.name.as_str()),
        "measurement",
    )?;
    for (i, m) in s.measurements.iter().enumerate() {
        let p = root("measurements").i(i);
        match (m.rect, m.centre, m.radius) {
            (Some(r), None, None) => region(p.k("rect"), r)?,
            (None, Some(c), Some(r)) => {
                point(p.k("centre"), c)?;
                positive(p.k("radius"), r, "radius [m]")?;
            }
            (Some(_), _, _) => return bad(p.k("rect"), "give rect or centre + radius, not both"),
            _ => {
                return bad(
                    p,
                    "missing: rect = [[x0, y0], [x1, y1]] or centre = [x, y] + radius",
                )
            }
        }
        if m.record.is_empty() {
            return bad(
                p.k("record"),
                "expected at least one of porosity, coordination, stress",
            );
        }
        for (k, r) in m.record.iter().enumerate() {
            // Two equal columns failed the run's HDF5 file after the whole run (hostile pass D6).
            if m.record[..k].contains(r) {
                return bad(
                    p.k("record").i(k),
                    format!("\"{r}\" is listed twice: expected each quantity once"),
                );
            }
        }
    }
    Ok(())
}

/// `[[stages]]`: kinds, ends, strike-offs, motions.
fn stages(s: &Scenario) -> Result<(), Invalid> {
    if s.stages.is_empty() {
        return bad(root("stages"), "expected at least one [[stages]] entry");
    }
    unique(
        root("stages"),
        s.stages.iter().map(|st| st.name.as_str()),
        "stage",
    )?;
    for (i, st) in s.stages.iter().enumerate() {
        let p = root("stages").i(i);
        match st.kind {
            StageType::Settle => {
                forbid(
                    p.k("duration"),
                    &st.duration,
                    "a settle stage ends at equilibrium (use ratio, max_steps)",
                )?;
                forbid(
                    p.k("steps"),
                    &st.steps,
                    "a settle stage ends at equilibrium (use ratio, max_steps)",
                )?;
                positive(
                    p.k("ratio"),
                    need(
                        p.clone(),
                        st.ratio,
                        "ratio (the mean unbalanced-force ratio to reach, e.g. 1e-3)",
                    )?,
                    "ratio",
                )?;
                let max = need(p.clone(), st.max_steps, "max_steps (a step limit)")?;
                if max == 0 {
                    return bad(p.k("max_steps"), "0 is invalid: expected at least 1 step");
                }
                if st.check_every == 0 {
                    return bad(p.k("check_every"), "0 is invalid: expected at least 1 step");
                }
                if let Some(min) = st.min_steps {
                    if min > max {
                        return bad(
                            p.k("min_steps"),
                            format!("{min} is invalid: expected min_steps <= max_steps = {max}"),
                        );
                    }
                }
            }
            StageType::Run => {
                forbid(p.k("ratio"), &st.ratio, "ratio is for type = \"settle\"")?;
                forbid(
                    p.k("max_steps"),
                    &st.max_steps,
                    "max_steps is for type = \"settle\"",
                )?;
                forbid(
                    p.k("min_steps"),
                    &st.min_steps,
                    "min_steps is for type = \"settle\"",
                )?;
                match (st.duration, st.steps) {
                    (Some(_), Some(_)) => {
                        return bad(p.k("steps"), "give duration or steps, not both")
                    }
                    (Some(d), None) => positive(p.k("duration"), d, "duration [s]")?,
                    (None, Some(0)) => {
                        return bad(p.k("steps"), "0 is invalid: expected at least 1 step")
                    }
                    (None, Some(_)) => {}
                    (None, None) => return bad(p, "missing: duration [s] or steps"),
                }
            }
        }
        if let Some(y) = st.strike_off {
            finite(p.k("strike_off"), y)?;
        }
        for (k, m) in st.motion.iter().enumerate() {
            let p = p.k("motion").i(k);
            // The last of two motions of one wall won silently (hostile pass D5).
            if st.motion[..k].iter().any(|earlier| earlier.wall == m.wall) {
                return bad(
                    p.k("wall"),
                    format!(
                        "\"{}\" is moved twice in this stage: expected one motion per wall",
                        m.wall
                    ),
                );
            }
            if let Some(k) = tool_kind(s, &m.wall) {
                if let Some(key) = servo_key(m) {
                    return bad(
                        p.k(key),
                        format!(
                            "\"{}\" is a tool: expected {key} only for a wall with a servo",
                            m.wall
                        ),
                    );
                }
                match (&m.velocity, &m.profile) {
                    (Some(_), Some(_)) => {
                        return bad(p.k("profile"), "give velocity or profile, not both")
                    }
                    (None, None) => {
                        return bad(p, "missing: velocity = [vx, vy, omega] or profile")
                    }
                    (Some(v), None) => {
                        for (c, x) in v.iter().enumerate() {
                            finite(p.k("velocity").i(c), *x)?;
                        }
                    }
                    (None, Some(pr)) => profile(p.k("profile"), pr)?,
                }
                tool_motion(&p, k, &m.wall, m.velocity, m.profile.as_deref())?;
                continue;
            }
            let Some(w) = s.walls.iter().find(|w| w.name == m.wall) else {
                return bad(
                    p.k("wall"),
                    format!(
                        "wall \"{}\" is not defined in [[walls]], [[blades]] or [[buckets]]",
                        m.wall
                    ),
                );
            };
            if let Some(key) = servo_key(m) {
                if w.servo.is_none() {
                    return bad(
                        p.k(key),
                        format!(
                            "wall \"{}\" has no servo: expected {key} only for a wall with `servo`",
                            m.wall
                        ),
                    );
                }
                if let Some(t) = m.target_stress {
                    positive(p.k("target_stress"), t, "a compressive stress [Pa]")?;
                }
                if let Some(v) = m.max_speed {
                    positive(p.k("max_speed"), v, "a speed [m/s]")?;
                }
                if m.velocity.is_none() && m.profile.is_none() {
                    continue;
                }
            }
            if w.free.len() == 3 {
                return bad(
                    p.k("wall"),
                    format!("wall \"{}\" has no prescribed degree of freedom", m.wall),
                );
            }
            match (&m.velocity, &m.profile) {
                (Some(v), None) => {
                    for (c, x) in v.iter().enumerate() {
                        finite(p.k("velocity").i(c), *x)?;
                    }
                }
                (None, Some(pr)) => profile(p.k("profile"), pr)?,
                (Some(_), Some(_)) => {
                    return bad(p.k("profile"), "give velocity or profile, not both")
                }
                (None, None) if w.servo.is_some() => {
                    return bad(
                        p,
                        "missing: velocity = [vx, vy, omega], profile, target_stress or max_speed",
                    )
                }
                (None, None) => return bad(p, "missing: velocity = [vx, vy, omega] or profile"),
            }
        }
    }
    Ok(())
}

/// The first servo key a stage motion gives (`target_stress`, `max_speed`).
fn servo_key(m: &MotionSpec) -> Option<&'static str> {
    if m.target_stress.is_some() {
        Some("target_stress")
    } else if m.max_speed.is_some() {
        Some("max_speed")
    } else {
        None
    }
}

/// `[output]`: record, frame and checkpoint periods, plotted tools.
fn output(s: &Scenario) -> Result<(), Invalid> {
    let o = &s.output;
    let p = root("output");
    for (k, v) in [
        ("record_every", o.record_every),
        ("checkpoint_every", o.checkpoint_every),
    ] {
        if v == 0 {
            return bad(p.k(k), "0 is invalid: expected at least 1 step");
        }
    }
    if o.dir.as_deref() == Some("") {
        return bad(p.k("dir"), "expected a non-empty directory name");
    }
    if let Some(tools) = &o.tools {
        for (k, t) in tools.iter().enumerate() {
            if !s.walls.iter().any(|w| &w.name == t) && tool_kind(s, t).is_none() {
                return bad(
                    p.k("tools").i(k),
                    format!("wall \"{t}\" is not defined in [[walls]], [[blades]] or [[buckets]]"),
                );
            }
        }
    }
    Ok(())
}

/// `[analysis]`, `[side_friction]`, `[constant_depth]` and `[compare]`, where given.
fn optional_sections(s: &Scenario) -> Result<(), Invalid> {
    if let Some(a) = &s.analysis {
        analysis(s, a)?;
    }
    if let Some(f) = &s.side_friction {
        side_friction(f)?;
        if let Some(st) = &f.from_stage {
            if !s.stages.iter().any(|x| &x.name == st) {
                return bad(
                    root("side_friction").k("from_stage"),
                    format!("stage \"{st}\" is not defined in [[stages]]"),
                );
            }
        }
    }
    if let Some(c) = &s.constant_depth {
        constant_depth(s, c)?;
    }
    if let Some(c) = &s.compare {
        let p = root("compare");
        match &c.blade {
            Some(b) => {
                if !s.blades.iter().any(|x| &x.name == b) {
                    return bad(
                        p.k("blade"),
                        format!("blade \"{b}\" is not defined in [[blades]]"),
                    );
                }
            }
            None => {
                if s.blades.len() != 1 && !(s.blades.is_empty() && s.buckets.len() == 1) {
                    return bad(
                        p,
                        format!(
                            "missing: blade = \"NAME\" ({} [[blades]] entries: expected exactly one when blade is not given)",
                            s.blades.len()
                        ),
                    );
                }
            }
        }
        if !(c.phi_deg > 0.0 && c.phi_deg < 90.0) {
            return bad(
                p.k("phi_deg"),
                format!("{} is invalid: expected 0 < phi_deg < 90", c.phi_deg),
            );
        }
        if !(c.delta_deg >= 0.0 && c.delta_deg <= c.phi_deg) {
            return bad(
                p.k("delta_deg"),
                format!(
                    "{} is invalid: expected 0 <= delta_deg <= phi_deg = {}",
                    c.delta_deg, c.phi_deg
                ),
            );
        }
        positive(p.k("bulk_density"), c.bulk_density, "bulk_density [kg/m^3]")?;
        if let Some(w) = c.width {
            positive(p.k("width"), w, "width [m]")?;
        }
        if let Some(w) = c.window {
            point(p.k("window"), w)?;
            if w[1] <= w[0] {
                return bad(
                    p.k("window"),
                    "expected [x0, x1] with x1 > x0 (displacements [m])",
                );
            }
        }
    }
    Ok(())
}

fn analysis(s: &Scenario, a: &AnalysisSpec) -> Result<(), Invalid> {
    let p = root("analysis");
    if a.version != 1 {
        return bad(
            p.k("version"),
            format!("{} is not supported: expected version = 1", a.version),
        );
    }
    match &a.tool {
        Some(t) => {
            if tool_kind(s, t).is_none() {
                return bad(
                    p.k("tool"),
                    format!("\"{t}\" is not defined in [[blades]] or [[buckets]]"),
                );
            }
        }
        None => {
            let n = s.blades.len() + s.buckets.len();
            if a.enabled && n != 1 {
                return bad(
                    p,
                    format!(
                        "missing: tool = \"NAME\" ({n} [[blades]] and [[buckets]] entries: expected exactly one when tool is not given)"
                    ),
                );
            }
        }
    }
    positive(
        p.k("reset_displacement"),
        a.reset_displacement,
        "reset_displacement [m]",
    )?;
    positive(p.k("window"), a.window, "window [m]")?;
    if !(a.rupture_threshold.is_finite() && a.rupture_threshold > 0.0 && a.rupture_threshold < 1.0)
    {
        return bad(
            p.k("rupture_threshold"),
            format!(
                "{} is invalid: expected 0 < rupture_threshold < 1 (0.02: the 2 % rule)",
                a.rupture_threshold
            ),
        );
    }
    if !(a.rupture_front_quantile > 0.0 && a.rupture_front_quantile <= 1.0) {
        return bad(
            p.k("rupture_front_quantile"),
            format!(
                "{} is invalid: expected 0 < rupture_front_quantile <= 1 (1: the farthest marked point of each band)",
                a.rupture_front_quantile
            ),
        );
    }
    for (k, v) in [
        ("rupture_bands", a.rupture_bands),
        ("tracer_every", a.tracer_every),
        ("surface_bins", a.surface_bins),
    ] {
        if v == 0 {
            return bad(p.k(k), "0 is invalid: expected at least 1");
        }
    }
    for (c, v) in a.velocity_cells.iter().enumerate() {
        if *v == 0 {
            return bad(
                p.k("velocity_cells").i(c),
                "0 is invalid: expected at least 1 cell",
            );
        }
    }
    // Cells are allocated per sample; a grid beyond this aborted on allocation or wrapped its
    // cell count after the whole run (issue 18, hostile pass D7).
    let [nx, ny] = a.velocity_cells;
    if nx.saturating_mul(ny) > MAX_VELOCITY_CELLS {
        return bad(
            p.k("velocity_cells"),
            format!(
                "[{nx}, {ny}] is invalid: expected at most {MAX_VELOCITY_CELLS} cells in all (nx ny)"
            ),
        );
    }
    non_negative(p.k("force_chain_min"), a.force_chain_min, "force_chain_min")?;
    positive(p.k("moving_zone_pdr"), a.moving_zone_pdr, "moving_zone_pdr")?;
    if !(a.repose_deg > 0.0 && a.repose_deg < 90.0) {
        return bad(
            p.k("repose_deg"),
            format!("{} is invalid: expected 0 < repose_deg < 90", a.repose_deg),
        );
    }
    if !(a.bed_solid_fraction > 0.0 && a.bed_solid_fraction <= 1.0) {
        return bad(
            p.k("bed_solid_fraction"),
            format!(
                "{} is invalid: expected 0 < bed_solid_fraction <= 1",
                a.bed_solid_fraction
            ),
        );
    }
    point(p.k("bvr_window"), a.bvr_window)?;
    if a.bvr_window[1] <= a.bvr_window[0] {
        return bad(
            p.k("bvr_window"),
            "expected [x0, x1] with x1 > x0 (displacements [m])",
        );
    }
    let t = &a.transducer;
    let p = p.k("transducer");
    non_negative(p.k("strain_noise"), t.strain_noise, "strain_noise")?;
    non_negative(
        p.k("filter_time_constant"),
        t.filter_time_constant,
        "filter_time_constant [s]",
    )?;
    non_negative(
        p.k("bearing_friction"),
        t.bearing_friction,
        "bearing_friction [N]",
    )
}

fn constant_depth(s: &Scenario, c: &ConstantDepthSpec) -> Result<(), Invalid> {
    let p = root("constant_depth");
    match (&c.blade, c.level) {
        (Some(b), _) if !s.blades.iter().any(|x| &x.name == b) => {
            return bad(
                p.k("blade"),
                format!("blade \"{b}\" is not defined in [[blades]]"),
            );
        }
        (None, None) if s.blades.len() != 1 => {
            return bad(
                p,
                format!(
                    "missing: level = Y [m] or blade = \"NAME\" ({} [[blades]] entries: the level defaults to the only blade's surface_y)",
                    s.blades.len()
                ),
            );
        }
        (_, Some(level)) => finite(p.k("level"), level)?,
        _ => {}
    }
    if let Some([lo, hi]) = c.x_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return bad(
                p.k("x_range"),
                format!("[{lo}, {hi}] is invalid: expected [x_min, x_max] with x_min < x_max [m]"),
            );
        }
    }
    if c.every == 0 {
        return bad(p.k("every"), "0 is invalid: expected at least 1 step");
    }
    if c.first_stage(s).is_none() {
        return bad(
            p.k("from_stage"),
            match &c.from_stage {
                Some(st) => format!("stage \"{st}\" is not defined in [[stages]]"),
                None => "missing: no stage of type \"run\" to start from; name one".into(),
            },
        );
    }
    Ok(())
}

fn side_friction(f: &SideFrictionSpec) -> Result<(), Invalid> {
    let p = root("side_friction");
    if !(f.glass_friction_deg > 0.0 && f.glass_friction_deg < 90.0) {
        return bad(
            p.k("glass_friction_deg"),
            format!(
                "{} is invalid: expected 0 < glass_friction_deg < 90 (corn: 11.7)",
                f.glass_friction_deg
            ),
        );
    }
    positive(
        p.k("lateral_ratio"),
        f.lateral_ratio,
        "the lateral stress ratio K",
    )?;
    if !(f.solid_fraction > 0.0 && f.solid_fraction <= 1.0) {
        return bad(
            p.k("solid_fraction"),
            format!(
                "{} is invalid: expected 0 < solid_fraction <= 1",
                f.solid_fraction
            ),
        );
    }
    positive(p.k("column_width"), f.column_width, "column_width [m]")?;
    positive(
        p.k("velocity_scale"),
        f.velocity_scale,
        "velocity_scale [m/s]",
    )?;
    if f.update_every == 0 {
        return bad(
            p.k("update_every"),
            "0 is invalid: expected at least 1 step",
        );
    }
    Ok(())
}

/// What a tool name refers to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToolKind {
    /// A `[[blades]]` entry (locked arm: x only).
    Blade,
    /// A `[[buckets]]` entry on a free vertical arm (x only prescribed).
    FreeBucket,
    /// A `[[buckets]]` entry with both translations prescribed.
    PrescribedBucket,
}

/// The kind of the blade or bucket called `name`, if there is one.
pub fn tool_kind(s: &Scenario, name: &str) -> Option<ToolKind> {
    if s.blades.iter().any(|b| b.name == name) {
        return Some(ToolKind::Blade);
    }
    s.buckets.iter().find(|b| b.name == name).map(|b| {
        if b.arm == ArmName::Prescribed {
            ToolKind::PrescribedBucket
        } else {
            ToolKind::FreeBucket
        }
    })
}

/// Checks that a velocity or profile suits the tool's arm.
fn tool_motion(
    p: &KeyPath,
    kind: ToolKind,
    name: &str,
    velocity: Option<[f64; 3]>,
    prof: Option<&[[f64; 4]]>,
) -> Result<(), Invalid> {
    let (why, comps): (&str, &[usize]) = match kind {
        ToolKind::Blade => (
            "the blade's arm is locked: only vx may be non-zero",
            &[1, 2],
        ),
        ToolKind::FreeBucket => (
            "the bucket's arm is free vertically: only vx (the trolley) may be non-zero",
            &[1, 2],
        ),
        ToolKind::PrescribedBucket => ("the bucket does not rotate: omega must be 0", &[2]),
    };
    if let Some(v) = velocity {
        for &c in comps {
            if v[c] != 0.0 {
                return bad(
                    p.k("velocity").i(c),
                    format!("{} is invalid for \"{name}\": {why}", v[c]),
                );
            }
        }
    }
    if let Some(pr) = prof {
        for (k, q) in pr.iter().enumerate() {
            for &c in comps {
                if q[c + 1] != 0.0 {
                    return bad(
                        p.k("profile").i(k).i(c + 1),
                        format!("{} is invalid for \"{name}\": {why}", q[c + 1]),
                    );
                }
            }
        }
    }
    Ok(())
}

/// The rig's blade parameters of a `[[blades]]` entry.
pub fn blade_spec(b: &BladeSection) -> rig::geometry::BladeSpec {
    rig::geometry::BladeSpec {
        height: b.height,
        rake_deg: b.alpha_deg,
        depth: b.depth,
        thickness: b.thickness,
        transducer_standoff: b.transducer_standoff,
        transducer_offset: b.transducer_offset,
    }
}

/// The rig's bucket parameters of a `[[buckets]]` entry (Table G.1 where a key is absent).
pub fn bucket_spec(b: &BucketSection) -> rig::geometry::BucketSpec {
    let d = rig::geometry::BucketSpec::default();
    rig::geometry::BucketSpec {
        length: b.length.unwrap_or(d.length),
        height: b.height.unwrap_or(d.height),
        width: b.width.unwrap_or(d.width),
        tooth_length: b.tooth_length.unwrap_or(d.tooth_length),
        tooth_angle_deg: b.tooth_angle_deg.unwrap_or(d.tooth_angle_deg),
        inner_radius: b.inner_radius.unwrap_or(d.inner_radius),
        thickness: b.thickness.unwrap_or(d.thickness),
        transducer_point: b
            .transducer_point
            .map(|q| granular_core::math::Vec2::new(q[0], q[1]))
            .unwrap_or(d.transducer_point),
    }
}

/// A blade's outline (its four corners in order) at its creation pose.
pub fn blade_outline(b: &BladeSection) -> [granular_core::math::Vec2; 4] {
    blade_spec(b).geometry(b.tip_x, b.surface_y).corners
}

/// Bounding box `[[x0, y0], [x1, y1]]` of a blade's outline at its creation pose.
pub fn blade_bounds(b: &BladeSection) -> [[f64; 2]; 2] {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for c in blade_outline(b) {
        lo = [lo[0].min(c.x), lo[1].min(c.y)];
        hi = [hi[0].max(c.x), hi[1].max(c.y)];
    }
    [lo, hi]
}

/// Bounding box of a bucket's outline at its creation pose.
pub fn bucket_bounds(b: &BucketSection) -> [[f64; 2]; 2] {
    let spec = bucket_spec(b);
    let g = spec.geometry(granular_core::math::Vec2::new(
        b.arc_centre[0],
        b.arc_centre[1],
    ));
    let (ri, t) = (spec.inner_radius, spec.thickness);
    let tip = g.world(g.tooth_tip());
    let lo = g.world(granular_core::math::Vec2::new(-ri - t, -ri - t));
    let top = g.world(granular_core::math::Vec2::new(0.0, spec.height - ri));
    [[lo.x, lo.y.min(tip.y)], [tip.x, top.y]]
}

fn tools<'a>(
    s: &Scenario,
    material: &dyn Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid>,
) -> Result<(), Invalid> {
    let rigid = |path: KeyPath, name: &str| -> Result<(), Invalid> {
        let m = material(path.clone(), name)?;
        if m.rigid {
            Ok(())
        } else {
            bad(
                path,
                format!(
                    "\"{}\" is a particle material: expected a rigid wall material (rigid = true)",
                    m.name
                ),
            )
        }
    };
    let mut names: Vec<String> = s.walls.iter().map(|w| w.name.clone()).collect();
    let check_name = |path: KeyPath, n: &str, names: &mut Vec<String>| {
        if n.is_empty() {
            return bad(path, "expected a non-empty name");
        }
        ident(path.clone(), n)?;
        if names.iter().any(|x| x == n) {
            return bad(
                path,
                format!(
                    "\"{n}\" is used twice: expected unique names among walls, blades and buckets"
                ),
            );
        }
        names.push(n.to_string());
        Ok(())
    };
    let motion = |p: &KeyPath, v: &Option<[f64; 3]>, pr: &Option<Vec<[f64; 4]>>| {
        if v.is_some() && pr.is_some() {
            return bad(p.k("profile"), "give velocity or profile, not both");
        }
        if let Some(v) = v {
            for (c, x) in v.iter().enumerate() {
                finite(p.k("velocity").i(c), *x)?;
            }
        }
        if let Some(pr) = pr {
            profile(p.k("profile"), pr)?;
        }
        Ok(())
    };
    for (i, b) in s.blades.iter().enumerate() {
        let p = root("blades").i(i);
        let n = b.name.as_str();
        check_name(p.k("name"), n, &mut names)?;
        rigid(p.k("material"), &b.material)?;
        positive(p.k("height"), b.height, "blade height H [m]")?;
        if !(b.alpha_deg > 0.0 && b.alpha_deg < 180.0) {
            return bad(
                p.k("alpha_deg"),
                format!(
                    "{} is invalid: expected 0 < alpha_deg < 180 (90: vertical)",
                    b.alpha_deg
                ),
            );
        }
        positive(p.k("depth"), b.depth, "immersed depth h [m]")?;
        if b.depth > b.height * b.alpha_deg.to_radians().sin() {
            return bad(
                p.k("depth"),
                format!(
                    "{} is invalid: expected depth <= H sin(alpha) = {:.6} (the blade's top above the surface)",
                    b.depth,
                    b.height * b.alpha_deg.to_radians().sin()
                ),
            );
        }
        positive(p.k("thickness"), b.thickness, "plate thickness [m]")?;
        finite(p.k("tip_x"), b.tip_x)?;
        finite(p.k("surface_y"), b.surface_y)?;
        finite(p.k("transducer_standoff"), b.transducer_standoff)?;
        finite(p.k("transducer_offset"), b.transducer_offset)?;
        motion(&p, &b.velocity, &b.profile)?;
        tool_motion(&p, ToolKind::Blade, n, b.velocity, b.profile.as_deref())?;
        if let Some(stage) = &b.placed_at {
            if !s.stages.iter().any(|st| &st.name == stage) {
                let names: Vec<&str> = s.stages.iter().map(|st| st.name.as_str()).collect();
                return bad(
                    p.k("placed_at"),
                    format!(
                        "\"{stage}\" is not a stage: expected one of {names:?} (the stage at whose start the blade is put into the bed)"
                    ),
                );
            }
            let moving = b.profile.is_some() || b.velocity.is_some_and(|v| v != [0.0; 3]);
            if moving {
                return bad(
                    p.k("placed_at"),
                    "a blade put into the bed later waits at rest: give its motion as a stage motion of that stage or a later one, not as velocity or profile",
                );
            }
        }
    }
    for (i, b) in s.buckets.iter().enumerate() {
        let p = root("buckets").i(i);
        let n = b.name.as_str();
        check_name(p.k("name"), n, &mut names)?;
        rigid(p.k("material"), &b.material)?;
        point(p.k("arc_centre"), b.arc_centre)?;
        for (k, v) in [
            ("length", b.length),
            ("height", b.height),
            ("width", b.width),
            ("tooth_length", b.tooth_length),
            ("inner_radius", b.inner_radius),
            ("thickness", b.thickness),
        ] {
            if let Some(v) = v {
                positive(p.k(k), v, &format!("{k} [m]"))?;
            }
        }
        if let Some(o) = b.transducer_point {
            point(p.k("transducer_point"), o)?;
        }
        let spec = bucket_spec(b);
        if !(spec.tooth_angle_deg > 0.0 && spec.tooth_angle_deg < 90.0) {
            return bad(
                p.k("tooth_angle_deg"),
                format!(
                    "{} is invalid: expected 0 < tooth_angle_deg < 90",
                    spec.tooth_angle_deg
                ),
            );
        }
        if spec.inner_radius >= spec.length.min(spec.height) {
            return bad(
                p.k("inner_radius"),
                format!(
                    "{} is invalid: expected inner_radius < min(length, height) = {}",
                    spec.inner_radius,
                    spec.length.min(spec.height)
                ),
            );
        }
        if spec.tooth_length * spec.tooth_angle_deg.to_radians().sin() <= spec.thickness {
            return bad(
                p.k("tooth_length"),
                format!(
                    "{} is invalid: expected a tooth reaching below the bottom plate (tooth_length sin(tooth_angle) > thickness = {})",
                    spec.tooth_length, spec.thickness
                ),
            );
        }
        let kind = if b.arm == ArmName::Prescribed {
            forbid(
                p.k("weight"),
                &b.weight,
                "weight is for arm = \"free_vertical\"",
            )?;
            forbid(p.k("mass"), &b.mass, "mass is for arm = \"free_vertical\"")?;
            ToolKind::PrescribedBucket
        } else {
            let w = need(
                p.clone(),
                b.weight,
                "weight [N] (Wb on the free vertical arm, e.g. 138.3)",
            )?;
            non_negative(p.k("weight"), w, "weight [N]")?;
            match b.mass {
                Some(m) => positive(p.k("mass"), m, "mass [kg]")?,
                None => positive(
                    p.k("weight"),
                    w,
                    "weight [N] when mass is not given (mass = Wb / 9.81)",
                )?,
            }
            ToolKind::FreeBucket
        };
        motion(&p, &b.velocity, &b.profile)?;
        tool_motion(&p, kind, n, b.velocity, b.profile.as_deref())?;
    }
    // Rained grains are placed clear of every wall and outside every blade's outline, so a rain
    // region may reach into a blade (the wedge under a raked blade is rained as everywhere else).
    // A bucket's outline is not a closed polygon, and lattice grains are placed without regard to
    // walls: no region of those may start inside a tool.
    let boxes: Vec<(&str, [[f64; 2]; 2], bool)> = s
        .blades
        .iter()
        .filter(|b| b.placed_at.is_none())
        .map(|b| (b.name.as_str(), blade_bounds(b), true))
        .chain(
            s.buckets
                .iter()
                .map(|b| (b.name.as_str(), bucket_bounds(b), false)),
        )
        .collect();
    for (i, g) in s.particles.iter().enumerate() {
        let r = g.region;
        for (name, bb, closed) in &boxes {
            if *closed && g.method != FillMethod::Lattice {
                continue;
            }
            if r[0][0] < bb[1][0] && r[1][0] > bb[0][0] && r[0][1] < bb[1][1] && r[1][1] > bb[0][1]
            {
                let why = if *closed {
                    "lattice grains are placed without regard to walls"
                } else {
                    "grains are placed clear of a bucket's plates, not of the space they enclose"
                };
                return bad(
                    root("particles").i(i).k("region"),
                    format!(
                        "overlaps \"{name}\" (its outline spans [[{:.4}, {:.4}], [{:.4}, {:.4}]]): {why}, so none may start inside it; fill around it",
                        bb[0][0], bb[0][1], bb[1][0], bb[1][1]
                    ),
                );
            }
        }
    }
    Ok(())
}

fn element<'a>(
    p: &KeyPath,
    e: &ElementSpec,
    material: &dyn Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid>,
) -> Result<(), Invalid> {
    let m = material(p.k("material"), &e.material)?;
    if !m.rigid {
        return bad(
            p.k("material"),
            format!(
                "\"{}\" is a particle material: expected a rigid wall material (rigid = true)",
                m.name
            ),
        );
    }
    let t = e.kind;
    let only = |key: &str, present: bool, kinds: &str| -> Result<(), Invalid> {
        if present {
            bad(
                p.k(key),
                format!("{key} is for type = {kinds}, not \"{t}\""),
            )
        } else {
            Ok(())
        }
    };
    let is = |k: ElementType| t == k;
    only(
        "start",
        e.start.is_some() && !is(ElementType::Segment),
        "\"segment\"",
    )?;
    only(
        "end",
        e.end.is_some() && !is(ElementType::Segment),
        "\"segment\"",
    )?;
    only(
        "centre",
        e.centre.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "radius",
        e.radius.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "start_angle",
        e.start_angle.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "sweep",
        e.sweep.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "inner",
        e.inner.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "points",
        e.points.is_some() && !is(ElementType::Polyline),
        "\"polyline\"",
    )?;
    only(
        "closed",
        e.closed.is_some() && !is(ElementType::Polyline),
        "\"polyline\"",
    )?;
    only("lo", e.lo.is_some() && !is(ElementType::Box), "\"box\"")?;
    only("hi", e.hi.is_some() && !is(ElementType::Box), "\"box\"")?;
    only("lid", e.lid.is_some() && !is(ElementType::Box), "\"box\"")?;
    if let Some(part) = &e.part {
        if is(ElementType::Box) {
            return bad(
                p.k("part"),
                "a box names its parts left, floor, right (and top)",
            );
        }
        if part.is_empty() {
            return bad(p.k("part"), "expected a non-empty part name");
        }
        ident(p.k("part"), part)?;
    }
    match t {
        ElementType::Segment => {
            let a = need(p.clone(), e.start, "start = [x, y] of the segment")?;
            let b = need(p.clone(), e.end, "end = [x, y] of the segment")?;
            point(p.k("start"), a)?;
            point(p.k("end"), b)?;
            if a == b {
                return bad(p.k("end"), "expected end different from start");
            }
        }
        ElementType::Arc => {
            point(
                p.k("centre"),
                need(p.clone(), e.centre, "centre = [x, y] of the arc")?,
            )?;
            positive(
                p.k("radius"),
                need(p.clone(), e.radius, "radius [m] of the arc")?,
                "radius [m]",
            )?;
            finite(
                p.k("start_angle"),
                need(p.clone(), e.start_angle, "start_angle [rad] of the arc")?,
            )?;
            let sw = need(p.clone(), e.sweep, "sweep [rad] of the arc")?;
            if !(sw > 0.0 && sw <= 2.0 * std::f64::consts::PI) {
                return bad(
                    p.k("sweep"),
                    format!("{sw} is invalid: expected 0 < sweep <= 2 pi [rad]"),
                );
            }
        }
        ElementType::Polyline => {
            let pts = e.points.as_ref().ok_or_else(|| {
                (
                    p.clone(),
                    "missing: points = [[x, y], ...] of the polyline".to_string(),
                )
            })?;
            if pts.len() < 2 {
                return bad(
                    p.k("points"),
                    format!("{} point(s): expected at least 2", pts.len()),
                );
            }
            for (k, q) in pts.iter().enumerate() {
                point(p.k("points").i(k), *q)?;
                if k > 0 && *q == pts[k - 1] {
                    return bad(
                        p.k("points").i(k),
                        "repeats the previous point: expected distinct consecutive points",
                    );
                }
            }
        }
        ElementType::Box => {
            let lo = need(p.clone(), e.lo, "lo = [x0, y0] of the box")?;
            let hi = need(p.clone(), e.hi, "hi = [x1, y1] of the box")?;
            point(p.k("lo"), lo)?;
            point(p.k("hi"), hi)?;
            if !(hi[0] > lo[0] && hi[1] > lo[1]) {
                return bad(
                    p.k("hi"),
                    "expected hi above and to the right of lo (x1 > x0, y1 > y0)",
                );
            }
        }
    }
    Ok(())
}

/// Applies `KEY=VALUE` overrides (the CLI's `--set`, a sweep's parameters) to a scenario's text,
/// so that a run records exactly what it ran and every override is checked like the file's own
/// keys. KEY is a dotted path of tables; an array of tables takes an index or the entry's name
/// (`stages[1].steps`, `materials[corn].friction`, `particles[0].radius.min`); VALUE is a TOML
/// value (`3`, `0.5`, `[0.0, -9.81]`, `"rain"`) or else a bare string (`gpu`).
pub fn with_overrides(text: &str, overrides: &[String]) -> Result<String, String> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        format!("the scenario is not valid TOML: {}", e.message())
    })?;
    for o in overrides {
        let (key, value) = o
            .split_once('=')
            .ok_or_else(|| format!("--set {o} is invalid: expected KEY=VALUE"))?;
        let (key, value) = (key.trim(), value.trim());
        let value: toml_edit::Value = value
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value));
        set_key(doc.as_table_mut(), key, value).map_err(|e| format!("--set {o}: {e}"))?;
    }
    Ok(doc.to_string())
}

/// One segment of an override's key: a name with an optional `[index or name]`.
fn key_segment(segment: &str) -> Result<(&str, Option<&str>), String> {
    match segment.split_once('[') {
        None => Ok((segment, None)),
        Some((name, rest)) => match rest.strip_suffix(']') {
            Some(entry) if !name.is_empty() && !entry.is_empty() => Ok((name, Some(entry))),
            _ => Err(format!(
                "\"{segment}\" is invalid: expected NAME or NAME[INDEX]"
            )),
        },
    }
}

fn set_key(
    table: &mut dyn toml_edit::TableLike,
    key: &str,
    value: toml_edit::Value,
) -> Result<(), String> {
    let (head, tail) = match key.split_once('.') {
        Some((h, t)) => (h, Some(t)),
        None => (key, None),
    };
    let (name, entry) = key_segment(head)?;
    match (entry, tail) {
        (None, None) => {
            table.insert(name, toml_edit::Item::Value(value));
            Ok(())
        }
        (None, Some(tail)) => {
            if table.get(name).is_none() {
                table.insert(name, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            let inner = table
                .get_mut(name)
                .and_then(|i| i.as_table_like_mut())
                .ok_or_else(|| format!("{name} is not a table"))?;
            set_key(inner, tail, value)
        }
        (Some(_), None) => Err(format!(
            "{head} names an entry of [[{name}]]: expected a key inside it, e.g. {head}.KEY"
        )),
        (Some(entry), Some(tail)) => {
            let entries = table
                .get_mut(name)
                .and_then(|i| i.as_array_of_tables_mut())
                .ok_or_else(|| format!("the scenario has no [[{name}]] entries"))?;
            let count = entries.len();
            let index = match entry.parse::<usize>() {
                Ok(k) => k,
                Err(_) => entries
                    .iter()
                    .position(|t| t.get("name").and_then(|n| n.as_str()) == Some(entry))
                    .ok_or_else(|| format!("no [[{name}]] entry is named \"{entry}\""))?,
            };
            let t = entries.get_mut(index).ok_or_else(|| {
                format!(
                    "{name}[{index}] is out of range: the scenario has {count} [[{name}]] entries"
                )
            })?;
            set_key(t, tail, value)
        }
    }
}
