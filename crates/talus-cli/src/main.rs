use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use talus_cli::{demo, id_cmd, info, inspect, scale_cmd};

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
    /// Scale a generic model to a subject as OpenSim's ScaleTool: scale factors from marker
    /// pairs of a static trial, subject mass, static-pose IK and marker placement.
    #[command(
        after_help = "Examples:\n  talus scale --setup gait2354_Setup_Scale.xml\n  talus scale --setup subject01_Setup_Scale.xml --out-dir scaled --out-model scaled/subject01.osim\n\nPaths inside the setup are relative to its folder; outputs go where the setup names them,\nunless --out-model or --out-dir is given (then nothing is written beside the inputs)."
    )]
    Scale {
        /// An OpenSim ScaleTool setup file.
        #[arg(long)]
        setup: PathBuf,
        /// The final (scaled and marker-placed) model.
        #[arg(long)]
        out_model: Option<PathBuf>,
        /// Folder for every output (names as in the setup).
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Thesis foot option: one uniform factor for calcn, midfoot, forefoot and toes from
        /// the foot marker pairs (KU Leuven foot marker names).
        #[arg(long)]
        uniform_foot: bool,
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
        Command::Scale {
            setup,
            out_model,
            out_dir,
            uniform_foot,
        } => scale_cmd::run(&scale_cmd::ScaleFlags {
            setup,
            out_model,
            out_dir,
            uniform_foot,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The context chain, without repeating a cause its parent message already contains.
            let mut msg = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg.push_str(": ");
                    msg.push_str(&c);
                }
            }
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
