//! Forward kinematics and paths against OpenSim 4.6.

use talus_dynamics::{Workspace, ligament_tension, path_kinematics};
use talus_testkit::shared_or_skip;
use talus_tools::coordinates_from_table;

#[test]
fn model_marker_positions_equal_opensim_at_the_ik_solution() {
    let Some(dir) = shared_or_skip(
        "model_marker_positions",
        "data/opensim/reference/subject01_gait2354",
    ) else {
        return;
    };
    let model = talus_osim::load_model(dir.join("subject01_simbody.osim"))
        .expect("model")
        .model;
    let ik = talus_io::read_sto(dir.join("subject01_walk1_ik.mot")).expect("ik");
    let reference = talus_io::read_sto(dir.join("subject01_ik_model_marker_locations.sto"))
        .expect("marker locations");
    let traj = coordinates_from_table(&model, &ik).expect("the motion matches the model");
    assert!(traj.missing.is_empty(), "missing {:?}", traj.missing);
    let mut ws = Workspace::new(&model);
    let mut worst = 0.0f64;
    let mut compared = 0;
    for (f, q) in traj.q.iter().enumerate() {
        ws.update_positions(&model, q);
        for m in model.markers() {
            let Some(cx) = reference.col_index(&format!("{}_tx", m.name)) else {
                continue;
            };
            let x = ws.point_position(m.body, &m.location);
            let row = reference.row(f);
            for i in 0..3 {
                worst = worst.max((x[i] - row[cx + i]).abs());
            }
            compared += 1;
        }
    }
    eprintln!("markers: {compared} marker-frames, worst |dx| = {worst:.3e} m");
    // Every marker of the reference file (its columns come in x, y, z triples) was compared.
    assert_eq!(
        compared,
        traj.q.len() * reference.ncols() / 3,
        "some reference markers are not in the model"
    );
    // Issue bound 1e-6 m. The files print 8 decimals (1e-8 m, 1e-8 degree), far below it.
    assert!(worst < 1e-6, "worst {worst:.3e} m");
}

#[test]
fn kul_foot_lengths_tensions_and_moment_arms_equal_opensim() {
    let Some(osim) = shared_or_skip(
        "kul_foot_paths",
        "data/kul_foot/DetailedFootModel_MTparam.osim",
    ) else {
        return;
    };
    let refdir = osim.with_file_name("reference");
    let model = talus_osim::load_model(&osim).expect("model").model;
    let poses = talus_io::read_sto(refdir.join("poses.mot")).expect("poses");
    let lf = talus_io::read_sto(refdir.join("lengths_forces.sto")).expect("lengths");
    let ma = talus_io::read_sto(refdir.join("moment_arms_r.sto")).expect("moment arms");
    let traj = coordinates_from_table(&model, &poses).expect("the poses match the model");
    assert!(traj.missing.is_empty(), "missing {:?}", traj.missing);
    assert_eq!(traj.q.len(), 20);
    let mut ws = Workspace::new(&model);
    let zero = vec![0.0; model.nq()];
    let (mut worst_len, mut worst_ten, mut worst_ma) = (0.0f64, 0.0f64, 0.0f64);
    let (mut n_len, mut n_ten, mut n_ma) = (0, 0, 0);
    let foot = [
        "ankle_pfdf",
        "subtalar_inev",
        "chopart_obl",
        "chopart_antpos",
        "tarsometatarsal_1r",
        "tarsometatarsal_5r",
        "metatarsophalangeal_pfdf",
        "metatarsophalangeal_abad",
    ];
    for (f, q) in traj.q.iter().enumerate() {
        ws.update_positions(&model, q);
        let row_lf = lf.row(f);
        let row_ma = ma.row(f);
        let mut check =
            |name: &str, path: &talus_model::GeometryPath, tension: Option<&dyn Fn(f64) -> f64>| {
                let pk = path_kinematics(&model, &ws, path, q, &zero);
                let c = lf
                    .col_index(&format!("{name}_length"))
                    .unwrap_or_else(|| panic!("{name}_length"));
                worst_len = worst_len.max((pk.length - row_lf[c]).abs());
                n_len += 1;
                if let Some(t) = tension {
                    let c = lf
                        .col_index(&format!("{name}_tension"))
                        .expect("tension column");
                    let ours = t(pk.length);
                    let theirs = row_lf[c];
                    worst_ten = worst_ten.max((ours - theirs).abs() / theirs.abs().max(1e-3));
                    n_ten += 1;
                }
                if name.ends_with("_r") {
                    for cn in foot {
                        let coord = model
                            .find_coordinate(&format!("{cn}_r"))
                            .expect("foot coordinate");
                        let c = ma
                            .col_index(&format!("{name}_on_{cn}_r"))
                            .unwrap_or_else(|| panic!("{name}_on_{cn}_r"));
                        worst_ma = worst_ma.max((pk.moment_arms[coord.index()] - row_ma[c]).abs());
                        n_ma += 1;
                    }
                }
            };
        for l in model.ligaments() {
            check(&l.name, &l.path, Some(&|len| ligament_tension(l, len)));
        }
        for a in model.actuators() {
            check(&a.name, &a.path, None);
        }
    }
    eprintln!(
        "kul_foot: {n_len} lengths worst {worst_len:.3e} m; {n_ten} tensions worst {worst_ten:.3e} rel; {n_ma} moment arms worst {worst_ma:.3e}"
    );
    assert_eq!(n_len, 20 * (74 + 60));
    // Issue bounds: lengths 1e-9 m, tensions 1e-6 relative (floor 1 mN for slack ligaments),
    // moment arms 1e-7. The reference prints 12 significant digits.
    assert!(worst_len < 1e-9, "length {worst_len:.3e}");
    assert!(worst_ten < 1e-6, "tension {worst_ten:.3e}");
    assert!(worst_ma < 1e-7, "moment arm {worst_ma:.3e}");
}
