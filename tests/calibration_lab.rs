//! The calibration lab (issue 19): a regular packing against its closed form, every lab test on
//! a small sample against what its physics demands, the suite's determinism over worker counts,
//! and bad lab input.

use crate::cli_common::{run, scratch, text};
use granular::lab::{self, fit, material, oedometer, run::run_lab, shear_box};

/// The small corn of these tests: the thesis's simulated corn (materials/corn.toml) in boxes a
/// few grains across, so that each test takes seconds.
fn small_corn() -> String {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../materials/corn.toml"
    ))
    .unwrap();
    let cut = base.find("[targets]").unwrap();
    format!(
        "{}[targets]\nbulk_density = 778.0\n\n\
         [density]\nwidth = 0.1\nheight = 0.08\n\n\
         [oedometer]\nwidth = 0.1\nheight = 0.05\n\n\
         [shear_box]\nlength = 0.1\nheight = 0.06\ndisplacement = 0.004\nspeed = 0.02\n\n\
         [repose]\ncount = 80\nwidth = 0.075\ngate_speed = 0.2\nseeds = [1]\n",
        &base[..cut]
    )
}

fn material_of(text: &str) -> material::LabMaterial {
    material::parse("small_corn.toml", text).unwrap()
}

/// A square lattice of equal disks, 5 columns by 10 rows, exactly as wide as the box, pressed
/// by the oedometer's servo lid through its loops. Each column is a chain of linear springs:
/// 9 disk-disk contacts of kn/2 (two equal entities in series) and 2 disk-steel contacts of
/// kn kn_s / (kn + kn_s), carrying sigma s t (s the column pitch, t the thickness); the lateral
/// contacts carry nothing (the contact normals are horizontal). So
/// E' = d sigma / (d L / L0) = L0 / (s t (9 / k_pp + 2 / k_pw)), whatever gravity pre-loads.
#[test]
fn square_lattice_oedometer_gives_the_chain_modulus() {
    let (r, cols, rows) = (0.005, 5usize, 10usize);
    let s = 2.0 * r;
    let (kn, kn_steel, t) = (4.2e5, 2.1e5, 0.2);
    let width = cols as f64 * s;
    let lid_y = (rows as f64 + 2.0) * s;
    let text = format!(
        "[input]\nversion = 1\n\n\
         [simulation]\nsafety_factor = 0.5\nthickness = {t:?}\nlocal_damping = 0.7\n\n\
         [[materials]]\nname = \"disk\"\ndensity = 855.0\nkn = {kn:?}\nks = {kn:?}\nfriction = 0.5\n\n\
         [[materials]]\nname = \"steel\"\nrigid = true\nkn = {kn_steel:?}\nks = {kn_steel:?}\nfriction = 0.0\n\n\
         [[walls]]\nname = \"box\"\n  [[walls.elements]]\n  type = \"box\"\n  material = \"steel\"\n  lo = [0.0, 0.0]\n  hi = [{width:?}, {:?}]\n\n\
         [[walls]]\nname = \"lid\"\nposition = [{:?}, {lid_y:?}]\nservo = {{ axis = \"y\", target_stress = 1.0e4, length = {width:?}, direction = -1, max_speed = 0.02 }}\n  [[walls.elements]]\n  type = \"segment\"\n  material = \"steel\"\n  start = [0.0, {lid_y:?}]\n  end = [{width:?}, {lid_y:?}]\n\n\
         [[particles]]\nmaterial = \"disk\"\nmethod = \"lattice\"\nregion = [[0.0, {:?}], [{width:?}, 1.0]]\nspacing = {s:?}\ncount = {}\nradius = {{ min = {r:?}, max = {r:?} }}\n\n\
         [[stages]]\nname = \"fall\"\ntype = \"run\"\nduration = 0.3\n\n{}\
         [output]\nrecord_every = 1000\n",
        lid_y + s,
        0.5 * width,
        -s + 1e-4,
        cols * rows,
        stages(3, 8e4, 1e4),
    );
    let run = run_lab("lattice.toml", text).unwrap();
    let mut m = material_of(&small_corn());
    m.oedometer.width = width;
    m.oedometer.cycles = 3;
    m.material.kn = Some(kn);
    m.simulation.thickness = t;
    let o = oedometer::measure(&m, &run).unwrap();
    assert!(o.points.iter().all(|p| p.settled), "{:?}", o.points);
    let (k_pp, k_pw) = (kn / 2.0, kn * kn_steel / (kn + kn_steel));
    let expected = o.specimen_height / (s * t * ((rows - 1) as f64 / k_pp + 2.0 / k_pw));
    for (k, e) in o.loop_moduli.iter().enumerate() {
        let err = (e / expected - 1.0).abs();
        println!(
            "loop {}: E' {e:.6e} Pa, chain {expected:.6e} Pa, error {err:.2e}",
            k + 1
        );
        assert!(err < 0.01, "loop {}: E' {e} against {expected}", k + 1);
    }
}

/// The oedometer's settle stages: seat at `lo`, then `cycles` loops to `hi` and back.
fn stages(cycles: usize, hi: f64, lo: f64) -> String {
    let settle = |name: &str, target: Option<f64>| {
        let motion = target
            .map(|s| format!("  [[stages.motion]]\n  wall = \"lid\"\n  target_stress = {s:?}\n"))
            .unwrap_or_default();
        format!("[[stages]]\nname = \"{name}\"\ntype = \"settle\"\nratio = 1e-5\nmin_steps = 2000\nmax_steps = 400000\n{motion}\n")
    };
    let mut t = settle("seat", None);
    for c in 1..=cycles {
        t += &settle(&format!("load{c}"), Some(hi));
        t += &settle(&format!("unload{c}"), Some(lo));
    }
    t
}

/// The density iteration meets its target within 0.1 kg/m^3 in a few rounds (the thesis: 3-4),
/// rescaling the particle density of one settled packing; the settled box is jammed (at least
/// the 3 contacts per grain a frictional 2D packing needs) and its porosity is a packing's.
#[test]
fn density_iteration_meets_the_bulk_density() {
    let m = material_of(&small_corn());
    let r = lab::density::density_test(&m, Some(778.0), &mut |_, _| {}).unwrap();
    for round in &r.rounds {
        println!("{round:?}");
    }
    assert_eq!(r.converged, Some(true));
    assert!(r.rounds.len() <= 4, "{} rounds", r.rounds.len());
    let last = r.last();
    assert!((last.bulk_density - 778.0).abs() <= 0.1);
    assert!(r.rounds.iter().all(|x| x.settled));
    // Bulk density is rho_p (1 - n) of the measured region, by definition of the test.
    assert!((last.bulk_density - last.particle_density * (1.0 - last.porosity)).abs() < 1e-9);
    assert!(
        last.coordination >= 3.0,
        "coordination {}",
        last.coordination
    );
    assert!(
        (0.08..0.30).contains(&last.porosity),
        "porosity {}",
        last.porosity
    );
}

/// A sample packed frictionless (`simulation.fill_friction = 0`) and then settled at the grain's
/// own friction is denser and more coordinated than one rained at its own friction: without
/// friction the grains slide into the places a frictional packing jams short of (at thesis size:
/// coordination 5.11 -> 6.14, porosity 0.159 -> 0.129, `docs/calibration.md`). The sample ends at
/// the grain's own friction, and the stage that gives it back is in the generated scenario.
#[test]
fn a_frictionless_fill_packs_denser_and_more_coordinated() {
    let own = material_of(&small_corn());
    let packed =
        material_of(&small_corn().replace("[simulation]\n", "[simulation]\nfill_friction = 0.0\n"));
    assert_eq!(packed.simulation.fill_friction, Some(0.0));
    let scenario = lab::density::scenario(&packed, 855.0);
    assert!(scenario.contains("[[stages.materials]]\n  name = \"corn\"\n  friction = 0.1\n"));
    let file = scratch("fill_friction").join("density.toml");
    std::fs::write(&file, &scenario).unwrap();
    let o = run(&["check", file.to_str().unwrap(), "--no-timing"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("stage:      settle: settle to ratio"),
        "{}",
        text(&o)
    );
    assert!(
        text(&o).contains("; sets corn friction 0.1\n"),
        "{}",
        text(&o)
    );
    let mut at_own = None;
    let a = lab::density::density_test(&own, None, &mut |_, _| {}).unwrap();
    let b = lab::density::density_test(&packed, None, &mut |_, run| {
        at_own = Some(run.state.materials.pair(0, 0).friction)
    })
    .unwrap();
    let (a, b) = (a.last(), b.last());
    println!("own friction: {a:?}\nfrictionless fill: {b:?}");
    assert_eq!(at_own, Some(0.1));
    assert!(a.settled && b.settled);
    assert!(
        b.coordination > a.coordination + 0.5,
        "coordination {} (frictionless fill) against {}",
        b.coordination,
        a.coordination
    );
    assert!(
        b.porosity < a.porosity - 0.01,
        "porosity {} (frictionless fill) against {}",
        b.porosity,
        a.porosity
    );
}

/// The reloading loops of a confined specimen are nearly elastic: the 2nd and 3rd loops' E'
/// agree within 15 % (an 83-grain specimen still ratchets: measured 11 %; the thesis-size one of
/// 329 grains 4.8 %), the first loading (which compacts) is softer, and every step ends with the
/// lid on its target (within the settle stages' 1 %).
#[test]
fn oedometer_reloading_loops_agree() {
    let m = material_of(&small_corn());
    let (o, _) = oedometer::oedometer_test(&m, 0.15).unwrap();
    println!("{o:?}");
    assert!(o.points.iter().all(|p| p.settled));
    for p in &o.points[1..] {
        let target = if p.stage.starts_with("load") {
            8e4
        } else {
            1e4
        };
        assert!((p.stress / target - 1.0).abs() <= 0.01, "{p:?}");
    }
    let (e1, e2, e3) = (o.loop_moduli[0], o.loop_moduli[1], o.loop_moduli[2]);
    assert!((e3 / e2 - 1.0).abs() < 0.15, "loops 2 and 3: {e2} and {e3}");
    assert!(e1 < e2, "the first loading compacts: {e1} against {e2}");
    assert!((o.global_stiffness - o.confined_modulus * 0.1 * 0.2 / o.specimen_height).abs() < 1e-6);
}

/// On a steel plate the shear stress is carried by grain-steel contacts alone, so Coulomb's
/// law bounds it at every recorded step: |Fx| <= mu Fy on the plate (mu = tan 14.3 deg); once
/// the grains slide, the ratio approaches mu (within 10 % over the last half of the travel).
#[test]
fn shear_on_steel_is_bounded_by_the_grain_steel_friction() {
    let m = material_of(&small_corn());
    let (test, run) = shear_box::shear_test(&m, 2000.0, true, 0.15).unwrap();
    let mu = m.steel.friction;
    let (fx, fy, st) = (
        run.column("lower.fx"),
        run.column("lower.fy"),
        run.column("stage"),
    );
    let rows: Vec<usize> = (0..st.len()).filter(|&k| st[k] == 2.0).collect();
    for &k in &rows {
        assert!(
            fx[k].abs() <= mu * fy[k] * (1.0 + 1e-9) + 1e-9,
            "row {k}: {} {}",
            fx[k],
            fy[k]
        );
    }
    // The plane's normal force that the grain-on-grain variant infers (the lid, the side
    // walls' friction, the grains' weight) is the plate's measured one, to the inertia of the
    // sample: within 2 % over the shear.
    let (lid, left, right) = (
        run.column("lid.fy"),
        run.column("upper.left.fy"),
        run.column("upper.right.fy"),
    );
    let s = &run.state;
    let weight: f64 = s.particles.bodies.mass.iter().sum::<f64>() * 9.81;
    let inferred = rows
        .iter()
        .map(|&k| -lid[k] - left[k] - right[k] + weight)
        .sum::<f64>();
    let measured = rows.iter().map(|&k| fy[k]).sum::<f64>();
    println!("plate force {measured:.1}, inferred {inferred:.1} (sums over the shear rows)");
    assert!((inferred / measured - 1.0).abs() < 0.02);
    let late = &rows[rows.len() / 2..];
    let ratio =
        late.iter().map(|&k| fx[k].abs()).sum::<f64>() / late.iter().map(|&k| fy[k]).sum::<f64>();
    println!(
        "plate |Fx|/Fy over the last half {ratio:.4}, mu {mu}; peak angle {:.2} deg",
        test.peak_angle_deg
    );
    assert!((ratio / mu - 1.0).abs() < 0.10, "{ratio} against {mu}");
    assert!(test.consolidated);
}

/// Grain on grain, the peak of a frictional packing lies above the particles' own friction
/// angle (atan 0.1 = 5.7 deg: interlocking) and below 45 deg, on the shear plane's normal
/// stress, which exceeds the lid's. The lid's servo (velocity memory 0.9) holds its stress within
/// 1 % through the shear (the 0.5 mm moving mean; the bound), where PFC's servo without
/// memory lags the dilating sample by more.
#[test]
fn shear_box_peak_of_a_frictional_packing() {
    let mut m = material_of(&small_corn());
    m.shear_box.length = 0.15;
    m.shear_box.height = 0.08;
    let (t, run) = shear_box::shear_test(&m, 2000.0, false, 0.15).unwrap();
    let mut pfc = m.clone();
    pfc.shear_box.lid_memory = 0.0;
    let (t_pfc, _) = shear_box::shear_test(&pfc, 2000.0, false, 0.15).unwrap();
    println!(
        "servo's departure: {:.3} % (rows {:.3} %) with memory {}, {:.3} % (rows {:.3} %) without",
        100.0 * t.servo_max_error,
        100.0 * t.servo_max_raw_error,
        m.shear_box.lid_memory,
        100.0 * t_pfc.servo_max_error,
        100.0 * t_pfc.servo_max_raw_error
    );
    assert!(t.servo_max_error < 0.01, "{}", t.servo_max_error);
    assert!(t.servo_max_error < t_pfc.servo_max_error);
    println!(
        "peak {:.1} Pa at {:.2} mm on {:.1} Pa: {:.2} deg",
        t.peak_shear_stress,
        1e3 * t.peak_displacement,
        t.plane_normal_stress,
        t.peak_angle_deg
    );
    assert!((0.1f64.atan().to_degrees()..45.0).contains(&t.peak_angle_deg));
    // The plane carries the lid and the upper half's weight (and, as the sample dilates, the
    // side walls' friction pulling it down): more than the lid alone.
    assert!(t.plane_normal_stress > 2000.0, "{}", t.plane_normal_stress);
    assert!(run.state.particles.bodies.len() > 100);
}

/// A cemented corn (a parallel bond of 5 kPa strength between its grains, installed once the
/// sample is consolidated) resists shear with its bonds: at the same 2 kPa its peak shear
/// stress is more than 1.5 times the uncemented one's, and bonds broke across the shear plane.
#[test]
fn a_cemented_sample_has_the_cohesion_of_its_bonds() {
    let mut m = material_of(&small_corn());
    m.shear_box.length = 0.15;
    m.shear_box.height = 0.08;
    let (loose, _) = shear_box::shear_test(&m, 2000.0, false, 0.15).unwrap();
    let cemented_text = format!(
        "{}\n[bond]\nmodel = \"parallel\"\nkn = 2.6e8\nks = 2.6e8\ntensile_strength = 5.0e3\n\
         cohesion = 5.0e3\ngap = 1.0e-4\n",
        small_corn()
    );
    let mut c = material_of(&cemented_text);
    c.shear_box.length = 0.15;
    c.shear_box.height = 0.08;
    let (cemented, run) = shear_box::shear_test(&c, 2000.0, false, 0.15).unwrap();
    let bonds = &run.state.contacts.bonds;
    println!(
        "peak shear stress {:.1} Pa cemented ({} bonds intact, {} broken) against {:.1} Pa",
        cemented.peak_shear_stress,
        bonds.len(),
        bonds.breaks.len(),
        loose.peak_shear_stress
    );
    assert!(cemented.peak_shear_stress > 1.5 * loose.peak_shear_stress);
    assert!(!bonds.breaks.is_empty() && !bonds.is_empty());
}

/// A heap poured against the wall (the thesis's method) stands highest at the wall and its
/// slope lies between the particles' friction angle and 60 deg (measured: 35-40 deg for 1,000
/// corn grains, steeper than the draw-down heap's 31-32).
#[test]
fn poured_heap_stands_against_the_wall() {
    let mut m = material_of(&small_corn());
    m.repose.method = material::ReposeMethod::Poured;
    m.repose.pour_width = 0.04;
    let (h, _) = lab::repose::heap(&m, 1).unwrap();
    println!(
        "poured heap: {:.2} deg, fitted {:.3}-{:.3} m, toe {:.3} m",
        h.angle_deg, h.fit_from, h.fit_to, h.toe
    );
    let len = m.grain_size().max_length;
    let highest = h
        .surface
        .iter()
        .cloned()
        .fold([0.0, f64::MIN], |a, b| if b[1] > a[1] { b } else { a });
    assert!(highest[0] < 2.0 * len, "highest column at {} m", highest[0]);
    assert!(
        (0.1f64.atan().to_degrees()..60.0).contains(&h.angle_deg),
        "{}",
        h.angle_deg
    );
}

/// The fit recovers the parameters a run was made with from that run's measurements: kn from
/// E' (linear: one proportional step, then the secant; within 20 %) and the grain-steel friction
/// from the steel plate's envelope angle (within 0.02, in the sliding range), each searched from
/// a wrong start to a tolerance at the scale of the small sample's scatter.
#[test]
fn fit_recovers_known_parameters() {
    let m = material_of(&small_corn());
    let mut memo = fit::Memo::new();
    let kn = recover(&m, fit::Free::Kn, 3.0e5, 6.0e5, 0.05, &mut memo);
    // E' is met to 5 %, and kn only to the scatter of E' between the packings an 83-grain
    // specimen settles into (the packing is made anew at each kn): measured 2026-12-25, E' of
    // 629, 657, 727, 708, 733 kPa at kn 277, 309, 314, 348, 336 kN/m - not monotonic, +/-6 %
    // about the line, so a 1 % target (this test's until then) is met only by a lucky packing
    // (it was, until the rotation's sine changed in the last bits). kn within 20 %.
    assert!((kn.value / 3.0e5 - 1.0).abs() < 0.20, "kn {}", kn.value);
    // Below the grain's own friction angle, where the sample slides on the plate (above it, the
    // sample fails within itself and the angle stops growing: not identifiable).
    let f = recover(&m, fit::Free::SteelFriction, 0.15, 0.30, 0.3, &mut memo);
    assert!((f.value - 0.15).abs() < 0.02, "steel friction {}", f.value);
    // Evaluations are kept by material: the same search again makes no run.
    let before = memo.len();
    let again = recover(&m, fit::Free::SteelFriction, 0.15, 0.30, 0.3, &mut memo);
    assert_eq!(memo.len(), before);
    assert_eq!(again, f);
}

/// Measures parameter `p` at `truth`, then fits it from `start` to within `tol` of that
/// measurement (relative for kn, in degrees for the angles).
fn recover(
    m: &material::LabMaterial,
    p: fit::Free,
    truth: f64,
    start: f64,
    tol: f64,
    memo: &mut fit::Memo,
) -> fit::Fitted {
    let mut save = |_: &fit::Memo| {};
    let q = p.quantity(m);
    let target = fit::measure(&p.set(m, truth), q, 0.15, memo, &mut save).unwrap();
    let tol = if p == fit::Free::Kn {
        tol * target
    } else {
        tol
    };
    let f = fit::search_within(&p.set(m, start), p, target, tol, 0.15, 8, memo, &mut save).unwrap();
    println!("{p:?}: {:?} (target {target})", f.evaluations);
    assert!(f.met);
    f
}

/// `granular calibrate` runs the suite and writes the report; calibration.json is bitwise the
/// same on one worker and on two (each run on one thread, results in job order).
#[test]
fn calibrate_writes_a_report_the_same_for_any_worker_count() {
    let dir = scratch("calibrate_small");
    let file = dir.join("small_corn.toml");
    std::fs::write(&file, small_corn()).unwrap();
    let mut json = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("report_{threads}"));
        let o = run(&[
            "calibrate",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        for f in [
            "report.md",
            "plots/oedometer.png",
            "scenarios/oedometer.toml",
            "series/repose_1.csv",
            "samples/density_particles.vtp",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("calibration.json")).unwrap()).unwrap();
        drop_wall_clock(&mut v);
        json.push(v);
    }
    // Everything but the wall-clock times, to the last bit (JSON writes floats round-trip).
    assert!(
        json[0] == json[1],
        "calibration.json differs between 1 and 2 workers"
    );
    let v = &json[0];
    for (k, unit) in material::QUANTITIES {
        let q = &v["quantities"][k];
        assert_eq!(q["unit"], unit, "{k}");
        assert!(q["measured"].as_f64().unwrap().is_finite(), "{k}");
    }
    assert_eq!(v["quantities"]["bulk_density"]["target"], 778.0);
    // A generated scenario runs as it is with `granular check`.
    let o = run(&[
        "check",
        "--no-timing",
        dir.join("report_1/scenarios/oedometer.toml")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // --scenarios-only writes every test's scenario (each passes check) and runs none.
    // The names of the scenarios `--scenarios-only` writes for `file` into `out`.
    let scenarios_only = |file: &std::path::Path, out: &std::path::Path| -> Vec<String> {
        let o = run(&[
            "calibrate",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--scenarios-only",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        std::fs::read_dir(out.join("scenarios"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    let sc = dir.join("scenarios_only");
    assert_eq!(
        scenarios_only(&file, &sc).len(),
        1 + 1 + 6 + 1,
        "density, oedometer, 6 shear boxes, 1 heap"
    );
    assert!(!sc.join("calibration.json").exists());
    // With `shear_box.seeds`, one grain-on-grain sample per seed at each stress (the steel
    // plate's stays one), each rained from its own seed.
    let seeded = dir.join("small_corn_seeds.toml");
    std::fs::write(
        &seeded,
        small_corn().replace("speed = 0.02\n", "speed = 0.02\nseeds = [1, 2]\n"),
    )
    .unwrap();
    let sc2 = dir.join("scenarios_seeds");
    let names = scenarios_only(&seeded, &sc2);
    assert_eq!(names.len(), 1 + 1 + 3 * 2 + 3 + 1, "{names:?}");
    let read = |n: &str| std::fs::read_to_string(sc2.join("scenarios").join(n)).unwrap();
    let (one, two) = (
        read("shear_grain_2000_seed1.toml"),
        read("shear_grain_2000_seed2.toml"),
    );
    assert!(one.contains("seed = 1") && two.contains("seed = 2"));
    assert!(names.contains(&"shear_steel_2000.toml".to_string()));
    // --fit-only without a [fit] section is bad input.
    let o = run(&[
        "calibrate",
        file.to_str().unwrap(),
        "--out",
        dir.join("fit_only").to_str().unwrap(),
        "--fit-only",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("has no [fit] section"), "{}", text(&o));
    // A second report into the same directory is refused without --force.
    let o = run(&[
        "calibrate",
        file.to_str().unwrap(),
        "--out",
        dir.join("report_1").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

fn drop_wall_clock(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("wall_clock_s");
            m.values_mut().for_each(drop_wall_clock);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_wall_clock),
        _ => {}
    }
}

/// Bad lab input: exit 2 with the key, the value and the expectation, located in the file.
#[test]
fn bad_lab_input_exits_2_naming_the_key() {
    let dir = scratch("calibrate_bad");
    let cases = [
        ("[oedometer]\nmin_stress = -1.0e4\n", "oedometer.min_stress: -10000 is invalid: expected a stress [Pa] > 0"),
        ("[density]\nwidth = 0.02\n", "density.width: 0.02 m is too small for the grains: expected at least 8 grain lengths"),
        ("[shear_box]\nnormal_stresses = [1000.0, 2000.0]\n", "shear_box.normal_stresses: 2 stresses: expected at least three"),
        ("[targets]\nfriction = 26.4\n", "targets.friction: unknown quantity \"friction\""),
        ("[repose]\nseeds = []\n", "repose.seeds: [] is invalid: expected at least one seed"),
        ("[shear_box]\nspeed = nan\n", "shear_box.speed: NaN is invalid: expected a speed [m/s] > 0"),
        ("[shear_box]\nlid_memory = 1.0\n", "shear_box.lid_memory: 1 is invalid: expected 0 <= lid_memory < 1"),
        ("[shear_box]\nseeds = [1, 1]\n", "shear_box.seeds[1]: 1 is listed twice: expected distinct seeds"),
        ("[targets]\nfriction_angle = 75.0\n[fit]\nfree = [\"friction\"]\n", "targets.friction_angle: 75 is out of reach of the fit: expected an angle between 0 and 60 deg"),
        ("[fit]\nfree = [\"kn\"]\n", "fit.free[0]: fitting Kn needs targets.confined_modulus = a value"),
        ("[targets]\nrepose_angle = 27.0\n[fit]\nfree = [\"rolling_friction\", \"local_damping\"]\n", "fit.free[1]: LocalDamping and RollingFriction are both fitted against repose_angle: expected one of them"),
        // Keys of [simulation], which the base file has: written into its table.
        ("[simulation]\nfill_friction = -0.1\n", "simulation.fill_friction: -0.1 is invalid: expected a friction coefficient >= 0"),
        ("[bond]\nmodel = \"parallel\"\nkn = 2.0e8\nks = 2.0e8\ncohesion = 2.0e3\n", "bond: missing: tensile_strength [Pa]"),
        ("[bond]\nname = \"glue\"\nmodel = \"contact\"\nnormal_strength = 1.0\nshear_strength = 1.0\n", "bond.name: not allowed here: the lab names the grain's bond"),
    ];
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../materials/corn.toml"
    ))
    .unwrap();
    let cut = base.find("[targets]").unwrap();
    for (k, (extra, expect)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad_{k}.toml"));
        let material = match extra.strip_prefix("[simulation]\n") {
            Some(keys) => base[..cut].replace("[simulation]\n", &format!("[simulation]\n{keys}")),
            None => format!("{}{extra}", &base[..cut]),
        };
        std::fs::write(&file, material).unwrap();
        let o = run(&[
            "calibrate",
            file.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra}: {t}");
        assert!(t.contains(expect), "{extra}: expected '{expect}' in {t}");
        assert!(
            t.contains(&format!("bad_{k}.toml:")),
            "{extra}: no location in {t}"
        );
        assert!(!t.contains("panicked"), "{t}");
    }
}
