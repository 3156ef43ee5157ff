//! The model and the tools' inputs cross threads: they are `Send + Sync`, and two tools run on
//! one shared model from several threads give, in every thread, the numbers one thread gives.

use talus::foot::{Dof, FootOptions, Sides};
use talus::model::Model;
use talus::synth::{StanceSettings, synthesise};
use talus::tools::ik::{IkInput, IkMethod, IkOutput, IkSettings};
use talus::tools::{IdInput, IdOutput, IdSettings, id, ik};
use talus::trial::{Diagnostics, Loads, Markers, Table, Trajectory};

fn send_sync<T: Send + Sync>() {}

#[test]
fn model_and_tool_inputs_are_send_and_sync() {
    send_sync::<Model>();
    send_sync::<Markers>();
    send_sync::<Loads>();
    send_sync::<Table>();
    send_sync::<Trajectory>();
    send_sync::<Diagnostics>();
    send_sync::<IkInput<'static>>();
    send_sync::<IkSettings>();
    send_sync::<IkOutput>();
    send_sync::<IdInput<'static>>();
    send_sync::<IdSettings>();
    send_sync::<IdOutput>();
    send_sync::<talus::tools::ToolError>();
}

/// IK by the Kalman smoother on the synthetic stance, then ID on its coordinates with the
/// stance's segment loads.
fn ik_then_id(model: &Model, markers: &Markers, loads: &Loads) -> (IkOutput, IdOutput) {
    let settings = IkSettings {
        method: IkMethod::Kalman,
        ..IkSettings::default()
    };
    let input = IkInput {
        markers,
        coordinates: None,
    };
    let ik = ik::run(model, &input, &settings).expect("ik");
    let q = ik.motion_table();
    let input = IdInput {
        coordinates: &q,
        loads,
    };
    let id = id::run(model, &input, &IdSettings::default()).expect("id");
    (ik, id)
}

#[test]
fn two_tools_on_one_model_from_several_threads() {
    let model = talus::foot::build_foot(&FootOptions {
        sides: Sides::Right,
        ..FootOptions::with_dof(Dof::Eight)
    })
    .expect("foot");
    let stance = synthesise(&model, &StanceSettings::default()).expect("stance");
    let (markers, loads) = (&stance.markers, &stance.segment_loads);
    let (ik1, id1) = ik_then_id(&model, markers, loads);
    let results: Vec<(IkOutput, IdOutput)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|_| s.spawn(|| ik_then_id(&model, markers, loads)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("thread"))
            .collect()
    });
    for (ik, id) in &results {
        // The same arithmetic on the same data: equal bit for bit, whatever the thread.
        assert_eq!(ik.trajectory, ik1.trajectory);
        assert_eq!(id.generalized_forces, id1.generalized_forces);
    }
    assert!(ik1.nframes() > 10, "a real trial ran");
}
