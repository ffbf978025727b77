//! Criterion benchmarks of the differential-IK step and full IK (filled in below).
fn main() {}
