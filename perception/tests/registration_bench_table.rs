//! Prints the registration benchmark table (`perception::registration::bench`); no timing is asserted.
//! `cargo test --release -p perception --test registration_bench_table -- --ignored --nocapture`

use perception::registration::bench::{run_icp_bench, IcpBenchParams};

#[test]
#[ignore = "a benchmark run (~1 min): prints the table, asserts nothing on time"]
fn print_the_registration_benchmark_table() {
    let trials = std::env::var("BENCH_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
    let t = run_icp_bench(&IcpBenchParams { trials, frames: trials, ..Default::default() }).unwrap();
    println!("{}", t.to_markdown());
    assert_eq!(t.rows.len(), 8);
}
