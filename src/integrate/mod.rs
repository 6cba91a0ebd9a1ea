//! Integrators (placeholder).
