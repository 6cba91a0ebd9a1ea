//! What `synth` and `reproduce` compute: one synthesis run and its honest description,
//! and the studies over the paper scenarios and beyond them.
//!
//! - [`synth`]: one run, experiment -> problem -> method -> result;
//! - [`describe`]: whether its best design is a verified optimum, its warnings and intervals;
//! - [`study`], [`runs`]: the paper scenarios' seeded runs, robustness and landscape;
//! - `stats`: the statistics behind the verdicts;
//! - [`identification`], [`identification_report`]: the identification studies;
//! - [`four_bar`]: the four-bar study (rig checks, synthesis, comparison, figures' data).

pub mod describe;
pub mod four_bar;
pub mod identification;
pub mod identification_report;
pub mod runs;
pub(crate) mod stats;
pub mod study;
pub mod synth;
