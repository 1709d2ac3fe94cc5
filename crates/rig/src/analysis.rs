//! The analyses of Ch. 5 and 6 as functions on states and series: draft energy, energy shares,
//! the compressibility factor psi (Eq. 5.3), particle displacement ratios (PDR), the
//! relative-displacement rupture line and its angle, the bucket velocity ratio (BVR) and the
//! total and reduced fill percentages (Fig. 6.24). The force application point on the tools is
//! [`crate::geometry::BladeGeometry::application_distance`] and
//! [`crate::geometry::BucketGeometry::application_points`].

use crate::error::{positive, Result, RigError};
use crate::geometry::BucketGeometry;
use granular_core::energy::EnergyLedger;
use granular_core::math::{Real, Vec2};
use granular_core::state::State;
use std::collections::HashMap;

/// Area under a force-displacement curve by the trapezoid rule [J] (the draft or engaging
/// energy). The displacements need not be uniform or monotonic (work is path integral).
pub fn draft_energy(displacement: &[Real], force: &[Real]) -> Result<Real> {
    if displacement.len() != force.len() {
        return Err(RigError::invalid(
            "draft_energy.force",
            force.len(),
            format!("as many samples as displacements ({})", displacement.len()),
        ));
    }
    Ok(displacement
        .windows(2)
        .zip(force.windows(2))
        .map(|(x, f)| 0.5 * (f[0] + f[1]) * (x[1] - x[0]))
        .sum())
}

/// Energies as fractions of the total boundary work Ew (Sec. 5.3, Table 6.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyShares {
    /// Total boundary work Ew [J].
    pub boundary: Real,
    /// Body work (potential energy gained) / Ew.
    pub body: Real,
    /// Strain energy / Ew.
    pub strain: Real,
    /// Kinetic energy / Ew.
    pub kinetic: Real,
    /// Frictional work / Ew.
    pub friction: Real,
    /// Particle-particle friction / Ew.
    pub friction_particle_particle: Real,
    /// Particle-wall friction / Ew.
    pub friction_particle_wall: Real,
    /// Damping work / Ew.
    pub damping: Real,
    /// Energy carried away by removed bodies / Ew (the constant-depth mode).
    pub removed: Real,
    /// Ledger residual / Ew.
    pub residual: Real,
    /// Initial strain + kinetic energy / Ew.
    pub initial: Real,
}

impl EnergyShares {
    /// The shares of a ledger (None if no boundary work was done).
    pub fn of(e: &EnergyLedger) -> Option<EnergyShares> {
        let w = e.boundary_total();
        (w != 0.0).then(|| EnergyShares {
            boundary: w,
            body: e.body / w,
            strain: e.strain() / w,
            kinetic: e.kinetic() / w,
            friction: e.friction() / w,
            friction_particle_particle: e.friction_particle_particle / w,
            friction_particle_wall: e.friction_particle_wall / w,
            damping: e.damping() / w,
            removed: e.removed / w,
            residual: e.residual() / w,
            initial: e.initial / w,
        })
    }
}

/// The running totals of the energy ledger at one moment [J] (the `energy.*` columns of a run's
/// series).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyTotals {
    /// Boundary work of all wall bodies.
    pub boundary: Real,
    /// Work of the applied body loads (the side-panel friction; negative: dissipated).
    pub applied: Real,
    /// Body work (potential energy gained).
    pub body: Real,
    /// Strain energy.
    pub strain: Real,
    /// Kinetic energy.
    pub kinetic: Real,
    /// Frictional work, all contacts.
    pub friction: Real,
    /// Frictional work at particle-wall contacts.
    pub friction_particle_wall: Real,
    /// Damping work.
    pub damping: Real,
    /// Energy carried away by removed bodies (the constant-depth mode).
    pub removed: Real,
    /// Strain energy set free by broken bonds.
    pub bond_breakage: Real,
    /// Ledger residual.
    pub residual: Real,
}

/// Where the work done between two moments went, as fractions of the input work: the boundary
/// work plus the applied loads' work (`applied` <= 0: the side panels take energy out, which is
/// why it is counted with the input). The shares body + strain + kinetic + friction + damping +
/// removed + bond breakage + residual sum to 1 for a ledger with `residual = boundary +
/// applied + initial - (the rest)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyRatios {
    /// Boundary work done in the interval [J] (the tool's draft energy for a single tool).
    pub boundary: Real,
    /// Work of the applied loads in the interval [J].
    pub applied: Real,
    /// Input work W = boundary + applied [J].
    pub input: Real,
    /// Body work / W.
    pub body: Real,
    /// Change of strain energy / W.
    pub strain: Real,
    /// Change of kinetic energy / W.
    pub kinetic: Real,
    /// Friction / W.
    pub friction: Real,
    /// Particle-wall friction / W (the tool-material friction).
    pub friction_particle_wall: Real,
    /// Particle-wall share of all friction.
    pub wall_share_of_friction: Real,
    /// Damping / W.
    pub damping: Real,
    /// Energy carried away by removed bodies / W.
    pub removed: Real,
    /// Strain energy set free by broken bonds / W.
    pub bond_breakage: Real,
    /// Residual / W.
    pub residual: Real,
}

impl EnergyRatios {
    /// Sum of the shares that close the ledger (1 up to rounding).
    pub fn sum(&self) -> Real {
        self.body
            + self.strain
            + self.kinetic
            + self.friction
            + self.damping
            + self.removed
            + self.bond_breakage
            + self.residual
    }
}

/// The energy ratios of the interval from `start` to `end` (None if no input work was done).
pub fn energy_ratios(start: &EnergyTotals, end: &EnergyTotals) -> Option<EnergyRatios> {
    let d = |f: fn(&EnergyTotals) -> Real| f(end) - f(start);
    let boundary = d(|e| e.boundary);
    let applied = d(|e| e.applied);
    let w = boundary + applied;
    let friction = d(|e| e.friction);
    let fpw = d(|e| e.friction_particle_wall);
    (w != 0.0 && w.is_finite()).then(|| EnergyRatios {
        boundary,
        applied,
        input: w,
        body: d(|e| e.body) / w,
        strain: d(|e| e.strain) / w,
        kinetic: d(|e| e.kinetic) / w,
        friction: friction / w,
        friction_particle_wall: fpw / w,
        wall_share_of_friction: if friction != 0.0 { fpw / friction } else { 0.0 },
        damping: d(|e| e.damping) / w,
        removed: d(|e| e.removed) / w,
        bond_breakage: d(|e| e.bond_breakage) / w,
        residual: d(|e| e.residual) / w,
    })
}

/// Compressibility factor psi (Eq. 5.3) from the surface profiles over [x0, x1] before the
/// tool moved (`before`: its mean height is the initial surface) and after it moved by
/// `displacement` at immersed depth `depth`: psi = 1 - A1 / (x h), A1 the area of `after` above
/// the initial surface. Returns (psi, A1, initial surface height).
pub fn compressibility_of_profiles(
    before: &[Option<Real>],
    after: &[Option<Real>],
    x0: Real,
    x1: Real,
    displacement: Real,
    depth: Real,
) -> Result<(Real, Real, Real)> {
    let level = mean_height(before).ok_or_else(|| {
        RigError::invalid("compressibility.before", "no grains", "a surface profile")
    })?;
    let a1 = heave_area(after, x0, x1, level);
    Ok((compressibility_factor(a1, displacement, depth)?, a1, level))
}

/// The free-surface profile of plain pebble arrays (see [`surface_profile`]).
pub fn surface_profile_of(
    grains: &crate::fields::Grains,
    x0: Real,
    x1: Real,
    bins: usize,
) -> Vec<Option<Real>> {
    profile_of(&grains.pos, &grains.radius, x0, x1, bins)
}

/// The x and y shares of one wall body's boundary work (Sec. 6: 85 % / 15 % for the bucket).
pub fn boundary_split(e: &EnergyLedger, body: usize) -> Option<(Real, Real)> {
    let b = e.boundary.get(body)?;
    let w = b[0] + b[1];
    (w != 0.0).then(|| (b[0] / w, b[1] / w))
}

/// The free-surface profile: at the centre of each of `bins` equal bins over [x0, x1], the
/// highest point of any disk above that x (None where no disk covers it).
pub fn surface_profile(state: &State, x0: Real, x1: Real, bins: usize) -> Vec<Option<Real>> {
    let p = &state.particles.pebbles;
    profile_of(&p.pos, &p.radius, x0, x1, bins)
}

fn profile_of(pos: &[Vec2], radius: &[Real], x0: Real, x1: Real, bins: usize) -> Vec<Option<Real>> {
    let dx = (x1 - x0) / bins as Real;
    let mut out = vec![None::<Real>; bins];
    for k in 0..pos.len() {
        let (c, r) = (pos[k], radius[k]);
        let lo = (((c.x - r - x0) / dx - 0.5).ceil().max(0.0)) as usize;
        let hi = (((c.x + r - x0) / dx - 0.5).floor()).min(bins as Real - 1.0);
        if hi < 0.0 {
            continue;
        }
        for b in lo..=hi as usize {
            let x = x0 + (b as Real + 0.5) * dx;
            let h = r * r - (x - c.x) * (x - c.x);
            if h >= 0.0 {
                let top = c.y + h.sqrt();
                out[b] = Some(out[b].map_or(top, |t: Real| t.max(top)));
            }
        }
    }
    out
}

/// Mean height of the covered bins of a profile.
pub fn mean_height(profile: &[Option<Real>]) -> Option<Real> {
    let v: Vec<Real> = profile.iter().flatten().copied().collect();
    (!v.is_empty()).then(|| v.iter().sum::<Real>() / v.len() as Real)
}

/// Area of the outline above `level` (A1 of Eq. 5.3) from a profile over [x0, x1] [m^2].
pub fn heave_area(profile: &[Option<Real>], x0: Real, x1: Real, level: Real) -> Real {
    let dx = (x1 - x0) / profile.len() as Real;
    profile
        .iter()
        .flatten()
        .map(|y| (y - level).max(0.0) * dx)
        .sum()
}

/// Compressibility factor psi (Eq. 5.3): the fraction of the area displaced by the blade,
/// Ad = x h (blade displacement x, immersed depth h), that does not reappear as the area A1
/// heaved above the initial surface: psi = (Ad - A1) / Ad = 1 - A1 / (x h).
pub fn compressibility_factor(heave_area: Real, displacement: Real, depth: Real) -> Result<Real> {
    positive("compressibility.displacement", displacement)?;
    positive("compressibility.depth", depth)?;
    Ok(1.0 - heave_area / (displacement * depth))
}

/// Positions of all bodies and of a tool's reference point at a reset of the displacements.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Body centres [m], by body index.
    pub pos: Vec<Vec2>,
    /// The tool's reference point [m].
    pub tool: Vec2,
}

impl Snapshot {
    /// Takes a snapshot of `state` for wall body `tool`.
    pub fn take(state: &State, tool: usize) -> Snapshot {
        Snapshot {
            pos: state.particles.bodies.pos.clone(),
            tool: state.walls.bodies[tool].pos,
        }
    }
}

/// The PDR class limits of the blade analysis (Sec. 5.4): 1.0, 0.8, 0.5, 0.25, 0.1, 0.05.
pub const PDR_LIMITS: [Real; 6] = [1.0, 0.8, 0.5, 0.25, 0.1, 0.05];

/// Particle displacement ratios |particle displacement| / |tool displacement| since `reset`.
pub fn displacement_ratios(reset: &Snapshot, state: &State, tool: usize) -> Result<Vec<Real>> {
    let b = &state.particles.bodies;
    if b.len() != reset.pos.len() {
        return Err(RigError::invalid(
            "pdr.bodies",
            b.len(),
            format!("the {} bodies of the reset", reset.pos.len()),
        ));
    }
    let d_tool = (state.walls.bodies[tool].pos - reset.tool).norm();
    positive("pdr.tool_displacement", d_tool)?;
    Ok((0..b.len())
        .map(|k| (b.pos[k] - reset.pos[k]).norm() / d_tool)
        .collect())
}

/// The class of a ratio for descending `limits`: 0 for `r >= limits[0]`, k for
/// `limits[k] <= r < limits[k - 1]`, `limits.len()` below the last limit.
pub fn pdr_class(ratio: Real, limits: &[Real]) -> usize {
    limits
        .iter()
        .position(|&l| ratio >= l)
        .unwrap_or(limits.len())
}

/// Counts per class ([`pdr_class`]).
pub fn pdr_histogram(ratios: &[Real], limits: &[Real]) -> Vec<usize> {
    let mut h = vec![0; limits.len() + 1];
    for &r in ratios {
        h[pdr_class(r, limits)] += 1;
    }
    h
}

/// A pair of bodies that touched at the reset, with their centre distance then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchingPair {
    /// First body.
    pub a: usize,
    /// Second body.
    pub b: usize,
    /// Centre distance at the reset [m].
    pub distance: Real,
}

/// The pairs of bodies with pebbles closer than r_i + r_j + `gap` (touching at the reset).
pub fn touching_pairs(state: &State, gap: Real) -> Vec<TouchingPair> {
    let p = &state.particles.pebbles;
    let b = &state.particles.bodies;
    let r_max = p.radius.iter().copied().fold(0.0, Real::max);
    let cell = (2.0 * r_max + gap).max(1e-12);
    let key = |v: Vec2| ((v.x / cell).floor() as i64, (v.y / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for k in 0..p.len() {
        grid.entry(key(p.pos[k])).or_default().push(k);
    }
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for i in 0..p.len() {
        let (kx, ky) = key(p.pos[i]);
        for x in kx - 1..=kx + 1 {
            for y in ky - 1..=ky + 1 {
                for &j in grid.get(&(x, y)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    let (bi, bj) = (p.body[i] as usize, p.body[j] as usize);
                    if bi < bj && (p.pos[i] - p.pos[j]).norm() < p.radius[i] + p.radius[j] + gap {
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
        .map(|(a, c)| TouchingPair {
            a,
            b: c,
            distance: (b.pos[a] - b.pos[c]).norm(),
        })
        .collect()
}

/// The midpoints (now) of the pairs whose centre distance grew by at least `threshold` (the
/// thesis: 2 %) since the reset: the points that mark the rupture zone (Sec. 5.4). Pairs with a
/// body below `min_y` are left out (the thesis ignores the particles below the blade's lower
/// edge; pass `Real::NEG_INFINITY` to keep all).
pub fn separated_pairs(
    state: &State,
    pairs: &[TouchingPair],
    threshold: Real,
    min_y: Real,
) -> Vec<Vec2> {
    let b = &state.particles.bodies;
    pairs
        .iter()
        .filter(|q| b.pos[q.a].y >= min_y && b.pos[q.b].y >= min_y)
        .filter(|q| (b.pos[q.a] - b.pos[q.b]).norm() >= (1.0 + threshold) * q.distance)
        .map(|q| 0.5 * (b.pos[q.a] + b.pos[q.b]))
        .collect()
}

/// The front of a set of points along +x: in each of `bins` horizontal bands over [y0, y1], the
/// point farthest in +x (the rupture line ahead of a tool moving in +x).
pub fn front_along_x(points: &[Vec2], y0: Real, y1: Real, bins: usize) -> Vec<Vec2> {
    front_quantile_along_x(points, y0, y1, bins, 1.0)
}

/// As [`front_along_x`], but in each band the point at the `quantile` of the band's x values
/// (1: the farthest; 0.9 leaves the farthest tenth out, the stray marks ahead of a diffuse
/// front). The quantile (clamped to [0, 1]; callers validate it) is taken by rank: the point of
/// rank round(quantile (n - 1)); of points with equal x, the first in input order.
pub fn front_quantile_along_x(
    points: &[Vec2],
    y0: Real,
    y1: Real,
    bins: usize,
    quantile: Real,
) -> Vec<Vec2> {
    let dy = (y1 - y0) / bins as Real;
    let mut bands: Vec<Vec<Vec2>> = vec![Vec::new(); bins];
    for p in points {
        let k = ((p.y - y0) / dy).floor();
        if k >= 0.0 && k < bins as Real {
            bands[k as usize].push(*p);
        }
    }
    bands
        .into_iter()
        .filter(|b| !b.is_empty())
        .map(|b| {
            let mut xs: Vec<Real> = b.iter().map(|p| p.x).collect();
            xs.sort_by(|a, c| a.total_cmp(c));
            let rank = (quantile.clamp(0.0, 1.0) * (xs.len() - 1) as Real).round() as usize;
            // Of points with equal x, the first in input order.
            *b.iter()
                .find(|p| p.x == xs[rank])
                .expect("a point of the band")
        })
        .collect()
}

/// A straight line fitted to points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Centroid of the points.
    pub point: Vec2,
    /// Unit direction (x >= 0).
    pub direction: Vec2,
    /// Angle of the line to the +x axis in (-90, 90] deg.
    pub angle_deg: Real,
    /// Root-mean-square distance of the points from the line [m].
    pub rms: Real,
}

/// Total-least-squares line through the points (the principal axis); None for fewer than two
/// distinct points.
pub fn fit_line(points: &[Vec2]) -> Option<LineFit> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as Real;
    let c = points.iter().fold(Vec2::zeros(), |a, p| a + p) / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    if sxx + syy == 0.0 {
        return None;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut dir = Vec2::new(theta.cos(), theta.sin());
    if dir.x < 0.0 || (dir.x == 0.0 && dir.y < 0.0) {
        dir = -dir;
    }
    let normal = Vec2::new(-dir.y, dir.x);
    let rms = (points
        .iter()
        .map(|p| (p - c).dot(&normal).powi(2))
        .sum::<Real>()
        / n)
        .sqrt();
    let mut angle = dir.y.atan2(dir.x).to_degrees();
    if angle <= -90.0 {
        angle += 180.0;
    }
    Some(LineFit {
        point: c,
        direction: dir,
        angle_deg: angle,
        rms,
    })
}

/// The BVR window of the thesis: fitted between 100 and 700 mm of x displacement.
pub const BVR_WINDOW: (Real, Real) = (0.1, 0.7);

/// Bucket velocity ratio BVR = -(dy)/(dx): minus the least-squares slope of the bucket's y
/// displacement against its x displacement over the samples with x in [from, to].
pub fn bucket_velocity_ratio(x: &[Real], y: &[Real], from: Real, to: Real) -> Result<Real> {
    if x.len() != y.len() {
        return Err(RigError::invalid(
            "bvr.y",
            y.len(),
            format!("{} samples", x.len()),
        ));
    }
    let pts: Vec<(Real, Real)> = x
        .iter()
        .zip(y)
        .filter(|(a, _)| **a >= from && **a <= to)
        .map(|(a, b)| (*a, *b))
        .collect();
    if pts.len() < 2 {
        return Err(RigError::invalid(
            "bvr.samples",
            pts.len(),
            format!("at least 2 samples with x in [{from}, {to}]"),
        ));
    }
    let n = pts.len() as Real;
    let mx = pts.iter().map(|p| p.0).sum::<Real>() / n;
    let my = pts.iter().map(|p| p.1).sum::<Real>() / n;
    let sxx: Real = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: Real = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx == 0.0 {
        return Err(RigError::invalid(
            "bvr.x",
            "constant",
            "x samples that vary",
        ));
    }
    Ok(-sxy / sxx)
}

/// Fill of the bucket (Sec. 6.4, Fig. 6.24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fill {
    /// At: inside area of the modelled bucket [m^2].
    pub inner_area: Real,
    /// Ar: repose-limited area [m^2].
    pub reduced_area: Real,
    /// Solid area of the grains inside At [m^2].
    pub solid_area: Real,
    /// Solid area of the grains inside Ar [m^2].
    pub reduced_solid_area: Real,
    /// Total fill: bulk area inside At (solid area / solid fraction) over At [%].
    pub total_percent: Real,
    /// Reduced fill: bulk area inside Ar over At [%] (what stays on disengagement).
    pub reduced_percent: Real,
}

/// The bucket fill of `state` for the bucket `geom` (at its current pose), rig tilt `beta` and
/// repose angle `repose` [rad]; grains count by their exact area inside (a clump's pebbles scaled
/// to the clump's area), bulk area = solid area / `solid_fraction` (1 - porosity of the bed, so
/// that a bucket filled at the bed's density is 100 %).
pub fn bucket_fill(
    state: &State,
    geom: &BucketGeometry,
    beta: Real,
    repose: Real,
    solid_fraction: Real,
) -> Result<Fill> {
    let p = &state.particles.pebbles;
    let scales = clump_area_scales(state);
    let disks = (0..p.len()).map(|i| (p.pos[i], p.radius[i], scales[p.body[i] as usize]));
    fill_of_disks(disks, geom, beta, repose, solid_fraction)
}

/// Per body of `state`: its face area over the sum of its pebbles' disk areas (1 for a disk; a
/// clump's overlapping pebbles count once), the factor that turns a pebble's area into its share
/// of the grain's.
pub fn clump_area_scales(state: &State) -> Vec<Real> {
    let b = &state.particles.bodies;
    let p = &state.particles.pebbles;
    let areas = crate::side_friction::face_areas(state);
    (0..b.len())
        .map(|k| {
            let sum: Real = b
                .pebbles(k)
                .map(|i| std::f64::consts::PI * p.radius[i].powi(2))
                .sum();
            areas[k] / sum
        })
        .collect()
}

/// The bucket fill of a set of pebbles `(centre, radius, area scale)` (as [`bucket_fill`], which
/// takes them from a state; this from any record of them, e.g. a run's frames).
pub fn fill_of_disks(
    disks: impl IntoIterator<Item = (Vec2, Real, Real)>,
    geom: &BucketGeometry,
    beta: Real,
    repose: Real,
    solid_fraction: Real,
) -> Result<Fill> {
    if !(solid_fraction > 0.0 && solid_fraction <= 1.0) {
        return Err(RigError::invalid(
            "fill.solid_fraction",
            solid_fraction,
            "0 < phi <= 1",
        ));
    }
    let (mut solid, mut reduced) = (0.0, 0.0);
    let ri = geom.spec.inner_radius;
    for (c, r, scale) in disks {
        let l = geom.local(c);
        if l.x + r < -ri
            || l.x - r > geom.spec.length - ri
            || l.y + r < -ri
            || l.y - r > geom.spec.height - ri
        {
            continue;
        }
        solid += scale * geom.disk_area_in(c, r, 128, |x| geom.inner_interval(x));
        reduced += scale * geom.disk_area_in(c, r, 128, |x| geom.reduced_interval(x, beta, repose));
    }
    let at = geom.inner_area();
    Ok(Fill {
        inner_area: at,
        reduced_area: geom.reduced_area(beta, repose),
        solid_area: solid,
        reduced_solid_area: reduced,
        total_percent: 100.0 * solid / (solid_fraction * at),
        reduced_percent: 100.0 * reduced / (solid_fraction * at),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BucketSpec;
    use granular_core::prelude::*;
    use std::f64::consts::PI;

    fn empty_state() -> State {
        let grain = Material::linear("grain", 855.0, 4.2e5, 4.2e5, 0.1);
        let table = MaterialTable::new(vec![grain], vec![]).unwrap();
        let params = SimParams {
            mass_model: MassModel::Disk { thickness: 0.2 },
            ..SimParams::default()
        };
        State::new(params, table).unwrap()
    }

    fn disk(s: &mut State, p: Vec2, r: Real) -> usize {
        let g = s.materials.id("grain").unwrap();
        s.particles
            .add_disk(&s.materials, g, p, r, s.params.mass_model)
            .unwrap()
    }

    #[test]
    fn quantile_front_leaves_the_stray_points_out() {
        // One band: ten points at x = 0.1, ..., 1.0 and a stray one at x = 5.
        let mut pts: Vec<Vec2> = (1..=10).map(|k| Vec2::new(0.1 * k as f64, 0.5)).collect();
        pts.push(Vec2::new(5.0, 0.5));
        assert_eq!(front_along_x(&pts, 0.0, 1.0, 1), vec![Vec2::new(5.0, 0.5)]);
        // Rank round(0.9 * 10) = 9 of 0..=10: x = 1.0, the farthest of the ten.
        let f = front_quantile_along_x(&pts, 0.0, 1.0, 1, 0.9);
        assert!((f[0].x - 1.0).abs() < 1e-12, "{f:?}");
        assert!((front_quantile_along_x(&pts, 0.0, 1.0, 1, 0.0)[0].x - 0.1).abs() < 1e-12);
        // Two bands; empty bands give no point.
        assert_eq!(front_quantile_along_x(&pts, 0.0, 2.0, 4, 1.0).len(), 1);
    }

    #[test]
    fn trapezoid_energy() {
        // F = k x: k x^2 / 2 exactly (trapezoids are exact for linear integrands).
        let x: Vec<Real> = (0..=40).map(|k| 0.01 * k as Real).collect();
        let f: Vec<Real> = x.iter().map(|x| 250.0 * x).collect();
        assert!((draft_energy(&x, &f).unwrap() - 0.5 * 250.0 * 0.16).abs() < 1e-12);
        // Non-uniform steps; a parabola with error -(b - a) h^2 f'' / 12 summed.
        let x: Vec<Real> = (0..=1000).map(|k| (k as Real / 1000.0).powi(2)).collect();
        let f: Vec<Real> = x.iter().map(|x| x * x).collect();
        assert!((draft_energy(&x, &f).unwrap() - 1.0 / 3.0).abs() < 1e-5);
        assert!(draft_energy(&x, &f[1..]).is_err());
    }

    #[test]
    fn shares_of_a_constructed_ledger() {
        let e = EnergyLedger {
            boundary: vec![[0.0, 0.0], [85.0, 15.0]],
            body: 25.0,
            strain_normal: 3.0,
            strain_shear: 1.0,
            kinetic_translation: 0.004,
            kinetic_rotation: 0.001,
            friction_particle_particle: 45.0,
            friction_particle_wall: 2.0,
            damping_local: 23.0,
            damping_viscous: 0.5,
            initial: 0.0,
            started: true,
            applied: 0.0,
            removed: 0.0,
            strain_bond: 0.0,
            bond_breakage: 0.0,
        };
        let s = EnergyShares::of(&e).unwrap();
        assert_eq!(s.boundary, 100.0);
        assert!((s.body - 0.25).abs() < 1e-15);
        assert!((s.strain - 0.04).abs() < 1e-15);
        assert!((s.friction - 0.47).abs() < 1e-15);
        assert!((s.friction_particle_wall / s.friction - 2.0 / 47.0).abs() < 1e-15);
        assert!((s.damping - 0.235).abs() < 1e-15);
        assert!((s.residual - (100.0 - 99.505) / 100.0).abs() < 1e-12);
        let sum = s.body + s.strain + s.kinetic + s.friction + s.damping + s.residual - s.initial;
        assert!((sum - 1.0).abs() < 1e-12);
        assert_eq!(boundary_split(&e, 1), Some((0.85, 0.15)));
        assert_eq!(boundary_split(&e, 0), None);
        assert!(EnergyShares::of(&EnergyLedger::default()).is_none());
    }

    #[test]
    fn heave_and_compressibility_on_a_constructed_heap() {
        // A bed of touching disks (spacing 2r) with its tops at y = 0.3, and a heap of 3 extra
        // rows over 10 columns; bins at the column centres read the disk tops exactly.
        let r = 0.005;
        let mut s = empty_state();
        let cols = 40;
        for i in 0..cols {
            let x = (2 * i + 1) as Real * r;
            disk(&mut s, Vec2::new(x, 0.3 - r), r);
            if (5..15).contains(&i) {
                for j in 1..=3 {
                    disk(&mut s, Vec2::new(x, 0.3 - r + 2.0 * r * j as Real), r);
                }
            }
        }
        let (x0, x1) = (0.0, 2.0 * r * cols as Real);
        let profile = surface_profile(&s, x0, x1, cols);
        assert!(profile.iter().all(|p| p.is_some()));
        for (i, p) in profile.iter().enumerate() {
            let expected = if (5..15).contains(&i) {
                0.3 + 6.0 * r
            } else {
                0.3
            };
            assert!((p.unwrap() - expected).abs() < 1e-12);
        }
        let a1 = heave_area(&profile, x0, x1, 0.3);
        assert!((a1 - 10.0 * 2.0 * r * 6.0 * r).abs() < 1e-12);
        // A blade that moved 0.05 m at h = 0.1 m displaced 5e-3 m^2, 3e-3 of which heaved.
        let psi = compressibility_factor(a1, 0.05, 0.1).unwrap();
        assert!((psi - (1.0 - 3e-3 / 5e-3)).abs() < 1e-9);
        assert!(compressibility_factor(a1, 0.0, 0.1).is_err());
        let before = surface_profile(&s, x0, 5.0 * 2.0 * r, 5);
        assert!((mean_height(&before).unwrap() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn energy_ratios_of_an_interval_close_to_one() {
        // Totals at the start of the cut (after a settle: large body work already) and at its end.
        let start = EnergyTotals {
            boundary: 0.5,
            applied: 0.0,
            body: -40.0,
            strain: 2.0,
            kinetic: 0.01,
            friction: 10.0,
            friction_particle_wall: 1.0,
            damping: 28.0,
            removed: 0.2,
            bond_breakage: 0.1,
            residual: 0.49,
        };
        // 100 J of boundary work and -10 J by the panels in the interval: W = 90 J, of which
        // 20 body, -1 strain, 0 kinetic, 45 friction (3 at the walls), 24.7 damping, 0.9
        // removed, 0.3 set free by broken bonds, 0.1 residual.
        let end = EnergyTotals {
            boundary: 100.5,
            applied: -10.0,
            body: -20.0,
            strain: 1.0,
            kinetic: 0.01,
            friction: 55.0,
            friction_particle_wall: 4.0,
            damping: 52.7,
            removed: 1.1,
            bond_breakage: 0.4,
            residual: 0.59,
        };
        let r = energy_ratios(&start, &end).unwrap();
        assert_eq!(r.input, 90.0);
        assert!((r.boundary - 100.0).abs() < 1e-12 && r.applied == -10.0);
        assert!((r.body - 20.0 / 90.0).abs() < 1e-12);
        assert!((r.strain + 1.0 / 90.0).abs() < 1e-12);
        assert!((r.friction - 0.5).abs() < 1e-12);
        assert!((r.wall_share_of_friction - 3.0 / 45.0).abs() < 1e-12);
        assert!((r.damping - 24.7 / 90.0).abs() < 1e-12);
        assert!((r.removed - 0.9 / 90.0).abs() < 1e-12);
        assert!((r.bond_breakage - 0.3 / 90.0).abs() < 1e-12);
        assert!((r.sum() - 1.0).abs() < 1e-12, "{}", r.sum());
        assert!(energy_ratios(&start, &start).is_none());
    }

    #[test]
    fn compressibility_from_two_profiles() {
        // Flat at 0.3 before; after, 10 of 40 bins 0.02 higher over [0, 0.4]: A1 = 0.1 x 0.02.
        let before = vec![Some(0.3); 40];
        let mut after = before.clone();
        for a in after.iter_mut().take(15).skip(5) {
            *a = Some(0.32);
        }
        let (psi, a1, level) =
            compressibility_of_profiles(&before, &after, 0.0, 0.4, 0.05, 0.1).unwrap();
        assert!((level - 0.3).abs() < 1e-15);
        assert!((a1 - 0.002).abs() < 1e-12);
        assert!((psi - (1.0 - 0.002 / 0.005)).abs() < 1e-9);
        assert!(compressibility_of_profiles(&[None], &after, 0.0, 0.4, 0.05, 0.1).is_err());
    }

    #[test]
    fn pdr_classes() {
        let mut s = empty_state();
        for k in 0..8 {
            disk(&mut s, Vec2::new(0.02 * k as Real, 0.1), 0.005);
        }
        s.walls
            .add_body("blade", Vec2::new(0.0, 0.5), WallMotion::fixed())
            .unwrap();
        let reset = Snapshot::take(&s, 0);
        // The blade moves 10 mm; the particles by these fractions of it (in varied directions).
        let fracs = [1.2, 1.05, 0.9, 0.6, 0.3, 0.15, 0.07, 0.01];
        s.walls.bodies[0].pos += Vec2::new(0.01, 0.0);
        for (k, f) in fracs.iter().enumerate() {
            let a = k as Real;
            s.particles.bodies.pos[k] += 0.01 * f * Vec2::new(a.cos(), a.sin());
        }
        let pdr = displacement_ratios(&reset, &s, 0).unwrap();
        for (k, f) in fracs.iter().enumerate() {
            assert!((pdr[k] - f).abs() < 1e-12);
        }
        assert_eq!(pdr_histogram(&pdr, &PDR_LIMITS), vec![2, 1, 1, 1, 1, 1, 1]);
        assert_eq!(pdr_class(0.8, &PDR_LIMITS), 1);
        assert_eq!(pdr_class(1.0, &PDR_LIMITS), 0);
        assert_eq!(pdr_class(0.04999, &PDR_LIMITS), 6);
    }

    #[test]
    fn rupture_line_of_a_sliding_wedge() {
        // A square lattice of touching disks; the wedge above the line through the origin at 35
        // deg (ahead of a blade at x < 0) slides 0.4 r along that line, the rest stays.
        let r = 0.004;
        let theta = 35f64.to_radians();
        let t = Vec2::new(theta.cos(), theta.sin());
        let mut s = empty_state();
        for i in 0..60 {
            for j in 0..40 {
                disk(
                    &mut s,
                    Vec2::new((2 * i + 1) as Real * r, (2 * j + 1) as Real * r),
                    r,
                );
            }
        }
        let pairs = touching_pairs(&s, 1e-9);
        // Square lattice: 59 x 40 + 60 x 39 neighbour pairs.
        assert_eq!(pairs.len(), 59 * 40 + 60 * 39);
        for k in 0..s.particles.bodies.len() {
            let p = s.particles.bodies.pos[k];
            if p.y > theta.tan() * p.x {
                s.particles.bodies.pos[k] += 0.4 * r * t;
            }
        }
        let marked = separated_pairs(&s, &pairs, 0.02, Real::NEG_INFINITY);
        assert!(!marked.is_empty());
        // Below the blade's lower edge (y < 0.1 here) nothing is kept when asked.
        let upper = separated_pairs(&s, &pairs, 0.02, 0.1);
        assert!(upper.len() < marked.len() && upper.iter().all(|m| m.y >= 0.1));
        // All marked pairs straddle the line: within 2 r of it.
        let normal = Vec2::new(-t.y, t.x);
        assert!(marked.iter().all(|m| m.dot(&normal).abs() < 2.0 * r));
        let front = front_along_x(&marked, 0.02, 0.3, 28);
        let fit = fit_line(&front).unwrap();
        assert!((fit.angle_deg - 35.0).abs() < 1.0, "{}", fit.angle_deg);
        assert!(fit.rms < r);
        // Exact for points on a line.
        let on: Vec<Vec2> = (0..5)
            .map(|k| Vec2::new(k as Real, -0.5 * k as Real))
            .collect();
        let f = fit_line(&on).unwrap();
        assert!((f.angle_deg - (-0.5f64).atan().to_degrees()).abs() < 1e-12 && f.rms < 1e-12);
    }

    #[test]
    fn bvr_fit_window() {
        // Linear between 0.1 and 0.7 m with BVR 0.3; something else outside the window.
        let x: Vec<Real> = (0..=80).map(|k| 0.01 * k as Real).collect();
        let y: Vec<Real> = x
            .iter()
            .map(|&x| {
                if x < 0.1 {
                    -x * x
                } else if x > 0.7 {
                    5.0
                } else {
                    0.02 - 0.3 * x
                }
            })
            .collect();
        let bvr = bucket_velocity_ratio(&x, &y, BVR_WINDOW.0, BVR_WINDOW.1).unwrap();
        assert!((bvr - 0.3).abs() < 1e-12);
        assert!(bucket_velocity_ratio(&x, &y, 2.0, 3.0).is_err());
    }

    #[test]
    fn fill_percentages_of_placed_grains() {
        let spec = BucketSpec::default();
        let g = spec.geometry(Vec2::new(0.3, 0.3));
        let mut s = empty_state();
        let r = 0.008;
        // 12 disks wholly inside and low (below the repose line), one half across the back plate's
        // inner face, one outside.
        let mut inside = 0.0;
        for i in 0..6 {
            for j in 0..2 {
                let l = Vec2::new(0.0 + 0.02 * i as Real, -0.05 + 0.02 * j as Real);
                disk(&mut s, g.world(l), r);
                inside += PI * r * r;
            }
        }
        disk(&mut s, g.world(Vec2::new(-0.06, 0.12)), r);
        disk(&mut s, g.world(Vec2::new(0.3, 0.0)), r);
        let (beta, repose) = (10f64.to_radians(), 28f64.to_radians());
        let f = bucket_fill(&s, &g, beta, repose, 0.8).unwrap();
        let half = 0.5 * PI * r * r;
        assert!(
            (f.solid_area - inside - half).abs() < 1e-4 * inside,
            "{}",
            f.solid_area
        );
        assert!((f.total_percent - 100.0 * (inside + half) / (0.8 * g.inner_area())).abs() < 0.01);
        // The half disk at y' = 0.12 on the back plate lies above the repose line there
        // (y' = -0.06 + 0.22 tan 38 = 0.112 at x' = -Ri): not retained; the rest is.
        assert!(
            (f.reduced_solid_area - inside).abs() < 1e-4 * inside,
            "{}",
            f.reduced_solid_area
        );
        assert!(f.reduced_percent < f.total_percent);
        assert!((f.reduced_area - g.reduced_area(beta, repose)).abs() < 1e-15);
        assert!(bucket_fill(&s, &g, beta, repose, 0.0).is_err());
        // A two-disk clump wholly inside counts its union area (the pebbles overlap), exactly
        // as the body's m / (rho T).
        let template = ClumpTemplate::new(
            "corn",
            &[
                (Vec2::new(-0.003, 0.0), 0.0045),
                (Vec2::new(0.004, 0.0), 0.003),
            ],
        )
        .unwrap();
        let mut c = empty_state();
        let id = c.materials.id("grain").unwrap();
        let k = c
            .particles
            .add_clump(
                &c.materials,
                id,
                &template,
                g.world(Vec2::new(0.05, 0.05)),
                0.7,
                1.0,
                c.params.mass_model,
            )
            .unwrap();
        let union = template.properties().area;
        let pebbles = PI * (0.0045f64.powi(2) + 0.003f64.powi(2));
        assert!(union < pebbles);
        let f = bucket_fill(&c, &g, beta, repose, 1.0).unwrap();
        assert!(
            (f.solid_area - union).abs() < 1e-9 * union,
            "{} vs {union}",
            f.solid_area
        );
        assert!((crate::side_friction::face_areas(&c)[k] - union).abs() < 1e-12 * union);
    }
}
