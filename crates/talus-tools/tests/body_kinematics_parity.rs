//! `body_kinematics` against OpenSim 4.6's BodyKinematics on subject01 walk1 (reference made
//! by OpenSim 4.6's AnalyzeTool with ../shared/data/opensim/reference/subject01_gait2354/
//! subject01_Setup_BodyKinematics.xml), and against its own finite differences and the
//! mass-weighted body centres of mass on a smooth synthetic motion; the body-local frame in
//! radians against OpenSim's output for that setup (a fixture made by
//! tools/opensim_bodykinematics_local.py).

use talus_io::Table;
use talus_tools::analyze::{AnalyzeInput, AnalyzeSettings};
use talus_tools::body_kinematics::{BodyKinematicsOptions, body_kinematics, run};

/// The worst difference of `ours` from `reference` over the columns of `reference` whose label
/// satisfies `pick`, relative to each column's largest magnitude (its scale): (worst relative
/// difference, its column, worst absolute difference, columns compared).
fn worst(
    ours: &Table,
    reference: &Table,
    pick: &dyn Fn(&str) -> bool,
) -> (f64, String, f64, usize) {
    assert_eq!(ours.nrows(), reference.nrows(), "rows");
    for r in 0..ours.nrows() {
        // OpenSim writes the times with 8 decimals.
        assert!(
            (ours.time[r] - reference.time[r]).abs() < 1e-8,
            "time of row {r}"
        );
    }
    let (mut w, mut wc, mut wa, mut n) = (0.0f64, String::new(), 0.0f64, 0);
    for (c, label) in reference.labels.iter().enumerate() {
        if !pick(label) {
            continue;
        }
        let oc = ours
            .col_index(label)
            .unwrap_or_else(|| panic!("talus has no column {label}"));
        let scale = (0..reference.nrows())
            .map(|r| reference.row(r)[c].abs())
            .fold(0.0, f64::max)
            .max(1e-12);
        for r in 0..reference.nrows() {
            let d = (ours.row(r)[oc] - reference.row(r)[c]).abs();
            wa = wa.max(d);
            if d / scale > w {
                (w, wc) = (d / scale, label.clone());
            }
        }
        n += 1;
    }
    (w, wc, wa, n)
}

fn is_angle(l: &str) -> bool {
    l.ends_with("_Ox") || l.ends_with("_Oy") || l.ends_with("_Oz")
}

#[test]
fn walk1_positions_and_velocities_equal_opensim() {
    let Some(dir) = talus_testkit::shared_or_skip(
        "body_kinematics_walk1",
        "data/opensim/reference/subject01_gait2354",
    ) else {
        return;
    };
    let loaded = talus_osim::load_model(dir.join("subject01_simbody.osim")).unwrap();
    let model = loaded.model;
    let ik = talus_io::read_sto(dir.join("subject01_walk1_ik.mot")).unwrap();
    let read = |f: &str| talus_io::read_sto(dir.join(f)).unwrap();
    let (pos, vel, acc) = (
        read("subject01_walk1_BodyKinematics_pos_global.sto"),
        read("subject01_walk1_BodyKinematics_vel_global.sto"),
        read("subject01_walk1_BodyKinematics_acc_global.sto"),
    );
    // The setup: 6 Hz low-pass, 0 .. 2.5 s, all bodies, degrees, ground frame.
    let settings = AnalyzeSettings {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        ..AnalyzeSettings::default()
    };
    let options = BodyKinematicsOptions {
        body_order: loaded
            .document
            .bodies
            .iter()
            .map(|b| b.name.clone())
            .collect(),
        ..BodyKinematicsOptions::default()
    };
    let out = run(
        &model,
        &AnalyzeInput { coordinates: &ik },
        &settings,
        &options,
    )
    .unwrap();
    // Same columns in the same order (OpenSim's BodySet order, then the centre of mass).
    assert_eq!(out.positions.labels, pos.labels);
    assert_eq!(out.velocities.labels, vel.labels);
    assert_eq!(out.positions.meta.in_degrees, Some(true));
    let lin = |l: &str| !is_angle(l);
    for (what, ours, reference, pick) in [
        (
            "positions (m)",
            &out.positions,
            &pos,
            &lin as &dyn Fn(&str) -> bool,
        ),
        ("angles (deg)", &out.positions, &pos, &is_angle),
        ("velocities (m/s)", &out.velocities, &vel, &lin),
        (
            "angular velocities (deg/s)",
            &out.velocities,
            &vel,
            &is_angle,
        ),
    ] {
        let (w, c, a, n) = worst(ours, reference, pick);
        eprintln!(
            "{what}: {n} columns, worst abs {a:.2e}, worst {w:.2e} of the column's peak ({c})"
        );
        assert!(n > 0);
        // OpenSim writes 8 decimals: its rounding alone is up to 5e-9 (measured: 5.0e-9 in
        // every quantity, i.e. talus's filter, splines and kinematics agree with OpenSim's
        // to well below the last written digit). 1e-8 is that rounding with margin; the
        // issue's bounds (1e-6 m, 1e-5 rad, 1e-4 of peak) are far looser.
        assert!(a <= 1e-8, "{what}: {a:.3e} in {c}");
    }
    // Accelerations: OpenSim's are forward dynamics of the free model under gravity and its
    // muscles' default states (AnalyzeTool sets q and u only; BodyKinematics realizes
    // Stage::Acceleration), not the motion's: its whole-model centre of mass falls at g.
    // talus reports the motion's (spline second derivatives); this checks the claim.
    let g = [0.0, -9.80665, 0.0];
    for (i, axis) in ["X", "Y", "Z"].iter().enumerate() {
        let col = acc.column(&format!("center_of_mass_{axis}")).unwrap();
        // 8 decimals in the file
        assert!(
            col.iter().all(|a| (a - g[i]).abs() <= 1e-8),
            "OpenSim's COM acc {axis}"
        );
    }
    let ours = out.accelerations.column("center_of_mass_Y").unwrap();
    let peak = ours.iter().fold(0.0f64, |m, a| m.max((a - g[1]).abs()));
    // the motion's vertical COM acceleration is not free fall (walking: |a_y + g| ~ g)
    assert!(
        peak > 1.0,
        "talus's COM acceleration looks like free fall: {peak}"
    );
}

/// Fourth-order central difference of `f` at frame `i` (step `dt`).
fn d4(f: &dyn Fn(usize) -> f64, i: usize, dt: f64) -> f64 {
    (-f(i + 2) + 8.0 * f(i + 1) - 8.0 * f(i - 1) + f(i - 2)) / (12.0 * dt)
}

/// Worst differences of a run on a smooth motion from its own finite differences and
/// identities (`Worst`); the coordinates named in `still` are held at their default.
fn finite_difference_check(model: &talus_model::Model, still: &[&str]) -> Worst {
    // Every other coordinate on its own smooth sine (0.7 .. 2 Hz), 1 kHz, 1 s, in radians and
    // metres.
    let names: Vec<String> = model.coordinates().iter().map(|c| c.name.clone()).collect();
    let q0 = model.default_q();
    let mut t = Table::new(names.clone());
    t.meta.in_degrees = Some(false);
    let dt = 1e-3;
    for i in 0..=1000 {
        let time = i as f64 * dt;
        let row: Vec<f64> = (0..names.len())
            .map(|k| {
                let amp = match model.coordinates()[k].motion_type {
                    _ if still.contains(&names[k].as_str()) => 0.0,
                    talus_model::MotionType::Translational => 0.05,
                    _ => 0.4,
                };
                let f = 0.7 + 1.3 * k as f64 / names.len() as f64;
                q0[k] + amp * (2.0 * std::f64::consts::PI * f * time + k as f64).sin()
            })
            .collect();
        t.push_row(time, &row).unwrap();
    }
    let input = AnalyzeInput { coordinates: &t };
    let settings = AnalyzeSettings::default();
    let rad = BodyKinematicsOptions {
        in_degrees: false,
        ..BodyKinematicsOptions::default()
    };
    let g = run(model, &input, &settings, &rad).unwrap();
    let local = run(
        model,
        &input,
        &settings,
        &BodyKinematicsOptions {
            local_frame: true,
            ..rad.clone()
        },
    )
    .unwrap();
    // The pure function over the same trajectory gives the same tables.
    let (traj, _) = talus_tools::analyze::coordinates(model, &input, &settings).unwrap();
    assert_eq!(
        body_kinematics(model, &traj, &rad).unwrap().positions,
        g.positions
    );
    let nf = g.positions.nrows();
    let (p, v, a) = (&g.positions, &g.velocities, &g.accelerations);
    let bodies: Vec<&talus_model::Body> = model.bodies().iter().skip(1).collect();
    let (mut wv, mut ww, mut wa, mut wal, mut wcom, mut wloc) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut pv, mut pa, mut pw, mut pwd) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let rot = |f: usize, b: &str| {
        let c = p.col_index(&format!("{b}_Ox")).unwrap();
        let e = &p.row(f)[c..c + 3];
        talus_model::spatial::body_fixed_xyz([e[0], e[1], e[2]])
    };
    // Frames within 20 samples of the ends are left out (the quintic splines' end conditions).
    for f in 20..nf - 20 {
        let mut m = 0.0;
        let mut com = [0.0; 3];
        for b in &bodies {
            let c = p.col_index(&format!("{}_X", b.name)).unwrap();
            for i in 0..3 {
                let x = |g: usize| p.row(g)[c + i];
                let vx = |g: usize| v.row(g)[c + i];
                wv = wv.max((v.row(f)[c + i] - d4(&x, f, dt)).abs());
                wa = wa.max((a.row(f)[c + i] - d4(&vx, f, dt)).abs());
                let w = |g: usize| v.row(g)[c + 3 + i];
                wal = wal.max((a.row(f)[c + 3 + i] - d4(&w, f, dt)).abs());
                pv = pv.max(v.row(f)[c + i].abs());
                pa = pa.max(a.row(f)[c + i].abs());
                pw = pw.max(v.row(f)[c + 3 + i].abs());
                pwd = pwd.max(a.row(f)[c + 3 + i].abs());
                com[i] += b.mass * p.row(f)[c + i];
            }
            m += b.mass;
            // Angular velocity from the angles: [w]x = Rdot R^T.
            let rd = (rot(f + 1, &b.name) - rot(f - 1, &b.name)) * (0.5 / dt)
                - (rot(f + 2, &b.name) - rot(f - 2, &b.name)) * (1.0 / (12.0 * dt))
                + (rot(f + 1, &b.name) - rot(f - 1, &b.name)) * (1.0 / (6.0 * dt));
            let wx = rd * rot(f, &b.name).transpose();
            let w_fd = [wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]];
            let r = rot(f, &b.name);
            let wg = talus_model::Vec3::new(v.row(f)[c + 3], v.row(f)[c + 4], v.row(f)[c + 5]);
            let vg = talus_model::Vec3::new(v.row(f)[c], v.row(f)[c + 1], v.row(f)[c + 2]);
            let (wl, vl) = (r.transpose() * wg, r.transpose() * vg);
            for i in 0..3 {
                ww = ww.max((wg[i] - w_fd[i]).abs());
                wloc = wloc.max((local.velocities.row(f)[c + 3 + i] - wl[i]).abs());
                wloc = wloc.max((local.velocities.row(f)[c + i] - vl[i]).abs());
            }
        }
        let cc = p.col_index("center_of_mass_X").unwrap();
        for i in 0..3 {
            wcom = wcom.max((p.row(f)[cc + i] - com[i] / m).abs());
        }
    }
    Worst {
        v: wv,
        a: wa,
        w: ww,
        wdot: wal,
        com: wcom,
        local: wloc,
        peak_v: pv,
        peak_a: pa,
        peak_w: pw,
        peak_wdot: pwd,
    }
}

/// What [`finite_difference_check`] measures.
#[derive(Debug)]
struct Worst {
    /// Velocities vs 4th-order central differences of the positions (m/s).
    v: f64,
    /// Accelerations vs differences of the velocities (m/s^2).
    a: f64,
    /// Angular velocities vs `[w]x = Rdot R^T` from the angles (rad/s).
    w: f64,
    /// Angular accelerations vs differences of the angular velocities (rad/s^2).
    wdot: f64,
    /// Whole-model COM vs the mass-weighted body COMs (m).
    com: f64,
    /// Local-frame tables vs `R^T` times the ground ones.
    local: f64,
    /// Peak speed of a body COM (m/s).
    peak_v: f64,
    /// Peak acceleration of a body COM (m/s^2).
    peak_a: f64,
    /// Peak angular velocity component (rad/s).
    peak_w: f64,
    /// Peak angular acceleration component (rad/s^2).
    peak_wdot: f64,
}

fn gait2354() -> Option<talus_model::Model> {
    let dir = talus_testkit::shared_or_skip(
        "body_kinematics_fd",
        "data/opensim/reference/subject01_gait2354",
    )?;
    Some(
        talus_osim::load_model(dir.join("subject01_simbody.osim"))
            .unwrap()
            .model,
    )
}

#[test]
fn velocities_and_accelerations_are_time_derivatives_and_com_is_mass_weighted() {
    let Some(model) = gait2354() else {
        return;
    };
    // Knees still: gait2354's knee moves the tibia along natural cubic splines of the knee
    // angle (C2 only), which the next test covers.
    let w = finite_difference_check(&model, &["knee_angle_r", "knee_angle_l"]);
    eprintln!("knees still: {w:?}");
    assert!(w.peak_v > 0.5 && w.peak_a > 1.0, "motion too small to test");
    // Fourth-order differences at 1 ms: truncation ~ (2 pi f)^4 dt^4 / 30 of the peak, with
    // f up to ~6 Hz for the products of the joints' sines (2 Hz each): <= 6e-8; round-off
    // ~ 1e-16 m / 1e-3 s. Measured <= 1.1e-8 of the peak in all four. A wrong term (a missing
    // w x (w x r), a velocity in the wrong frame) is off by 1e-2 of the peak or more.
    assert!(w.v <= 1e-7 * w.peak_v && w.a <= 1e-7 * w.peak_a, "{w:?}");
    assert!(
        w.w <= 1e-7 * w.peak_w && w.wdot <= 1e-7 * w.peak_wdot,
        "{w:?}"
    );
    // Mass-weighted mean of the body columns: round-off only.
    assert!(w.com <= 1e-12, "COM {w:?}");
    // The local-frame tables are R^T times the ground ones: round-off only.
    assert!(w.local <= 1e-10, "local frame {w:?}");
}

#[test]
fn accelerations_with_moving_knees_are_time_derivatives_to_the_coupler_splines_smoothness() {
    let Some(model) = gait2354() else {
        return;
    };
    let w = finite_difference_check(&model, &[]);
    eprintln!("knees moving: {w:?}");
    // The tibia's translations are natural cubic splines of the knee angle: their third
    // derivative jumps at the knots, so near a knot crossing a difference of the velocities
    // is off by ~dt * (jump of da/dt) (measured 2.4e-3 m/s^2 = 6e-5 of the peak, only on the
    // bodies below the knees, only at knot crossings) where a smooth motion gives 1e-9. A
    // missing acceleration term is 1e-2 of the peak or more: 3e-4 of the peak separates both.
    // (Measured: velocities 8.5e-8 of the peak, as positions are C2 along the knee angle.)
    assert!(w.v <= 1e-6 * w.peak_v && w.a <= 3e-4 * w.peak_a, "{w:?}");
    // Rotations do not go through the knee's splines: the smooth bound of the previous test.
    assert!(
        w.w <= 1e-7 * w.peak_w && w.wdot <= 1e-7 * w.peak_wdot,
        "{w:?}"
    );
    assert!(w.com <= 1e-12 && w.local <= 1e-10, "{w:?}");
}

#[test]
fn walk1_local_frame_in_radians_equals_opensim() {
    let Some(dir) = talus_testkit::shared_or_skip(
        "body_kinematics_local",
        "data/opensim/reference/subject01_gait2354",
    ) else {
        return;
    };
    // OpenSim 4.6's output for the same setup with express_results_in_body_local_frame and
    // in_degrees false, every 8th row (tools/opensim_bodykinematics_local.py).
    let fixture: serde_json::Value = serde_json::from_str(include_str!(
        "fixtures/bodykinematics_local/walk1_vel_bodyLocal_rad.json"
    ))
    .unwrap();
    let loaded = talus_osim::load_model(dir.join("subject01_simbody.osim")).unwrap();
    let ik = talus_io::read_sto(dir.join("subject01_walk1_ik.mot")).unwrap();
    let settings = AnalyzeSettings {
        lowpass_cutoff_hz: 6.0,
        time_range: (0.0, 2.5),
        ..AnalyzeSettings::default()
    };
    let options = BodyKinematicsOptions {
        in_degrees: false,
        local_frame: true,
        body_order: loaded
            .document
            .bodies
            .iter()
            .map(|b| b.name.clone())
            .collect(),
        ..BodyKinematicsOptions::default()
    };
    let out = run(
        &loaded.model,
        &AnalyzeInput { coordinates: &ik },
        &settings,
        &options,
    )
    .unwrap();
    // OpenSim's file names.
    let mut names: Vec<String> = out
        .tables(&options)
        .iter()
        .map(|(s, _)| format!("subject01_walk1_{s}.sto"))
        .collect();
    names.sort();
    let files: Vec<String> = fixture["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, files);
    assert_eq!(fixture["in_degrees_line"][0], "inDegrees=no");
    assert_eq!(out.velocities.meta.in_degrees, Some(false));
    let labels: Vec<&str> = fixture["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(
        labels[1..],
        out.velocities
            .labels
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()[..]
    );
    let rows = fixture["rows"].as_array().unwrap();
    assert_eq!(rows.len(), out.velocities.nrows().div_ceil(8));
    let mut worst = 0.0f64;
    for (i, row) in rows.iter().enumerate() {
        let row: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let r = 8 * i;
        assert!(
            (row[0] - out.velocities.time[r]).abs() < 1e-8,
            "time of row {r}"
        );
        for (c, v) in out.velocities.row(r).iter().enumerate() {
            worst = worst.max((v - row[c + 1]).abs());
        }
    }
    eprintln!(
        "local frame, radians: {} rows, worst {worst:.2e}",
        rows.len()
    );
    // the file's 8 decimals (rounding 5e-9), as for the global files
    assert!(worst <= 1e-8, "{worst}");
}
