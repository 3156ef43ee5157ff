//! Fuzz target: a `.sto`/`.mot` the reader accepts, matched to a model's coordinates
//! (`talus_tools::motion::coordinates_from_table`, what `id`, `analyze` and IK's from_file tasks
//! do), either gives a trajectory of the model's shape whose every value is finite, with
//! rotations within `MAX_ROTATION_RAD`, or an error; it never panics. The model is the
//! standalone 8-DOF foot of talus-foot (no file needed).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use talus_model::{Model, MotionType};
use talus_tools::motion::{MAX_ROTATION_RAD, coordinates_from_table};

fn model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| {
        let o = talus_foot::FootOptions::with_dof(talus_foot::Dof::from_count(8).unwrap());
        talus_foot::build_foot(&o).unwrap()
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(table) = talus_io::parse_sto_bytes(data, "fuzz.mot") else {
        return;
    };
    let m = model();
    if let Ok(traj) = coordinates_from_table(m, &table) {
        assert_eq!(traj.time.len(), table.nrows());
        assert_eq!(traj.q.len(), table.nrows());
        for row in &traj.q {
            assert_eq!(row.len(), m.nq());
            for (v, c) in row.iter().zip(m.coordinates()) {
                assert!(v.is_finite(), "non-finite {v} for {}", c.name);
                if c.motion_type == MotionType::Rotational {
                    assert!(v.abs() <= MAX_ROTATION_RAD, "{} = {v} rad", c.name);
                }
            }
        }
    }
});
