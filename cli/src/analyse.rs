//! The rig analyses of a run with a blade or bucket (`[analysis]`, Ch. 5 and 6), written into
//! `RUN_DIR/analysis/` at the end of `granular run` / `resume`, or again by
//! `granular analyse RUN_DIR` from the run's checkpoint (its series, the analysis snapshots and
//! the final state). The maths is `rig`'s (`rig::analysis`, `rig::fields`, `rig::transducer`);
//! this module picks the data, writes the CSV files and draws the PNG pictures.
//!
//! The particle samples they read are kept while the run goes ([`granular::samples`]).

use crate::output::{self, Frame};
use crate::plot::{line_plot, palette, scene_plot, Layer, Series};
use crate::scenario::{self, Scenario, ToolKind, TransducerMethodName};
pub use granular::samples::{capture, displacement_of, resolve, AnalysisSnapshot, Resolved};
use granular_core::math::Vec2;
use granular_core::state::State;
use rig::analysis as ra;
use rig::fields::{self, Grains, ShearZone};
use rig::transducer::{GaugeNoise, Method, ToolLoad, Transducer};
use serde_json::{json, Value};
use std::path::Path;

/// The version of the analysis outputs written by this build.
pub const ANALYSIS_VERSION: u32 = 1;

fn grains_of(f: &Frame) -> Result<Grains, String> {
    let pos = f
        .position
        .chunks(2)
        .map(|c| Vec2::new(c[0], c[1]))
        .collect();
    Grains::new(pos, f.radius.clone(), f.body.clone()).map_err(|e| e.to_string())
}

/// The largest x reached by any grain [m] (the far end of the bed).
fn right_edge(g: &Grains) -> f64 {
    g.pos
        .iter()
        .zip(&g.radius)
        .map(|(p, r)| p.x + r)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The grains of two samples restricted to the bodies present in both, matched by body id (the
/// constant-depth mode removes bodies between samples; the survivors keep their order).
fn common_grains(a: &Frame, b: &Frame) -> Result<(Grains, Grains), String> {
    let ids = |f: &Frame| {
        f.body_id
            .iter()
            .copied()
            .collect::<std::collections::HashSet<u64>>()
    };
    let (ids_a, ids_b) = (ids(a), ids(b));
    let keep = |f: &Frame, other: &std::collections::HashSet<u64>| {
        let (mut pos, mut radius, mut body) = (Vec::new(), Vec::new(), Vec::new());
        let (mut bodies, mut last) = (0u32, None);
        for (k, &id) in f.body_id.iter().enumerate() {
            if !other.contains(&id) {
                continue;
            }
            if last != Some(id) {
                bodies += 1;
                last = Some(id);
            }
            pos.push(Vec2::new(f.position[2 * k], f.position[2 * k + 1]));
            radius.push(f.radius[k]);
            body.push(bodies - 1);
        }
        Grains::new(pos, radius, body).map_err(|e| e.to_string())
    };
    Ok((keep(a, &ids_b)?, keep(b, &ids_a)?))
}

fn v2(v: &[f64]) -> Vec<Vec2> {
    v.chunks(2).map(|c| Vec2::new(c[0], c[1])).collect()
}

fn csv(path: &Path, header: &str, rows: &[Vec<String>]) -> Result<(), String> {
    let mut s = String::from(header);
    s.push('\n');
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    output::write_file(path, s.as_bytes())
}

/// Writes points as a two-column CSV (`header` names the columns).
fn points_csv(path: &Path, header: &str, points: &[Vec2]) -> Result<(), String> {
    let rows: Vec<Vec<String>> = points.iter().map(|q| vec![e(q.x), e(q.y)]).collect();
    csv(path, header, &rows)
}

fn e(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        String::new()
    }
}

fn plot_err(e: crate::plot::PlotError) -> String {
    e.to_string()
}

/// Everything the analyses read.
pub struct Inputs<'a> {
    /// The scenario.
    pub s: &'a Scenario,
    /// Series columns.
    pub columns: &'a [String],
    /// Series rows.
    pub rows: &'a [Vec<f64>],
    /// The snapshots taken during the run.
    pub snapshots: &'a [AnalysisSnapshot],
    /// The final state.
    pub state: &'a State,
    /// The run's frames (the bucket's fill over travel is measured on them).
    pub frames: &'a [Frame],
}

struct Ctx<'a> {
    inp: &'a Inputs<'a>,
    dir: std::path::PathBuf,
    files: Vec<String>,
    skipped: Vec<String>,
}

impl Ctx<'_> {
    fn col(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.inp.columns.iter().position(|c| c == name)?;
        Some(self.inp.rows.iter().map(|r| r[k]).collect())
    }
    fn path(&mut self, name: &str) -> std::path::PathBuf {
        let p = self.dir.join(name);
        self.files.push(format!("analysis/{name}"));
        p
    }
    fn snap(&self, label: &str) -> Option<&AnalysisSnapshot> {
        self.inp.snapshots.iter().find(|s| s.label == label)
    }
}

/// The class colours of the PDR map (classes of `rig::analysis::PDR_LIMITS`, >= 1.0 first).
const PDR_COLOURS: [(u8, u8, u8); 7] = [
    (165, 0, 38),
    (244, 109, 67),
    (253, 174, 97),
    (254, 224, 144),
    (171, 217, 233),
    (116, 173, 209),
    (69, 117, 180),
];

/// Limits of the y-ratio map's classes (d.y / |D|), from the top down.
const Y_LIMITS: [f64; 6] = [0.5, 0.1, 0.02, -0.02, -0.1, -0.5];

/// Writes all analyses into `dir/analysis/`; returns the analysis summary (also written as
/// `analysis/summary.json`). Analyses whose data the run lacks are listed under `skipped`.
pub fn write_all(dir: &Path, inp: &Inputs) -> Result<Option<Value>, String> {
    let Some(r) = resolve(inp.s) else {
        return Ok(None);
    };
    let adir = dir.join("analysis");
    std::fs::create_dir_all(&adir).map_err(|e| format!("{}: {e}", adir.display()))?;
    let mut c = Ctx {
        inp,
        dir: adir.clone(),
        files: Vec::new(),
        skipped: Vec::new(),
    };
    let mut out = serde_json::Map::new();
    out.insert("version".into(), json!(ANALYSIS_VERSION));
    out.insert("tool".into(), json!(r.tool));
    out.insert(
        "kind".into(),
        json!(if r.kind == ToolKind::Blade {
            "blade"
        } else {
            "bucket"
        }),
    );
    let t = &r.tool;
    let (Some(dx), Some(dy), Some(fx), Some(fy), Some(m), Some(time)) = (
        c.col(&format!("{t}.dx")),
        c.col(&format!("{t}.dy")),
        c.col(&format!("{t}.fx")),
        c.col(&format!("{t}.fy")),
        c.col(&format!("{t}.m")),
        c.col("time"),
    ) else {
        return Err(format!("series.csv has no columns of the tool {t}"));
    };
    let step = c.col("step").unwrap_or_default();
    // Rows of the cut: from the start snapshot on.
    let start_step = c.snap("start").map(|s| s.frame.step).unwrap_or(0);
    let i0 = step
        .iter()
        .position(|&s| s >= start_step as f64)
        .unwrap_or(0);
    let travel: Vec<f64> = (0..dx.len()).map(|k| (dx[k] - dx[i0]).abs()).collect();
    let rows: Vec<usize> = (i0..dx.len()).collect();
    if rows.len() < 2 {
        return Err(format!(
            "series.csv has {} rows after the tool started: too few to analyse",
            rows.len()
        ));
    }

    forces_per_part(&mut c, t, &rows, &travel, &time, &dx, &dy, &fx, &fy, &m)?;
    out.insert(
        "energy".into(),
        energies(&mut c, &r, &rows, &travel, &dx, &dy, &fx, &fy)?,
    );
    let tool_body = inp.state.walls.body_id(t).map_err(|e| e.to_string())? as usize;
    match r.kind {
        ToolKind::Blade => {
            let b = inp.s.blades.iter().find(|b| &b.name == t).unwrap();
            let g = scenario::blade_spec(b).geometry(b.tip_x, b.surface_y);
            out.insert(
                "application_point".into(),
                blade_application(&mut c, &g, &rows, &travel, &fx, &fy, &m)?,
            );
            out.insert(
                "transducer".into(),
                transducer(&mut c, &r, Some(&g), None, &rows, &time, &dx, &fx, &fy, &m)?,
            );
            out.insert("compressibility".into(), psi(&mut c, b, &g)?);
            out.insert("immersed_depth".into(), immersed_depth(&mut c, &g)?);
        }
        _ => {
            let b = inp.s.buckets.iter().find(|b| &b.name == t).unwrap();
            let g = scenario::bucket_spec(b).geometry(Vec2::new(b.arc_centre[0], b.arc_centre[1]));
            out.insert(
                "application_point".into(),
                bucket_application(&mut c, &g, &rows, &travel, &fx, &fy, &m)?,
            );
            out.insert(
                "transducer".into(),
                transducer(&mut c, &r, None, Some(&g), &rows, &time, &dx, &fx, &fy, &m)?,
            );
            out.insert("bvr".into(), bvr(&mut c, &r, &dx, &dy, i0)?);
            let body_pos = inp.state.walls.bodies[tool_body].pos;
            let fill = ra::bucket_fill(
                inp.state,
                &g.at_body_position(body_pos),
                crate::build::rig_tilt(inp.s),
                r.spec.repose_deg.to_radians(),
                r.spec.bed_solid_fraction,
            )
            .map_err(|e| e.to_string())?;
            out.insert(
                "fill_over_travel".into(),
                fill_over_travel(
                    &mut c,
                    &r,
                    (&g, scenario::bucket_spec(b).length),
                    tool_body,
                    [&step, &dx, &dy],
                    &travel,
                    i0,
                )?,
            );
            out.insert(
                "fill".into(),
                json!({
                    "inner_area_m2": fill.inner_area,
                    "reduced_area_m2": fill.reduced_area,
                    "solid_area_m2": fill.solid_area,
                    "reduced_solid_area_m2": fill.reduced_solid_area,
                    "total_percent": fill.total_percent,
                    "reduced_percent": fill.reduced_percent,
                    "repose_deg": r.spec.repose_deg,
                    "bed_solid_fraction": r.spec.bed_solid_fraction,
                }),
            );
        }
    }
    out.insert("particles".into(), particle_fields(&mut c, &r, tool_body)?);
    out.insert("skipped".into(), json!(c.skipped));
    out.insert("files".into(), json!(c.files));
    let v = Value::Object(out);
    let p = adir.join("summary.json");
    output::write_file(&p, serde_json::to_string_pretty(&v).unwrap().as_bytes())?;
    Ok(Some(v))
}

/// A part's name and its fx, fy, m columns.
type PartColumns = (String, Vec<f64>, Vec<f64>, Vec<f64>);

#[allow(clippy::too_many_arguments)]
fn forces_per_part(
    c: &mut Ctx,
    t: &str,
    rows: &[usize],
    travel: &[f64],
    time: &[f64],
    dx: &[f64],
    dy: &[f64],
    fx: &[f64],
    fy: &[f64],
    m: &[f64],
) -> Result<(), String> {
    let state = c.inp.state;
    let body = state.walls.body_id(t).map_err(|e| e.to_string())?;
    let parts: Vec<String> = state
        .walls
        .parts
        .iter()
        .filter(|p| p.body == body)
        .map(|p| p.name.clone())
        .collect();
    let mut cols: Vec<PartColumns> = Vec::new();
    for p in &parts {
        let get = |q: &str| c.col(&format!("{t}.{p}.{q}"));
        if let (Some(a), Some(b), Some(d)) = (get("fx"), get("fy"), get("m")) {
            cols.push((p.clone(), a, b, d));
        }
    }
    let mut header = String::from("time,travel,dx,dy,total.fx,total.fy,total.m");
    for (p, ..) in &cols {
        header += &format!(",{p}.fx,{p}.fy,{p}.m");
    }
    let data: Vec<Vec<String>> = rows
        .iter()
        .map(|&k| {
            let mut r = vec![
                e(time[k]),
                e(travel[k]),
                e(dx[k]),
                e(dy[k]),
                e(fx[k]),
                e(fy[k]),
                e(m[k]),
            ];
            for (_, a, b, d) in &cols {
                r.extend([e(a[k]), e(b[k]), e(d[k])]);
            }
            r
        })
        .collect();
    let p = c.path("forces.csv");
    csv(&p, &header, &data)?;
    for (q, name, what, unit) in [
        (0usize, "draft_parts.png", "draft Fx", "N"),
        (1, "vertical_parts.png", "vertical force Fy", "N"),
        (2, "moment_parts.png", "moment M about O", "N m"),
    ] {
        let total = [fx, fy, m][q];
        let mut series = vec![Series {
            label: "total".into(),
            points: rows.iter().map(|&k| (travel[k] * 1e3, total[k])).collect(),
            color: (0, 0, 0),
        }];
        for (i, (pname, a, b, d)) in cols.iter().enumerate() {
            let v = [a, b, d][q];
            series.push(Series {
                label: pname.clone(),
                points: rows.iter().map(|&k| (travel[k] * 1e3, v[k])).collect(),
                color: palette(i),
            });
        }
        let p = c.path(name);
        line_plot(
            &p,
            &format!("{t}: {what} per part"),
            "displacement of the tool [mm]",
            &format!("{what} [{unit}]"),
            &series,
        )
        .map_err(plot_err)?;
    }
    Ok(())
}

fn trapezoid(x: &[f64], f: &[f64]) -> Vec<f64> {
    let mut acc = vec![0.0; x.len()];
    for k in 1..x.len() {
        acc[k] = acc[k - 1] + 0.5 * (f[k] + f[k - 1]) * (x[k] - x[k - 1]);
    }
    acc
}

#[allow(clippy::too_many_arguments)]
fn energies(
    c: &mut Ctx,
    r: &Resolved,
    rows: &[usize],
    travel: &[f64],
    dx: &[f64],
    dy: &[f64],
    fx: &[f64],
    fy: &[f64],
) -> Result<Value, String> {
    let term = |n: &str| c.col(&format!("energy.{n}"));
    let zeros = vec![0.0; dx.len()];
    let get = |n: &str| term(n).unwrap_or_else(|| zeros.clone());
    let breakage = get("bond_breakage");
    let (b, ap, bo, st, ki, fr, fw, da, rm, re) = (
        get("boundary"),
        get("applied"),
        get("body"),
        get("strain"),
        get("kinetic"),
        get("friction"),
        get("friction_particle_wall"),
        get("damping"),
        get("removed"),
        get("residual"),
    );
    let totals = |k: usize| ra::EnergyTotals {
        boundary: b[k],
        applied: ap[k],
        body: bo[k],
        strain: st[k],
        kinetic: ki[k],
        friction: fr[k],
        friction_particle_wall: fw[k],
        damping: da[k],
        removed: rm[k],
        bond_breakage: breakage[k],
        residual: re[k],
    };
    let sel = |v: &[f64]| rows.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let ex = trapezoid(&sel(dx), &sel(fx));
    let ey = trapezoid(&sel(dy), &sel(fy));
    let i0 = rows[0];
    let s0 = totals(i0);
    let mut data = Vec::new();
    let mut share_series: Vec<Series> = [
        "body", "strain", "kinetic", "friction", "damping", "residual",
    ]
    .iter()
    .enumerate()
    .map(|(i, n)| Series {
        label: n.to_string(),
        points: Vec::new(),
        color: palette(i),
    })
    .collect();
    for (j, &k) in rows.iter().enumerate() {
        let rat = ra::energy_ratios(&s0, &totals(k));
        let mut row = vec![
            e(travel[k]),
            e(ex[j]),
            e(ey[j]),
            e(b[k] - s0.boundary),
            e(ap[k] - s0.applied),
        ];
        match rat {
            Some(q) => {
                row.extend(
                    [
                        q.body,
                        q.strain,
                        q.kinetic,
                        q.friction,
                        q.friction_particle_wall,
                        q.damping,
                        q.removed,
                        q.bond_breakage,
                        q.residual,
                        q.sum(),
                    ]
                    .map(e),
                );
                for (s, v) in share_series.iter_mut().zip([
                    q.body, q.strain, q.kinetic, q.friction, q.damping, q.residual,
                ]) {
                    s.points.push((travel[k] * 1e3, v));
                }
            }
            None => row.extend(std::iter::repeat_n(String::new(), 10)),
        }
        data.push(row);
    }
    let draft_name = if r.kind == ToolKind::Blade {
        "draft_energy"
    } else {
        "engaging_energy"
    };
    let p = c.path("energy.csv");
    csv(
        &p,
        &format!(
            "travel,{draft_name},vertical_work,boundary_work,applied_work,body_share,strain_share,kinetic_share,friction_share,friction_particle_wall_share,damping_share,removed_share,bond_breakage_share,residual_share,sum_of_shares"
        ),
        &data,
    )?;
    let p = c.path("energy_shares.png");
    // The first rows have almost no input work: their shares are noise; plot from 5 % of the travel.
    let tmax = travel[*rows.last().unwrap()];
    for s in &mut share_series {
        s.points.retain(|p| p.0 >= 0.05 * tmax * 1e3);
    }
    if share_series.iter().any(|s| !s.points.is_empty()) {
        line_plot(
            &p,
            &format!("{}: where the work went (shares of the input work)", r.tool),
            "displacement of the tool [mm]",
            "share of W = boundary + applied work [-]",
            &share_series,
        )
        .map_err(plot_err)?;
    }
    let last = *rows.last().unwrap();
    let q = ra::energy_ratios(&s0, &totals(last));
    let (dex, dey) = (*ex.last().unwrap(), *ey.last().unwrap());
    Ok(json!({
        draft_name: dex,
        "vertical_work": dey,
        "boundary_work": b[last] - s0.boundary,
        "applied_work": ap[last] - s0.applied,
        "tool_work_over_boundary_work": (dex + dey) / (b[last] - s0.boundary),
        "x_share_of_tool_work": dex / (dex + dey),
        "shares": q.map(|q| json!({
            "input_work": q.input,
            "body": q.body, "strain": q.strain, "kinetic": q.kinetic, "friction": q.friction,
            "friction_particle_wall": q.friction_particle_wall,
            "wall_share_of_friction": q.wall_share_of_friction,
            "damping": q.damping, "removed": q.removed, "bond_breakage": q.bond_breakage,
            "residual": q.residual, "sum": q.sum(),
        })),
    }))
}

#[allow(clippy::too_many_arguments)]
fn blade_application(
    c: &mut Ctx,
    g: &rig::geometry::BladeGeometry,
    rows: &[usize],
    travel: &[f64],
    fx: &[f64],
    fy: &[f64],
    m: &[f64],
) -> Result<Value, String> {
    let mut data = Vec::new();
    let mut pts = Vec::new();
    let mut second_half = Vec::new();
    let tmax = travel[*rows.last().unwrap()];
    for &k in rows {
        let f = Vec2::new(fx[k], fy[k]);
        let a = g.application_distance(f, m[k]);
        let frac = g.application_fraction_of_depth(f, m[k]);
        data.push(vec![
            e(travel[k]),
            a.map_or(String::new(), e),
            a.map_or(String::new(), |a| e(a / g.height)),
            frac.map_or(String::new(), e),
        ]);
        if let Some(fr) = frac {
            if fr.is_finite() && fr.abs() < 10.0 {
                pts.push((travel[k] * 1e3, fr));
                if travel[k] >= 0.5 * tmax {
                    second_half.push(fr);
                }
            }
        }
    }
    let p = c.path("application_point.csv");
    csv(&p, "travel,a,b,height_over_depth", &data)?;
    if !pts.is_empty() {
        let p = c.path("application_point.png");
        line_plot(
            &p,
            "Application point of the resultant: height above the bottom edge / h",
            "displacement of the tool [mm]",
            "a sin(alpha) / h [-]",
            &[Series {
                label: String::new(),
                points: pts,
                color: palette(0),
            }],
        )
        .map_err(plot_err)?;
    }
    let mean = (!second_half.is_empty())
        .then(|| second_half.iter().sum::<f64>() / second_half.len() as f64);
    Ok(json!({ "mean_height_over_depth_second_half": mean }))
}

#[allow(clippy::too_many_arguments)]
fn bucket_application(
    c: &mut Ctx,
    g: &rig::geometry::BucketGeometry,
    rows: &[usize],
    travel: &[f64],
    fx: &[f64],
    fy: &[f64],
    m: &[f64],
) -> Result<Value, String> {
    let mut data = Vec::new();
    let (mut px, mut py) = (Vec::new(), Vec::new());
    let mut on = 0usize;
    for &k in rows {
        let pts = g.application_points(Vec2::new(fx[k], fy[k]), m[k]);
        match pts.first() {
            Some((face, p)) => {
                on += 1;
                data.push(vec![
                    e(travel[k]),
                    format!("{face:?}"),
                    e(p.x),
                    e(p.y),
                    pts.len().to_string(),
                ]);
                px.push((travel[k] * 1e3, p.x));
                py.push((travel[k] * 1e3, p.y));
            }
            None => data.push(vec![
                e(travel[k]),
                String::new(),
                String::new(),
                String::new(),
                "0".into(),
            ]),
        }
    }
    let p = c.path("application_point.csv");
    csv(&p, "travel,face,x_local,y_local,intersections", &data)?;
    if !px.is_empty() {
        let p = c.path("application_point.png");
        line_plot(
            &p,
            "Application point on the bucket's inner outline (x'y' at the arc centre)",
            "displacement of the tool [mm]",
            "x', y' [m]",
            &[
                Series {
                    label: "x'".into(),
                    points: px,
                    color: palette(0),
                },
                Series {
                    label: "y'".into(),
                    points: py,
                    color: palette(1),
                },
            ],
        )
        .map_err(plot_err)?;
    }
    Ok(json!({ "rows_on_the_outline": on, "rows": rows.len() }))
}

#[allow(clippy::too_many_arguments)]
fn transducer(
    c: &mut Ctx,
    r: &Resolved,
    blade: Option<&rig::geometry::BladeGeometry>,
    bucket: Option<&rig::geometry::BucketGeometry>,
    rows: &[usize],
    time: &[f64],
    dx: &[f64],
    fx: &[f64],
    fy: &[f64],
    m: &[f64],
) -> Result<Value, String> {
    let ts = &r.spec.transducer;
    let mut t = match blade {
        Some(g) => Transducer::for_blade(g),
        None => Transducer::for_bucket(),
    };
    if ts.strain_noise > 0.0 {
        t.noise = Some(GaugeNoise {
            strain_std: ts.strain_noise,
            seed: ts.seed,
        });
    }
    if ts.filter_time_constant > 0.0 {
        t.filter_time_constant = Some(ts.filter_time_constant);
    }
    t.bearing_friction = ts.bearing_friction;
    let method = match ts.method {
        TransducerMethodName::First => Method::First,
        TransducerMethodName::Second => Method::Second,
    };
    let loads: Vec<ToolLoad> = rows
        .iter()
        .map(|&k| ToolLoad {
            force: Vec2::new(fx[k], fy[k]),
            moment: m[k],
        })
        .collect();
    // Dead weights up to 1.2 x the largest load of each channel, at least 200 N (20 N m): a
    // calibration well above the gauge noise.
    let big = |f: &dyn Fn(&ToolLoad) -> f64, floor: f64| {
        (1.2 * loads.iter().map(|l| f(l).abs()).fold(0.0, f64::max)).max(floor)
    };
    let (n, s) = (t.n(), t.s());
    let cal = t
        .calibrate(
            [
                big(&|l| l.force.x, 200.0),
                big(&|l| l.moment, 20.0),
                big(&|l| l.force.dot(&s), 200.0),
                big(&|l| l.force.dot(&n), 200.0),
            ],
            20,
        )
        .map_err(|e| e.to_string())?;
    let samples: Vec<(f64, ToolLoad, f64)> = rows
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            let v = if j == 0 { 0.0 } else { dx[k] - dx[rows[j - 1]] };
            (time[k], loads[j], v.signum() * (v != 0.0) as i32 as f64)
        })
        .collect();
    let readings = t.record(&samples).map_err(|e| e.to_string())?;
    let mut data = Vec::new();
    let (mut err_n, mut max_err_n) = (0.0f64, 0.0f64);
    let (mut sim_pts, mut rec_pts) = (Vec::new(), Vec::new());
    for (j, rd) in readings.iter().enumerate() {
        let k = rows[j];
        let out = t.reconstruct(rd, &cal, method);
        let (fn_sim, fs_sim) = (loads[j].force.dot(&n), loads[j].force.dot(&s));
        let d = out.normal - fn_sim;
        err_n += d * d;
        max_err_n = max_err_n.max(d.abs());
        sim_pts.push((dx[k] * 1e3, fn_sim));
        rec_pts.push((dx[k] * 1e3, out.normal));
        let mut row = vec![
            e(time[k]),
            e(dx[k]),
            e(rd.draft),
            e(rd.moment),
            e(rd.shear),
            e(rd.normal),
            e(out.normal),
            e(out.shear),
            e(out.moment),
            e(out.force.x),
            e(out.force.y),
        ];
        match (blade, bucket) {
            (Some(g), _) => {
                row.push(out.application_distance.map_or(String::new(), e));
                row.push(out.b.map_or(String::new(), e));
                row.push(
                    g.application_distance(loads[j].force, loads[j].moment)
                        .map_or(String::new(), e),
                );
            }
            (None, Some(g)) => {
                let p = g.application_points(out.force, out.moment);
                match p.first() {
                    Some((face, q)) => row.extend([format!("{face:?}"), e(q.x), e(q.y)]),
                    None => row.extend([String::new(), String::new(), String::new()]),
                }
            }
            _ => {}
        }
        row.extend([e(fn_sim), e(fs_sim), e(loads[j].moment)]);
        data.push(row);
    }
    let point_cols = if blade.is_some() {
        "a,b,a_simulated"
    } else {
        "face,x_local,y_local"
    };
    let p = c.path("transducer.csv");
    csv(
        &p,
        &format!(
            "time,dx,draft_V,moment_V,shear_V,normal_V,Fn,Fs,M,Fx,Fy,{point_cols},Fn_simulated,Fs_simulated,M_simulated"
        ),
        &data,
    )?;
    let p = c.path("transducer.png");
    line_plot(
        &p,
        &format!(
            "{}: virtual transducer, Fn reconstructed vs simulated",
            r.tool
        ),
        "dx [mm]",
        "Fn [N]",
        &[
            Series {
                label: "simulated".into(),
                points: sim_pts,
                color: (0, 0, 0),
            },
            Series {
                label: format!("reconstructed ({:?} method)", method),
                points: rec_pts,
                color: palette(1),
            },
        ],
    )
    .map_err(plot_err)?;
    let std = t.noise_std(ts.strain_noise);
    Ok(json!({
        "method": ts.method,
        "strain_noise": ts.strain_noise,
        "filter_time_constant": ts.filter_time_constant,
        "calibration": { "draft": cal.draft, "moment": cal.moment, "shear": cal.shear, "normal": cal.normal },
        "normal_rms_error": (err_n / readings.len().max(1) as f64).sqrt(),
        "normal_max_error": max_err_n,
        "noise_std": { "draft": std[0], "moment": std[1], "shear": std[2], "normal": std[3] },
    }))
}

/// The bed surface ahead of the blade before it moved (the mean of the surface profile from the
/// face to the far end of the bed) and the immersed depth it gives, beside the nominal h: the
/// theories are evaluated at h, so a bed that settled off its nominal surface shows here.
fn immersed_depth(c: &mut Ctx, g: &rig::geometry::BladeGeometry) -> Result<Value, String> {
    let Some(start) = c.snap("start") else {
        c.skipped
            .push("immersed depth: no sample before the blade moved".into());
        return Ok(Value::Null);
    };
    let before = grains_of(&start.frame)?;
    let x0 = g.tip.x + (g.depth * g.alpha.cos() / g.alpha.sin()).max(0.0);
    let x1 = right_edge(&before);
    let bins = c.inp.s.analysis.as_ref().map_or(100, |a| a.surface_bins);
    let Some(surface) = (x1 > x0)
        .then(|| ra::mean_height(&ra::surface_profile_of(&before, x0, x1, bins)))
        .flatten()
    else {
        c.skipped
            .push("immersed depth: no bed in front of the blade".into());
        return Ok(Value::Null);
    };
    let measured = surface - g.tip.y;
    Ok(json!({
        "bed_surface_m": surface,
        "nominal_surface_m": g.tip.y + g.depth,
        "measured_m": measured,
        "nominal_h_m": g.depth,
        "measured_over_nominal": measured / g.depth,
    }))
}

fn psi(
    c: &mut Ctx,
    b: &scenario::BladeSection,
    g: &rig::geometry::BladeGeometry,
) -> Result<Value, String> {
    if c.inp.s.constant_depth.is_some() {
        // psi measures the heave; the constant-depth mode removes it.
        c.skipped.push(
            "compressibility: [constant_depth] removes the material that rises above the surface"
                .into(),
        );
        return Ok(Value::Null);
    }
    let Some(start) = c.snap("start") else {
        c.skipped
            .push("compressibility: no sample before the blade moved".into());
        return Ok(Value::Null);
    };
    let before = grains_of(&start.frame)?;
    let st = c.inp.state;
    let p = &st.particles.pebbles;
    let after =
        Grains::new(p.pos.clone(), p.radius.clone(), p.body.clone()).map_err(|e| e.to_string())?;
    let t = &b.name;
    let d_final = displacement_of(st, t).unwrap_or_default();
    let d0 = Vec2::new(start.displacement[0], start.displacement[1]);
    let x = (d_final - d0).norm();
    if x <= 0.0 {
        c.skipped
            .push("compressibility: the blade did not move".into());
        return Ok(Value::Null);
    }
    // From the face at the surface (in front of the final blade) to the far end of the bed.
    let cot = g.alpha.cos() / g.alpha.sin();
    let x0 = g.tip.x + d_final.x - (g.depth * cot).max(0.0);
    let x1 = right_edge(&after);
    if x1 <= x0 {
        c.skipped
            .push("compressibility: no bed in front of the blade".into());
        return Ok(Value::Null);
    }
    let bins = c.inp.s.analysis.as_ref().map_or(100, |a| a.surface_bins);
    let pb = ra::surface_profile_of(&before, x0, x1, bins);
    let pa = ra::surface_profile_of(&after, x0, x1, bins);
    let (psi, a1, level) =
        ra::compressibility_of_profiles(&pb, &pa, x0, x1, x, g.depth).map_err(|e| e.to_string())?;
    let dxb = (x1 - x0) / bins as f64;
    let data: Vec<Vec<String>> = (0..bins)
        .map(|k| {
            vec![
                e(x0 + (k as f64 + 0.5) * dxb),
                pb[k].map_or(String::new(), e),
                pa[k].map_or(String::new(), e),
            ]
        })
        .collect();
    let path = c.path("surface.csv");
    csv(&path, "x,surface_before,surface_after", &data)?;
    let path = c.path("surface.png");
    let pts = |v: &[Option<f64>]| {
        (0..bins)
            .filter_map(|k| v[k].map(|y| (x0 + (k as f64 + 0.5) * dxb, y)))
            .collect::<Vec<_>>()
    };
    line_plot(
        &path,
        &format!("Free surface in front of the blade: psi = {psi:.3}"),
        "x [m]",
        "surface height [m]",
        &[
            Series {
                label: "before the cut".into(),
                points: pts(&pb),
                color: palette(0),
            },
            Series {
                label: "at the end".into(),
                points: pts(&pa),
                color: palette(1),
            },
            Series {
                label: "initial level".into(),
                points: vec![(x0, level), (x1, level)],
                color: (120, 120, 120),
            },
        ],
    )
    .map_err(plot_err)?;
    Ok(json!({
        "psi": psi,
        "heave_area_m2": a1,
        "displaced_area_m2": x * g.depth,
        "initial_surface_m": level,
        "displacement_m": x,
        "range": [x0, x1],
    }))
}

fn bvr(c: &mut Ctx, r: &Resolved, dx: &[f64], dy: &[f64], i0: usize) -> Result<Value, String> {
    let x: Vec<f64> = dx[i0..].iter().map(|v| v - dx[i0]).collect();
    let y: Vec<f64> = dy[i0..].iter().map(|v| v - dy[i0]).collect();
    let max = x.iter().copied().fold(0.0, f64::max);
    let mut w = r.spec.bvr_window;
    let clipped = max < w[1];
    if clipped {
        w = [max / 8.0, 7.0 * max / 8.0];
    }
    match ra::bucket_velocity_ratio(&x, &y, w[0], w[1]) {
        Ok(b) => Ok(json!({ "bvr": b, "window": w, "clipped_to_travel": clipped })),
        Err(e) => {
            c.skipped.push(format!("bvr: {e}"));
            Ok(Value::Null)
        }
    }
}

/// The bucket's fill at each frame of the drag (`fill.csv`, `fill.png`, Fig. 6.24's curves) and
/// at two bucket lengths of travel (Sec. 6.4), interpolated between the two frames round it. The
/// bucket only translates (its arm is vertical), so its pose at a frame is the final one moved
/// back by the displacement it made since (from the series, between its rows); a grain's pebbles
/// count with its clump's area, as in `rig::analysis::bucket_fill`.
fn fill_over_travel(
    c: &mut Ctx,
    r: &Resolved,
    (g, length): (&rig::geometry::BucketGeometry, f64),
    tool_body: usize,
    [step, dx, dy]: [&[f64]; 3],
    travel: &[f64],
    i0: usize,
) -> Result<Value, String> {
    let st = c.inp.state;
    let d_final = displacement_of(st, &r.tool).unwrap_or_default();
    let pos_final = st.walls.bodies[tool_body].pos;
    let scales: std::collections::HashMap<u64, f64> = st
        .particles
        .bodies
        .id
        .iter()
        .copied()
        .zip(ra::clump_area_scales(st))
        .collect();
    let start = step.get(i0).copied().unwrap_or(0.0);
    let at = |col: &[f64], s: f64| -> f64 { interpolate(step, col, s) };
    let beta = crate::build::rig_tilt(c.inp.s);
    let repose = r.spec.repose_deg.to_radians();
    let mut rows = Vec::new();
    for f in c.inp.frames.iter().filter(|f| f.step as f64 >= start) {
        let s = f.step as f64;
        let (x, y) = (at(dx, s), at(dy, s));
        let pose = pos_final + Vec2::new(x - d_final.x, y - d_final.y);
        let mut disks = Vec::with_capacity(f.radius.len());
        for i in 0..f.radius.len() {
            let scale = *scales.get(&f.body_id[i]).ok_or_else(|| {
                format!(
                    "frame {}: body {} is not in the final state (grains removed during the drag)",
                    f.index, f.body_id[i]
                )
            })?;
            let centre = Vec2::new(f.position[2 * i], f.position[2 * i + 1]);
            disks.push((centre, f.radius[i], scale));
        }
        let fill = ra::fill_of_disks(
            disks,
            &g.at_body_position(pose),
            beta,
            repose,
            r.spec.bed_solid_fraction,
        )
        .map_err(|e| e.to_string())?;
        let travel = (x - at(dx, start)).abs();
        rows.push((f.step, travel, fill.total_percent, fill.reduced_percent));
    }
    let two = 2.0 * length;
    if rows.is_empty() {
        c.skipped.push(
            "fill over travel: the run has no frames of the drag ([output] frame_every)".into(),
        );
        return Ok(Value::Null);
    }
    let data: Vec<Vec<String>> = rows
        .iter()
        .map(|&(s, x, t, red)| vec![s.to_string(), e(x), e(t), e(red)])
        .collect();
    let p = c.path("fill.csv");
    csv(&p, "step,travel,total_percent,reduced_percent", &data)?;
    let p = c.path("fill.png");
    let series = |label: &str, k: usize| Series {
        label: label.into(),
        points: rows
            .iter()
            .map(|row| (row.1 * 1e3, if k == 0 { row.2 } else { row.3 }))
            .collect(),
        color: palette(k),
    };
    line_plot(
        &p,
        "Bucket fill over the drag (at the run's frames)",
        "displacement of the tool [mm]",
        "fill [% of the inner area]",
        &[series("total", 0), series("reduced (repose-limited)", 1)],
    )
    .map_err(plot_err)?;
    let max_travel = travel.iter().copied().fold(0.0, f64::max);
    let mut out = json!({
        "frames": rows.len(),
        "file": "analysis/fill.csv",
        "two_lengths_travel": two,
    });
    // Where the bucket is first full (total fill 100 %), between the frames round it (Sec. 6.4:
    // at 2.25 bucket lengths in corn at beta 0).
    if let Some(w) = rows.windows(2).find(|w| w[0].2 < 100.0 && w[1].2 >= 100.0) {
        let u = (100.0 - w[0].2) / (w[1].2 - w[0].2);
        let at = w[0].1 + u * (w[1].1 - w[0].1);
        out["full_at_travel"] = json!(at);
        out["full_at_bucket_lengths"] = json!(2.0 * at / two);
    }
    match rows.windows(2).find(|w| w[0].1 <= two && two <= w[1].1) {
        Some(w) => {
            let u = if w[1].1 > w[0].1 { (two - w[0].1) / (w[1].1 - w[0].1) } else { 0.0 };
            let lerp = |a: f64, b: f64| a + u * (b - a);
            out["two_lengths"] = json!({
                "total_percent": lerp(w[0].2, w[1].2),
                "reduced_percent": lerp(w[0].3, w[1].3),
                "between_travels": [w[0].1, w[1].1],
            });
        }
        None => c.skipped.push(format!(
            "fill at two bucket lengths ({two:.3} m): the frames of the drag span {:.3}-{:.3} m (travel {max_travel:.3} m)",
            rows[0].1,
            rows.last().unwrap().1
        )),
    }
    Ok(out)
}

/// `col` at step `s`, linear between the series rows round it (their end values outside).
fn interpolate(step: &[f64], col: &[f64], s: f64) -> f64 {
    match step.iter().position(|&x| x >= s) {
        None => *col.last().unwrap_or(&0.0),
        Some(0) => col[0],
        Some(k) => {
            let (s0, s1) = (step[k - 1], step[k]);
            let u = if s1 > s0 { (s - s0) / (s1 - s0) } else { 1.0 };
            col[k - 1] + u * (col[k] - col[k - 1])
        }
    }
}

/// Bounds of the grains (and a margin).
fn bounds_of(g: &Grains) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (p, r) in g.pos.iter().zip(&g.radius) {
        x0 = x0.min(p.x - r);
        x1 = x1.max(p.x + r);
        y0 = y0.min(p.y - r);
        y1 = y1.max(p.y + r);
    }
    let m = 0.02 * (x1 - x0);
    (x0 - m, x1 + m, y0 - m, y1 + m)
}

fn particle_fields(c: &mut Ctx, r: &Resolved, tool_body: usize) -> Result<Value, String> {
    let st = c.inp.state;
    let d_final = displacement_of(st, &r.tool).unwrap_or_default();
    let mut out = serde_json::Map::new();
    // Force chains: at the end of the window if there is one, else at the end of the run.
    let (chain_frame, chain_d) = match c.snap("window_end") {
        Some(s) => (
            s.frame.clone(),
            Vec2::new(s.displacement[0], s.displacement[1]),
        ),
        None => (output::frame_of(st, 0, 0), d_final),
    };
    {
        let g = grains_of(&chain_frame)?;
        let pairs: Vec<(u32, u32)> = chain_frame
            .contact_pebbles
            .chunks(2)
            .map(|q| (q[0], q[1]))
            .collect();
        let forces = v2(&chain_frame.contact_force);
        let (chains, mean) = fields::force_chains(&g.pos, &pairs, &forces, r.spec.force_chain_min)
            .map_err(|e| e.to_string())?;
        let data: Vec<Vec<String>> = chains
            .iter()
            .map(|q| {
                vec![
                    e(q.a.x),
                    e(q.a.y),
                    e(q.b.x),
                    e(q.b.y),
                    e(q.normal_force),
                    e(q.relative),
                ]
            })
            .collect();
        let p = c.path("force_chains.csv");
        csv(&p, "x_a,y_a,x_b,y_b,normal_force,relative", &data)?;
        let bnds = bounds_of(&g);
        let grey: Vec<_> = g
            .pos
            .iter()
            .zip(&g.radius)
            .map(|(p, r)| (p.x, p.y, *r, (225, 225, 225)))
            .collect();
        let lines: Vec<_> = chains
            .iter()
            .map(|q| {
                (
                    q.a.x,
                    q.a.y,
                    q.b.x,
                    q.b.y,
                    (1.0 + 2.0 * q.relative).min(10.0).round() as u32,
                    (180, 0, 0),
                )
            })
            .collect();
        let p = c.path("force_chains.png");
        scene_plot(
            &p,
            &format!(
                "Force chains at t = {:.4} s: contacts >= {} x the mean normal force ({mean:.3} N), width ~ force",
                chain_frame.time, r.spec.force_chain_min
            ),
            bnds,
            &[
                Layer::Disks(grey),
                Layer::Segments(lines),
                crate::output::walls_layer(st, Some(tool_body), d_final - chain_d),
            ],
            &[],
        )
        .map_err(plot_err)?;
        out.insert(
            "force_chains".into(),
            json!({ "contacts_drawn": chains.len(), "contacts": pairs.len(), "mean_normal_force": mean, "time": chain_frame.time }),
        );
    }
    let (Some(reset), Some(end)) = (c.snap("reset"), c.snap("window_end")) else {
        c.skipped.push(format!(
            "displacement ratios, rupture line, velocity field{}: the tool did not travel reset_displacement + window = {} m",
            if r.kind == ToolKind::Blade { "" } else { ", shear zones" },
            r.spec.reset_displacement + r.spec.window
        ));
        return Ok(Value::Object(out));
    };
    let (reset, end) = (reset.clone(), end.clone());
    let (g0, g1) = common_grains(&reset.frame, &end.frame)?;
    let p0 = g0.body_points();
    let p1 = g1.body_points();
    let d_reset = Vec2::new(reset.displacement[0], reset.displacement[1]);
    let d_end = Vec2::new(end.displacement[0], end.displacement[1]);
    let dd = d_end - d_reset;
    let map = fields::displacement_ratio_map(&p0, &p1, dd).map_err(|e| e.to_string())?;
    let classes: Vec<usize> = map
        .iter()
        .map(|q| ra::pdr_class(q.total, &ra::PDR_LIMITS))
        .collect();
    let data: Vec<Vec<String>> = (0..p0.len())
        .map(|k| {
            vec![
                k.to_string(),
                e(p0[k].x),
                e(p0[k].y),
                e(map[k].total),
                e(map[k].x),
                e(map[k].y),
                classes[k].to_string(),
            ]
        })
        .collect();
    let p = c.path("pdr.csv");
    csv(&p, "body,x,y,pdr_total,pdr_x,pdr_y,class", &data)?;
    let bnds = bounds_of(&g1);
    let walls_end = crate::output::walls_layer(st, Some(tool_body), d_final - d_end);
    // Pebbles coloured by their body's class.
    let colour_disks = |col: &dyn Fn(usize) -> (u8, u8, u8)| -> Layer {
        Layer::Disks(
            g1.pos
                .iter()
                .zip(&g1.radius)
                .zip(&g1.body)
                .map(|((p, r), b)| (p.x, p.y, *r, col(*b as usize)))
                .collect(),
        )
    };
    let mut legend: Vec<(String, (u8, u8, u8))> = Vec::new();
    for (k, col) in PDR_COLOURS.iter().enumerate() {
        let label = match k {
            0 => format!("PDR >= {}", ra::PDR_LIMITS[0]),
            k if k < ra::PDR_LIMITS.len() => {
                format!("{} - {}", ra::PDR_LIMITS[k], ra::PDR_LIMITS[k - 1])
            }
            _ => format!("< {}", ra::PDR_LIMITS[ra::PDR_LIMITS.len() - 1]),
        };
        legend.push((label, *col));
    }
    let p = c.path("pdr_total.png");
    scene_plot(
        &p,
        &format!(
            "Particle displacement ratio |d| / |D| over {:.1} mm after a reset at {:.1} mm",
            dd.norm() * 1e3,
            d_reset.norm() * 1e3
        ),
        bnds,
        &[
            colour_disks(&|b| PDR_COLOURS[classes[b]]),
            walls_end.clone(),
        ],
        &legend,
    )
    .map_err(plot_err)?;
    let y_class = |v: f64| {
        Y_LIMITS
            .iter()
            .position(|&l| v >= l)
            .unwrap_or(Y_LIMITS.len())
    };
    let y_legend: Vec<(String, (u8, u8, u8))> = (0..=Y_LIMITS.len())
        .map(|k| {
            let label = match k {
                0 => format!("d.y/|D| >= {}", Y_LIMITS[0]),
                k if k < Y_LIMITS.len() => format!("{} - {}", Y_LIMITS[k], Y_LIMITS[k - 1]),
                _ => format!("< {}", Y_LIMITS[Y_LIMITS.len() - 1]),
            };
            (label, PDR_COLOURS[k])
        })
        .collect();
    let p = c.path("pdr_y.png");
    scene_plot(
        &p,
        "Vertical displacement ratio d.y / |D| (up: red, down: blue)",
        bnds,
        &[
            colour_disks(&|b| PDR_COLOURS[y_class(map[b].y)]),
            walls_end.clone(),
        ],
        &y_legend,
    )
    .map_err(plot_err)?;
    let hist = ra::pdr_histogram(
        &map.iter().map(|q| q.total).collect::<Vec<_>>(),
        &ra::PDR_LIMITS,
    );
    out.insert(
        "pdr".into(),
        json!({
            "reset_displacement_m": d_reset.norm(),
            "window_m": dd.norm(),
            "limits": ra::PDR_LIMITS,
            "histogram": hist,
        }),
    );

    // The rupture line ahead of the blade's tip at the window end (Sec. 5.4). A bucket's is the
    // Dead Load Rupture Line, with its shear zones below.
    if r.kind != ToolKind::Blade {
        c.skipped.push(
            "rupture line ahead of the tool (a blade's, Sec. 5.4): a bucket's is the dead load's \
             front (dead_load_line)"
                .into(),
        );
    } else {
        let b = c.inp.s.blades.iter().find(|b| b.name == r.tool).unwrap();
        let g = scenario::blade_spec(b).geometry(b.tip_x, b.surface_y);
        let cot = g.alpha.cos() / g.alpha.sin();
        let (edge, front_x, depth) = (
            g.tip + d_end,
            g.tip.x + d_end.x - (g.depth * cot).max(0.0),
            g.depth,
        );
        // The rupture line runs from the tip to the undisturbed surface (tip + h): the heap
        // above it is not part of it.
        let top = edge.y + depth;
        let search = fields::RuptureSearch {
            threshold: r.spec.rupture_threshold,
            min_y: edge.y,
            min_x: front_x,
            y_range: (edge.y, top),
            bands: r.spec.rupture_bands,
            min_neighbours: r.spec.rupture_min_neighbours,
            neighbour_radius: 4.0 * g0.radius.iter().copied().fold(0.0, f64::max),
            front_quantile: r.spec.rupture_front_quantile,
        };
        let line = fields::rupture_line(&g0, &p0, &p1, &search).map_err(|e| e.to_string())?;
        let zone = fields::moving_zone_boundary(
            &p0,
            &map.iter().map(|q| q.total).collect::<Vec<_>>(),
            r.spec.moving_zone_pdr,
            &search,
        )
        .map_err(|e| e.to_string())?;
        let p = c.path("rupture_zone_front.csv");
        points_csv(&p, "x,y", &zone.front)?;
        let p = c.path("rupture_marked.csv");
        points_csv(&p, "x,y", &line.marked)?;
        let p = c.path("rupture_front.csv");
        points_csv(&p, "x,y", &line.front)?;
        let mut layers = vec![
            colour_disks(&|_| (225, 225, 225)),
            Layer::Points(
                line.marked
                    .iter()
                    .map(|q| (q.x, q.y, 2, (214, 39, 40)))
                    .collect(),
            ),
            Layer::Points(
                line.front
                    .iter()
                    .map(|q| (q.x, q.y, 4, (31, 119, 180)))
                    .collect(),
            ),
            walls_end.clone(),
        ];
        let theory = c.inp.s.compare.as_ref().map(|cmp| 45.0 - 0.5 * cmp.phi_deg);
        // The theories' rupture lines for the blade's own alpha and delta: straight from the tip
        // at their rupture angle (Coulomb's optimum wedge; the characteristics' chord from the
        // tip to where the outermost slip line surfaces), each reaching the undisturbed surface
        // h above it.
        let theories: Vec<(&str, f64, (u8, u8, u8))> = match c.inp.s.compare.as_ref() {
            Some(cmp) => {
                let p = crate::compare::soil_params(
                    c.inp.s,
                    b,
                    cmp.phi_deg,
                    cmp.delta_deg,
                    cmp.bulk_density,
                    depth,
                );
                [
                    (
                        "Coulomb",
                        soil_mech::coulomb(&p).map(|w| w.force.rupture_angle_deg),
                        (255, 127, 14),
                    ),
                    (
                        "characteristics",
                        soil_mech::characteristics(&p).map(|w| w.force.rupture_angle_deg),
                        (148, 103, 189),
                    ),
                ]
                .into_iter()
                .filter_map(|(name, angle, col)| angle.ok().flatten().map(|a| (name, a, col)))
                .collect()
            }
            _ => Vec::new(),
        };
        let surfaces_ahead = |angle_deg: f64| depth / angle_deg.to_radians().tan();
        for (_, angle, col) in &theories {
            let dx = surfaces_ahead(*angle);
            layers.push(Layer::Segments(vec![(
                edge.x,
                edge.y,
                edge.x + dx,
                edge.y + depth,
                2,
                *col,
            )]));
        }
        layers.push(Layer::Points(
            zone.front
                .iter()
                .map(|q| (q.x, q.y, 4, (44, 160, 44)))
                .collect(),
        ));
        for (l, col) in [(&line, (0, 0, 0)), (&zone, (44, 160, 44))] {
            if let Some(f) = &l.fit {
                let (a, b) = (l.front.first().unwrap(), l.front.last().unwrap());
                let t0 = (a - f.point).dot(&f.direction);
                let t1 = (b - f.point).dot(&f.direction);
                let (q0, q1) = (f.point + t0 * f.direction, f.point + t1 * f.direction);
                layers.push(Layer::Segments(vec![(q0.x, q0.y, q1.x, q1.y, 3, col)]));
            }
        }
        let p = c.path("rupture.png");
        scene_plot(
            &p,
            &format!(
                "Rupture line: pairs separated by >= {} % {}; PDR >= {} boundary {}",
                r.spec.rupture_threshold * 100.0,
                line.fit.map_or("- (no line)".to_string(), |f| format!(
                    "{:.1} deg",
                    f.angle_deg
                )),
                r.spec.moving_zone_pdr,
                zone.fit.map_or("- (no line)".to_string(), |f| format!(
                    "{:.1} deg",
                    f.angle_deg
                ))
            ),
            bnds,
            &layers,
            &[
                ("separated pairs".into(), (214, 39, 40)),
                (
                    "front of the separated pairs, fitted (black)".into(),
                    (31, 119, 180),
                ),
                (
                    format!("front of PDR >= {}, fitted", r.spec.moving_zone_pdr),
                    (44, 160, 44),
                ),
            ]
            .into_iter()
            .chain(
                theories.iter().map(|(name, angle, col)| {
                    (format!("{name}: {angle:.1} deg from the tip"), *col)
                }),
            )
            .collect::<Vec<_>>(),
        )
        .map_err(plot_err)?;
        out.insert(
            "rupture".into(),
            json!({
                "threshold": r.spec.rupture_threshold,
                "min_neighbours": r.spec.rupture_min_neighbours,
                "front_quantile": r.spec.rupture_front_quantile,
                "y_range_m": [search.y_range.0, search.y_range.1],
                "marked_pairs": line.marked.len(),
                "front_points": line.front.len(),
                "angle_deg": line.fit.map(|f| f.angle_deg),
                "rms_m": line.fit.map(|f| f.rms),
                "distance_ahead_at_surface_m": line.front.last().map(|q| q.x - front_x),
                "theory_45_minus_phi_over_2_deg": theory,
                "theories": theories
                    .iter()
                    .map(|(name, angle, _)| {
                        (
                            name.to_string(),
                            json!({
                                "angle_deg": angle,
                                "surfaces_ahead_of_tip_m": surfaces_ahead(*angle),
                            }),
                        )
                    })
                    .collect::<serde_json::Map<_, _>>(),
                "tip_m": [edge.x, edge.y],
                "moving_zone": {
                    "pdr_limit": r.spec.moving_zone_pdr,
                    "front_points": zone.front.len(),
                    "angle_deg": zone.fit.map(|f| f.angle_deg),
                    "rms_m": zone.fit.map(|f| f.rms),
                    "distance_ahead_at_surface_m": zone.front.last().map(|q| q.x - front_x),
                },
                "depth_m": depth,
            }),
        );
    }

    // Velocity field of the tracers over the window.
    let dt = end.frame.time - reset.frame.time;
    let [nx, ny] = r.spec.velocity_cells;
    let cells = fields::velocity_field(
        &p0,
        &p1,
        dt,
        r.spec.tracer_every,
        Vec2::new(bnds.0, bnds.2),
        Vec2::new(bnds.1, bnds.3),
        nx,
        ny,
    )
    .map_err(|e| e.to_string())?;
    let data: Vec<Vec<String>> = cells
        .iter()
        .map(|q| {
            vec![
                e(q.centre.x),
                e(q.centre.y),
                e(q.velocity.x),
                e(q.velocity.y),
                q.tracers.to_string(),
            ]
        })
        .collect();
    let p = c.path("velocity_field.csv");
    csv(&p, "x,y,vx,vy,tracers", &data)?;
    let vmax = cells.iter().map(|q| q.velocity.norm()).fold(0.0, f64::max);
    let cell = ((bnds.1 - bnds.0) / nx as f64).min((bnds.3 - bnds.2) / ny as f64);
    let k = if vmax > 0.0 { 0.9 * cell / vmax } else { 0.0 };
    let arrows: Vec<_> = cells
        .iter()
        .filter(|q| q.tracers > 0 && q.velocity.norm() > 0.0)
        .map(|q| {
            (
                q.centre.x - 0.5 * k * q.velocity.x,
                q.centre.y - 0.5 * k * q.velocity.y,
                k * q.velocity.x,
                k * q.velocity.y,
                (31, 119, 180),
            )
        })
        .collect();
    let p = c.path("velocity_field.png");
    scene_plot(
        &p,
        &format!(
            "Velocity of tracer particles over the window (largest {:.2} mm/s; tool {:.2} mm/s)",
            vmax * 1e3,
            dd.norm() / dt * 1e3
        ),
        bnds,
        &[
            colour_disks(&|_| (235, 235, 235)),
            Layer::Arrows(arrows),
            walls_end.clone(),
        ],
        &[],
    )
    .map_err(plot_err)?;
    out.insert(
        "velocity_field".into(),
        json!({ "cells": [nx, ny], "largest_speed_m_s": vmax, "tool_speed_m_s": dd.norm() / dt }),
    );

    if r.kind != ToolKind::Blade {
        let b = c.inp.s.buckets.iter().find(|b| b.name == r.tool).unwrap();
        let g = scenario::bucket_spec(b).geometry(Vec2::new(b.arc_centre[0], b.arc_centre[1]));
        let o = g.world(g.spec.transducer_point);
        let g_end = g.at_body_position(o + d_end);
        let zones = fields::shear_zones(&p0, &p1, dd, &g_end, &fields::ShearZoneLimits::default())
            .map_err(|e| e.to_string())?;
        let data: Vec<Vec<String>> = (0..p1.len())
            .map(|k| {
                vec![
                    k.to_string(),
                    e(p1[k].x),
                    e(p1[k].y),
                    zones[k].name().to_string(),
                ]
            })
            .collect();
        let p = c.path("shear_zones.csv");
        csv(&p, "body,x,y,zone", &data)?;
        // The Dead Load Rupture Line: the dead load's front in 10 bands above the floor, at the
        // rupture line's front quantile; no line from fewer than 30 grains.
        let dead =
            fields::dead_load_line(&p1, &zones, &g_end, 10, r.spec.rupture_front_quantile, 30)
                .map_err(|e| e.to_string())?;
        let p = c.path("dead_load_front.csv");
        points_csv(&p, "x_local,y_local", &dead.front)?;
        let colour = |z: ShearZone| palette(ShearZone::ALL.iter().position(|q| *q == z).unwrap());
        let mut layers = vec![colour_disks(&|b| colour(zones[b])), walls_end];
        if let Some(f) = &dead.fit {
            let (a, b) = (dead.front.first().unwrap(), dead.front.last().unwrap());
            let (q0, q1) = (
                g_end.world(f.point + (a - f.point).dot(&f.direction) * f.direction),
                g_end.world(f.point + (b - f.point).dot(&f.direction) * f.direction),
            );
            layers.push(Layer::Segments(vec![(
                q0.x,
                q0.y,
                q1.x,
                q1.y,
                3,
                (0, 0, 0),
            )]));
        }
        let p = c.path("shear_zones.png");
        scene_plot(
            &p,
            &format!(
                "Shear Zone Theory regimes over the window (Sec. 6.3); dead load rupture line {}",
                dead.angle_to_bottom_deg
                    .map_or("- (no line)".to_string(), |a| format!(
                        "{a:.1} deg to the bottom"
                    ))
            ),
            bnds,
            &layers,
            &ShearZone::ALL
                .iter()
                .map(|z| (z.name().to_string(), colour(*z)))
                .collect::<Vec<_>>(),
        )
        .map_err(plot_err)?;
        let counts: serde_json::Map<String, Value> = ShearZone::ALL
            .iter()
            .map(|z| {
                (
                    z.name().to_string(),
                    json!(zones.iter().filter(|q| *q == z).count()),
                )
            })
            .collect();
        out.insert("shear_zones".into(), Value::Object(counts));
        out.insert(
            "dead_load_line".into(),
            json!({
                "bodies": dead.bodies,
                "front_points": dead.front.len(),
                "front_quantile": r.spec.rupture_front_quantile,
                "angle_to_bottom_deg": dead.angle_to_bottom_deg,
                "rms_m": dead.fit.map(|f| f.rms),
            }),
        );
    }
    Ok(Value::Object(out))
}

/// Puts the analysis summary into the run's summary.json as `analysis` (if that file exists).
pub fn merge_into_summary(dir: &Path, analysis: &Value) -> Result<(), String> {
    let path = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let mut v: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if let Some(o) = v.as_object_mut() {
        o.insert("analysis".into(), analysis.clone());
    }
    output::write_file(&path, serde_json::to_string_pretty(&v).unwrap().as_bytes())
}

/// The analyses of a run directory again, from its checkpoint, written into its `analysis/`
/// and merged into its summary.json (`granular analyse DIR`; the Python package's
/// `granular.analyse`): returns the analysis summary and whether the run had finished.
pub fn analyse_dir(dir: &Path) -> Result<(Value, bool), crate::CliError> {
    use crate::CliError;
    let file = dir.join("scenario.toml");
    let (s, _) = crate::runner::load_scenario(&file)?;
    let (p, state) = crate::runner::read_checkpoint(dir)?;
    if resolve(&s).is_none() {
        return Err(CliError::Input(format!(
            "{}: nothing to analyse: expected exactly one [[blades]] or [[buckets]] entry (or [analysis] tool = \"NAME\"), with [analysis] enabled",
            file.display()
        )));
    }
    let v = write_all(
        dir,
        &Inputs {
            s: &s,
            columns: &p.columns,
            rows: &p.rows,
            snapshots: &p.analysis,
            state: &state,
            frames: &p.frames,
        },
    )
    .map_err(|e| CliError::Run(format!("analysis: {e}")))?
    .expect("resolved");
    merge_into_summary(dir, &v).map_err(CliError::Run)?;
    Ok((v, p.finished))
}

/// Arguments of `granular analyse`.
#[derive(clap::Args)]
pub struct AnalyseArgs {
    /// Run directory (its scenario.toml and checkpoint.bin are read).
    dir: std::path::PathBuf,
    /// Print the analysis summary as JSON.
    #[arg(long)]
    json: bool,
}

/// `granular analyse RUN_DIR`: the analyses again, from the run's checkpoint (the series, the
/// analysis snapshots and the state at the checkpoint; after a finished run the final state).
pub fn run(args: &AnalyseArgs) -> Result<(), crate::CliError> {
    let (v, finished) = analyse_dir(&args.dir)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&v).unwrap());
    } else {
        println!(
            "{}: analyses of {} in {}{}",
            args.dir.display(),
            v["tool"].as_str().unwrap_or(""),
            args.dir.join("analysis").display(),
            if finished {
                ""
            } else {
                " (the run is not finished: analysed at its checkpoint)"
            }
        );
        for f in v["files"].as_array().into_iter().flatten() {
            println!("  {}", f.as_str().unwrap_or(""));
        }
        for f in v["skipped"].as_array().into_iter().flatten() {
            println!("  skipped: {}", f.as_str().unwrap_or(""));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of single-disk bodies with the given ids at x = id.
    fn frame(ids: &[u64], dy: f64) -> Frame {
        Frame {
            position: ids.iter().flat_map(|&i| [i as f64, dy]).collect(),
            radius: vec![0.1; ids.len()],
            body: (0..ids.len() as u32).collect(),
            body_id: ids.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn common_grains_match_the_bodies_present_in_both_by_id() {
        // Body 1 was removed between the samples, body 4 is new in the second (never happens in a
        // run, but either side may lack bodies): the common bodies 0, 2, 3 pair up in order.
        let (a, b) = common_grains(&frame(&[0, 1, 2, 3], 0.0), &frame(&[0, 2, 3, 4], 1.0)).unwrap();
        assert_eq!((a.bodies(), b.bodies()), (3, 3));
        let xs = |g: &Grains| g.pos.iter().map(|p| p.x).collect::<Vec<_>>();
        assert_eq!(xs(&a), vec![0.0, 2.0, 3.0]);
        assert_eq!(xs(&a), xs(&b));
        assert!(b.pos.iter().all(|p| p.y == 1.0) && a.body == vec![0, 1, 2]);
        // A two-pebble body keeps both pebbles under one body index.
        let mut c = frame(&[5, 5, 6], 0.0);
        c.body = vec![0, 0, 1];
        let (c0, c1) = common_grains(&c, &frame(&[5, 6], 0.0)).unwrap();
        assert_eq!(
            (c0.bodies(), c0.body.clone(), c1.bodies()),
            (2, vec![0, 0, 1], 2)
        );
    }
}
