//! Experiment 3 of the paper (funnel insertion): seeded random engine placements within reach; at each,
//! several insertions, each planned from the estimate of its own independent look (a new sub-sequence of the
//! head sweep, new sensor noise, a fresh map), for SegICP (the look's last frame alone), SegICP-DSR (the map
//! fused over the look) and the true pose (the oracle ceiling), executed and scored in rapier. Reported:
//! success rates, "successful poses" (placements with at least 4 of 5 insertions in), and the σ of the
//! estimates per placement. Paper: 48/50 (SegICP-DSR) vs 27/50 (SegICP); σ 0.15 mm / 0.03° vs 4.37 mm / 1.42°.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Isometry3;
use perception::registration::{pose_error, Symmetry};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::sensor::PoseRecord;
use scenes::Scene;
use serde::{Deserialize, Serialize};

use crate::pipeline::estimate::Method;
use crate::pipeline::records::mean_std;
use crate::pipeline::trial::funnel_insertion_trial;
use crate::report::HtmlReport;

use super::lines::{
    estimate_line, label_name, line_port_error_mm, method_key, registration_text, source_name, stages_text,
    trial_line, trial_outcome, trial_sources, EstimateLine, Line, Stages, TrialKey, TrialLine, TrialRun,
};
use super::manifest::{write_output, Manifest};
use super::paper;
use super::placement::engine_placements;
use super::plots::{grouped_bars_svg, scatter_svg};
use super::pose_stats::{xyz_rpy, PoseSpread};
use super::setup::{look, session, true_engine, ExperimentPerception, PerceptionConfig, PerceptionOptions};
use super::shard::Shard;

/// Name in manifests and records.
pub const EXPERIMENT: &str = "exp3";
/// The paper's insertions that succeeded, of attempts: SegICP-DSR.
pub const PAPER_DSR_INSERTIONS: (usize, usize) = (paper::EXP3_SEGICP_DSR_INSERTIONS, paper::EXP3_TRIALS);
/// The paper's insertions that succeeded, of attempts: SegICP.
pub const PAPER_SEGICP_INSERTIONS: (usize, usize) = (paper::EXP3_SEGICP_INSERTIONS, paper::EXP3_TRIALS);
/// The paper's pose σ per engine pose (mm, degrees): SegICP-DSR.
pub const PAPER_DSR_SIGMA: (f64, f64) = paper::EXP3_SEGICP_DSR_POSE_STD;
/// The paper's pose σ per engine pose (mm, degrees): SegICP.
pub const PAPER_SEGICP_SIGMA: (f64, f64) = paper::EXP3_SEGICP_POSE_STD;
/// A placement is a "successful pose" with at least this many of its insertions in (the paper: 4 of 5).
pub const SUCCESSFUL_POSE_MIN: usize = 4;

/// What must match across shards of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exp3Config {
    /// Scene (builtin name or path).
    pub scene: String,
    /// Engine placements.
    pub poses: usize,
    /// Insertions (independent looks) per placement and method.
    pub insertions: usize,
    /// Frames in each look.
    pub frames: usize,
    /// Experiment seed.
    pub seed: u64,
    /// Run the physical insertions.
    pub trials: bool,
    /// Perception configuration.
    pub perception: PerceptionConfig,
}

/// One pose source over all placements.
#[derive(Clone, Debug, Serialize)]
pub struct SourceRow {
    /// `segicp`, `segicp-dsr` or `oracle`.
    pub source: String,
    /// Insertions attempted.
    pub attempts: usize,
    /// Insertions that succeeded.
    pub successes: usize,
    /// Placements with at least [`SUCCESSFUL_POSE_MIN`] successes (scaled when fewer insertions ran).
    pub successful_poses: usize,
    /// Placements.
    pub poses: usize,
    /// Mean over placements of the translation σ of the final estimates, mm (none for the oracle).
    pub sigma_translation_mm: Option<f64>,
    /// Mean over placements of the rotation σ, degrees.
    pub sigma_rotation_deg: Option<f64>,
    /// Mean translation error of the final estimates, mm.
    pub error_translation_mm: Option<f64>,
    /// Mean rotation error of the final estimates, degrees.
    pub error_rotation_deg: Option<f64>,
    /// Mean error of the final estimates at the fill port (where the funnel tip goes), mm.
    pub error_port_mm: Option<f64>,
    /// Failure modes and counts.
    pub failures: Vec<(String, usize)>,
    /// The paper's insertions, where reported.
    pub paper_insertions: Option<String>,
    /// The paper's σ (mm / °), where reported.
    pub paper_sigma: Option<String>,
}

/// One placement.
#[derive(Clone, Debug, Serialize)]
pub struct PlacementRow {
    /// Trial index.
    pub trial: usize,
    /// Per method (SegICP, SegICP-DSR): the spread of the final estimates over the looks.
    pub spread: Vec<(String, PoseSpread)>,
    /// Per pose source: successes of attempts.
    pub insertions: Vec<(String, usize, usize)>,
}

/// What `dsr exp3` prints with `--json`, built from the result lines only.
#[derive(Clone, Debug, Serialize)]
pub struct Exp3Summary {
    /// Always `exp3`.
    pub experiment: String,
    /// The configuration.
    pub config: Exp3Config,
    /// The shard these lines are.
    pub shard: Shard,
    /// Placements in these lines.
    pub poses: usize,
    /// What part of the experiment these lines cover (a shard, a full or a partial merge), when not a whole
    /// unsharded run: [`Manifest::coverage_note`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coverage: Option<String>,
    /// Per pose source.
    pub sources: Vec<SourceRow>,
    /// Per placement.
    pub per_pose: Vec<PlacementRow>,
}

/// A finished run.
pub struct Exp3Outcome {
    /// The summary.
    pub summary: Exp3Summary,
    /// The printed table.
    pub table: String,
    /// `report.html`.
    pub report: PathBuf,
    /// Wall time, s.
    pub wall_s: f64,
}

/// The look plan of insertion `j` at a placement: the head-trajectory index it starts at and its noise seed.
fn look_plan(scene_seed: u64, j: usize, head_poses: usize) -> (usize, u64) {
    let mut rng =
        ChaCha8Rng::seed_from_u64(scene_seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(j as u64 + 1)));
    (rng.random_range(0..head_poses.max(1)), rng.random())
}

/// Runs shard `shard` of experiment 3 into `out`.
pub fn run(
    config: &Exp3Config,
    opts: &PerceptionOptions,
    shard: Shard,
    out: &Path,
    progress: bool,
) -> anyhow::Result<Exp3Outcome> {
    let t_start = Instant::now();
    anyhow::ensure!(config.poses > 0, "--poses must be at least 1");
    anyhow::ensure!(config.insertions > 0, "--insertions must be at least 1");
    anyhow::ensure!(config.frames > 0, "--frames must be at least 1");
    super::manifest::ensure_output_dir(out)?;
    let scene = Scene::resolve(&config.scene).with_context(|| format!("loading scene {}", config.scene))?;
    let placements = engine_placements(&scene, config.seed, config.poses)?;
    let keys: Vec<String> = placements.iter().map(|p| p.key()).collect();
    let mut manifest = Manifest::new(EXPERIMENT, config, shard, &keys)?;
    let mut perception = ExperimentPerception::new(&scene, opts, config.perception.fusion.clone())?;
    let (labels, calibration) = (perception.perceiver.labels, perception.perceiver.calibration);
    let mine: Vec<usize> = shard.trials(placements.len()).collect();
    tracing::info!(poses = mine.len(), of = placements.len(), %shard, insertions = config.insertions, frames = config.frames, ?labels, ?calibration, "exp3");
    let per_look = config.frames as u64 + if config.trials { 3 } else { 0 };
    let total = mine.len() as u64 * config.insertions as u64 * per_look;
    let bar = if progress { ProgressBar::new(total) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("exp3 {bar:40} {pos}/{len} frames+insertions {elapsed} eta {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut lines: Vec<Line> = Vec::new();
    for &k in &mine {
        let p = &placements[k];
        let mut sim = session(&scene, p, perception.device_seed)?;
        let t_true = true_engine(&sim.inst)?;
        let truth = xyz_rpy(&t_true);
        let head = sim.head_poses().len();
        for j in 0..config.insertions {
            bar.set_message(format!("{} insertion {j}", p.key()));
            let (start, noise_seed) = look_plan(p.scene_seed, j, head);
            let l = look(&mut sim, &mut perception, start, config.frames, noise_seed, || bar.inc(1))?;
            for e in &l.estimates {
                let last = e.frame + 1 == config.frames;
                lines.push(Line::Estimate(estimate_line(
                    EXPERIMENT,
                    k,
                    j,
                    e,
                    last,
                    &scene.name,
                    config.seed,
                    p.scene_seed,
                    noise_seed,
                    labels,
                    calibration,
                    truth,
                )));
            }
            if config.trials {
                for (source, pose, kind) in trial_sources(l.final_single, l.final_fused, &t_true) {
                    let stages = Stages { labels, calibration, pose: kind, physics: Some("rapier".into()) };
                    let key = TrialKey {
                        experiment: EXPERIMENT,
                        trial: k,
                        look: j,
                        task: "funnel_insertion",
                        source,
                        scene_seed: p.scene_seed,
                        seed: config.seed,
                    };
                    lines.push(Line::Trial(trial_line(&key, stages, pose, &t_true, |pose| {
                        let t = funnel_insertion_trial(&sim.inst, pose, source_name(source))?;
                        Ok(TrialRun {
                            planned: t.planned,
                            success: t.success,
                            failure: t.failure.clone(),
                            sim_s: t.sim_s,
                            wall_s: t.wall_s,
                            detail: serde_json::to_value(&t).unwrap_or(serde_json::Value::Null),
                        })
                    })));
                    bar.inc(1);
                }
            }
            let outcome = |src: &str| trial_outcome(&lines, k, j, src);
            let err = |t: Option<Isometry3<f64>>| {
                t.map(|t| pose_error(&t, &t_true, &Symmetry::None).translation_mm)
            };
            tracing::info!(
                placement = k,
                insertion = j,
                segicp_mm = ?err(l.final_single),
                dsr_mm = ?err(l.final_fused),
                in_segicp = ?outcome("segicp"),
                in_dsr = ?outcome("segicp-dsr"),
                in_oracle = ?outcome("oracle"),
                "exp3 look done"
            );
        }
    }
    bar.finish_and_clear();
    write_output(out, &mut manifest, &lines)?;
    let text: Vec<String> = lines.iter().map(serde_json::to_string).collect::<Result<_, _>>()?;
    let parsed = Line::parse_all(&text)?;
    let summary = summarize(&manifest, &parsed)?;
    let table = write_report(out, &summary, &parsed)?;
    Ok(Exp3Outcome {
        summary,
        table,
        report: out.join("report.html"),
        wall_s: t_start.elapsed().as_secs_f64(),
    })
}

const METHODS: [Method; 2] = [Method::SegIcp, Method::SegIcpDsr];
const SOURCES: [&str; 3] = ["segicp", "segicp-dsr", "oracle"];

/// The final estimates of each look of placement `trial` by `method` (`T_world_engine`, look order).
fn finals(lines: &[Line], trial: usize, method: Method) -> Vec<(&EstimateLine, Option<Isometry3<f64>>)> {
    let mut v: Vec<&EstimateLine> = lines
        .iter()
        .filter_map(|l| match l {
            Line::Estimate(e) if e.trial == trial && e.method == method && e.final_estimate => Some(e),
            _ => None,
        })
        .collect();
    v.sort_by_key(|e| e.look);
    v.into_iter().map(|e| (e, e.estimate.as_ref().and_then(PoseRecord::to_isometry))).collect()
}

/// The summary of experiment-3 lines.
pub fn summarize(manifest: &Manifest, lines: &[Line]) -> anyhow::Result<Exp3Summary> {
    let config: Exp3Config = serde_json::from_value(manifest.config.clone())
        .context("manifest.json: not an exp3 configuration")?;
    let mut trials: Vec<usize> = lines
        .iter()
        .map(|l| match l {
            Line::Estimate(e) => e.trial,
            Line::Trial(t) => t.trial,
        })
        .collect();
    trials.sort_unstable();
    trials.dedup();
    let per_pose: Vec<PlacementRow> = trials
        .iter()
        .map(|&k| {
            let spread = METHODS
                .iter()
                .map(|&m| {
                    let poses: Vec<Isometry3<f64>> =
                        finals(lines, k, m).into_iter().filter_map(|(_, t)| t).collect();
                    (m.name().to_string(), PoseSpread::of(&poses))
                })
                .collect();
            let insertions = SOURCES
                .iter()
                .map(|&s| {
                    let ts: Vec<&TrialLine> = lines
                        .iter()
                        .filter_map(|l| match l {
                            Line::Trial(t) if t.trial == k && t.pose_source == s => Some(t),
                            _ => None,
                        })
                        .collect();
                    (s.to_string(), ts.iter().filter(|t| t.success).count(), ts.len())
                })
                .collect();
            PlacementRow { trial: k, spread, insertions }
        })
        .collect();
    let sources = SOURCES
        .iter()
        .enumerate()
        .map(|(si, &s)| {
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
            // With fewer insertions than the paper's 5, "successful" keeps the paper's 4-of-5 ratio.
            let need = (SUCCESSFUL_POSE_MIN * config.insertions).div_ceil(5).max(1);
            let successful_poses =
                per_pose.iter().filter(|p| p.insertions[si].2 > 0 && p.insertions[si].1 >= need).count();
            let method = METHODS.iter().find(|m| method_key(**m) == s).copied();
            let (sig_t, sig_r, err_t, err_r, err_p) = match method {
                Some(m) => {
                    let mi = METHODS.iter().position(|x| *x == m).unwrap_or(0);
                    let sp: Vec<&PoseSpread> =
                        per_pose.iter().map(|p| &p.spread[mi].1).filter(|s| s.n >= 2).collect();
                    let errs: Vec<_> = trials
                        .iter()
                        .flat_map(|&k| finals(lines, k, m))
                        .filter_map(|(e, _)| e.error)
                        .collect();
                    let ports: Vec<f64> = trials
                        .iter()
                        .flat_map(|&k| finals(lines, k, m))
                        .filter_map(|(e, _)| line_port_error_mm(e))
                        .collect();
                    let some = |v: f64| v.is_finite().then_some(v);
                    (
                        some(mean_std(&sp.iter().map(|s| s.translation_mm).collect::<Vec<_>>()).0),
                        some(mean_std(&sp.iter().map(|s| s.rotation_deg).collect::<Vec<_>>()).0),
                        some(mean_std(&errs.iter().map(|e| e.translation_mm).collect::<Vec<_>>()).0),
                        some(mean_std(&errs.iter().map(|e| e.rotation_deg).collect::<Vec<_>>()).0),
                        some(mean_std(&ports).0),
                    )
                }
                None => (None, None, None, None, None),
            };
            let (pi, ps) = match s {
                "segicp-dsr" => (Some(PAPER_DSR_INSERTIONS), Some(PAPER_DSR_SIGMA)),
                "segicp" => (Some(PAPER_SEGICP_INSERTIONS), Some(PAPER_SEGICP_SIGMA)),
                _ => (None, None),
            };
            SourceRow {
                source: s.into(),
                attempts: ts.len(),
                successes: ts.iter().filter(|t| t.success).count(),
                successful_poses,
                poses: per_pose.len(),
                sigma_translation_mm: sig_t,
                sigma_rotation_deg: sig_r,
                error_translation_mm: err_t,
                error_rotation_deg: err_r,
                error_port_mm: err_p,
                failures,
                paper_insertions: pi.map(|(a, b)| format!("{a}/{b}")),
                paper_sigma: ps.map(|(a, b)| format!("{a:.2} / {b:.2}")),
            }
        })
        .collect();
    Ok(Exp3Summary {
        experiment: EXPERIMENT.into(),
        coverage: manifest.coverage_note(),
        config,
        shard: manifest.shard,
        poses: trials.len(),
        sources,
        per_pose,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into())
}

/// The printed table of a summary.
pub fn table(s: &Exp3Summary) -> String {
    let c = &s.config;
    let mut t = format!(
        "exp3 funnel insertion: {} engine placements (shard {}) x {} insertions, each from its own {}-frame look; \
         scene {}, seed {}; labels {}, calibration {}, physics rapier\n",
        s.poses,
        s.shard,
        c.insertions,
        c.frames,
        c.scene,
        c.seed,
        label_name(c.perception.labels),
        c.perception.calibration.name()
    );
    t += &format!(
        "{:<20} {:>10} {:>8} {:>10} {:>16} {:>16} {:>16} {:>8}  failures\n",
        "insertion from",
        "ours",
        "paper",
        "good poses",
        "σ mm / ° (ours)",
        "σ mm / ° (paper)",
        "error mm / °",
        "port mm"
    );
    for r in &s.sources {
        let f: Vec<String> = r.failures.iter().map(|(n, c)| format!("{n} {c}")).collect();
        t += &format!(
            "{:<20} {:>10} {:>8} {:>10} {:>16} {:>16} {:>16} {:>8}  {}\n",
            source_name(&r.source),
            format!("{}/{}", r.successes, r.attempts),
            r.paper_insertions.clone().unwrap_or_else(|| "-".into()),
            format!("{}/{}", r.successful_poses, r.poses),
            format!("{} / {}", opt(r.sigma_translation_mm), opt(r.sigma_rotation_deg)),
            r.paper_sigma.clone().unwrap_or_else(|| "-".into()),
            format!("{} / {}", opt(r.error_translation_mm), opt(r.error_rotation_deg)),
            opt(r.error_port_mm),
            f.join(", ")
        );
    }
    if let Some(note) = &s.coverage {
        t += note;
        t += "\n";
    }
    t
}

fn write_report(out: &Path, s: &Exp3Summary, lines: &[Line]) -> anyhow::Result<String> {
    let c = &s.config;
    let mut r = HtmlReport::new(&format!(
        "Experiment 3: funnel insertion ({} engine placements x {} insertions, seed {})",
        s.poses, c.insertions, c.seed
    ));
    r.paragraph(&format!(
        "Scene {}; each insertion plans from the estimate of its own look: {} frames of the head sweep from a seeded \
         start, new sensor noise, a fresh map. SegICP uses the look's last frame alone, SegICP-DSR the map fused over \
         the look. A successful pose has at least {} of {} insertions in (the paper's 4 of 5, scaled). σ per placement: √(mean per-axis variance) \
         of the looks' final estimates (translation), and of their rotation vectors about the mean rotation. Shard {}; \
         version {}.",
        c.scene,
        c.frames,
        (SUCCESSFUL_POSE_MIN * c.insertions).div_ceil(5).max(1),
        c.insertions,
        s.shard,
        env!("CARGO_PKG_VERSION")
    ));
    r.paragraph(&stages_text(c.perception.labels, c.perception.calibration, "funnel insertions"));
    r.paragraph(registration_text(c.perception.upright));
    if let Some(note) = &s.coverage {
        r.paragraph(note);
    }
    r.heading("Funnel insertions in physics");
    let rows: Vec<Vec<String>> = s
        .sources
        .iter()
        .map(|x| {
            vec![
                source_name(&x.source).to_string(),
                format!("{}/{}", x.successes, x.attempts),
                x.paper_insertions.clone().unwrap_or_else(|| "-".into()),
                format!("{}/{}", x.successful_poses, x.poses),
                format!("{} / {}", opt(x.sigma_translation_mm), opt(x.sigma_rotation_deg)),
                x.paper_sigma.clone().unwrap_or_else(|| "-".into()),
                format!("{} / {}", opt(x.error_translation_mm), opt(x.error_rotation_deg)),
                opt(x.error_port_mm),
                x.failures.iter().map(|(n, c)| format!("{n} {c}")).collect::<Vec<_>>().join(", "),
            ]
        })
        .collect();
    r.table(
        &[
            "insertion from",
            "ours",
            "paper",
            "successful poses",
            "σ mm / °",
            "paper σ mm / °",
            "mean error mm / °",
            "mean error at the port mm",
            "failure modes",
        ],
        &rows,
    );
    let names = ["SegICP", "SegICP-DSR"];
    // Figure 8 analogue: every look's final estimate minus the truth, x-y in mm.
    let series: Vec<(&str, Vec<(f64, f64)>)> = METHODS
        .iter()
        .enumerate()
        .map(|(mi, &m)| {
            let pts = s
                .per_pose
                .iter()
                .flat_map(|p| finals(lines, p.trial, m))
                .filter_map(|(e, _)| {
                    let v = e.xyz_rpy?;
                    Some(((v[0] - e.truth_xyz_rpy[0]) * 1e3, (v[1] - e.truth_xyz_rpy[1]) * 1e3))
                })
                .collect();
            (names[mi], pts)
        })
        .collect();
    let svg = scatter_svg("final estimate − truth, every look and placement", "x mm", "y mm", &series)?;
    std::fs::write(out.join("scatter_xy.svg"), &svg).context("writing scatter_xy.svg")?;
    r.svg(&svg, "estimate scatter in x-y (scatter_xy.svg)");
    let cats: Vec<String> = s.per_pose.iter().map(|p| p.trial.to_string()).collect();
    let t_series: Vec<(&str, Vec<f64>)> = (0..2)
        .map(|mi| (names[mi], s.per_pose.iter().map(|p| p.spread[mi].1.translation_mm).collect()))
        .collect();
    let svg =
        grouped_bars_svg("translation σ of the estimates per engine placement", "σ mm", &cats, &t_series)?;
    std::fs::write(out.join("sigma_translation.svg"), &svg).context("writing sigma_translation.svg")?;
    r.svg(&svg, "translation σ per placement (sigma_translation.svg)");
    let r_series: Vec<(&str, Vec<f64>)> = (0..2)
        .map(|mi| (names[mi], s.per_pose.iter().map(|p| p.spread[mi].1.rotation_deg).collect()))
        .collect();
    let svg = grouped_bars_svg("rotation σ of the estimates per engine placement", "σ °", &cats, &r_series)?;
    std::fs::write(out.join("sigma_rotation.svg"), &svg).context("writing sigma_rotation.svg")?;
    r.svg(&svg, "rotation σ per placement (sigma_rotation.svg)");
    let ok_series: Vec<(&str, Vec<f64>)> = SOURCES
        .iter()
        .enumerate()
        .map(|(si, &src)| (source_name(src), s.per_pose.iter().map(|p| p.insertions[si].1 as f64).collect()))
        .collect();
    let svg =
        grouped_bars_svg("successful insertions per engine placement", "insertions in", &cats, &ok_series)?;
    std::fs::write(out.join("insertions.svg"), &svg).context("writing insertions.svg")?;
    r.svg(&svg, "insertions per placement (insertions.svg)");
    r.heading("Per placement");
    let rows: Vec<Vec<String>> = s
        .per_pose
        .iter()
        .map(|p| {
            let mut row = vec![p.trial.to_string()];
            for (_, sp) in &p.spread {
                row.push(format!("{:.2} / {:.3}", sp.translation_mm, sp.rotation_deg));
            }
            for (_, ok, n) in &p.insertions {
                row.push(format!("{ok}/{n}"));
            }
            row
        })
        .collect();
    r.table(
        &[
            "placement",
            "SegICP σ mm / °",
            "SegICP-DSR σ mm / °",
            "in: SegICP",
            "in: SegICP-DSR",
            "in: oracle",
        ],
        &rows,
    );
    r.write(&out.join("report.html"))?;
    Ok(table(s))
}

/// Rebuilds `report.html` and the plots in `out` from the lines (the `dsr merge` hook).
pub fn build_report(out: &Path, manifest: &Manifest, lines: &[String]) -> anyhow::Result<String> {
    let parsed = Line::parse_all(lines)?;
    let summary = summarize(manifest, &parsed)?;
    write_report(out, &summary, &parsed)
}
