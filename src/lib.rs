//! flexcrank: a deterministic reproduction harness for Ben Abdallah, Khemili and
//! Aifaoui, *Dynamic Synthesis of a Flexible Multibody System*.
//!
//! Layers (arrows run one way):
//! `rig` -> `mechanism` -> `integrate` ; `problem` uses `mechanism` ;
//! `ga` knows only the `problem::Problem` trait ; `experiment` uses `problem` and `ga` ;
//! `report` reads experiment outputs ; `app` (the command layer of the binary) uses
//! them all.

pub mod app;
pub mod experiment;
pub mod ga;
pub mod identify;
pub mod integrate;
pub mod io;
pub mod linalg;
pub mod mechanism;
pub mod problem;
pub mod report;
pub mod rig;
