//! `dsr bench ik [--json]`: µs per differential-IK step (Drake's peer problem, and with ~10 distance rows),
//! full pose IK time and success rate; runs Drake's peer script beside it when its venv exists and prints
//! the ratios.

use clap::Args;
use planning::bench::{bench_diffik_collision, bench_diffik_reference, bench_ik};
use serde_json::{json, Value};

/// Arguments of `dsr bench ik`.
#[derive(Debug, Args)]
pub struct IkBenchArgs {
    /// Diff-IK steps and IK targets per case.
    #[arg(long, default_value_t = 1000)]
    pub calls: usize,
    /// Seed of the random cases.
    #[arg(long, default_value_t = 5)]
    pub seed: u64,
    /// Skip Drake even when its venv is present.
    #[arg(long)]
    pub no_peer: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Drake's peer bench (`bench_diffik.py`), when the peers and their venv are there.
fn drake_peer() -> Option<Value> {
    let (python, dir) = super::peers::find("bench_diffik.py", None, None)?;
    super::peers::run_script::<&str>(&python, &dir, "bench_diffik.py", &[]).ok()
}

/// Runs `dsr bench ik`.
pub fn run(args: &IkBenchArgs) -> anyhow::Result<()> {
    let reference = bench_diffik_reference(args.calls, args.seed)?;
    let collision = bench_diffik_collision(args.calls, args.seed)?;
    let ik_single = bench_ik(args.calls, 0, args.seed);
    let ik = bench_ik(args.calls, 40, args.seed);
    let peer = if args.no_peer { None } else { drake_peer() };
    let drake_us = peer.as_ref().and_then(|p| p["diffik_plant_overload"]["median_us"].as_f64());
    let drake_ik_ms = peer.as_ref().and_then(|p| p["full_ik"]["solve"]["median_ms"].as_f64());
    let drake_ik_rate = peer.as_ref().and_then(|p| p["full_ik"]["success_rate"].as_f64());
    if args.json {
        let out = json!({
            "diffik_drake_problem": reference,
            "diffik_with_distance_rows": collision,
            "ik_fixed_seed_only": ik_single,
            "ik_with_restarts": ik,
            "drake": peer,
            "ratio_diffik_drake_over_ours": drake_us.map(|d| d / reference.median_us),
            "ratio_ik_drake_over_ours": drake_ik_ms.map(|d| d / ik.median_ms),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{:<66} {:>10} {:>10} {:>8} {:>8}", "case", "median", "p90", "rows", "iters");
    for b in [&reference, &collision] {
        println!(
            "{:<66} {:>7.1} µs {:>7.1} µs {:>8.1} {:>8.1}   solved {} stuck {} none {}",
            b.label, b.median_us, b.p90_us, b.mean_rows, b.mean_iterations, b.solved, b.stuck, b.no_solution
        );
    }
    println!("{:<66} {:>10} {:>10} {:>8} {:>8}", "case", "median", "mean", "success", "drake-crit");
    for b in [&ik_single, &ik] {
        println!(
            "{:<66} {:>7.3} ms {:>7.3} ms {:>7.1}% {:>7.1}%",
            b.label,
            b.median_ms,
            b.mean_ms,
            100.0 * b.success_rate,
            100.0 * b.success_rate_drake_criterion
        );
    }
    match (drake_us, drake_ik_ms, drake_ik_rate) {
        (Some(d), Some(dik), Some(rate)) => {
            println!(
                "Drake DoDifferentialInverseKinematics: {d:.1} µs/call -> {:.2}x ours",
                d / reference.median_us
            );
            println!(
                "Drake InverseKinematics (SNOPT, fixed seed): {dik:.3} ms, {:.0}% success -> {:.1}x our median time",
                100.0 * rate,
                dik / ik.median_ms
            );
        }
        _ => println!("Drake peer not run (no ~/.cache/segicp-peers/.venv/bin/python or --no-peer)"),
    }
    Ok(())
}
