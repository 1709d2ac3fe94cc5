//! The thesis's claims about the classical predictions (Sec. 5.2-5.3, App. G), computed by
//! `soil_mech` at once: no stored result is needed.

use super::{Claim, Expect, Measured, Spec};
use soil_mech::{
    bucket_energy_breakdown, coulomb, optimum_rake_angle, rankine, BucketEnergyParams, Method,
    SoilError, SoilParams,
};

/// The grain's angles and bulk density of the thesis's comparisons (Table 4.1, experiment).
#[derive(Debug, Clone, Copy)]
pub struct Grain {
    /// Its name.
    pub name: &'static str,
    /// Internal friction angle [deg].
    pub phi_deg: f64,
    /// Grain-steel friction angle [deg].
    pub delta_deg: f64,
    /// Bulk density [kg/m^3].
    pub bulk_density: f64,
}

/// Corn and wheat as the thesis compares them with the theories.
pub const GRAINS: [Grain; 2] = [
    Grain {
        name: "corn",
        phi_deg: 26.4,
        delta_deg: 14.3,
        bulk_density: 778.0,
    },
    Grain {
        name: "wheat",
        phi_deg: 23.0,
        delta_deg: 15.8,
        bulk_density: 703.0,
    },
];

/// The rake angles [deg] and depths [m] of the thesis's blade matrix (Sec. 5.3).
pub const RAKES: [f64; 4] = [60.0, 70.0, 80.0, 90.0];
/// The immersed depths of the matrix [m].
pub const DEPTHS: [f64; 6] = [0.10, 0.15, 0.20, 0.25, 0.30, 0.35];

const GROUP: &str = "Soil mechanics (Sec. 5.2-5.3, App. G)";

impl Grain {
    /// The blade of rake `alpha` [deg] at depth `h` [m] in this grain (B = 0.2 m).
    pub fn blade(&self, alpha: f64, h: f64) -> SoilParams {
        SoilParams {
            density: self.bulk_density,
            ..SoilParams::granular(self.phi_deg, self.delta_deg, alpha, h)
        }
    }
}

/// The three forces of one case of the matrix (the characteristics' may have no solution).
struct Case {
    grain: &'static str,
    alpha: f64,
    coulomb: soil_mech::BladeForce,
    logspiral: soil_mech::BladeForce,
    characteristics: Result<soil_mech::BladeForce, SoilError>,
}

/// Every case of the matrix, both grains (solved side by side; the order is the matrix's).
fn matrix() -> Result<Vec<Case>, SoilError> {
    use rayon::prelude::*;
    let cases: Vec<(&Grain, f64, f64)> = GRAINS
        .iter()
        .flat_map(|g| {
            RAKES
                .iter()
                .flat_map(move |&a| DEPTHS.iter().map(move |&h| (g, a, h)))
        })
        .collect();
    cases
        .par_iter()
        .map(|&(g, alpha, h)| {
            let p = g.blade(alpha, h);
            Ok(Case {
                grain: g.name,
                alpha,
                coulomb: Method::Coulomb.force(&p)?,
                logspiral: Method::LogSpiral.force(&p)?,
                characteristics: Method::Characteristics.force(&p),
            })
        })
        .collect()
}

/// The relative differences |a - b| / b [%] of the draft Fx of a method from the
/// characteristics' over the cases the characteristics solve, whether the method's x- and
/// y-force magnitudes were everywhere at least theirs, and the cases they do not solve.
fn differences(
    cases: &[Case],
    pick: fn(&Case) -> &soil_mech::BladeForce,
) -> (Vec<f64>, bool, Vec<String>) {
    let (mut d, mut above, mut unsolved) = (Vec::new(), true, Vec::new());
    for c in cases {
        match &c.characteristics {
            Ok(ch) => {
                let f = pick(c);
                d.push(100.0 * (f.fx - ch.fx).abs() / ch.fx);
                above &= f.fx >= ch.fx && f.fy.abs() >= ch.fy.abs();
            }
            Err(_) => unsolved.push(format!("{} alpha {}", c.grain, c.alpha)),
        }
    }
    unsolved.dedup();
    (d, above, unsolved)
}

fn max_and_mean(d: &[f64]) -> (f64, f64) {
    let max = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (max, d.iter().sum::<f64>() / d.len() as f64)
}

/// How far [%] the log-spiral's force magnitude lies above the characteristics' (corn, h 0.2 m)
/// at rake `alpha`.
fn logspiral_over_characteristics(g: &Grain, alpha: f64) -> Measured {
    let p = g.blade(alpha, 0.2);
    let ls = Method::LogSpiral
        .force(&p)
        .map_err(|e| format!("soil_mech: {e}"))?;
    let ch = Method::Characteristics
        .force(&p)
        .map_err(|e| format!("soil_mech: {e}"))?;
    Ok((
        100.0 * (ls.f / ch.f - 1.0),
        format!(
            "soil_mech, |F| {:.3} N (log-spiral) and {:.3} N (characteristics), {} at alpha {alpha}, h 0.2 m",
            ls.f, ch.f, g.name
        ),
    ))
}

fn soil(r: Result<(f64, String), SoilError>) -> Measured {
    r.map_err(|e| format!("soil_mech: {e}"))
}

/// The claims.
pub fn claims() -> Vec<Claim> {
    let mut out = Vec::new();
    let corn = &GRAINS[0];
    let grid = "alpha 60-90 deg x h 100-350 mm, corn and wheat (Table 4.1, experiment)";

    // Coulomb's wedge at alpha 90, delta 0 is Rankine's passive state.
    let p = SoilParams {
        delta_deg: 0.0,
        ..corn.blade(90.0, 0.2)
    };
    let wedge = coulomb(&p);
    out.push(
        Spec::new(
            GROUP,
            "Coulomb's wedge at alpha 90, delta 0 gives Rankine's force (ratio of the two)",
            "Sec. 2.2 (digest 5)",
            Expect::Near(1.0, 1e-6),
            "1",
        )
        .tolerance_of("the minimiser's resolution")
        .judge(soil(wedge.clone().and_then(|w| {
            let r = rankine(&p)?;
            Ok((
                w.force.f / r.f,
                "soil_mech::coulomb / rankine, corn phi 26.4 deg, h 0.2 m".into(),
            ))
        }))),
    );
    out.push(
        Spec::new(
            GROUP,
            "... and its rupture plane at 45 - phi/2 (corn: 31.8 deg)",
            "Sec. 2.2 (digest 5)",
            Expect::Near(45.0 - corn.phi_deg / 2.0, 0.05),
            "deg",
        )
        .tolerance_of("the minimiser's resolution")
        .judge(soil(wedge.map(|w| {
            (
                w.beta.to_degrees(),
                "soil_mech::coulomb's optimal rupture angle".into(),
            )
        }))),
    );
    for (g, thesis) in GRAINS.iter().zip([29.0, 32.0]) {
        out.push(
            Spec::new(
                GROUP,
                format!(
                    "the rake angle of the smallest Coulomb draft, {} (phi {}, delta {})",
                    g.name, g.phi_deg, g.delta_deg
                ),
                "Sec. 5.2",
                Expect::Near(thesis, 0.5),
                "deg",
            )
            .tolerance_of("the thesis gives whole degrees")
            .judge(soil(
                optimum_rake_angle(Method::Coulomb, &g.blade(90.0, 0.2))
                    .map(|(a, _)| (a, "soil_mech::optimum_rake_angle(Coulomb)".into())),
            )),
        );
    }
    let cases = matrix();
    for (pick, name, max, mean) in [
        (
            (|c: &Case| &c.logspiral) as fn(&Case) -> &soil_mech::BladeForce,
            "log-spiral",
            8.1,
            5.6,
        ),
        (|c: &Case| &c.coulomb, "Coulomb", 9.9, 6.4),
    ] {
        let d = cases
            .as_ref()
            .map(|c| differences(c, pick))
            .map_err(Clone::clone);
        let from = |unsolved: &[String]| {
            let mut e = format!("soil_mech, the draft Fx over {grid}");
            if !unsolved.is_empty() {
                e += &format!(
                    "; without the cases the characteristics do not solve ({}: soil_mech finds no stress discontinuity at the blade near the small-rake limit)",
                    unsolved.join(", ")
                );
            }
            e
        };
        out.push(
            Spec::new(
                GROUP,
                format!("the largest difference of the {name} draft from the characteristics'"),
                "Sec. 5.3",
                Expect::AtMost(max),
                "%",
            )
            .tolerance_of("the thesis's bound")
            .judge(soil(d.clone().map(
                |(d, _, u): (Vec<f64>, bool, Vec<String>)| (max_and_mean(&d).0, from(&u)),
            ))),
        );
        out.push(
            Spec::new(
                GROUP,
                format!("the mean difference of the {name} draft from the characteristics'"),
                "Sec. 5.3",
                Expect::Near(mean, 1.0),
                "%",
            )
            .judge(soil(d.clone().map(
                |(d, _, u): (Vec<f64>, bool, Vec<String>)| (max_and_mean(&d).1, from(&u)),
            ))),
        );
        if name == "Coulomb" {
            out.push(
                Spec::new(
                    GROUP,
                    "Coulomb overestimates the x- and y-force everywhere (1: yes, 0: no)",
                    "Sec. 5.2",
                    Expect::AtLeast(1.0),
                    "1",
                )
                .tolerance_of("a yes or no")
                .judge(soil(d.map(
                    |(_, above, u): (Vec<f64>, bool, Vec<String>)| {
                        (
                            if above { 1.0 } else { 0.0 },
                            from(&u).replace("the draft Fx", "|Fx| and |Fy|"),
                        )
                    },
                ))),
            );
        }
    }
    // Sec. 5.2: "for rake angles less than 77 deg the logarithmic spiral method underestimates
    // the force magnitude and for angles above 77 deg it overestimates" (the characteristics').
    for (alpha, side, expect) in [
        (60.0, "under", Expect::AtMost(0.0)),
        (90.0, "over", Expect::AtLeast(0.0)),
    ] {
        out.push(
            Spec::new(
                GROUP,
                format!("corn, alpha {alpha}: the log-spiral's force magnitude lies {side} the characteristics' (the thesis: under below 77 deg, over above), in % of theirs"),
                "Sec. 5.2",
                expect,
                "%",
            )
            .tolerance_of("the thesis's side")
            .judge(logspiral_over_characteristics(corn, alpha)),
        );
    }
    let g = bucket_energy_breakdown(&BucketEnergyParams::default());
    for (what, thesis, pick) in [
        (
            "potential",
            6.9,
            (|e: &soil_mech::BucketEnergy| e.potential) as fn(&soil_mech::BucketEnergy) -> f64,
        ),
        ("bucket-material friction", 40.1, |e| {
            e.friction_bucket_material
        }),
        ("material-material friction", 53.0, |e| {
            e.friction_material_material
        }),
    ] {
        out.push(
            Spec::new(
                GROUP,
                format!("App. G's analytical bucket energy of 100 J: the {what} part"),
                "App. G, Table 6.1",
                Expect::Relative(thesis, 0.02),
                "J",
            )
            .tolerance_of("the thesis does not give the teeth's Kr (Coulomb's Kp/2 here)")
            .judge(soil(g.clone().map(|e| {
                (
                    pick(&e),
                    "soil_mech::bucket_energy_breakdown with Table G.1's parameters".into(),
                )
            }))),
        );
    }
    out
}
