//! No code: this crate only unifies the features of the workspace's shared dependencies
//! (see its Cargo.toml), so that the core crate is built once for `cargo test`,
//! `cargo build` and the Python extension.
