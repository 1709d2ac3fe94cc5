//! Particle-scale analyses on plain arrays, as a run's frames hold them (pebble centres, radii,
//! the body of each pebble, contact lists): displacement-ratio maps (total and y, Sec. 5.4 and
//! 6.3), the relative-displacement rupture line (the 2 % rule) and its angle, velocity fields from
//! tracer particles, force chains, and the Shear Zone Theory regimes of the bucket with its
//! dead load's rupture line (Sec. 6.3, Fig. 6.19).
//!
//! Bodies are followed by a material point: the area-weighted centroid of their pebbles (a
//! disk's centre; for a clump a point fixed in it), so displacements are those of the grain.

use crate::analysis::{fit_line, front_quantile_along_x, LineFit, TouchingPair};
use crate::error::{positive, Result, RigError};
use crate::geometry::BucketGeometry;
use granular_core::math::{Real, Vec2};
use std::collections::HashMap;

/// The pebbles of a sample: centre, radius and body of each; bodies are numbered 0..n in
/// pebble order (the engine's layout).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Grains {
    /// Pebble centres [m].
    pub pos: Vec<Vec2>,
    /// Pebble radii [m].
    pub radius: Vec<Real>,
    /// Body of each pebble.
    pub body: Vec<u32>,
}

impl Grains {
    /// Checks the arrays (equal lengths, positive radii, bodies 0, 1, ... in non-decreasing order).
    pub fn new(pos: Vec<Vec2>, radius: Vec<Real>, body: Vec<u32>) -> Result<Grains> {
        if radius.len() != pos.len() || body.len() != pos.len() {
            return Err(RigError::invalid(
                "grains.radius",
                format!("{} radii and {} bodies", radius.len(), body.len()),
                format!("one per pebble ({})", pos.len()),
            ));
        }
        let mut next = 0u32;
        for (k, &b) in body.iter().enumerate() {
            if b != next && b + 1 != next {
                return Err(RigError::invalid(
                    format!("grains.body[{k}]"),
                    b,
                    format!(
                        "bodies numbered in pebble order (expected {} or {next})",
                        next.saturating_sub(1)
                    ),
                ));
            }
            next = b + 1;
            positive("grains.radius", radius[k])?;
        }
        Ok(Grains { pos, radius, body })
    }

    /// Number of bodies.
    pub fn bodies(&self) -> usize {
        self.body.last().map_or(0, |b| *b as usize + 1)
    }

    /// The material point of each body: the area-weighted centroid of its pebbles [m].
    pub fn body_points(&self) -> Vec<Vec2> {
        let n = self.bodies();
        let mut sum = vec![Vec2::zeros(); n];
        let mut w = vec![0.0; n];
        for k in 0..self.pos.len() {
            let b = self.body[k] as usize;
            let a = self.radius[k] * self.radius[k];
            sum[b] += a * self.pos[k];
            w[b] += a;
        }
        (0..n).map(|b| sum[b] / w[b]).collect()
    }
}

/// Displacement ratios of one particle: its displacement over the tool's displacement magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplacementRatio {
    /// Total: |d| / |D| (the thesis's PDR).
    pub total: Real,
    /// x component: d.x / |D|.
    pub x: Real,
    /// y component: d.y / |D| (the y-displacement ratio map).
    pub y: Real,
}

/// Displacement ratios of every body between two samples of its material point, for a tool that
/// moved by `tool_displacement` in between.
pub fn displacement_ratio_map(
    before: &[Vec2],
    after: &[Vec2],
    tool_displacement: Vec2,
) -> Result<Vec<DisplacementRatio>> {
    if before.len() != after.len() {
        return Err(RigError::invalid(
            "pdr.after",
            after.len(),
            format!("the {} bodies of the reset", before.len()),
        ));
    }
    let d_tool = tool_displacement.norm();
    positive("pdr.tool_displacement", d_tool)?;
    Ok(before
        .iter()
        .zip(after)
        .map(|(a, b)| {
            let d = b - a;
            DisplacementRatio {
                total: d.norm() / d_tool,
                x: d.x / d_tool,
                y: d.y / d_tool,
            }
        })
        .collect())
}

/// The pairs of bodies with pebbles closer than r_i + r_j + `gap`, with the distance of their
/// material points (`points`, one per body) at that moment.
pub fn touching_body_pairs(g: &Grains, points: &[Vec2], gap: Real) -> Vec<TouchingPair> {
    let r_max = g.radius.iter().copied().fold(0.0, Real::max);
    let cell = (2.0 * r_max + gap).max(1e-12);
    let key = |v: Vec2| ((v.x / cell).floor() as i64, (v.y / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for k in 0..g.pos.len() {
        grid.entry(key(g.pos[k])).or_default().push(k);
    }
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for i in 0..g.pos.len() {
        let (kx, ky) = key(g.pos[i]);
        for x in kx - 1..=kx + 1 {
            for y in ky - 1..=ky + 1 {
                for &j in grid.get(&(x, y)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    let (bi, bj) = (g.body[i] as usize, g.body[j] as usize);
                    if bi < bj && (g.pos[i] - g.pos[j]).norm() < g.radius[i] + g.radius[j] + gap {
                        pairs.push((bi, bj));
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
        .into_iter()
        .map(|(a, b)| TouchingPair {
            a,
            b,
            distance: (points[a] - points[b]).norm(),
        })
        .collect()
}

/// The midpoints (at `now`) of the pairs whose distance grew by at least `threshold` (2 %: the
/// thesis's rule), both bodies at or above `min_y`.
pub fn separated_pair_points(
    now: &[Vec2],
    pairs: &[TouchingPair],
    threshold: Real,
    min_y: Real,
) -> Vec<Vec2> {
    pairs
        .iter()
        .filter(|q| now[q.a].y >= min_y && now[q.b].y >= min_y)
        .filter(|q| (now[q.a] - now[q.b]).norm() >= (1.0 + threshold) * q.distance)
        .map(|q| 0.5 * (now[q.a] + now[q.b]))
        .collect()
}

/// The relative-displacement rupture line (Sec. 5.4).
#[derive(Debug, Clone, PartialEq)]
pub struct RuptureLine {
    /// Midpoints of all separated pairs [m].
    pub marked: Vec<Vec2>,
    /// The front: in each horizontal band, the marked point at the search's `front_quantile` of
    /// the band's x values (1: the farthest ahead of the tool).
    pub front: Vec<Vec2>,
    /// Straight line fitted to the front (its angle to the horizontal is the rupture angle).
    pub fit: Option<LineFit>,
}

/// Where to look for the rupture line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuptureSearch {
    /// Relative growth of the pair distance that marks a pair (0.02).
    pub threshold: Real,
    /// Pairs with a body below this height are ignored (the blade's bottom edge) [m].
    pub min_y: Real,
    /// Only marked points with x above this are part of the front (the tool's front face) [m].
    pub min_x: Real,
    /// Vertical range [y0, y1] of the bands of the front [m].
    pub y_range: (Real, Real),
    /// Number of bands.
    pub bands: usize,
    /// A marked point belongs to the rupture zone only with at least `min_neighbours` other
    /// marked points within `neighbour_radius` [m] (isolated rattlers, e.g. grains rolling on
    /// the surface far ahead, are not the rupture line); 0 keeps every point.
    pub min_neighbours: usize,
    /// See `min_neighbours` (a few grain diameters) [m].
    pub neighbour_radius: Real,
    /// The front in a band is the point at this quantile of the x values of its points (1: the
    /// farthest; 0.9 leaves out the stray tenth ahead of a diffuse zone).
    pub front_quantile: Real,
}

/// The points with at least `min` other points within `radius` (O(n^2); n is the number of
/// marked pairs, small).
pub fn clustered(points: &[Vec2], min: usize, radius: Real) -> Vec<Vec2> {
    if min == 0 {
        return points.to_vec();
    }
    points
        .iter()
        .filter(|p| points.iter().filter(|q| (*q - *p).norm() <= radius).count() > min)
        .copied()
        .collect()
}

/// The rupture line between the reset sample `reset` (pebbles; `reset_points` its bodies'
/// material points) and the later material points `now`.
pub fn rupture_line(
    reset: &Grains,
    reset_points: &[Vec2],
    now: &[Vec2],
    search: &RuptureSearch,
) -> Result<RuptureLine> {
    if now.len() != reset_points.len() {
        return Err(RigError::invalid(
            "rupture.now",
            now.len(),
            format!("the {} bodies of the reset", reset_points.len()),
        ));
    }
    if search.bands == 0
        || search.y_range.1.partial_cmp(&search.y_range.0) != Some(std::cmp::Ordering::Greater)
    {
        return Err(RigError::invalid(
            "rupture.bands",
            format!(
                "{} bands over [{}, {}]",
                search.bands, search.y_range.0, search.y_range.1
            ),
            "at least one band over a non-empty range",
        ));
    }
    let gap = 1e-3 * reset.radius.iter().copied().fold(0.0, Real::max);
    let pairs = touching_body_pairs(reset, reset_points, gap);
    let marked = separated_pair_points(now, &pairs, search.threshold, search.min_y);
    let ahead: Vec<Vec2> = marked
        .iter()
        .copied()
        .filter(|p| p.x >= search.min_x)
        .collect();
    let ahead = clustered(&ahead, search.min_neighbours, search.neighbour_radius);
    let front = front_quantile_along_x(
        &ahead,
        search.y_range.0,
        search.y_range.1,
        search.bands,
        search.front_quantile,
    );
    let fit = fit_line(&front);
    Ok(RuptureLine { marked, front, fit })
}

/// The rupture line as the boundary of the moving zone: in each band the farthest body (in +x,
/// at or beyond `search.min_x`, at or above `search.min_y`) whose displacement ratio is at least
/// `limit` (e.g. 0.5: the thesis's PDR bins show the wedge the blade pushes), isolated bodies left
/// out as in [`rupture_line`]; the fitted line's angle is the rupture angle. `points` are the
/// bodies' material points (at the reset), `ratios` their total PDR.
pub fn moving_zone_boundary(
    points: &[Vec2],
    ratios: &[Real],
    limit: Real,
    search: &RuptureSearch,
) -> Result<RuptureLine> {
    if points.len() != ratios.len() {
        return Err(RigError::invalid(
            "rupture.ratios",
            ratios.len(),
            format!("one per body ({})", points.len()),
        ));
    }
    if search.bands == 0
        || search.y_range.1.partial_cmp(&search.y_range.0) != Some(std::cmp::Ordering::Greater)
    {
        return Err(RigError::invalid(
            "rupture.bands",
            format!(
                "{} bands over [{}, {}]",
                search.bands, search.y_range.0, search.y_range.1
            ),
            "at least one band over a non-empty range",
        ));
    }
    let marked: Vec<Vec2> = points
        .iter()
        .zip(ratios)
        .filter(|(p, r)| **r >= limit && p.x >= search.min_x && p.y >= search.min_y)
        .map(|(p, _)| *p)
        .collect();
    let kept = clustered(&marked, search.min_neighbours, search.neighbour_radius);
    let front = front_quantile_along_x(
        &kept,
        search.y_range.0,
        search.y_range.1,
        search.bands,
        search.front_quantile,
    );
    let fit = fit_line(&front);
    Ok(RuptureLine { marked, front, fit })
}

/// One cell of a velocity field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityCell {
    /// Cell centre [m].
    pub centre: Vec2,
    /// Mean velocity of the tracers in the cell [m/s] (zero without tracers).
    pub velocity: Vec2,
    /// Number of tracers in the cell (by their position at the start).
    pub tracers: usize,
}

/// The velocity field of tracer particles (every `tracer_every`-th body) from their displacement
/// between two samples `dt` apart (the mean velocity over the interval, as a PIV of tracer
/// particles measures it), averaged in an `nx` x `ny` grid over [lo, hi], row by row from the
/// bottom left.
pub fn velocity_field(
    before: &[Vec2],
    after: &[Vec2],
    dt: Real,
    tracer_every: usize,
    lo: Vec2,
    hi: Vec2,
    nx: usize,
    ny: usize,
) -> Result<Vec<VelocityCell>> {
    positive("velocity_field.dt", dt)?;
    if before.len() != after.len() {
        return Err(RigError::invalid(
            "velocity_field.after",
            after.len(),
            format!("the {} tracers of the first sample", before.len()),
        ));
    }
    if nx == 0 || ny == 0 || tracer_every == 0 || !(hi.x > lo.x && hi.y > lo.y) {
        return Err(RigError::invalid(
            "velocity_field.grid",
            format!("{nx} x {ny} cells, every {tracer_every}th tracer"),
            "a non-empty grid over a non-empty rectangle, tracer_every >= 1",
        ));
    }
    let (dx, dy) = ((hi.x - lo.x) / nx as Real, (hi.y - lo.y) / ny as Real);
    let mut sum = vec![Vec2::zeros(); nx * ny];
    let mut count = vec![0usize; nx * ny];
    for k in (0..before.len()).step_by(tracer_every) {
        let p = before[k];
        let (i, j) = (((p.x - lo.x) / dx).floor(), ((p.y - lo.y) / dy).floor());
        if i < 0.0 || j < 0.0 || i >= nx as Real || j >= ny as Real {
            continue;
        }
        let c = j as usize * nx + i as usize;
        sum[c] += (after[k] - p) / dt;
        count[c] += 1;
    }
    Ok((0..nx * ny)
        .map(|c| {
            let (i, j) = (c % nx, c / nx);
            VelocityCell {
                centre: lo + Vec2::new((i as Real + 0.5) * dx, (j as Real + 0.5) * dy),
                velocity: if count[c] > 0 {
                    sum[c] / count[c] as Real
                } else {
                    Vec2::zeros()
                },
                tracers: count[c],
            }
        })
        .collect())
}

/// One contact of a force-chain picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainContact {
    /// Centre of the first pebble [m].
    pub a: Vec2,
    /// Centre of the second pebble [m].
    pub b: Vec2,
    /// Normal force: the component of the contact force along the centre line [N] (positive in
    /// compression).
    pub normal_force: Real,
    /// Normal force over the mean of all contacts' (the line width of the picture).
    pub relative: Real,
}

/// Force chains: every contact (pebbles `pairs[k]`, force `force[k]` on the first pebble) with
/// its normal force, relative to the mean over all contacts; only those with a relative force of
/// at least `min_relative` are returned. Also returns the mean normal force [N].
pub fn force_chains(
    pos: &[Vec2],
    pairs: &[(u32, u32)],
    force: &[Vec2],
    min_relative: Real,
) -> Result<(Vec<ChainContact>, Real)> {
    if pairs.len() != force.len() {
        return Err(RigError::invalid(
            "force_chains.force",
            force.len(),
            format!("one per contact ({})", pairs.len()),
        ));
    }
    let mut all = Vec::with_capacity(pairs.len());
    for (k, &(i, j)) in pairs.iter().enumerate() {
        let (a, b) = (
            *pos.get(i as usize).ok_or_else(|| {
                RigError::invalid("force_chains.pairs", i, format!("a pebble < {}", pos.len()))
            })?,
            *pos.get(j as usize).ok_or_else(|| {
                RigError::invalid("force_chains.pairs", j, format!("a pebble < {}", pos.len()))
            })?,
        );
        let d = a - b;
        let l = d.norm();
        let fn_ = if l > 0.0 { force[k].dot(&d) / l } else { 0.0 };
        all.push(ChainContact {
            a,
            b,
            normal_force: fn_,
            relative: 0.0,
        });
    }
    let mean = if all.is_empty() {
        0.0
    } else {
        all.iter().map(|c| c.normal_force.abs()).sum::<Real>() / all.len() as Real
    };
    if mean > 0.0 {
        for c in &mut all {
            c.relative = c.normal_force.abs() / mean;
        }
    }
    all.retain(|c| c.relative >= min_relative);
    Ok((all, mean))
}

/// The flow regimes of the Shear Zone Theory (Sec. 6.3, Fig. 6.19).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShearZone {
    /// Undisturbed material ahead of and below the bucket.
    VirginMaterial,
    /// Inside the bucket, flowing towards the back relative to the bucket.
    InitialLaminarLayer,
    /// Above the tooth and lip: failing material entering the bucket.
    ActiveDigZone,
    /// Moving, predominantly in y (material ramping up over the layer).
    ActiveFlowZone,
    /// Inside the bucket and moving with it.
    DeadLoad,
    /// Moving but in none of the regimes above (e.g. pushed ahead of the back plate).
    Disturbed,
}

impl ShearZone {
    /// The regime's name (CSV and legends).
    pub fn name(self) -> &'static str {
        match self {
            ShearZone::VirginMaterial => "virgin material",
            ShearZone::InitialLaminarLayer => "initial laminar layer",
            ShearZone::ActiveDigZone => "active dig zone",
            ShearZone::ActiveFlowZone => "active flow zone",
            ShearZone::DeadLoad => "dead load",
            ShearZone::Disturbed => "disturbed",
        }
    }
    /// All regimes, in legend order.
    pub const ALL: [ShearZone; 6] = [
        ShearZone::VirginMaterial,
        ShearZone::InitialLaminarLayer,
        ShearZone::ActiveDigZone,
        ShearZone::ActiveFlowZone,
        ShearZone::DeadLoad,
        ShearZone::Disturbed,
    ];
}

/// The displacement-ratio limits of the regimes, after the PDR bands the thesis reads off
/// Fig. 6.23 (Active Dig Zone 0.40-0.65, laminar layer and flow zone 0.10-0.25).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearZoneLimits {
    /// Below this PDR a grain outside the bucket is virgin material (0.10).
    pub moving: Real,
    /// Inside the bucket, a displacement relative to the bucket below this fraction of the
    /// bucket's is "moving with it" (0.25).
    pub with_bucket: Real,
    /// From this PDR a grain above the tooth and lip is in the Active Dig Zone (0.40).
    pub digging: Real,
}

impl Default for ShearZoneLimits {
    fn default() -> Self {
        ShearZoneLimits {
            moving: 0.10,
            with_bucket: 0.25,
            digging: 0.40,
        }
    }
}

/// Classifies every body by its displacement between two samples (`before`, `after`: material
/// points) while the bucket moved by `bucket_displacement`, with the bucket at `after_geometry`
/// (its pose at the second sample):
/// * inside the bucket (At): moving with it (relative displacement below `with_bucket` of the
///   bucket's) -> dead load; else moving predominantly in y -> active flow zone; else (lagging
///   behind the bucket, i.e. flowing towards its back) -> initial laminar layer;
/// * outside: PDR below `moving` -> virgin material; above the tooth and lip (x' between the lip
///   and beyond the tooth tip by one inside height, y' above the tooth tip) with PDR of at least
///   `digging` -> active dig zone; moving predominantly in y -> active flow zone; else disturbed.
pub fn shear_zones(
    before: &[Vec2],
    after: &[Vec2],
    bucket_displacement: Vec2,
    after_geometry: &BucketGeometry,
    limits: &ShearZoneLimits,
) -> Result<Vec<ShearZone>> {
    let ratios = displacement_ratio_map(before, after, bucket_displacement)?;
    let g = after_geometry;
    let d_b = bucket_displacement.norm();
    let lip = g.lip();
    let tip = g.tooth_tip();
    let reach = tip.x + g.spec.height;
    Ok(ratios
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let local = g.local(after[k]);
            let d = after[k] - before[k];
            let inside = g
                .inner_interval(local.x)
                .is_some_and(|(y0, y1)| local.y >= y0 && local.y <= y1);
            if inside {
                let rel = d - bucket_displacement;
                if rel.norm() < limits.with_bucket * d_b {
                    ShearZone::DeadLoad
                } else if d.y.abs() > d.x.abs() {
                    ShearZone::ActiveFlowZone
                } else {
                    ShearZone::InitialLaminarLayer
                }
            } else if r.total < limits.moving {
                ShearZone::VirginMaterial
            } else if local.x >= lip.x
                && local.x <= reach
                && local.y >= tip.y
                && r.total >= limits.digging
            {
                ShearZone::ActiveDigZone
            } else if r.y.abs() > r.x.abs() {
                ShearZone::ActiveFlowZone
            } else {
                ShearZone::Disturbed
            }
        })
        .collect())
}

/// The Dead Load Rupture Line (Sec. 6.3, Fig. 6.19): the front of the dead load, the wedge of
/// material moving with the bucket at its back, against the material shearing over it.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadLoadLine {
    /// Dead-load bodies inside the bucket.
    pub bodies: usize,
    /// The front, bucket-local (x'y'): in each band of y' above the floor, the dead-load body at
    /// `quantile` of the band's x' (towards the tooth).
    pub front: Vec<Vec2>,
    /// Straight line fitted to the front (bucket-local).
    pub fit: Option<LineFit>,
    /// The line's angle to the bucket's bottom plate, measured inside the wedge (from the floor
    /// towards the back plate) [deg]: the thesis's 30-34 deg in DEM, 23-26 +/- 4 measured.
    pub angle_to_bottom_deg: Option<Real>,
}

/// The Dead Load Rupture Line of the regimes `zones` (one per body, as [`shear_zones`] gives
/// them) at the bodies' material points `points`, with the bucket at `geometry`: the dead-load
/// bodies' front in `bands` bands of y' from the floor (-Ri) to the highest dead-load body, at
/// `quantile` of each band's x'. No line (`fit` None) with fewer than `min_bodies` dead-load
/// bodies or fewer than three bands holding one: a dead load of a few grains has no front.
pub fn dead_load_line(
    points: &[Vec2],
    zones: &[ShearZone],
    geometry: &BucketGeometry,
    bands: usize,
    quantile: Real,
    min_bodies: usize,
) -> Result<DeadLoadLine> {
    if zones.len() != points.len() {
        return Err(RigError::invalid(
            "dead_load.zones",
            zones.len(),
            format!("one per body ({})", points.len()),
        ));
    }
    if bands == 0 || !(0.0..=1.0).contains(&quantile) {
        return Err(RigError::invalid(
            "dead_load.bands",
            format!("{bands} bands at quantile {quantile}"),
            "at least one band and 0 <= quantile <= 1",
        ));
    }
    let local: Vec<Vec2> = points
        .iter()
        .zip(zones)
        .filter(|(_, z)| **z == ShearZone::DeadLoad)
        .map(|(p, _)| geometry.local(*p))
        .collect();
    let floor = -geometry.spec.inner_radius;
    let top = local.iter().map(|p| p.y).fold(floor, Real::max);
    let front = if local.len() >= min_bodies && top > floor {
        // The top band's upper edge just above the highest body, so that it is counted.
        front_quantile_along_x(&local, floor, top + 1e-9 * (top - floor), bands, quantile)
    } else {
        Vec::new()
    };
    let fit = if front.len() >= 3 {
        fit_line(&front)
    } else {
        None
    };
    // `fit_line`'s angle is to +x' (towards the tooth) in (-90, 90]; the wedge lies behind the
    // front, so the angle inside it is measured from -x'.
    let angle_to_bottom_deg = fit.map(|f| {
        if f.angle_deg <= 0.0 {
            -f.angle_deg
        } else {
            180.0 - f.angle_deg
        }
    });
    Ok(DeadLoadLine {
        bodies: local.len(),
        front,
        fit,
        angle_to_bottom_deg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BucketSpec;

    fn lattice(nx: usize, ny: usize, r: Real) -> Grains {
        let mut pos = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                pos.push(Vec2::new((2 * i + 1) as Real * r, (2 * j + 1) as Real * r));
            }
        }
        let n = pos.len();
        Grains::new(pos, vec![r; n], (0..n as u32).collect()).unwrap()
    }

    #[test]
    fn grains_check_their_arrays_and_clump_points_are_area_centroids() {
        assert!(Grains::new(vec![Vec2::zeros()], vec![], vec![0]).is_err());
        assert!(Grains::new(vec![Vec2::zeros(); 2], vec![1.0; 2], vec![0, 2]).is_err());
        assert!(Grains::new(vec![Vec2::zeros()], vec![0.0], vec![0]).is_err());
        // A clump of radii 2 and 1 at x = 0 and 3: centroid at 3 * 1 / 5 = 0.6.
        let g = Grains::new(
            vec![
                Vec2::new(0.0, 1.0),
                Vec2::new(3.0, 1.0),
                Vec2::new(9.0, 9.0),
            ],
            vec![2.0, 1.0, 0.5],
            vec![0, 0, 1],
        )
        .unwrap();
        assert_eq!(g.bodies(), 2);
        let p = g.body_points();
        assert!((p[0] - Vec2::new(0.6, 1.0)).norm() < 1e-15);
        assert_eq!(p[1], Vec2::new(9.0, 9.0));
    }

    #[test]
    fn displacement_ratios_total_and_y() {
        let before = vec![Vec2::zeros(), Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0)];
        // The tool moves 10 mm in x; the grains 10 mm at 45 deg, 3 mm up, nothing.
        let after = vec![
            Vec2::new(0.01 / 2f64.sqrt(), 0.01 / 2f64.sqrt()),
            Vec2::new(1.0, 0.003),
            Vec2::new(2.0, 0.0),
        ];
        let m = displacement_ratio_map(&before, &after, Vec2::new(0.01, 0.0)).unwrap();
        assert!((m[0].total - 1.0).abs() < 1e-12 && (m[0].y - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((m[1].total - 0.3).abs() < 1e-12 && (m[1].y - 0.3).abs() < 1e-12);
        assert!(m[1].x.abs() < 1e-12);
        assert_eq!(m[2].total, 0.0);
        assert!(displacement_ratio_map(&before, &after, Vec2::zeros()).is_err());
        assert!(displacement_ratio_map(&before, &after[1..], Vec2::new(1.0, 0.0)).is_err());
    }

    #[test]
    fn rupture_line_of_a_wedge_sliding_at_40_deg() {
        // A square lattice ahead of a blade at x = 0; the wedge above the line through
        // (0, 0.02) at 40 deg slides 0.5 r along it: the 2 % rule marks the line, the front
        // fitted through it has the angle of the line.
        let r = 0.003;
        let g = lattice(80, 50, r);
        let p0 = g.body_points();
        let theta = 40f64.to_radians();
        let t = Vec2::new(theta.cos(), theta.sin());
        let base = Vec2::new(0.0, 0.02);
        let now: Vec<Vec2> = p0
            .iter()
            .map(|p| {
                if (p - base).y > theta.tan() * (p - base).x {
                    p + 0.5 * r * t
                } else {
                    *p
                }
            })
            .collect();
        let search = RuptureSearch {
            threshold: 0.02,
            min_y: 0.02,
            min_x: 0.0,
            y_range: (0.025, 0.28),
            bands: 25,
            min_neighbours: 2,
            neighbour_radius: 4.0 * r,
            front_quantile: 1.0,
        };
        let line = rupture_line(&g, &p0, &now, &search).unwrap();
        let fit = line.fit.unwrap();
        assert!((fit.angle_deg - 40.0).abs() < 1.0, "{}", fit.angle_deg);
        // The 0.9 quantile front of the same marks: the band's marks lie along the line, so the
        // front moves a little inside it and keeps its angle (measured: 40.07 deg, as the max).
        let q = RuptureSearch {
            front_quantile: 0.9,
            ..search
        };
        let fit_q = rupture_line(&g, &p0, &now, &q).unwrap().fit.unwrap();
        assert!((fit_q.angle_deg - 40.0).abs() < 1.0, "{}", fit_q.angle_deg);
        assert!(line.front.len() >= 20, "{}", line.front.len());
        // An isolated separated pair far ahead (a rattler on the surface) does not move the line.
        let mut rattled = now.clone();
        let far = p0
            .iter()
            .position(|p| (p - Vec2::new(0.45, 0.25)).norm() < 2.0 * r)
            .unwrap();
        rattled[far] += Vec2::new(0.0, 0.3 * r);
        let with = rupture_line(&g, &p0, &rattled, &search).unwrap();
        assert!(with.marked.len() > line.marked.len());
        assert_eq!(with.front, line.front);
        assert_eq!(
            clustered(&[Vec2::zeros(), Vec2::new(1.0, 0.0)], 1, 0.5).len(),
            0
        );
        assert_eq!(
            clustered(&[Vec2::zeros(), Vec2::new(1.0, 0.0)], 0, 0.5).len(),
            2
        );
        // The same wedge by its moving zone: ratio 1 above the line, 0 below.
        let ratios: Vec<Real> = p0
            .iter()
            .zip(&now)
            .map(|(a, b)| (b - a).norm() / (0.5 * r))
            .collect();
        let zone = moving_zone_boundary(&p0, &ratios, 0.5, &search).unwrap();
        let f = zone.fit.unwrap();
        assert!((f.angle_deg - 40.0).abs() < 1.5, "{}", f.angle_deg);
        assert!(moving_zone_boundary(&p0, &ratios[1..], 0.5, &search).is_err());
        // Nothing moves: nothing marked, no line.
        let still = rupture_line(&g, &p0, &p0, &search).unwrap();
        assert!(still.marked.is_empty() && still.fit.is_none());
        assert!(rupture_line(&g, &p0, &now[1..], &search).is_err());
    }

    #[test]
    fn velocity_field_of_a_rigid_rotation_and_a_uniform_flow() {
        let g = lattice(20, 20, 0.005);
        let p0 = g.body_points();
        // Uniform flow (0.02, -0.01) m/s for 0.5 s: every cell reads it exactly.
        let v = Vec2::new(0.02, -0.01);
        let p1: Vec<Vec2> = p0.iter().map(|p| p + 0.5 * v).collect();
        let f = velocity_field(&p0, &p1, 0.5, 1, Vec2::zeros(), Vec2::new(0.2, 0.2), 4, 4).unwrap();
        assert_eq!(f.len(), 16);
        assert!(f
            .iter()
            .all(|c| c.tracers == 25 && (c.velocity - v).norm() < 1e-12));
        assert!((f[5].centre - Vec2::new(0.075, 0.075)).norm() < 1e-15);
        // Every 4th body as a tracer: a quarter of the counts.
        let f4 =
            velocity_field(&p0, &p1, 0.5, 4, Vec2::zeros(), Vec2::new(0.2, 0.2), 4, 4).unwrap();
        assert_eq!(f4.iter().map(|c| c.tracers).sum::<usize>(), 100);
        // A small rigid rotation omega about the centre: the cell mean is omega x (cell mean - c).
        let (c, w, dt): (Vec2, Real, Real) = (Vec2::new(0.1, 0.1), 0.01, 0.1);
        let p1: Vec<Vec2> = p0
            .iter()
            .map(|p| {
                let d = p - c;
                let a = w * dt;
                c + Vec2::new(a.cos() * d.x - a.sin() * d.y, a.sin() * d.x + a.cos() * d.y)
            })
            .collect();
        let f = velocity_field(&p0, &p1, dt, 1, Vec2::zeros(), Vec2::new(0.2, 0.2), 2, 2).unwrap();
        // Lower left cell: mean position (0.05, 0.05): v = w (-(y - c), x - c) = (5e-4, -5e-4),
        // plus the chord's second-order term -(w dt)^2 / 2 (p - c) / dt = 2.5e-7 per component.
        let exact = Vec2::new(5e-4, -5e-4) + 0.5 * (w * dt).powi(2) * Vec2::new(0.05, 0.05) / dt;
        assert!((f[0].velocity - exact).norm() < 1e-9, "{:?}", f[0].velocity);
        assert!(
            velocity_field(&p0, &p1, 0.0, 1, Vec2::zeros(), Vec2::new(0.2, 0.2), 2, 2).is_err()
        );
    }

    #[test]
    fn force_chains_normal_components_and_threshold() {
        let pos = vec![Vec2::zeros(), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        // Contact 0-1 along x: force on 0 of (-3, 4) -> normal -(-3) = 3 (compression pushes 0
        // away from 1, i.e. -x: F . (p0 - p1)/|..| = 3). Contact 0-2 along y: (0, -1) -> 1.
        let pairs = vec![(0, 1), (0, 2)];
        let force = vec![Vec2::new(-3.0, 4.0), Vec2::new(0.0, -1.0)];
        let (all, mean) = force_chains(&pos, &pairs, &force, 0.0).unwrap();
        assert!((all[0].normal_force - 3.0).abs() < 1e-15);
        assert!((all[1].normal_force - 1.0).abs() < 1e-15);
        assert!((mean - 2.0).abs() < 1e-15);
        assert!((all[0].relative - 1.5).abs() < 1e-15);
        let (strong, _) = force_chains(&pos, &pairs, &force, 1.0).unwrap();
        assert_eq!(strong.len(), 1);
        assert!(force_chains(&pos, &pairs, &force[..1], 0.0).is_err());
        assert!(force_chains(&pos, &[(0, 7)], &force[..1], 0.0).is_err());
    }

    #[test]
    fn shear_zone_regimes_of_constructed_motions() {
        let g0 = BucketSpec::default().geometry(Vec2::new(0.3, 0.3));
        let d = Vec2::new(0.1, -0.01);
        let g1 = g0.at_body_position(g0.world(g0.spec.transducer_point) + d);
        // Points given where they end up (local coordinates of the moved bucket) and how they
        // moved.
        let cases = [
            (Vec2::new(0.0, -0.03), d, ShearZone::DeadLoad),
            (
                Vec2::new(0.0, -0.03),
                d - Vec2::new(0.05, 0.0),
                ShearZone::InitialLaminarLayer,
            ),
            (
                Vec2::new(0.0, 0.1),
                Vec2::new(0.0, 0.04),
                ShearZone::ActiveFlowZone,
            ),
            (
                Vec2::new(0.5, -0.2),
                Vec2::new(0.002, 0.0),
                ShearZone::VirginMaterial,
            ),
            (
                Vec2::new(0.2, 0.0),
                Vec2::new(0.03, 0.03),
                ShearZone::ActiveDigZone,
            ),
            (
                Vec2::new(0.5, 0.0),
                Vec2::new(0.0, 0.03),
                ShearZone::ActiveFlowZone,
            ),
            (
                Vec2::new(-0.2, 0.0),
                Vec2::new(0.05, 0.0),
                ShearZone::Disturbed,
            ),
        ];
        let after: Vec<Vec2> = cases.iter().map(|c| g1.world(c.0)).collect();
        let before: Vec<Vec2> = cases.iter().zip(&after).map(|(c, a)| a - c.1).collect();
        let z = shear_zones(&before, &after, d, &g1, &ShearZoneLimits::default()).unwrap();
        for (k, c) in cases.iter().enumerate() {
            assert_eq!(z[k], c.2, "case {k}");
        }
        assert_eq!(ShearZone::ALL.len(), 6);
        assert_eq!(ShearZone::DeadLoad.name(), "dead load");
    }

    #[test]
    fn dead_load_line_recovers_the_wedge_angle() {
        // A lattice of bodies inside the bucket (2 mm spacing), the dead load the wedge behind a
        // line rising from the floor at x'0 towards the back at 32 deg; the rest flowing over it.
        let g = BucketSpec::default().geometry(Vec2::new(0.4, 0.3));
        let ri = g.spec.inner_radius;
        let (x0, theta) = (0.08, 32.0_f64.to_radians());
        let (mut points, mut zones) = (Vec::new(), Vec::new());
        for i in 0..110 {
            for j in 0..110 {
                let local = Vec2::new(-ri + 1e-3 + 2e-3 * i as Real, -ri + 1e-3 + 2e-3 * j as Real);
                let Some((lo, hi)) = g.inner_interval(local.x) else {
                    continue;
                };
                if local.y < lo || local.y > hi {
                    continue;
                }
                points.push(g.world(local));
                let behind = local.x < x0 - (local.y + ri) / theta.tan();
                zones.push(if behind {
                    ShearZone::DeadLoad
                } else {
                    ShearZone::ActiveFlowZone
                });
            }
        }
        let line = dead_load_line(&points, &zones, &g, 10, 1.0, 20).unwrap();
        assert_eq!(
            line.bodies,
            zones.iter().filter(|z| **z == ShearZone::DeadLoad).count()
        );
        assert_eq!(line.front.len(), 10);
        // The lattice's 2 mm steps over a front ~60 mm high: within 1 deg.
        let a = line.angle_to_bottom_deg.unwrap();
        assert!((a - 32.0).abs() < 1.0, "{a}");
        // Mirrored (the front rising towards the tooth): the angle inside the wedge is obtuse.
        let ahead: Vec<ShearZone> = points
            .iter()
            .map(|p| {
                let l = g.local(*p);
                if l.x > x0 + (l.y + ri) / theta.tan() {
                    ShearZone::DeadLoad
                } else {
                    ShearZone::Disturbed
                }
            })
            .collect();
        let a = dead_load_line(&points, &ahead, &g, 10, 0.0, 20)
            .unwrap()
            .angle_to_bottom_deg
            .unwrap();
        assert!((a - 148.0).abs() < 1.0, "{a}");
        // A dead load of fewer bodies than asked for has no line; bad arguments are errors.
        let few = dead_load_line(&points, &zones, &g, 10, 1.0, zones.len()).unwrap();
        assert!(few.front.is_empty() && few.fit.is_none() && few.angle_to_bottom_deg.is_none());
        assert!(dead_load_line(&points, &zones[1..], &g, 10, 1.0, 20).is_err());
        assert!(dead_load_line(&points, &zones, &g, 0, 1.0, 20).is_err());
        assert!(dead_load_line(&points, &zones, &g, 10, 1.5, 20).is_err());
    }
}
