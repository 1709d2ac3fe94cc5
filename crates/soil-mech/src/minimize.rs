//! 1-D minimisation: coarse scan followed by golden-section refinement.

/// Minimise `f` on `[a, b]`: scan `n` points, then golden-section search in the bracket
/// around the best sample. Non-finite samples are treated as +infinity.
/// Returns `(x_min, f_min)` or `None` if no sample is finite.
pub(crate) fn minimize_scan<F: FnMut(f64) -> f64>(
    mut f: F,
    a: f64,
    b: f64,
    n: usize,
    tol: f64,
) -> Option<(f64, f64)> {
    let n = n.max(3);
    let mut best = (f64::NAN, f64::INFINITY);
    let mut best_i = 0usize;
    let xs: Vec<f64> = (0..n)
        .map(|i| a + (b - a) * (i as f64 + 0.5) / n as f64)
        .collect();
    for (i, &x) in xs.iter().enumerate() {
        let v = f(x);
        if v.is_finite() && v < best.1 {
            best = (x, v);
            best_i = i;
        }
    }
    if !best.1.is_finite() {
        return None;
    }
    let lo = if best_i == 0 { a } else { xs[best_i - 1] };
    let hi = if best_i + 1 == n { b } else { xs[best_i + 1] };
    let (x, v) = golden(&mut f, lo, hi, tol);
    if v.is_finite() && v <= best.1 {
        Some((x, v))
    } else {
        Some(best)
    }
}

/// Golden-section search on `[a, b]`.
pub(crate) fn golden<F: FnMut(f64) -> f64>(
    f: &mut F,
    mut a: f64,
    mut b: f64,
    tol: f64,
) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let fix = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let mut fc = fix(f(c));
    let mut fd = fix(f(d));
    for _ in 0..200 {
        if (b - a).abs() <= tol * (1.0 + c.abs()) {
            break;
        }
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = fix(f(c));
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = fix(f(d));
        }
    }
    if fc < fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

/// Bisection for a sign change of `f` on `[a, b]` (requires `f(a) f(b) <= 0`).
pub(crate) fn bisect<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    tol: f64,
) -> Option<f64> {
    let mut fa = f(a);
    let fb = f(b);
    if !(fa.is_finite() && fb.is_finite()) || fa * fb > 0.0 {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if !fm.is_finite() {
            return None;
        }
        if fa * fm <= 0.0 {
            b = m;
        } else {
            a = m;
            fa = fm;
        }
        if (b - a).abs() < tol {
            break;
        }
    }
    Some(0.5 * (a + b))
}
