//! The SegICP estimator: crop -> candidates -> coarse ICP -> refine the best at their own view -> select.

use super::pose_error::pose_error;
use super::{
    EstimateDiagnostics, ObjectModel, PoseEstimate, PoseSource, RegistrationError, SelectionMetric,
    StageTimings, Symmetry,
};
use crate::candidates::{look_at_rotation, Candidate};
use crate::cloud::{remove_statistical_outliers, voxel_downsample, OutlierParams, PointCloud, Viewpoint};
use crate::icp::{evaluate, icp_schedule, IcpMethod, IcpParams, IcpTarget, RobustKernel};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Pruning of candidates around the previous estimate (the paper reports a 2-3x speed-up).
///
/// With a previous estimate the estimator first refines that pose alone (render at it, fine ICP, selection
/// metric). When it scores at least [`PruneParams::accept_score`] (or, for an estimated previous pose,
/// [`PruneParams::accept_ratio`] of its own score), it is returned without registering any candidate: the
/// warm-start early exit. Otherwise only candidates near the previous pose are registered (the paper's pruning),
/// and the full set when none is near.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PruneParams {
    /// Prune at all when a previous estimate is given.
    pub enabled: bool,
    /// Skip a candidate whose initial orientation is more than this from the previous estimate's, degrees
    /// (θ = acos(2⟨q1,q2⟩² − 1), symmetry-aware).
    pub max_rotation_deg: f64,
    /// Skip a candidate whose initial position is more than this from the previous estimate's, metres. When no
    /// candidate passes both gates the full set is used (the object moved).
    pub max_translation_m: f64,
    /// Hypotheses refined from the coarse stage when pruning, besides the previous estimate itself.
    pub refine_count: usize,
    /// Accept the refined previous estimate without trying candidates when its selection score
    /// (model x scene inlier fraction at τ) is at least this. Above 1 disables the early exit.
    pub accept_score: f64,
    /// ... or when the previous estimate was itself estimated (not an oracle) and the refined score is at least
    /// this fraction of its score (tracking an object that is partly occluded, whose score stays below
    /// `accept_score` in every frame), with a floor of `accept_floor`.
    pub accept_ratio: f64,
    /// Lowest score the relative test accepts.
    pub accept_floor: f64,
    /// Refine the previous estimate with the last fine ICP stage only (it starts next to the optimum, so the
    /// wide first stages only repeat work); false runs every fine stage, as for a coarse hypothesis.
    pub warm_last_stage_only: bool,
}

impl Default for PruneParams {
    /// Enabled, 40°, 0.10 m, refine 1 coarse hypothesis besides the previous estimate; early exit at a score of
    /// 0.85, or 97 % of an estimated previous score (not below 0.5); the previous estimate refined with the last
    /// fine stage only.
    fn default() -> Self {
        Self {
            enabled: true,
            max_rotation_deg: 40.0,
            max_translation_m: 0.10,
            refine_count: 1,
            accept_score: 0.85,
            accept_ratio: 0.97,
            accept_floor: 0.5,
            warm_last_stage_only: true,
        }
    }
}

impl PruneParams {
    /// True when a refined previous estimate with `score` is accepted as it is (see the fields).
    pub fn accepts(&self, score: f64, previous: &PoseEstimate) -> bool {
        score >= self.accept_score
            || (previous.source == PoseSource::Estimated
                && score >= self.accept_floor
                && score >= self.accept_ratio * previous.metric.score)
    }
}

/// Parameters of [`SegIcp`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegIcpParams {
    /// A crop with fewer points is an error. Default 50.
    pub min_crop_points: usize,
    /// Statistical outlier removal on the crop before anything else (`None` to skip). Default: None (robust
    /// weights already discount stray points, and removal costs ~2 ms per 10k points).
    pub outliers: Option<OutlierParams>,
    /// Voxel size of the crop for the coarse stage, metres. Default 0.01.
    pub coarse_voxel_m: f64,
    /// At most this many crop points in the coarse stage (an even stride over the voxel centres). Default 300.
    pub coarse_max_points: usize,
    /// Coarse ICP stages, run from the kept candidates' initial poses against their coarse clouds. The first
    /// stage runs for every kept candidate; the rest only for the best `coarse_keep` after it.
    pub coarse: Vec<IcpParams>,
    /// Candidates carried past the first coarse stage. Default 8.
    pub coarse_keep: usize,
    /// Gate for ranking coarse results (scene-to-model x model-to-scene inlier fractions), metres. Default 0.01.
    pub coarse_tau_m: f64,
    /// Best coarse hypotheses (distinct poses) refined, at most. Default 2.
    pub refine_count: usize,
    /// A coarse hypothesis other than the best is refined only when its coarse score is at least this fraction
    /// of the best one's. Default 0.85.
    pub refine_score_ratio: f64,
    /// Voxel size of the crop for the fine stage and the selection metric, metres. Default 0.004.
    pub fine_voxel_m: f64,
    /// At most this many crop points in the fine stage (an even stride over the voxel centres). Default 2500.
    pub fine_max_points: usize,
    /// Render-then-ICP rounds per refined hypothesis: each renders the model from the viewpoint at the current
    /// pose (so its visible side matches the crop's) and runs ICP; the first round runs every `fine` stage,
    /// later rounds only the last, and only while the previous round moved the pose by more than
    /// `rerender_m` or `rerender_deg`. Default 2.
    pub fine_rounds: usize,
    /// Point spacing of the renders at each hypothesis (the fine ICP target and the selection metric's model
    /// points), metres. Default 0.003.
    pub refine_spacing_m: f64,
    /// Re-render threshold on translation, metres. Default 0.002.
    pub rerender_m: f64,
    /// Re-render threshold on rotation, degrees. Default 1.0.
    pub rerender_deg: f64,
    /// Fine ICP stages.
    pub fine: Vec<IcpParams>,
    /// Selection gate τ, metres. Default 0.005.
    pub tau_m: f64,
    /// Pruning around the previous estimate.
    pub prune: PruneParams,
    /// Judge hypotheses only by the model points the sensor could have seen: when the crop's viewpoint carries
    /// its field of view, model points outside the images (by `view_margin_px`) or the depth range are left
    /// out of the fine ICP target and of the selection metric, and coarse hypotheses are ranked likewise.
    /// Without it an object cut by the image edge loses score for the part outside the image, and a wrong pose
    /// that squeezes the model into the visible part can win (e.g. the bottle turned 90° so its narrow side
    /// fits the visible part of its wide side). See `view_min_fraction` for the other side of this. Default:
    /// on, margin 2 px.
    #[serde(default = "default_view_margin")]
    pub view_margin_px: Option<f64>,
    /// With the field of view applied, the model inlier fraction's denominator is at least this fraction of
    /// all the hypothesis' model points: a pose may leave part of the model outside the images unjudged, but
    /// cannot win by hiding most of it there, where nothing contradicts it (a partly occluded funnel at the
    /// image edge otherwise drifted out of view). 0 judges by the visible part alone. Default 0.5.
    #[serde(default = "default_view_min_fraction")]
    pub view_min_fraction: f64,
}

fn default_view_min_fraction() -> f64 {
    0.5
}

fn default_view_margin() -> Option<f64> {
    Some(2.0)
}

impl Default for SegIcpParams {
    fn default() -> Self {
        let p2pl = IcpParams {
            method: IcpMethod::PointToPlane,
            min_fraction_change: 1e-4,
            min_rmse_change_m: 1e-6,
            min_step_m: 1e-5,
            min_step_rad: 1e-5,
            ..IcpParams::default()
        };
        Self {
            min_crop_points: 50,
            outliers: None,
            coarse_voxel_m: 0.01,
            coarse_max_points: 300,
            coarse: vec![
                IcpParams {
                    max_correspondence_m: 0.05,
                    max_iterations: 8,
                    robust: RobustKernel::Huber { k_m: 0.01 },
                    approximate_nearest: true,
                    ..p2pl
                },
                IcpParams {
                    max_correspondence_m: 0.02,
                    max_iterations: 8,
                    robust: RobustKernel::Huber { k_m: 0.005 },
                    ..p2pl
                },
            ],
            coarse_keep: 8,
            coarse_tau_m: 0.01,
            refine_count: 2,
            refine_score_ratio: 0.85,
            fine_voxel_m: 0.004,
            fine_max_points: 2500,
            fine_rounds: 2,
            refine_spacing_m: 0.003,
            rerender_m: 0.002,
            rerender_deg: 1.0,
            fine: vec![
                IcpParams {
                    max_correspondence_m: 0.015,
                    max_iterations: 8,
                    robust: RobustKernel::Huber { k_m: 0.004 },
                    ..p2pl
                },
                IcpParams {
                    max_correspondence_m: 0.008,
                    max_iterations: 15,
                    robust: RobustKernel::Tukey { c_m: 0.008 },
                    ..p2pl
                },
            ],
            tau_m: 0.005,
            prune: PruneParams::default(),
            view_margin_px: default_view_margin(),
            view_min_fraction: default_view_min_fraction(),
        }
    }
}

/// One pose hypothesis.
#[derive(Clone, Copy, Debug)]
struct Hypothesis {
    candidate: Option<usize>,
    t_cloud_object: Isometry3<f64>,
    score: f64,
    iterations: usize,
}

/// A refined hypothesis.
#[derive(Clone, Copy, Debug)]
struct Refined {
    hyp: Hypothesis,
    metric: SelectionMetric,
    icp_inlier_fraction: f64,
    icp_inlier_rmse_m: f64,
}

/// SegICP single-object pose estimation on a labelled crop.
#[derive(Clone, Debug, Default)]
pub struct SegIcp {
    /// Parameters.
    pub params: SegIcpParams,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl SegIcp {
    /// An estimator with `params`.
    pub fn new(params: SegIcpParams) -> Self {
        Self { params }
    }

    /// Estimates the pose of `object` from `crop` (its points only, in one frame, with the viewpoint they were
    /// seen from). With `previous` (an estimate in the same frame), candidates far from it are pruned and it is
    /// refined as one more hypothesis. The result's `t_cloud_object` is in the crop's frame.
    pub fn estimate(
        &self,
        crop: &PointCloud,
        object: &ObjectModel,
        previous: Option<&PoseEstimate>,
    ) -> Result<PoseEstimate, RegistrationError> {
        // Run the whole estimate on a pool thread (`rayon::scope` from outside the pool hands its closure to a
        // worker and parks the caller). Run on the caller, its sequential parts competed with the pool's
        // workers spinning for work after each parallel stage: on a loaded 2-core machine that made the warm
        // start's single refinement 3-5x slower than the same work inside the pool.
        rayon::scope(|_| self.estimate_in_pool(crop, object, previous, None))
    }

    /// As [`SegIcp::estimate`], for an object known to rest upright on a level support (a table): `up_cloud`
    /// is gravity's up in the crop's frame (from the robot's kinematics, not from the object) and the object's
    /// +z, its up when it rests, is held along it. Every hypothesis starts upright (each candidate's pose turned
    /// so; the previous estimate likewise) and every ICP stage solves 4 DoF (rotation about `up_cloud` and
    /// translation), so a partial view cannot tip the model over to fit it. The selection is unchanged.
    pub fn estimate_upright(
        &self,
        crop: &PointCloud,
        object: &ObjectModel,
        previous: Option<&PoseEstimate>,
        up_cloud: &Unit<Vector3<f64>>,
    ) -> Result<PoseEstimate, RegistrationError> {
        if !up_cloud.iter().all(|c| c.is_finite()) {
            return Err(RegistrationError::InvalidParameter {
                name: "up_cloud",
                value: up_cloud.norm(),
                why: "gravity's up must be a finite unit vector",
            });
        }
        rayon::scope(|_| self.estimate_in_pool(crop, object, previous, Some(*up_cloud)))
    }

    fn estimate_in_pool(
        &self,
        crop: &PointCloud,
        object: &ObjectModel,
        previous: Option<&PoseEstimate>,
        up: Option<Unit<Vector3<f64>>>,
    ) -> Result<PoseEstimate, RegistrationError> {
        let t_all = Instant::now();
        let p = &self.params;
        // Upright: every stage turns about gravity's up only (the ICP source is the crop, so the axis is given
        // in the crop's frame).
        let axis = up.map(|u| u.into_inner());
        let coarse_stages: Vec<IcpParams> = p.coarse.iter().map(|s| s.with_rotation_axis(axis)).collect();
        let fine_stages: Vec<IcpParams> = p.fine.iter().map(|s| s.with_rotation_axis(axis)).collect();
        let upright = |t: Isometry3<f64>, pivot: &Point3<f64>| match &up {
            Some(u) => turned_upright(&t, u, pivot),
            None => t,
        };
        let name = || object.name.clone();
        if crop.is_empty() {
            return Err(RegistrationError::EmptyCrop { object: name() });
        }
        crop.validate().map_err(|source| RegistrationError::BadCrop { object: name(), source })?;
        if crop.len() < p.min_crop_points {
            return Err(RegistrationError::TooFewPoints {
                object: name(),
                points: crop.len(),
                min: p.min_crop_points,
            });
        }
        let icp_err = |source| RegistrationError::Icp { object: name(), source };
        let cloud_err = |source| RegistrationError::BadCrop { object: name(), source };
        let mut diag = EstimateDiagnostics { crop_points: crop.len(), ..Default::default() };

        // Preprocess.
        let t0 = Instant::now();
        let kept;
        let crop = match &p.outliers {
            Some(op) => {
                kept = remove_statistical_outliers(crop, op).map_err(cloud_err)?.0;
                &kept
            }
            None => crop,
        };
        diag.crop_points_kept = crop.len();
        let fine_all = voxel_downsample(crop, p.fine_voxel_m).map_err(cloud_err)?.points;
        // The selection metric looks up model points in every fine voxel centre; ICP uses a capped subset.
        let fine_scene = IcpTarget::new(fine_all.clone(), None).map_err(icp_err)?;
        let fine_src = stride_cap(fine_all, p.fine_max_points);
        diag.fine_points = fine_src.len();
        let viewpoint = crop.viewpoint;
        let mut preprocess_ms = ms(t0);

        // Warm start: the previous estimate refined alone, returned at once when it scores well.
        let prune = previous.filter(|_| p.prune.enabled);
        let mut times = RefineTimes::default();
        let mut warm: Option<Refined> = None;
        let mut warm_ms = 0.0;
        if let Some(prev) = prune {
            let t0 = Instant::now();
            let h = Hypothesis {
                candidate: None,
                t_cloud_object: upright(prev.t_cloud_object, &Point3::origin()),
                score: 0.0,
                iterations: 0,
            };
            let stages = if p.prune.warm_last_stage_only {
                &fine_stages[fine_stages.len().saturating_sub(1)..]
            } else {
                &fine_stages[..]
            };
            let (r, t) =
                self.refine(&h, object, &fine_src, &fine_scene, &viewpoint, stages).map_err(icp_err)?;
            times.add(&t);
            warm_ms = ms(t0);
            if let Some(r) = r {
                if p.prune.accepts(r.metric.score, prev) {
                    diag.warm_accepted = true;
                    diag.candidates_total = object.candidates().len();
                    diag.candidates_pruned = diag.candidates_total;
                    diag.hypotheses_refined = 1;
                    let timings = StageTimings {
                        preprocess_ms,
                        refine_ms: warm_ms,
                        render_ms: times.render_ms,
                        fine_icp_ms: times.icp_ms,
                        selection_ms: times.selection_ms,
                        total_ms: ms(t_all),
                        ..Default::default()
                    };
                    return Ok(finish(object, &r, 0.0, diag, timings));
                }
                warm = Some(r);
            }
        }

        // The coarse copy of the crop (not needed by the early exit).
        let t0 = Instant::now();
        let coarse_src = stride_cap(
            voxel_downsample(crop, p.coarse_voxel_m).map_err(cloud_err)?.points,
            p.coarse_max_points,
        );
        diag.coarse_points = coarse_src.len();
        let coarse_scene = IcpTarget::new(coarse_src.clone(), None).map_err(icp_err)?;
        let centroid = crop.centroid().ok_or_else(|| RegistrationError::EmptyCrop { object: name() })?;
        preprocess_ms += ms(t0);

        // Initial poses and pruning.
        let t0 = Instant::now();
        let cands = &object.candidates().candidates;
        diag.candidates_total = cands.len();
        let inits: Vec<Isometry3<f64>> = cands
            .iter()
            .map(|c| upright(initial_pose(c, &centroid, &viewpoint), &c.centroid_object))
            .collect();
        let mut chosen: Vec<usize> = (0..cands.len()).collect();
        let mut refine_count = p.refine_count;
        if let Some(prev) = prune {
            let near: Vec<usize> = chosen
                .iter()
                .copied()
                .filter(|&i| {
                    let e = pose_error(&inits[i], &prev.t_cloud_object, &object.symmetry);
                    e.rotation_deg <= p.prune.max_rotation_deg
                        && e.translation_mm * 1e-3 <= p.prune.max_translation_m
                })
                .collect();
            if near.is_empty() {
                diag.prune_fallback = true;
            } else {
                diag.candidates_pruned = chosen.len() - near.len();
                chosen = near;
                refine_count = p.prune.refine_count;
            }
        }
        diag.candidates_tried = chosen.len();
        let init_ms = ms(t0);

        // Coarse ICP over the kept candidates, in parallel.
        let t0 = Instant::now();
        let coarse_tau = p.coarse_tau_m;
        let run = |h: &Hypothesis, stages: &[IcpParams]| -> Result<Hypothesis, crate::icp::IcpError> {
            let Some(i) = h.candidate else { return Ok(*h) };
            let c = &cands[i];
            let r = icp_schedule(&coarse_src, &c.coarse, &h.t_cloud_object.inverse(), stages)?;
            let t_cloud_object = r.t_target_source.inverse();
            let scene_frac = evaluate(&coarse_src, &c.coarse, &r.t_target_source, coarse_tau).inlier_fraction;
            let all = c.coarse.points();
            let model_points = in_view(all, &t_cloud_object, &viewpoint, p.view_margin_px);
            let model = evaluate(&model_points, &coarse_scene, &t_cloud_object, coarse_tau);
            let model_frac = view_fraction(model.inliers, model_points.len(), all.len(), p.view_min_fraction);
            Ok(Hypothesis {
                candidate: Some(i),
                t_cloud_object,
                score: scene_frac * model_frac,
                iterations: h.iterations + r.iterations,
            })
        };
        let by_score =
            |a: &Hypothesis, b: &Hypothesis| b.score.total_cmp(&a.score).then(a.candidate.cmp(&b.candidate));
        let starts: Vec<Hypothesis> = chosen
            .iter()
            .map(|&i| Hypothesis { candidate: Some(i), t_cloud_object: inits[i], score: 0.0, iterations: 0 })
            .collect();
        let (first, rest) = coarse_stages.split_first().ok_or(RegistrationError::InvalidParameter {
            name: "coarse",
            value: 0.0,
            why: "need at least one coarse ICP stage",
        })?;
        let mut hyps: Vec<Hypothesis> = starts
            .par_iter()
            .map(|h| run(h, std::slice::from_ref(first)))
            .collect::<Result<_, _>>()
            .map_err(icp_err)?;
        if !rest.is_empty() {
            hyps.sort_by(by_score);
            hyps.truncate(p.coarse_keep.max(1));
            hyps = hyps.par_iter().map(|h| run(h, rest)).collect::<Result<_, _>>().map_err(icp_err)?;
        }
        hyps.sort_by(by_score);
        // The refined previous estimate (when there is one) counts as already chosen: coarse hypotheses at
        // the same pose are not refined again.
        let mut refine: Vec<Hypothesis> = Vec::new();
        let seeds: Vec<Hypothesis> = warm.iter().map(|w| w.hyp).collect();
        let best_score = hyps.first().map_or(0.0, |h| h.score);
        for (k, h) in hyps.iter().enumerate() {
            if refine.len() >= refine_count.max(1) || (k > 0 && h.score < p.refine_score_ratio * best_score) {
                break;
            }
            let distinct = refine.iter().chain(&seeds).all(|o| {
                let e = pose_error(&h.t_cloud_object, &o.t_cloud_object, &object.symmetry);
                e.translation_mm > 10.0 || e.rotation_deg > 5.0
            });
            if distinct {
                refine.push(*h);
            }
        }
        let coarse_ms = ms(t0);

        // Refine each hypothesis at its own view, then select.
        let t0 = Instant::now();
        let mut refined: Vec<Refined> = Vec::with_capacity(refine.len() + 1);
        for (r, t) in refine
            .par_iter()
            .map(|h| self.refine(h, object, &fine_src, &fine_scene, &viewpoint, &fine_stages))
            .collect::<Result<Vec<_>, _>>()
            .map_err(icp_err)?
        {
            times.add(&t);
            refined.extend(r);
        }
        refined.extend(warm);
        diag.hypotheses_refined = refined.len();
        let mut order: Vec<&Refined> = refined.iter().collect();
        order.sort_by(|a, b| {
            b.metric
                .score
                .total_cmp(&a.metric.score)
                .then(a.metric.model_inlier_rmse_m.total_cmp(&b.metric.model_inlier_rmse_m))
        });
        let best = *order.first().ok_or_else(|| RegistrationError::NoHypothesis { object: name() })?;
        let runner_up = order.get(1).map_or(0.0, |r| r.metric.score);
        let refine_ms = warm_ms + ms(t0);
        let timings = StageTimings {
            preprocess_ms,
            init_ms,
            coarse_ms,
            refine_ms,
            render_ms: times.render_ms,
            fine_icp_ms: times.icp_ms,
            selection_ms: times.selection_ms,
            total_ms: ms(t_all),
        };
        Ok(finish(object, best, runner_up, diag, timings))
    }

    /// Render-at-pose + fine ICP rounds, then the selection metric. `None` when the model is not visible. The
    /// first round runs `first_stages` (the fine stages, or their last), later rounds the last of them.
    fn refine(
        &self,
        h: &Hypothesis,
        object: &ObjectModel,
        fine_src: &[Point3<f64>],
        fine_scene: &IcpTarget,
        viewpoint: &Viewpoint,
        first_stages: &[IcpParams],
    ) -> Result<(Option<Refined>, RefineTimes), crate::icp::IcpError> {
        let p = &self.params;
        let mut times = RefineTimes::default();
        let mut t = h.t_cloud_object;
        let mut iterations = h.iterations;
        let mut last = None;
        let mut rendered = 0;
        for round in 0..p.fine_rounds.max(1) {
            let stages =
                if round == 0 { first_stages } else { &first_stages[first_stages.len().saturating_sub(1)..] };
            let t0 = Instant::now();
            let mut surface = object.render_from(&t, viewpoint, p.refine_spacing_m);
            rendered = surface.points.len();
            if let Some(keep) = p.view_margin_px.and_then(|m| view_mask(&surface.points, &t, viewpoint, m)) {
                let (points, normals) = surface
                    .points
                    .iter()
                    .zip(&surface.normals)
                    .zip(&keep)
                    .filter(|(_, &k)| k)
                    .map(|(pn, _)| pn)
                    .unzip();
                (surface.points, surface.normals) = (points, normals);
            }
            times.render_ms += ms(t0);
            if surface.points.len() < 10 {
                return Ok((None, times));
            }
            let t0 = Instant::now();
            let target = IcpTarget::new(surface.points, Some(surface.normals))?;
            let r = icp_schedule(fine_src, &target, &t.inverse(), stages)?;
            times.icp_ms += ms(t0);
            let moved = pose_error(&r.t_target_source.inverse(), &t, &Symmetry::None);
            t = r.t_target_source.inverse();
            iterations += r.iterations;
            last = Some((target, r));
            if moved.translation_mm * 1e-3 < p.rerender_m && moved.rotation_deg < p.rerender_deg {
                break;
            }
        }
        let Some((target, r)) = last else { return Ok((None, times)) };
        let t0 = Instant::now();
        let model = evaluate(target.points(), fine_scene, &t, p.tau_m);
        let model_fraction =
            view_fraction(model.inliers, target.points().len(), rendered, p.view_min_fraction);
        let scene = evaluate(fine_src, &target, &t.inverse(), p.tau_m);
        times.selection_ms += ms(t0);
        let metric = SelectionMetric {
            tau_m: p.tau_m,
            model_inlier_fraction: model_fraction,
            model_inlier_rmse_m: model.inlier_rmse_m,
            scene_inlier_fraction: scene.inlier_fraction,
            score: model_fraction * scene.inlier_fraction,
        };
        Ok((
            Some(Refined {
                hyp: Hypothesis { t_cloud_object: t, iterations, ..*h },
                metric,
                icp_inlier_fraction: r.inlier_fraction,
                icp_inlier_rmse_m: r.inlier_rmse_m,
            }),
            times,
        ))
    }
}

/// CPU time of the refinement's parts, milliseconds.
#[derive(Clone, Copy, Debug, Default)]
struct RefineTimes {
    render_ms: f64,
    icp_ms: f64,
    selection_ms: f64,
}

impl RefineTimes {
    fn add(&mut self, o: &RefineTimes) {
        self.render_ms += o.render_ms;
        self.icp_ms += o.icp_ms;
        self.selection_ms += o.selection_ms;
    }
}

/// The estimate from the winning hypothesis.
fn finish(
    object: &ObjectModel,
    best: &Refined,
    runner_up_score: f64,
    mut diag: EstimateDiagnostics,
    timings: StageTimings,
) -> PoseEstimate {
    let cands = &object.candidates().candidates;
    diag.runner_up_score = runner_up_score;
    diag.chosen_candidate = best.hyp.candidate;
    diag.chosen_view = best.hyp.candidate.map(|i| cands[i].view);
    diag.icp_iterations = best.hyp.iterations;
    diag.icp_inlier_fraction = best.icp_inlier_fraction;
    diag.icp_inlier_rmse_m = best.icp_inlier_rmse_m;
    diag.timings = timings;
    PoseEstimate {
        object: object.name.clone(),
        class: object.class,
        t_cloud_object: best.hyp.t_cloud_object,
        source: PoseSource::Estimated,
        metric: best.metric,
        diagnostics: diag,
    }
}

/// At most `max` points (at least 10), taken at an even stride (deterministic, keeps the spatial spread of a
/// voxel-ordered cloud).
pub(crate) fn stride_cap<T: Copy>(v: Vec<T>, max: usize) -> Vec<T> {
    let max = max.max(10);
    if v.len() <= max {
        return v;
    }
    let stride = v.len() as f64 / max as f64;
    (0..max).map(|k| v[(k as f64 * stride) as usize]).collect()
}

/// The pose a candidate suggests for a crop with centroid `centroid` seen from `viewpoint`: the candidate's view
/// turned onto the ray through the centroid, its visible centroid placed on the crop's.
pub fn initial_pose(candidate: &Candidate, centroid: &Point3<f64>, viewpoint: &Viewpoint) -> Isometry3<f64> {
    let r_cloud_ray = look_at_rotation(&(centroid - viewpoint.origin), &viewpoint.up);
    let r = UnitQuaternion::from_rotation_matrix(&(r_cloud_ray * candidate.r_ray_object));
    let t = centroid.coords - r * candidate.centroid_object.coords;
    Isometry3::from_parts(Translation3::from(t), r)
}

/// `inliers` of the `judged` model points, as a fraction of at least `min_fraction` of all `total` of them.
fn view_fraction(inliers: usize, judged: usize, total: usize, min_fraction: f64) -> f64 {
    let denominator = (judged as f64).max(min_fraction.clamp(0.0, 1.0) * total as f64);
    if denominator > 0.0 {
        inliers as f64 / denominator
    } else {
        0.0
    }
}

/// Which of the object-frame `points` the sensor could have seen with the object at `t_cloud_object`
/// (the viewpoint's field of view, `margin_px` inside the images), or `None` when the viewpoint has no field of
/// view or fewer than 10 points would be kept: then judge by all of them.
fn view_mask(
    points: &[Point3<f64>],
    t_cloud_object: &Isometry3<f64>,
    viewpoint: &Viewpoint,
    margin_px: f64,
) -> Option<Vec<bool>> {
    let fov = viewpoint.field_of_view.as_ref()?;
    let keep: Vec<bool> = points.iter().map(|p| fov.contains(&(t_cloud_object * p), margin_px)).collect();
    let kept = keep.iter().filter(|&&k| k).count();
    (kept >= 10).then_some(keep)
}

/// The object-frame `points` the sensor could have seen (see [`view_mask`]); all of them without a mask.
fn in_view<'a>(
    points: &'a [Point3<f64>],
    t_cloud_object: &Isometry3<f64>,
    viewpoint: &Viewpoint,
    margin_px: Option<f64>,
) -> std::borrow::Cow<'a, [Point3<f64>]> {
    match margin_px.and_then(|m| view_mask(points, t_cloud_object, viewpoint, m)) {
        Some(keep) => points.iter().zip(&keep).filter(|(_, &k)| k).map(|(p, _)| *p).collect(),
        None => std::borrow::Cow::Borrowed(points),
    }
}

/// `t_cloud_object` turned about the object's point `pivot` (which keeps its place) by the least rotation
/// that brings the object's +z onto `up` (cloud frame).
pub fn turned_upright(
    t_cloud_object: &Isometry3<f64>,
    up: &Unit<Vector3<f64>>,
    pivot: &Point3<f64>,
) -> Isometry3<f64> {
    let z = t_cloud_object.rotation * Vector3::z();
    let turn = UnitQuaternion::rotation_between(&z, up).unwrap_or_else(|| {
        // Upside down: half a turn about any horizontal axis.
        let side = if z.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(z.cross(&side)), std::f64::consts::PI)
    });
    let p = t_cloud_object * pivot;
    let r = turn * t_cloud_object.rotation;
    Isometry3::from_parts(Translation3::from(p.coords - r * pivot.coords), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates::CandidateParams;
    use crate::registration::{PoseSource, Symmetry};
    use crate::test_shapes::{look_at, part_mesh, view_points};
    use nalgebra::Vector3;
    use scenes::{ObjectClass, TriMesh};

    fn scene(yaw: f64, seed: u64) -> (PointCloud, Isometry3<f64>) {
        let t_world_object = Isometry3::new(Vector3::new(0.7, 0.05, 0.72), Vector3::new(0.0, 0.0, yaw));
        let t_world_camera = look_at(Point3::new(0.0, 0.1, 1.45), Point3::new(0.7, 0.0, 0.75));
        let t_camera_object = t_world_camera.inverse() * t_world_object;
        let pts = view_points(&part_mesh(), &t_camera_object, 0.001, seed);
        (PointCloud::from_points(pts), t_camera_object)
    }

    /// The synthetic part as an engine-class model without symmetry, default candidates.
    fn part_model() -> ObjectModel {
        ObjectModel::new(
            "part",
            ObjectClass::Engine,
            &part_mesh(),
            Symmetry::None,
            &CandidateParams::default(),
        )
        .unwrap()
    }

    #[test]
    fn estimates_a_synthetic_part_to_a_millimetre_from_any_yaw() {
        let model = part_model();
        let est = SegIcp::default();
        for (k, yaw) in [0.3f64, 1.9, -2.4, 3.0].iter().enumerate() {
            let (crop, truth) = scene(*yaw, k as u64);
            let e = est.estimate(&crop, &model, None).unwrap();
            let err = pose_error(&e.t_cloud_object, &truth, &Symmetry::None);
            assert!(
                err.translation_mm < 2.0 && err.rotation_deg < 1.0,
                "yaw {yaw}: {err:?} {:?}",
                e.diagnostics
            );
            assert_eq!(e.source, PoseSource::Estimated);
            assert!(
                e.metric.model_inlier_fraction > 0.8 && e.metric.scene_inlier_fraction > 0.8,
                "{:?}",
                e.metric
            );
        }
    }

    #[test]
    fn an_upright_estimate_stays_upright_and_as_accurate() {
        let model = part_model();
        let est = SegIcp::default();
        let t_world_camera = look_at(Point3::new(0.0, 0.1, 1.45), Point3::new(0.7, 0.0, 0.75));
        let up_camera = Unit::new_normalize(t_world_camera.inverse().rotation * Vector3::z());
        for (k, yaw) in [0.3f64, -2.4].iter().enumerate() {
            let (crop, truth) = scene(*yaw, k as u64 + 10);
            let e = est.estimate_upright(&crop, &model, None, &up_camera).unwrap();
            let err = pose_error(&e.t_cloud_object, &truth, &Symmetry::None);
            assert!(err.translation_mm < 2.0 && err.rotation_deg < 1.0, "yaw {yaw}: {err:?}");
            let tilt = (e.t_cloud_object.rotation * Vector3::z()).angle(&up_camera);
            assert!(tilt < 1e-6, "yaw {yaw}: tilted {tilt} rad");
            // Warm-started from a tilted previous pose, it comes back upright.
            let tipped = e.t_cloud_object * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05);
            let w = est
                .estimate_upright(
                    &crop,
                    &model,
                    Some(&PoseEstimate::oracle("part", ObjectClass::Engine, tipped)),
                    &up_camera,
                )
                .unwrap();
            assert!((w.t_cloud_object.rotation * Vector3::z()).angle(&up_camera) < 1e-6);
            assert!(pose_error(&w.t_cloud_object, &truth, &Symmetry::None).translation_mm < 2.0);
        }
        let bad = Unit::new_unchecked(Vector3::new(f64::NAN, 0.0, 1.0));
        let (crop, _) = scene(0.3, 1);
        assert!(matches!(
            est.estimate_upright(&crop, &model, None, &bad),
            Err(RegistrationError::InvalidParameter { name: "up_cloud", .. })
        ));
    }

    /// The oil bottle standing on a table, seen from a head-height camera with part of it beyond the image's
    /// right edge (`shift_px` past it), with the field of view of the 640x480 camera that saw it.
    fn bottle_at_the_image_edge(shift_px: f64, yaw: f64) -> (PointCloud, Isometry3<f64>) {
        use crate::cloud::{FieldOfView, ViewCameraPose};
        let t_world_camera = look_at(Point3::new(0.0, 0.0, 1.45), Point3::new(0.9, 0.0, 0.75));
        // Where the image's right edge meets the table's height: the bottle's centre `shift_px` beyond it.
        // The camera `view_points` renders with: 640x480, f = 525, centred (TUM's default camera).
        let cam = crate::fusion::io::TumSequence::default_camera();
        let ray_c = t_world_camera.rotation
            * cam.unproject(nalgebra::Point2::new(639.5 + shift_px, 300.0), 1.0).coords;
        let eye = t_world_camera * Point3::origin();
        let s = (0.80 - eye.z) / ray_c.z;
        let c = eye + ray_c * s;
        let t_world_object = Isometry3::new(Vector3::new(c.x, c.y, 0.75), Vector3::new(0.0, 0.0, yaw));
        let t_camera_object = t_world_camera.inverse() * t_world_object;
        let mesh = scenes::objects::bottle::bottle_mesh();
        let mut crop = PointCloud::from_points(view_points(&mesh, &t_camera_object, 0.0008, 5));
        crop.viewpoint.field_of_view = Some(FieldOfView {
            depth: ViewCameraPose { camera: cam, t_camera_cloud: Isometry3::identity() },
            depth_range_m: (0.3, 4.0),
            colour: None,
        });
        (crop, t_camera_object)
    }

    #[test]
    fn a_bottle_cut_by_the_image_edge_is_judged_by_its_visible_part() {
        // The correct pose's score should say how well the visible part fits, not how much of the bottle the
        // image cut off: with the field of view it stays near an uncut bottle's; without, it falls with the cut,
        // and a wrong pose that fits the narrow side into the visible part can outscore it.
        let model =
            ObjectModel::for_kind(&scenes::ObjectKind::OilBottle, &CandidateParams::default()).unwrap();
        let masked = SegIcp::default();
        let unmasked = SegIcp::new(SegIcpParams { view_margin_px: None, ..SegIcpParams::default() });
        for (shift_px, yaw) in [(-60.0, 0.3f64), (-30.0, -0.3), (-15.0, 0.0), (0.0, 0.4)] {
            let (crop, truth) = bottle_at_the_image_edge(shift_px, yaw);
            let m = masked.estimate(&crop, &model, None).unwrap();
            let u = unmasked.estimate(&crop, &model, None).unwrap();
            let em = pose_error(&m.t_cloud_object, &truth, &model.symmetry);
            let eu = pose_error(&u.t_cloud_object, &truth, &model.symmetry);
            println!(
                "shift {shift_px} px, yaw {yaw}: {} points; masked {:.2} mm {:.2}° score {:.2}; unmasked {:.2} mm {:.2}° score {:.2}",
                crop.len(), em.translation_mm, em.rotation_deg, m.metric.score, eu.translation_mm, eu.rotation_deg, u.metric.score
            );
            assert!(em.translation_mm < 3.0 && em.rotation_deg < 2.0, "shift {shift_px}: {em:?}");
            if shift_px < -50.0 {
                // Wholly in view: the mask changes nothing.
                assert!((m.metric.score - u.metric.score).abs() < 1e-9);
            } else {
                assert!(
                    m.metric.score > u.metric.score + 0.15,
                    "shift {shift_px}: {:?} vs {:?}",
                    m.metric,
                    u.metric
                );
            }
            if shift_px < 0.0 {
                // More than half in view (the denominator's floor not reached): scored as if uncut.
                assert!(m.metric.score > 0.9, "shift {shift_px}: {:?}", m.metric);
            }
        }
    }

    #[test]
    fn turning_upright_keeps_the_pivot_and_the_heading() {
        let up = Unit::new_normalize(Vector3::new(0.1, -0.9, 0.3));
        let t = Isometry3::new(Vector3::new(0.3, 0.1, 0.9), Vector3::new(0.4, -1.2, 0.7));
        let pivot = Point3::new(0.02, -0.01, 0.05);
        let u = turned_upright(&t, &up, &pivot);
        assert!(((u.rotation * Vector3::z()) - up.into_inner()).norm() < 1e-12);
        assert!((u * pivot - t * pivot).norm() < 1e-12);
        // Already upright: unchanged.
        let again = turned_upright(&u, &up, &Point3::origin());
        assert!(
            (again.translation.vector - u.translation.vector).norm() < 1e-12
                && again.rotation.angle_to(&u.rotation) < 1e-12
        );
        // Upside down: turned over, pivot kept.
        let down = Unit::new_unchecked(-(u.rotation * Vector3::z()));
        let over = turned_upright(&u, &down, &pivot);
        assert!(((over.rotation * Vector3::z()) - down.into_inner()).norm() < 1e-9);
        assert!((over * pivot - u * pivot).norm() < 1e-12);
    }

    #[test]
    fn pruning_around_the_previous_estimate_tries_fewer_candidates_and_agrees() {
        let model = part_model();
        let est = SegIcp::default();
        let (crop0, _) = scene(1.0, 7);
        let first = est.estimate(&crop0, &model, None).unwrap();
        let (crop1, truth) = scene(1.02, 8);
        let full = est.estimate(&crop1, &model, None).unwrap();
        let pruned = est.estimate(&crop1, &model, Some(&first)).unwrap();
        assert!(
            pruned.diagnostics.candidates_tried * 3 < full.diagnostics.candidates_tried,
            "{:?}",
            pruned.diagnostics
        );
        let d = pose_error(&pruned.t_cloud_object, &full.t_cloud_object, &Symmetry::None);
        assert!(d.translation_mm < 0.5 && d.rotation_deg < 0.2, "{d:?}");
        assert!(pose_error(&pruned.t_cloud_object, &truth, &Symmetry::None).success());
    }

    #[test]
    fn empty_or_nan_crops_and_faceless_meshes_are_clear_errors() {
        let model = part_model();
        let est = SegIcp::default();
        let e = est.estimate(&PointCloud::default(), &model, None).unwrap_err();
        assert!(matches!(e, RegistrationError::EmptyCrop { .. }), "{e}");
        assert!(e.to_string().contains("part"));
        let (mut crop, _) = scene(0.5, 1);
        crop.points[10].z = f64::NAN;
        let e = est.estimate(&crop, &model, None).unwrap_err();
        assert!(matches!(e, RegistrationError::BadCrop { .. }), "{e}");
        let few = PointCloud::from_points(crop.points[..5].to_vec());
        assert!(matches!(est.estimate(&few, &model, None), Err(RegistrationError::TooFewPoints { .. })));
        let faceless = TriMesh::new(vec![Point3::origin(); 3], vec![]);
        let e = ObjectModel::new(
            "flat",
            ObjectClass::Cap,
            &faceless,
            Symmetry::None,
            &CandidateParams::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("flat") && e.to_string().contains("no triangles"), "{e}");
    }
}
