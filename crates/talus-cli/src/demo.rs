//! `talus demo`: a self-contained run on built-in data.
//!
//! Until the extended foot model lands, the demo builds a planar leg (thigh, shank, foot) on a
//! fixed hip, drives it with a smooth synthetic swing-to-stance motion, applies a ground
//! reaction force under the foot whose centre of pressure rolls from heel to toe, runs inverse
//! dynamics, checks it against forward dynamics, and writes the results as OpenSim files.

use std::path::Path;

use anyhow::{Context, Result};
use talus_dynamics::{BodyLoad, Workspace, forward_dynamics, inverse_dynamics};
use talus_io::Table;
use talus_model::{
    CoordinateSpec, JointSpec, JointType, Mat3, Model, ModelBuilder, MotionType, Transform, Vec3,
};

/// The built-in demo model: a hip-fixed planar leg with Winter's segment proportions for a
/// 75 kg, 1.75 m subject (Winter 2009, table 4.1: thigh 0.100, shank 0.0465, foot 0.0145 of body
/// mass; lengths 0.245, 0.246, 0.152 of height).
pub fn demo_model() -> Result<Model> {
    let (m, h) = (75.0, 1.75);
    let seg = |frac_m: f64, frac_l: f64, rg: f64| {
        let mass = frac_m * m;
        let l = frac_l * h;
        let i = mass * (rg * l).powi(2);
        (mass, l, Mat3::from_diagonal(&Vec3::new(i, i * 0.1, i)))
    };
    let (mt, lt, it) = seg(0.100, 0.245, 0.323);
    let (ms, ls, is) = seg(0.0465, 0.246, 0.302);
    let (mf, lf, i_f) = seg(0.0145, 0.152, 0.475);
    let mut mb = ModelBuilder::new("talus_demo_leg");
    mb.add_body("thigh", mt, Vec3::new(0.0, -0.433 * lt, 0.0), it);
    mb.add_body("shank", ms, Vec3::new(0.0, -0.433 * ls, 0.0), is);
    mb.add_body("foot", mf, Vec3::new(0.5 * lf - 0.05, -0.03, 0.0), i_f);
    let pin = |name: &str, parent: &str, at: Vec3, child: &str, coord: &str| {
        JointSpec::standard(
            name,
            JointType::Pin,
            parent,
            Transform::new(Mat3::identity(), at),
            child,
            Transform::identity(),
            vec![CoordinateSpec::new(coord, MotionType::Rotational)],
        )
    };
    mb.add_joint(pin(
        "hip",
        "ground",
        Vec3::new(0.0, 0.93, 0.0),
        "thigh",
        "hip_flexion",
    )?);
    mb.add_joint(pin(
        "knee",
        "thigh",
        Vec3::new(0.0, -lt, 0.0),
        "shank",
        "knee_angle",
    )?);
    mb.add_joint(pin(
        "ankle",
        "shank",
        Vec3::new(0.0, -ls, 0.0),
        "foot",
        "ankle_angle",
    )?);
    Ok(mb.build()?)
}

/// Runs the demo, writing into `out`.
pub fn run(out: &Path) -> Result<()> {
    let model = demo_model()?;
    let n = model.nq();
    let frames = 201;
    let dt = 0.005;
    let mut ws = Workspace::new(&model);
    let foot = model.find_body("foot").context("demo model has a foot")?;
    let mut q_t = Table::new(model.coordinates().iter().map(|c| c.name.clone()).collect());
    q_t.meta.name = "talus demo coordinates".into();
    q_t.meta.in_degrees = Some(false);
    let mut tau_t = Table::new(
        model
            .coordinates()
            .iter()
            .map(|c| format!("{}_moment", c.name))
            .collect(),
    );
    tau_t.meta.name = "Inverse Dynamics Generalized Forces".into();
    tau_t.meta.in_degrees = Some(false);
    let mut peak = vec![0.0f64; n];
    let mut worst_roundtrip = 0.0f64;
    for f in 0..frames {
        let t = f as f64 * dt;
        let s = t / ((frames - 1) as f64 * dt);
        let w = std::f64::consts::PI;
        // Smooth synthetic stance: hip extends, knee flexes then extends, ankle dorsiflexes
        // then plantarflexes (shapes like Winter's normative curves, not measured data).
        let q = [
            0.35 - 0.55 * s,
            -0.2 * (w * s).sin() - 0.05,
            0.15 * (w * s).sin() - 0.35 * s * s,
        ];
        let qd = [
            -0.55 / 1.0,
            -0.2 * w * (w * s).cos(),
            0.15 * w * (w * s).cos() - 0.7 * s,
        ];
        let scale = 1.0 / ((frames - 1) as f64 * dt);
        let qd: Vec<f64> = qd.iter().map(|v| v * scale).collect();
        let qdd = [
            0.0,
            0.2 * w * w * (w * s).sin() * scale * scale,
            (-0.15 * w * w * (w * s).sin() - 0.7) * scale * scale,
        ];
        ws.update_positions(&model, &q);
        // Vertical GRF: double hump (body weight scale), COP from heel to toe along the foot.
        let fy = 750.0 * (1.1 * (w * s).sin() - 0.25 * (2.0 * w * s).sin().abs() * (w * s).sin());
        let heel = ws.point_position(foot, &Vec3::new(-0.05, -0.06, 0.0));
        let toe = ws.point_position(foot, &Vec3::new(0.2, -0.06, 0.0));
        let cop = heel + (toe - heel) * s;
        let load = BodyLoad {
            body: foot,
            force: Vec3::new(60.0 * (2.0 * w * s).sin(), fy.max(0.0), 0.0),
            point: cop,
            torque: Vec3::zeros(),
        };
        let tau = inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &[load]).to_vec();
        let back = forward_dynamics(&model, &mut ws, &q, &qd, &tau, &[load])
            .context("mass matrix is positive definite")?;
        for k in 0..n {
            worst_roundtrip = worst_roundtrip.max((back[k] - qdd[k]).abs());
            peak[k] = peak[k].max(tau[k].abs());
        }
        q_t.push_row(t, &q)?;
        tau_t.push_row(t, &tau)?;
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let qp = out.join("demo_coordinates.mot");
    let tp = out.join("demo_inverse_dynamics.sto");
    talus_io::write_sto(&qp, &q_t)?;
    talus_io::write_sto(&tp, &tau_t)?;
    println!(
        "talus demo: planar leg, {frames} frames at {:.0} Hz",
        1.0 / dt
    );
    println!("  {:<14} {:>14}", "coordinate", "peak |tau| N m");
    for (c, p) in model.coordinates().iter().zip(&peak) {
        println!("  {:<14} {:>14.2}", c.name, p);
    }
    println!(
        "  forward(inverse) dynamics round trip: max |qdd error| = {worst_roundtrip:.2e} rad/s^2"
    );
    println!("  wrote {} and {}", qp.display(), tp.display());
    Ok(())
}
