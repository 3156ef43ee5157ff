use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use talus_cli::{demo, id_cmd, info, inspect};

/// talus: ankle-foot kinematics and kinetics from motion capture, force plates and plantar
/// pressure, on OpenSim models. Reads and writes OpenSim's files.
#[derive(Parser)]
#[command(name = "talus", version, about, long_about = None, after_help = "Start with `talus demo`. Every command has --help with examples.")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the whole workflow on built-in data and print a summary.
    #[command(after_help = "Example:\n  talus demo --out talus-demo")]
    Demo {
        /// Folder for the outputs (created if missing).
        #[arg(long, default_value = "talus-demo")]
        out: PathBuf,
    },
    /// Show a model: bodies and joints as a tree, coordinates, forces, warnings.
    #[command(
        after_help = "Examples:\n  talus inspect gait2354_simbody.osim\n  talus inspect model.osim --json > model.json"
    )]
    Inspect {
        /// An OpenSim model (.osim, OpenSim 3.x or 4.x).
        model: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Show what a data file holds: labels, rate, frames, units, force platforms.
    #[command(
        after_help = "Examples:\n  talus info walking.c3d\n  talus info subject01_walk1.trc --json"
    )]
    Info {
        /// A .c3d, .trc, .mot or .sto file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Inverse dynamics: generalized forces from coordinates and external loads, as OpenSim's
    /// InverseDynamicsTool computes them.
    #[command(
        after_help = "Examples:\n  talus id --setup subject01_Setup_InverseDynamics.xml --out walk1_id.sto\n  talus id --model m.osim --coordinates ik.mot --external-loads grf.xml --lowpass 6 --out id.sto\n\nPaths inside a setup are relative to the setup's folder. Without --out the result goes where\nthe setup says (results_directory/output_gen_force_file). Flags override the setup."
    )]
    Id {
        /// An OpenSim InverseDynamicsTool setup file.
        #[arg(long)]
        setup: Option<PathBuf>,
        /// Model (.osim); overrides the setup's model_file.
        #[arg(long)]
        model: Option<PathBuf>,
        /// Coordinates (.mot/.sto); overrides coordinates_file.
        #[arg(long)]
        coordinates: Option<PathBuf>,
        /// ExternalLoads XML; overrides external_loads_file.
        #[arg(long, conflicts_with = "no_external_loads")]
        external_loads: Option<PathBuf>,
        /// Ignore the setup's external loads.
        #[arg(long)]
        no_external_loads: bool,
        /// Low-pass cut-off for the coordinates (Hz); negative = no filtering.
        #[arg(long, allow_negative_numbers = true)]
        lowpass: Option<f64>,
        /// Time range, two numbers in seconds.
        #[arg(long, num_args = 2, value_names = ["START", "END"], allow_negative_numbers = true)]
        time_range: Option<Vec<f64>>,
        /// Forces to exclude (names, or All, Actuators, Muscles, Ligaments).
        #[arg(long, num_args = 1..)]
        exclude: Option<Vec<String>>,
        /// Output .sto; when given, nothing is written anywhere else.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo { out } => demo::run(&out),
        Command::Inspect { model, json } => inspect::run(&model, json),
        Command::Info { file, json } => info::run(&file, json),
        Command::Id {
            setup,
            model,
            coordinates,
            external_loads,
            no_external_loads,
            lowpass,
            time_range,
            exclude,
            out,
        } => {
            let flags = id_cmd::IdFlags {
                setup,
                model,
                coordinates,
                external_loads,
                no_external_loads,
                lowpass,
                time_range: time_range.map(|v| (v[0], v[1])),
                exclude,
                out,
            };
            id_cmd::run(&flags)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
