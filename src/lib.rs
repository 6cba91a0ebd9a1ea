//! flexcrank: a deterministic reproduction harness for Ben Abdallah, Khemili and
//! Aifaoui, *Dynamic Synthesis of a Flexible Multibody System*.
//!
//! Layers (arrows run one way, with two pairs of siblings noted below):
//! `rig` -> `mechanism` -> `integrate` ; `problem` uses `mechanism` ;
//! `ga` and `solve` know only the `problem::Problem` trait (`solve` owns the ask/tell
//! seam and its runner; the paper GA's `GaSolver` lives in `ga` and is one line of
//! `solve`'s registry, so these two are siblings that name each other) ;
//! `experiment` uses `problem`, `ga` and `solve` ; `identify` (design variables, targets,
//! uncertainty) uses `problem`, `mechanism` and `solve`, and is `experiment`'s sibling:
//! its experiment files, synth command and report section use `experiment`'s types and
//! formatters, and `experiment` calls it for `[[design]]` experiments and the
//! identification studies ; `report` renders `experiment`'s model and imports nothing
//! below it ; `app` (the command layer of the binary) uses them all. `lanes` (the number
//! types of code that runs one design or four in vector lanes) and `linalg` are leaves
//! that `mechanism` and `integrate` use.

pub mod app;
pub mod experiment;
pub mod ga;
pub mod identify;
pub mod integrate;
pub mod io;
pub mod lanes;
pub mod linalg;
pub mod mechanism;
pub mod problem;
pub mod report;
pub mod rig;
pub mod solve;
