//! The bucket on its free vertical arm (core's `DofMode::Free` with the weight Wb applied along
//! gravity in rig axes) comes to rest on a fixed grain under its tooth tip: the contact then
//! carries Wb cos(beta) (Eq. 6.2 without payload), and the application point recovered from
//! (Fx, Fy, M about O) by Eqs. 3.18-3.29 is the tooth tip.

use granular_core::prelude::*;
use rig::geometry::{add_bucket, BucketArm, BucketFace, BucketSpec, RigBox};
use rig::transducer::ToolLoad;

#[test]
fn bucket_rests_on_its_tooth_with_its_weight() {
    let beta = 10f64.to_radians();
    let wb = 138.3;
    let mut grain = Material::linear("corn", 855.0, 4.2e5, 4.2e5, 0.10);
    // A dashpot on the contact lets the undamped arm come to rest.
    grain.normal_damping = 0.7;
    let steel = Material::linear("steel", 0.0, 0.0, 0.0, 0.25).as_rigid();
    let table = MaterialTable::new(vec![grain, steel], vec![]).unwrap();
    let params = RigBox::default().params(beta, SimParams::default());
    let mut state = State::new(params, table).unwrap();
    let (corn, steel) = (
        state.materials.id("corn").unwrap(),
        state.materials.id("steel").unwrap(),
    );
    let spec = BucketSpec::default();
    let arm = BucketArm::FreeVertical {
        profile: VelocityProfile::Constant {
            vx: 0.0,
            vy: 0.0,
            omega: 0.0,
        },
        weight: wb,
        mass: wb / 9.81,
        beta,
    };
    let (tool, g0) = add_bucket(
        &mut state.walls,
        "bucket",
        steel,
        &spec,
        Vec2::new(0.4, 0.4),
        arm,
    )
    .unwrap();
    // One grain, held fixed, 1 mm below the tooth tip.
    let tip = g0.world(g0.tooth_tip());
    let r = 0.008;
    let k = state
        .particles
        .add_disk(
            &state.materials,
            corn,
            tip - Vec2::new(0.0, r + 0.001),
            r,
            state.params.mass_model,
        )
        .unwrap();
    state.particles.bodies.fixed[k] =
        granular_core::body::DOF_X | granular_core::body::DOF_Y | granular_core::body::DOF_ROT;
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.upload(&state).unwrap();
    cpu.step(40_000).unwrap();
    cpu.download(&mut state).unwrap();
    let body = &state.walls.bodies[tool.body as usize];
    let load = ToolLoad::of_body(&state.walls, tool.body);
    // At rest, pressing on the grain with Wb cos(beta); no x force (vertical contact normal).
    assert!(body.vel.y.abs() < 1e-6, "vy = {}", body.vel.y);
    let expected = -wb * beta.cos();
    assert!(
        (load.force.y - expected).abs() < 1e-3 * wb,
        "{} vs {expected}",
        load.force.y
    );
    assert!(load.force.x.abs() < 1e-9 * wb);
    // It sank by the contact overlap Wb cos(beta) / kn from first touch (1 mm above).
    let kn = state.materials.pair(corn, steel).kn;
    let sink = -body.displacement.y;
    assert!(
        (sink - (0.001 + wb * beta.cos() / kn)).abs() < 1e-6,
        "{sink}"
    );
    // The application point on the outline: the tooth tip.
    let g = g0.at_body_position(body.pos);
    let pts = g.application_points(load.force, load.moment);
    assert!(
        pts.iter()
            .any(|(f, p)| *f == BucketFace::Tooth && (p - g.tooth_tip()).norm() < 1e-6),
        "{pts:?}"
    );
}
