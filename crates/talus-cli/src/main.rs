use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};
use talus_cli::analyze_cmd;
use talus_cli::plan::UsageError;
use talus_cli::report::{self, Global, Summary};
use talus_cli::values::{cutoff_hz, dof, finite, positive};
use talus_cli::{
    completions, demo, foot_cmd, id_cmd, info, inspect, pressure_cmd, run_cmd, scale_cmd,
};

/// talus: ankle-foot kinematics and kinetics from motion capture, force plates and plantar
/// pressure, on OpenSim models. Reads and writes OpenSim's files.
#[derive(Parser)]
#[command(
    name = "talus",
    version,
    about,
    long_about = None,
    after_help = "Start with `talus demo`. Every command has --help with examples.\n\nFiles: before any work, every command resolves what it reads and writes (through symlinks\nand ..), refuses to write over one of its inputs, and refuses to replace a file talus did not\nwrite (talus signs its outputs in their header) unless --force is given. Outputs are written all\nor none: a run that fails leaves the files as they were.\n\nExit codes: 0 success; 1 the work failed (unreadable or invalid input, a computation that broke\ndown, an output that could not be written: nothing was written); 2 the command line or a setup\ncannot be run as given (a wrong option, a missing input, an output that is an input or would\nreplace a file talus did not write: nothing was read or written).\n\nStreams: the results summary goes to stdout (one JSON object with --json), warnings, progress\nand errors to stderr."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Replace existing files that talus did not write (never an input of the command).
    #[arg(long, global = true)]
    force: bool,
    /// Print what would be read and written (paths resolved), then stop.
    #[arg(long, global = true)]
    dry_run: bool,
    /// Print nothing but errors (and the JSON of --json).
    #[arg(long, short, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print every warning occurrence (not only each distinct one) and the step timings.
    #[arg(long, short, global = true)]
    verbose: bool,
    /// Print JSON on stdout: for inspect and info what they show; for the other commands the
    /// run's summary as one object (files read and written, step timings, warnings with their
    /// codes, the command's figures).
    #[arg(long, global = true)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// The extended ankle-foot model (5 foot segments, 8 or 15 DOF, 30 intrinsic muscles, 36 ligaments).
    #[command(
        subcommand,
        after_help = "Examples:\n  talus foot export --dof 8 --out foot8.osim\n  talus foot graft --model gait2354_simbody.osim --dof 15 --out gait2354_foot15.osim"
    )]
    Foot(FootAction),
    /// Lengths, lengthening speeds, tensions and moment arms of every ligament, path actuator
    /// and muscle over a motion (OpenSim's MuscleAnalysis), one .sto per quantity.
    #[command(
        after_help = "Examples:\n  talus analyze --model foot.osim --coordinates walk1_ik.mot --lowpass 6 --out analyze\n  talus analyze --setup subject01_Setup_MuscleAnalysis.xml\n\nWrites <trial>_PathAnalysis_length.sto, _lengthening_speed.sto, _tension.sto and\n_MomentArm_<coordinate>.sto (coordinates with a non-zero moment arm); <trial> is the setup's\ntool name, else the coordinates file's name. Speeds come from the quintic GCV splines of the\ncoordinates, as OpenSim's tools compute them.\n\nFrom an AnalyzeTool setup (paths relative to its folder; flags override it) talus reads\nmodel_file, coordinates_file, initial_time, final_time, lowpass_cutoff_frequency_for_coordinates,\nresults_directory (the output folder without --out) and the first MuscleAnalysis that is on\n(start_time, end_time). Other analyses, and a muscle_list or moment_arm_coordinate_list other\nthan all, are ignored with a warning; external_loads_file, force_set_files, states_file, speeds_file and\noutput_precision are ignored.\n\nRows: those of the data only. With a low-pass cut-off OpenSim pads the coordinates (by\nreflection) before filtering and also writes the padded rows in the time range (without\none, 313 rows for a 157-row trial); talus leaves them out and prints a note when OpenSim\nwould have written them."
    )]
    Analyze {
        /// An OpenSim AnalyzeTool setup file with a MuscleAnalysis.
        #[arg(long)]
        setup: Option<PathBuf>,
        /// An OpenSim model (.osim); overrides model_file.
        #[arg(long)]
        model: Option<PathBuf>,
        /// Coordinates (.mot/.sto, degrees or radians); overrides coordinates_file.
        #[arg(long)]
        coordinates: Option<PathBuf>,
        /// Low-pass cut-off for the coordinates (Hz, not 0); negative = no filtering.
        #[arg(long, allow_negative_numbers = true, value_parser = cutoff_hz)]
        lowpass: Option<f64>,
        /// Time range, two numbers in seconds; overrides initial_time/final_time.
        #[arg(long, num_args = 2, value_names = ["START", "END"], allow_negative_numbers = true, value_parser = finite)]
        time_range: Option<Vec<f64>>,
        /// Output folder (created if missing); default: the setup's results_directory, else
        /// talus-analyze.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Plantar-pressure recordings: what a file holds, its foot contacts.
    #[command(
        subcommand,
        after_help = "Examples:\n  talus pressure info walk.txt --pitch 7.62 5.08 --unit N\n  talus pressure contacts walk.txt --pitch 7.62 5.08 --unit N --out contacts"
    )]
    Pressure(pressure_cmd::PressureAction),
    /// Ground reactions: the force plate's load split over the foot segments by plantar pressure.
    #[command(
        subcommand,
        after_help = "Example:\n  talus grf split --pressure walk.txt --pitch 7.62 5.08 --unit N --grf walk_grf.mot --method footprint --out-dir split"
    )]
    Grf(pressure_cmd::GrfAction),
    /// Positions, orientations, velocities and accelerations of every body's centre of mass
    /// and of the whole model's over a motion (OpenSim's BodyKinematics), three .sto files.
    #[command(
        after_help = "Examples:\n  talus kinematics --model subject01_simbody.osim --coordinates subject01_walk1_ik.mot --lowpass 6 --out bk\n  talus kinematics --setup subject01_Setup_BodyKinematics.xml\n  talus kinematics --model m.osim --coordinates ik.mot --local --bodies calcn_r center_of_mass --out bk\n\nWrites <trial>_BodyKinematics_pos_global.sto, _vel_global.sto and _acc_global.sto (with\n--local: _vel_bodyLocal, _acc_bodyLocal), OpenSim 4.6's names, headers and columns:\n<body>_X _Y _Z (centre of mass in ground, m), <body>_Ox _Oy _Oz (body-fixed X-Y-Z Euler\nangles of the body in ground, degrees; in the velocity and acceleration files the angular\nvelocity and acceleration), center_of_mass_X _Y _Z (whole model, always in ground). <trial>\nis the setup's tool name, else the coordinates file's name. Speeds and accelerations come\nfrom the quintic GCV splines of the coordinates, as OpenSim's tools compute them.\n\nAccelerations are the motion's. OpenSim's AnalyzeTool writes, in the acc file, the forward\ndynamics of the free model under gravity and its muscles' default states (its whole-model\ncentre of mass falls at -9.80665 m/s^2); talus does not reproduce those.\n\nFor a model with talus-foot's segments (talus foot export/graft) talus also writes\n<trial>_BodyKinematics_foot_segment_angles.sto: per side, shank-calcaneus, calcaneus-midfoot,\nmidfoot-forefoot and forefoot-toes angles (degrees) in the sagittal (+ dorsiflexion), frontal\n(+ inversion) and transverse (+ adduction) planes, the Z-X-Y decomposition of the distal\nsegment's rotation in the proximal one's frame; the same definition for 8 and 15 DOF, 0 at\nthe neutral pose, the same sign for the same motion on both sides (thesis 3.4.1).\n\nFrom an AnalyzeTool setup (paths relative to its folder; flags override it) talus reads\nmodel_file, coordinates_file, initial_time, final_time, lowpass_cutoff_frequency_for_coordinates,\nresults_directory and the first BodyKinematics that is on (name, start_time, end_time,\nin_degrees, bodies, express_results_in_body_local_frame). Rows: those of the data only (see\ntalus analyze --help)."
    )]
    Kinematics {
        /// An OpenSim AnalyzeTool setup file with a BodyKinematics analysis.
        #[arg(long)]
        setup: Option<PathBuf>,
        /// An OpenSim model (.osim); overrides model_file.
        #[arg(long)]
        model: Option<PathBuf>,
        /// Coordinates (.mot/.sto, degrees or radians); overrides coordinates_file.
        #[arg(long)]
        coordinates: Option<PathBuf>,
        /// Low-pass cut-off for the coordinates (Hz, not 0); negative = no filtering.
        #[arg(long, allow_negative_numbers = true, value_parser = cutoff_hz)]
        lowpass: Option<f64>,
        /// Time range, two numbers in seconds; overrides initial_time/final_time.
        #[arg(long, num_args = 2, value_names = ["START", "END"], allow_negative_numbers = true, value_parser = finite)]
        time_range: Option<Vec<f64>>,
        /// Velocities and accelerations in each body's frame (OpenSim's
        /// express_results_in_body_local_frame).
        #[arg(long)]
        local: bool,
        /// Bodies to report (names, all, center_of_mass); default all.
        #[arg(long, num_args = 1..)]
        bodies: Option<Vec<String>>,
        /// Output folder (created if missing); default: the setup's results_directory, else
        /// talus-kinematics.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Gait events: foot strike and foot off from the force plates (each plate's foot from the
    /// ExternalLoads), and from the markers (Zeni et al. 2008) where no plate saw the foot.
    #[command(
        after_help = "Example:\n  talus events --grf subject01_walk1_grf.mot --external-loads subject01_walk1_grf.xml \\\n      --markers subject01_walk1.trc --sacrum V.Sacral --heel R.Heel L.Heel --toe R.Toe.Tip L.Toe.Tip \\\n      --out walk1_events.tsv\n\nPlates: a contact while the vertical force (the ExternalForce's force_identifier + \"y\",\nY up) exceeds --threshold, at least 50 ms long; strike and off at the threshold crossings,\ninterpolated between samples. Markers: strike at the heel's furthest point ahead of the\nsacrum, off at the toe's furthest behind, along the foot's heel-to-toe direction (works on a\ntreadmill); a marker event within 0.1 s of a plate event of the same foot and kind is the\nplate's. On walk1 Zeni's strikes come 21-28 ms before the plates', its offs 7-12 ms after.\nThe table: time (s), side (left/right), event (foot_strike/foot_off), source; '#' lines\nare comments (pandas: comment=\"#\")."
    )]
    Events {
        /// GRF table (.mot/.sto) with each plate's force columns.
        #[arg(long)]
        grf: PathBuf,
        /// ExternalLoads (.xml) naming each plate's columns and the body it is applied to
        /// (its foot from the name's _r/_l ending).
        #[arg(long)]
        external_loads: PathBuf,
        /// Vertical force above which a plate has a foot on it (N).
        #[arg(long, default_value_t = talus_tools::events::PLATE_THRESHOLD_N, value_parser = positive)]
        threshold: f64,
        /// Marker trial (.trc) for the events no plate saw (needs --sacrum, --heel, --toe).
        #[arg(long, requires_all = ["sacrum", "heel", "toe"])]
        markers: Option<PathBuf>,
        /// Sacrum marker (or a marker midway between the posterior iliac spines).
        #[arg(long)]
        sacrum: Option<String>,
        /// Right and left heel markers.
        #[arg(long, num_args = 2, value_names = ["RIGHT", "LEFT"])]
        heel: Option<Vec<String>>,
        /// Right and left toe markers.
        #[arg(long, num_args = 2, value_names = ["RIGHT", "LEFT"])]
        toe: Option<Vec<String>>,
        /// The events table (.tsv).
        #[arg(long)]
        out: PathBuf,
    },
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
    },
    /// Show what a data file holds: labels, rate, frames, units, force platforms.
    #[command(
        after_help = "Examples:\n  talus info walking.c3d\n  talus info subject01_walk1.trc --json"
    )]
    Info {
        /// A .c3d, .trc, .mot or .sto file.
        file: PathBuf,
    },
    /// Inverse dynamics: generalized forces from coordinates and external loads, as OpenSim's
    /// InverseDynamicsTool computes them.
    #[command(
        after_help = "Examples:\n  talus id --setup subject01_Setup_InverseDynamics.xml --out walk1_id.sto\n  talus id --model m.osim --coordinates ik.mot --external-loads grf.xml --lowpass 6 --out id.sto\n\nPaths inside a setup are relative to the setup's folder. Without --out the result goes where\nthe setup says (results_directory/output_gen_force_file). Flags override the setup.\n\nFrom an InverseDynamicsTool setup talus reads model_file, coordinates_file,\nexternal_loads_file, lowpass_cutoff_frequency_for_coordinates, time_range, forces_to_exclude,\nresults_directory and output_gen_force_file; joints_to_report_body_forces and\noutput_body_forces_file are ignored.\n\nRows: those of the data only. With a low-pass cut-off OpenSim pads the coordinates (by\nreflection) before filtering and also writes the padded rows in the time range (without\none, 313 rows for a 157-row trial); talus leaves them out and prints a note when OpenSim\nwould have written them."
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
        /// Low-pass cut-off for the coordinates (Hz, not 0); negative = no filtering.
        #[arg(long, allow_negative_numbers = true, value_parser = cutoff_hz)]
        lowpass: Option<f64>,
        /// Time range, two numbers in seconds.
        #[arg(long, num_args = 2, value_names = ["START", "END"], allow_negative_numbers = true, value_parser = finite)]
        time_range: Option<Vec<f64>>,
        /// Forces to exclude (names, or All, Actuators, Muscles, Ligaments).
        #[arg(long, num_args = 1..)]
        exclude: Option<Vec<String>>,
        /// Output .sto; when given, nothing is written anywhere else.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run OpenSim's GCV spline search step by step (bit-exact with OpenSim; slower). By
        /// default talus computes the interpolating spline that search converges to directly
        /// (equal to ~1e-15 of the data's peak).
        #[arg(long)]
        exact_splines: bool,
        /// For Ball and Free joints, feed the angular velocity the coordinates describe as
        /// the speeds (u = N(q)^-1 qd, the physically consistent choice) instead of the
        /// coordinates' time derivatives, which OpenSim's InverseDynamicsTool feeds (the
        /// default, for parity). Other joints are unaffected. See NOTATION.md.
        #[arg(long)]
        physical_speeds: bool,
    },
    /// Inverse kinematics: per-frame (OpenSim's IK objective) or a Kalman smoother over the
    /// whole trial; marker weights from the setup, automatic (inter-marker distance) or a file.
    #[command(
        after_help = "Examples:\n  talus ik --setup subject01_Setup_IK.xml\n  talus ik --setup subject01_Setup_IK.xml --method kalman --weights auto --out walk1_kalman.mot\n  talus ik --model m.osim --markers walk.trc --out walk_ik.mot\n\nPaths inside a setup are relative to its folder; without --out the outputs go where the setup\nsays (output_motion_file, results_directory/<name>_ik_marker_errors.sto, _ik_diagnostics.tsv).\nWith --out everything is written beside that file. Flags override the setup.\n\nFrom an InverseKinematicsTool setup talus reads model_file, marker_file, coordinate_file,\ntime_range, results_directory, output_motion_file and the IKTaskSet (inline or by file);\naccuracy and constraint_weight are ignored (each frame is solved to convergence), marker errors\nare always written (report_errors) and report_marker_locations is ignored.\n\n--weights auto: the thesis' inter-marker-distance weights (3.4.1, fig. 3.12, 0.25 to 2) on the\nmarkers of the foot segments (or the --weight-bodies); a pair's IMD is the 97.5th minus the\n2.5th percentile of its distance over the trial, so that one wild sample does not change it.\nThe weights are written to <out>_marker_weights.tsv (with a setup:\nresults_directory/<name>_ik_marker_weights.tsv) and summarised per body.\n\nPer-frame IK: a coordinate that the markers present in a frame do not determine (all markers\nof its segment missing) is held at its last determined value, with one warning per run of\nsuch frames.\n\n--method kalman: the smoother estimates its noise from the trial (the markers' noise, common\nand per marker, and each coordinate's white-jerk density; --marker-noise and --jerk-noise set\nthem) and writes the values at the top of the diagnostics file (# lines). Each marker's own\nnoise already weighs the markers the model fits worse; --weights auto on top of it is the\nthesis' method, not always better. Outliers are down-weighted (Student-t), coordinate tasks\nand clamped ranges honoured, a coordinate no marker sees bridged from both sides (held at the\ntrial's ends) with a warning; states (q, qd, qdd and their SDs) go to <out>_states.sto."
    )]
    Ik {
        /// An OpenSim InverseKinematicsTool setup file.
        #[arg(long)]
        setup: Option<PathBuf>,
        /// Model (.osim); overrides model_file.
        #[arg(long)]
        model: Option<PathBuf>,
        /// Marker trajectories (.trc); overrides marker_file.
        #[arg(long)]
        markers: Option<PathBuf>,
        /// Coordinate data for from_file coordinate tasks; overrides coordinate_file.
        #[arg(long)]
        coordinates: Option<PathBuf>,
        /// Time range, two numbers in seconds.
        #[arg(long, num_args = 2, value_names = ["START", "END"], allow_negative_numbers = true, value_parser = finite)]
        time_range: Option<Vec<f64>>,
        /// frame (per-frame least squares, OpenSim) or kalman (smoother over the trial).
        #[arg(long, default_value = "frame", value_parser = ["frame", "kalman"])]
        method: String,
        /// setup, auto (inter-marker-distance weights of the thesis on the foot segments) or a
        /// FILE (IKTaskSet XML or `name weight` lines).
        #[arg(long, default_value = "setup")]
        weights: String,
        /// With --weights auto: the bodies whose markers get IMD weights, comma-separated
        /// (default: the foot segments, bodies named talus, calcn, midfoot, forefoot, toes, ...
        /// and those distal to them; every body on a model without any).
        #[arg(long, value_delimiter = ',', value_name = "BODY,...")]
        weight_bodies: Option<Vec<String>>,
        /// Kalman: marker noise standard deviation at weight 1 (m, > 0). Without it the smoother estimates it from the trial (the median residual of a robust per-frame pass; each marker also gets its own, if larger); the value used is in the diagnostics file and the summary.
        #[arg(long, allow_negative_numbers = true, value_parser = positive)]
        marker_noise: Option<f64>,
        /// Kalman: white-jerk spectral density of every rotation (rad^2/s^5, > 0); translations get 1/100 of it (m^2/s^5). Without it each coordinate's is estimated from the trial by maximum likelihood (listed in the diagnostics file).
        #[arg(long, allow_negative_numbers = true, value_parser = positive)]
        jerk_noise: Option<f64>,
        /// Output .mot; the other outputs go beside it and nothing is written elsewhere.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Per-frame IK: use every present marker, as OpenSim does. By default a marker whose
        /// residual is far beyond its usual one (more than 5 cm above its residual in the last
        /// frame it was used, and 5 x the frame's median) is dropped for that frame and the frame
        /// re-solved; each rejection is reported (warning code `rejected`).
        #[arg(long)]
        keep_outliers: bool,
    },
    /// Run an OpenSim tool setup as `opensim-cmd run-tool SETUP.xml` does: the ScaleTool,
    /// InverseKinematicsTool, InverseDynamicsTool or AnalyzeTool (with a MuscleAnalysis and/or
    /// a BodyKinematics) it holds, by the talus command of that tool.
    #[command(
        after_help = "Examples:\n  talus run subject01_Setup_IK.xml\n  talus run gait2354_Setup_Scale.xml\n  talus run subject01_Setup_BodyKinematics.xml\n\n`talus run X.xml` is `talus scale|ik|id|analyze|kinematics --setup X.xml`, chosen by the setup's tool\nelement (OpenSim 3 and 4 layouts, <OpenSimDocument><Tool> or the tool as root): same inputs,\nsame outputs, where the setup names them. See that command's --help for what it reads\nfrom the setup. An AnalyzeTool with a MuscleAnalysis and a BodyKinematics runs both (their\nfiles all written or none). Another tool (CMCTool, ForwardTool, an AnalyzeTool without a\nMuscleAnalysis or BodyKinematics, ...) is an error (exit 1) that lists what talus runs."
    )]
    Run {
        /// An OpenSim tool setup file (.xml).
        setup: PathBuf,
    },
    /// Print a shell completion script for talus (bash, zsh, fish, powershell, elvish).
    #[command(after_help = completions::INSTALL)]
    Completions {
        /// The shell.
        shell: completions::Shell,
    },
    /// Scale a generic model to a subject as OpenSim's ScaleTool: scale factors from marker
    /// pairs of a static trial, subject mass, static-pose IK and marker placement.
    #[command(
        after_help = "Examples:\n  talus scale --setup gait2354_Setup_Scale.xml\n  talus scale --setup subject01_Setup_Scale.xml --out-dir scaled --out-model scaled/subject01.osim\n\nPaths inside the setup are relative to its folder; outputs go where the setup names them,\nunless --out-model or --out-dir is given (then nothing is written beside the inputs).\n\nRead: mass; GenericModelMaker model_file, marker_set_file; ModelScaler apply, scaling_order,\nMeasurementSet, ScaleSet, marker_file, time_range, preserve_mass_distribution,\noutput_model_file, output_scale_file; MarkerPlacer apply, IKTaskSet, marker_file, time_range,\nmax_marker_movement, move_model_markers, output_model_file, output_motion_file (the static\npose's marker errors are written beside it). Ignored: height, age, notes, output_marker_file. A MarkerPlacer\ncoordinate_file is an error."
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
        /// Solve the static pose to the IK minimum (default: stop where OpenSim 4.6's
        /// optimizer stops, so the placed markers equal OpenSim's).
        #[arg(long)]
        converged: bool,
    },
}

/// Options shared by the `talus foot` commands.
#[derive(clap::Args)]
struct FootArgs {
    /// Foot degrees of freedom per side: 8 (Hicks axes) or 15 (three rotations per joint).
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = dof)]
    dof: usize,
    /// Body mass (kg, > 0); default 75.16 standalone. Grafting keeps the host's foot mass
    /// (total mass unchanged) unless this or --foot-mass-fraction is given; then the feet weigh
    /// the fraction of this mass (default: the leg model's total mass).
    #[arg(long, allow_negative_numbers = true, value_parser = finite)]
    body_mass: Option<f64>,
    /// Foot mass as a fraction of body mass (0 to 0.1; default 0.0145, Dempster via Winter);
    /// when grafting, replaces the host's foot mass (see --body-mass).
    #[arg(long, allow_negative_numbers = true, value_parser = finite)]
    foot_mass_fraction: Option<f64>,
    /// Ligament force beyond the nominal strain keeps rising linearly (default: the thesis plateau).
    #[arg(long)]
    linear_yield: bool,
    /// Use Blankevoort's ligament law instead of the thesis polynomial.
    #[arg(long)]
    blankevoort: bool,
}

impl FootArgs {
    fn flags(&self) -> foot_cmd::FootFlags {
        foot_cmd::FootFlags {
            dof: self.dof,
            body_mass: self.body_mass,
            foot_mass_fraction: self.foot_mass_fraction,
            linear_yield: self.linear_yield,
            blankevoort: self.blankevoort,
        }
    }
}

#[derive(Subcommand)]
enum FootAction {
    /// Replace calcn/toes (and talus) of a lower-limb model with the five-segment foot, both sides.
    Graft {
        /// The leg model (gait2354, gait2392, ...).
        #[arg(long)]
        model: PathBuf,
        /// The grafted model (.osim).
        #[arg(long)]
        out: PathBuf,
        /// Keep the KU Leuven foot's size (default: scaled to the host's ankle-to-MTP distance).
        #[arg(long)]
        kul_size: bool,
        #[command(flatten)]
        foot: FootArgs,
    },
    /// The IK conditioning of one side's foot coordinates from the model's markers at the
    /// default pose: singular values and condition number of the marker Jacobian, the angle
    /// between the Chopart axes and the correlation of their IK errors. Writes nothing.
    #[command(
        after_help = "Examples:\n  talus foot conditioning --dof 8\n  talus foot conditioning --model DetailedFootModel_MTparam.osim --side l\n\nThe Jacobian dx/dq of every model marker over the foot coordinates (ankle, subtalar,\nchopart, tarsometatarsal, metatarsophalangeal of the side), the other coordinates held; its\ncondition number is the largest over the smallest singular value, unscaled (all columns are\nrotations, m/rad) and with unit-norm columns. The correlation of two coordinates' per-frame IK\nerrors is that of (J^T J)^-1 for equal, independent marker noise, with the other coordinates\nheld and with those between the foot and ground estimated too (as IK does)."
    )]
    Conditioning {
        /// Foot degrees of freedom of the standalone model: 8 or 15.
        #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = dof, conflicts_with = "model")]
        dof: usize,
        /// A model (.osim) with the foot's coordinate names instead of the standalone foot.
        #[arg(long)]
        model: Option<PathBuf>,
        /// The side: r or l.
        #[arg(long, default_value = "r", value_parser = ["r", "l"])]
        side: String,
    },
    /// Moment-arm atlas: per foot joint one SVG page of every muscle's moment arm over the
    /// joint's range with the action table's expected sign, and the windlass (plantar-fascia
    /// strain over MTP dorsiflexion).
    #[command(
        after_help = "Examples:\n  talus foot atlas --dof 8 --out atlas8\n  talus foot atlas --model gait2354_foot8.osim --side l --out atlas\n\nWrites DIR/ankle.svg, subtalar.svg, chopart.svg, tarsometatarsal.svg,\nmetatarsophalangeal.svg and windlass.svg. Each curve is one coordinate swept over its\nrange with the others at their defaults; its label gives the expected sign of the moment\narm r = -dL/dq (talus-foot data/muscle_actions.csv) and whether it holds over the range."
    )]
    Atlas {
        /// Foot degrees of freedom of the standalone model: 8 or 15.
        #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = dof, conflicts_with = "model")]
        dof: usize,
        /// A model (.osim) with the foot's coordinate names instead of the standalone foot.
        #[arg(long)]
        model: Option<PathBuf>,
        /// The side: r or l.
        #[arg(long, default_value = "r", value_parser = ["r", "l"])]
        side: String,
        /// Folder for the pages (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the standalone model: both shanks on six-DOF joints to ground, with their feet.
    Export {
        /// The model (.osim).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        foot: FootArgs,
    },
}

/// `r` or `l` as a side (clap allows nothing else).
fn side_of(s: &str) -> talus_foot::Side {
    if s == "l" {
        talus_foot::Side::Left
    } else {
        talus_foot::Side::Right
    }
}

fn main() -> ExitCode {
    // Like every Unix filter, end quietly when the reader of our output goes away
    // (`talus inspect m.osim | head`) instead of panicking on a broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at the very start of main, before
    // any thread exists, has no memory-safety preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let g = Global {
        force: cli.force,
        dry_run: cli.dry_run,
        quiet: cli.quiet,
        verbose: cli.verbose,
        json: cli.json,
    };
    talus_cli::warnings::set_quiet(g.quiet);
    let result: anyhow::Result<Option<Summary>> = match cli.command {
        Command::Analyze {
            setup,
            model,
            coordinates,
            lowpass,
            time_range,
            out,
        } => analyze_cmd::run(
            &analyze_cmd::AnalyzeFlags {
                setup,
                model,
                coordinates,
                lowpass,
                time_range: time_range.map(|v| (v[0], v[1])),
                out,
            },
            g,
        )
        .map(Some),
        Command::Kinematics {
            setup,
            model,
            coordinates,
            lowpass,
            time_range,
            local,
            bodies,
            out,
        } => talus_cli::kinematics_cmd::run(
            &talus_cli::kinematics_cmd::KinematicsFlags {
                setup,
                model,
                coordinates,
                lowpass,
                time_range: time_range.map(|v| (v[0], v[1])),
                local,
                bodies,
                out,
            },
            g,
        )
        .map(Some),
        Command::Events {
            grf,
            external_loads,
            threshold,
            markers,
            sacrum,
            heel,
            toe,
            out,
        } => {
            let pair = |v: Option<Vec<String>>| v.unwrap_or_else(|| vec![String::new(); 2]);
            let (heel, toe) = (pair(heel), pair(toe));
            talus_cli::events_cmd::run(
                &talus_cli::events_cmd::EventsJob {
                    grf,
                    external_loads,
                    threshold,
                    markers,
                    names: [
                        sacrum.unwrap_or_default(),
                        heel[0].clone(),
                        heel[1].clone(),
                        toe[0].clone(),
                        toe[1].clone(),
                    ],
                    out,
                },
                g,
            )
            .map(Some)
        }
        Command::Demo { out } => demo::run(&out, g).map(Some),
        Command::Run { setup } => run_cmd::run(&setup, g).map(Some),
        Command::Completions { shell } => {
            completions::print(shell, &mut Cli::command()).map(|()| None)
        }
        Command::Ik {
            setup,
            model,
            markers,
            coordinates,
            time_range,
            method,
            weights,
            marker_noise,
            jerk_noise,
            out,
            keep_outliers,
            weight_bodies,
        } => {
            let flags = talus_cli::ik_cmd::IkFlags {
                setup,
                model,
                markers,
                coordinates,
                time_range: time_range.map(|v| (v[0], v[1])),
                method: if method == "kalman" {
                    talus_cli::ik_cmd::Method::Kalman
                } else {
                    talus_cli::ik_cmd::Method::Frame
                },
                weights: weights.parse().unwrap_or_default(),
                marker_noise,
                jerk_noise,
                out,
                keep_outliers,
                weight_bodies,
            };
            talus_cli::ik_cmd::run(&flags, g).map(Some)
        }
        Command::Foot(FootAction::Graft {
            model,
            out,
            kul_size,
            foot,
        }) => foot_cmd::graft(&foot.flags(), !kul_size, &model, &out, g).map(Some),
        Command::Foot(FootAction::Conditioning { dof, model, side }) => {
            foot_cmd::conditioning(dof, model.as_deref(), side_of(&side), g).map(Some)
        }
        Command::Foot(FootAction::Atlas {
            dof,
            model,
            side,
            out,
        }) => foot_cmd::atlas(dof, model.as_deref(), side_of(&side), &out, g).map(Some),
        Command::Foot(FootAction::Export { out, foot }) => {
            foot_cmd::export(&foot.flags(), &out, g).map(Some)
        }
        Command::Pressure(action) => pressure_cmd::run_pressure(action, g),
        Command::Grf(action) => pressure_cmd::run_grf(action, g).map(Some),
        Command::Inspect { model } => inspect::run(&model, g.json).map(|()| None),
        Command::Info { file } => info::run(&file, g.json).map(|()| None),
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
            exact_splines,
            physical_speeds,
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
                exact_splines,
                physical_speeds,
            };
            id_cmd::run(&flags, g).map(Some)
        }
        Command::Scale {
            setup,
            out_model,
            out_dir,
            uniform_foot,
            converged,
        } => scale_cmd::run(
            &scale_cmd::ScaleFlags {
                setup,
                out_model,
                out_dir,
                uniform_foot,
                converged,
            },
            g,
        )
        .map(Some),
    };
    match result {
        Ok(summary) => {
            if let Some(mut s) = summary {
                if g.dry_run {
                    report::print_dry_run(&mut s, g);
                } else {
                    s.print(g);
                }
            }
            ExitCode::SUCCESS
        }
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
            // What the message quotes from files (paths, lines, labels) escaped for the terminal.
            eprintln!("error: {}", talus_text::printable(&msg));
            if e.chain().any(|c| c.is::<UsageError>()) {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
