//! The thesis's claims about its blade and bucket runs (Ch. 5 and 6, digest section 6), held
//! against the runs of the shipped thesis cases: `RESULTS/runs/<case>/`, the run directory of
//! `granular run scenarios/thesis/<case>.toml --out RESULTS/runs/<case>` (its summary.json,
//! analysis/ and series.csv).

use super::stored::{RunDir, Table};
use super::{Claim, Expect, Measured, Sources, Spec};
use crate::compare::{dem_mean, soil_params};
use crate::scenario::Scenario;
use soil_mech::Method;

const BLADE: &str = "Blade in corn, 10 mm/s (Ch. 5)";
const CONSTANT: &str = "Blade at constant depth (Sec. 5.3)";
const WHEAT: &str = "Blade in wheat (Ch. 5)";
const BUCKET: &str = "Bucket in corn, Wb 138.3 N (Ch. 6)";

/// The travel over which the bucket's part shares are taken [m] ("up to 400 mm").
const PART_TRAVEL: f64 = 0.4;

/// The run directory of the shipped case `case` under the results, or why it is missing and the
/// command that makes it. A run of another scenario (its title, or anything of
/// [`physics_of`], not the shipped case's) does not count.
fn open(src: &Sources, case: &str) -> Result<RunDir, String> {
    let dir = src.results.join("runs").join(case);
    let make = format!(
        "granular run {} --out {}",
        src.scenarios.join(format!("{case}.toml")).display(),
        dir.display()
    );
    let run = RunDir::open(&dir).map_err(|why| format!("{why}: {make}"))?;
    let shipped = shipped(src, case)?;
    if run.scenario.input.title != shipped.input.title {
        return Err(format!(
            "{} holds a run of \"{}\", not of the case \"{}\": {make}",
            dir.display(),
            run.scenario.input.title,
            shipped.input.title
        ));
    }
    if physics_of(&run.scenario) != physics_of(&shipped) {
        return Err(format!(
            "{} holds a run of an older or edited version of \"{}\" (its scenario.toml differs from {} beyond threads, output and the stored bed): {make}",
            dir.display(),
            shipped.input.title,
            src.scenarios.join(format!("{case}.toml")).display()
        ));
    }
    Ok(run)
}

/// A scenario as far as it shapes a run's results: not its thread count, its output or where
/// its stored bed lies (a run from the bed ends as the run that made it).
fn physics_of(s: &Scenario) -> Scenario {
    let mut k = s.clone();
    k.simulation.threads = 0;
    k.output = Default::default();
    k.bed = None;
    k
}

/// The shipped scenario of a case.
fn shipped(src: &Sources, case: &str) -> Result<Scenario, String> {
    let file = src.scenarios.join(format!("{case}.toml"));
    let text = std::fs::read_to_string(&file).map_err(|e| {
        format!(
            "{}: {e}: the shipped case is needed to check the run",
            file.display()
        )
    })?;
    crate::scenario::parse(&file.display().to_string(), &text)
        .map_err(|e| format!("{}: {e}", file.display()))
}

fn blade_case(material: &str, alpha: u32, h_mm: u32) -> String {
    format!("blade_{material}_a{alpha}_h{h_mm}")
}

/// A number of a run's analysis summary, scaled.
fn analysed(run: &Result<RunDir, String>, path: &str, scale: f64) -> Measured {
    let r = run.as_ref().map_err(Clone::clone)?;
    Ok((
        scale * r.analysed(path)?,
        format!("{}/analysis/summary.json: {path}", r.name()),
    ))
}

/// The DEM's mean draft over the case's `[compare]` window [N], and the blade's depth [m].
fn mean_draft(run: &RunDir) -> Result<(f64, f64), String> {
    let s = &run.scenario;
    let blade = s
        .blades
        .first()
        .ok_or_else(|| format!("{}: the scenario has no blade", run.name()))?;
    let t = run.series()?;
    let name = &blade.name;
    let dem = dem_mean(
        &t.column(&format!("{name}.dx"))?,
        &t.column(&format!("{name}.fx"))?,
        &t.column(&format!("{name}.fy"))?,
        s.compare.as_ref().and_then(|c| c.window),
    )
    .map_err(|e| format!("{}: {e}", run.name()))?;
    Ok((dem.mean_fx, blade.depth))
}

/// The largest share [%] a column of energy.csv reaches from `travel` on.
fn share_from(run: &Result<RunDir, String>, column: &str, travel: f64) -> Measured {
    let r = run.as_ref().map_err(Clone::clone)?;
    let t = r.analysis_table("energy.csv")?;
    let (x, y) = (t.column("travel")?, t.column(column)?);
    let max = x
        .iter()
        .zip(&y)
        .filter(|(x, y)| **x >= travel && y.is_finite())
        .map(|(_, y)| *y)
        .fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return Err(format!(
            "{}: no rows of {column} from {travel} m of travel on",
            t.file.display()
        ));
    }
    Ok((
        100.0 * max,
        format!(
            "{}: the largest {column} from {travel} m of travel on",
            t.file.display()
        ),
    ))
}

/// A part's share [%] of the tool's force component (`fx` or `fy`) over the travel up to
/// `up_to`: the ratio of the sums over the rows.
fn part_share(run: &Result<RunDir, String>, part: &str, component: &str, up_to: f64) -> Measured {
    let r = run.as_ref().map_err(Clone::clone)?;
    let t: Table = r.analysis_table("forces.csv")?;
    let travel = t.column("travel")?;
    let part_f = t.column(&format!("{part}.{component}"))?;
    let total = t.column(&format!("total.{component}"))?;
    let rows: Vec<usize> = (0..travel.len()).filter(|&k| travel[k] <= up_to).collect();
    let sum = |v: &[f64]| rows.iter().map(|&k| v[k]).sum::<f64>();
    Ok((
        100.0 * sum(&part_f) / sum(&total),
        format!(
            "{}: the sum of {part}.{component} over total.{component}, travel 0-{up_to} m ({} rows)",
            t.file.display(),
            rows.len()
        ),
    ))
}

/// A claim of a case in percent: what, the thesis's value, the check, whose tolerance, the
/// measurement.
type Row = (String, Expect, &'static str, Measured);

/// Judges the rows of a case.
fn push_rows<const N: usize>(
    out: &mut Vec<Claim>,
    group: &str,
    case: &str,
    source: &'static str,
    rows: [Row; N],
) {
    for (what, expect, whose, m) in rows {
        out.push(
            Spec::new(group, format!("{case}: {what}"), source, expect, "%")
                .tolerance_of(whose)
                .judge(m),
        );
    }
}

/// The immersed depths of the h^2 law's cases [mm].
pub const LAW_DEPTHS_MM: [u32; 3] = [100, 200, 300];

/// The stored corn or wheat blade runs at rake `alpha` and the depths of [`LAW_DEPTHS_MM`]:
/// (h [m], the mean draft over the case's `[compare]` window [N]), or why each is missing.
pub fn stored_drafts(src: &Sources, material: &str, alpha: u32) -> Vec<Result<(f64, f64), String>> {
    LAW_DEPTHS_MM
        .iter()
        .map(|&h| {
            let run = open(src, &blade_case(material, alpha, h))?;
            let (f, h) = mean_draft(&run)?;
            Ok((h, f))
        })
        .collect()
}

/// The blade claims (Sec. 5.3) and the constant-depth comparison.
fn blade_claims(src: &Sources, out: &mut Vec<Claim>) {
    let app = |g: &str, case: &str, out: &mut Vec<Claim>| {
        let run = open(src, case);
        out.push(
            Spec::new(
                g,
                format!("{case}: the application point over the immersed depth (second half of the travel)"),
                "Sec. 5.3",
                Expect::Band([0.30, 0.50]),
                "1",
            )
            .tolerance_of("the thesis's range")
            .judge(analysed(&run, "application_point/mean_height_over_depth_second_half", 1.0)),
        );
    };
    for alpha in [60, 90] {
        for h in LAW_DEPTHS_MM {
            app(BLADE, &blade_case("corn", alpha, h), out);
        }
    }
    // The h^2 law (Eq. 5.4): the exponent of the mean draft against h, least squares in logs.
    for alpha in [60, 90] {
        let m = stored_drafts(src, "corn", alpha)
            .into_iter()
            .collect::<Result<Vec<_>, String>>()
            .map(|d| {
                let points: Vec<(f64, f64)> = d.iter().map(|&(h, f)| (h.ln(), f.ln())).collect();
                let n = points.len() as f64;
                let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
                let my = points.iter().map(|p| p.1).sum::<f64>() / n;
                let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
                let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
                (
                    sxy / sxx,
                    format!(
                        "the mean draft over each case's [compare] window (series.csv), {}",
                        d.iter()
                            .map(|(h, f)| format!("h {h} m: {f:.1} N"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            });
        out.push(
            Spec::new(
                BLADE,
                format!(
                    "alpha {alpha}: the draft grows as h^n with n = 2 (Eq. 5.4), over h 100-300 mm"
                ),
                "Sec. 5.2, Eq. 5.4",
                Expect::Near(2.0, 0.25),
                "1",
            )
            .judge(m),
        );
    }
    // Energy at h = 200 mm over 400 mm of travel (Sec. 5.3).
    for (alpha, body, wall) in [(90, 25.0, [2.0, 4.0]), (60, 35.0, [12.0, 15.0])] {
        let case = blade_case("corn", alpha, 200);
        let run = open(src, &case);
        let claims = [
            (
                "the kinetic energy at the end",
                Expect::AtMost(0.005),
                "the thesis's bound",
                analysed(&run, "energy/shares/kinetic", 100.0),
            ),
            (
                "the strain energy after 150 mm of travel",
                Expect::AtMost(5.0),
                "the thesis's bound",
                share_from(&run, "strain_share", 0.15),
            ),
            (
                "the body work (gravity) at the end",
                Expect::Near(body, 5.0),
                "the project's: the thesis gives one value",
                analysed(&run, "energy/shares/body", 100.0),
            ),
            (
                "the frictional work at the end",
                Expect::Band([46.0, 52.0]),
                "the thesis's range",
                analysed(&run, "energy/shares/friction", 100.0),
            ),
        ];
        let claims =
            claims.map(|(what, e, w, m)| (format!("{what}, of the boundary work"), e, w, m));
        push_rows(out, BLADE, &case, "Sec. 5.3", claims);
        out.push(
            Spec::new(
                BLADE,
                format!("{case}: the friction at particle-wall contacts (blade and rig), of all friction"),
                "Sec. 5.3",
                Expect::Band(wall),
                "%",
            )
            .tolerance_of("the thesis's range, for the blade alone")
            .judge(analysed(&run, "energy/shares/wall_share_of_friction", 100.0)),
        );
    }
    let case = blade_case("corn", 60, 200);
    out.push(
        Spec::new(
            BLADE,
            format!(
                "{case}: the rupture line's angle by the 2 % rule (theory 45 - phi/2 = 32 deg)"
            ),
            "Sec. 5.4",
            Expect::Near(41.0, 3.0),
            "deg",
        )
        .judge(analysed(
            &open(src, &case),
            "particles/rupture/angle_deg",
            1.0,
        )),
    );
    // Constant depth: the DEM lies above the theory.
    let case = format!("{}_constant_depth", blade_case("corn", 90, 200));
    let m = open(src, &case).and_then(|run| {
        let (f, h) = mean_draft(&run)?;
        let s = &run.scenario;
        let c = s
            .compare
            .as_ref()
            .ok_or_else(|| format!("{}: the scenario has no [compare]", run.name()))?;
        let p = soil_params(s, &s.blades[0], c.phi_deg, c.delta_deg, c.bulk_density, h);
        let theory = Method::Characteristics
            .force(&p)
            .map_err(|e| format!("soil_mech: {e}"))?;
        Ok((
            f / theory.fx,
            format!(
                "{}: the mean draft {f:.1} N over the [compare] window over the characteristics' {:.1} N (phi {}, delta {})",
                run.name(),
                theory.fx,
                c.phi_deg,
                c.delta_deg
            ),
        ))
    });
    out.push(
        Spec::new(
            CONSTANT,
            format!("{case}: the DEM draft over 150-250 mm lies above the characteristics' (their ratio)"),
            "Sec. 5.3",
            Expect::AtLeast(1.0),
            "1",
        )
        .tolerance_of("the thesis: DEM and experiment above the theory")
        .judge(m),
    );
    app(WHEAT, &blade_case("wheat", 90, 200), out);
}

/// The bucket claims (Ch. 6).
fn bucket_claims(src: &Sources, out: &mut Vec<Claim>) {
    let b10 = "bucket_corn_b10_w138p3";
    let run = open(src, b10);
    let dissipated = run.as_ref().map_err(Clone::clone).and_then(|r| {
        let d = r.analysed("energy/shares/damping")? + r.analysed("energy/shares/friction")?;
        Ok((
            100.0 * d,
            format!(
                "{}/analysis/summary.json: damping + friction shares",
                r.name()
            ),
        ))
    });
    let claims = [
        (
            "the boundary work's x part",
            Expect::Near(85.0, 5.0),
            "the project's: the thesis gives one value",
            analysed(&run, "energy/x_share_of_tool_work", 100.0),
        ),
        (
            "the kinetic energy at the end, of the boundary work",
            Expect::AtMost(0.1),
            "the thesis's bound",
            analysed(&run, "energy/shares/kinetic", 100.0),
        ),
        (
            "damping and friction, of the boundary work",
            Expect::Near(90.0, 5.0),
            "the project's: \"about 90 %\"",
            dissipated,
        ),
        (
            "the friction at particle-wall contacts (bucket and rig), of all friction",
            Expect::Band([21.0, 40.0]),
            "the thesis's range, for the bucket alone",
            analysed(&run, "energy/shares/wall_share_of_friction", 100.0),
        ),
        (
            "the friction at particle-wall contacts, of the boundary work",
            Expect::Band([12.0, 18.0]),
            "the thesis's range, for the bucket alone",
            analysed(&run, "energy/shares/friction_particle_wall", 100.0),
        ),
        (
            "Table 6.1 at 800 mm: the potential energy (body work)",
            Expect::Near(7.6, 2.0),
            "the project's: the thesis gives one value",
            analysed(&run, "energy/shares/body", 100.0),
        ),
        (
            "Table 6.1 at 800 mm: the bucket-material friction",
            Expect::Near(31.9, 2.0),
            "the project's: the thesis gives one value",
            analysed(&run, "energy/shares/friction_particle_wall", 100.0),
        ),
        (
            "the tooth's share of the x-force up to 400 mm",
            Expect::Band([20.0, 30.0]),
            "the thesis's range",
            part_share(&run, "tooth", "fx", PART_TRAVEL),
        ),
        (
            "the bottom's share of the y-force up to 400 mm",
            Expect::Band([70.0, 85.0]),
            "the thesis's range",
            part_share(&run, "bottom", "fy", PART_TRAVEL),
        ),
    ];
    push_rows(
        out,
        BUCKET,
        b10,
        "Sec. 6.2-6.3",
        claims.map(|(what, e, w, m)| (what.to_string(), e, w, m)),
    );
    let b20 = "bucket_corn_b20_w138p3";
    out.push(
        Spec::new(
            BUCKET,
            format!("{b20}: the potential energy (body work) at 800 mm, of the boundary work"),
            "Sec. 6.3",
            Expect::Near(11.5, 2.0),
            "%",
        )
        .judge(analysed(&open(src, b20), "energy/shares/body", 100.0)),
    );
    // The Dead Load Rupture Line: the front of the dead load at the analysis window.
    for case in ["bucket_corn_b0_w138p3", b10, b20] {
        let m = (|| {
            let run = open(src, case)?;
            let bodies = run
                .analysed("particles/dead_load_line/bodies")
                .map_err(|e| {
                    format!(
                        "{e} (an analysis of an older version: granular analyse {})",
                        run.name()
                    )
                })?;
            let angle = run.analysed("particles/dead_load_line/angle_to_bottom_deg").map_err(|_| {
                format!(
                    "{}: no dead load front at the analysis window ({bodies} dead-load grains; a line needs 30)",
                    run.name()
                )
            })?;
            Ok((
                angle,
                format!(
                    "{}/analysis/summary.json: particles.dead_load_line.angle_to_bottom_deg ({bodies} dead-load grains)",
                    run.name()
                ),
            ))
        })();
        out.push(
            Spec::new(
                BUCKET,
                format!("{case}: the Dead Load Rupture Line's angle to the bucket's bottom"),
                "Sec. 6.3",
                Expect::Band([30.0, 34.0]),
                "deg",
            )
            .tolerance_of("the thesis's DEM range; its experiments 23-26 +/- 4")
            .judge(m),
        );
    }
    // The bucket velocity ratio falls as the rig tilts.
    let cases = ["bucket_corn_b0_w138p3", b10, b20];
    let m = (|| {
        let mut bvr = Vec::new();
        for c in cases {
            bvr.push(open(src, c)?.analysed("bvr/bvr")?);
        }
        let falls = bvr.windows(2).all(|w| w[1] < w[0]);
        Ok((
            if falls { 1.0 } else { 0.0 },
            format!("analysis/summary.json bvr of beta 0, 10, 20: {bvr:?}"),
        ))
    })();
    out.push(
        Spec::new(
            BUCKET,
            "the bucket velocity ratio is lower for a larger tilt beta (1: yes, 0: no)",
            "Sec. 6.1",
            Expect::AtLeast(1.0),
            "1",
        )
        .tolerance_of("a yes or no")
        .judge(m),
    );
    // Full (total fill 100 %) at 2.25 bucket lengths in corn at beta 0.
    let case = "bucket_corn_b0_w138p3";
    out.push(
        Spec::new(
            BUCKET,
            format!("{case}: the bucket is full (total fill 100 %) after 2.25 bucket lengths"),
            "Sec. 6.4",
            Expect::Near(2.25, 0.25),
            "bucket lengths",
        )
        .tolerance_of("the project's: a tenth of it, a fill scatter of about +/- 6 %")
        .judge(analysed(
            &open(src, case),
            "fill_over_travel/full_at_bucket_lengths",
            1.0,
        )),
    );
    // Reduced fill after two bucket lengths: the analysis's fill over the run's frames, at two
    // bucket lengths of travel (interpolated between the frames round it).
    for (beta, thesis) in [(0, 27.0), (20, 43.0)] {
        let case = format!("bucket_corn_b{beta}_w138p3");
        let m = (|| {
            let run = open(src, &case)?;
            let fill = run.analysed("fill_over_travel/two_lengths/reduced_percent").map_err(|e| {
                format!("{e} (an analysis of an older version, or a run shorter than two bucket lengths: granular analyse {})", run.name())
            })?;
            let travel = run.analysed("fill_over_travel/two_lengths_travel")?;
            Ok((
                fill,
                format!(
                    "{}/analysis/summary.json: fill_over_travel.two_lengths.reduced_percent at {travel:.3} m (fill.csv, between the frames round it)",
                    run.name()
                ),
            ))
        })();
        out.push(
            Spec::new(
                BUCKET,
                format!("{case}: the reduced fill after two bucket lengths"),
                "Sec. 6.4",
                Expect::Near(thesis, 6.0),
                "%",
            )
            .tolerance_of("the thesis's DEM-to-experiment scatter")
            .judge(m),
        );
    }
}

/// The claims.
pub fn claims(src: &Sources) -> Vec<Claim> {
    let mut out = Vec::new();
    blade_claims(src, &mut out);
    bucket_claims(src, &mut out);
    out
}
