//! The fusion engine.
