//! Method of characteristics and log-spiral against published exact passive coefficients,
//! and against Coulomb where Coulomb is exact.
//!
//! Kp here is the coefficient of the total (delta-inclined) resultant, F / (0.5 gamma h^2 B),
//! vertical wall (alpha = 90), horizontal free surface, c = q = 0 - the convention of
//! Kerisel & Absi (1990) "Active and passive earth pressure tables", 3rd ed., Balkema
//! (passive case delta/phi = -1 in their sign convention, beta/phi = 0, lambda = 0), whose
//! values for delta = phi are: phi 20: 3.1, 25: 4.4, 30: 6.5, 35: 10.5, 40: 18.0
//! (as digitised to 2-3 significant figures, so the rounding alone is up to 1.6 %).
//! For delta = 0 the exact value is Rankine's Np = tan^2(45 + phi/2) (Sokolovski 1965, and
//! Kerisel-Absi's delta = 0 column), where the Coulomb plane is exact.
use soil_mech::*;

const KERISEL_ABSI_DELTA_EQ_PHI: [(f64, f64); 5] = [
    (20.0, 3.1),
    (25.0, 4.4),
    (30.0, 6.5),
    (35.0, 10.5),
    (40.0, 18.0),
];

#[test]
fn characteristics_vs_kerisel_absi_rough_wall() {
    // Tolerance 2 %.
    for (phi, kp_ref) in KERISEL_ABSI_DELTA_EQ_PHI {
        let p = SoilParams::granular(phi, phi, 90.0, 0.2);
        let kp = characteristics(&p).unwrap().force.kp;
        let dev = kp / kp_ref - 1.0;
        assert!(
            dev.abs() < 0.02,
            "phi {phi}: {kp} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
    }
}

#[test]
fn logspiral_vs_kerisel_absi_rough_wall() {
    // The log-spiral (an upper-bound mechanism) lies above the exact value: measured
    // +2.0 % (phi 30) ... +4.8 % (phi 40) for delta = phi. Tolerance stated: 5 %, and it must
    // not be below the table value by more than its rounding (2 %).
    for (phi, kp_ref) in KERISEL_ABSI_DELTA_EQ_PHI {
        let p = SoilParams::granular(phi, phi, 90.0, 0.2);
        let kp = logspiral(&p).unwrap().force.kp;
        let dev = kp / kp_ref - 1.0;
        assert!(
            dev > -0.02 && dev < 0.05,
            "phi {phi}: {kp} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
    }
}

#[test]
fn smooth_wall_all_methods_equal_rankine_and_coulomb() {
    // delta = 0, vertical wall: Coulomb is exact. Tolerances: characteristics 1e-9,
    // log-spiral 1e-4 (the spiral tends to the plane), Coulomb 1e-10.
    for phi in [20.0, 25.0, 30.0, 35.0, 40.0] {
        let p = SoilParams::granular(phi, 0.0, 90.0, 0.2);
        let np = p.np();
        let ch = characteristics(&p).unwrap();
        assert!(
            (ch.force.kp / np - 1.0).abs() < 1e-9,
            "{} vs {np}",
            ch.force.kp
        );
        // Trapezoidal moment integration: O(1/n^2), tol 1e-5 m.
        assert!((ch.force.application_height - 0.2 / 3.0).abs() < 1e-5);
        // Rupture line straight at 45 - phi/2.
        assert!((ch.force.rupture_angle_deg.unwrap() - (45.0 - phi / 2.0)).abs() < 1e-6);
        assert!((logspiral(&p).unwrap().force.kp / np - 1.0).abs() < 1e-4);
        assert!((coulomb(&p).unwrap().force.kp / np - 1.0).abs() < 1e-10);
    }
    // Also with cohesion and surcharge (weightless part exact; Coulomb exact here too).
    let p = SoilParams {
        cohesion: 1000.0,
        surcharge: 500.0,
        ..SoilParams::granular(30.0, 0.0, 90.0, 0.2)
    };
    let ch = characteristics(&p).unwrap().force.f;
    let co = coulomb(&p).unwrap().force.f;
    let ra = rankine(&p).unwrap().f;
    assert!(
        (ch / ra - 1.0).abs() < 1e-9 && (co / ra - 1.0).abs() < 1e-9,
        "{ch} {co} {ra}"
    );
}

#[test]
fn characteristics_and_logspiral_agree_for_moderate_wall_friction() {
    // No table transcribed for 0 < delta < phi; the two independent methods agree within
    // 0.1 % for delta <= phi/2 (measured <= 0.05 %), and both lie between Lancellotta's
    // (2002) closed-form lower bound and Coulomb. Tolerance 0.1 %.
    for phi in [20.0, 30.0, 40.0] {
        for frac in [1.0 / 3.0, 0.5] {
            let d = phi * frac;
            let p = SoilParams::granular(phi, d, 90.0, 0.2);
            let ch = characteristics(&p).unwrap().force.kp;
            let ls = logspiral(&p).unwrap().force.kp;
            assert!(
                (ch / ls - 1.0).abs() < 1e-3,
                "phi {phi} d {d}: {ch} vs {ls}"
            );
            let (ph, dr) = (phi.to_radians(), d.to_radians());
            let th2 = (dr.sin() / ph.sin()).asin() + dr;
            let lanc_n = dr.cos() / (1.0 - ph.sin())
                * (dr.cos() + (ph.sin().powi(2) - dr.sin().powi(2)).sqrt())
                * (th2 * ph.tan()).exp();
            assert!(ch * dr.cos() > lanc_n, "lower bound {lanc_n} vs {ch}");
            assert!(ch < coulomb(&p).unwrap().force.kp);
        }
    }
}

#[test]
fn characteristics_convergence_with_refinement() {
    // Measured (phi 30, delta 20, vertical): n = 20, 40, 80, 160 changes < 1e-3 relative
    // between successive levels; the finest two agree within 2e-4.
    let p = SoilParams::granular(30.0, 20.0, 90.0, 0.2);
    let kps: Vec<f64> = [20usize, 40, 80, 160]
        .iter()
        .map(|&n| {
            let o = CharOptions {
                n,
                n_fan: n / 2,
                ..CharOptions::default()
            };
            characteristics_with(&p, &o).unwrap().force.kp
        })
        .collect();
    for w in kps.windows(2) {
        assert!((w[1] / w[0] - 1.0).abs() < 1e-3, "{kps:?}");
    }
    assert!((kps[3] / kps[2] - 1.0).abs() < 2e-4, "{kps:?}");
}

#[test]
fn small_rake_polar_solution_below_coulomb() {
    // Small rake angles use the stress discontinuity + polar self-similar solution.
    // Coulomb (an upper bound) must lie above it; measured ratio 0.95-0.99 for alpha 20-50.
    let lim = small_rake_limit_deg(30.0, 20.0).unwrap();
    assert!((lim - 58.42).abs() < 0.01, "{lim}");
    for alpha in [20.0, 30.0, 40.0, 50.0] {
        let p = SoilParams::granular(30.0, 20.0, alpha, 0.2);
        let a = characteristics(&p).unwrap();
        assert_eq!(a.regime, "discontinuity");
        let c = coulomb(&p).unwrap().force.kp;
        assert!(
            a.force.kp < c && a.force.kp > 0.9 * c,
            "alpha {alpha}: {} vs {c}",
            a.force.kp
        );
    }
    // Just above the limit the Cartesian fan is used.
    let above = SoilParams::granular(30.0, 20.0, lim + 0.05, 0.2);
    assert_eq!(characteristics(&above).unwrap().regime, "fan");
}
