//! Closed-form checks: Rankine, Coulomb (vertical wall with friction, any rake angle),
//! rupture angle 45 - phi/2, Perumpral Eq. 2.16, Bohatier-Nouguier static part.
//! Reference values are the closed forms themselves (textbook: Rankine 1857; Coulomb 1776 /
//! Mueller-Breslau passive form; thesis Eqs. 2.2, 2.16, E.8); tolerances stated per test.
use soil_mech::*;

fn corn(alpha: f64, h: f64) -> SoilParams {
    SoilParams::granular(26.4, 14.3, alpha, h)
}

#[test]
fn rankine_closed_form_with_cohesion_and_surcharge() {
    // F = B [0.5 gamma h^2 Np + (q Np + 2 c sqrt Np) h], Np = tan^2(45 + phi/2). Tol 1e-12.
    let p = SoilParams {
        delta_deg: 0.0,
        cohesion: 500.0,
        surcharge: 300.0,
        ..SoilParams::granular(30.0, 0.0, 90.0, 0.3)
    };
    let r = rankine(&p).unwrap();
    let np = 3.0;
    let g = p.gamma();
    let f = p.width * (0.5 * g * 0.09 * np + (300.0 * np + 2.0 * 500.0 * np.sqrt()) * 0.3);
    assert!((r.f - f).abs() < 1e-9 * f, "{} vs {}", r.f, f);
    assert!((r.fx - f).abs() < 1e-9 * f && r.fy.abs() < 1e-9 * f);
    assert!((r.rupture_angle_deg.unwrap() - 30.0).abs() < 1e-12);
    // Pressure distribution: linear, sigma(0) = q Np + 2 c sqrt(Np).
    let d = rankine_pressure_distribution(&p, 10).unwrap();
    assert!((d[0].1 - (300.0 * np + 2.0 * 500.0 * np.sqrt())).abs() < 1e-9);
    assert!((d[10].1 - d[0].1 - g * 0.3 * np).abs() < 1e-9);
    // Cohesionless: application at h/3.
    let q = SoilParams::granular(30.0, 0.0, 90.0, 0.3);
    let r = rankine(&q).unwrap();
    assert!((r.application_height - 0.1).abs() < 1e-12);
    assert!((r.kp - 3.0).abs() < 1e-12);
}

#[test]
fn coulomb_vertical_wall_with_friction_matches_closed_form() {
    // Kp = cos^2 phi / (cos d [1 - sqrt(sin(phi+d) sin(phi) / cos d)]^2). Tol 1e-8 relative.
    for phi in [20.0, 26.4, 30.0, 35.0, 40.0] {
        for frac in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let p = SoilParams::granular(phi, phi * frac, 90.0, 0.2);
            let num = coulomb(&p).unwrap().force.kp;
            let cf = coulomb_vertical_kp(phi, phi * frac).unwrap();
            assert!(
                (num / cf - 1.0).abs() < 1e-8,
                "phi {phi} d {}: {num} vs {cf}",
                phi * frac
            );
        }
    }
}

#[test]
fn coulomb_any_rake_matches_closed_form() {
    // Mueller-Breslau passive form, horizontal surface. Tol 1e-8 relative.
    for alpha in [30.0, 45.0, 60.0, 75.0, 90.0] {
        for (phi, d) in [(26.4, 14.3), (23.0, 15.8), (35.0, 10.0)] {
            let p = SoilParams::granular(phi, d, alpha, 0.25);
            let num = coulomb(&p).unwrap().force.kp;
            // The closed form exists for alpha > phi (else the square root exceeds 1).
            match coulomb_kp_closed_form(phi, d, alpha) {
                Ok(cf) => assert!((num / cf - 1.0).abs() < 1e-8, "a {alpha}: {num} vs {cf}"),
                Err(e) => assert!(alpha <= phi, "a {alpha} phi {phi}: {e}"),
            }
        }
    }
}

#[test]
fn smooth_vertical_wall_rupture_angle_and_rankine() {
    // beta = 45 - phi/2 (tol 1e-5 deg), Coulomb = Rankine (tol 1e-10).
    for phi in [15.0, 23.0, 30.0, 42.0] {
        let p = SoilParams::granular(phi, 0.0, 90.0, 0.2);
        let c = coulomb(&p).unwrap();
        assert!((c.force.rupture_angle_deg.unwrap() - (45.0 - phi / 2.0)).abs() < 1e-5);
        let r = rankine(&p).unwrap();
        assert!((c.force.f / r.f - 1.0).abs() < 1e-10);
        assert!((c.force.application_height - 0.2 / 3.0).abs() < 1e-12);
    }
}

#[test]
fn coulomb_force_direction_and_sign_convention() {
    // Blade on material: Fx > 0; friction drags the material down: Fy = F cos(alpha + delta).
    let p = corn(60.0, 0.2);
    let c = coulomb(&p).unwrap().force;
    let a = (60.0f64 + 14.3).to_radians();
    assert!(c.fx > 0.0);
    assert!((c.fx - c.f * a.sin()).abs() < 1e-9 * c.f);
    assert!((c.fy - c.f * a.cos()).abs() < 1e-9 * c.f);
}

#[test]
fn perumpral_reduces_to_coulomb_and_matches_eq_2_16() {
    // K = 0, G = 0, c = ca = 0: identical to Coulomb (tol 1e-9).
    let p = SoilParams {
        k_lateral: Some(0.0),
        ..corn(70.0, 0.2)
    };
    let a = perumpral(&p).unwrap().force.f;
    let b = coulomb(&p).unwrap().force.f;
    assert!((a / b - 1.0).abs() < 1e-9);
    // Full case against Eq. 2.16 evaluated at the returned rupture angle (tol 1e-9).
    let p = SoilParams {
        cohesion: 800.0,
        adhesion: 300.0,
        heave: 0.03,
        k_lateral: Some(0.6),
        ..corn(70.0, 0.2)
    };
    let s = perumpral(&p).unwrap();
    let (al, ph, d, bt) = (p.alpha(), p.phi(), p.delta(), s.beta);
    let (h, g, bw) = (p.depth, p.heave, p.width);
    let area = 0.5 * h * h * (1.0 + g / h) * ((1.0 + g / h) / al.tan() + 1.0 / bt.tan());
    let r = p.gamma() * 0.6 * (h + g) / 3.0 * area;
    let fsw = r * ph.tan();
    let fcw = 800.0 * area;
    let fcr = 800.0 * bw * h / bt.sin();
    let fa = 300.0 * bw * h / al.sin();
    let w = p.gamma() * bw * area;
    let f216 = (-fa * (al + ph + bt).cos()
        + 2.0 * fsw * ph.cos()
        + w * (ph + bt).sin()
        + (2.0 * fcw + fcr) * ph.cos())
        / (al + ph + bt + d).sin();
    let f = s.force.fn_normal / d.cos();
    assert!((f / f216 - 1.0).abs() < 1e-9, "{f} vs {f216}");
    // Side wedges and cohesion raise the force above Coulomb.
    assert!(s.force.f > coulomb(&corn(70.0, 0.2)).unwrap().force.f);
}

#[test]
fn inertia_and_bohatier_nouguier() {
    // V = 0: inertia-free; V > 0: larger. B-N static part = Coulomb at alpha = 90 (tol 1e-9).
    let p = corn(90.0, 0.2);
    let s = coulomb(&p).unwrap();
    let s0 = coulomb_with_inertia(&p).unwrap();
    assert!((s.force.f - s0.force.f).abs() < 1e-12);
    let pv = SoilParams { velocity: 2.0, ..p };
    let sv = coulomb_with_inertia(&pv).unwrap();
    assert!(sv.force.fx > s.force.fx && sv.inertial_force > 0.0);
    let bn = bohatier_nouguier(&p).unwrap();
    assert!((bn.static_part / s.force.f - 1.0).abs() < 1e-9);
    assert_eq!(bn.regime, FlowRegime::QuasiStatic);
    // Thesis conditions (corn, 10 mm/s, h = 200 mm): quasi-static, eps << 0.1.
    let bt = SoilParams {
        velocity: 0.01,
        ..p
    };
    let b = bohatier_nouguier(&bt).unwrap();
    assert!(b.eps < 1e-3 && b.regime == FlowRegime::QuasiStatic);
    // eps = 2 V^2 tan(b) / (g h tan(b + phi)) and the split is consistent.
    let fast = SoilParams { velocity: 5.0, ..p };
    let f = bohatier_nouguier(&fast).unwrap();
    let br = f.rupture_angle_deg.to_radians();
    let eps = 2.0 * 25.0 * br.tan() / (9.81 * 0.2 * (br + p.phi()).tan());
    assert!((f.eps / eps - 1.0).abs() < 1e-12);
    assert!((f.dynamic_part / f.static_part - f.eps).abs() < 1e-9);
    assert!((f.total - f.static_part - f.dynamic_part).abs() < 1e-9 * f.total);
    assert_eq!(flow_regime(50.0), FlowRegime::Dynamic);
    assert_eq!(flow_regime(1.0), FlowRegime::Intermediate);
}

#[test]
fn logspiral_equals_rankine_for_smooth_vertical_wall() {
    // The optimal spiral degenerates to the Rankine plane: Kp -> Np (tol 0.01 %).
    for phi in [20.0, 30.0, 40.0] {
        let p = SoilParams::granular(phi, 0.0, 90.0, 0.2);
        let l = logspiral(&p).unwrap().force.kp;
        let np = p.np();
        assert!(
            l >= np * (1.0 - 1e-9) && (l / np - 1.0) < 1e-4,
            "{l} vs {np}"
        );
    }
    // With cohesion and surcharge as well (tol 0.05 %).
    let p = SoilParams {
        cohesion: 400.0,
        surcharge: 200.0,
        ..SoilParams::granular(30.0, 0.0, 90.0, 0.2)
    };
    let l = logspiral(&p).unwrap().force.f;
    let r = rankine(&p).unwrap().f;
    assert!((l / r - 1.0).abs() < 5e-4, "{l} vs {r}");
}
