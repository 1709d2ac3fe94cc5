//! Method of characteristics (Sokolovski; Sec. 2.2, App. C).
//!
//! Internal frame `S`: origin at `O`, the point where the blade meets the free surface
//! (point O of Fig. C.5), `x` forward, `y` DOWN (depth); the blade runs from `O` to the tip
//! `(h cot(alpha), h)`. Shifted mean stress `s = (s1 + s3)/2 + c cot(phi)` (compression
//! positive), `theta` = angle of the major principal stress from `+x` (towards `+y`),
//! `mu = 45 - phi/2`, `k = sin(phi)`:
//!
//! * `xi` lines `dy/dx = tan(theta + mu)`:  `ds + 2 s tan(phi) dtheta = gamma (dy + tan(phi) dx)`
//! * `eta` lines `dy/dx = tan(theta - mu)`: `ds - 2 s tan(phi) dtheta = gamma (dy - tan(phi) dx)`
//!
//! (derived from the equilibrium equations with `sx = s(1 + k cos 2theta) - H`,
//! `sy = s(1 - k cos 2theta) - H`, `txy = s k sin 2theta`, `H = c cot(phi)`).
//!
//! Region I: Rankine passive state under the free surface (`theta = 0`, exact); Region II:
//! a fan of `xi` lines centred on `O`, where `theta` turns from 0 to its blade value;
//! Region III: between the last fan line and the blade. Nodes are intersections of one `xi`
//! and one `eta` line, solved with trapezoidal (averaged) slopes and coefficients by
//! fixed-point iteration (equivalent to the Newton solution of Eqs. C.27-C.32). The outermost
//! `eta` line, through the blade tip, is the rupture line.
//!
//! Note: the thesis brief speaks of "the fan at the blade tip"; with the free surface meeting
//! the blade at its top, the singular point (and fan centre) is the blade top `O`.
//!
//! Small rake angles (`alpha < 90 - eps`, `eps = (delta + asin(sin delta / sin phi))/2`): the
//! fan would have a negative opening; a stress discontinuity from `O` replaces it. For the
//! weighty cohesionless case (`q = c = 0`) the field is self-similar and solved exactly by the
//! polar formulation ([`polar_self_similar`]); with `c`, `ca` or `q` the weightless uniform
//! part (exact) is superposed on it (Terzaghi/Caquot superposition, approximate). Just below
//! the limit (corn 62.9-66 deg) the discontinuity would have to lie beyond the Rankine
//! characteristic ray `45 - phi/2`: there a weak discontinuity on that ray (the field leaving
//! the Rankine state continuously, with a free slope of theta) meets the blade instead, and
//! joins the fan at the limit.

use crate::error::SoilError;
use crate::minimize::bisect;
use crate::params::{BladeForce, SoilParams};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// How the singular cohesionless, unloaded case (`q + c cot(phi) = 0` at `O`) is handled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SurchargeTreatment {
    /// Use the given surcharge as it is (the net starts from `s = 0` at `O` when q = c = 0).
    Direct,
    /// App. C trick: add `q_aux = fraction * gamma * L` (L = blade length) and subtract its
    /// linear share, computed exactly as the weightless solution for `q_aux`.
    Subtract {
        /// q_aux / (gamma L), thesis: 0.02 - 0.1.
        fraction: f64,
    },
    /// Add `q_aux`, `2 q_aux`, `3 q_aux` and extrapolate (quadratically) to the real
    /// surcharge: removes the surcharge share without assuming superposition.
    Extrapolate {
        /// q_aux / (gamma L).
        fraction: f64,
    },
}

/// Options of the characteristics solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CharOptions {
    /// Number of `eta` lines (divisions of the Region-I boundary and of the blade).
    pub n: usize,
    /// Number of fan divisions (Region II).
    pub n_fan: usize,
    /// Treatment of the weighty cohesionless singular case.
    pub surcharge: SurchargeTreatment,
    /// Keep the slip-line field polylines in the result.
    pub keep_field: bool,
}

impl Default for CharOptions {
    fn default() -> Self {
        CharOptions {
            n: 120,
            n_fan: 60,
            surcharge: SurchargeTreatment::Extrapolate { fraction: 0.05 },
            keep_field: false,
        }
    }
}

/// Stress state at one blade node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BladeStress {
    /// Distance from the blade top along the face [m].
    pub l: f64,
    /// Depth below the free surface [m].
    pub depth: f64,
    /// Normal stress of the blade on the material [Pa].
    pub sigma_n: f64,
    /// Shear stress down the face [Pa].
    pub tau: f64,
}

/// Result of the method of characteristics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CharSolution {
    /// Blade force; `rupture_angle_deg` is the chord angle from the tip to the surface end
    /// of the rupture line.
    pub force: BladeForce,
    /// Stresses along the blade (for the real surcharge; Direct treatment or after
    /// subtraction / extrapolation).
    pub blade_stress: Vec<BladeStress>,
    /// `"fan"` (Cartesian net with a fan at O) or `"discontinuity"` (small rake angle).
    pub regime: String,
    /// Angle of the major principal stress at the blade [deg].
    pub theta_blade_deg: f64,
    /// Auxiliary surcharge used by the App. C trick [Pa] (0 if none).
    pub aux_surcharge: f64,
    /// `xi` lines of the field in the tip frame (x forward, y up) [m] (if kept).
    pub xi_lines: Vec<Vec<[f64; 2]>>,
    /// `eta` lines of the field in the tip frame [m] (if kept).
    pub eta_lines: Vec<Vec<[f64; 2]>>,
}

#[derive(Clone, Copy, Debug, Default)]
struct Node {
    x: f64,
    y: f64,
    s: f64,
    th: f64,
}

struct Mat {
    tp: f64,
    k: f64,
    mu: f64,
    gam: f64,
    hh: f64,
    delta: f64,
    ca: f64,
    alpha: f64,
}

impl Mat {
    /// Half-angle omega between the major principal direction and the blade normal.
    fn omega(&self, s: f64) -> f64 {
        let d = self.delta;
        let corr = self.ca - self.hh * d.tan();
        let v = if corr.abs() < 1e-12 * (1.0 + self.ca.abs()) || s <= 0.0 {
            d.sin() / self.k
        } else {
            (d.sin() + d.cos() * corr / s) / self.k
        };
        0.5 * (d + v.clamp(-1.0, 1.0).asin())
    }
    fn theta_blade(&self, s: f64) -> f64 {
        self.alpha - FRAC_PI_2 + self.omega(s)
    }
}

fn intersect(a: &Node, aa: f64, b: &Node, ab: f64) -> (f64, f64) {
    let (dax, day) = (aa.cos(), aa.sin());
    let (dbx, dby) = (ab.cos(), ab.sin());
    let den = dax * dby - day * dbx;
    let lam = ((b.x - a.x) * dby - (b.y - a.y) * dbx) / den;
    (a.x + lam * dax, a.y + lam * day)
}

/// Node at the intersection of the xi line through `a` and the eta line through `b`.
fn interior(m: &Mat, a: &Node, b: &Node) -> Node {
    let mut th = 0.5 * (a.th + b.th);
    let mut s = 0.5 * (a.s + b.s);
    let (mut x, mut y) = (0.5 * (a.x + b.x), 0.5 * (a.y + b.y));
    for _ in 0..60 {
        let (nx, ny) = intersect(a, 0.5 * (a.th + th) + m.mu, b, 0.5 * (b.th + th) - m.mu);
        x = nx;
        y = ny;
        let ga = m.gam * ((y - a.y) + m.tp * (x - a.x));
        let gb = m.gam * ((y - b.y) - m.tp * (x - b.x));
        let sa = 0.5 * (s + a.s);
        let sb = 0.5 * (s + b.s);
        let ra = a.s + 2.0 * m.tp * sa * a.th + ga;
        let rb = b.s - 2.0 * m.tp * sb * b.th + gb;
        let den = 2.0 * m.tp * (sa + sb);
        let th_new = if den.abs() > 1e-300 {
            (ra - rb) / den
        } else {
            th
        };
        let s_new = ra - 2.0 * m.tp * sa * th_new;
        let conv = (th_new - th).abs() < 1e-14 && (s_new - s).abs() <= 1e-13 * (1.0 + s.abs());
        th = th_new;
        s = s_new;
        if conv {
            break;
        }
    }
    Node { x, y, s, th }
}

/// Blade node reached from `b` along an eta line.
fn blade_node(m: &Mat, b: &Node) -> Node {
    let o = Node::default();
    let mut s = b.s;
    let mut th = m.theta_blade(s);
    let (mut x, mut y) = (b.x, b.y);
    for _ in 0..60 {
        let (nx, ny) = intersect(&o, m.alpha, b, 0.5 * (b.th + th) - m.mu);
        x = nx;
        y = ny;
        let gb = m.gam * ((y - b.y) - m.tp * (x - b.x));
        let dth = th - b.th;
        let s_new = (b.s * (1.0 + m.tp * dth) + gb) / (1.0 - m.tp * dth);
        let th_new = m.theta_blade(s_new);
        let conv = (th_new - th).abs() < 1e-14 && (s_new - s).abs() <= 1e-13 * (1.0 + s.abs());
        s = s_new;
        th = th_new;
        if conv {
            break;
        }
    }
    Node { x, y, s, th }
}

struct Net {
    blade: Vec<Node>,
    rupture: Vec<Node>,
    xi: Vec<Vec<Node>>,
    eta: Vec<Vec<Node>>,
}

/// Build the net for Region-I boundary length `l1` and surface load `q` (Pa, real units).
fn build_net(
    m: &Mat,
    q: f64,
    l1: f64,
    n: usize,
    n_fan: usize,
    keep: bool,
) -> Result<Net, SoilError> {
    let k = m.k;
    let s0 = (q + m.hh) / (1.0 - k);
    // Blade angle at O: fixed point of theta_b = theta_blade(s0 exp(2 tp theta_b)).
    let mut thb0 = m.theta_blade(s0);
    for _ in 0..100 {
        thb0 = m.theta_blade(s0 * (2.0 * m.tp * thb0).exp());
    }
    if thb0 < 0.0 {
        return Err(SoilError::Unsupported("negative fan opening".into()));
    }
    let nf = if thb0 < 1e-12 { 0 } else { n_fan.max(1) };
    // Region I boundary (xi line from O at angle mu, theta = 0, exact Rankine values).
    let d: Vec<Node> = (0..=n)
        .map(|i| {
            let l = l1 * i as f64 / n as f64;
            let (x, y) = (l * m.mu.cos(), l * m.mu.sin());
            Node {
                x,
                y,
                s: s0 + m.gam * y / (1.0 - k),
                th: 0.0,
            }
        })
        .collect();
    // Region II: grid[mm][kk], mm = fan ray, kk = eta line.
    let mut prev: Vec<Node> = d.clone();
    let mut xi_lines: Vec<Vec<Node>> = Vec::new();
    if keep {
        xi_lines.push(d.clone());
    }
    let mut eta_lines: Vec<Vec<Node>> = if keep {
        d.iter().map(|p| vec![*p]).collect()
    } else {
        Vec::new()
    };
    for mm in 1..=nf {
        let th = thb0 * mm as f64 / nf as f64;
        let mut cur = Vec::with_capacity(n + 1);
        cur.push(Node {
            x: 0.0,
            y: 0.0,
            s: s0 * (2.0 * m.tp * th).exp(),
            th,
        });
        for kk in 1..=n {
            let nd = interior(m, &cur[kk - 1], &prev[kk]);
            cur.push(nd);
        }
        if keep {
            xi_lines.push(cur.clone());
            for kk in 0..=n {
                eta_lines[kk].push(cur[kk]);
            }
        }
        prev = cur;
    }
    // prev = last fan ray (the xi line from O bounding Region III).
    let degenerate = m.alpha - (thb0 + m.mu) < 1e-9;
    let mut blade = vec![prev[0]];
    if degenerate {
        blade.extend_from_slice(&prev[1..]);
        let rupture = if keep {
            eta_lines[n].clone()
        } else {
            Vec::new()
        };
        let mut rup = rupture;
        if !keep {
            // Rebuild the eta line n cheaply is not possible without the field: keep minimal.
            rup = vec![d[n], prev[n]];
        }
        return Ok(Net {
            blade,
            rupture: rup,
            xi: xi_lines,
            eta: eta_lines,
        });
    }
    // Region III. row[j] = node on the xi line from blade node j (j = 0: last fan ray),
    // current front along eta line kk.
    let mut front: Vec<Node> = prev.clone(); // front[j] = latest node on xi line j
    let mut rupture = Vec::new();
    // xi line j in region III: the j = 0 line is `prev` itself.
    let mut xi3: Vec<Vec<Node>> = if keep {
        vec![Vec::new(); n + 1]
    } else {
        Vec::new()
    };
    for kk in 1..=n {
        // Walk along eta line kk: start at prev[kk] (on xi line 0).
        let mut along = prev[kk];
        let mut eta_k = Vec::new();
        if keep || kk == n {
            eta_k.push(along);
        }
        for j in 1..kk {
            // Node on xi line j and eta line kk: A = front[j] (xi line j), B = along.
            let nd = interior(m, &front[j], &along);
            front[j] = nd;
            if keep {
                xi3[j].push(nd);
            }
            along = nd;
            if keep || kk == n {
                eta_k.push(nd);
            }
        }
        let w = blade_node(m, &along);
        front[kk] = w;
        if keep {
            xi3[kk].push(w);
        }
        blade.push(w);
        if keep || kk == n {
            eta_k.push(w);
        }
        if keep {
            eta_lines[kk].extend_from_slice(&eta_k[1..]);
        }
        if kk == n {
            rupture = eta_k;
        }
    }
    if keep {
        for (j, line) in xi3.into_iter().enumerate().skip(1) {
            let mut l = vec![blade[j]];
            l.extend(line.into_iter().skip(1));
            xi_lines.push(l);
        }
        rupture = eta_lines[n].clone();
    } else {
        let mut r = vec![d[n]];
        r.extend(rupture);
        rupture = r;
    }
    Ok(Net {
        blade,
        rupture,
        xi: xi_lines,
        eta: eta_lines,
    })
}

/// Normal force, shear force (per width) and moment about the tip from blade nodes.
fn integrate_blade(m: &Mat, blade: &[Node], lb: f64) -> (f64, f64, f64, Vec<BladeStress>) {
    let stresses: Vec<BladeStress> = blade
        .iter()
        .map(|w| {
            let om = w.th - (m.alpha - FRAC_PI_2);
            let sn = w.s * (1.0 + m.k * (2.0 * om).cos()) - m.hh;
            let tau = w.s * m.k * (2.0 * om).sin();
            BladeStress {
                l: w.x.hypot(w.y),
                depth: w.y,
                sigma_n: sn,
                tau,
            }
        })
        .collect();
    let (mut fnn, mut fs, mut mt) = (0.0, 0.0, 0.0);
    for w in stresses.windows(2) {
        let dl = w[1].l - w[0].l;
        fnn += 0.5 * (w[0].sigma_n + w[1].sigma_n) * dl;
        fs += 0.5 * (w[0].tau + w[1].tau) * dl;
        mt += 0.5 * (w[0].sigma_n * (lb - w[0].l) + w[1].sigma_n * (lb - w[1].l)) * dl;
    }
    (fnn, fs, mt, stresses)
}

struct Raw {
    fnn: f64,
    fs: f64,
    mt: f64,
    stress: Vec<BladeStress>,
    net: Net,
    thb: f64,
}

fn solve_fan(
    m: &Mat,
    q: f64,
    lb: f64,
    n: usize,
    n_fan: usize,
    keep: bool,
) -> Result<Raw, SoilError> {
    let mut l1 = lb;
    let mut net = build_net(m, q, l1, n, n_fan, false)?;
    for _ in 0..60 {
        let reach = net.blade.last().map(|w| w.x.hypot(w.y)).unwrap_or(0.0);
        if !(reach.is_finite() && reach > 0.0) {
            return Err(SoilError::NoSolution(
                "characteristics: the net does not reach the blade".into(),
            ));
        }
        if (reach / lb - 1.0).abs() < 1e-12 {
            break;
        }
        l1 *= lb / reach;
        net = build_net(m, q, l1, n, n_fan, false)?;
    }
    if keep {
        net = build_net(m, q, l1, n, n_fan, true)?;
    }
    let (fnn, fs, mt, stress) = integrate_blade(m, &net.blade, lb);
    let thb = net.blade[0].th;
    Ok(Raw {
        fnn,
        fs,
        mt,
        stress,
        net,
        thb,
    })
}

fn mat(p: &SoilParams) -> Mat {
    let ph = p.phi();
    Mat {
        tp: ph.tan(),
        k: ph.sin(),
        mu: FRAC_PI_4 - 0.5 * ph,
        gam: p.gamma(),
        hh: p.cohesion / ph.tan(),
        // delta = phi makes the blade a slip line (Region III vanishes); the limit
        // delta -> phi is continuous, so a rough blade is solved at delta = phi (1 - 1e-6).
        delta: p.delta().min(ph * (1.0 - 1e-6)),
        ca: p.adhesion,
        alpha: p.alpha(),
    }
}

/// Opening of the fan at O for surface stress `s0` (negative: small rake angle).
fn fan_opening(m: &Mat, s0: f64) -> f64 {
    let mut thb0 = m.theta_blade(s0);
    for _ in 0..100 {
        thb0 = m.theta_blade(s0 * (2.0 * m.tp * thb0.max(0.0)).exp());
    }
    thb0
}

/// Exact weightless solution for a uniform surface load `q` (+ cohesion via `H`):
/// blade normal and shear stress (uniform along the blade). Fan or discontinuity.
fn weightless_blade_stress(m: &Mat, q: f64) -> Result<(f64, f64), SoilError> {
    let s0 = (q + m.hh) / (1.0 - m.k);
    if s0 <= 0.0 {
        return Ok((0.0, 0.0));
    }
    let thb = fan_opening(m, s0);
    let s_b = if thb >= 0.0 {
        s0 * (2.0 * m.tp * thb).exp()
    } else {
        // Uniform states and a straight discontinuity: the jump from state 1 (theta = 0)
        // must land on theta = theta_b(s2).
        let target = |wd: f64| -> f64 {
            match jump(m.k, 0.0, s0, wd) {
                Some((th2, s2)) => wrap(th2 - m.theta_blade(s2)),
                None => f64::NAN,
            }
        };
        let wd = scan_root(target, 1e-6, m.alpha - 1e-9)
            .ok_or_else(|| SoilError::NoSolution("weightless discontinuity not found".into()))?;
        jump(m.k, 0.0, s0, wd).map(|(_, s2)| s2).unwrap_or(f64::NAN)
    };
    let om = m.omega(s_b);
    let sn = s_b * (1.0 + m.k * (2.0 * om).cos()) - m.hh;
    let tau = s_b * m.k * (2.0 * om).sin();
    Ok((sn, tau))
}

fn wrap(a: f64) -> f64 {
    // to (-pi/2, pi/2]
    let mut x = a % PI;
    if x > FRAC_PI_2 {
        x -= PI;
    }
    if x <= -FRAC_PI_2 {
        x += PI;
    }
    x
}

/// Stress jump across a ray at angle `wd`: from state (theta1, s1) to the other yield state
/// with the same traction. Returns (theta2, s2).
fn jump(k: f64, th1: f64, s1: f64, wd: f64) -> Option<(f64, f64)> {
    let nu = wd + FRAC_PI_2;
    let psi1 = th1 - nu;
    let nn = s1 * (1.0 + k * (2.0 * psi1).cos());
    let ss = s1 * k * (2.0 * psi1).sin();
    let rho = ss.atan2(nn);
    let v = rho.sin() / k;
    if v.abs() > 1.0 {
        return None;
    }
    let c1 = rho + v.asin();
    let c2 = rho + PI - v.asin();
    // state 1 has 2 psi1 (mod 2 pi); pick the other candidate.
    let dist = |c: f64| {
        let mut e = (c - 2.0 * psi1) % (2.0 * PI);
        if e < 0.0 {
            e += 2.0 * PI;
        }
        e.min(2.0 * PI - e)
    };
    let two_psi2 = if dist(c1) > dist(c2) { c1 } else { c2 };
    let s2 = nn / (1.0 + k * two_psi2.cos());
    if !(s2.is_finite() && s2 > 0.0) {
        return None;
    }
    Some((nu + 0.5 * two_psi2, s2))
}

/// The first root of `f` in [a, b]: a scan of 400 equal steps, then (no sign change found)
/// steps shrinking geometrically towards `b`, down to 1e-12 of the range: near the small-rake
/// limit the stress discontinuity lies within a hundredth of a degree of the Rankine
/// characteristic (the range's end), closer than the equal steps resolve (corn at alpha 62 deg:
/// 0.01 deg from it, where the equal steps' last finite point is 0.08 deg away).
fn scan_root<F: FnMut(f64) -> f64>(mut f: F, a: f64, b: f64) -> Option<f64> {
    let n = 400;
    let mut xp = a;
    let mut fp = f(a);
    let mut last_finite = (a, fp);
    let crossed = |fp: f64, fx: f64| {
        fp.is_finite() && fx.is_finite() && fp * fx <= 0.0 && (fp - fx).abs() < 1.0
    };
    for i in 1..=n {
        let x = a + (b - a) * i as f64 / n as f64;
        let fx = f(x);
        if crossed(fp, fx) {
            return bisect(&mut f, xp, x, 1e-14);
        }
        if fx.is_finite() {
            last_finite = (x, fx);
        }
        xp = x;
        fp = fx;
    }
    let (mut xp, mut fp) = last_finite;
    let span = b - xp;
    for i in 1..=120 {
        let x = b - span * 10f64.powf(-(i as f64) / 10.0);
        let fx = f(x);
        if crossed(fp, fx) {
            return bisect(&mut f, xp, x, 1e-14);
        }
        if fx.is_finite() {
            (xp, fp) = (x, fx);
        }
    }
    None
}

/// Self-similar (q = c = ca = 0) polar solution `s = gamma r p(omega)`, `theta(omega)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolarSolution {
    /// Passive coefficient of the delta-inclined resultant, F / (0.5 gamma h^2).
    pub kp: f64,
    /// Ray angle of the stress discontinuity from the surface [deg].
    pub discontinuity_deg: f64,
    /// Samples (omega, p, theta) from the discontinuity to the blade [rad, -, rad].
    pub profile: Vec<[f64; 3]>,
}

/// The polar ODEs as the linear system M [p', theta'] = r at (omega, p, theta): the rows
/// ((m11, m12, r1), (m21, m22, r2)).
fn polar_system(k: f64, w: f64, p: f64, th: f64) -> [[f64; 3]; 2] {
    let a = 2.0 * th - w;
    [
        [
            -w.sin() + k * a.sin(),
            2.0 * k * p * a.cos(),
            -p * (w.cos() + k * a.cos()),
        ],
        [
            w.cos() - k * a.cos(),
            2.0 * k * p * a.sin(),
            1.0 - p * (w.sin() + k * a.sin()),
        ],
    ]
}

fn polar_rhs(k: f64, w: f64, p: f64, th: f64) -> Option<(f64, f64)> {
    let [[m11, m12, r1], [m21, m22, r2]] = polar_system(k, w, p, th);
    let det = m11 * m22 - m12 * m21;
    if det.abs() < 1e-12 * (1.0 + p.abs()) {
        return None;
    }
    Some(((r1 * m22 - m12 * r2) / det, (m11 * r2 - m21 * r1) / det))
}

/// The polar ODEs marched by 4th-order Runge-Kutta from the ray `w0` (state `p0`, `th0`) to the
/// blade ray `alpha` in `steps` steps; the samples (omega, p, theta) with `keep`.
fn polar_march(
    k: f64,
    (w0, p0, th0): (f64, f64, f64),
    alpha: f64,
    steps: usize,
    keep: bool,
) -> Option<(f64, f64, Vec<[f64; 3]>)> {
    let (mut p, mut th) = (p0, th0);
    let hstep = (alpha - w0) / steps as f64;
    let mut w = w0;
    let mut prof = Vec::new();
    if keep {
        prof.push([w, p, th]);
    }
    for _ in 0..steps {
        let (k1p, k1t) = polar_rhs(k, w, p, th)?;
        let (k2p, k2t) = polar_rhs(
            k,
            w + 0.5 * hstep,
            p + 0.5 * hstep * k1p,
            th + 0.5 * hstep * k1t,
        )?;
        let (k3p, k3t) = polar_rhs(
            k,
            w + 0.5 * hstep,
            p + 0.5 * hstep * k2p,
            th + 0.5 * hstep * k2t,
        )?;
        let (k4p, k4t) = polar_rhs(k, w + hstep, p + hstep * k3p, th + hstep * k3t)?;
        p += hstep / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
        th += hstep / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
        w += hstep;
        if !(p.is_finite() && th.is_finite() && p > 0.0) {
            return None;
        }
        if keep {
            prof.push([w, p, th]);
        }
    }
    Some((p, th, prof))
}

/// The Rankine zone up to a stress discontinuity on the ray `wd`, then the polar ODEs.
fn polar_integrate(
    k: f64,
    wd: f64,
    alpha: f64,
    steps: usize,
    keep: bool,
) -> Option<(f64, f64, Vec<[f64; 3]>)> {
    let p1 = wd.sin() / (1.0 - k);
    let (th2, s2) = jump(k, 0.0, p1, wd)?;
    polar_march(k, (wd, s2, th2), alpha, steps, keep)
}

/// The Rankine zone up to its characteristic ray mu = 45 - phi/2, then the polar ODEs leaving
/// it continuously with the slope d(theta)/d(omega) = `t` (a weak discontinuity on the ray):
/// the ODEs are singular there (the ray is a characteristic), so the slope is free and p' follows
/// from the one independent row. `t` = 0 is the Rankine state itself; `t` -> -infinity the
/// limit of a stress discontinuity on the ray. Between the rake at which the discontinuity reaches
/// the ray and the small-rake limit (corn: 62.9 and 66 deg) this family meets the blade.
fn polar_branch(
    k: f64,
    t: f64,
    alpha: f64,
    steps: usize,
    keep: bool,
) -> Option<(f64, f64, Vec<[f64; 3]>)> {
    let mu = FRAC_PI_4 - 0.5 * k.asin();
    let pr = mu.sin() / (1.0 - k);
    let [[m11, m12, r1], _] = polar_system(k, mu, pr, 0.0);
    let pd = (r1 - m12 * t) / m11;
    // Leave the singular ray by a step short enough for the linear start (theta = e t small).
    let e = 1e-7 * (alpha - mu) / (1.0 + t.abs()).sqrt();
    polar_march(k, (mu + e, pr + e * pd, e * t), alpha, steps, keep)
}

/// Exact self-similar solution for weighty cohesionless soil (q = c = ca = 0) at a small rake
/// angle (`alpha < 90 - eps`): Rankine zone, stress discontinuity along a ray from `O`,
/// then the polar ODEs in the ray angle (4th-order Runge-Kutta, `steps` steps) up to the
/// blade, the discontinuity angle found by bisection so that the blade condition holds.
pub fn polar_self_similar(
    phi_deg: f64,
    delta_deg: f64,
    alpha_deg: f64,
    steps: usize,
) -> Result<PolarSolution, SoilError> {
    let p = SoilParams::granular(phi_deg, delta_deg, alpha_deg, 1.0);
    p.validate(90.0)?;
    let m = mat(&p);
    let eps = m.omega(1.0);
    if m.alpha > FRAC_PI_2 - eps {
        return Err(SoilError::Unsupported(format!(
            "polar discontinuity solution needs alpha < 90 - eps = {:.4} deg",
            (FRAC_PI_2 - eps).to_degrees()
        )));
    }
    let thb = m.alpha - FRAC_PI_2 + eps;
    let steps = steps.max(10);
    let target = |wd: f64| -> f64 {
        match polar_integrate(m.k, wd, m.alpha, steps / 4 + 10, false) {
            Some((_, th, _)) => wrap(th - thb),
            None => f64::NAN,
        }
    };
    let upper = m.alpha.min(m.mu) - 1e-9;
    let target_full = |wd: f64| -> f64 {
        match polar_integrate(m.k, wd, m.alpha, steps, false) {
            Some((_, th, _)) => wrap(th - thb),
            None => f64::NAN,
        }
    };
    // The root of the coarse integration, refined with the full step count in a bracket around
    // it, else by a scan from a little below it to the range's end (near the small-rake limit
    // the root lies within the coarse scan's last steps of the end, where the bracket leaves
    // the finite range); a root that does not meet the blade condition to 1e-9 rad is none.
    let span = (upper - 1e-6) / 400.0;
    let discontinuity = scan_root(target, 1e-6, upper)
        .and_then(|wd0| {
            let lo = (wd0 - 2.0 * span).max(1e-6);
            bisect(target_full, lo, (wd0 + 2.0 * span).min(upper), 1e-15)
                .or_else(|| scan_root(target_full, lo, upper))
        })
        .filter(|&wd| target_full(wd).abs() < 1e-9);
    let (wd, (pb, _, prof)) = match discontinuity {
        Some(wd) => {
            let solved = polar_integrate(m.k, wd, m.alpha, steps, true)
                .ok_or_else(|| SoilError::NoSolution("polar integration failed".into()))?;
            (wd, solved)
        }
        None if m.alpha > m.mu => {
            // No discontinuity meets the blade: the weak discontinuity on the ray mu does.
            let target_branch = |t: f64| -> f64 {
                match polar_branch(m.k, t, m.alpha, steps, false) {
                    Some((_, th, _)) => wrap(th - thb),
                    None => f64::NAN,
                }
            };
            // Slopes from 0 (the Rankine state) to -1e9 (towards the discontinuity's limit).
            let mut prev = (0.0, target_branch(0.0));
            let mut root = None;
            for j in -32..=36 {
                let t = -(10f64.powf(j as f64 / 4.0));
                let cur = (t, target_branch(t));
                if prev.1.is_finite() && cur.1.is_finite() && prev.1 * cur.1 <= 0.0 {
                    root = bisect(target_branch, cur.0, prev.0, 1e-13);
                    break;
                }
                prev = cur;
            }
            let t = root.ok_or_else(|| {
                SoilError::NoSolution(
                    "polar: neither a stress discontinuity nor a weak one on the Rankine characteristic satisfies the blade condition".into(),
                )
            })?;
            let solved = polar_branch(m.k, t, m.alpha, steps, true)
                .ok_or_else(|| SoilError::NoSolution("polar integration failed".into()))?;
            (m.mu, solved)
        }
        None => {
            return Err(SoilError::NoSolution(
                "polar: no stress discontinuity satisfies the blade condition".into(),
            ))
        }
    };
    // sigma_n = gamma r pb (1 + k cos 2 eps); F = sigma_n-resultant / cos(delta) over L = h/sin a.
    let lb = 1.0 / m.alpha.sin();
    let fnn = pb * (1.0 + m.k * (2.0 * eps).cos()) * 0.5 * lb * lb;
    let kp = fnn / m.delta.cos() / 0.5;
    Ok(PolarSolution {
        kp,
        discontinuity_deg: wd.to_degrees(),
        profile: prof,
    })
}

/// Method of characteristics with default options (120 eta lines, 60 fan divisions,
/// surcharge extrapolation with q_aux = 0.05 gamma L where needed).
pub fn characteristics(p: &SoilParams) -> Result<CharSolution, SoilError> {
    characteristics_with(p, &CharOptions::default())
}

/// Method of characteristics with explicit options.
pub fn characteristics_with(p: &SoilParams, o: &CharOptions) -> Result<CharSolution, SoilError> {
    p.validate(90.0)?;
    if o.n < 2 || o.n_fan < 1 {
        return Err(SoilError::range(
            "n",
            o.n as f64,
            "",
            "n >= 2 and n_fan >= 1",
        ));
    }
    let m = mat(p);
    let lb = p.blade_length();
    let h = p.depth;
    let bw = p.width;
    let s0 = (p.surcharge + m.hh) / (1.0 - m.k);
    let eps_const = m.omega(if s0 > 0.0 { s0 } else { 1.0 });
    let thb_probe = fan_opening(&m, if s0 > 0.0 { s0 } else { 1.0 });
    let x_tip = h / m.alpha.tan();
    let to_tip = |n: &Node| [n.x - x_tip, h - n.y];

    if thb_probe < 0.0 {
        // Small rake angle: stress discontinuity. Weighty part (exact, self-similar) plus the
        // exact weightless part for q and c (superposition).
        let pol = polar_self_similar(p.phi_deg, p.delta_deg, p.alpha_deg, 4000)?;
        let fn_g = pol.kp * p.delta().cos() * 0.5 * m.gam * h * h;
        let fs_g = fn_g * p.delta().tan();
        let (sn_u, tau_u) = weightless_blade_stress(&m, p.surcharge)?;
        let fn_u = sn_u * lb;
        let fs_u = tau_u * lb;
        let fnn = (fn_g + fn_u) * bw;
        let fs = (fs_g + fs_u) * bw;
        let app = (fn_g * h / 3.0 + fn_u * h / 2.0) / (fn_g + fn_u);
        // Rupture line: eta line through the tip, traced through theta(omega).
        let line = trace_polar_rupture(&m, &pol, h);
        let chord = line
            .last()
            .map(|e| h.atan2(e[0]).to_degrees())
            .unwrap_or(f64::NAN);
        let force = BladeForce::from_normal_shear(
            "characteristics",
            p,
            fnn,
            fs,
            app,
            if chord.is_finite() { Some(chord) } else { None },
            line,
        )?;
        let blade_stress = (0..=o.n)
            .map(|i| {
                let l = lb * i as f64 / o.n as f64;
                let depth = l * m.alpha.sin();
                let sg = fn_g * 2.0 / (lb * lb) * l;
                BladeStress {
                    l,
                    depth,
                    sigma_n: sg + sn_u,
                    tau: sg * p.delta().tan() + tau_u,
                }
            })
            .collect();
        return Ok(CharSolution {
            force,
            blade_stress,
            regime: "discontinuity".into(),
            theta_blade_deg: (m.alpha - FRAC_PI_2 + eps_const).to_degrees(),
            aux_surcharge: 0.0,
            xi_lines: Vec::new(),
            eta_lines: Vec::new(),
        });
    }

    let needs_trick = p.surcharge + m.hh < 0.02 * m.gam * lb;
    let treat = if needs_trick {
        o.surcharge
    } else {
        SurchargeTreatment::Direct
    };
    let (fnn, fs, mt, stress, raw, qaux) = match treat {
        SurchargeTreatment::Direct => {
            let r = solve_fan(&m, p.surcharge, lb, o.n, o.n_fan, o.keep_field)?;
            (r.fnn, r.fs, r.mt, r.stress.clone(), r, 0.0)
        }
        SurchargeTreatment::Subtract { fraction } => {
            let qa = fraction * m.gam * lb;
            let r = solve_fan(&m, p.surcharge + qa, lb, o.n, o.n_fan, o.keep_field)?;
            let (sn1, t1) = weightless_blade_stress(&m, p.surcharge + qa)?;
            let (sn0, t0) = weightless_blade_stress(&m, p.surcharge)?;
            let (dsn, dt) = (sn1 - sn0, t1 - t0);
            let st: Vec<BladeStress> = r
                .stress
                .iter()
                .map(|b| BladeStress {
                    sigma_n: b.sigma_n - dsn,
                    tau: b.tau - dt,
                    ..*b
                })
                .collect();
            (
                r.fnn - dsn * lb,
                r.fs - dt * lb,
                r.mt - dsn * lb * lb / 2.0,
                st,
                r,
                qa,
            )
        }
        SurchargeTreatment::Extrapolate { fraction } => {
            let qa = fraction * m.gam * lb;
            // Quadratic extrapolation from q + qa, q + 2 qa, q + 3 qa to q.
            let r1 = solve_fan(&m, p.surcharge + qa, lb, o.n, o.n_fan, o.keep_field)?;
            let r2 = solve_fan(&m, p.surcharge + 2.0 * qa, lb, o.n, o.n_fan, false)?;
            let r3 = solve_fan(&m, p.surcharge + 3.0 * qa, lb, o.n, o.n_fan, false)?;
            let ex = |a: f64, b: f64, c: f64| 3.0 * a - 3.0 * b + c;
            let st: Vec<BladeStress> = r1
                .stress
                .iter()
                .zip(r2.stress.iter().zip(r3.stress.iter()))
                .map(|(a, (b, c))| BladeStress {
                    sigma_n: ex(a.sigma_n, b.sigma_n, c.sigma_n),
                    tau: ex(a.tau, b.tau, c.tau),
                    ..*a
                })
                .collect();
            (
                ex(r1.fnn, r2.fnn, r3.fnn),
                ex(r1.fs, r2.fs, r3.fs),
                ex(r1.mt, r2.mt, r3.mt),
                st,
                r1,
                qa,
            )
        }
    };
    if fnn.is_nan() || fnn <= 0.0 {
        return Err(SoilError::NoSolution(
            "characteristics: non-positive normal force".into(),
        ));
    }
    let dist_tip = mt / fnn;
    let app = dist_tip * m.alpha.sin();
    // Rupture line: eta line n from the tip back to the surface (Region I straight part).
    let mut line: Vec<[f64; 2]> = raw.net.rupture.iter().rev().map(to_tip).collect();
    if let Some(dn) = raw.net.rupture.first() {
        let e = Node {
            x: dn.x + dn.y / m.mu.tan(),
            y: 0.0,
            ..*dn
        };
        line.push(to_tip(&e));
    }
    let chord = line.last().map(|e| h.atan2(e[0]).to_degrees());
    let force =
        BladeForce::from_normal_shear("characteristics", p, fnn * bw, fs * bw, app, chord, line)?;
    let conv = |ls: &Vec<Vec<Node>>| -> Vec<Vec<[f64; 2]>> {
        ls.iter().map(|l| l.iter().map(to_tip).collect()).collect()
    };
    Ok(CharSolution {
        force,
        blade_stress: stress,
        regime: "fan".into(),
        theta_blade_deg: raw.thb.to_degrees(),
        aux_surcharge: qaux,
        xi_lines: conv(&raw.net.xi),
        eta_lines: conv(&raw.net.eta),
    })
}

fn trace_polar_rupture(m: &Mat, pol: &PolarSolution, h: f64) -> Vec<[f64; 2]> {
    // Frame S; start at the tip and follow the eta direction upwards.
    let wd = pol.discontinuity_deg.to_radians();
    let theta_at = |w: f64| -> f64 {
        if w <= wd {
            return 0.0;
        }
        let pr = &pol.profile;
        let i = pr.partition_point(|r| r[0] < w).clamp(1, pr.len() - 1);
        let (a, b) = (pr[i - 1], pr[i]);
        let t = ((w - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
        a[2] + t * (b[2] - a[2])
    };
    let x_tip = h / m.alpha.tan();
    let (mut x, mut y) = (x_tip, h);
    let mut out = vec![[0.0, 0.0]];
    let step = h / 2000.0;
    for _ in 0..200_000 {
        let w = y.atan2(x);
        let dir = theta_at(w) - m.mu;
        let (mut dx, mut dy) = (dir.cos(), dir.sin());
        if dy > 0.0 {
            dx = -dx;
            dy = -dy;
        }
        x += step * dx;
        y += step * dy;
        if y <= 0.0 {
            out.push([x - x_tip, h]);
            break;
        }
        out.push([x - x_tip, h - y]);
    }
    out
}
