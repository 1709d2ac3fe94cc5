//! The automatic fit: free parameters tuned, one at a time in the thesis's order, until the
//! lab's measurements meet their targets. The particle density by the density iteration (always,
//! with a `bulk_density` target); then kn (and ks with it, their ratio kept) against
//! `confined_modulus` (the thesis found E' linear in kn, Sec. 4.4; here it is at small
//! strains), the particle friction against `friction_angle_secant` or `friction_angle`
//! (whichever has a target), the grain-steel friction against `wall_friction_angle` and the
//! rolling friction or the local damping against `repose_angle`. Each is a one-dimensional
//! search: a proportional first step for kn, a fixed step for the coefficients, then the secant
//! through the last two evaluations, kept inside the bracket once one is found (the Illinois
//! rule). Every evaluation is a lab run
//! (or the envelope's three) at a parameter set; evaluations are kept by the exact material
//! they ran with, so a fit interrupted and started again repeats none and ends the same.

use super::material::{LabMaterial, Target};
use super::{density, oedometer, repose, shear_box};
use crate::Error;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A parameter the fit may move, with the quantity it is fitted against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Free {
    /// kn and ks of the grain (their ratio kept) -> `confined_modulus`.
    Kn,
    /// The particle friction -> `friction_angle_secant` (or `friction_angle`).
    Friction,
    /// The grain-steel friction -> `wall_friction_angle`.
    SteelFriction,
    /// The rolling friction -> `repose_angle`.
    RollingFriction,
    /// PFC's local damping of every test -> `repose_angle` (a heap's flow is damped by it:
    /// corn's draw-down heap stands at 34.6 deg at 0.7 and 22.7 deg at 0.3), where rolling
    /// friction, which only steepens a heap, cannot bring it down.
    LocalDamping,
}

impl Free {
    /// Every free parameter, in the order they are fitted.
    pub const ALL: [Free; 5] = [
        Free::Kn,
        Free::Friction,
        Free::SteelFriction,
        Free::RollingFriction,
        Free::LocalDamping,
    ];

    /// The quantity it is fitted against in material `m`: the particle friction against
    /// `friction_angle_secant` (the thesis's and BS 1377's measure) when `m` has that target,
    /// else against `friction_angle` (the envelope on the shear plane's stress).
    pub fn quantity(self, m: &LabMaterial) -> &'static str {
        match self {
            Free::Kn => "confined_modulus",
            Free::Friction if m.targets.contains_key("friction_angle_secant") => {
                "friction_angle_secant"
            }
            Free::Friction => "friction_angle",
            Free::SteelFriction => "wall_friction_angle",
            Free::RollingFriction | Free::LocalDamping => "repose_angle",
        }
    }

    /// How close counts as met (issue 19: E' within 15 %, angles within 1 deg, repose 2 deg).
    pub fn tolerance(self, target: f64) -> f64 {
        match self {
            Free::Kn => 0.15 * target.abs(),
            Free::Friction | Free::SteelFriction => 1.0,
            Free::RollingFriction | Free::LocalDamping => 2.0,
        }
    }

    /// The parameter's value in a material.
    pub fn get(self, m: &LabMaterial) -> f64 {
        match self {
            Free::Kn => m.material.kn.unwrap_or(f64::NAN),
            Free::Friction => m.material.friction,
            Free::SteelFriction => m.steel.friction,
            Free::RollingFriction => m.material.rolling_friction,
            Free::LocalDamping => m.simulation.local_damping,
        }
    }

    /// A material with the parameter set to `v`.
    pub fn set(self, m: &LabMaterial, v: f64) -> LabMaterial {
        let mut m = m.clone();
        match self {
            Free::Kn => {
                let old = m.material.kn.unwrap_or(v);
                m.material.ks = m.material.ks.map(|ks| ks * v / old);
                m.material.kn = Some(v);
            }
            Free::Friction => m.material.friction = v,
            Free::SteelFriction => m.steel.friction = v,
            Free::RollingFriction => m.material.rolling_friction = v,
            Free::LocalDamping => m.simulation.local_damping = v,
        }
        m
    }

    /// The range the search stays in.
    fn range(self) -> (f64, f64) {
        match self {
            Free::Kn => (1e3, 1e10),
            Free::Friction | Free::SteelFriction => (0.0, 2.0),
            Free::RollingFriction => (0.0, 1.0),
            Free::LocalDamping => (0.0, 0.95),
        }
    }

    /// The first step from `v` when the measurement is `got` for `target`.
    fn first_step(self, v: f64, got: f64, target: f64) -> f64 {
        match self {
            Free::Kn => v * target / got,
            _ => v + if got < target { 0.1 } else { -0.1 },
        }
    }
}

/// `[fit]` of a lab material file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// The parameters to fit (each needs its quantity's value target).
    pub free: Vec<Free>,
    /// Most evaluations per parameter.
    #[serde(default = "default_evaluations")]
    pub max_evaluations: usize,
}

fn default_evaluations() -> usize {
    8
}

/// One evaluation of the search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The parameter moved.
    pub parameter: Free,
    /// Its value.
    pub value: f64,
    /// The quantity measured with it.
    pub measured: f64,
}

/// The fit's result for one parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fitted {
    /// The parameter.
    pub parameter: Free,
    /// The value kept.
    pub value: f64,
    /// What it measured.
    pub measured: f64,
    /// The target.
    pub target: f64,
    /// Whether it is within the tolerance.
    pub met: bool,
    /// Every evaluation, in order.
    pub evaluations: Vec<Evaluation>,
}

/// Measurements already made, by the exact material (its TOML) and quantity: what makes an
/// interrupted fit resumable.
pub type Memo = BTreeMap<String, f64>;

fn key(m: &LabMaterial, quantity: &str) -> String {
    format!(
        "{quantity}\n{}",
        toml::to_string(m).expect("a material serialises")
    )
}

/// Told of the memo after every new evaluation (to store it: what makes a fit resumable).
pub type Save<'a> = &'a mut (dyn FnMut(&Memo) + Send);

/// Measures `quantity` of material `m` (the lab runs it needs), through the memo.
pub fn measure(
    m: &LabMaterial,
    quantity: &str,
    porosity: f64,
    memo: &mut Memo,
    save: Save,
) -> Result<f64, Error> {
    let k = key(m, quantity);
    if let Some(v) = memo.get(&k) {
        return Ok(*v);
    }
    let v = match quantity {
        "confined_modulus" => oedometer::oedometer_test(m, porosity)?.0.confined_modulus,
        "friction_angle" | "friction_angle_secant" | "wall_friction_angle" => {
            let steel = quantity == "wall_friction_angle";
            // The suite's samples: one per seed grain on grain, one on the steel plate.
            let seeds = if steel {
                vec![m.simulation.seed]
            } else {
                m.shear_box.sample_seeds(m.simulation.seed)
            };
            let cases: Vec<(f64, u64)> = m
                .shear_box
                .normal_stresses
                .iter()
                .flat_map(|&s| seeds.iter().map(move |&seed| (s, seed)))
                .collect();
            let tests = cases
                .par_iter()
                .with_max_len(1)
                .map(|&(s, seed)| {
                    let mut m = m.clone();
                    m.simulation.seed = seed;
                    shear_box::shear_test(&m, s, steel, porosity).map(|t| t.0)
                })
                .collect::<Result<Vec<_>, _>>()?;
            let r = shear_box::envelope(if steel { "steel" } else { "grain" }, tests)?;
            if quantity == "friction_angle_secant" {
                r.secant_angle_deg
            } else {
                r.friction_angle_deg
            }
        }
        "repose_angle" => {
            let heaps = m
                .repose
                .seeds
                .par_iter()
                .map(|&s| repose::heap(m, s).map(|h| h.0))
                .collect::<Result<Vec<_>, _>>()?;
            repose::summarise(heaps).angle_deg
        }
        other => {
            return Err(Error::Input(format!(
                "{other}: not a quantity the fit measures"
            )))
        }
    };
    memo.insert(k, v);
    save(memo);
    Ok(v)
}

/// A one-dimensional search of `p` in material `m` for `target`, within the tolerance.
pub fn search(
    m: &LabMaterial,
    p: Free,
    target: f64,
    porosity: f64,
    max_evaluations: usize,
    memo: &mut Memo,
    save: Save,
) -> Result<Fitted, Error> {
    let tol = p.tolerance(target);
    search_within(m, p, target, tol, porosity, max_evaluations, memo, save)
}

/// [`search`] to within `tol` of the target.
pub fn search_within(
    m: &LabMaterial,
    p: Free,
    target: f64,
    tol: f64,
    porosity: f64,
    max_evaluations: usize,
    memo: &mut Memo,
    save: Save,
) -> Result<Fitted, Error> {
    let q = p.quantity(m);
    let (lo, hi) = p.range();
    let mut evals: Vec<Evaluation> = Vec::new();
    let mut v = p.get(m);
    // The bracket (value, residual) on each side of the target, once seen.
    let mut below: Option<(f64, f64)> = None;
    let mut above: Option<(f64, f64)> = None;
    loop {
        let got = measure(&p.set(m, v), q, porosity, memo, save)?;
        evals.push(Evaluation {
            parameter: p,
            value: v,
            measured: got,
        });
        let r = got - target;
        if r.abs() <= tol || evals.len() >= max_evaluations {
            break;
        }
        if r < 0.0 {
            below = Some((v, r));
        } else {
            above = Some((v, r));
        }
        let next = if evals.len() == 1 {
            p.first_step(v, got, target)
        } else {
            let a = &evals[evals.len() - 2];
            let (dv, dr) = (v - a.value, r - (a.measured - target));
            if dr.abs() > 0.0 {
                v - r * dv / dr
            } else {
                p.first_step(v, got, target)
            }
        };
        // Inside the bracket when there is one (a secant step out of it falls back to the
        // bracket's false-position point), inside the range always.
        v = match (below, above) {
            (Some((a, ra)), Some((b, rb))) if !(next > a.min(b) && next < a.max(b)) => {
                a - ra * (b - a) / (rb - ra)
            }
            _ => next,
        }
        .clamp(lo, hi);
        if evals.iter().any(|e| e.value == v) {
            break;
        }
    }
    let best = evals
        .iter()
        .min_by(|a, b| {
            (a.measured - target)
                .abs()
                .total_cmp(&(b.measured - target).abs())
        })
        .expect("one evaluation")
        .clone();
    let met = (best.measured - target).abs() <= tol;
    if !met && (best.value <= lo || best.value >= hi) {
        return Err(Error::Input(format!(
            "targets.{q}: {target} is out of reach: {p:?} at the end of its range ({}) gives {}",
            best.value, best.measured
        )));
    }
    Ok(Fitted {
        parameter: p,
        value: best.value,
        measured: best.measured,
        target,
        met,
        evaluations: evals,
    })
}

/// What [`fit`] returns: the fitted material, each parameter's result, and the density test
/// whose particle density the fit measured at (with a `bulk_density` target), which the suite
/// after it reuses ([`super::suite`]) so that its samples are the fit's.
pub type FitOutcome = (LabMaterial, Vec<Fitted>, Option<density::DensityResult>);

/// The fit of every free parameter in order on `threads` workers (0: one per core; the runs of
/// one evaluation side by side, each on one thread); `finished` is told of the density test's
/// runs.
pub fn fit(
    m: &LabMaterial,
    spec: &FitSpec,
    threads: usize,
    memo: &mut Memo,
    save: Save,
    finished: super::Finished,
) -> Result<FitOutcome, Error> {
    super::workers(threads)?.install(|| fit_in_order(m, spec, memo, save, finished))
}

fn fit_in_order(
    m: &LabMaterial,
    spec: &FitSpec,
    memo: &mut Memo,
    save: Save,
    finished: super::Finished,
) -> Result<FitOutcome, Error> {
    let target = |q: &str| match m.targets.get(q) {
        Some(Target::Value(v)) => Ok(*v),
        _ => Err(Error::Input(format!(
            "fit.free: fitting {q} needs a value target: expected targets.{q} = a number"
        ))),
    };
    let mut current = m.clone();
    let mut porosity = density::PACKED_POROSITY;
    let mut dens = None;
    if let Some(Target::Value(t)) = m.targets.get("bulk_density") {
        let d = density::density_test(&current, Some(*t), &mut |_, r| finished("density", r))?;
        current.material.density = Some(d.last().particle_density);
        porosity = d.last().porosity;
        dens = Some(d);
    }
    let mut out = Vec::new();
    for p in Free::ALL {
        if !spec.free.contains(&p) {
            continue;
        }
        let f = search(
            &current,
            p,
            target(p.quantity(&current))?,
            porosity,
            spec.max_evaluations,
            memo,
            save,
        )?;
        current = p.set(&current, f.value);
        out.push(f);
    }
    Ok((current, out, dens))
}
