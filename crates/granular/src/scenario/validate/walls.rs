//! `[[walls]]`: bodies, their motion, servo and free degrees of freedom, and their elements.

use super::*;

/// `[[walls]]`, `[[blades]]` and `[[buckets]]`: bodies, elements, motions, the tools.
pub(super) fn walls(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    unique(
        root("walls"),
        s.walls.iter().map(|w| w.name.as_str()),
        "wall",
    )?;
    for (i, w) in s.walls.iter().enumerate() {
        let p = root("walls").i(i);
        point(p.k("position"), w.position)?;
        if w.velocity.is_some() && w.profile.is_some() {
            return bad(p.k("profile"), "give velocity or profile, not both");
        }
        if let Some(v) = w.velocity {
            for (c, x) in v.iter().enumerate() {
                finite(p.k("velocity").i(c), *x)?;
            }
        }
        if let Some(pr) = &w.profile {
            profile(p.k("profile"), pr)?;
        }
        if let Some(sv) = &w.servo {
            let q = p.k("servo");
            if w.free.contains(&sv.axis.dof()) {
                return bad(q.k("axis"), format!("\"{}\" is also listed in free: a degree of freedom is free or servo-controlled, not both", sv.axis));
            }
            positive(q.k("target_stress"), sv.target_stress, "target stress [Pa]")?;
            positive(q.k("length"), sv.length, "loaded length [m]")?;
            positive(q.k("max_speed"), sv.max_speed, "largest speed [m/s]")?;
            if sv.direction != 1.0 && sv.direction != -1.0 {
                return bad(q.k("direction"), format!("direction = {} is invalid: expected +1 or -1 (the direction in which the wall pushes into the material)", sv.direction));
            }
            if !(sv.relaxation > 0.0 && sv.relaxation <= 1.0) {
                return bad(
                    q.k("relaxation"),
                    format!(
                        "relaxation = {} is invalid: expected 0 < relaxation <= 1",
                        sv.relaxation
                    ),
                );
            }
            if !(sv.velocity_memory >= 0.0 && sv.velocity_memory < 1.0) {
                return bad(
                    q.k("velocity_memory"),
                    format!(
                        "velocity_memory = {} is invalid: expected 0 <= velocity_memory < 1 (the fraction of the wall's last velocity carried over; 1 or more never lets the wall stop)",
                        sv.velocity_memory
                    ),
                );
            }
        }
        let mut seen = Vec::new();
        for (k, f) in w.free.iter().enumerate() {
            if seen.contains(&f) {
                return bad(p.k("free").i(k), format!("\"{f}\" is listed twice"));
            }
            seen.push(f);
        }
        if w.free.is_empty() {
            forbid(
                p.k("mass"),
                &w.mass,
                "mass is for bodies with free degrees of freedom (free = [...])",
            )?;
            forbid(
                p.k("inertia"),
                &w.inertia,
                "inertia is for bodies with a free rotation",
            )?;
            if w.load != [0.0; 3] {
                return bad(
                    p.k("load"),
                    "a load acts on free degrees of freedom only (free = [...])",
                );
            }
        } else {
            positive(
                p.k("mass"),
                need(
                    p.clone(),
                    w.mass,
                    "mass [kg] of a body with free degrees of freedom",
                )?,
                "mass [kg]",
            )?;
            if w.free.contains(&Dof::Rotation) {
                positive(
                    p.k("inertia"),
                    need(
                        p.clone(),
                        w.inertia,
                        "inertia [kg m^2] of a body free to rotate",
                    )?,
                    "inertia [kg m^2]",
                )?;
            } else if let Some(v) = w.inertia {
                non_negative(p.k("inertia"), v, "inertia")?;
            }
            for (c, x) in w.load.iter().enumerate() {
                finite(p.k("load").i(c), *x)?;
            }
        }
        if w.elements.is_empty() {
            return bad(
                p.k("elements"),
                "expected at least one [[walls.elements]] entry",
            );
        }
        for (k, e) in w.elements.iter().enumerate() {
            element(&p.k("elements").i(k), e, &material)?;
        }
    }

    tools(s, &material)?;
    Ok(())
}

pub(super) fn element<'a>(
    p: &KeyPath,
    e: &ElementSpec,
    material: &dyn Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid>,
) -> Result<(), Invalid> {
    let m = material(p.k("material"), &e.material)?;
    if !m.rigid {
        return bad(
            p.k("material"),
            format!(
                "\"{}\" is a particle material: expected a rigid wall material (rigid = true)",
                m.name
            ),
        );
    }
    let t = e.kind;
    let only = |key: &str, present: bool, kinds: &str| -> Result<(), Invalid> {
        if present {
            bad(
                p.k(key),
                format!("{key} is for type = {kinds}, not \"{t}\""),
            )
        } else {
            Ok(())
        }
    };
    let is = |k: ElementType| t == k;
    only(
        "start",
        e.start.is_some() && !is(ElementType::Segment),
        "\"segment\"",
    )?;
    only(
        "end",
        e.end.is_some() && !is(ElementType::Segment),
        "\"segment\"",
    )?;
    only(
        "centre",
        e.centre.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "radius",
        e.radius.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "start_angle",
        e.start_angle.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "sweep",
        e.sweep.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "inner",
        e.inner.is_some() && !is(ElementType::Arc),
        "\"arc\"",
    )?;
    only(
        "points",
        e.points.is_some() && !is(ElementType::Polyline),
        "\"polyline\"",
    )?;
    only(
        "closed",
        e.closed.is_some() && !is(ElementType::Polyline),
        "\"polyline\"",
    )?;
    only("lo", e.lo.is_some() && !is(ElementType::Box), "\"box\"")?;
    only("hi", e.hi.is_some() && !is(ElementType::Box), "\"box\"")?;
    only("lid", e.lid.is_some() && !is(ElementType::Box), "\"box\"")?;
    if let Some(part) = &e.part {
        if is(ElementType::Box) {
            return bad(
                p.k("part"),
                "a box names its parts left, floor, right (and top)",
            );
        }
        if part.is_empty() {
            return bad(p.k("part"), "expected a non-empty part name");
        }
        ident(p.k("part"), part)?;
    }
    match t {
        ElementType::Segment => {
            let a = need(p.clone(), e.start, "start = [x, y] of the segment")?;
            let b = need(p.clone(), e.end, "end = [x, y] of the segment")?;
            point(p.k("start"), a)?;
            point(p.k("end"), b)?;
            if a == b {
                return bad(p.k("end"), "expected end different from start");
            }
        }
        ElementType::Arc => {
            point(
                p.k("centre"),
                need(p.clone(), e.centre, "centre = [x, y] of the arc")?,
            )?;
            positive(
                p.k("radius"),
                need(p.clone(), e.radius, "radius [m] of the arc")?,
                "radius [m]",
            )?;
            finite(
                p.k("start_angle"),
                need(p.clone(), e.start_angle, "start_angle [rad] of the arc")?,
            )?;
            let sw = need(p.clone(), e.sweep, "sweep [rad] of the arc")?;
            if !(sw > 0.0 && sw <= 2.0 * std::f64::consts::PI) {
                return bad(
                    p.k("sweep"),
                    format!("{sw} is invalid: expected 0 < sweep <= 2 pi [rad]"),
                );
            }
        }
        ElementType::Polyline => {
            let pts = e.points.as_ref().ok_or_else(|| {
                (
                    p.clone(),
                    "missing: points = [[x, y], ...] of the polyline".to_string(),
                )
            })?;
            if pts.len() < 2 {
                return bad(
                    p.k("points"),
                    format!("{} point(s): expected at least 2", pts.len()),
                );
            }
            for (k, q) in pts.iter().enumerate() {
                point(p.k("points").i(k), *q)?;
                if k > 0 && *q == pts[k - 1] {
                    return bad(
                        p.k("points").i(k),
                        "repeats the previous point: expected distinct consecutive points",
                    );
                }
            }
        }
        ElementType::Box => {
            let lo = need(p.clone(), e.lo, "lo = [x0, y0] of the box")?;
            let hi = need(p.clone(), e.hi, "hi = [x1, y1] of the box")?;
            point(p.k("lo"), lo)?;
            point(p.k("hi"), hi)?;
            if !(hi[0] > lo[0] && hi[1] > lo[1]) {
                return bad(
                    p.k("hi"),
                    "expected hi above and to the right of lo (x1 > x0, y1 > y0)",
                );
            }
        }
    }
    Ok(())
}
