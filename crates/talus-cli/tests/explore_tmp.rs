use talus_cli::demo::*;
#[test]
fn explore() {
    for ik in [IkMethod::PerFrame, IkMethod::Kalman] {
        let dir = std::env::temp_dir().join(format!("demo_explore_{:?}", ik));
        let s = run_with(&dir, &DemoOptions { ik, progress: false, plots: false, ..DemoOptions::default() }).unwrap();
        println!("{:?}: rms {:.3} marker {:.2} mm", ik, s.ik_rms_deg, s.marker_rms_m*1e3);
        for d in &s.dofs { println!("  {} {:.1} {:.1} {:.3} {:.3} {:.3}", d.name, d.rom_true_deg, d.rom_ik_deg, d.ik_rms_deg, d.peak_without, d.peak_with); }
        println!("{} notes", s.notes.len());
        let t = talus_io::read_sto(dir.join("true_coordinates.mot")).unwrap();
        for (c, l) in t.labels.iter().enumerate() {
            let col: Vec<f64> = (0..t.nrows()).map(|r| t.row(r)[c]).collect();
            let mx = col.iter().cloned().fold(f64::MIN, f64::max); let mn = col.iter().cloned().fold(f64::MAX, f64::min);
            if l.starts_with("shank") { println!("  truth {l}: {mn:.3} .. {mx:.3}"); }
        }
    }
}
