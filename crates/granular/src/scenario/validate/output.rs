//! `[[measurements]]` and `[output]`.

use super::*;

/// `[[measurements]]`: regions and what they record.
pub(super) fn measurements(s: &Scenario) -> Result<(), Invalid> {
    unique(
        root("measurements"),
        s.measurements.iter().map(|m| m.name.as_str()),
        "measurement",
    )?;
    for (i, m) in s.measurements.iter().enumerate() {
        let p = root("measurements").i(i);
        match (m.rect, m.centre, m.radius) {
            (Some(r), None, None) => region(p.k("rect"), r)?,
            (None, Some(c), Some(r)) => {
                point(p.k("centre"), c)?;
                positive(p.k("radius"), r, "radius [m]")?;
            }
            (Some(_), _, _) => return bad(p.k("rect"), "give rect or centre + radius, not both"),
            _ => {
                return bad(
                    p,
                    "missing: rect = [[x0, y0], [x1, y1]] or centre = [x, y] + radius",
                )
            }
        }
        if m.record.is_empty() {
            return bad(
                p.k("record"),
                "expected at least one of porosity, coordination, stress",
            );
        }
        for (k, r) in m.record.iter().enumerate() {
            // Two equal columns failed the run's HDF5 file after the whole run (hostile pass D6).
            if m.record[..k].contains(r) {
                return bad(
                    p.k("record").i(k),
                    format!("\"{r}\" is listed twice: expected each quantity once"),
                );
            }
        }
    }
    Ok(())
}

/// `[output]`: record, frame and checkpoint periods, plotted tools.
pub(super) fn output(s: &Scenario) -> Result<(), Invalid> {
    let o = &s.output;
    let p = root("output");
    for (k, v) in [
        ("record_every", o.record_every),
        ("checkpoint_every", o.checkpoint_every),
    ] {
        if v == 0 {
            return bad(p.k(k), "0 is invalid: expected at least 1 step");
        }
    }
    if o.dir.as_deref() == Some("") {
        return bad(p.k("dir"), "expected a non-empty directory name");
    }
    if let Some(tools) = &o.tools {
        for (k, t) in tools.iter().enumerate() {
            if !s.walls.iter().any(|w| &w.name == t) && tool_kind(s, t).is_none() {
                return bad(
                    p.k("tools").i(k),
                    format!("wall \"{t}\" is not defined in [[walls]], [[blades]] or [[buckets]]"),
                );
            }
        }
    }
    Ok(())
}
