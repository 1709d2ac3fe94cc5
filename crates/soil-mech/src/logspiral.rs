//! Ohde's logarithmic-spiral method (Sec. 2.2.3, Figs. 2.8-2.9).
//!
//! Internal frame: origin at `a` (the blade top on the free surface), `x` forward, `y` DOWN.
//! The blade runs from `a` to the tip `b = (h cot(alpha), h)`. The spiral `bd`,
//! `r = r0 exp(theta tan(phi))`, has its centre `O` on the line `ad` through `a` inclined at
//! `mu = 45 - phi/2` below the horizontal (possibly extended above the surface); at `d` it is
//! tangent to the straight line `de` rising at `mu` to the surface at `e`; the triangle `ade`
//! is in the passive Rankine state, so the force on the vertical `df` is horizontal,
//! `0.5 gamma df^2 Np` at `df/3` above `d` (plus `(q Np + 2 c sqrt(Np)) df` at `df/2`). Moments
//! about `O` eliminate the frictional rupture force (its elements all pass through `O`).
//! The weight part of the blade force (inclined at `delta`) acts at 1/3 of the blade from the
//! tip, the cohesion/adhesion/surcharge part at 1/2; the total is minimised over the centre
//! position. Area, centroid and cohesion moment of the region `abdf` are integrated in closed
//! form. [`SpiralCentre::Free`] lets the centre leave the line `ad` (see there).
//!
//! Accuracy (vertical wall, c = q = 0, measured against the characteristics, which match the
//! published exact values; tests/published.rs): equal to Rankine for delta = 0, within 0.1 %
//! for delta <= 2 phi / 3, and above by 0.9, 1.3, 1.9, 2.7, 3.8 % for delta = phi at
//! phi = 20, 25, 30, 35, 40. The excess at delta = phi is the construction's: with weight the
//! exact slip lines of the fan are not log spirals about a point of `ad`; the force
//! application points, the Rankine force's height and the use of the total (not normal) wall
//! force were checked.

use crate::error::SoilError;
use crate::minimize::minimize_scan;
use crate::params::{BladeForce, SoilParams};
use serde::{Deserialize, Serialize};

/// Log-spiral solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogSpiralSolution {
    /// Blade force; `rupture_angle_deg` is the chord angle from the tip to `e`.
    pub force: BladeForce,
    /// Spiral centre in the tip frame [m].
    pub centre: [f64; 2],
    /// Initial radius r0 = |O b| [m].
    pub r0: f64,
    /// Swept spiral angle theta1 [rad].
    pub theta1: f64,
    /// Weight (friction) part of the delta-inclined blade force [N].
    pub f_friction: f64,
    /// Cohesion / adhesion / surcharge part of the delta-inclined blade force [N].
    pub f_cohesion: f64,
    /// Whether the minimising spiral degenerated to a plane (swept angle below
    /// [`PLANE_LIMIT_SWEEP_DEG`], a radius of hundreds of metres): the force is then the
    /// plane-rupture limit of the method, not a log-spiral. For corn on steel (phi 26.4, delta
    /// 14.3 deg) this is every rake angle below about 67 deg; steeper blades sweep 4-25 deg.
    pub plane_limit: bool,
}

/// The swept angle below which a minimising spiral counts as a plane [deg] (corn on steel: 0.01
/// deg at alpha 45, 0.03 at 66, then 1.1 at 67, 4.3 at 70 and 24 at 90 deg).
pub const PLANE_LIMIT_SWEEP_DEG: f64 = 1.0;

fn cross(ax: f64, ay: f64, bx: f64, by: f64) -> f64 {
    ax * by - ay * bx
}

/// Where the spiral centre may lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpiralCentre {
    /// On the line `ad` through the blade top inclined at `45 - phi/2` (Ohde's, Terzaghi's
    /// and the thesis's construction, Sec. 2.2.3): the Rankine zone `ade` has its apex at
    /// the blade top. A one-parameter search. The default.
    OnRankineLine,
    /// Anywhere in the plane (both coordinates searched, the line `ad` included), subject
    /// only to the kinematic conditions (the body rotates about O in the sense of its exit
    /// along `de`, moves into the material and up the face along the blade). The exit `de`
    /// still rises at `45 - phi/2` and the force on the vertical `df` is Rankine's, but the
    /// inner boundary of the Rankine zone (the line through `d` at `45 - phi/2`) need not
    /// pass through the blade top: off the line it meets the surface behind or ahead of it,
    /// and behind it that boundary crosses the blade, so the construction is no longer
    /// geometrically consistent. Measured (tests/published.rs): for a vertical rough wall it
    /// lowers the overshoot at delta = phi from 0.9-3.8 % to 0.4-2.0 % (phi 20-40), but for
    /// smooth inclined blades (delta = 0, alpha 60-80) it falls up to 10 % below the exact
    /// characteristics solution. Not a safe default; kept for comparison.
    Free,
}

/// Options of the log-spiral method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogSpiralOptions {
    /// Admissible spiral centres.
    pub centre: SpiralCentre,
}

impl Default for LogSpiralOptions {
    fn default() -> Self {
        LogSpiralOptions {
            centre: SpiralCentre::OnRankineLine,
        }
    }
}

struct Geo {
    f_g: f64,
    f_c: f64,
    ox: f64,
    oy: f64,
    r0: f64,
    th1: f64,
    dx: f64,
    dy: f64,
}

/// Segments of the returned rupture line.
const NSEG: usize = 400;
/// Points on which the spiral is checked to stay in the material during the search.
const NCHECK: usize = 48;

/// Blade force parts for the spiral centre `(ox, oy)` (internal frame), or `None` if the
/// construction is inadmissible there. Area, centroid and cohesion moment of the spiral
/// sector are integrated in closed form; `ncheck` points are checked to lie in the material.
fn evaluate(p: &SoilParams, ox: f64, oy: f64, ncheck: usize) -> Option<Geo> {
    let (ph, a, d) = (p.phi(), p.alpha(), p.delta());
    let mu = std::f64::consts::FRAC_PI_4 - 0.5 * ph;
    let h = p.depth;
    let lb = p.blade_length();
    let (bx, by) = (h / a.tan(), h);
    let (ux, uy) = (mu.cos(), mu.sin());
    let r0 = (bx - ox).hypot(by - oy);
    let ang_b = (by - oy).atan2(bx - ox);
    // The spiral's tangent makes 90 - phi with its radius, so the point d where it is
    // parallel to de (rising at mu) lies on the ray from O at mu below the horizontal.
    let th1 = ang_b - mu;
    if th1.is_nan() || th1 <= 1e-9 || th1 >= std::f64::consts::PI || r0.is_nan() || r0 <= 0.0 {
        return None;
    }
    // Normal into the material and unit vector down the face (internal frame, y down).
    let (nx, ny) = (a.sin(), -a.cos());
    let (tx, ty) = (a.cos(), a.sin());
    // Kinematics: the body rotates about O in the sense fixed by its exit at d (up along
    // de, at phi to the line); along the blade it must move into the material and up the
    // face (the sense the wall friction delta opposes). Velocity ~ (y - oy, -(x - ox)).
    for (px, py) in [(0.0, 0.0), (bx, by)] {
        let (vx, vy) = (py - oy, -(px - ox));
        if vx * nx + vy * ny < -1e-12 * lb || vx * tx + vy * ty > 1e-12 * lb {
            return None;
        }
    }
    let k = ph.tan();
    let rd = r0 * (th1 * k).exp();
    let (dx, dy) = (ox + rd * ux, oy + rd * uy);
    if dy <= 0.0 || dx <= 0.0 {
        return None;
    }
    // The spiral must stay below the surface and ahead of the blade line.
    for i in 1..=ncheck {
        let th = th1 * i as f64 / ncheck as f64;
        let r = r0 * (th * k).exp();
        let (x, y) = (ox + r * (ang_b - th).cos(), oy + r * (ang_b - th).sin());
        if y < -1e-12 * lb || (x * nx + y * ny) < -1e-12 * lb {
            return None;
        }
    }
    // Region a -> b -> spiral -> d -> f -> a, coordinates relative to O. Twice the signed
    // area S2 = sum of cross products; first moments Q = (1/3) sum of (P + P') cross / 2
    // for straight edges (triangle fan about O) and the exact integrals on the spiral,
    // where X dY - Y dX = -r^2 dtheta.
    let rel = |x: f64, y: f64| (x - ox, y - oy);
    let corners = [rel(0.0, 0.0), rel(bx, by)];
    let tail = [rel(dx, dy), rel(dx, 0.0), rel(0.0, 0.0)];
    let (mut s2, mut qx, mut qy) = (0.0, 0.0, 0.0);
    let mut edge = |p0: (f64, f64), p1: (f64, f64)| {
        let cr = cross(p0.0, p0.1, p1.0, p1.1);
        s2 += cr;
        qx += (p0.0 + p1.0) * cr / 6.0;
        qy += (p0.1 + p1.1) * cr / 6.0;
    };
    edge(corners[0], corners[1]);
    edge(tail[0], tail[1]);
    edge(tail[1], tail[2]);
    // Spiral b -> d: r = r0 e^{k th}, polar angle psi = ang_b - th, th in [0, th1].
    let e2 = (2.0 * k * th1).exp();
    s2 -= r0 * r0 * (e2 - 1.0) / (2.0 * k);
    // int_0^th1 e^{3k th} (cos, sin)(ang_b - th) d th, closed form.
    let a3 = 3.0 * k;
    let prim = |th: f64| {
        let e = (a3 * th).exp() / (1.0 + a3 * a3);
        let (sn, cs) = (ang_b - th).sin_cos();
        (e * (a3 * cs - sn), e * (cs + a3 * sn))
    };
    let (c1, s1) = prim(th1);
    let (c0, s0) = prim(0.0);
    qx -= r0.powi(3) / 3.0 * (c1 - c0);
    qy -= r0.powi(3) / 3.0 * (s1 - s0);
    let area2 = s2;
    if area2.abs() < 1e-300 {
        return None;
    }
    let area = 0.5 * area2;
    let (cx, cy) = (qx / area, qy / area);
    let area = area.abs();
    let gam = p.gamma();
    let np = p.np();
    let mom = |px: f64, py: f64, fx: f64, fy: f64| cross(px - ox, py - oy, fx, fy);
    // Blade force direction on the material and application points.
    let (fdx, fdy) = (d.cos() * nx + d.sin() * tx, d.cos() * ny + d.sin() * ty);
    let (pgx, pgy) = (bx - lb / 3.0 * tx, by - lb / 3.0 * ty);
    let (pcx, pcy) = (bx - lb / 2.0 * tx, by - lb / 2.0 * ty);
    // Weight part (weight at the centroid, relative coordinates already).
    let m_w = cross(cx, cy, 0.0, gam * area);
    let df = dy;
    let fdf = 0.5 * gam * df * df * np;
    let m_fdf = mom(dx, dy - df / 3.0, -fdf, 0.0);
    let arm_g = mom(pgx, pgy, fdx, fdy);
    if arm_g.abs() < 1e-300 {
        return None;
    }
    let f_g = -(m_w + m_fdf) / arm_g;
    // Cohesion, adhesion, surcharge part.
    let fdc = (p.surcharge * np + 2.0 * p.cohesion * np.sqrt()) * df;
    let m_fdc = mom(dx, dy / 2.0, -fdc, 0.0);
    let m_q = mom(0.5 * dx, 0.0, 0.0, p.surcharge * dx);
    // Cohesion on the spiral points back towards b (the body slides from b to d): its
    // moment about O is c int r^2 dtheta = c r0^2 (e^{2 k th1} - 1) / (2k).
    let m_coh = p.cohesion * r0 * r0 * (e2 - 1.0) / (2.0 * k);
    let fa = p.adhesion * lb;
    let m_a = mom(0.5 * bx, 0.5 * by, fa * tx, fa * ty);
    let arm_c = mom(pcx, pcy, fdx, fdy);
    let f_c = -(m_fdc + m_q + m_coh + m_a) / arm_c;
    if !(f_g.is_finite() && f_c.is_finite()) {
        return None;
    }
    Some(Geo {
        f_g,
        f_c,
        ox,
        oy,
        r0,
        th1,
        dx,
        dy,
    })
}

/// Spiral points from b (i = 0) to d (i = NSEG), internal frame.
fn spiral_points(p: &SoilParams, g: &Geo) -> Vec<(f64, f64)> {
    let a = p.alpha();
    let (bx, by) = (p.depth / a.tan(), p.depth);
    let ang_b = (by - g.oy).atan2(bx - g.ox);
    let k = p.phi().tan();
    (0..=NSEG)
        .map(|i| {
            let th = g.th1 * i as f64 / NSEG as f64;
            let r = g.r0 * (th * k).exp();
            (g.ox + r * (ang_b - th).cos(), g.oy + r * (ang_b - th).sin())
        })
        .collect()
}

/// Map `s` in (-1, 1) to (-inf, inf) with the scale `l`.
fn stretch(l: f64, s: f64) -> f64 {
    l * s / (1.0 - s * s)
}

/// Centre `(ox, oy)` at distance `t` along the line `ad` and `s` across it.
fn centre_at(p: &SoilParams, t: f64, s: f64) -> (f64, f64) {
    let mu = std::f64::consts::FRAC_PI_4 - 0.5 * p.phi();
    let (ux, uy) = (mu.cos(), mu.sin());
    (t * ux - s * uy, t * uy + s * ux)
}

fn total(p: &SoilParams, t: f64, s: f64) -> f64 {
    let (ox, oy) = centre_at(p, t, s);
    match evaluate(p, ox, oy, NCHECK) {
        Some(g) if g.f_g + g.f_c > 0.0 => g.f_g + g.f_c,
        _ => f64::INFINITY,
    }
}

/// Best `t` (along `ad`) for the offset `s`: (t, force per width).
fn best_along(p: &SoilParams, s: f64) -> Option<(f64, f64)> {
    let lb = p.blade_length();
    let (x, v) = minimize_scan(|x| total(p, stretch(lb, x), s), -0.9995, 0.9995, 160, 1e-12)?;
    Some((stretch(lb, x), v))
}

/// Minimising centre `(t, s)`.
fn search(p: &SoilParams, centre: SpiralCentre) -> Option<(f64, f64)> {
    let (t0, v0) = best_along(p, 0.0)?;
    if centre == SpiralCentre::OnRankineLine {
        return Some((t0, 0.0));
    }
    let lb = p.blade_length();
    let outer = |y: f64| best_along(p, stretch(lb, y)).map_or(f64::INFINITY, |r| r.1);
    match minimize_scan(outer, -0.95, 0.95, 32, 1e-9) {
        Some((y, v)) if v < v0 => {
            let s = stretch(lb, y);
            best_along(p, s).map(|(t, _)| (t, s))
        }
        _ => Some((t0, 0.0)),
    }
}

/// Ohde's log-spiral blade force, minimised over the spiral centre on line `ad`
/// ([`SpiralCentre::OnRankineLine`]; other choices: [`logspiral_with`]).
/// Requires `alpha > 45 - phi/2` (otherwise the blade lies inside the Rankine zone and the
/// construction does not exist: use Coulomb).
pub fn logspiral(p: &SoilParams) -> Result<LogSpiralSolution, SoilError> {
    logspiral_with(p, &LogSpiralOptions::default())
}

/// Ohde's log-spiral blade force, minimised over the admissible spiral centres.
pub fn logspiral_with(
    p: &SoilParams,
    o: &LogSpiralOptions,
) -> Result<LogSpiralSolution, SoilError> {
    p.validate(90.0)?;
    let mu_deg = 45.0 - 0.5 * p.phi_deg;
    if p.alpha_deg <= mu_deg + 1e-6 {
        return Err(SoilError::NoSolution(format!(
            "log-spiral: alpha = {} deg <= 45 - phi/2 = {mu_deg} deg, the blade lies inside the Rankine zone",
            p.alpha_deg
        )));
    }
    let (t, s) = search(p, o.centre)
        .ok_or_else(|| SoilError::NoSolution("log-spiral: no admissible spiral centre".into()))?;
    let (ox, oy) = centre_at(p, t, s);
    let g = evaluate(p, ox, oy, NSEG)
        .ok_or_else(|| SoilError::NoSolution("log-spiral: degenerate spiral".into()))?;
    let pts = spiral_points(p, &g);
    let mu = std::f64::consts::FRAC_PI_4 - 0.5 * p.phi();
    let e = (g.dx + g.dy / mu.tan(), 0.0);
    let h = p.depth;
    let a = p.alpha();
    let d = p.delta();
    let bwidth = p.width;
    let f = g.f_g + g.f_c;
    let app = (g.f_g * h / 3.0 + g.f_c * h / 2.0) / f;
    let x_tip = h / a.tan();
    let to_tip = |x: f64, y: f64| [x - x_tip, h - y];
    let mut line: Vec<[f64; 2]> = pts.iter().map(|&(x, y)| to_tip(x, y)).collect();
    line.push(to_tip(e.0, e.1));
    let chord = (h).atan2(e.0 - x_tip).to_degrees();
    let force = BladeForce::from_normal_shear(
        "logspiral",
        p,
        f * d.cos() * bwidth,
        (f * d.sin() + p.adhesion * p.blade_length()) * bwidth,
        app,
        Some(chord),
        line,
    )?;
    Ok(LogSpiralSolution {
        force,
        centre: to_tip(g.ox, g.oy),
        r0: g.r0,
        theta1: g.th1,
        f_friction: g.f_g * bwidth,
        f_cohesion: g.f_c * bwidth,
        plane_limit: g.th1.to_degrees() < PLANE_LIMIT_SWEEP_DEG,
    })
}
