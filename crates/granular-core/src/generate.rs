//! Sample generation: rain filling (random, non-overlapping positions and orientations in a
//! region, deterministic from a seed) and square lattices; then let the sample settle with
//! [`crate::measure::cycle_to_equilibrium`].

use crate::body::{ClumpTemplate, MassModel};
use crate::error::{check_finite, check_positive, GranularError, Result};
use crate::math::{Real, Vec2};
use crate::state::State;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A radius (or clump scale) distribution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SizeDistribution {
    /// Uniform in [min, max].
    Uniform {
        /// Smallest value.
        min: Real,
        /// Largest value.
        max: Real,
    },
    /// Normal with the given mean and standard deviation, truncated to [min, max] by resampling.
    Normal {
        /// Mean.
        mean: Real,
        /// Standard deviation.
        std_dev: Real,
        /// Smallest value.
        min: Real,
        /// Largest value.
        max: Real,
    },
}

impl SizeDistribution {
    /// Checks the parameters.
    pub fn validate(&self, name: &str) -> Result<()> {
        let (min, max) = match *self {
            SizeDistribution::Uniform { min, max } => (min, max),
            SizeDistribution::Normal {
                mean,
                std_dev,
                min,
                max,
            } => {
                check_finite(&format!("{name}.mean"), mean)?;
                crate::error::check_non_negative(&format!("{name}.std_dev"), std_dev)?;
                if !(mean >= min && mean <= max) {
                    return Err(GranularError::invalid(
                        format!("{name}.mean"),
                        mean,
                        "min <= mean <= max",
                    ));
                }
                (min, max)
            }
        };
        check_positive(&format!("{name}.min"), min)?;
        check_positive(&format!("{name}.max"), max)?;
        if max < min {
            return Err(GranularError::invalid(
                format!("{name}.max"),
                max,
                format!("max >= min = {min}"),
            ));
        }
        Ok(())
    }

    /// The largest value.
    pub fn max(&self) -> Real {
        match *self {
            SizeDistribution::Uniform { max, .. } | SizeDistribution::Normal { max, .. } => max,
        }
    }

    /// Draws a value.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Real {
        match *self {
            SizeDistribution::Uniform { min, max } => {
                if max > min {
                    rng.gen_range(min..=max)
                } else {
                    min
                }
            }
            SizeDistribution::Normal {
                mean,
                std_dev,
                min,
                max,
            } => loop {
                // Box-Muller.
                let u1: Real = rng.gen_range(Real::EPSILON..1.0);
                let u2: Real = rng.gen();
                let z = (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos();
                let v = mean + std_dev * z;
                if v >= min && v <= max {
                    return v;
                }
            },
        }
    }
}

/// The grain shape to generate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Grain {
    /// Single disks with radii from the distribution.
    Disk(SizeDistribution),
    /// Clumps of a template scaled by a factor from the distribution.
    Clump(ClumpTemplate, SizeDistribution),
}

/// A rain-filling request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RainFill {
    /// Lower-left corner of the region.
    pub lo: Vec2,
    /// Upper-right corner of the region.
    pub hi: Vec2,
    /// Number of grains.
    pub count: usize,
    /// Material name.
    pub material: String,
    /// Grain shape.
    pub grain: Grain,
    /// Random seed.
    pub seed: u64,
    /// Attempts per grain before giving up.
    pub attempts: usize,
    /// Closed outlines (polygons, corners in order) of solid tools standing in the region: no
    /// grain starts inside one. The outline's edges are walls, which every grain clears anyway;
    /// this keeps out the grains small enough to fit inside a thick tool without touching it.
    #[serde(default)]
    pub keep_out: Vec<Vec<Vec2>>,
}

/// Places `count` grains at random non-overlapping positions (and random orientations) inside the
/// region, clear of the existing grains, of every wall element and of the inside of every
/// [`RainFill::keep_out`] outline; errors if the region is too full. Returns the body indices.
pub fn rain_fill(state: &mut State, spec: &RainFill) -> Result<Vec<usize>> {
    let material = state.materials.id(&spec.material)?;
    if !(spec.hi.x > spec.lo.x && spec.hi.y > spec.lo.y) {
        return Err(GranularError::invalid(
            "fill.region",
            format!(
                "({}, {}) to ({}, {})",
                spec.lo.x, spec.lo.y, spec.hi.x, spec.hi.y
            ),
            "x1 > x0 and y1 > y0",
        ));
    }
    let (dist, template) = match &spec.grain {
        Grain::Disk(d) => (d, None),
        Grain::Clump(t, d) => {
            t.validate()?;
            (d, Some(t))
        }
    };
    dist.validate("fill.size")?;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mass_model: MassModel = state.params.mass_model;
    // Local copy of placed disks (existing pebbles included) in a coarse grid for overlap tests.
    let mut placed: Vec<(Vec2, Real)> = state
        .particles
        .pebbles
        .pos
        .iter()
        .copied()
        .zip(state.particles.pebbles.radius.iter().copied())
        .collect();
    let template_props = template.map(|t| (t.properties(), t));
    let extent = match &template_props {
        None => dist.max(),
        Some((props, t)) => {
            let reach = t
                .centres
                .iter()
                .zip(&t.radii)
                .map(|(c, r)| (c - props.centroid).norm() + r)
                .fold(0.0, Real::max);
            reach * dist.max()
        }
    };
    let cell = 2.0 * extent.max(placed.iter().map(|p| p.1).fold(0.0, Real::max));
    let key = |p: Vec2| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> =
        std::collections::HashMap::new();
    for (k, p) in placed.iter().enumerate() {
        grid.entry(key(p.0)).or_default().push(k);
    }
    let walls = state.walls.elements.clone();
    let mut bodies = Vec::with_capacity(spec.count);
    for g in 0..spec.count {
        let mut done = false;
        for _ in 0..spec.attempts.max(1) {
            let size = dist.sample(&mut rng);
            let angle = rng.gen_range(0.0..2.0 * PI);
            let disks: Vec<(Vec2, Real)> = match &template_props {
                None => vec![(Vec2::zeros(), size)],
                Some((props, t)) => t
                    .centres
                    .iter()
                    .zip(&t.radii)
                    .map(|(c, r)| {
                        (
                            crate::math::rotate((c - props.centroid) * size, angle),
                            r * size,
                        )
                    })
                    .collect(),
            };
            let reach = disks.iter().map(|(c, r)| c.norm() + r).fold(0.0, Real::max);
            if spec.hi.x - spec.lo.x < 2.0 * reach || spec.hi.y - spec.lo.y < 2.0 * reach {
                return Err(GranularError::invalid(
                    "fill.region",
                    "too small",
                    "a region wider than one grain",
                ));
            }
            let centre = Vec2::new(
                rng.gen_range(spec.lo.x + reach..=spec.hi.x - reach),
                rng.gen_range(spec.lo.y + reach..=spec.hi.y - reach),
            );
            let free = disks.iter().all(|(c, r)| {
                let p = centre + c;
                let (kx, ky) = key(p);
                (kx - 1..=kx + 1).all(|x| {
                    (ky - 1..=ky + 1).all(|y| {
                        grid.get(&(x, y)).is_none_or(|list| {
                            list.iter()
                                .all(|&k| (placed[k].0 - p).norm() >= placed[k].1 + r)
                        })
                    })
                })
            });
            // Nor may it overlap a wall (a tool standing in the fill region).
            let clear_of_walls = disks.iter().all(|(c, r)| {
                let p = centre + c;
                walls
                    .iter()
                    .all(|e| crate::narrow_phase::element_distance(e, p) >= *r)
            });
            let outside_tools = disks.iter().all(|(c, _)| {
                spec.keep_out
                    .iter()
                    .all(|outline| !crate::math::polygon_contains(outline, centre + c))
            });
            if !free || !clear_of_walls || !outside_tools {
                continue;
            }
            let b = match &template_props {
                None => state.particles.add_disk(
                    &state.materials,
                    material,
                    centre,
                    size,
                    mass_model,
                )?,
                Some((_, t)) => state.particles.add_clump(
                    &state.materials,
                    material,
                    t,
                    centre,
                    angle,
                    size,
                    mass_model,
                )?,
            };
            for (c, r) in disks {
                placed.push((centre + c, r));
                grid.entry(key(centre + c))
                    .or_default()
                    .push(placed.len() - 1);
            }
            bodies.push(b);
            done = true;
            break;
        }
        if !done {
            return Err(GranularError::invalid(
                "fill.count",
                spec.count,
                format!("a count that fits the region (only {g} grains could be placed)"),
            ));
        }
    }
    state.contacts.stale = true;
    Ok(bodies)
}

/// Places `count` disks on a square lattice of spacing `s` (columns across [x0, x1], rows upward
/// from y0 + 1.5 s), radii from `dist`. Column i sits at x0 + (i + 0.5) s + (width - nx s) / 2,
/// shifted in x by a uniform random amount in [-jitter, jitter] (a perfect lattice of columns
/// at rest never develops sideways forces and settles into separate stacks, not a pile).
pub fn lattice_fill(
    state: &mut State,
    material: &str,
    x0: Real,
    x1: Real,
    y0: Real,
    spacing: Real,
    count: usize,
    dist: SizeDistribution,
    jitter: Real,
    seed: u64,
) -> Result<Vec<usize>> {
    check_positive("lattice.spacing", spacing)?;
    crate::error::check_non_negative("lattice.jitter", jitter)?;
    if 2.0 * (dist.max() + jitter) > spacing {
        return Err(GranularError::invalid(
            "lattice.jitter",
            jitter,
            "small enough that jittered neighbours cannot overlap (2 (r_max + jitter) <= spacing)",
        ));
    }
    dist.validate("lattice.radius")?;
    if 2.0 * dist.max() > spacing {
        return Err(GranularError::invalid(
            "lattice.spacing",
            spacing,
            "at least the largest diameter",
        ));
    }
    let material = state.materials.id(material)?;
    let width = x1 - x0;
    let nx = (width / spacing).floor() as usize;
    if nx == 0 {
        return Err(GranularError::invalid(
            "lattice.width",
            width,
            "at least one spacing",
        ));
    }
    let margin = 0.5 * (width - nx as Real * spacing);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    for k in 0..count {
        let (i, j) = (k % nx, k / nx);
        let r = dist.sample(&mut rng);
        let shift = if jitter > 0.0 {
            rng.gen_range(-jitter..=jitter)
        } else {
            0.0
        };
        let p = Vec2::new(
            x0 + margin + (i as Real + 0.5) * spacing + shift,
            y0 + (j as Real + 1.5) * spacing,
        );
        out.push(state.particles.add_disk(
            &state.materials,
            material,
            p,
            r,
            state.params.mass_model,
        )?);
    }
    state.contacts.stale = true;
    Ok(out)
}
