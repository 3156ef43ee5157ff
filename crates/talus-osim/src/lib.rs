//! talus-osim
