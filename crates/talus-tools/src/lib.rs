//! talus-tools
