//! The calibration lab (thesis Ch. 4): the bulk-density and packing test with the thesis's
//! density iteration, confined compression, the direct shear box (grain on grain and on a steel
//! plate) and the angle of repose, each generated as a scenario from a lab material file
//! ([`material`]), run by the library's [`crate::run::Run`] and measured here.
//!
//! [`calibrate`] runs the suite: the density test first (its particle density and porosity size
//! the others), then the other runs spread over `threads` workers, one run a worker, each on one
//! CPU thread, so that the results are bitwise the same for any thread count.

pub mod density;
pub mod fit;
pub mod material;
pub mod oedometer;
pub mod repose;
pub mod run;
pub mod shear_box;

use crate::Error;
use material::{LabMaterial, Target, QUANTITIES};
use serde::Serialize;
use std::collections::BTreeMap;

/// One measured quantity of calibration.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quantity {
    /// The measured value.
    pub measured: f64,
    /// The target (a value or a band), if the material file gives one.
    pub target: Option<Target>,
    /// SI unit.
    pub unit: String,
    /// How far the measured value lies from the target (0 inside a band).
    pub miss: Option<f64>,
    /// The material file's other reference columns.
    pub reference: BTreeMap<String, Target>,
}

/// What the suite measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The grain material's name.
    pub material: String,
    /// The particle density the tests ran with (after the density iteration) [kg/m^3].
    pub particle_density: f64,
    /// Per quantity (the names of [`QUANTITIES`]).
    pub quantities: BTreeMap<String, Quantity>,
    /// The density test.
    pub density: density::DensityResult,
    /// The oedometer.
    pub oedometer: oedometer::OedometerResult,
    /// The shear box, grain on grain.
    pub shear: shear_box::ShearResult,
    /// The shear box on a steel plate (None when `shear_box.steel = false`).
    pub shear_steel: Option<shear_box::ShearResult>,
    /// The angle of repose.
    pub repose: repose::ReposeResult,
}

/// A lab run finished: its name (the scenario file's stem) and the run.
pub type Finished<'a> = &'a (dyn Fn(&str, &run::LabRun) + Sync);

/// One run of the suite after the density test.
enum Job {
    Oedometer,
    Shear {
        sigma: f64,
        steel: bool,
        seed: Option<u64>,
    },
    Heap {
        seed: u64,
    },
}

enum Outcome {
    Oedometer(oedometer::OedometerResult),
    Shear(bool, shear_box::ShearTest),
    Heap(repose::Heap),
}

/// The name a job's scenario and outputs carry.
fn job_name(job: &Job) -> String {
    match job {
        Job::Oedometer => "oedometer".into(),
        Job::Shear { sigma, steel, seed } => {
            let kind = if *steel { "steel" } else { "grain" };
            // The seed is named only where the material lists the samples' seeds.
            match seed {
                Some(seed) => format!("shear_{kind}_{sigma}_seed{seed}"),
                None => format!("shear_{kind}_{sigma}"),
            }
        }
        Job::Heap { seed } => format!("repose_{seed}"),
    }
}

/// `m` with its sample's seed `seed` (None: its own).
fn with_seed(m: &LabMaterial, seed: Option<u64>) -> LabMaterial {
    let mut m = m.clone();
    if let Some(seed) = seed {
        m.simulation.seed = seed;
    }
    m
}

/// How many runs [`calibrate`] makes after the density test.
pub fn job_count(m: &LabMaterial) -> usize {
    jobs(m).len()
}

/// The suite's runs, the costliest kinds first (grain-on-grain shear boxes, then steel, heaps,
/// the oedometer) so that the last to start are short.
fn jobs(m: &LabMaterial) -> Vec<Job> {
    let mut jobs = Vec::new();
    for steel in [false, true] {
        if steel && !m.shear_box.steel {
            continue;
        }
        // The steel plate is one sample: the grains slide on steel, not on one another.
        let seeds = if steel || m.shear_box.seeds.is_empty() {
            vec![None]
        } else {
            m.shear_box.seeds.iter().copied().map(Some).collect()
        };
        for &sigma in &m.shear_box.normal_stresses {
            for &seed in &seeds {
                jobs.push(Job::Shear { sigma, steel, seed });
            }
        }
    }
    for &seed in &m.repose.seeds {
        jobs.push(Job::Heap { seed });
    }
    jobs.push(Job::Oedometer);
    jobs
}

/// Every test's scenario (name, text) as the suite would first run it: at the material file's
/// particle density, the boxes sized with the packed porosity `porosity` (the density test's
/// measured one in [`calibrate`]).
pub fn scenarios(m: &LabMaterial, porosity: f64) -> Vec<(String, String)> {
    let mut out = vec![("density".to_string(), density::scenario(m, m.density()))];
    for job in jobs(m) {
        let text = match job {
            Job::Oedometer => oedometer::scenario(m, porosity),
            Job::Shear { sigma, steel, seed } => {
                shear_box::scenario(&with_seed(m, seed), sigma, steel, porosity)
            }
            Job::Heap { seed } => repose::scenario(m, seed),
        };
        out.push((job_name(&job), text));
    }
    out
}

/// A pool of `threads` lab workers (0: one per core).
fn workers(threads: usize) -> Result<rayon::ThreadPool, Error> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Run(format!("cannot start {threads} lab workers: {e}")))
}

/// Runs the whole suite on `threads` workers (0: one per core); `finished` is told of every
/// run as it ends (from the worker that ran it).
pub fn calibrate(
    m: &LabMaterial,
    threads: usize,
    finished: Finished,
) -> Result<Calibration, Error> {
    let target = |k: &str| match m.targets.get(k) {
        Some(Target::Value(v)) => Some(*v),
        _ => None,
    };
    let dens = density::density_test(m, target("bulk_density"), &mut |_, r| {
        finished("density", r)
    })?;
    suite(m, dens, threads, finished)
}

/// The suite after the density test `dens` (the one [`calibrate`] makes, or a fit's: its
/// particle density and porosity size the other tests, so that they are the fit's samples).
pub fn suite(
    m: &LabMaterial,
    dens: density::DensityResult,
    threads: usize,
    finished: Finished,
) -> Result<Calibration, Error> {
    let last = dens.last().clone();
    let mut tuned = m.clone();
    tuned.material.density = Some(last.particle_density);
    let porosity = last.porosity;
    let pool = workers(threads)?;
    let jobs = jobs(&tuned);
    let outcomes: Vec<Result<Outcome, Error>> = pool.install(|| {
        use rayon::prelude::*;
        // One job a task, so that an idle worker takes the next job whatever its cost (rayon
        // would split the list in halves of equal length, not of equal work); the results
        // keep the jobs' order.
        jobs.par_iter()
            .with_max_len(1)
            .map(|job| {
                let name = job_name(job);
                let (out, run) = match *job {
                    Job::Oedometer => {
                        let (r, run) = oedometer::oedometer_test(&tuned, porosity)?;
                        (Outcome::Oedometer(r), run)
                    }
                    Job::Shear { sigma, steel, seed } => {
                        let m = with_seed(&tuned, seed);
                        let (r, run) = shear_box::shear_test(&m, sigma, steel, porosity)?;
                        (Outcome::Shear(steel, r), run)
                    }
                    Job::Heap { seed } => {
                        let (r, run) = repose::heap(&tuned, seed)?;
                        (Outcome::Heap(r), run)
                    }
                };
                finished(&name, &run);
                Ok(out)
            })
            .collect()
    });
    let (mut oedo, mut grain, mut steel, mut heaps) = (None, Vec::new(), Vec::new(), Vec::new());
    for o in outcomes {
        match o? {
            Outcome::Oedometer(r) => oedo = Some(r),
            Outcome::Shear(false, t) => grain.push(t),
            Outcome::Shear(true, t) => steel.push(t),
            Outcome::Heap(h) => heaps.push(h),
        }
    }
    let oedometer = oedo.expect("the oedometer job");
    let shear = shear_box::envelope("grain", grain)?;
    let shear_steel = if steel.is_empty() {
        None
    } else {
        Some(shear_box::envelope("steel", steel)?)
    };
    let repose = repose::summarise(heaps);
    let mut measured = vec![
        ("bulk_density", last.bulk_density),
        ("porosity", last.porosity),
        ("coordination", last.coordination),
        ("confined_modulus", oedometer.confined_modulus),
        ("friction_angle", shear.friction_angle_deg),
        ("friction_angle_secant", shear.secant_angle_deg),
        ("cohesion", shear.cohesion),
        ("repose_angle", repose.angle_deg),
    ];
    if let Some(s) = &shear_steel {
        measured.push(("wall_friction_angle", s.friction_angle_deg));
    }
    let quantities = measured
        .into_iter()
        .map(|(k, v)| {
            let unit = QUANTITIES
                .iter()
                .find(|q| q.0 == k)
                .expect("a named quantity")
                .1;
            let target = m.targets.get(k).copied();
            let reference = m
                .reference
                .iter()
                .filter_map(|(col, vals)| vals.get(k).map(|t| (col.clone(), *t)))
                .collect();
            (
                k.to_string(),
                Quantity {
                    measured: v,
                    target,
                    unit: unit.into(),
                    miss: target.map(|t| t.miss(v)),
                    reference,
                },
            )
        })
        .collect();
    Ok(Calibration {
        material: m.material.name.clone(),
        particle_density: last.particle_density,
        quantities,
        density: dens,
        oedometer,
        shear,
        shear_steel,
        repose,
    })
}
