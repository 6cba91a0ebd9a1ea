//! Empty: it makes cargo count the crate's build dependencies (Cargo.toml).
fn main() {}
