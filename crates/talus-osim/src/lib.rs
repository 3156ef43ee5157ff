//! talus-osim

pub mod doc;

pub use doc::{OsimDocument, OsimError, Warning};
pub mod convert;

pub use convert::{LoadedModel, load_model, to_model};
pub mod export;

pub use export::{model_to_osim_string, polynomial_law_curve, write_osim};
