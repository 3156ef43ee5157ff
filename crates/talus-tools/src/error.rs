//! The one error type of every tool: each variant says what is wrong and names the marker,
//! coordinate, load, frame, setup element or setting at fault.

use talus_signal::SignalError;
use talus_trial::TrialError;

/// Which kind of IK task a message is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    /// An `IKMarkerTask`.
    Marker,
    /// An `IKCoordinateTask`.
    Coordinate,
}

impl std::fmt::Display for TaskKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TaskKind::Marker => "marker",
            TaskKind::Coordinate => "coordinate",
        })
    }
}

/// Which component of an external load.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadComponent {
    /// The force vector.
    Force,
    /// The point of application.
    Point,
    /// The torque.
    Torque,
}

impl std::fmt::Display for LoadComponent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LoadComponent::Force => "force",
            LoadComponent::Point => "point",
            LoadComponent::Torque => "torque",
        })
    }
}

/// Why a tool could not run. Nothing is returned half-done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToolError {
    // ---- tasks and settings ----
    /// A coordinate task names a coordinate the model does not have.
    #[error("coordinate task '{coordinate}': the model has no coordinate of that name")]
    UnknownCoordinate {
        /// The name given.
        coordinate: String,
    },
    /// A task weight is negative or not finite.
    #[error("{task} task '{name}': weight {weight} is not a finite number >= 0")]
    TaskWeight {
        /// Marker or coordinate task.
        task: TaskKind,
        /// The task's name.
        name: String,
        /// The weight given.
        weight: f64,
    },
    /// No marker task can be used (no marker is both in the model and in the trial).
    #[error(
        "no usable marker: none of the {tasks} marker task(s) is both a model marker and a .trc column"
    )]
    NoMarkers {
        /// Number of marker tasks asked for.
        tasks: usize,
    },
    /// A `from_file` coordinate task, but no coordinate table was given.
    #[error(
        "coordinate task '{coordinate}': value_type from_file, but no coordinate data is given"
    )]
    NoCoordinateData {
        /// The task's coordinate.
        coordinate: String,
    },
    /// A `from_file` coordinate task has no column in the coordinate data.
    #[error(
        "coordinate task '{coordinate}': value_type from_file, but the coordinate data has no such column"
    )]
    MissingCoordinateColumn {
        /// The task's coordinate.
        coordinate: String,
    },
    /// A coordinate column cannot be splined (too few rows, times not increasing, ...).
    #[error("coordinate data for '{coordinate}': {source}")]
    CoordinateSpline {
        /// The column's coordinate.
        coordinate: String,
        /// What the spline fit found.
        source: SignalError,
    },
    /// A setting that must be positive is not.
    #[error("setting '{setting}' is {value}; it must be > 0")]
    NotPositive {
        /// The setting's name.
        setting: &'static str,
        /// The value given.
        value: f64,
    },
    /// A pose (a setting or an argument) has the wrong number of values.
    #[error("{what} has {found} values, the model has {expected} coordinates")]
    PoseLength {
        /// Which pose (`initial_q`, `the given pose`).
        what: &'static str,
        /// Values given.
        found: usize,
        /// Coordinates of the model.
        expected: usize,
    },
    /// A setting is outside the values it may take.
    #[error("setting '{setting}' is {value}; it must be {range}")]
    SettingOutOfRange {
        /// The setting's name.
        setting: &'static str,
        /// The value given.
        value: f64,
        /// The values allowed.
        range: &'static str,
    },
    /// A body named in a setting is not in the model.
    #[error("{setting}: the model has no body '{body}'")]
    UnknownBody {
        /// The setting's name.
        setting: &'static str,
        /// The name given.
        body: String,
    },
    /// A ligament named in a setting is not in the model.
    #[error("ligament '{ligament}' is not in the model")]
    UnknownLigament {
        /// The name given.
        ligament: String,
    },

    // ---- trial data ----
    /// The time range selects no frame of the marker trial.
    #[error("time range {start} .. {end} s selects no frame of the trial")]
    EmptyMarkerRange {
        /// Start asked for (s).
        start: f64,
        /// End asked for (s).
        end: f64,
    },
    /// The time range selects no frame of the coordinates.
    #[error("time range {start} to {end} s selects no frames of the coordinates")]
    EmptyCoordinateRange {
        /// Start asked for (s).
        start: f64,
        /// End asked for (s).
        end: f64,
    },
    /// The coordinate table cannot be processed (OpenSim's coordinate pipeline refused it).
    #[error("coordinates: {source}")]
    CoordinateProcessing {
        /// What the signal pipeline found.
        source: SignalError,
    },
    /// A coordinate table that is not a motion of this model: it matches none of the model's
    /// free coordinates, or fewer than half of them with fewer than half of its own columns
    /// (the rule of [`crate::motion`]).
    #[error(
        "coordinates: the table gives {matched_free} of the model's {free} free coordinates, and {matched_columns} of its {columns} columns are coordinates of the model: not a motion of this model (at least one, and half of the coordinates or half of the columns, must match). Columns that match no coordinate: {unmatched_columns}; model coordinates it lacks: {model_coordinates}"
    )]
    CoordinatesUnmatched {
        /// Free coordinates of the model that have a column.
        matched_free: usize,
        /// Free coordinates of the model (not locked, prescribed or coupled).
        free: usize,
        /// Columns that are coordinates of the model.
        matched_columns: usize,
        /// Data columns of the table.
        columns: usize,
        /// The first few columns that match no coordinate, quoted.
        unmatched_columns: String,
        /// The first few free coordinates without a column, quoted.
        model_coordinates: String,
    },
    /// A coordinate value that is not finite, or a rotation beyond
    /// [`crate::motion::MAX_ROTATION_RAD`].
    #[error("coordinates: column '{column}', data row {row} (t = {time} s): {value} is {problem}")]
    CoordinateValue {
        /// The column.
        column: String,
        /// 1-based data row.
        row: usize,
        /// The row's time (s).
        time: f64,
        /// The value as the table has it (degrees when the table is in degrees).
        value: f64,
        /// What is wrong with it.
        problem: String,
    },
    /// A tool computed a value that is not a finite number (inputs that pass every check but
    /// overflow the computation); nothing is returned.
    #[error(
        "{quantity}: column '{column}' is {value} at t = {time} s (frame {frame}, 0-based): the computation did not give a finite number, so no result is returned"
    )]
    NonFinite {
        /// The quantity (output table or series).
        quantity: String,
        /// The column (coordinate, element, marker).
        column: String,
        /// The frame's time (s).
        time: f64,
        /// 0-based output frame.
        frame: usize,
        /// The value (NaN or an infinity).
        value: f64,
    },
    /// A trajectory lacks a coordinate of the model.
    #[error("coordinate '{coordinate}' of the model is not in the trajectory")]
    TrajectoryMissingCoordinate {
        /// The model's coordinate.
        coordinate: String,
    },
    /// A trajectory lacks the series a tool needs.
    #[error("the trajectory has no {series}")]
    TrajectoryMissingSeries {
        /// Which series (`speeds (qd)`).
        series: &'static str,
    },
    /// Two inputs do not have the same frames.
    #[error("{what}: frame {frame} (0-based) is at {found} s, the trajectory's at {expected} s")]
    TimeMismatch {
        /// Which input.
        what: &'static str,
        /// 0-based frame.
        frame: usize,
        /// The input's time (s); NaN when the input has fewer frames.
        found: f64,
        /// The trajectory's time (s); NaN when it has fewer frames.
        expected: f64,
    },
    /// A coordinate asked for has no column in the moments.
    #[error("no moment column for coordinate '{coordinate}'")]
    MissingMomentColumn {
        /// The coordinate.
        coordinate: String,
    },
    /// Data that breaks a trial type's invariants (the source names the label or frame).
    #[error(transparent)]
    Trial(#[from] TrialError),

    // ---- external loads ----
    /// An external load acts on, or is expressed in, a body the model does not have.
    #[error("external force '{load}': body '{body}' is not in the model")]
    UnknownLoadBody {
        /// The load's name.
        load: String,
        /// The body named.
        body: String,
    },
    /// A load component's data cannot be made into OpenSim's load functions.
    #[error("external force '{load}': {component} data: {source}")]
    LoadData {
        /// The load's name.
        load: String,
        /// Which component.
        component: LoadComponent,
        /// What the fit found.
        source: SignalError,
    },

    // ---- scaling ----
    /// A time range whose start is after its end.
    #[error("{element}: time_range {start} .. {end}: the start is after the end (an empty range)")]
    TimeRangeReversed {
        /// The setup element.
        element: String,
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
    },
    /// A time range outside the trial's times.
    #[error(
        "{element}: time_range {start} .. {end} selects no frame of the marker file (times {first} .. {last})"
    )]
    TimeRangeOutsideTrial {
        /// The setup element.
        element: String,
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
        /// The trial's first time (s).
        first: f64,
        /// The trial's last time (s).
        last: f64,
    },
    /// A time range that is empty once clamped to the trial.
    #[error(
        "{element}: time_range {start} .. {end} (clamped to the trial: {clamped_start} .. {clamped_end}) is empty: the end must be after the start"
    )]
    TimeRangeEmptyInTrial {
        /// The setup element.
        element: String,
        /// Start asked for (s).
        start: f64,
        /// End asked for (s).
        end: f64,
        /// Start after clamping (s).
        clamped_start: f64,
        /// End after clamping (s).
        clamped_end: f64,
    },
    /// A time range between two frames of the trial.
    #[error("{element}: time_range {start} .. {end} contains no frame")]
    TimeRangeBetweenFrames {
        /// The setup element.
        element: String,
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
    },
    /// A static trial with no frames.
    #[error("{element}: the marker file has no frames")]
    EmptyTrial {
        /// The setup element.
        element: String,
    },
    /// Measurements are applied but no static trial is given.
    #[error("{element}: measurements are used but no marker_file is given")]
    NoScalerTrial {
        /// The measurement.
        element: String,
    },
    /// Marker placement is applied but no static trial is given.
    #[error("MarkerPlacer marker_file: no marker file is given")]
    NoPlacerTrial,
    /// A measurement's marker is not in the model.
    #[error("{element}: marker '{marker}' is not in the model")]
    MarkerNotInModel {
        /// The measurement and marker pair.
        element: String,
        /// The marker.
        marker: String,
    },
    /// A measurement's marker is not in the static trial.
    #[error("{element}: marker '{marker}' is not in the marker file")]
    MarkerNotInTrial {
        /// The measurement and marker pair.
        element: String,
        /// The marker.
        marker: String,
    },
    /// A measurement's two model markers coincide.
    #[error("{element}: the two model markers coincide in the default pose (zero model distance)")]
    ZeroModelDistance {
        /// The measurement and marker pair.
        element: String,
    },
    /// Scale factors that do not fit the model.
    #[error("scaled model: {found} scale factors for {expected} bodies")]
    ScaleFactorCount {
        /// Factors given.
        found: usize,
        /// Bodies of the model.
        expected: usize,
    },
    /// A scale factor that is not finite.
    #[error("scaled model: body '{body}': non-finite scale factors {factors:?}")]
    NonFiniteScaleFactor {
        /// The body.
        body: String,
        /// Its factors along X, Y, Z.
        factors: [f64; 3],
    },
    /// The scaled model cannot be represented (e.g. a negative mass from bad factors).
    #[error("scaled model: {0}")]
    ScaledModel(#[from] talus_model::ModelError),
    /// A `from_file` coordinate task in the marker placer.
    #[error(
        "MarkerPlacer IKTaskSet: IKCoordinateTask '{coordinate}': value_type from_file (a coordinate_file) is not supported by talus scale"
    )]
    PlacerFromFile {
        /// The task's coordinate.
        coordinate: String,
    },
    /// The marker placer's IK tasks cannot be matched.
    #[error("MarkerPlacer IKTaskSet: {0}")]
    PlacerTasks(Box<ToolError>),
    /// Simbody's Assembler would not minimise this static pose with LBFGS or LBFGS-B: a
    /// coordinate is constrained (it would use IPOPT).
    #[error("coordinate '{coordinate}' is {role}")]
    ConstrainedCoordinate {
        /// The coordinate.
        coordinate: String,
        /// `locked`, `prescribed`, or `coupled (an enforced coupler constraint)`.
        role: &'static str,
    },
    /// A static pose with nothing to solve for.
    #[error("no free coordinate")]
    NoFreeCoordinate,
}
