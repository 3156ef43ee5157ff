//! talus-text: numbers in talus' text formats (`.sto`, `.mot`, `.trc`, `.osim`), and the text
//! of their error messages.
//!
//! * [`parse_f64`]: what `str::parse::<f64>` returns, with a fast path for the short decimal
//!   fields of motion-capture and model files, and [`parse_f64_prefix`] for scanners that
//!   parse a number and then look at what follows;
//! * [`push_fixed`] and [`push_exp`]: what `format!("{v}")` and `format!("{v:e}")` write
//!   (shortest round-trip digits; exact ties broken to even), without the formatting
//!   machinery's cost;
//! * [`printable`]: text quoted from a file made fit for a terminal (control characters
//!   escaped, long messages shortened in the middle), for every error message of the readers.
//!
//! * [`signature`]: the mark talus puts in every file it writes.
//!
//! Readers and writers of the talus-io and talus-osim crates go through these so that every
//! number reads back bit for bit.

#![warn(missing_docs)]

mod format;
mod parse;
mod printable;
pub mod signature;

pub use format::{push_exp, push_fixed};
pub use parse::{parse_f64, parse_f64_prefix};
pub use printable::{MAX_MESSAGE_CHARS, printable};
