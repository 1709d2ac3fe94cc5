//! Shared helpers of the integration tests: small systems built in a few lines, and the list of
//! backends every verification body runs on.
#![allow(missing_docs)]

use granular_core::prelude::*;

/// The backends under test: the CPU, and the GPU in f64 and in f32 where an adapter exists. With
/// `CI=true` a missing adapter fails the test (CI installs Mesa's lavapipe); elsewhere the GPU
/// cases are skipped with a note.
pub fn backends() -> Vec<Box<dyn Backend>> {
    let mut list: Vec<Box<dyn Backend>> = vec![Box::new(CpuBackend::new(1).expect("thread pool"))];
    for precision in [GpuPrecision::F64, GpuPrecision::F32] {
        if let Some(gpu) = gpu_backend(precision) {
            list.push(Box::new(gpu));
        }
    }
    list
}

/// How long a verification case runs. The closed forms hold at any size: `Full` is the case as
/// first derived, `Short` the same case with fewer or coarser steps, sized for a software
/// rasteriser (Mesa's lavapipe in CI, where every step is several dispatches on the CPU) and
/// checked against the same tolerances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// The case as derived (the CPU always runs it; the GPU under `make verify`).
    Full,
    /// The case shortened for the GPU in CI; the CPU runs it too, so that the shorter case is
    /// proven against the same tolerances on the reference backend.
    Short,
}

impl Size {
    /// `full` for the full case, `short` for the short one.
    pub fn pick<T>(self, full: T, short: T) -> T {
        match self {
            Size::Full => full,
            Size::Short => short,
        }
    }
}

/// `make verify` (`GRANULAR_VERIFY=full`): the GPU runs the full cases too.
pub fn full_verification() -> bool {
    std::env::var("GRANULAR_VERIFY").is_ok_and(|v| v == "full")
}

/// The backends under test, each with the sizes it runs: the CPU at both sizes, the GPU short
/// (and full as well under `make verify`).
pub fn sized_backends() -> Vec<(Box<dyn Backend>, Size)> {
    let mut list: Vec<(Box<dyn Backend>, Size)> = Vec::new();
    for size in [Size::Full, Size::Short] {
        list.push((Box::new(CpuBackend::new(1).expect("thread pool")), size));
    }
    for precision in [GpuPrecision::F64, GpuPrecision::F32] {
        let sizes: &[Size] = if full_verification() {
            &[Size::Full, Size::Short]
        } else {
            &[Size::Short]
        };
        for &size in sizes {
            if let Some(gpu) = gpu_backend(precision) {
                list.push((Box::new(gpu), size));
            }
        }
    }
    list
}

/// A backend's name, precision and case size, for messages.
pub fn label(backend: &dyn Backend, size: Size) -> String {
    format!(
        "{} {:?} {size:?}",
        backend.name(),
        backend.capabilities().precision
    )
}

/// A GPU backend of the given precision, or `None` (outside CI) when there is no adapter.
pub fn gpu_backend(precision: GpuPrecision) -> Option<GpuBackend> {
    let options = GpuOptions {
        precision,
        ..GpuOptions::default()
    };
    match GpuBackend::new(options) {
        Ok(b) => Some(b),
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true and no usable GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("note: GPU backend skipped ({e})");
            None
        }
    }
}

/// The tolerance stated for a backend's precision: `f64_tol` for the CPU and the f64 GPU path,
/// `f32_tol` for the f32 GPU path.
pub fn tolerance(backend: &dyn Backend, f64_tol: f64, f32_tol: f64) -> f64 {
    match backend.capabilities().precision {
        granular_core::backend::Precision::F64 => f64_tol,
        granular_core::backend::Precision::F32 => f32_tol,
    }
}

/// A linear-law grain material with dashpot ratios.
pub fn grain(kn: f64, ks: f64, mu: f64, beta_n: f64, beta_s: f64) -> Material {
    let mut m = Material::linear("grain", 1000.0, kn, ks, mu);
    m.normal_damping = beta_n;
    m.shear_damping = beta_s;
    m
}

/// A rigid wall material that leaves the stiffness to the grain (kn = ks = 0) with friction mu.
pub fn steel(mu: f64) -> Material {
    Material::linear("steel", 0.0, 0.0, 0.0, mu).as_rigid()
}

/// Parameters without gravity and damping and a fixed time step.
pub fn quiet_params(dt: f64) -> SimParams {
    SimParams {
        gravity: Vec2::zeros(),
        time_step: TimeStep::Fixed(dt),
        damping: BodyDamping {
            local: 0.0,
            viscous_rate: 0.0,
        },
        skin: 1e-3,
        ..SimParams::default()
    }
}

/// A state with the grain and steel materials.
pub fn state_with(params: SimParams, grain_material: Material, wall_mu: f64) -> State {
    let table = MaterialTable::new(vec![grain_material, steel(wall_mu)], vec![]).unwrap();
    State::new(params, table).unwrap()
}

/// Adds a fixed floor (active side up) spanning x in [-half, half] at y = 0.
pub fn add_floor(state: &mut State, half: f64) {
    let steel = state.materials.id("steel").unwrap();
    let floor = state
        .walls
        .add_body("floor", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    state
        .walls
        .add_segment(
            floor,
            "top",
            steel,
            Vec2::new(half, 0.0),
            Vec2::new(-half, 0.0),
            false,
        )
        .unwrap();
}

/// Relative error.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A box of width `w` and height `h` (fixed, parts left/floor/right) with `n` disks of radii in
/// [r_min, r_max] rained into its lower part; gravity down, local damping `alpha`.
pub fn rained_bed(
    n: usize,
    w: f64,
    r_min: f64,
    r_max: f64,
    mu: f64,
    alpha: f64,
    seed: u64,
) -> State {
    let params = SimParams {
        gravity: Vec2::new(0.0, -9.81),
        time_step: TimeStep::Auto { safety: 0.5 },
        damping: BodyDamping {
            local: alpha,
            viscous_rate: 0.0,
        },
        skin: 0.2 * r_min,
        ..SimParams::default()
    };
    let mut state = state_with(params, grain(1e5, 1e5, mu, 0.0, 0.0), mu);
    let steel = state.materials.id("steel").unwrap();
    let b = state
        .walls
        .add_body("box", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    state
        .walls
        .add_box(b, steel, Vec2::zeros(), Vec2::new(w, 4.0 * w), false)
        .unwrap();
    rain_disks(
        &mut state,
        [Vec2::zeros(), Vec2::new(w, 2.0 * w)],
        n,
        [r_min, r_max],
        seed,
    );
    state
}

/// Rains `count` "grain" disks with radii uniform in `radii` into the rectangle `region`.
pub fn rain_disks(state: &mut State, region: [Vec2; 2], count: usize, radii: [f64; 2], seed: u64) {
    use granular_core::generate::{rain_fill, Grain, RainFill, SizeDistribution};
    let fill = RainFill {
        lo: region[0],
        hi: region[1],
        count,
        material: "grain".into(),
        grain: Grain::Disk(SizeDistribution::Uniform {
            min: radii[0],
            max: radii[1],
        }),
        seed,
        attempts: 1000,
        keep_out: Vec::new(),
    };
    rain_fill(state, &fill).unwrap();
}

/// Adds a vertical blade (body "blade", part "face": a 5 mm plate from y = 0.001 m to `height`
/// with its active face at x = 0) moving at `speed` m/s along +x, from the left wall of a bed.
pub fn add_pushing_blade(state: &mut State, speed: f64, height: f64) {
    let steel = state.materials.id("steel").unwrap();
    let blade = state
        .walls
        .add_body(
            "blade",
            Vec2::zeros(),
            WallMotion::constant(speed, 0.0, 0.0),
        )
        .unwrap();
    state
        .walls
        .add_polyline(
            blade,
            "face",
            steel,
            &[
                Vec2::new(0.0, 0.001),
                Vec2::new(0.0, height),
                Vec2::new(-0.005, height),
                Vec2::new(-0.005, 0.001),
            ],
            true,
            false,
        )
        .unwrap();
}

/// Steps a state on a CPU backend with `threads` threads and returns the final state.
pub fn run_cpu(state: &State, threads: usize, steps: u64) -> State {
    let mut cpu = CpuBackend::new(threads).unwrap();
    cpu.upload(state).unwrap();
    cpu.step(steps).unwrap();
    let mut out = state.clone();
    cpu.download(&mut out).unwrap();
    out
}

/// Lays a servo-controlled lid (body "lid", part "plate", unit thickness) across a box of width
/// `width` just above the top of the bed, pressing down with `target` Pa (the servo's
/// `velocity_memory` as given); gravity is switched off so that the lid alone loads the bed.
pub fn add_servo_lid(state: &mut State, width: f64, target: f64, velocity_memory: f64) {
    state.params.gravity = Vec2::zeros();
    let p = &state.particles.pebbles;
    let top = (0..p.len())
        .map(|k| p.pos[k].y + p.radius[k])
        .fold(0.0, f64::max)
        + 1e-4;
    let servo = Servo {
        target_stress: target,
        length: width,
        thickness: 1.0,
        direction: -1.0,
        relaxation: 0.5,
        max_speed: 0.2,
        velocity_memory,
    };
    let motion = WallMotion {
        y: DofMode::Servo(servo),
        ..WallMotion::fixed()
    };
    let steel = state.materials.id("steel").unwrap();
    let lid = state
        .walls
        .add_body("lid", Vec2::new(0.5 * width, top), motion)
        .unwrap();
    // Walking +x, the active side is -y: the lid presses down.
    state
        .walls
        .add_segment(
            lid,
            "plate",
            steel,
            Vec2::new(0.0, top),
            Vec2::new(width, top),
            false,
        )
        .unwrap();
    state.contacts.stale = true;
}

/// The clump template "pair": a 3 mm and a 2 mm disk, their centres 4 mm apart.
pub fn two_disk_clump() -> granular_core::body::ClumpTemplate {
    granular_core::body::ClumpTemplate::new(
        "pair",
        &[
            (Vec2::new(-0.002, 0.0), 0.003),
            (Vec2::new(0.002, 0.0), 0.002),
        ],
    )
    .unwrap()
}
