//! flexcrank: a deterministic reproduction harness for Ben Abdallah, Khemili and
//! Aifaoui, *Dynamic Synthesis of a Flexible Multibody System*.
//!
//! Layers, bottom up; each module uses only modules listed before it, none reaches back
//! up (children of one module may use each other):
//! - leaves, using nothing of the crate: `lanes` (the number types of code that runs one
//!   design or four in vector lanes), `linalg`, `rig` (rig files) and `rng` (the seeded
//!   ChaCha streams of every optimiser and of the target noise);
//! - `integrate` uses `lanes`; `mechanism` uses `integrate`, `lanes`, `linalg` and `rig`;
//! - `io` and `problem` (the cost trait, the paper's length identification) use
//!   `mechanism` and `rig`;
//! - `solve` (the optimisers: the ask/tell seam, its runner, the registry, and the
//!   paper GA as one room of it, `solve::ga`) uses `problem` and `rng` only;
//! - `identify` (the engine side of identification: design variables, targets, problems,
//!   least squares, uncertainty) uses `solve` (the LM iteration), `problem`, `mechanism`,
//!   `rig`, `io` and `rng`;
//! - `experiment` (experiment and study files, runs, studies, the comparison, verdicts,
//!   result files, the report model) uses `identify`, `solve` and those below; its
//!   children are split by concept: `file` (the files as read, the
//!   `[[design]]`/`[target]`/`[optimizer]` tables included), `studies` (one synthesis
//!   run and every study `reproduce` runs), `compare`, `verdicts`, `results` (written
//!   and read back) and `model` (what the report shows, built from the result files);
//! - `report` renders `experiment`'s model (uses `experiment`, `io`);
//! - `app` (the command layer of the binary) uses them all.
//!
//! Public surface: the engine (`rig`, `mechanism`, `integrate`, `problem`, `solve`,
//! `identify`, `rng`, `lanes`, `linalg`) exports its types, traits and their methods;
//! its helpers are crate-private. In `experiment`, `report`, `app` and `io` an item is
//! public only where the binary, the tests, the benches or the Python package use it.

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
