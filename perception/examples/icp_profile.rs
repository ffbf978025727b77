//! Timing harness for the ICP cases of `dsr bench icp` (the first trial of each, seed 7): per case and method,
//! the median over `N` runs (second argument, default 20) of building the target (kd-tree, normals when the case
//! has none), of ICP alone on the built target, and of the whole call as the bench times it, ms; plus the
//! iterations, the error against the truth and the returned pose to 1e-12 (to compare builds' answers).
//! The first argument filters the cases by substring (comma-separated; default "crop,150k scene ->"); a third,
//! a coarse start in mm (`IcpParams::approximate_until_step_m`, default 0: the peer protocol), and a fourth,
//! `projective`, its projective association where the case's target has a render camera; a fifth caps the
//! coarse source (`IcpParams::coarse_max_points`) and a sixth, `lazy`, estimates missing target normals on
//! use in the whole-call timing (the "build" column estimates them all).
//! `RAYON_NUM_THREADS=1` for single-thread figures; run it under `perf record -g` for profiles.
//!
//!     cargo run --release -p perception --example icp_profile -- "crop" 20

use std::time::Instant;

use perception::cloud::{estimate_normals, NormalParams, PointCloud};
use perception::icp::{icp, IcpMethod, IcpParams, IcpTarget};
use perception::registration::bench::{
    case_error, case_selected, peer_icp_params, register_case_with, IcpBenchCases, ICP_CASES,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let filter: Vec<String> = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "crop,150k scene ->".into())
        .split(',')
        .map(String::from)
        .collect();
    let runs: usize = std::env::args().nth(2).map(|s| s.parse()).transpose()?.unwrap_or(20);
    let coarse_mm: f64 = std::env::args().nth(3).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let projective = std::env::args().nth(4).is_some_and(|s| s == "projective");
    let coarse_max_points: usize = std::env::args().nth(5).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let lazy = std::env::args().nth(6).is_some_and(|s| s == "lazy");
    let cases = IcpBenchCases::build(1, 1, 7)?;
    for (name, variants) in ICP_CASES {
        if !case_selected(name, Some(&filter)) {
            continue;
        }
        let case = &cases.case(name).ok_or("unknown case")?[0];
        for (method, _) in variants {
            let build = || -> Result<IcpTarget, Box<dyn std::error::Error>> {
                let normals = if !case.target_normals.is_empty() {
                    Some(case.target_normals.clone())
                } else if method == IcpMethod::PointToPlane {
                    let cloud = PointCloud::from_points(case.target_points.clone());
                    Some(estimate_normals(&cloud, &NormalParams::default())?)
                } else {
                    None
                };
                let t = IcpTarget::new(case.target_points.clone(), normals)?;
                Ok(match (&case.target_view, projective) {
                    (Some(v), true) => t.with_view(v)?,
                    _ => t,
                })
            };
            let target = build()?;
            let params = IcpParams {
                approximate_until_step_m: coarse_mm * 1e-3,
                projective_coarse: projective,
                coarse_max_points,
                ..peer_icp_params(method)
            };
            let (mut tb, mut ti, mut tw) = (vec![], vec![], vec![]);
            let mut last = None;
            for _ in 0..runs.max(1) {
                let t0 = Instant::now();
                let t = build()?;
                tb.push(t0.elapsed().as_secs_f64() * 1e3);
                drop(t);
                let t0 = Instant::now();
                let r = icp(&case.source, &target, &case.init, &params)?;
                ti.push(t0.elapsed().as_secs_f64() * 1e3);
                let (ms, r2) = register_case_with(case, &params, lazy)?;
                tw.push(ms);
                assert_eq!(r.t_target_source, r2.t_target_source);
                last = Some(r);
            }
            let r = last.ok_or("no run")?;
            let (deg, mm) = case_error(case, &r.t_target_source);
            let tr = r.t_target_source.translation.vector;
            let q = r.t_target_source.rotation;
            println!(
                "{name} {method:?} ({} -> {}): build {:.2} ms, icp {:.2} ms, call {:.2} ms | {} iterations, \
                 {deg:.4} deg / {mm:.4} mm, fitness {:.9}, rmse {:.12}\n  pose t [{:.12}, {:.12}, {:.12}] q [{:.12}, {:.12}, {:.12}, {:.12}]",
                case.source.len(),
                case.target_points.len(),
                median(tb),
                median(ti),
                median(tw),
                r.iterations,
                r.inlier_fraction,
                r.inlier_rmse_m,
                tr.x,
                tr.y,
                tr.z,
                q.i,
                q.j,
                q.k,
                q.w
            );
        }
    }
    Ok(())
}
