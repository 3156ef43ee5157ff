//! talus-io: the file-format layer of talus.
//!
//! Readers and writers for OpenSim `.sto`/`.mot` time series ([`Table`]), `.trc` marker files
//! ([`Trc`]) and C3D files ([`C3d`], read only), plus a [`DataFileInfo`] summary. Every reader
//! has a `parse_*` variant working on in-memory text/bytes with a display path for messages and
//! a `read_*` variant taking a path; errors ([`IoError`]) name the file and the line (or byte
//! offset) and never panic. Data that parses but breaks a rule of [`validate`] (a repeated
//! label, a header count the data contradicts, times out of order or too close, a value not
//! finite or out of bounds) is refused with [`IoError::Invalid`], which names the [`Rule`]; the
//! table of rules per format is in the crate's README. Writers write atomically. Inside, lengths are metres and
//! times seconds; `.sto` angles are kept as written (see [`TableMeta::in_degrees`]).

#![warn(missing_docs)]

mod atomic;
pub mod c3d;
pub mod csv;
mod error;
pub mod info;
pub mod sto;
pub mod trc;
pub mod validate;

pub use atomic::{
    CommitError, StagedFile, Staging, commit_all, write_all_atomic, write_atomic, written_by_talus,
};
pub use c3d::{
    C3d, C3dAnalog, C3dParameter, C3dPoints, C3dValue, ForcePlate, GroundReaction, Processor,
    parse_c3d, read_c3d,
};
pub use csv::{csv_to_string, write_csv};
pub use error::{IoError, Location, Rule};
pub use info::{DataFileInfo, DataKind, ForcePlateInfo, data_file_info};
pub use sto::{
    StoWriter, format_number, parse_sto, parse_sto_bytes, push_number, read_sto, sto_to_string,
    write_sto,
};
pub use talus_trial::{ShapeError, Table, TableMeta};
pub use trc::{
    Trc, parse_trc, parse_trc_bytes, read_trc, trc_to_string, unit_to_metres, write_trc,
};
