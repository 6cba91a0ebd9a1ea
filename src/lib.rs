//! flexcrank: a deterministic reproduction harness for Ben Abdallah, Khemili and
//! Aifaoui, *Dynamic Synthesis of a Flexible Multibody System*.
//!
//! Layers (arrows run one way, with one pair of siblings noted below):
//! `rig` -> `mechanism` -> `integrate` ; `problem` uses `mechanism` ;
//! `solve` (the optimisers: the ask/tell seam, its runner, the registry and the paper GA
//! as one room of it, `solve::ga`) knows only the `problem::Problem` trait and `rng` (the
//! seeded streams, a leaf) ; `experiment` uses `problem` and `solve` ; `identify` (design variables, targets,
//! uncertainty) uses `problem`, `mechanism` and `solve`, and is `experiment`'s sibling:
//! its experiment files, synth command and report section use `experiment`'s types and
//! formatters, and `experiment` calls it for `[[design]]` experiments and the
//! identification studies ; `report` renders `experiment`'s model and imports nothing
//! below it ; `app` (the command layer of the binary) uses them all. `lanes` (the number
//! types of code that runs one design or four in vector lanes) and `linalg` are leaves
//! that `mechanism` and `integrate` use.

pub mod app;
pub mod experiment;
pub mod identify;
pub mod integrate;
pub mod io;
pub mod lanes;
pub mod linalg;
pub mod mechanism;
pub mod problem;
pub mod report;
pub mod rig;
pub mod rng;
pub mod solve;
