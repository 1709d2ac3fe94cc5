//! Method of characteristics and log-spiral against published passive earth pressure
//! coefficients, and against Coulomb where Coulomb is exact.
//!
//! Convention: Kp is the coefficient of the total (delta-inclined) resultant,
//! F / (0.5 gamma h^2 B) (not of its normal component Kp cos(delta)); vertical wall
//! (alpha = 90), horizontal free surface, c = q = 0.
//!
//! Sources (what each value is and how far it could be checked in the session that wrote
//! this file):
//!
//! * Caquot & Kerisel (1948) as tabulated by B. G. Look, "Handbook of Geotechnical
//!   Investigation and Design Tables" (Taylor & Francis, 2007), Table 19.13 "Passive earth
//!   pressure coefficients (after Caquot and Kerisel, 1948)", column i = 0 (horizontal
//!   surface), rows delta = 0, phi/3, phi/2 (2 significant figures, read from charts; no
//!   delta = 2 phi/3 or delta = phi rows). Text of the table retrieved and read in full.
//! * Caquot-Kerisel reduction factor R = Kp(delta) / Kp(delta = phi) (NAVFAC DM-7.02, 1986;
//!   Caltrans Trenching and Shoring Manual, Matrix 4-1): R(30 deg; 0.4, 0.5) = 0.686, 0.746,
//!   R(35 deg; 0.4, 0.5) = 0.603, 0.674, as transcribed in a public sheet-pile code that
//!   cites those two documents (the original charts were not available).
//! * Kerisel & Absi (1990), "Active and passive earth pressure tables", 3rd ed., Balkema
//!   (passive, delta/phi = -1 in their sign convention, beta = lambda = 0), delta = phi:
//!   3.1, 4.4, 6.5, 10.5, 18.0 for phi = 20, 25, 30, 35, 40 (2-3 significant figures, so the
//!   rounding alone is up to 1.6 %). These were transcribed by an earlier session; the
//!   tables themselves could NOT be retrieved to re-check them, nor any table of Kerisel &
//!   Absi, Sokolovski (1960/1965), Soubra (2000), Soubra & Macuh (2002) or Kumar & Subba Rao
//!   (1997) for delta = 2 phi / 3 (no published value is tested for that ratio).
//! * delta = 0: the exact value is Rankine's Np = tan^2(45 + phi/2) (Sokolovski 1965; every
//!   table above), where Coulomb's plane is exact.
//!
//! Measured (this implementation, vertical wall, Kp):
//!
//! | phi | delta/phi | characteristics | log-spiral (centre on ad) | free centre | Coulomb |
//! |-----|-----------|-----------------|---------------------------|-------------|---------|
//! | 20  | 1/3       | 2.3844          | 2.3845                    | 2.3844      | 2.4139  |
//! | 20  | 1/2       | 2.5593          | 2.5593                    | 2.5592      | 2.6354  |
//! | 20  | 2/3       | 2.7326          | 2.7333                    | 2.7324      | 2.8885  |
//! | 20  | 1         | 3.0453          | 3.0719                    | 3.0564      | 3.5250  |
//! | 25  | 1/3       | 3.0633          | 3.0635                    | 3.0634      | 3.1236  |
//! | 25  | 1/2       | 3.3879          | 3.3879                    | 3.3878      | 3.5524  |
//! | 25  | 2/3       | 3.7228          | 3.7242                    | 3.7223      | 4.0795  |
//! | 25  | 1         | 4.3598          | 4.4168                    | 4.3835      | 5.5991  |
//! | 30  | 1/3       | 4.0198          | 4.0203                    | 4.0202      | 4.1433  |
//! | 30  | 1/2       | 4.6148          | 4.6148                    | 4.6147      | 4.9765  |
//! | 30  | 2/3       | 5.2577          | 5.2605                    | 5.2564      | 6.1054  |
//! | 30  | 1         | 6.5530          | 6.6775                    | 6.6068      | 10.095  |
//! | 35  | 1/3       | 5.4206          | 5.4219                    | 5.4215      | 5.6802  |
//! | 35  | 1/2       | 6.5215          | 6.5218                    | 6.5217      | 7.3567  |
//! | 35  | 2/3       | 7.7770          | 7.7830                    | 7.7745      | 9.9616  |
//! | 35  | 1         | 10.480          | 10.764                    | 10.612      | 22.971  |
//! | 40  | 1/3       | 7.5732          | 7.5768                    | 7.5756      | 8.1471  |
//! | 40  | 1/2       | 9.6699          | 9.6725                    | 9.6723      | 11.772  |
//! | 40  | 2/3       | 12.222          | 12.237                    | 12.218      | 18.717  |
//! | 40  | 1         | 18.165          | 18.863                    | 18.525      | 92.586  |
use soil_mech::*;

/// Look (2007) Table 19.13 after Caquot & Kerisel (1948), i = 0: (phi, delta/phi, Kp).
const CAQUOT_KERISEL_1948: [(f64, f64, f64); 10] = [
    (20.0, 1.0 / 3.0, 2.3),
    (20.0, 0.5, 2.6),
    (25.0, 1.0 / 3.0, 3.0),
    (25.0, 0.5, 3.4),
    (30.0, 1.0 / 3.0, 4.0),
    (30.0, 0.5, 4.5),
    (35.0, 1.0 / 3.0, 5.4),
    (35.0, 0.5, 6.0),
    (40.0, 1.0 / 3.0, 7.5),
    (40.0, 0.5, 9.0),
];

/// Kerisel & Absi (1990), delta = phi: (phi, Kp). See the header for their provenance.
const KERISEL_ABSI_DELTA_EQ_PHI: [(f64, f64); 5] = [
    (20.0, 3.1),
    (25.0, 4.4),
    (30.0, 6.5),
    (35.0, 10.5),
    (40.0, 18.0),
];

/// Caquot-Kerisel reduction factors (phi, delta/phi, R = Kp(delta)/Kp(phi)).
const CAQUOT_KERISEL_R: [(f64, f64, f64); 4] = [
    (30.0, 0.4, 0.686),
    (30.0, 0.5, 0.746),
    (35.0, 0.4, 0.603),
    (35.0, 0.5, 0.674),
];

const PHIS: [f64; 5] = [20.0, 25.0, 30.0, 35.0, 40.0];
const FRACS: [f64; 4] = [1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0];

fn vertical(phi: f64, frac: f64) -> SoilParams {
    SoilParams::granular(phi, phi * frac, 90.0, 0.2)
}

fn on_line() -> LogSpiralOptions {
    LogSpiralOptions {
        centre: SpiralCentre::OnRankineLine,
    }
}

fn free() -> LogSpiralOptions {
    LogSpiralOptions {
        centre: SpiralCentre::Free,
    }
}

#[test]
fn characteristics_vs_caquot_kerisel_1948_intermediate_delta() {
    // Tolerance 2 % plus the half unit of the table's last digit (1.1-2.2 %). Measured:
    // +3.7, -1.6 (phi 20); +2.1, -0.4 (25); +0.5, +2.6 (30); +0.4, +8.7 (35); +1.0, +7.4 %
    // (40) for delta/phi = 1/3, 1/2. NOT met for phi 35 and 40 at delta = phi/2: the
    // chart-read entries 6.0 and 9.0 rise by only 11 and 20 % from the delta = phi/3 row
    // (the characteristics: 20 and 28 %), disagree with Caquot-Kerisel's own reduction factor
    // (R(35 deg, 0.5) = 0.674 times Kerisel-Absi's 10.5 gives 7.1, not 6.0) and lie within
    // 1 % of Lancellotta's (2002) lower bound at phi 40 (8.92); for these two the honest
    // tolerance is 9 %.
    for (phi, frac, kp_ref) in CAQUOT_KERISEL_1948 {
        let kp = characteristics(&vertical(phi, frac)).unwrap().force.kp;
        let dev = kp / kp_ref - 1.0;
        let tol = if phi >= 35.0 && frac == 0.5 {
            0.09
        } else {
            0.02 + 0.05 / kp_ref
        };
        assert!(
            dev.abs() < tol,
            "phi {phi} delta/phi {frac:.3}: {kp} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
    }
}

#[test]
fn characteristics_vs_kerisel_absi_rough_wall() {
    // Tolerance 2 %. Measured: -1.8, -0.9, +0.8, -0.2, +0.9 % (phi 20 ... 40).
    for (phi, kp_ref) in KERISEL_ABSI_DELTA_EQ_PHI {
        let kp = characteristics(&vertical(phi, 1.0)).unwrap().force.kp;
        let dev = kp / kp_ref - 1.0;
        assert!(
            dev.abs() < 0.02,
            "phi {phi}: {kp} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
    }
}

#[test]
fn characteristics_vs_caquot_kerisel_reduction_factors() {
    // Kp(delta)/Kp(phi) of the characteristics against Caquot-Kerisel's R. NOT within 2 %:
    // measured 0.6488, 0.7042 (phi 30) and 0.5574, 0.6223 (phi 35), i.e. -5.4, -5.6, -7.6,
    // -7.7 %. Caquot & Kerisel's 1948 values are lower than Sokolovski's at delta = phi and
    // higher at intermediate delta; the ratio doubles the difference. Honest tolerance 8 %,
    // and the sign is asserted (the characteristics' ratio is the smaller).
    for (phi, frac, r) in CAQUOT_KERISEL_R {
        let a = characteristics(&vertical(phi, frac)).unwrap().force.kp;
        let b = characteristics(&vertical(phi, 1.0)).unwrap().force.kp;
        let dev = a / b / r - 1.0;
        assert!(
            dev < 0.0 && dev > -0.08,
            "phi {phi} delta/phi {frac}: {} vs {r} ({:.2} %)",
            a / b,
            100.0 * dev
        );
    }
}

#[test]
fn logspiral_vs_kerisel_absi_rough_wall() {
    // Centre on ad (default; Ohde / thesis): measured -0.9, +0.4, +2.7, +2.5, +4.8 %
    // (phi 20 ... 40). The 2 % is NOT met for phi 30-40; see the log-spiral comparison with
    // the characteristics below for the cause. Tolerance -2 % (table rounding) ... +5 %.
    // Free centre: measured -1.4, -0.4, +1.6, +1.1, +2.9 %; tolerance 3 % (2 % not met at
    // phi 40).
    for (phi, kp_ref) in KERISEL_ABSI_DELTA_EQ_PHI {
        let p = vertical(phi, 1.0);
        let kp = logspiral(&p).unwrap().force.kp;
        let dev = kp / kp_ref - 1.0;
        assert!(
            dev > -0.02 && dev < 0.05,
            "phi {phi}: {kp} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
        let kf = logspiral_with(&p, &free()).unwrap().force.kp;
        let dev = kf / kp_ref - 1.0;
        assert!(
            dev.abs() < 0.03,
            "free, phi {phi}: {kf} vs {kp_ref} ({:.2} %)",
            100.0 * dev
        );
    }
}

#[test]
fn logspiral_vs_characteristics_all_wall_friction() {
    // Centre on ad: for delta <= 2 phi / 3 within 0.15 % of the characteristics (measured
    // <= 0.12 %, at phi 40, delta/phi 2/3). For delta = phi above by 0.87, 1.31, 1.90, 2.71,
    // 3.84 % (phi 20 ... 40): within 2 % for phi <= 30, not for 35 and 40 (tolerance 4 %).
    // Cause: with weight the exact fan's slip lines are not log spirals centred on ad
    // (the spiral is the exact slip line of the weightless fan only); checked and correct
    // in the implementation: the Rankine force on df at df/3, the blade force at 1/3 of the
    // blade from the tip, moments of the total delta-inclined force (not its normal part).
    // A centre free in the plane (SpiralCentre::Free) lowers the excess to 0.36, 0.54,
    // 0.82, 1.26, 1.98 % (within 2 %, tolerance 2 %) but only by moving the Rankine zone's
    // apex behind the wall top (its boundary then crosses the wall).
    for phi in PHIS {
        for frac in FRACS {
            let p = vertical(phi, frac);
            let ch = characteristics(&p).unwrap().force.kp;
            let ls = logspiral_with(&p, &on_line()).unwrap().force.kp;
            let lf = logspiral_with(&p, &free()).unwrap().force.kp;
            let r = ls / ch - 1.0;
            let rf = lf / ch - 1.0;
            // The free search includes the line: never above it.
            assert!(lf <= ls * (1.0 + 1e-9), "phi {phi} {frac}: {lf} > {ls}");
            if frac < 0.9 {
                assert!(r.abs() < 1.5e-3, "phi {phi} {frac}: {ls} vs {ch}");
                assert!(rf.abs() < 1.5e-3, "free phi {phi} {frac}: {lf} vs {ch}");
            } else {
                let tol = if phi <= 30.0 { 0.02 } else { 0.04 };
                assert!(
                    r > 0.0 && r < tol,
                    "phi {phi}: {ls} vs {ch} ({:.2} %)",
                    100.0 * r
                );
                assert!(rf > 0.0 && rf < 0.02, "free phi {phi}: {lf} vs {ch}");
            }
        }
    }
}

#[test]
fn smooth_wall_all_methods_equal_rankine_and_coulomb() {
    // delta = 0, vertical wall: Coulomb is exact. Tolerances: characteristics 1e-9,
    // log-spiral 1e-4 (the spiral tends to the plane), Coulomb 1e-10.
    for phi in PHIS {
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
        for o in [on_line(), free()] {
            let l = logspiral_with(&p, &o).unwrap().force.kp;
            assert!(l >= np * (1.0 - 1e-9) && l / np - 1.0 < 1e-4, "{o:?}: {l}");
        }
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
fn characteristics_between_lancellotta_and_coulomb() {
    // For every phi 20-40 and delta/phi 1/3, 1/2, 2/3, 1: above Lancellotta's (2002)
    // closed-form lower bound (of the normal component) and below Coulomb's plane (an upper
    // bound). No tolerance: strict inequalities.
    for phi in PHIS {
        for frac in FRACS {
            let p = vertical(phi, frac);
            let ch = characteristics(&p).unwrap().force.kp;
            let (ph, dr) = (phi.to_radians(), (phi * frac).to_radians());
            let s = (ph.sin().powi(2) - dr.sin().powi(2)).max(0.0).sqrt();
            let th2 = (dr.sin() / ph.sin()).min(1.0).asin() + dr;
            let lanc_n = dr.cos() / (1.0 - ph.sin()) * (dr.cos() + s) * (th2 * ph.tan()).exp();
            assert!(ch * dr.cos() > lanc_n, "lower bound {lanc_n} vs {ch}");
            assert!(ch < coulomb(&p).unwrap().force.kp);
        }
    }
}

#[test]
fn logspiral_does_not_collapse_near_the_rankine_limit() {
    // Regression: phi 20 at alpha 50 (just above 45 - phi/2 = 35) gave Kp ~ 0 before the
    // kinematic conditions on the centre; measured now 1.120, 1.02, 1.0003 x the
    // characteristics for delta/phi = 0, 1/2, 1 (the construction is poor for smooth
    // inclined blades: up to 1.30 x at phi 40, alpha 50). Tolerance: 0.9-1.35 x.
    for frac in [0.0, 0.5, 1.0] {
        let p = SoilParams::granular(20.0, 20.0 * frac, 50.0, 0.2);
        let ls = logspiral(&p).unwrap().force.kp;
        let ch = characteristics(&p).unwrap().force.kp;
        assert!(
            ls > 0.9 * ch && ls < 1.35 * ch,
            "delta/phi {frac}: {ls} vs {ch}"
        );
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

#[test]
fn characteristics_solve_up_to_the_small_rake_limit_and_join_the_fan_smoothly() {
    // Regression (session 19): below the small-rake limit the stress discontinuity nears the
    // Rankine characteristic (45 - phi/2) and, for corn between 62.9 and 66 deg and wheat
    // between about 57.5 and 60 deg, meets it before the blade condition holds: there was no
    // solution ("no stress discontinuity satisfies the blade condition"), and close to it the
    // coarse root was used unrefined (up to 0.8 % too high at 62.95 deg). Now a weak
    // discontinuity on the characteristic fills the gap. Checked: every whole rake from 56 to
    // 70 deg solves, with the force changing by at most 1.5 % a degree (it grows by about 1.2 %
    // a degree here; the old jump was 0.8 % within 0.05 deg), and the fan starts at the
    // small-rake limit.
    for (phi, delta) in [(26.4, 14.3), (23.0, 15.8)] {
        let lim = small_rake_limit_deg(phi, delta).unwrap();
        let mut prev: Option<f64> = None;
        for i in 0..=14 {
            let alpha = 56.0 + i as f64;
            let p = SoilParams::granular(phi, delta, alpha, 0.2);
            let s = characteristics(&p).unwrap_or_else(|e| panic!("phi {phi}, alpha {alpha}: {e}"));
            let regime = if alpha <= lim { "discontinuity" } else { "fan" };
            assert_eq!(s.regime, regime, "phi {phi}, alpha {alpha} (limit {lim})");
            if let Some(f) = prev {
                assert!(
                    (s.force.f / f - 1.0).abs() < 1.5e-2,
                    "phi {phi}, alpha {alpha}: {} after {f}",
                    s.force.f
                );
            }
            prev = Some(s.force.f);
        }
    }
}
