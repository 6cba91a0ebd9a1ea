//! Rig parameters (placeholder).
