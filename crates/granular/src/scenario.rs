//! Scenario files: the TOML schema (serde, unknown keys rejected), semantic validation, and error
//! messages located at `FILE:LINE:COL` in the source text. See `scenarios/README.md`.
//!
//! Parsing is two steps: serde turns the text into the structs below (syntax errors, unknown
//! keys, wrong types, missing keys and unknown names are reported with the span `toml` gives,
//! prefixed by the key found at that span), then [`validate`] checks values and
//! cross-references and names the offending key by its path, which is located in the text with
//! `toml_edit`'s spans.
//!
//! Here: the schema and [`parse`]. `names`: the named choices (enums); `locate`: key paths,
//! spans and located errors; `validate/`: the checks, a file per section; `tools`: blades and
//! buckets as the rig's tools; `overrides`: `--set KEY=VALUE`.

use granular_core::contact::LawKind;
use serde::{Deserialize, Serialize};
use std::fmt;

mod bonds;
mod locate;
pub mod names;
mod overrides;
mod tools;
mod validate;

pub use bonds::*;
pub use granular_core::bond::BondKind;
pub use locate::*;
pub use names::{
    ArmName, Axis, BackendName, DistributionName, Dof, ElementType, FillMethod, MassModelName,
    Named, PrecisionName, Recorded, StageType, TimeStepEstimate, TransducerMethodName,
    VerticalStressName,
};
pub use overrides::*;
pub use tools::*;
pub use validate::bonds::{check_bond_keys, install_entry};
pub use validate::{validate, MAX_THREADS, MAX_VELOCITY_CELLS, MIN_TIME_STEP};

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
    /// Bond kinds per material pair, installed by stages (`[[stages.install_bonds]]`).
    #[serde(default)]
    pub bonds: Vec<BondSection>,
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
    /// A stored bed: the state at the end of a stage, made once and started from by every
    /// scenario that shares what shaped it.
    pub bed: Option<BedSpec>,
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
    /// The critical step the automatic time step scales: "pfc" (PFC's estimate) or "coupled"
    /// (the coupled bound, stable up to it); default "pfc".
    pub time_step_estimate: Option<TimeStepEstimate>,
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
            time_step_estimate: None,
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
/// G = relaxation x length x thickness / (sum of contact kn x dt), plus `velocity_memory` x the
/// wall's last velocity (`granular_core::wall::Servo`).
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
    /// Fraction of the wall's last velocity carried into the next, 0 <= m < 1 (0: PFC's servo;
    /// the lag behind a steadily dilating sample falls by 1 - m).
    #[serde(default)]
    pub velocity_memory: f64,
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
    /// Cohesion c of the bulk material [Pa] (default 0: a dry grain; a bonded one's from the
    /// shear box's envelope).
    #[serde(default)]
    pub cohesion: f64,
    /// Adhesion ca of the material on the blade [Pa] (default 0).
    #[serde(default)]
    pub adhesion: f64,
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
    /// Material properties changed at the start of the stage (PFC's `property` between
    /// stages: a sample packed with a low friction, then given its own).
    #[serde(default)]
    pub materials: Vec<StageMaterialSpec>,
    /// Bonds installed at the start of the stage (after its material changes), as PFC users
    /// bond a sample once it has settled.
    #[serde(default)]
    pub install_bonds: Vec<InstallBondsSpec>,
}

/// `[[stages.materials]]`: a material's friction changed from the stage start on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageMaterialSpec {
    /// The material's name.
    pub name: String,
    /// Its friction coefficient from the stage start on (a `[[pairs]]` friction of the
    /// material still overrides it for that pair).
    pub friction: Option<f64>,
    /// Its rolling-resistance coefficient from the stage start on.
    pub rolling_friction: Option<f64>,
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

/// `[bed]`: the run's state at the end of stage `after` is stored in `file` the first time, and
/// every later run of a scenario that shares what shaped it (the simulation, materials, pairs,
/// clumps, walls, particles, side friction and constant-depth sections, the stages up to
/// `after`, and the blades in the box by then) starts from it at the next stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BedSpec {
    /// The bed file, relative to the scenario file's folder.
    pub file: String,
    /// The stage whose end state the bed is (not the last).
    pub after: String,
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
