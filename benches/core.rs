//! Criterion benchmarks of hafc-core's step functions (filled in below).
fn main() {}
