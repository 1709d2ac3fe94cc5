//! Bad input is a clear error that names the thing, its value and what was expected - never a
//! panic, a NaN or a silent clamp.

use granular_core::body::ClumpTemplate;
use granular_core::prelude::*;
use granular_tests::*;

fn err_of<T: std::fmt::Debug>(r: Result<T>) -> String {
    r.expect_err("must be refused").to_string()
}

#[test]
fn bad_materials_are_named() {
    let cases: Vec<(Material, &str)> = vec![
        (
            Material::linear("corn", 855.0, 0.0, 1e5, 0.1),
            "materials[corn].kn = 0 is invalid: expected a finite number > 0",
        ),
        (
            Material::linear("corn", 855.0, 1e5, 1e5, -0.1),
            "materials[corn].friction = -0.1 is invalid",
        ),
        (
            Material::linear("corn", f64::NAN, 1e5, 1e5, 0.1),
            "materials[corn].density = NaN is invalid",
        ),
        (
            Material::linear("corn", -5.0, 1e5, 1e5, 0.1),
            "materials[corn].density = -5",
        ),
        (
            Material::hertz("corn", 855.0, 1e7, 0.7, 0.1),
            "materials[corn].poisson = 0.7 is invalid: expected 0 <= nu < 0.5",
        ),
    ];
    for (m, expected) in cases {
        let e = err_of(MaterialTable::new(vec![m], vec![]));
        assert!(e.contains(expected), "{e} should contain {expected}");
    }
    let e = err_of(MaterialTable::new(
        vec![grain(1e5, 1e5, 0.1, 0.0, 0.0)],
        vec![PairOverride {
            a: "grain".into(),
            b: "glass".into(),
            friction: Some(0.2),
            ..Default::default()
        }],
    ));
    assert_eq!(e, "material 'glass' does not exist");
    let e = err_of(MaterialTable::new(
        vec![grain(1e5, 1e5, 0.1, 0.0, 0.0)],
        vec![PairOverride {
            a: "grain".into(),
            b: "grain".into(),
            friction: Some(-1.0),
            ..Default::default()
        }],
    ));
    assert!(e.contains("pairs[grain-grain].friction = -1"), "{e}");
}

#[test]
fn bad_particles_are_named() {
    let mut state = state_with(quiet_params(1e-5), grain(1e5, 1e5, 0.1, 0.0, 0.0), 0.1);
    let g = state.materials.id("grain").unwrap();
    let e = err_of(state.particles.add_disk(
        &state.materials,
        g,
        Vec2::zeros(),
        -0.001,
        MassModel::default(),
    ));
    assert_eq!(
        e,
        "disk.radius = -0.001 is invalid: expected a finite number > 0"
    );
    let e = err_of(state.particles.add_disk(
        &state.materials,
        g,
        Vec2::new(f64::NAN, 0.0),
        0.001,
        MassModel::default(),
    ));
    assert!(e.contains("disk.x = NaN"), "{e}");
    let steel = state.materials.id("steel").unwrap();
    let e = err_of(state.particles.add_disk(
        &state.materials,
        steel,
        Vec2::zeros(),
        0.001,
        MassModel::default(),
    ));
    assert!(e.contains("rigid wall material"), "{e}");
    let e = err_of(ClumpTemplate::new("empty", &[]));
    assert_eq!(
        e,
        "clumps[empty].disks = [] is invalid: expected at least one disk"
    );
    let e = err_of(ClumpTemplate::new("bad", &[(Vec2::zeros(), 0.0)]));
    assert!(e.contains("clumps[bad].disks[0].radius = 0"), "{e}");
    assert!(
        state.particles.bodies.is_empty(),
        "nothing was added by the failed calls"
    );
}

#[test]
fn bad_parameters_and_walls_are_named() {
    let table =
        || MaterialTable::new(vec![grain(1e5, 1e5, 0.1, 0.0, 0.0), steel(0.1)], vec![]).unwrap();
    let mut p = quiet_params(1e-5);
    p.gravity.y = f64::NAN;
    assert!(err_of(State::new(p, table())).contains("gravity.y = NaN"));
    let mut p = quiet_params(1e-5);
    p.time_step = TimeStep::Auto { safety: 1.5 };
    assert!(err_of(State::new(p, table()))
        .contains("safety_factor = 1.5 is invalid: expected 0 < safety <= 1"));
    let mut p = quiet_params(1e-5);
    p.damping.local = 1.0;
    assert!(err_of(State::new(p, table())).contains("local_damping = 1"));
    let mut p = quiet_params(1e-5);
    p.time_step = TimeStep::Fixed(-1e-5);
    assert!(err_of(State::new(p, table())).contains("time_step = -0.00001"));

    let mut state = State::new(quiet_params(1e-5), table()).unwrap();
    let s = state.materials.id("steel").unwrap();
    let b = state
        .walls
        .add_body("tool", Vec2::zeros(), WallMotion::fixed())
        .unwrap();
    assert!(err_of(
        state
            .walls
            .add_body("tool", Vec2::zeros(), WallMotion::fixed())
    )
    .contains("unique wall body names"));
    assert!(err_of(
        state
            .walls
            .add_segment(b, "edge", s, Vec2::zeros(), Vec2::zeros(), false)
    )
    .contains("two distinct end points"));
    assert!(err_of(
        state
            .walls
            .add_arc(b, "curve", s, Vec2::zeros(), -1.0, 0.0, 1.0, true, false)
    )
    .contains("walls[tool].curve.radius = -1"));
    let servo = Servo {
        target_stress: 1000.0,
        length: 0.1,
        thickness: 1.0,
        direction: 0.5,
        relaxation: 0.5,
        max_speed: 0.1,
        velocity_memory: 0.0,
    };
    let motion = WallMotion {
        y: DofMode::Servo(servo),
        ..WallMotion::fixed()
    };
    assert!(err_of(state.walls.add_body("lid", Vec2::zeros(), motion))
        .contains("walls[lid].servo.direction = 0.5 is invalid: expected +1 or -1"));
    let memory = Servo {
        direction: -1.0,
        velocity_memory: 1.0,
        ..servo
    };
    let motion = WallMotion {
        y: DofMode::Servo(memory),
        ..WallMotion::fixed()
    };
    assert!(err_of(state.walls.add_body("lid", Vec2::zeros(), motion))
        .contains("walls[lid].servo.velocity_memory = 1 is invalid: expected 0 <= m < 1"));
    let motion = WallMotion {
        profile: VelocityProfile::PiecewiseLinear(vec![[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]),
        ..WallMotion::fixed()
    };
    assert!(
        err_of(state.walls.add_body("arm", Vec2::zeros(), motion)).contains(
            "walls[arm].motion.points[1].t = 0 is invalid: expected times strictly increasing"
        )
    );
    let motion = WallMotion {
        y: DofMode::Free,
        ..WallMotion::fixed()
    };
    let arm = state
        .walls
        .add_body("bucket", Vec2::zeros(), motion)
        .unwrap();
    assert!(err_of(
        state
            .walls
            .set_dynamics(arm, 0.0, 0.0, Vec2::zeros(), 0.0, true)
    )
    .contains("walls[bucket].mass = 0"));
}
