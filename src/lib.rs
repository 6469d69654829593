#![doc = include_str!("../README.md")]
//! Workspace root: hosts the cross-crate tests in `tests/` and the benchmarks
//! in `benches/`.
