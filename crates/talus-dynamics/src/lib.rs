//! talus-dynamics
