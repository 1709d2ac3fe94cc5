//! Statements of the thesis (Sec. 5.3, Ch. 5 comparisons, App. G), checked with correct
//! equations. Corn: phi 26.4, delta 14.3, rho 778; wheat: phi 23.0, delta 15.8, rho 703.
use soil_mech::*;

#[test]
fn coulomb_optimum_rake_corn_29_wheat_32() {
    // Thesis Sec. 5.3: minimum draft at alpha = 29 deg (corn) and 32 deg (wheat).
    // Measured 29.03 and 31.65 deg. Tolerance 0.5 deg.
    let corn = SoilParams::granular(26.4, 14.3, 90.0, 0.2);
    let (a, _) = optimum_rake_angle(Method::Coulomb, &corn).unwrap();
    assert!((a - 29.0).abs() < 0.5, "corn {a}");
    let wheat = SoilParams {
        density: 703.0,
        ..SoilParams::granular(23.0, 15.8, 90.0, 0.2)
    };
    let (a, _) = optimum_rake_angle(Method::Coulomb, &wheat).unwrap();
    assert!((a - 32.0).abs() < 0.5, "wheat {a}");
}

fn grid() -> Vec<SoilParams> {
    let mut v = Vec::new();
    for alpha in [60.0, 70.0, 80.0, 90.0] {
        for h in [0.10, 0.20, 0.35] {
            v.push(SoilParams::granular(26.4, 14.3, alpha, h));
        }
    }
    v
}

#[test]
fn coulomb_always_above_plasticity_theory() {
    // Thesis: Coulomb overestimates the characteristics everywhere for alpha 60-90,
    // h 100-350 mm (corn). Thesis max difference 9.9 %; measured max given in the message.
    let mut max_dev: f64 = 0.0;
    for p in grid() {
        let co = coulomb(&p).unwrap().force.f;
        let ch = characteristics(&p).unwrap().force.f;
        assert!(co > ch, "alpha {} h {}: {co} <= {ch}", p.alpha_deg, p.depth);
        max_dev = max_dev.max(co / ch - 1.0);
    }
    assert!(
        max_dev < 0.10,
        "max Coulomb excess {:.2} %",
        100.0 * max_dev
    );
}

#[test]
fn logspiral_within_8_1_percent_of_characteristics() {
    // Thesis: log-spiral within 8.1 % (mean 5.6 %) of the characteristics for alpha 60-90,
    // h 100-350 mm. With the equations implemented here the two agree much more closely
    // (measured max < 1 %), so the 8.1 % bound holds with a wide margin. Tolerance 8.1 %.
    for p in grid() {
        let ls = logspiral(&p).unwrap().force.f;
        let ch = characteristics(&p).unwrap().force.f;
        assert!(
            (ls / ch - 1.0).abs() < 0.081,
            "alpha {}: {ls} vs {ch}",
            p.alpha_deg
        );
    }
}

#[test]
fn forces_scale_with_h_squared() {
    // Eq. 5.4: for c = q = 0, F / (gamma B H^2) depends on h/H only: F ~ h^2 (tol 1e-6).
    for m in [Method::Coulomb, Method::LogSpiral, Method::Characteristics] {
        let a = m
            .force(&SoilParams::granular(26.4, 14.3, 70.0, 0.1))
            .unwrap()
            .f;
        let b = m
            .force(&SoilParams::granular(26.4, 14.3, 70.0, 0.3))
            .unwrap()
            .f;
        assert!((b / a / 9.0 - 1.0).abs() < 1e-6, "{m:?}: {}", b / a);
    }
    let d = dimensionless_force(
        Method::Coulomb,
        &SoilParams::granular(26.4, 14.3, 90.0, 0.2),
        0.4,
    )
    .unwrap();
    let kp = coulomb_vertical_kp(26.4, 14.3).unwrap();
    assert!((d - 0.5 * kp * 0.25).abs() < 1e-9);
}

#[test]
fn small_rake_criterion() {
    // alpha <= 90 - (delta + asin(sin delta / sin phi)) / 2; corn: 65.98 deg.
    let lim = small_rake_limit_deg(26.4, 14.3).unwrap();
    assert!((lim - 65.977).abs() < 1e-3, "{lim}");
    assert!(is_small_rake_angle(&SoilParams::granular(26.4, 14.3, 60.0, 0.2)).unwrap());
    assert!(!is_small_rake_angle(&SoilParams::granular(26.4, 14.3, 70.0, 0.2)).unwrap());
    // delta = 0: only 90 deg is not small... the limit is exactly 90.
    assert!((small_rake_limit_deg(30.0, 0.0).unwrap() - 90.0).abs() < 1e-12);
}

#[test]
fn application_point_one_third() {
    // Theory (c = q = 0): resultant at h/3 above the tip (thesis: measured 30-50 % of h).
    for p in grid() {
        for f in [
            coulomb(&p).unwrap().force,
            characteristics(&p).unwrap().force,
        ] {
            assert!((f.application_height / p.depth - 1.0 / 3.0).abs() < 1e-3);
        }
    }
}

#[test]
fn bucket_energy_breakdown_app_g() {
    // Table G.2: potential 6.9 J, acceleration 0.0, bucket-material friction 40.1 J,
    // material-material 53.0 J. Kr for the teeth is not given in the thesis; with
    // Kr = Kp/2 (Coulomb at the tooth angle 40 deg) the friction is 40.5 J (+1.0 %).
    // Tolerances: potential 0.05 J, friction and remainder 2 %.
    let e = bucket_energy_breakdown(&BucketEnergyParams::default()).unwrap();
    assert!((e.payload - 100.0).abs() < 0.1);
    assert!((e.potential - 6.9).abs() < 0.05, "{}", e.potential);
    assert!(e.acceleration < 0.05);
    assert!(
        (e.friction_bucket_material / 40.1 - 1.0).abs() < 0.02,
        "{}",
        e.friction_bucket_material
    );
    assert!((e.friction_material_material / 53.0 - 1.0).abs() < 0.02);
    let sum =
        e.potential + e.acceleration + e.friction_bucket_material + e.friction_material_material;
    assert!((sum - 100.0).abs() < 1e-9);
}
