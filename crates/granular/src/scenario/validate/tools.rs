//! `[[blades]]` and `[[buckets]]`: the rig's tools, their motion and where they are placed.

use super::*;

/// Checks that a velocity or profile suits the tool's arm.
pub(super) fn tool_motion(
    p: &KeyPath,
    kind: ToolKind,
    name: &str,
    velocity: Option<[f64; 3]>,
    prof: Option<&[[f64; 4]]>,
) -> Result<(), Invalid> {
    let (why, comps): (&str, &[usize]) = match kind {
        ToolKind::Blade => (
            "the blade's arm is locked: only vx may be non-zero",
            &[1, 2],
        ),
        ToolKind::FreeBucket => (
            "the bucket's arm is free vertically: only vx (the trolley) may be non-zero",
            &[1, 2],
        ),
        ToolKind::PrescribedBucket => ("the bucket does not rotate: omega must be 0", &[2]),
    };
    if let Some(v) = velocity {
        for &c in comps {
            if v[c] != 0.0 {
                return bad(
                    p.k("velocity").i(c),
                    format!("{} is invalid for \"{name}\": {why}", v[c]),
                );
            }
        }
    }
    if let Some(pr) = prof {
        for (k, q) in pr.iter().enumerate() {
            for &c in comps {
                if q[c + 1] != 0.0 {
                    return bad(
                        p.k("profile").i(k).i(c + 1),
                        format!("{} is invalid for \"{name}\": {why}", q[c + 1]),
                    );
                }
            }
        }
    }
    Ok(())
}

pub(super) fn tools<'a>(
    s: &Scenario,
    material: &dyn Fn(KeyPath, &str) -> Result<&'a MaterialSpec, Invalid>,
) -> Result<(), Invalid> {
    let rigid = |path: KeyPath, name: &str| -> Result<(), Invalid> {
        let m = material(path.clone(), name)?;
        if m.rigid {
            Ok(())
        } else {
            bad(
                path,
                format!(
                    "\"{}\" is a particle material: expected a rigid wall material (rigid = true)",
                    m.name
                ),
            )
        }
    };
    let mut names: Vec<String> = s.walls.iter().map(|w| w.name.clone()).collect();
    let check_name = |path: KeyPath, n: &str, names: &mut Vec<String>| {
        if n.is_empty() {
            return bad(path, "expected a non-empty name");
        }
        ident(path.clone(), n)?;
        if names.iter().any(|x| x == n) {
            return bad(
                path,
                format!(
                    "\"{n}\" is used twice: expected unique names among walls, blades and buckets"
                ),
            );
        }
        names.push(n.to_string());
        Ok(())
    };
    let motion = |p: &KeyPath, v: &Option<[f64; 3]>, pr: &Option<Vec<[f64; 4]>>| {
        if v.is_some() && pr.is_some() {
            return bad(p.k("profile"), "give velocity or profile, not both");
        }
        if let Some(v) = v {
            for (c, x) in v.iter().enumerate() {
                finite(p.k("velocity").i(c), *x)?;
            }
        }
        if let Some(pr) = pr {
            profile(p.k("profile"), pr)?;
        }
        Ok(())
    };
    for (i, b) in s.blades.iter().enumerate() {
        let p = root("blades").i(i);
        let n = b.name.as_str();
        check_name(p.k("name"), n, &mut names)?;
        rigid(p.k("material"), &b.material)?;
        positive(p.k("height"), b.height, "blade height H [m]")?;
        if !(b.alpha_deg > 0.0 && b.alpha_deg < 180.0) {
            return bad(
                p.k("alpha_deg"),
                format!(
                    "{} is invalid: expected 0 < alpha_deg < 180 (90: vertical)",
                    b.alpha_deg
                ),
            );
        }
        positive(p.k("depth"), b.depth, "immersed depth h [m]")?;
        if b.depth > b.height * b.alpha_deg.to_radians().sin() {
            return bad(
                p.k("depth"),
                format!(
                    "{} is invalid: expected depth <= H sin(alpha) = {:.6} (the blade's top above the surface)",
                    b.depth,
                    b.height * b.alpha_deg.to_radians().sin()
                ),
            );
        }
        positive(p.k("thickness"), b.thickness, "plate thickness [m]")?;
        finite(p.k("tip_x"), b.tip_x)?;
        finite(p.k("surface_y"), b.surface_y)?;
        finite(p.k("transducer_standoff"), b.transducer_standoff)?;
        finite(p.k("transducer_offset"), b.transducer_offset)?;
        motion(&p, &b.velocity, &b.profile)?;
        tool_motion(&p, ToolKind::Blade, n, b.velocity, b.profile.as_deref())?;
        if let Some(stage) = &b.placed_at {
            if !s.stages.iter().any(|st| &st.name == stage) {
                let names: Vec<&str> = s.stages.iter().map(|st| st.name.as_str()).collect();
                return bad(
                    p.k("placed_at"),
                    format!(
                        "\"{stage}\" is not a stage: expected one of {names:?} (the stage at whose start the blade is put into the bed)"
                    ),
                );
            }
            let moving = b.profile.is_some() || b.velocity.is_some_and(|v| v != [0.0; 3]);
            if moving {
                return bad(
                    p.k("placed_at"),
                    "a blade put into the bed later waits at rest: give its motion as a stage motion of that stage or a later one, not as velocity or profile",
                );
            }
        }
    }
    for (i, b) in s.buckets.iter().enumerate() {
        let p = root("buckets").i(i);
        let n = b.name.as_str();
        check_name(p.k("name"), n, &mut names)?;
        rigid(p.k("material"), &b.material)?;
        point(p.k("arc_centre"), b.arc_centre)?;
        for (k, v) in [
            ("length", b.length),
            ("height", b.height),
            ("width", b.width),
            ("tooth_length", b.tooth_length),
            ("inner_radius", b.inner_radius),
            ("thickness", b.thickness),
        ] {
            if let Some(v) = v {
                positive(p.k(k), v, &format!("{k} [m]"))?;
            }
        }
        if let Some(o) = b.transducer_point {
            point(p.k("transducer_point"), o)?;
        }
        let spec = bucket_spec(b);
        if !(spec.tooth_angle_deg > 0.0 && spec.tooth_angle_deg < 90.0) {
            return bad(
                p.k("tooth_angle_deg"),
                format!(
                    "{} is invalid: expected 0 < tooth_angle_deg < 90",
                    spec.tooth_angle_deg
                ),
            );
        }
        if spec.inner_radius >= spec.length.min(spec.height) {
            return bad(
                p.k("inner_radius"),
                format!(
                    "{} is invalid: expected inner_radius < min(length, height) = {}",
                    spec.inner_radius,
                    spec.length.min(spec.height)
                ),
            );
        }
        if spec.tooth_length * spec.tooth_angle_deg.to_radians().sin() <= spec.thickness {
            return bad(
                p.k("tooth_length"),
                format!(
                    "{} is invalid: expected a tooth reaching below the bottom plate (tooth_length sin(tooth_angle) > thickness = {})",
                    spec.tooth_length, spec.thickness
                ),
            );
        }
        let kind = if b.arm == ArmName::Prescribed {
            forbid(
                p.k("weight"),
                &b.weight,
                "weight is for arm = \"free_vertical\"",
            )?;
            forbid(p.k("mass"), &b.mass, "mass is for arm = \"free_vertical\"")?;
            ToolKind::PrescribedBucket
        } else {
            let w = need(
                p.clone(),
                b.weight,
                "weight [N] (Wb on the free vertical arm, e.g. 138.3)",
            )?;
            non_negative(p.k("weight"), w, "weight [N]")?;
            match b.mass {
                Some(m) => positive(p.k("mass"), m, "mass [kg]")?,
                None => positive(
                    p.k("weight"),
                    w,
                    "weight [N] when mass is not given (mass = Wb / 9.81)",
                )?,
            }
            ToolKind::FreeBucket
        };
        motion(&p, &b.velocity, &b.profile)?;
        tool_motion(&p, kind, n, b.velocity, b.profile.as_deref())?;
    }
    // Rained grains are placed clear of every wall and outside every blade's outline, so a rain
    // region may reach into a blade (the wedge under a raked blade is rained as everywhere else).
    // A bucket's outline is not a closed polygon, and lattice grains are placed without regard to
    // walls: no region of those may start inside a tool.
    let boxes: Vec<(&str, [[f64; 2]; 2], bool)> = s
        .blades
        .iter()
        .filter(|b| b.placed_at.is_none())
        .map(|b| (b.name.as_str(), blade_bounds(b), true))
        .chain(
            s.buckets
                .iter()
                .map(|b| (b.name.as_str(), bucket_bounds(b), false)),
        )
        .collect();
    for (i, g) in s.particles.iter().enumerate() {
        let r = g.region;
        for (name, bb, closed) in &boxes {
            if *closed && g.method != FillMethod::Lattice {
                continue;
            }
            if r[0][0] < bb[1][0] && r[1][0] > bb[0][0] && r[0][1] < bb[1][1] && r[1][1] > bb[0][1]
            {
                let why = if *closed {
                    "lattice grains are placed without regard to walls"
                } else {
                    "grains are placed clear of a bucket's plates, not of the space they enclose"
                };
                return bad(
                    root("particles").i(i).k("region"),
                    format!(
                        "overlaps \"{name}\" (its outline spans [[{:.4}, {:.4}], [{:.4}, {:.4}]]): {why}, so none may start inside it; fill around it",
                        bb[0][0], bb[0][1], bb[1][0], bb[1][1]
                    ),
                );
            }
        }
    }
    Ok(())
}
