//! Mechanism model (placeholder).
