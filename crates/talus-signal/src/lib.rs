//! talus-signal
