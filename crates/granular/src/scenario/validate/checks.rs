//! The checks every section uses: finite, positive, points, names, regions, sizes, profiles,
//! keys that must or must not be given.

use super::*;

pub(super) fn finite(path: KeyPath, v: f64) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        bad(path, format!("{v} is not a finite number"))
    }
}

pub(super) fn positive(path: KeyPath, v: f64, what: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(path, format!("{v} is invalid: expected {what} > 0"))
    }
}

pub(super) fn non_negative(path: KeyPath, v: f64, what: &str) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        bad(path, format!("{v} is invalid: expected {what} >= 0"))
    }
}

pub(super) fn point(path: KeyPath, p: [f64; 2]) -> Result<(), Invalid> {
    finite(path.i(0), p[0])?;
    finite(path.i(1), p[1])
}

pub(super) fn unique<'a>(
    path: KeyPath,
    names: impl Iterator<Item = &'a str>,
    what: &str,
) -> Result<(), Invalid> {
    // A set: a file may hold 100,000 named entries (a list's `contains` made that quadratic).
    let mut seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
    for (i, n) in names.enumerate() {
        if n.is_empty() {
            return bad(
                path.i(i).k("name"),
                format!("expected a non-empty {what} name"),
            );
        }
        ident(path.i(i).k("name"), n)?;
        if !seen.insert(n) {
            return bad(
                path.i(i).k("name"),
                format!("\"{n}\" is used twice: expected unique {what} names"),
            );
        }
    }
    Ok(())
}

/// Names become column and dataset names: letters, digits, '_' and '-' only.
pub(super) fn ident(path: KeyPath, name: &str) -> Result<(), Invalid> {
    if name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        Ok(())
    } else {
        bad(
            path,
            format!("\"{name}\" is invalid: expected a name of letters, digits, '_' and '-'"),
        )
    }
}

pub(super) fn region(path: KeyPath, r: [[f64; 2]; 2]) -> Result<(), Invalid> {
    point(path.i(0), r[0])?;
    point(path.i(1), r[1])?;
    if !(r[1][0] > r[0][0] && r[1][1] > r[0][1]) {
        return bad(
            path,
            "expected [[x0, y0], [x1, y1]] with x1 > x0 and y1 > y0",
        );
    }
    Ok(())
}

pub(super) fn size(path: KeyPath, s: &SizeSpec) -> Result<(), Invalid> {
    positive(path.k("min"), s.min, "min")?;
    positive(path.k("max"), s.max, "max")?;
    if s.max < s.min {
        return bad(
            path.k("max"),
            format!("{} is invalid: expected max >= min = {}", s.max, s.min),
        );
    }
    match s.distribution {
        DistributionName::Normal => {
            let Some(mean) = s.mean else {
                return bad(path, "a normal distribution needs mean (and std_dev)");
            };
            let Some(sd) = s.std_dev else {
                return bad(path, "a normal distribution needs std_dev");
            };
            if !(mean >= s.min && mean <= s.max) {
                return bad(
                    path.k("mean"),
                    format!("{mean} is invalid: expected min <= mean <= max"),
                );
            }
            non_negative(path.k("std_dev"), sd, "std_dev")?;
        }
        _ => {
            if s.mean.is_some() {
                return bad(path.k("mean"), "mean is for distribution = \"normal\" only");
            }
            if s.std_dev.is_some() {
                return bad(
                    path.k("std_dev"),
                    "std_dev is for distribution = \"normal\" only",
                );
            }
        }
    }
    Ok(())
}

pub(super) fn profile(path: KeyPath, points: &[[f64; 4]]) -> Result<(), Invalid> {
    if points.is_empty() {
        return bad(path, "expected at least one point [t, vx, vy, omega]");
    }
    for (k, p) in points.iter().enumerate() {
        for (c, v) in p.iter().enumerate() {
            finite(path.i(k).i(c), *v)?;
        }
        if k > 0 && p[0] <= points[k - 1][0] {
            return bad(
                path.i(k).i(0),
                format!(
                    "t = {} is invalid: expected times strictly increasing",
                    p[0]
                ),
            );
        }
    }
    Ok(())
}

pub(super) fn forbid<T>(path: KeyPath, v: &Option<T>, why: &str) -> Result<(), Invalid> {
    if v.is_some() {
        bad(path, format!("not allowed here: {why}"))
    } else {
        Ok(())
    }
}

pub(super) fn need<T: Copy>(path: KeyPath, v: Option<T>, why: &str) -> Result<T, Invalid> {
    match v {
        Some(v) => Ok(v),
        None => bad(path, format!("missing: {why}")),
    }
}
