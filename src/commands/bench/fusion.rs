//! `dsr bench fusion`: per-stage timing and frame rate of dense semantic fusion (tracking + fusion at
//! 640x480) on a rendered head sweep of the default scene, with map size, ATE and surface error beside them.
//! The measuring is `perception::fusion::bench`; this command only renders the sequence.

use anyhow::Context;
use clap::{Args, ValueEnum};
use perception::fusion::bench::{rows, run_bench, BenchFrame, BenchOptions, BenchSequence};
use perception::fusion::eval::MeshTruth;
use perception::fusion::{FusionParams, InitMode, SensorSetup, TrackingMode};
use scenes::Scene;
use serde::Serialize;

use super::median;
use crate::commands::render::FRAME_PERIOD_S;
use crate::pipeline::capture::SimSession;

/// Tracking terms to time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchMode {
    /// Point-to-plane ICP only.
    Icp,
    /// ICP + label term (SegICP-DSR).
    Label,
    /// ICP + photometric (grey) term.
    Rgb,
}

/// Arguments of `dsr bench fusion`.
#[derive(Debug, Args)]
pub struct FusionBenchArgs {
    /// Scene name or file.
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Scene and noise seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Frames of the head sweep (they cover the scene's head trajectory once).
    #[arg(long, default_value_t = 90)]
    pub frames: usize,
    /// Tracking modes to time (comma separated).
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["icp", "label", "rgb"])]
    pub modes: Vec<BenchMode>,
    /// Initial guess from the previous pose only (no head kinematics).
    #[arg(long)]
    pub no_kinematics: bool,
    /// Also time the exact 2-D 13x13 bilateral filter and full-resolution level-0 tracking.
    #[arg(long)]
    pub variants: bool,
    /// Map sizes (surfels) to time after each run, the map padded with copies of its stable surfels placed
    /// out of view (the rest of a larger room) and the last 30 frames replayed (comma separated; `0` for
    /// none).
    #[arg(long, value_delimiter = ',', default_values_t = [100_000usize, 200_000, 300_000])]
    pub map_sizes: Vec<usize>,
    /// TOML file of fusion parameter overrides (any `perception::fusion::FusionParams` fields by name; the
    /// modes and the initial guess still come from the options above).
    #[arg(long)]
    pub params: Option<std::path::PathBuf>,
    /// Also run the peers' Open3D TSDF bench (`../shared/peers/bench_tsdf.py`: the CPU anchor, TSDF
    /// integration alone at 11-16 ms per 640x480 frame on this machine when it was written) alternating with
    /// our frames, round by round, and print the ratios: a statement that does not depend on how fast the
    /// machine is this minute.
    #[arg(long)]
    pub peer: bool,
    /// Side-by-side rounds with `--peer` (each: the peer's script, then our modes on the same sequence).
    #[arg(long, default_value_t = 3)]
    pub peer_rounds: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The anchor: Open3D's (legacy, scalable) TSDF integration of one 640x480 frame takes 11-16 ms here.
const TSDF_ANCHOR_MS: [f64; 2] = [11.0, 16.0];

/// One of our configurations in a side-by-side round: its frame median and its ratio to the TSDF integration.
#[derive(Debug, Serialize)]
struct PeerOurs {
    config: String,
    frame_ms: f64,
    ratio: f64,
}

/// Our frame medians per mode against the peer's TSDF integration median, one round.
#[derive(Debug, Serialize)]
struct PeerRound {
    tsdf_integrate_ms: f64,
    ours: Vec<PeerOurs>,
}

/// Per configuration: the median ratio over the rounds and the frame time it implies at the anchor.
#[derive(Debug, Serialize)]
struct PeerSummary {
    config: String,
    median_ratio: f64,
    implied_frame_ms_at_anchor: [f64; 2],
}

/// The side-by-side rounds with the peers' TSDF bench.
#[derive(Debug, Serialize)]
struct PeerAnchor {
    script: &'static str,
    open3d: String,
    anchor_ms: [f64; 2],
    rounds: Vec<PeerRound>,
    summary: Vec<PeerSummary>,
}

/// Alternates the peers' `bench_tsdf.py` with our modes on the same sequence (no padded map sizes, no
/// surface score), `rounds` times.
fn peer_rounds(seq: &BenchSequence, opts: &BenchOptions, rounds: usize) -> anyhow::Result<PeerAnchor> {
    let (python, dir) = super::peers::find("bench_tsdf.py", None, None).context(
        "--peer: no peers found (bench_tsdf.py in ../shared/peers and a python with open3d: $PEERS_HOME/.venv or \
         ~/.cache/segicp-peers/.venv from ../shared/peers/setup.sh)",
    )?;
    let opts = BenchOptions { padded_sizes: Vec::new(), ..opts.clone() };
    let mut out = Vec::new();
    let mut open3d = String::new();
    for _ in 0..rounds.max(1) {
        let peer = super::peers::run_script::<&str>(&python, &dir, "bench_tsdf.py", &[])?;
        open3d = peer["open3d"].as_str().unwrap_or("?").to_string();
        let tsdf = peer["legacy_scalable_tsdf"]["integrate"]["median_ms"]
            .as_f64()
            .context("bench_tsdf.py: no legacy_scalable_tsdf.integrate.median_ms in its JSON")?;
        let runs = run_bench(seq, &opts, None)?;
        let ours = runs
            .iter()
            .map(|r| PeerOurs {
                config: r.config.clone(),
                frame_ms: r.frame_median_ms,
                ratio: r.frame_median_ms / tsdf,
            })
            .collect();
        out.push(PeerRound { tsdf_integrate_ms: tsdf, ours });
    }
    let configs: Vec<String> =
        out.first().map(|r| r.ours.iter().map(|o| o.config.clone()).collect()).unwrap_or_default();
    let summary = configs
        .into_iter()
        .enumerate()
        .map(|(i, config)| {
            let m = median(out.iter().map(|r| r.ours[i].ratio).collect());
            PeerSummary {
                config,
                median_ratio: m,
                implied_frame_ms_at_anchor: [m * TSDF_ANCHOR_MS[0], m * TSDF_ANCHOR_MS[1]],
            }
        })
        .collect();
    Ok(PeerAnchor {
        script: "bench_tsdf.py (legacy ScalableTSDFVolume integrate, median of 50 frames)",
        open3d,
        anchor_ms: TSDF_ANCHOR_MS,
        rounds: out,
        summary,
    })
}

fn print_peer(p: &PeerAnchor) {
    println!("\nside by side with the peers' Open3D {} TSDF integration ({}):", p.open3d, p.script);
    for (i, r) in p.rounds.iter().enumerate() {
        let ours: Vec<String> =
            r.ours.iter().map(|o| format!("{} {:.1} ms ({:.2}x)", o.config, o.frame_ms, o.ratio)).collect();
        println!("round {}: TSDF integrate {:.1} ms; ours {}", i + 1, r.tsdf_integrate_ms, ours.join(", "));
    }
    for s in &p.summary {
        let [lo, hi] = s.implied_frame_ms_at_anchor;
        println!(
            "{}: median ratio {:.2}; at the issue's anchor ({:.0}-{:.0} ms per TSDF frame here) a frame would take \
             {lo:.1}-{hi:.1} ms, {:.1}-{:.1} Hz (bar: 30 Hz)",
            s.config,
            s.median_ratio,
            TSDF_ANCHOR_MS[0],
            TSDF_ANCHOR_MS[1],
            1e3 / hi,
            1e3 / lo
        );
    }
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    sequence: &'a str,
    labels: &'static str,
    calibration: &'static str,
    rayon_threads: usize,
    runs: &'a [perception::fusion::bench::BenchRun],
    /// The side-by-side rounds with the peers' TSDF bench (`--peer`).
    #[serde(skip_serializing_if = "Option::is_none")]
    peer_anchor: Option<&'a PeerAnchor>,
}

/// Renders the sequence: the true Kinect1 of the scene's session, oracle labels, the true head poses as
/// truth and as the kinematic prior.
fn render_sequence(args: &FusionBenchArgs) -> anyhow::Result<(BenchSequence, MeshTruth)> {
    let scene = Scene::resolve(&args.scene).with_context(|| format!("scene '{}'", args.scene))?;
    let mut session = SimSession::new(&scene, args.seed, true)?;
    let head = session.head_poses();
    let n = args.frames.max(2);
    let mut frames = Vec::with_capacity(n);
    for i in 0..n {
        let (pan, tilt) = head[(i * head.len()) / n];
        let (frame, truth) = session.capture(i as u64, pan, tilt);
        frames.push(BenchFrame {
            depth: frame.depth_mm,
            rgb: Some(frame.rgb),
            labels: Some(truth.labels_rgb),
            truth: Some(truth.t_world_ir),
            prior: (!args.no_kinematics).then_some(truth.t_world_ir),
        });
    }
    // True surfaces of what is on and around the table, for the surface error.
    let meshes: Vec<(scenes::TriMesh, u8)> = session
        .render
        .items
        .iter()
        .filter(|it| {
            let Some(b) = it.mesh.transformed(&it.t_world_item).aabb() else { return false };
            b.0.x < 1.2 && b.1.x > 0.3 && b.0.y < 0.7 && b.1.y > -0.7 && b.1.z > 0.6 && b.0.z < 1.4
        })
        .map(|it| (it.mesh.transformed(&it.t_world_item), it.class_id))
        .collect();
    let truth = MeshTruth::new(&meshes, 0.002, 1);
    let w = session.device.rig.ir.intrinsics.width;
    let h = session.device.rig.ir.intrinsics.height;
    let seq = BenchSequence {
        name: format!("{} seed {}, {n} frames {w}x{h} (head sweep)", scene.name, args.seed),
        setup: SensorSetup::kinect(&session.device.rig),
        depth_scale_m: 0.001,
        period_s: FRAME_PERIOD_S,
        frames,
    };
    Ok((seq, truth))
}

/// Runs the benchmark.
pub fn run(args: &FusionBenchArgs) -> anyhow::Result<()> {
    let base = FusionParams::default().with_overrides(args.params.as_deref())?;
    let (seq, truth) = render_sequence(args)?;
    let init = if args.no_kinematics { InitMode::Previous } else { InitMode::PriorMotion };
    let modes = args
        .modes
        .iter()
        .map(|m| match m {
            BenchMode::Icp => TrackingMode::Icp,
            BenchMode::Label => TrackingMode::IcpLabel,
            BenchMode::Rgb => TrackingMode::IcpRgb,
        })
        .collect();
    let opts = BenchOptions {
        modes,
        exact_filter: args.variants,
        full_level0: args.variants,
        base: FusionParams { init, ..base },
        padded_sizes: args.map_sizes.iter().copied().filter(|&n| n > 0).collect(),
    };
    let nearest = |p: &nalgebra::Point3<f64>| truth.nearest(p);
    let runs = run_bench(&seq, &opts, Some(&nearest))?;
    let peer = if args.peer { Some(peer_rounds(&seq, &opts, args.peer_rounds)?) } else { None };
    let report = Report {
        sequence: &seq.name,
        labels: "truth (oracle)",
        calibration: "true rig (oracle)",
        rayon_threads: rayon::current_num_threads(),
        runs: &runs,
        peer_anchor: peer.as_ref(),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    println!("{}; labels {}, calibration {}", report.sequence, report.labels, report.calibration);
    println!(
        "initial guess: {}",
        if args.no_kinematics { "previous pose" } else { "previous pose moved by the head kinematics" }
    );
    for r in rows(&runs) {
        println!("{:<72} {:>10.2} {}", r.name, r.value, r.unit);
    }
    if let Some(p) = &peer {
        print_peer(p);
    }
    Ok(())
}
