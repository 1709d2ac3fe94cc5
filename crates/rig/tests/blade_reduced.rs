//! A reduced blade case built with the rig builders and the core API: 420 disks of radius 6-9 mm
//! (corn's contact parameters, Table 4.1: kn = ks = 420 kN/m, rho = 855 kg/m^3, mu = 0.10,
//! grain-steel 14.3 deg, local damping 0.7) in a 0.42 m long box, a vertical blade (alpha = 90 deg)
//! at two immersed depths h = 80 and 120 mm, pushed at 15 mm/s (near the thesis's 10 mm/s: the DEM
//! draft grows with speed through damping, Sec. 5.1, and is twice as large at 100 mm/s).
//!
//! Physics that must hold, compared at equal travel x / h (dimensional analysis, Eq. 5.4:
//! F / (gamma B h^2) = f(x / h, alpha, phi, delta)):
//! * the draft grows about as h^2;
//! * the resultant acts between 25 % and 55 % of h above the bottom edge (thesis: 30-50 %);
//! * the energy ledger closes and the kinetic energy is negligible against the boundary work;
//! * the boundary work equals the area under the draft-displacement curve (the locked arm does
//!   no y work);
//! * the virtual transducer, fed the simulated loads, returns the same application height;
//! * the draft lies between the smooth-wall Rankine force for phi = 17 deg and twice Coulomb's
//!   for phi = 26.4 deg, delta = 14.3 deg (`soil-mech`, with the bed's measured bulk density): the
//!   widest range of friction angles a packing of disks with mu = 0.1 can have; it catches errors
//!   of scale (thickness, units, signs), not the calibration.

use granular_core::generate::{lattice_fill, SizeDistribution};
use granular_core::measure::cycle_to_equilibrium;
use granular_core::prelude::*;
use rig::analysis::{draft_energy, mean_height, surface_profile, EnergyShares};
use rig::geometry::{add_blade, BladeGeometry, BladeSpec, RigBox};
use rig::transducer::{Method, ToolLoad, Transducer};

const LENGTH: f64 = 0.42;
const GRAINS: usize = 420;
const SPEED: f64 = 0.015;
/// Travel, and the averaging window, in units of h.
const TRAVEL: f64 = 0.8;
const WINDOW: (f64, f64) = (0.3, 0.8);

fn materials() -> MaterialTable {
    let grain = Material::linear("corn", 855.0, 4.2e5, 4.2e5, 0.10);
    let steel = Material::linear("steel", 0.0, 0.0, 0.0, 0.10).as_rigid();
    let pair = PairOverride {
        a: "corn".into(),
        b: "steel".into(),
        // Grain-steel friction 14.3 deg (Table 4.1), not the smaller of the two.
        friction: Some(14.3f64.to_radians().tan()),
        ..Default::default()
    };
    MaterialTable::new(vec![grain, steel], vec![pair]).unwrap()
}

/// The settled bed (no blade), its mean surface height and bulk density.
fn settled_bed() -> (State, f64, f64) {
    let rig = RigBox {
        length: LENGTH,
        height: 0.5,
        thickness: 0.2,
    };
    let mut state = State::new(rig.params(0.0, SimParams::default()), materials()).unwrap();
    let steel = state.materials.id("steel").unwrap();
    rig.add_to(&mut state.walls, "rig", steel).unwrap();
    lattice_fill(
        &mut state,
        "corn",
        0.0,
        LENGTH,
        0.0,
        0.02,
        GRAINS,
        SizeDistribution::Uniform {
            min: 0.006,
            max: 0.009,
        },
        0.0008,
        11,
    )
    .unwrap();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&state).unwrap();
    let (_, ratios) = cycle_to_equilibrium(&mut cpu, 1e-3, 500, 80_000).unwrap();
    assert!(ratios.mean < 1e-3, "bed did not settle: {}", ratios.mean);
    cpu.download(&mut state).unwrap();
    let profile = surface_profile(&state, 0.05, LENGTH - 0.05, 40);
    let surface = mean_height(&profile).unwrap();
    // Bulk density below the surface layer, away from the walls.
    let region = granular_core::measure::Region::Rect {
        lo: Vec2::new(0.05, 0.03),
        hi: Vec2::new(LENGTH - 0.05, surface - 0.03),
    };
    let porosity = granular_core::measure::porosity(&state, &region);
    (state, surface, 855.0 * (1.0 - porosity))
}

struct Run {
    x: Vec<f64>,
    loads: Vec<ToolLoad>,
    energy: granular_core::energy::EnergyLedger,
    geometry: BladeGeometry,
}

/// Inserts the blade (tip at depth h, front face at x = 0.03) into a copy of the bed without the
/// grains it overlaps, settles again with the blade held, then pushes it `TRAVEL h` with a fresh
/// energy ledger, sampling the loads every 50 steps.
fn push(bed: &State, surface: f64, h: f64) -> Run {
    let spec = BladeSpec {
        height: 0.25,
        rake_deg: 90.0,
        depth: h,
        thickness: 0.01,
        ..Default::default()
    };
    let mut state = State::new(bed.params, bed.materials.clone()).unwrap();
    state.walls = bed.walls.clone();
    let steel = state.materials.id("steel").unwrap();
    let corn = state.materials.id("corn").unwrap();
    let g = spec.geometry(0.03, surface);
    let (lo_x, hi_x) = (g.corners[3].x, g.tip.x);
    let p = &bed.particles.pebbles;
    for k in 0..p.len() {
        let (c, r) = (p.pos[k], p.radius[k]);
        if !(c.x + r > lo_x && c.x - r < hi_x && c.y + r > g.tip.y) {
            state
                .particles
                .add_disk(&state.materials, corn, c, r, state.params.mass_model)
                .unwrap();
        }
    }
    // Accelerate over 20 ms to the trolley speed (x only: the arm is locked).
    let profile =
        VelocityProfile::PiecewiseLinear(vec![[0.0, 0.0, 0.0, 0.0], [0.02, SPEED, 0.0, 0.0]]);
    let (tool, geometry) = add_blade(
        &mut state.walls,
        "blade",
        steel,
        &spec,
        0.03,
        surface,
        profile,
    )
    .unwrap();
    let body = tool.body as usize;
    let motion = state.walls.bodies[body].motion.clone();
    state.walls.bodies[body].motion = WallMotion::fixed();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&state).unwrap();
    cycle_to_equilibrium(&mut cpu, 1e-3, 500, 40_000).unwrap();
    cpu.download(&mut state).unwrap();
    state.walls.bodies[body].motion = motion;
    state.time = 0.0;
    state.energy = Default::default();
    cpu.upload(&state).unwrap();
    let x0 = state.walls.bodies[body].pos.x;
    let mut run = Run {
        x: vec![],
        loads: vec![],
        energy: Default::default(),
        geometry,
    };
    loop {
        cpu.step(50).unwrap();
        let s = cpu.state().unwrap();
        let x = s.walls.bodies[body].pos.x - x0;
        run.x.push(x);
        run.loads.push(ToolLoad::of_body(&s.walls, tool.body));
        // The parts add up to the body.
        let parts: Vec2 = s
            .walls
            .parts
            .iter()
            .filter(|p| p.body == tool.body)
            .map(|p| p.force)
            .sum();
        assert!((parts - s.walls.bodies[body].force).norm() <= 1e-9 * parts.norm().max(1.0));
        if x >= TRAVEL * h {
            run.energy = s.energy.clone();
            break;
        }
    }
    run
}

/// Mean load over the samples with x / h in the window.
fn window_mean(run: &Run, h: f64) -> ToolLoad {
    let idx: Vec<usize> = (0..run.x.len())
        .filter(|&k| run.x[k] / h >= WINDOW.0 && run.x[k] / h <= WINDOW.1)
        .collect();
    assert!(idx.len() > 50, "{} samples", idx.len());
    let n = idx.len() as f64;
    ToolLoad {
        force: idx.iter().map(|&k| run.loads[k].force).sum::<Vec2>() / n,
        moment: idx.iter().map(|&k| run.loads[k].moment).sum::<f64>() / n,
    }
}

#[test]
fn reduced_blade_physics() {
    let t0 = std::time::Instant::now();
    let (bed, surface, bulk) = settled_bed();
    eprintln!(
        "bed: surface {surface:.4} m, bulk density {bulk:.1} kg/m^3; {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!((600.0..800.0).contains(&bulk));
    let depths = [0.08, 0.12];
    let mut drafts = Vec::new();
    for &h in &depths {
        let run = push(&bed, surface, h);
        let mean = window_mean(&run, h);
        let frac = run
            .geometry
            .application_fraction_of_depth(mean.force, mean.moment)
            .unwrap();
        let e = &run.energy;
        let shares = EnergyShares::of(e).unwrap();
        let fx: Vec<f64> = run.loads.iter().map(|l| l.force.x).collect();
        let work = draft_energy(&run.x, &fx).unwrap();
        eprintln!(
            "h = {h} m: Fx = {:.2} N, Fy = {:.2} N, M = {:.3} N m, a / h = {frac:.3}; Ew = {:.4} J \
             (trapezoid {work:.4} J); residual {:.1e}, kinetic {:.1e}, body {:.3}, friction {:.3}, \
             damping {:.3}, strain {:.3} of Ew; {:.1} s",
            mean.force.x,
            mean.force.y,
            mean.moment,
            shares.boundary,
            shares.residual,
            shares.kinetic,
            shares.body,
            shares.friction,
            shares.damping,
            shares.strain,
            t0.elapsed().as_secs_f64()
        );
        // The blade pushes the material forward and (wall friction) drags it down.
        assert!(mean.force.x > 0.0 && mean.force.y < 0.0);
        // The application point: 25-55 % of h above the bottom edge.
        assert!((0.25..=0.55).contains(&frac), "a / h = {frac}");
        // The ledger closes to 0.1 % of the boundary work (measured: about 1e-4).
        assert!(shares.residual.abs() < 1e-3, "residual {}", shares.residual);
        // The kinetic energy is negligible (measured: a few 1e-4 of Ew).
        assert!(shares.kinetic < 2e-3, "kinetic {}", shares.kinetic);
        // Ew is the area under Fx(x): the locked arm does no y work. The samples every 50 steps
        // miss the fluctuations in between: 2 %.
        assert!(e.boundary[1][1].abs() < 1e-12 * shares.boundary);
        assert!(
            (work / shares.boundary - 1.0).abs() < 0.02,
            "{work} vs {}",
            shares.boundary
        );
        // The virtual transducer on the mean load returns the same application height.
        let t = Transducer::for_blade(&run.geometry);
        let cal = t.calibrate([100.0, 20.0, 100.0, 100.0], 5).unwrap();
        let rec = t.record(&[(0.0, mean, 1.0)]).unwrap();
        for m in [Method::First, Method::Second] {
            let out = t.reconstruct(&rec[0], &cal, m);
            let a = out.application_distance.unwrap();
            assert!(
                (a * run.geometry.alpha.sin() / h - frac).abs() < 1e-9,
                "{m:?}"
            );
        }
        let soil = |phi: f64, delta: f64| soil_mech::SoilParams {
            density: bulk,
            ..soil_mech::SoilParams::granular(phi, delta, 90.0, h)
        };
        let rankine = soil_mech::rankine(&soil(17.0, 0.0)).unwrap().fx;
        let coulomb = soil_mech::coulomb(&soil(26.4, 14.3)).unwrap().force.fx;
        let reference = soil_mech::coulomb(&soil(23.6, 14.3)).unwrap().force.fx;
        eprintln!(
            "  Rankine(17) {rankine:.2} N, Coulomb(23.6, 14.3) {reference:.2} N, Coulomb(26.4) \
             {coulomb:.2} N; DEM / Coulomb(23.6) = {:.2}",
            mean.force.x / reference
        );
        assert!(mean.force.x > rankine && mean.force.x < 2.0 * coulomb);
        drafts.push(mean.force.x);
    }
    // Draft against depth: F ~ h^n. Dimensional analysis gives n = 2 in the continuum limit; here
    // the grains are h / 9 to h / 6 across, and the tip zone and the shear band of about a grain
    // diameter d add to the effective depth (F ~ (h + c d)^2 with c up to 1.5 gives n = 1.62 at
    // these depths), and the window means scatter by about 8 % (0.2 in n): 1.45 <= n <= 2.3.
    let n = (drafts[1] / drafts[0]).ln() / (depths[1] / depths[0]).ln();
    eprintln!(
        "draft exponent n = {n:.3}; {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!((1.45..=2.3).contains(&n), "n = {n}");
}
