//! flexcrank: a deterministic reproduction harness for Ben Abdallah, Khemili and
//! Aifaoui, *Dynamic Synthesis of a Flexible Multibody System*.
//!
//! Layers (arrows run one way):
//! `rig` -> `mechanism` -> `integrate` ; `problem` uses `mechanism` ;
//! `ga` and `solve` know only the `problem::Problem` trait (`solve` owns the ask/tell
//! seam and its runner, the paper GA is one of its solvers) ; `experiment` uses `problem`,
//! `ga` and `solve` ;
//! `identify` (design variables, targets, uncertainty) uses `problem` and `mechanism` ;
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
pub mod solve;
