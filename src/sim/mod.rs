//! The scenario simulator.
