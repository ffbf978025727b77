//! The SegICP estimator: crop -> candidates -> coarse ICP -> refine the best at their own view -> select.

use super::pose_error::pose_error;
use super::{
    EstimateDiagnostics, ObjectModel, PoseEstimate, PoseSource, RegistrationError, SelectionMetric,
    StageTimings, Symmetry,
};
use crate::candidates::{look_at_rotation, Candidate};
use crate::cloud::{remove_statistical_outliers, voxel_downsample, OutlierParams, PointCloud, Viewpoint};
use crate::icp::{evaluate, icp_schedule, IcpMethod, IcpParams, IcpTarget, RobustKernel};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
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
        rayon::scope(|_| self.estimate_in_pool(crop, object, previous))
    }

    fn estimate_in_pool(
        &self,
        crop: &PointCloud,
        object: &ObjectModel,
        previous: Option<&PoseEstimate>,
    ) -> Result<PoseEstimate, RegistrationError> {
        let t_all = Instant::now();
        let p = &self.params;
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
                t_cloud_object: prev.t_cloud_object,
                score: 0.0,
                iterations: 0,
            };
            let stages = if p.prune.warm_last_stage_only {
                &p.fine[p.fine.len().saturating_sub(1)..]
            } else {
                &p.fine[..]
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
        let inits: Vec<Isometry3<f64>> =
            cands.iter().map(|c| initial_pose(c, &centroid, &viewpoint)).collect();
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
            let model_frac =
                evaluate(c.coarse.points(), &coarse_scene, &t_cloud_object, coarse_tau).inlier_fraction;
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
        let (first, rest) = p.coarse.split_first().ok_or(RegistrationError::InvalidParameter {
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
            .map(|h| self.refine(h, object, &fine_src, &fine_scene, &viewpoint, &p.fine))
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
    /// first round runs `first_stages`, later rounds the last fine stage.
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
        for round in 0..p.fine_rounds.max(1) {
            let stages = if round == 0 { first_stages } else { &p.fine[p.fine.len().saturating_sub(1)..] };
            let t0 = Instant::now();
            let surface = object.render_from(&t, viewpoint, p.refine_spacing_m);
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
        let scene = evaluate(fine_src, &target, &t.inverse(), p.tau_m);
        times.selection_ms += ms(t0);
        let metric = SelectionMetric {
            tau_m: p.tau_m,
            model_inlier_fraction: model.inlier_fraction,
            model_inlier_rmse_m: model.inlier_rmse_m,
            scene_inlier_fraction: scene.inlier_fraction,
            score: model.inlier_fraction * scene.inlier_fraction,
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

    #[test]
    fn estimates_a_synthetic_part_to_a_millimetre_from_any_yaw() {
        let model = ObjectModel::new(
            "part",
            ObjectClass::Engine,
            &part_mesh(),
            Symmetry::None,
            &CandidateParams::default(),
        )
        .unwrap();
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
    fn pruning_around_the_previous_estimate_tries_fewer_candidates_and_agrees() {
        let model = ObjectModel::new(
            "part",
            ObjectClass::Engine,
            &part_mesh(),
            Symmetry::None,
            &CandidateParams::default(),
        )
        .unwrap();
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
        let model = ObjectModel::new(
            "part",
            ObjectClass::Engine,
            &part_mesh(),
            Symmetry::None,
            &CandidateParams::default(),
        )
        .unwrap();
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
