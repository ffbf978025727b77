//! Experiment 2 of the paper (cap grasp): seeded random engine placements within reach; at each, one look
//! over the head sweep gives a time history of engine estimates from SegICP (each frame alone) and SegICP-DSR
//! (the map fused up to the frame), summarised as range and σ of x, y, z, roll, pitch, yaw; then a physical
//! cap grasp in rapier is planned from each method's final estimate and from the true pose (the oracle
//! ceiling). Paper: 17/20 grasps with SegICP-DSR (SegICP was not tried there).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Isometry3;
use perception::registration::{pose_error, PoseError, Symmetry};
use scenes::Scene;
use serde::{Deserialize, Serialize};

use crate::pipeline::estimate::Method;
use crate::pipeline::records::mean_std;
use crate::pipeline::sweep::OVERLAP_NOTE;
use crate::pipeline::trial::cap_grasp_trial_detailed;
use crate::report::HtmlReport;

use super::lines::{
    estimate_line, label_name, line_port_error_mm, registration_text, source_name, stages_text, trial_line,
    trial_outcome, trial_sources, EstimateLine, Line, Stages, TrialKey, TrialLine, TrialRun,
};
use super::manifest::{write_output, Manifest};
use super::paper;
use super::placement::engine_placements;
use super::plots::{grouped_bars_svg, history_svg, HistoryPanel};
use super::pose_stats::{xyz_rpy, xyz_rpy_delta, AxisSpread, AXES};
use super::setup::{look, session, true_engine, ExperimentPerception, PerceptionConfig, PerceptionOptions};
use super::shard::Shard;

/// Name in manifests and records.
pub const EXPERIMENT: &str = "exp2";
/// The paper's result: cap grasps that succeeded with SegICP-DSR, of attempts.
pub const PAPER_DSR_GRASPS: (usize, usize) = (paper::EXP2_SEGICP_DSR_GRASPS, paper::EXP2_TRIALS);

/// What must match across shards of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exp2Config {
    /// Scene (builtin name or path).
    pub scene: String,
    /// Engine placements.
    pub poses: usize,
    /// Frames in each look (head poses of the scene's sweep, cycling).
    pub frames: usize,
    /// Frames at the start of each look left out of the range/σ statistics (the map is being built).
    pub warmup: usize,
    /// Experiment seed (placements; each placement's scene seed is drawn from it).
    pub seed: u64,
    /// Run the physical grasps.
    pub trials: bool,
    /// Perception configuration.
    pub perception: PerceptionConfig,
}

/// Range and σ of one method's time histories, averaged over engine placements.
#[derive(Clone, Debug, Serialize)]
pub struct MethodSpread {
    /// Method display name.
    pub method: String,
    /// Placements with at least one estimate after the warm-up.
    pub poses: usize,
    /// Mean over placements of the per-axis range (mm, mm, mm, °, °, °).
    pub range_mean: [f64; 6],
    /// Mean over placements of the per-axis σ.
    pub std_mean: [f64; 6],
    /// Largest per-placement range.
    pub range_max: [f64; 6],
    /// Frames after the warm-up with no estimate, over all placements.
    pub missing: usize,
    /// Mean translation error of the final estimate, mm.
    pub final_translation_mm: f64,
    /// Mean rotation error of the final estimate, degrees.
    pub final_rotation_deg: f64,
    /// Mean error of the final estimate at the fill port (where the cap sits), mm.
    pub final_port_mm: f64,
}

/// Grasps planned from one pose source.
#[derive(Clone, Debug, Serialize)]
pub struct GraspRow {
    /// Pose source key (`segicp`, `segicp-dsr`, `oracle`).
    pub source: String,
    /// Grasps attempted.
    pub attempts: usize,
    /// Grasps that succeeded.
    pub successes: usize,
    /// Failure modes and counts.
    pub failures: Vec<(String, usize)>,
    /// The paper's number, where it reports one.
    pub paper: Option<String>,
}

/// One engine placement's results.
#[derive(Clone, Debug, Serialize)]
pub struct PoseRow {
    /// Trial index.
    pub trial: usize,
    /// Per method (SegICP, SegICP-DSR): the spread after the warm-up.
    pub spread: Vec<(String, AxisSpread)>,
    /// Per method: the final estimate's error.
    pub final_error: Vec<(String, Option<PoseError>)>,
    /// Per method: the final estimate's error at the fill port, mm.
    pub port_error_mm: Vec<(String, Option<f64>)>,
    /// Per pose source: grasp success and failure mode.
    pub grasps: Vec<(String, bool, Option<String>)>,
}

/// What `dsr exp2` prints with `--json`, built from the result lines only.
#[derive(Clone, Debug, Serialize)]
pub struct Exp2Summary {
    /// Always `exp2`.
    pub experiment: String,
    /// The run's configuration.
    pub config: Exp2Config,
    /// The shard these lines are (0/1 for a whole run or a merge).
    pub shard: Shard,
    /// Placements in these lines.
    pub poses: usize,
    /// What part of the experiment these lines cover (a shard, a full or a partial merge), when not a whole
    /// unsharded run: [`Manifest::coverage_note`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coverage: Option<String>,
    /// Per method.
    pub spread: Vec<MethodSpread>,
    /// Per pose source.
    pub grasps: Vec<GraspRow>,
    /// Per placement.
    pub per_pose: Vec<PoseRow>,
    /// Mean stage timings over all frames, ms.
    pub stage_ms: StageMeans,
}

/// Mean per-frame stage timings, ms.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageMeans {
    /// Rendering (simulator).
    pub render: f64,
    /// Segmentation.
    pub segment: f64,
    /// SegICP on the frame.
    pub single: f64,
    /// Fusion.
    pub fuse: f64,
    /// SegICP on the map.
    pub fused: f64,
    /// The frame's share of the look's wall time (0 in lines written before it was recorded); less than the
    /// stages' sum in a pipelined look, where they overlap.
    pub frame: f64,
}

/// A finished run: the summary, the printed table and where the outputs are.
pub struct Exp2Outcome {
    /// The summary.
    pub summary: Exp2Summary,
    /// The table printed to stdout.
    pub table: String,
    /// `report.html`.
    pub report: PathBuf,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Runs shard `shard` of experiment 2 into `out` (results.jsonl, manifest.json, report.html, SVG plots).
pub fn run(
    config: &Exp2Config,
    opts: &PerceptionOptions,
    shard: Shard,
    out: &Path,
    progress: bool,
) -> anyhow::Result<Exp2Outcome> {
    let t_start = Instant::now();
    anyhow::ensure!(config.poses > 0, "--poses must be at least 1");
    anyhow::ensure!(config.frames > 0, "--frames must be at least 1");
    anyhow::ensure!(config.warmup < config.frames, "--warmup must be below --frames");
    super::manifest::ensure_output_dir(out)?;
    let scene = Scene::resolve(&config.scene).with_context(|| format!("loading scene {}", config.scene))?;
    let placements = engine_placements(&scene, config.seed, config.poses)?;
    let keys: Vec<String> = placements.iter().map(|p| p.key()).collect();
    let mut manifest = Manifest::new(EXPERIMENT, config, shard, &keys)?;
    let mut perception = ExperimentPerception::new(&scene, opts, config.perception.fusion.clone())?;
    let (labels, calibration) = (perception.perceiver.labels, perception.perceiver.calibration);
    let mine: Vec<usize> = shard.trials(placements.len()).collect();
    tracing::info!(poses = mine.len(), of = placements.len(), %shard, frames = config.frames, ?labels, ?calibration, "exp2");
    let per_pose = config.frames as u64 + if config.trials { 3 } else { 0 };
    let bar = if progress { ProgressBar::new(mine.len() as u64 * per_pose) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("exp2 {bar:40} {pos}/{len} frames+grasps {elapsed} eta {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut lines: Vec<Line> = Vec::new();
    for &k in &mine {
        let p = &placements[k];
        bar.set_message(p.key());
        let mut sim = session(&scene, p, perception.device_seed)?;
        let t_true = true_engine(&sim.inst)?;
        let truth = xyz_rpy(&t_true);
        let l = look(&mut sim, &mut perception, 0, config.frames, p.scene_seed, || bar.inc(1))?;
        for e in &l.estimates {
            let last = e.frame + 1 == config.frames;
            lines.push(Line::Estimate(estimate_line(
                EXPERIMENT,
                k,
                0,
                e,
                last,
                &scene.name,
                config.seed,
                p.scene_seed,
                l.noise_seed,
                labels,
                calibration,
                truth,
            )));
        }
        if config.trials {
            for (source, pose, kind) in trial_sources(l.final_single, l.final_fused, &t_true) {
                tracing::debug!(trial = k, source, "cap grasp in physics");
                let stages = Stages { labels, calibration, pose: kind, physics: Some("rapier".into()) };
                let key = TrialKey {
                    experiment: EXPERIMENT,
                    trial: k,
                    look: 0,
                    task: "cap_grasp",
                    source,
                    scene_seed: p.scene_seed,
                    seed: config.seed,
                };
                lines.push(Line::Trial(trial_line(&key, stages, pose, &t_true, |pose| {
                    let d = cap_grasp_trial_detailed(&sim.inst, pose, source_name(source))?;
                    Ok(TrialRun {
                        planned: d.trial.planned,
                        success: d.trial.success,
                        failure: d.trial.failure.clone(),
                        sim_s: d.trial.sim_s,
                        wall_s: d.trial.wall_s,
                        detail: serde_json::to_value(&d).unwrap_or(serde_json::Value::Null),
                    })
                })));
                bar.inc(1);
            }
        }
        let outcome = |src: &str| trial_outcome(&lines, k, 0, src);
        let err =
            |t: Option<Isometry3<f64>>| t.map(|t| pose_error(&t, &t_true, &Symmetry::None).translation_mm);
        tracing::info!(
            placement = k,
            key = %p.key(),
            segicp_mm = ?err(l.final_single),
            dsr_mm = ?err(l.final_fused),
            grasp_segicp = ?outcome("segicp"),
            grasp_dsr = ?outcome("segicp-dsr"),
            grasp_oracle = ?outcome("oracle"),
            "exp2 placement done"
        );
    }
    bar.finish_and_clear();
    write_output(out, &mut manifest, &lines)?;
    let text: Vec<String> = lines.iter().map(serde_json::to_string).collect::<Result<_, _>>()?;
    let summary = summarize(&manifest, &Line::parse_all(&text)?)?;
    let table = write_report(out, &summary, &Line::parse_all(&text)?)?;
    Ok(Exp2Outcome {
        summary,
        table,
        report: out.join("report.html"),
        wall_s: t_start.elapsed().as_secs_f64(),
    })
}

/// Estimate lines of one placement and method, in frame order.
fn history(lines: &[Line], trial: usize, method: Method) -> Vec<&EstimateLine> {
    let mut v: Vec<&EstimateLine> = lines
        .iter()
        .filter_map(|l| match l {
            Line::Estimate(e) if e.trial == trial && e.method == method => Some(e),
            _ => None,
        })
        .collect();
    v.sort_by_key(|e| e.frame);
    v
}

const METHODS: [Method; 2] = [Method::SegIcp, Method::SegIcpDsr];
const SOURCES: [&str; 3] = ["segicp", "segicp-dsr", "oracle"];

/// The summary of experiment-2 lines (a shard, a run or a merge).
pub fn summarize(manifest: &Manifest, lines: &[Line]) -> anyhow::Result<Exp2Summary> {
    let config: Exp2Config = serde_json::from_value(manifest.config.clone())
        .context("manifest.json: not an exp2 configuration")?;
    let mut trials: Vec<usize> = lines
        .iter()
        .map(|l| match l {
            Line::Estimate(e) => e.trial,
            Line::Trial(t) => t.trial,
        })
        .collect();
    trials.sort_unstable();
    trials.dedup();
    let mut per_pose = Vec::new();
    for &k in &trials {
        let mut spread = Vec::new();
        let mut final_error = Vec::new();
        let mut port_error = Vec::new();
        for m in METHODS {
            let h = history(lines, k, m);
            let pts: Vec<[f64; 6]> =
                h.iter().filter(|e| e.frame >= config.warmup).filter_map(|e| e.xyz_rpy).collect();
            spread.push((m.name().to_string(), AxisSpread::of(&pts)));
            final_error.push((m.name().to_string(), h.last().and_then(|e| e.error)));
            port_error.push((m.name().to_string(), h.last().copied().and_then(line_port_error_mm)));
        }
        let grasps = lines
            .iter()
            .filter_map(|l| match l {
                Line::Trial(t) if t.trial == k => Some((t.pose_source.clone(), t.success, t.failure.clone())),
                _ => None,
            })
            .collect();
        per_pose.push(PoseRow { trial: k, spread, final_error, port_error_mm: port_error, grasps });
    }
    let spread = METHODS
        .iter()
        .enumerate()
        .map(|(mi, m)| {
            let sets: Vec<&AxisSpread> =
                per_pose.iter().map(|p| &p.spread[mi].1).filter(|s| s.n > 0).collect();
            let mut range_mean = [f64::NAN; 6];
            let mut std_mean = [f64::NAN; 6];
            let mut range_max = [f64::NAN; 6];
            for a in 0..6 {
                range_mean[a] = mean_std(&sets.iter().map(|s| s.range[a]).collect::<Vec<_>>()).0;
                std_mean[a] = mean_std(&sets.iter().map(|s| s.std[a]).collect::<Vec<_>>()).0;
                range_max[a] = sets.iter().map(|s| s.range[a]).fold(f64::NAN, f64::max);
            }
            let missing = lines
                .iter()
                .filter(|l| matches!(l, Line::Estimate(e) if e.method == *m && e.frame >= config.warmup && e.xyz_rpy.is_none()))
                .count();
            let finals: Vec<PoseError> = per_pose.iter().filter_map(|p| p.final_error[mi].1).collect();
            let ports: Vec<f64> = per_pose.iter().filter_map(|p| p.port_error_mm[mi].1).collect();
            MethodSpread {
                method: m.name().into(),
                poses: sets.len(),
                range_mean,
                std_mean,
                range_max,
                missing,
                final_translation_mm: mean_std(&finals.iter().map(|e| e.translation_mm).collect::<Vec<_>>()).0,
                final_rotation_deg: mean_std(&finals.iter().map(|e| e.rotation_deg).collect::<Vec<_>>()).0,
                final_port_mm: mean_std(&ports).0,
            }
        })
        .collect();
    let grasps = SOURCES
        .iter()
        .map(|&s| {
            let ts: Vec<&TrialLine> = lines
                .iter()
                .filter_map(|l| match l {
                    Line::Trial(t) if t.pose_source == s => Some(t),
                    _ => None,
                })
                .collect();
            let mut failures: Vec<(String, usize)> = Vec::new();
            for t in ts.iter().filter(|t| !t.success) {
                let f = t.failure.clone().unwrap_or_else(|| "unknown".into());
                let f = if f.starts_with("planning:") { "planning".to_string() } else { f };
                match failures.iter_mut().find(|(n, _)| *n == f) {
                    Some(e) => e.1 += 1,
                    None => failures.push((f, 1)),
                }
            }
            GraspRow {
                source: s.into(),
                attempts: ts.len(),
                successes: ts.iter().filter(|t| t.success).count(),
                failures,
                paper: match s {
                    "segicp-dsr" => Some(format!("{}/{}", PAPER_DSR_GRASPS.0, PAPER_DSR_GRASPS.1)),
                    "segicp" => Some("not tried".into()),
                    _ => None,
                },
            }
        })
        .collect();
    let est: Vec<&EstimateLine> = lines
        .iter()
        .filter_map(|l| match l {
            Line::Estimate(e) if e.method == Method::SegIcp => Some(e),
            _ => None,
        })
        .collect();
    let mean = |f: &dyn Fn(&EstimateLine) -> f64| mean_std(&est.iter().map(|e| f(e)).collect::<Vec<_>>()).0;
    let stage_ms = StageMeans {
        render: mean(&|e| e.times.render_ms),
        segment: mean(&|e| e.times.segment_ms),
        single: mean(&|e| e.times.single_ms),
        fuse: mean(&|e| e.times.fuse_ms),
        fused: mean(&|e| e.times.fused_ms),
        frame: mean(&|e| e.times.frame_ms),
    };
    Ok(Exp2Summary {
        experiment: EXPERIMENT.into(),
        coverage: manifest.coverage_note(),
        config,
        shard: manifest.shard,
        poses: trials.len(),
        spread,
        grasps,
        per_pose,
        stage_ms,
    })
}

fn fmt_axes(v: &[f64; 6], w: &[f64; 6]) -> Vec<String> {
    (0..6).map(|a| format!("{:.2} ({:.2})", v[a], w[a])).collect()
}

/// The printed table of a summary.
pub fn table(s: &Exp2Summary) -> String {
    let c = &s.config;
    let mut t = format!(
        "exp2 cap grasp: {} engine placements (shard {}), {} frames per look (statistics from frame {}), scene {}, \
         seed {}; labels {}, calibration {}, physics rapier\n",
        s.poses,
        s.shard,
        c.frames,
        c.warmup,
        c.scene,
        c.seed,
        label_name(c.perception.labels),
        c.perception.calibration.name()
    );
    t += &format!(
        "{:<11} {:>15} {:>15} {:>15} {:>15} {:>15} {:>15}  final err mm / ° (at port mm)\n",
        "range (σ)", "x mm", "y mm", "z mm", "roll °", "pitch °", "yaw °"
    );
    for m in &s.spread {
        let cells = fmt_axes(&m.range_mean, &m.std_mean);
        t += &format!(
            "{:<11} {:>15} {:>15} {:>15} {:>15} {:>15} {:>15}  {:.2} / {:.2} ({:.2})\n",
            m.method,
            cells[0],
            cells[1],
            cells[2],
            cells[3],
            cells[4],
            cells[5],
            m.final_translation_mm,
            m.final_rotation_deg,
            m.final_port_mm
        );
    }
    t += &format!("{:<20} {:>9} {:>9}  failures\n", "cap grasp from", "ours", "paper");
    for g in &s.grasps {
        let f: Vec<String> = g.failures.iter().map(|(n, c)| format!("{n} {c}")).collect();
        t += &format!(
            "{:<20} {:>9} {:>9}  {}\n",
            source_name(&g.source),
            format!("{}/{}", g.successes, g.attempts),
            g.paper.clone().unwrap_or_else(|| "-".into()),
            f.join(", ")
        );
    }
    if let Some(note) = &s.coverage {
        t += note;
        t += "\n";
    }
    t
}

fn write_report(out: &Path, s: &Exp2Summary, lines: &[Line]) -> anyhow::Result<String> {
    let c = &s.config;
    let mut r =
        HtmlReport::new(&format!("Experiment 2: cap grasp ({} engine placements, seed {})", s.poses, c.seed));
    r.paragraph(&format!(
        "Scene {}; {} frames per look over the head sweep; range and σ over frames {}..{} of each look (the first {} \
         build the map); shard {}; version {}.",
        c.scene,
        c.frames,
        c.warmup,
        c.frames - 1,
        c.warmup,
        s.shard,
        env!("CARGO_PKG_VERSION")
    ));
    r.paragraph(&stages_text(c.perception.labels, c.perception.calibration, "cap grasps"));
    r.paragraph(registration_text(c.perception.upright));
    if let Some(note) = &s.coverage {
        r.paragraph(note);
    }
    r.heading("Cap grasps in physics");
    let rows: Vec<Vec<String>> = s
        .grasps
        .iter()
        .map(|g| {
            vec![
                source_name(&g.source).to_string(),
                format!("{}/{}", g.successes, g.attempts),
                g.paper.clone().unwrap_or_else(|| "-".into()),
                g.failures.iter().map(|(n, c)| format!("{n} {c}")).collect::<Vec<_>>().join(", "),
            ]
        })
        .collect();
    r.table(&["plan from", "ours", "paper", "failure modes"], &rows);
    r.heading("Spread of the engine estimates over each look (mean over placements)");
    let mut rows = Vec::new();
    for m in &s.spread {
        let mut row = vec![m.method.clone(), "range (σ)".into()];
        row.extend(fmt_axes(&m.range_mean, &m.std_mean));
        row.push(format!("{:.2} / {:.2}", m.final_translation_mm, m.final_rotation_deg));
        row.push(format!("{:.2}", m.final_port_mm));
        row.push(m.missing.to_string());
        rows.push(row);
        let mut row = vec![m.method.clone(), "largest range".into()];
        row.extend(m.range_max.iter().map(|v| format!("{v:.2}")));
        row.extend([String::new(), String::new(), String::new()]);
        rows.push(row);
    }
    r.table(
        &[
            "method",
            "",
            "x mm",
            "y mm",
            "z mm",
            "roll °",
            "pitch °",
            "yaw °",
            "final error mm / °",
            "final error at the port mm",
            "frames without estimate",
        ],
        &rows,
    );
    // Figure 7 analogue: the time history of every placement's estimate minus its truth, per axis.
    let names = ["SegICP", "SegICP-DSR"];
    let panels: Vec<HistoryPanel> = (0..6)
        .map(|a| HistoryPanel {
            title: format!("{} − truth", AXES[a]),
            unit: if a < 3 { "mm".into() } else { "°".into() },
            lines: METHODS
                .iter()
                .map(|&m| {
                    s.per_pose
                        .iter()
                        .map(|p| {
                            history(lines, p.trial, m)
                                .iter()
                                .filter_map(|e| {
                                    let v = e.xyz_rpy?;
                                    let d = xyz_rpy_delta(&v, &e.truth_xyz_rpy)[a];
                                    Some((e.frame as f64, if a < 3 { d * 1e3 } else { d.to_degrees() }))
                                })
                                .collect()
                        })
                        .collect()
                })
                .collect(),
        })
        .collect();
    let svg =
        history_svg("engine estimate − truth over each look (one line per placement)", &names, &panels, 3)?;
    std::fs::write(out.join("history.svg"), &svg).context("writing history.svg")?;
    r.svg(&svg, "time history of the estimates (history.svg)");
    // σ per placement (figure 8 style), translation and rotation combined over the axes.
    let cats: Vec<String> = s.per_pose.iter().map(|p| p.trial.to_string()).collect();
    let comb = |sp: &AxisSpread, off: usize| {
        ((sp.std[off].powi(2) + sp.std[off + 1].powi(2) + sp.std[off + 2].powi(2)) / 3.0).sqrt()
    };
    let series_t: Vec<(&str, Vec<f64>)> =
        (0..2).map(|mi| (names[mi], s.per_pose.iter().map(|p| comb(&p.spread[mi].1, 0)).collect())).collect();
    let svg = grouped_bars_svg(
        "translation σ over the look per engine placement",
        "σ mm (RMS over x, y, z)",
        &cats,
        &series_t,
    )?;
    std::fs::write(out.join("sigma_translation.svg"), &svg).context("writing sigma_translation.svg")?;
    r.svg(&svg, "translation σ per placement (sigma_translation.svg)");
    let series_r: Vec<(&str, Vec<f64>)> =
        (0..2).map(|mi| (names[mi], s.per_pose.iter().map(|p| comb(&p.spread[mi].1, 3)).collect())).collect();
    let svg = grouped_bars_svg(
        "rotation σ over the look per engine placement",
        "σ ° (RMS over roll, pitch, yaw)",
        &cats,
        &series_r,
    )?;
    std::fs::write(out.join("sigma_rotation.svg"), &svg).context("writing sigma_rotation.svg")?;
    r.svg(&svg, "rotation σ per placement (sigma_rotation.svg)");
    r.heading("Per placement");
    let rows: Vec<Vec<String>> = s
        .per_pose
        .iter()
        .map(|p| {
            let mut row = vec![p.trial.to_string()];
            for (_, e) in &p.final_error {
                row.push(
                    e.map(|e| format!("{:.2} / {:.2}", e.translation_mm, e.rotation_deg))
                        .unwrap_or_else(|| "none".into()),
                );
            }
            for (_, e) in &p.port_error_mm {
                row.push(e.map(|e| format!("{e:.2}")).unwrap_or_else(|| "none".into()));
            }
            for (mi, _) in METHODS.iter().enumerate() {
                row.push(format!("{:.2} / {:.2}", comb(&p.spread[mi].1, 0), comb(&p.spread[mi].1, 3)));
            }
            for src in SOURCES {
                row.push(match p.grasps.iter().find(|g| g.0 == src) {
                    Some((_, true, _)) => "success".into(),
                    Some((_, false, f)) => format!("fail: {}", f.clone().unwrap_or_default()),
                    None => "-".into(),
                });
            }
            row
        })
        .collect();
    r.table(
        &[
            "placement",
            "SegICP final err mm / °",
            "SegICP-DSR final err mm / °",
            "SegICP at port mm",
            "SegICP-DSR at port mm",
            "SegICP σ mm / °",
            "SegICP-DSR σ mm / °",
            "grasp SegICP",
            "grasp SegICP-DSR",
            "grasp oracle",
        ],
        &rows,
    );
    let sm = &s.stage_ms;
    r.paragraph(&format!(
        "Mean per-frame stage times: render {:.0} ms (simulator), segment {:.0} ms, SegICP {:.0} ms, fuse {:.0} ms, \
         SegICP-DSR {:.0} ms; frame (look wall time / frames) {:.0} ms. {}",
        sm.render,
        sm.segment,
        sm.single,
        sm.fuse,
        sm.fused,
        sm.frame,
        OVERLAP_NOTE
    ));
    r.write(&out.join("report.html"))?;
    Ok(table(s))
}

/// Rebuilds `report.html` and the plots in `out` from the lines (the `dsr merge` hook).
pub fn build_report(out: &Path, manifest: &Manifest, lines: &[String]) -> anyhow::Result<String> {
    let parsed = Line::parse_all(lines)?;
    let summary = summarize(manifest, &parsed)?;
    write_report(out, &summary, &parsed)
}
