//! The tools' inputs from files: an ExternalLoads description and its data become `Loads`
//! (OpenSim's prefix match of the identifiers, disabled forces left out), and IK's `from_file`
//! coordinate tasks read their targets from the coordinate table; bad inputs are typed errors
//! naming the load, body or coordinate. On the thesis' 8-DOF foot.

use talus_dynamics::Workspace;
use talus_foot::{Dof, FootOptions, Sides};
use talus_model::Model;
use talus_osim::setup::{ExternalForce, ExternalLoads};
use talus_tools::ToolError;
use talus_tools::id::{IdInput, IdSettings};
use talus_tools::ik::{
    CoordinateTaskSpec, CoordinateValue, IkInput, IkSettings, IkTasks, TaskSpec,
};
use talus_trial::{Markers, Table};

fn foot() -> Model {
    talus_foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot model")
}

fn force(name: &str, body: &str, prefix: &str) -> ExternalForce {
    ExternalForce {
        name: name.into(),
        applied_to_body: body.into(),
        force_expressed_in_body: "ground".into(),
        point_expressed_in_body: "ground".into(),
        force_identifier: Some(format!("{prefix}_v")),
        point_identifier: Some(format!("{prefix}_p")),
        torque_identifier: None,
        ..ExternalForce::default()
    }
}

/// A load table: columns `<prefix>_vx, _vy, _vz, _px, _py, _pz` for each prefix, 10 rows.
fn load_data(prefixes: &[&str]) -> Table {
    let mut labels = Vec::new();
    for p in prefixes {
        for c in ["vx", "vy", "vz", "px", "py", "pz"] {
            labels.push(format!("{p}_{c}"));
        }
    }
    let mut t = Table::new(labels);
    for r in 0..10 {
        let row: Vec<f64> = (0..t.ncols()).map(|c| (r * 100 + c) as f64).collect();
        t.push_row(r as f64 * 0.01, &row).expect("row");
    }
    t
}

#[test]
fn external_loads_become_loads_and_bad_ones_are_named() {
    let data = load_data(&["heel", "toe"]);
    let mut disabled = force("off", "toes_r", "toe");
    disabled.is_disabled = true;
    let xml = ExternalLoads {
        forces: vec![force("grf_heel", "calcn_r", "heel"), disabled],
        ..ExternalLoads::default()
    };
    let loads = xml.to_loads(&data, "grf.xml", "grf.mot").expect("loads");
    assert_eq!(loads.loads().len(), 1, "the disabled force is left out");
    let l = &loads.loads()[0];
    assert_eq!((l.name.as_str(), l.body.as_str()), ("grf_heel", "calcn_r"));
    // Exact: the values are copied (row 3: 300 + column index).
    assert_eq!(l.force.as_ref().unwrap()[3], [300.0, 301.0, 302.0]);
    assert_eq!(l.point.as_ref().unwrap()[3], [303.0, 304.0, 305.0]);
    assert!(l.torque.is_none());
    assert_eq!(loads.time(), data.time.as_slice());

    // A column "heel_pz2" (in place of toe_vx) also starts with "heel_p": four, not three.
    let mut wide = data.clone();
    wide.labels[6] = "heel_pz2".into();
    let mut named = xml.clone();
    named.forces[0].line = 7;
    let e = named.to_loads(&wide, "grf.xml", "grf.mot").unwrap_err();
    assert_eq!(
        (e.path.as_str(), e.line, e.element.as_str()),
        ("grf.xml", 7, "ExternalForce")
    );
    assert_eq!(
        e.to_string(),
        "grf.xml:7:0: <ExternalForce>: ExternalForce 'grf_heel': point identifier 'heel_p' matches 4 columns of the load data, expected 3"
    );

    // A body the model does not have: ID names the load and the body.
    let xml = ExternalLoads {
        forces: vec![force("grf_heel", "calcaneus", "heel")],
        ..ExternalLoads::default()
    };
    let loads = xml.to_loads(&data, "grf.xml", "grf.mot").expect("loads");
    let model = foot();
    let (labels, _) = talus_tools::motion::model_coordinates(&model);
    let mut coords = Table::new(labels);
    for r in 0..10 {
        coords
            .push_row(r as f64 * 0.01, &model.default_q())
            .expect("row");
    }
    let e = talus_tools::id::run(
        &model,
        &IdInput {
            coordinates: &coords,
            loads: &loads,
        },
        &IdSettings::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "external force 'grf_heel': body 'calcaneus' is not in the model"
    );
}

#[test]
fn from_file_coordinate_tasks_read_the_coordinate_table() {
    let model = foot();
    let mut ws = Workspace::new(&model);
    let ankle = model
        .find_coordinate("ankle_pfdf_r")
        .expect("ankle")
        .index();
    let n = 20;
    let time: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let angle = |t: f64| 0.2 * (3.0 * t).sin();
    // Markers of the model at poses that bend the ankle.
    let mut positions = Vec::new();
    for &t in &time {
        let mut q = model.default_q();
        q[ankle] = angle(t);
        ws.update_positions(&model, &q);
        for m in model.markers() {
            let p = ws.point_position(m.body, &m.location);
            positions.push([p.x, p.y, p.z]);
        }
    }
    let names = model.markers().iter().map(|m| m.name.clone()).collect();
    let markers = Markers::new(names, time.clone(), positions).expect("markers");
    // The coordinate table in degrees, as IK's .mot files are.
    let mut table = Table::new(vec!["ankle_pfdf_r".into()]);
    table.meta.in_degrees = Some(true);
    for &t in &time {
        table.push_row(t, &[angle(t).to_degrees()]).expect("row");
    }
    let spec = TaskSpec {
        markers: None,
        coordinates: vec![CoordinateTaskSpec {
            name: "ankle_pfdf_r".into(),
            weight: 5.0,
            value: CoordinateValue::FromFile,
        }],
    };
    let mut tasks = IkTasks::new(&model, markers.labels(), &spec).expect("tasks");
    tasks
        .resolve_from_file(&model, Some(&table), markers.time())
        .expect("targets");
    for (f, &t) in time.iter().enumerate() {
        // 1e-12 rad: the quintic spline interpolates its knots to rounding (GCVSPL with error
        // variance 0); degrees are converted for the rotational coordinate.
        let d = (tasks.coordinates[0].target(&model, f) - angle(t)).abs();
        assert!(d < 1e-12, "frame {f}: target off by {d}");
    }
    let settings = IkSettings {
        tasks: spec,
        ..IkSettings::default()
    };
    let out = talus_tools::ik::run(
        &model,
        &IkInput {
            markers: &markers,
            coordinates: Some(&table),
        },
        &settings,
    )
    .expect("ik with a from_file task");
    // Markers and target agree, so the solve finds the motion: 1e-6 rad is the solver's step
    // tolerance.
    let worst = (0..n)
        .map(|f| (out.q(f)[ankle] - angle(time[f])).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "ankle off by {worst} rad");
    let e = talus_tools::ik::run(
        &model,
        &IkInput {
            markers: &markers,
            coordinates: None,
        },
        &settings,
    )
    .unwrap_err();
    assert_eq!(
        e,
        ToolError::NoCoordinateData {
            coordinate: "ankle_pfdf_r".into()
        }
    );
    table.labels[0] = "subtalar_inev_r".into();
    let e = talus_tools::ik::run(
        &model,
        &IkInput {
            markers: &markers,
            coordinates: Some(&table),
        },
        &settings,
    )
    .unwrap_err();
    assert_eq!(
        e,
        ToolError::MissingCoordinateColumn {
            coordinate: "ankle_pfdf_r".into()
        }
    );
}
