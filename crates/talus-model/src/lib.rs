//! talus-model
