//! Turns a validated scenario into an engine [`State`]: materials and pairs, walls, particles.
//! Errors of the engine while building are reported at the scenario entry being built.

use crate::scenario::{
    self, root, ArmName, Axis, DistributionName, Dof, ElementType, FillMethod, KeyPath,
    MassModelName, Named, Scenario, SizeSpec, TimeStepEstimate,
};
use granular_core::body::ClumpTemplate;
use granular_core::contact::{LawKind, Material, MaterialTable, PairOverride};
use granular_core::generate::{lattice_fill, rain_fill, Grain, RainFill, SizeDistribution};
use granular_core::math::{clip_to_rect, polygon_area, Vec2};
use granular_core::measure::Region;
use granular_core::prelude::*;
use granular_core::wall::VelocityProfile;

/// A build failure at a key of the scenario.
pub type BuildError = (KeyPath, String);

fn at(path: KeyPath) -> impl FnOnce(GranularError) -> BuildError {
    move |e| (path, e.to_string())
}

fn v2(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

/// The engine's bond of a `[[bonds]]` kind (validated), its strengths scattering by
/// `strength_scatter` of their means.
pub fn bond_spec(b: &scenario::BondSection) -> BondSpec {
    let scatter = b.strength_scatter.unwrap_or(0.0);
    let strength = |mean: Option<f64>| {
        let mean = mean.expect("validated");
        Strength {
            mean,
            std_dev: scatter * mean,
        }
    };
    match b.model {
        granular_core::bond::BondKind::Contact => BondSpec::Contact {
            normal_strength: strength(b.normal_strength),
            shear_strength: strength(b.shear_strength),
        },
        granular_core::bond::BondKind::Parallel => BondSpec::Parallel {
            radius_multiplier: b.radius_multiplier.unwrap_or(1.0),
            stiffness: match (b.kn, b.modulus) {
                (Some(kn), _) => BondStiffness::PerArea {
                    kn,
                    ks: b.ks.expect("validated"),
                },
                (None, modulus) => BondStiffness::Modulus {
                    modulus: modulus.expect("validated"),
                    stiffness_ratio: b.stiffness_ratio.expect("validated"),
                },
            },
            tensile_strength: strength(b.tensile_strength),
            cohesion: strength(b.cohesion),
            friction_angle: b.friction_angle.unwrap_or(0.0).to_radians(),
            moment_contribution: b.moment_contribution.unwrap_or(1.0),
        },
    }
}

/// What a stage's `install_bonds` entry bonds: the kind's materials, the gap and the region.
pub fn bond_selection(
    s: &Scenario,
    install: &scenario::InstallBondsSpec,
    state: &State,
) -> granular_core::error::Result<(BondSpec, BondSelection)> {
    let b = s
        .bonds
        .iter()
        .find(|b| b.name == install.bond)
        .expect("validated");
    let materials = [
        state.materials.id(&b.materials[0])?,
        state.materials.id(&b.materials[1])?,
    ];
    let selection = BondSelection {
        materials: Some(materials),
        gap: install.gap.or(b.gap).unwrap_or(0.0),
        region: install.region.map(|[lo, hi]| [v2(lo), v2(hi)]),
    };
    Ok((bond_spec(b), selection))
}

/// The engine's size distribution.
pub fn distribution(s: &SizeSpec) -> SizeDistribution {
    match s.distribution {
        DistributionName::Normal => SizeDistribution::Normal {
            mean: s.mean.unwrap_or(0.5 * (s.min + s.max)),
            std_dev: s.std_dev.unwrap_or(0.0),
            min: s.min,
            max: s.max,
        },
        DistributionName::Uniform => SizeDistribution::Uniform {
            min: s.min,
            max: s.max,
        },
    }
}

/// Mean of a size distribution (of the truncated normal: the untruncated mean, clamped).
fn mean_of(s: &SizeSpec) -> f64 {
    match s.distribution {
        DistributionName::Normal => s.mean.unwrap_or(0.5 * (s.min + s.max)),
        DistributionName::Uniform => 0.5 * (s.min + s.max),
    }
}

/// Mean square of a size distribution (for the area of a grain).
fn mean_square(s: &SizeSpec) -> f64 {
    match s.distribution {
        DistributionName::Normal => {
            let m = mean_of(s);
            let sd = s.std_dev.unwrap_or(0.0);
            m * m + sd * sd
        }
        DistributionName::Uniform => (s.min * s.min + s.min * s.max + s.max * s.max) / 3.0,
    }
}

/// The clump template of a `[[clumps]]` entry.
pub fn template(s: &Scenario, name: &str) -> Option<ClumpTemplate> {
    let c = s.clumps.iter().find(|c| c.name == name)?;
    ClumpTemplate::new(
        &c.name,
        &c.disks
            .iter()
            .map(|d| (Vec2::new(d[0], d[1]), d[2]))
            .collect::<Vec<_>>(),
    )
    .ok()
}

/// The outlines a `[[particles]]` entry's rained grains keep out of: the blades' (a lattice
/// region may not overlap a tool at all, and a bucket's plates are walls the rain clears).
fn rain_keep_out(s: &Scenario, index: usize) -> Vec<Vec<Vec2>> {
    if s.particles[index].method == FillMethod::Lattice {
        return Vec::new();
    }
    s.blades
        .iter()
        .filter(|b| b.placed_at.is_none())
        .map(|b| scenario::blade_outline(b).to_vec())
        .collect()
}

/// Where a blade put into the bed later waits: moved straight up until its lowest corner is four
/// grain radii above the highest particle region (the rained grains only fall, so none reaches
/// it; `run::place_blades` moves it back).
pub fn waiting_offset(s: &Scenario, b: &scenario::BladeSection) -> Vec2 {
    let lowest = scenario::blade_outline(b)
        .iter()
        .map(|c| c.y)
        .fold(f64::INFINITY, f64::min);
    let top = s
        .particles
        .iter()
        .map(|g| g.region[1][1])
        .fold(f64::NEG_INFINITY, f64::max);
    let clearance = top + 4.0 * largest_radius(s) - lowest;
    Vec2::new(0.0, clearance.max(0.0))
}

/// The number of grains a `[[particles]]` entry asks for.
pub fn grain_count(s: &Scenario, index: usize) -> usize {
    let g = &s.particles[index];
    if let Some(n) = g.count {
        return n;
    }
    let f = g.solid_fraction.unwrap_or(0.0);
    // The free area: the region less the blades standing in it (rained grains keep out of them).
    let (lo, hi) = (v2(g.region[0]), v2(g.region[1]));
    let area = (hi.x - lo.x) * (hi.y - lo.y)
        - rain_keep_out(s, index)
            .iter()
            .map(|outline| polygon_area(&clip_to_rect(outline, lo, hi)))
            .sum::<f64>();
    let grain_area = match (&g.radius, &g.clump, &g.scale) {
        (Some(r), _, _) => std::f64::consts::PI * mean_square(r),
        (None, Some(c), Some(sc)) => match template(s, c) {
            Some(t) => t.properties().area * mean_square(sc),
            None => return 0,
        },
        _ => return 0,
    };
    ((f * area / grain_area).round() as usize).max(1)
}

/// The largest grain radius (pebble radius) of the scenario.
pub fn largest_radius(s: &Scenario) -> f64 {
    s.particles
        .iter()
        .map(|g| match (&g.radius, &g.clump, &g.scale) {
            (Some(r), _, _) => r.max,
            (None, Some(c), Some(sc)) => s
                .clumps
                .iter()
                .find(|t| &t.name == c)
                .map(|t| t.disks.iter().map(|d| d[2]).fold(0.0, f64::max) * sc.max)
                .unwrap_or(0.0),
            _ => 0.0,
        })
        .fold(0.0, f64::max)
}

/// The gravity vector of the scenario.
pub fn gravity(s: &Scenario) -> Vec2 {
    let sim = &s.simulation;
    if let Some(b) = sim.rig_tilt_deg {
        let b = b.to_radians();
        return sim.gravity_magnitude * Vec2::new(-b.sin(), -b.cos());
    }
    match (sim.gravity, sim.tilt) {
        (Some(g), _) => v2(g),
        (None, Some(t)) => sim.gravity_magnitude * Vec2::new(t.sin(), -t.cos()),
        (None, None) => Vec2::new(0.0, -sim.gravity_magnitude),
    }
}

/// The measurement region of a `[[measurements]]` entry.
pub fn region(m: &scenario::MeasurementSpec) -> Region {
    match (m.rect, m.centre, m.radius) {
        (Some(r), _, _) => Region::Rect {
            lo: v2(r[0]),
            hi: v2(r[1]),
        },
        (None, Some(c), Some(r)) => Region::Circle {
            centre: v2(c),
            radius: r,
        },
        _ => Region::Rect {
            lo: Vec2::zeros(),
            hi: Vec2::zeros(),
        },
    }
}

/// A velocity profile from a constant velocity or points, with times shifted by `t0`.
pub fn profile(
    velocity: Option<[f64; 3]>,
    points: Option<&Vec<[f64; 4]>>,
    t0: f64,
) -> VelocityProfile {
    match (velocity, points) {
        (_, Some(p)) => VelocityProfile::PiecewiseLinear(
            p.iter().map(|q| [q[0] + t0, q[1], q[2], q[3]]).collect(),
        ),
        (Some(v), None) => VelocityProfile::Constant {
            vx: v[0],
            vy: v[1],
            omega: v[2],
        },
        (None, None) => VelocityProfile::default(),
    }
}

/// Builds the initial state (walls and generated particles, not yet settled).
pub fn build_state(s: &Scenario) -> std::result::Result<State, BuildError> {
    let sim = &s.simulation;
    let materials: Vec<Material> = s
        .materials
        .iter()
        .map(|m| {
            let mut out = match m.law {
                LawKind::HertzMindlin => Material::hertz(
                    &m.name,
                    m.density.unwrap_or(0.0),
                    m.shear_modulus.unwrap_or(0.0),
                    m.poisson.unwrap_or(0.0),
                    m.friction,
                ),
                _ => Material::linear(
                    &m.name,
                    m.density.unwrap_or(0.0),
                    m.kn.unwrap_or(0.0),
                    m.ks.unwrap_or(0.0),
                    m.friction,
                ),
            };
            out.normal_damping = m.normal_damping;
            out.shear_damping = m.shear_damping;
            out.rolling_friction = m.rolling_friction;
            if m.rigid {
                out = out.as_rigid();
            }
            out
        })
        .collect();
    let overrides: Vec<PairOverride> = s
        .pairs
        .iter()
        .map(|p| PairOverride {
            a: p.materials[0].clone(),
            b: p.materials[1].clone(),
            friction: p.friction,
            kn: p.kn,
            ks: p.ks,
            normal_damping: p.normal_damping,
            shear_damping: p.shear_damping,
            rolling_friction: p.rolling_friction,
        })
        .collect();
    let mut table = MaterialTable::new(materials, overrides).map_err(at(root("materials")))?;
    if sim.no_tension {
        table.no_tension = true;
        table
            .resolve()
            .map_err(at(root("simulation").k("no_tension")))?;
    }
    let skin = sim.skin.unwrap_or(0.2 * largest_radius(s));
    let params = SimParams {
        gravity: gravity(s),
        time_step: match (sim.time_step, sim.safety_factor) {
            (Some(dt), _) => TimeStep::Fixed(dt),
            (None, f) => {
                let safety = f.unwrap_or(0.8);
                match sim.time_step_estimate.unwrap_or(TimeStepEstimate::Pfc) {
                    TimeStepEstimate::Pfc => TimeStep::Auto { safety },
                    TimeStepEstimate::Coupled => TimeStep::Coupled { safety },
                }
            }
        },
        allow_unstable_time_step: sim.allow_unstable_time_step,
        skin,
        damping: BodyDamping {
            local: sim.local_damping,
            viscous_rate: sim.viscous_damping_rate,
        },
        mass_model: match sim.mass_model {
            MassModelName::Sphere => MassModel::Sphere,
            MassModelName::Disk => MassModel::Disk {
                thickness: sim.thickness,
            },
        },
        time_step_interval: sim.time_step_interval,
        track_energy: sim.track_energy,
    };
    let mut state = State::new(params, table).map_err(at(root("simulation")))?;

    for (i, w) in s.walls.iter().enumerate() {
        let p = root("walls").i(i);
        let mut motion = WallMotion {
            profile: profile(w.velocity, w.profile.as_ref(), 0.0),
            ..Default::default()
        };
        for f in &w.free {
            match f {
                Dof::X => motion.x = DofMode::Free,
                Dof::Y => motion.y = DofMode::Free,
                Dof::Rotation => motion.rotation = DofMode::Free,
            }
        }
        if let Some(sv) = &w.servo {
            let servo = DofMode::Servo(granular_core::wall::Servo {
                target_stress: sv.target_stress,
                length: sv.length,
                thickness: sim.thickness,
                direction: sv.direction,
                relaxation: sv.relaxation,
                max_speed: sv.max_speed,
                velocity_memory: sv.velocity_memory,
            });
            match sv.axis {
                Axis::X => motion.x = servo,
                Axis::Y => motion.y = servo,
            }
        }
        let body = state
            .walls
            .add_body(&w.name, v2(w.position), motion)
            .map_err(at(p.clone()))?;
        if !w.free.is_empty() {
            state
                .walls
                .set_dynamics(
                    body,
                    w.mass.unwrap_or(0.0),
                    w.inertia.unwrap_or(0.0),
                    Vec2::new(w.load[0], w.load[1]),
                    w.load[2],
                    w.gravity,
                )
                .map_err(at(p.clone()))?;
        }
        for (k, e) in w.elements.iter().enumerate() {
            let p = p.k("elements").i(k);
            let mat = state
                .materials
                .id(&e.material)
                .map_err(at(p.k("material")))?;
            let part = e.part.clone().unwrap_or_else(|| e.kind.name().to_string());
            let res = match e.kind {
                ElementType::Segment => state
                    .walls
                    .add_segment(
                        body,
                        &part,
                        mat,
                        v2(e.start.unwrap_or_default()),
                        v2(e.end.unwrap_or_default()),
                        e.two_sided,
                    )
                    .map(|_| ()),
                ElementType::Arc => state
                    .walls
                    .add_arc(
                        body,
                        &part,
                        mat,
                        v2(e.centre.unwrap_or_default()),
                        e.radius.unwrap_or(0.0),
                        e.start_angle.unwrap_or(0.0),
                        e.sweep.unwrap_or(0.0),
                        e.inner.unwrap_or(true),
                        e.two_sided,
                    )
                    .map(|_| ()),
                ElementType::Polyline => {
                    let pts: Vec<Vec2> = e
                        .points
                        .as_ref()
                        .map(|v| v.iter().map(|q| v2(*q)).collect())
                        .unwrap_or_default();
                    state
                        .walls
                        .add_polyline(
                            body,
                            &part,
                            mat,
                            &pts,
                            e.closed.unwrap_or(false),
                            e.two_sided,
                        )
                        .map(|_| ())
                }
                ElementType::Box => state
                    .walls
                    .add_box(
                        body,
                        mat,
                        v2(e.lo.unwrap_or_default()),
                        v2(e.hi.unwrap_or_default()),
                        e.lid.unwrap_or(false),
                    )
                    .map(|_| ()),
            };
            res.map_err(at(p))?;
        }
    }

    add_tools(s, &mut state)?;

    for (i, g) in s.particles.iter().enumerate() {
        let p = root("particles").i(i);
        let seed = g.seed.unwrap_or(sim.seed.wrapping_add(i as u64));
        let count = grain_count(s, i);
        if g.method == FillMethod::Lattice {
            let r = g.radius.as_ref().expect("validated");
            lattice_fill(
                &mut state,
                &g.material,
                g.region[0][0],
                g.region[1][0],
                g.region[0][1],
                g.spacing.unwrap_or(0.0),
                count,
                distribution(r),
                g.jitter,
                seed,
            )
            .map_err(at(p))?;
        } else {
            let grain = match (&g.radius, &g.clump, &g.scale) {
                (Some(r), _, _) => Grain::Disk(distribution(r)),
                (None, Some(c), Some(sc)) => Grain::Clump(
                    template(s, c)
                        .ok_or_else(|| (p.k("clump"), format!("clump \"{c}\" is invalid")))?,
                    distribution(sc),
                ),
                _ => return Err((p, "missing radius or clump".into())),
            };
            rain_fill(
                &mut state,
                &RainFill {
                    lo: v2(g.region[0]),
                    hi: v2(g.region[1]),
                    count,
                    material: g.material.clone(),
                    grain,
                    seed,
                    attempts: g.attempts,
                    keep_out: rain_keep_out(s, i),
                },
            )
            .map_err(at(p))?;
        }
    }
    if sim.sort_bodies {
        state
            .sort_bodies_spatially()
            .map_err(at(root("simulation").k("sort_bodies")))?;
    }
    Ok(state)
}

/// The rig's tilt beta [rad] of the scenario's gravity: g = |g| (-sin beta, -cos beta).
pub fn rig_tilt(s: &Scenario) -> f64 {
    let g = gravity(s);
    if g.norm() == 0.0 {
        0.0
    } else {
        (-g.x).atan2(-g.y)
    }
}

fn rig_err(path: KeyPath) -> impl FnOnce(rig::RigError) -> BuildError {
    move |e| (path, e.to_string())
}

/// Adds the `[[blades]]` and `[[buckets]]` with the rig crate's builders.
fn add_tools(s: &Scenario, state: &mut State) -> std::result::Result<(), BuildError> {
    for (i, b) in s.blades.iter().enumerate() {
        let p = root("blades").i(i);
        let mat = state
            .materials
            .id(&b.material)
            .map_err(at(p.k("material")))?;
        let (tool, _) = rig::geometry::add_blade(
            &mut state.walls,
            &b.name,
            mat,
            &scenario::blade_spec(b),
            b.tip_x,
            b.surface_y,
            profile(b.velocity, b.profile.as_ref(), 0.0),
        )
        .map_err(rig_err(p))?;
        if b.placed_at.is_some() {
            let body = &mut state.walls.bodies[tool.body as usize];
            body.pos += waiting_offset(s, b);
        }
    }
    state.walls.update_world();
    let beta = rig_tilt(s);
    for (i, b) in s.buckets.iter().enumerate() {
        let p = root("buckets").i(i);
        let mat = state
            .materials
            .id(&b.material)
            .map_err(at(p.k("material")))?;
        let prof = profile(b.velocity, b.profile.as_ref(), 0.0);
        let arm = if b.arm == ArmName::Prescribed {
            rig::geometry::BucketArm::Prescribed(prof)
        } else {
            let weight = b.weight.unwrap_or(0.0);
            rig::geometry::BucketArm::FreeVertical {
                profile: prof,
                weight,
                mass: b.mass.unwrap_or(weight / rig::geometry::G),
                beta,
            }
        };
        rig::geometry::add_bucket(
            &mut state.walls,
            &b.name,
            mat,
            &scenario::bucket_spec(b),
            v2(b.arc_centre),
            arm,
        )
        .map_err(rig_err(p))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::build_state;

    /// `[simulation] sort_bodies = true`: the scenario's rained bed is built numbered in rows,
    /// with the same bodies (ids, masses, positions) as without.
    #[test]
    fn a_scenario_with_sort_bodies_builds_its_bed_in_rows() {
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/good/all_features.toml"
        );
        let text = std::fs::read_to_string(file).unwrap();
        assert!(text.contains("sort_bodies = true"));
        let build = |text: &str| {
            let scenario = crate::scenario::parse("all_features.toml", text).unwrap();
            build_state(&scenario).unwrap()
        };
        let sorted = build(&text);
        let plain = build(&text.replace("sort_bodies = true", "sort_bodies = false"));
        let mut expected = plain.clone();
        assert!(
            expected.sort_bodies_spatially().unwrap(),
            "the plain bed is not in rows"
        );
        assert_eq!(sorted.particles, expected.particles);
        assert_ne!(sorted.particles.bodies.id, plain.particles.bodies.id);
    }
}
