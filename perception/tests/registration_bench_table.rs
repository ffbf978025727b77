//! Prints the registration benchmark table (`perception::registration::bench`); no timing is asserted.
//! `cargo test --release -p perception --test registration_bench_table -- --ignored --nocapture`

use perception::registration::bench::{run_icp_bench, IcpBenchParams};

#[test]
#[ignore = "a benchmark run (~1 min): prints the table, asserts nothing on time"]
fn print_the_registration_benchmark_table() {
    let trials = std::env::var("BENCH_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
    let t = run_icp_bench(&IcpBenchParams { trials, frames: trials, ..Default::default() }).unwrap();
    println!("{}", t.to_markdown());
    assert_eq!(t.rows.len(), 10);
}

/// Times our ICP on the first trial of each case (the clouds `dsr bench icp --open3d` hands to Open3D) and
/// writes them to `$BENCH_EXPORT` (default: the system temp dir) for the peers' `icp_on_ply.py`. One JSON line
/// per case and variant; no timing is asserted.
#[test]
#[ignore = "a benchmark run: prints JSON lines, asserts nothing on time"]
fn time_the_exported_icp_cases() {
    use perception::icp::IcpMethod;
    use perception::registration::bench::{case_error, export_case, register_case, IcpBenchCases, ICP_CASES};
    let repeat = std::env::var("BENCH_REPEAT").ok().and_then(|v| v.parse().ok()).unwrap_or(10usize);
    let dir = std::env::var_os("BENCH_EXPORT").map_or_else(std::env::temp_dir, std::path::PathBuf::from);
    let cases = IcpBenchCases::build(1, 1, 7).unwrap();
    for (name, methods) in ICP_CASES {
        let case = &cases.case(name).unwrap()[0];
        export_case(&dir, name, case).unwrap();
        register_case(case, IcpMethod::PointToPlane).unwrap();
        for (method, _) in methods {
            let mut ms = vec![];
            let mut last = None;
            for _ in 0..repeat {
                let (t, r) = register_case(case, method).unwrap();
                ms.push(t);
                last = Some(r);
            }
            ms.sort_by(f64::total_cmp);
            let r = last.unwrap();
            let (deg, mm) = case_error(case, &r.t_target_source);
            println!(
                "{{\"case\":\"{name}\",\"method\":\"{method:?}\",\"median_ms\":{:.3},\"iterations\":{},\"rot_err_deg\":{deg:.4},\"trans_err_mm\":{mm:.4},\"fitness\":{:.4}}}",
                ms[ms.len() / 2],
                r.iterations,
                r.inlier_fraction
            );
        }
    }
}
