//! Genetic algorithm (placeholder).
