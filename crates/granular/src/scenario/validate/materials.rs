//! `[[materials]]`, `[[pairs]]` and `[[clumps]]`.

use super::*;

/// `[[materials]]`: names, laws (one for all particle materials), stiffness and density.
pub(super) fn materials(s: &Scenario) -> Result<(), Invalid> {
    // Materials.
    let p = root("materials");
    if s.materials.is_empty() {
        return bad(p, "expected at least one [[materials]] entry");
    }
    unique(
        p.clone(),
        s.materials.iter().map(|m| m.name.as_str()),
        "material",
    )?;
    for (i, m) in s.materials.iter().enumerate() {
        let p = p.i(i);
        // The law is one of the core's registry (read by name: `names`).
        let law = m.law;
        if m.rigid {
            forbid(
                p.k("density"),
                &m.density,
                "a rigid (wall) material has no density",
            )?;
        } else {
            positive(
                p.k("density"),
                need(
                    p.clone(),
                    m.density,
                    "density [kg/m^3] of a particle material",
                )?,
                "density [kg/m^3]",
            )?;
        }
        match law {
            LawKind::Linear => {
                forbid(
                    p.k("shear_modulus"),
                    &m.shear_modulus,
                    "shear_modulus is for law = \"hertz_mindlin\"",
                )?;
                forbid(
                    p.k("poisson"),
                    &m.poisson,
                    "poisson is for law = \"hertz_mindlin\"",
                )?;
                if m.rigid {
                    non_negative(p.k("kn"), m.kn.unwrap_or(0.0), "kn [N/m]")?;
                    non_negative(p.k("ks"), m.ks.unwrap_or(0.0), "ks [N/m]")?;
                } else {
                    positive(
                        p.k("kn"),
                        need(p.clone(), m.kn, "kn [N/m] of a linear material")?,
                        "kn [N/m]",
                    )?;
                    positive(
                        p.k("ks"),
                        need(p.clone(), m.ks, "ks [N/m] of a linear material")?,
                        "ks [N/m]",
                    )?;
                }
            }
            LawKind::HertzMindlin => {
                forbid(p.k("kn"), &m.kn, "kn is for law = \"linear\"")?;
                forbid(p.k("ks"), &m.ks, "ks is for law = \"linear\"")?;
                if !m.rigid {
                    positive(
                        p.k("shear_modulus"),
                        need(
                            p.clone(),
                            m.shear_modulus,
                            "shear_modulus [Pa] of a Hertz-Mindlin material",
                        )?,
                        "shear_modulus [Pa]",
                    )?;
                    let nu = need(p.clone(), m.poisson, "poisson of a Hertz-Mindlin material")?;
                    if !(nu.is_finite() && (0.0..0.5).contains(&nu)) {
                        return bad(
                            p.k("poisson"),
                            format!("{nu} is invalid: expected 0 <= poisson < 0.5"),
                        );
                    }
                }
            }
        }
        non_negative(p.k("friction"), m.friction, "friction")?;
        non_negative(p.k("normal_damping"), m.normal_damping, "normal_damping")?;
        non_negative(p.k("shear_damping"), m.shear_damping, "shear_damping")?;
        non_negative(
            p.k("rolling_friction"),
            m.rolling_friction,
            "rolling_friction",
        )?;
    }
    let particle_laws: Vec<LawKind> = s
        .materials
        .iter()
        .filter(|m| !m.rigid)
        .map(|m| m.law)
        .collect();
    if particle_laws.windows(2).any(|w| w[0] != w[1]) {
        return bad(
            root("materials"),
            "all particle materials must use the same contact law",
        );
    }
    Ok(())
}

/// `[[pairs]]`: per-pair overrides, one entry per pair.
pub(super) fn pairs(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    let mut pairs_seen = std::collections::HashSet::new();
    for (i, pr) in s.pairs.iter().enumerate() {
        let p = root("pairs").i(i);
        material(p.k("materials").i(0), &pr.materials[0])?;
        material(p.k("materials").i(1), &pr.materials[1])?;
        // One of two entries for a pair won silently (hostile pass D4).
        let [a, b] = &pr.materials;
        if !pairs_seen.insert(if a <= b { (a, b) } else { (b, a) }) {
            return bad(
                p.k("materials"),
                format!("[\"{a}\", \"{b}\"] is given twice: expected one [[pairs]] entry per pair"),
            );
        }
        for (k, v) in [
            ("friction", pr.friction),
            ("normal_damping", pr.normal_damping),
            ("shear_damping", pr.shear_damping),
            ("rolling_friction", pr.rolling_friction),
        ] {
            if let Some(v) = v {
                non_negative(p.k(k), v, k)?;
            }
        }
        for (k, v) in [("kn", pr.kn), ("ks", pr.ks)] {
            if let Some(v) = v {
                positive(p.k(k), v, k)?;
            }
        }
    }
    Ok(())
}

/// `[[clumps]]`: clump templates.
pub(super) fn clumps(s: &Scenario) -> Result<(), Invalid> {
    unique(
        root("clumps"),
        s.clumps.iter().map(|c| c.name.as_str()),
        "clump",
    )?;
    for (i, c) in s.clumps.iter().enumerate() {
        let p = root("clumps").i(i).k("disks");
        if c.disks.is_empty() {
            return bad(p, "expected at least one disk [x, y, r]");
        }
        for (k, d) in c.disks.iter().enumerate() {
            finite(p.i(k).i(0), d[0])?;
            finite(p.i(k).i(1), d[1])?;
            positive(p.i(k).i(2), d[2], "a disk radius [m]")?;
        }
    }
    Ok(())
}
