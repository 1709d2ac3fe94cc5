//! Ohde's logarithmic-spiral method (Sec. 2.2.3, Figs. 2.8-2.9).
//!
//! Internal frame: origin at `a` (the blade top on the free surface), `x` forward, `y` DOWN.
//! The blade runs from `a` to the tip `b = (h cot(alpha), h)`. The spiral `bd`,
//! `r = r0 exp(theta tan(phi))`, has its centre `O` on the line `ad` through `a` inclined at
//! `mu = 45 - phi/2` below the horizontal (possibly extended above the surface); at `d` it is
//! tangent to the straight line `de` rising at `mu` to the surface at `e`; the triangle `ade`
//! is in the passive Rankine state, so the force on the vertical `df` is horizontal. Moments
//! about `O` eliminate the frictional rupture force (its elements all pass through `O`).
//! The weight part of the blade force acts at 1/3 of the blade from the tip, the
//! cohesion/adhesion/surcharge part at 1/2; the total is minimised over the centre position.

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
}

fn cross(ax: f64, ay: f64, bx: f64, by: f64) -> f64 {
    ax * by - ay * bx
}

struct Geo {
    f_g: f64,
    f_c: f64,
    ox: f64,
    oy: f64,
    r0: f64,
    th1: f64,
    pts: Vec<(f64, f64)>,
    e: (f64, f64),
}

const NSEG: usize = 400;

fn evaluate(p: &SoilParams, t: f64) -> Option<Geo> {
    let (ph, a, d) = (p.phi(), p.alpha(), p.delta());
    let mu = std::f64::consts::FRAC_PI_4 - 0.5 * ph;
    let h = p.depth;
    let lb = p.blade_length();
    let (bx, by) = (h / a.tan(), h);
    let (ux, uy) = (mu.cos(), mu.sin());
    let (ox, oy) = (t * ux, t * uy);
    let r0 = (bx - ox).hypot(by - oy);
    let ang_b = (by - oy).atan2(bx - ox);
    let th1 = ang_b - mu;
    if !(th1 > 1e-9 && th1 < std::f64::consts::PI) || r0 <= 0.0 {
        return None;
    }
    let tp = ph.tan();
    let rd = r0 * (th1 * tp).exp();
    let (dx, dy) = (ox + rd * ux, oy + rd * uy);
    if dy <= 0.0 || dx <= 0.0 {
        return None;
    }
    // Spiral points from b (i = 0) to d (i = NSEG).
    let pts: Vec<(f64, f64)> = (0..=NSEG)
        .map(|i| {
            let th = th1 * i as f64 / NSEG as f64;
            let r = r0 * (th * tp).exp();
            (ox + r * (ang_b - th).cos(), oy + r * (ang_b - th).sin())
        })
        .collect();
    // The spiral must stay below the surface and ahead of the blade line.
    let (nx, ny) = (a.sin(), -a.cos());
    for &(x, y) in &pts[1..] {
        if y < -1e-12 || (x * nx + y * ny) < -1e-12 {
            return None;
        }
    }
    // Polygon a -> b -> spiral -> d -> f -> a.
    let mut poly = vec![(0.0, 0.0)];
    poly.extend_from_slice(&pts);
    poly.push((dx, 0.0));
    let (mut area2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..poly.len() {
        let (x0, y0) = poly[i];
        let (x1, y1) = poly[(i + 1) % poly.len()];
        let cr = x0 * y1 - x1 * y0;
        area2 += cr;
        cx += (x0 + x1) * cr;
        cy += (y0 + y1) * cr;
    }
    let area = 0.5 * area2;
    if area.abs() < 1e-300 {
        return None;
    }
    cx /= 6.0 * area;
    cy /= 6.0 * area;
    let area = area.abs();
    let gam = p.gamma();
    let np = p.np();
    let mom = |px: f64, py: f64, fx: f64, fy: f64| cross(px - ox, py - oy, fx, fy);
    // Blade force direction on the material and application points.
    let (tx, ty) = (a.cos(), a.sin());
    let (fdx, fdy) = (d.cos() * nx + d.sin() * tx, d.cos() * ny + d.sin() * ty);
    let (pgx, pgy) = (bx - lb / 3.0 * tx, by - lb / 3.0 * ty);
    let (pcx, pcy) = (bx - lb / 2.0 * tx, by - lb / 2.0 * ty);
    // Weight part.
    let m_w = mom(cx, cy, 0.0, gam * area);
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
    let mut m_coh = 0.0;
    if p.cohesion > 0.0 {
        for w in pts.windows(2) {
            let (x0, y0) = w[0];
            let (x1, y1) = w[1];
            // Material slides from b towards d: cohesion on the body points towards b.
            m_coh += mom(
                0.5 * (x0 + x1),
                0.5 * (y0 + y1),
                p.cohesion * (x0 - x1),
                p.cohesion * (y0 - y1),
            );
        }
    }
    let fa = p.adhesion * lb;
    let m_a = mom(0.5 * bx, 0.5 * by, fa * tx, fa * ty);
    let arm_c = mom(pcx, pcy, fdx, fdy);
    let f_c = -(m_fdc + m_q + m_coh + m_a) / arm_c;
    if !(f_g.is_finite() && f_c.is_finite()) {
        return None;
    }
    let e = (dx + dy / mu.tan(), 0.0);
    Some(Geo {
        f_g,
        f_c,
        ox,
        oy,
        r0,
        th1,
        pts,
        e,
    })
}

/// Ohde's log-spiral blade force, minimised over the spiral centre on line `ad`.
/// Requires `alpha > 45 - phi/2` (otherwise the blade lies inside the Rankine zone and the
/// construction does not exist: use Coulomb).
pub fn logspiral(p: &SoilParams) -> Result<LogSpiralSolution, SoilError> {
    p.validate(90.0)?;
    let mu_deg = 45.0 - 0.5 * p.phi_deg;
    if p.alpha_deg <= mu_deg + 1e-6 {
        return Err(SoilError::NoSolution(format!(
            "log-spiral: alpha = {} deg <= 45 - phi/2 = {mu_deg} deg, the blade lies inside the Rankine zone",
            p.alpha_deg
        )));
    }
    let lb = p.blade_length();
    let obj = |s: f64| {
        // Map s in (-1, 1) to t in (-inf, +inf) with scale of the blade length.
        let t = lb * s / (1.0 - s * s);
        match evaluate(p, t) {
            Some(g) if g.f_g + g.f_c > 0.0 => g.f_g + g.f_c,
            _ => f64::INFINITY,
        }
    };
    let (s_best, _) = minimize_scan(obj, -0.9995, 0.9995, 400, 1e-12)
        .ok_or_else(|| SoilError::NoSolution("log-spiral: no admissible spiral centre".into()))?;
    let t = lb * s_best / (1.0 - s_best * s_best);
    let g = evaluate(p, t)
        .ok_or_else(|| SoilError::NoSolution("log-spiral: degenerate spiral".into()))?;
    let h = p.depth;
    let a = p.alpha();
    let d = p.delta();
    let bwidth = p.width;
    let f = g.f_g + g.f_c;
    let app = (g.f_g * h / 3.0 + g.f_c * h / 2.0) / f;
    let x_tip = h / a.tan();
    let to_tip = |x: f64, y: f64| [x - x_tip, h - y];
    let mut line: Vec<[f64; 2]> = g.pts.iter().map(|&(x, y)| to_tip(x, y)).collect();
    line.push(to_tip(g.e.0, g.e.1));
    let chord = (h).atan2(g.e.0 - x_tip).to_degrees();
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
    })
}
