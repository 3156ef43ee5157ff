//! talus-osim

pub mod doc;

pub use doc::{OsimDocument, OsimError, Warning};
pub mod convert;

pub use convert::{LoadedModel, load_model, to_model};
