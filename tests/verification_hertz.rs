//! Hertz-Mindlin (PFC's formulas) normal impact against the closed form of m u'' = -c u^(3/2):
//! peak overlap U = (5 m* v^2 / (4 c))^(2/5), peak force c U^(3/2), duration
//! T = 2 (2/5) B(2/5, 1/2) U / v = 2.9432 U / v, elastic (e = 1). c = 2 G sqrt(2 R~) / (3 (1 - nu)).
//! Sizes: the full case resolves the contact with 4,000 steps, the short one (the GPU's in CI, a
//! download every step) with 1,000, against the same 1 % tolerances.

use granular_core::prelude::*;
use granular_tests::*;
use std::f64::consts::PI;

#[test]
fn hertz_two_disk_impact_matches_the_closed_form() {
    let (r, g_mod, nu, v) = (0.01, 1e7, 0.3, 0.5);
    for (backend, size) in sized_backends().iter_mut() {
        let name = label(backend.as_ref(), *size);
        let resolution = size.pick(4000.0, 1000.0);
        let mat = Material::hertz("grain", 1000.0, g_mod, nu, 0.0);
        let table = MaterialTable::new(vec![mat, steel(0.0)], vec![]).unwrap();
        let m = 1000.0 * PI * r * r;
        let m_eff = m / 2.0;
        let c = 2.0 * g_mod * (2.0 * r).sqrt() / (3.0 * (1.0 - nu));
        let u_max = (5.0 * m_eff * v * v / (4.0 * c)).powf(0.4);
        let duration = 2.9432 * u_max / v;
        let mut state = State::new(quiet_params(duration / resolution), table).unwrap();
        let g = state.materials.id("grain").unwrap();
        let a = state
            .particles
            .add_disk(
                &state.materials,
                g,
                Vec2::new(-r - 1e-6, 0.0),
                r,
                MassModel::default(),
            )
            .unwrap();
        let b = state
            .particles
            .add_disk(
                &state.materials,
                g,
                Vec2::new(r + 1e-6, 0.0),
                r,
                MassModel::default(),
            )
            .unwrap();
        state.particles.bodies.vel[a] = Vec2::new(v / 2.0, 0.0);
        state.particles.bodies.vel[b] = Vec2::new(-v / 2.0, 0.0);
        backend.upload(&state).unwrap();
        let mut s = state.clone();
        let (mut steps, mut peak_u, mut peak_f, mut touched) = (0u64, 0.0f64, 0.0f64, false);
        for _ in 0..100_000 {
            backend.step(1).unwrap();
            backend.download(&mut s).unwrap();
            let f = s.particles.pebbles.force[a].norm();
            if f > 0.0 {
                steps += 1;
                touched = true;
            } else if touched {
                break;
            }
            let p = &s.particles.bodies.pos;
            peak_u = peak_u.max(2.0 * r - (p[b] - p[a]).norm());
            peak_f = peak_f.max(f);
        }
        let dt = duration / resolution;
        assert!(
            rel(steps as f64 * dt, duration) < 0.01,
            "{name}: T = {} vs {duration}",
            steps as f64 * dt
        );
        assert!(rel(peak_u, u_max) < 0.01, "{name}: U = {peak_u} vs {u_max}");
        assert!(rel(peak_f, c * u_max.powf(1.5)) < 0.01, "{name}");
        let vb = &s.particles.bodies.vel;
        assert!(rel(vb[b].x - vb[a].x, v) < 0.01, "{name}: elastic");
    }
}
