//! `[[particles]]`: the fills, and whether their grains fit the region and the machine's memory.

use super::*;

/// Hexagonal packing, the densest of equal disks: pi / (2 sqrt 3).
pub(super) const DENSEST_PACKING: f64 = 0.9069;

/// More rained grains than the region can hold, even at the densest packing of the smallest
/// grain's footprint, are refused before anything is allocated (10^12 aborted on allocation).
/// A clump's footprint is bounded below by its largest disk's.
pub(super) fn grains_fit(
    path: KeyPath,
    count: usize,
    g: &ParticleSpec,
    clumps: &[ClumpSpec],
) -> Result<(), Invalid> {
    let radius = match (&g.radius, &g.clump, &g.scale) {
        (Some(r), _, _) => r.min,
        (None, Some(name), Some(scale)) => {
            let largest = clumps
                .iter()
                .find(|c| &c.name == name)
                .map(|c| c.disks.iter().map(|d| d[2]).fold(0.0, f64::max))
                .unwrap_or(0.0);
            largest * scale.min
        }
        _ => return Ok(()),
    };
    let [[x0, y0], [x1, y1]] = g.region;
    let area = (x1 - x0).abs() * (y1 - y0).abs();
    let footprint = std::f64::consts::PI * radius * radius;
    if footprint > 0.0 {
        let most = (DENSEST_PACKING * area / footprint).floor();
        if count as f64 > most {
            return bad(
                path,
                format!(
                    "{count} is invalid: at most {most} grains of the smallest size fit in the \
                     region at the densest packing (solid fraction 0.9069)"
                ),
            );
        }
    }
    Ok(())
}

/// Bytes one pebble takes at the least on the CPU: 125 in its body's arrays, 96 in its own, a
/// settled disk's three pair slots of 48 + 24 deferred + 4 lower-incidence bytes, 16 in the
/// neighbour list's reference positions; 400 rounds down, so that nothing that fits is refused.
pub(super) const LEAST_BYTES_PER_PEBBLE: f64 = 400.0;

/// The machine's memory [bytes] (`MemTotal` of /proc/meminfo); `None` where it is not known.
pub(super) fn machine_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// A sample whose pebbles cannot fit in the machine's memory, or beyond the engine's 32-bit
/// pebble indices, is refused before anything is allocated (issue 18: a lattice of 10^12
/// disks aborted on allocation). `pebbles` accumulates the least pebble count of the entries.
pub(super) fn grains_fit_in_memory(
    path: KeyPath,
    g: &ParticleSpec,
    clumps: &[ClumpSpec],
    pebbles: &mut f64,
) -> Result<(), Invalid> {
    let shape = match (&g.radius, &g.clump, &g.scale) {
        (Some(r), None, None) => Some((1.0, std::f64::consts::PI * r.max * r.max)),
        (None, Some(name), Some(scale)) => clumps.iter().find(|c| &c.name == name).map(|c| {
            let area: f64 = c.disks.iter().map(|d| d[2] * d[2]).sum();
            (
                c.disks.len() as f64,
                std::f64::consts::PI * area * scale.max * scale.max,
            )
        }),
        _ => None,
    };
    let Some((disks, largest_footprint)) = shape else {
        return Ok(());
    };
    let (key, grains) = match (g.count, g.solid_fraction) {
        (Some(n), _) => ("count", n as f64),
        (None, Some(f)) if f > 0.0 && largest_footprint > 0.0 => {
            let [[x0, y0], [x1, y1]] = g.region;
            let area = (x1 - x0).abs() * (y1 - y0).abs();
            ("solid_fraction", (f * area / largest_footprint).floor())
        }
        _ => return Ok(()),
    };
    *pebbles += grains * disks;
    let value = match key {
        "count" => format!("{grains}"),
        _ => format!("{}", g.solid_fraction.unwrap_or(0.0)),
    };
    if *pebbles > u32::MAX as f64 {
        return bad(
            path.k(key),
            format!(
                "{value} is invalid: the sample would hold at least {:.3e} disks, beyond the \
                 engine's {} (32-bit indices)",
                *pebbles,
                u32::MAX
            ),
        );
    }
    if let Some(memory) = machine_memory() {
        let least = *pebbles * LEAST_BYTES_PER_PEBBLE;
        if least > memory {
            return bad(
                path.k(key),
                format!(
                    "{value} is invalid: the sample would hold at least {:.3e} disks, which need \
                     at least {:.1} GiB where this machine has {:.1} GiB",
                    *pebbles,
                    least / 2f64.powi(30),
                    memory / 2f64.powi(30)
                ),
            );
        }
    }
    Ok(())
}

/// `[[particles]]`: generation requests, their counts against the region and the memory.
pub(super) fn particles(s: &Scenario) -> Result<(), Invalid> {
    let material = material_of(s);
    // Pebbles of all [[particles]] entries so far (a lower bound), against the machine's memory.
    let mut pebbles = 0.0;
    for (i, g) in s.particles.iter().enumerate() {
        let p = root("particles").i(i);
        let m = material(p.k("material"), &g.material)?;
        if m.rigid {
            return bad(
                p.k("material"),
                format!(
                    "\"{}\" is a rigid wall material: expected a particle material",
                    m.name
                ),
            );
        }
        region(p.k("region"), g.region)?;
        match (&g.radius, &g.clump, &g.scale) {
            (Some(r), None, None) => size(p.k("radius"), r)?,
            (None, Some(name), Some(sc)) => {
                if !s.clumps.iter().any(|c| &c.name == name) {
                    return bad(
                        p.k("clump"),
                        format!("clump \"{name}\" is not defined in [[clumps]]"),
                    );
                }
                if g.method == FillMethod::Lattice {
                    return bad(
                        p.k("clump"),
                        "lattice filling places disks only: use method = \"rain\"",
                    );
                }
                if s.simulation.mass_model == MassModelName::Sphere {
                    return bad(p.k("clump"), "clumps need simulation.mass_model = \"disk\"");
                }
                size(p.k("scale"), sc)?;
            }
            (Some(_), Some(_), _) => {
                return bad(
                    p.k("radius"),
                    "give radius (disks) or clump + scale, not both",
                )
            }
            (None, Some(_), None) => {
                return bad(
                    p.k("clump"),
                    "a clump needs scale = { min, max } (the size factor)",
                )
            }
            (None, None, Some(_)) => {
                return bad(p.k("scale"), "scale is for clumps: add clump = \"NAME\"")
            }
            (Some(_), None, Some(_)) => {
                return bad(p.k("scale"), "scale is for clumps; disks take radius only")
            }
            (None, None, None) => {
                return bad(p, "missing: radius = { min, max } (disks) or clump + scale")
            }
        }
        match (g.count, g.solid_fraction) {
            (Some(_), Some(_)) => {
                return bad(
                    p.k("solid_fraction"),
                    "give count or solid_fraction, not both",
                )
            }
            (Some(0), None) => return bad(p.k("count"), "0 is invalid: expected at least 1 grain"),
            (Some(n), None) => {
                if g.method == FillMethod::Rain {
                    grains_fit(p.k("count"), n, g, &s.clumps)?;
                }
            }
            (None, Some(f)) => {
                if !(f > 0.0 && f < 0.9069) {
                    return bad(p.k("solid_fraction"), format!("{f} is invalid: expected 0 < solid_fraction < 0.9069 (hexagonal packing)"));
                }
                if g.method == FillMethod::Lattice {
                    return bad(p.k("solid_fraction"), "lattice filling takes count");
                }
            }
            (None, None) => return bad(p, "missing: count (or solid_fraction)"),
        }
        grains_fit_in_memory(p.clone(), g, &s.clumps, &mut pebbles)?;
        if g.attempts == 0 {
            return bad(p.k("attempts"), "0 is invalid: expected at least 1 attempt");
        }
        if g.method == FillMethod::Lattice {
            let sp = need(p.clone(), g.spacing, "spacing [m] of a lattice fill")?;
            positive(p.k("spacing"), sp, "spacing [m]")?;
            non_negative(p.k("jitter"), g.jitter, "jitter [m]")?;
            let rmax = g.radius.as_ref().map(|r| r.max).unwrap_or(0.0);
            if 2.0 * (rmax + g.jitter) > sp {
                return bad(
                    p.k("spacing"),
                    format!(
                        "{sp} is invalid: expected spacing >= 2 (radius.max + jitter) = {}",
                        2.0 * (rmax + g.jitter)
                    ),
                );
            }
        } else {
            forbid(
                p.k("spacing"),
                &g.spacing,
                "spacing is for method = \"lattice\"",
            )?;
            if g.jitter != 0.0 {
                return bad(p.k("jitter"), "jitter is for method = \"lattice\"");
            }
        }
    }
    Ok(())
}
