//! `[[stages]]`: kinds, ends, strike-offs and motions.

use super::*;

/// `[[stages]]`: kinds, ends, strike-offs, motions.
pub(super) fn stages(s: &Scenario) -> Result<(), Invalid> {
    if s.stages.is_empty() {
        return bad(root("stages"), "expected at least one [[stages]] entry");
    }
    unique(
        root("stages"),
        s.stages.iter().map(|st| st.name.as_str()),
        "stage",
    )?;
    for (i, st) in s.stages.iter().enumerate() {
        let p = root("stages").i(i);
        match st.kind {
            StageType::Settle => {
                forbid(
                    p.k("duration"),
                    &st.duration,
                    "a settle stage ends at equilibrium (use ratio, max_steps)",
                )?;
                forbid(
                    p.k("steps"),
                    &st.steps,
                    "a settle stage ends at equilibrium (use ratio, max_steps)",
                )?;
                positive(
                    p.k("ratio"),
                    need(
                        p.clone(),
                        st.ratio,
                        "ratio (the mean unbalanced-force ratio to reach, e.g. 1e-3)",
                    )?,
                    "ratio",
                )?;
                let max = need(p.clone(), st.max_steps, "max_steps (a step limit)")?;
                if max == 0 {
                    return bad(p.k("max_steps"), "0 is invalid: expected at least 1 step");
                }
                if st.check_every == 0 {
                    return bad(p.k("check_every"), "0 is invalid: expected at least 1 step");
                }
                if let Some(min) = st.min_steps {
                    if min > max {
                        return bad(
                            p.k("min_steps"),
                            format!("{min} is invalid: expected min_steps <= max_steps = {max}"),
                        );
                    }
                }
            }
            StageType::Run => {
                forbid(p.k("ratio"), &st.ratio, "ratio is for type = \"settle\"")?;
                forbid(
                    p.k("max_steps"),
                    &st.max_steps,
                    "max_steps is for type = \"settle\"",
                )?;
                forbid(
                    p.k("min_steps"),
                    &st.min_steps,
                    "min_steps is for type = \"settle\"",
                )?;
                match (st.duration, st.steps) {
                    (Some(_), Some(_)) => {
                        return bad(p.k("steps"), "give duration or steps, not both")
                    }
                    (Some(d), None) => positive(p.k("duration"), d, "duration [s]")?,
                    (None, Some(0)) => {
                        return bad(p.k("steps"), "0 is invalid: expected at least 1 step")
                    }
                    (None, Some(_)) => {}
                    (None, None) => return bad(p, "missing: duration [s] or steps"),
                }
            }
        }
        if let Some(y) = st.strike_off {
            finite(p.k("strike_off"), y)?;
        }
        for (k, m) in st.materials.iter().enumerate() {
            let p = p.k("materials").i(k);
            if !s.materials.iter().any(|mat| mat.name == m.name) {
                return bad(
                    p.k("name"),
                    format!("\"{}\" is not defined in [[materials]]", m.name),
                );
            }
            if st.materials[..k]
                .iter()
                .any(|earlier| earlier.name == m.name)
            {
                return bad(
                    p.k("name"),
                    format!(
                        "\"{}\" is changed twice in this stage: expected one entry per material",
                        m.name
                    ),
                );
            }
            if m.friction.is_none() && m.rolling_friction.is_none() {
                return bad(p, "missing: friction or rolling_friction");
            }
            if let Some(f) = m.friction {
                non_negative(p.k("friction"), f, "a friction coefficient")?;
            }
            if let Some(f) = m.rolling_friction {
                non_negative(
                    p.k("rolling_friction"),
                    f,
                    "a rolling-resistance coefficient",
                )?;
            }
        }
        for (k, m) in st.motion.iter().enumerate() {
            let p = p.k("motion").i(k);
            // The last of two motions of one wall won silently (hostile pass D5).
            if st.motion[..k].iter().any(|earlier| earlier.wall == m.wall) {
                return bad(
                    p.k("wall"),
                    format!(
                        "\"{}\" is moved twice in this stage: expected one motion per wall",
                        m.wall
                    ),
                );
            }
            if let Some(k) = tool_kind(s, &m.wall) {
                if let Some(key) = servo_key(m) {
                    return bad(
                        p.k(key),
                        format!(
                            "\"{}\" is a tool: expected {key} only for a wall with a servo",
                            m.wall
                        ),
                    );
                }
                match (&m.velocity, &m.profile) {
                    (Some(_), Some(_)) => {
                        return bad(p.k("profile"), "give velocity or profile, not both")
                    }
                    (None, None) => {
                        return bad(p, "missing: velocity = [vx, vy, omega] or profile")
                    }
                    (Some(v), None) => {
                        for (c, x) in v.iter().enumerate() {
                            finite(p.k("velocity").i(c), *x)?;
                        }
                    }
                    (None, Some(pr)) => profile(p.k("profile"), pr)?,
                }
                tool_motion(&p, k, &m.wall, m.velocity, m.profile.as_deref())?;
                continue;
            }
            let Some(w) = s.walls.iter().find(|w| w.name == m.wall) else {
                return bad(
                    p.k("wall"),
                    format!(
                        "wall \"{}\" is not defined in [[walls]], [[blades]] or [[buckets]]",
                        m.wall
                    ),
                );
            };
            if let Some(key) = servo_key(m) {
                if w.servo.is_none() {
                    return bad(
                        p.k(key),
                        format!(
                            "wall \"{}\" has no servo: expected {key} only for a wall with `servo`",
                            m.wall
                        ),
                    );
                }
                if let Some(t) = m.target_stress {
                    positive(p.k("target_stress"), t, "a compressive stress [Pa]")?;
                }
                if let Some(v) = m.max_speed {
                    positive(p.k("max_speed"), v, "a speed [m/s]")?;
                }
                if m.velocity.is_none() && m.profile.is_none() {
                    continue;
                }
            }
            if w.free.len() == 3 {
                return bad(
                    p.k("wall"),
                    format!("wall \"{}\" has no prescribed degree of freedom", m.wall),
                );
            }
            match (&m.velocity, &m.profile) {
                (Some(v), None) => {
                    for (c, x) in v.iter().enumerate() {
                        finite(p.k("velocity").i(c), *x)?;
                    }
                }
                (None, Some(pr)) => profile(p.k("profile"), pr)?,
                (Some(_), Some(_)) => {
                    return bad(p.k("profile"), "give velocity or profile, not both")
                }
                (None, None) if w.servo.is_some() => {
                    return bad(
                        p,
                        "missing: velocity = [vx, vy, omega], profile, target_stress or max_speed",
                    )
                }
                (None, None) => return bad(p, "missing: velocity = [vx, vy, omega] or profile"),
            }
        }
    }
    Ok(())
}

/// The first servo key a stage motion gives (`target_stress`, `max_speed`).
pub(super) fn servo_key(m: &MotionSpec) -> Option<&'static str> {
    if m.target_stress.is_some() {
        Some("target_stress")
    } else if m.max_speed.is_some() {
        Some("max_speed")
    } else {
        None
    }
}
