//! Reads an `.osim` model with talus and writes it back with talus's exporter.
//!
//! `cargo run -p talus-osim --example export_osim -- IN.osim OUT.osim`
//! (used to make the files `tools/opensim_check_export.py` checks in OpenSim).

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, input, output] = args.as_slice() else {
        eprintln!("usage: export_osim IN.osim OUT.osim");
        return std::process::ExitCode::FAILURE;
    };
    match talus_osim::load_model(input) {
        Ok(lm) => match talus_osim::write_osim(&lm.model, std::path::Path::new(output)) {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("cannot write {output}: {e}");
                std::process::ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("{e}");
            std::process::ExitCode::FAILURE
        }
    }
}
