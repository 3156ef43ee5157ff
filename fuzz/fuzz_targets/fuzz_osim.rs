//! Fuzz the `.osim` reader: arbitrary bytes must give `Ok` or an `OsimError`, never a panic,
//! and every error must name a line inside the input (or 0 for whole-file errors).
#![no_main]

use libfuzzer_sys::fuzz_target;
use talus_osim::doc::OsimDocument;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match OsimDocument::from_str(text, "fuzz.osim") {
        Ok(doc) => {
            // Touch the derived views so they are exercised too.
            let _ = doc.coordinates().count();
            let _ = doc.wrap_objects().count();
            for f in &doc.forces {
                let _ = f.path().map(|p| p.points.len());
            }
            // Conversion to a Model (and the builder's validation) must not panic either; a
            // model that builds must survive one kinematics pass at its default pose.
            if let Ok((model, _)) = talus_osim::to_model(&doc) {
                let mut ws = talus_dynamics::Workspace::new(&model);
                let q = model.default_q();
                ws.update_positions(&model, &q);
                // Every muscle and ligament path, wrapping included, at that pose.
                let qd = vec![0.1; q.len()];
                for path in model
                    .muscles()
                    .iter()
                    .map(|m| &m.path)
                    .chain(model.ligaments().iter().map(|l| &l.path))
                {
                    let _ = talus_dynamics::path_kinematics(&model, &ws, path, &q, &qd);
                }
            }
        }
        Err(e) => {
            let lines = 1 + text.matches('\n').count() as u32;
            assert!(e.line <= lines, "error line {} beyond input ({lines} lines)", e.line);
        }
    }
});
