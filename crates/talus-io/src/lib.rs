//! talus-io
