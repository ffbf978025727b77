//! `dsr bench render`: frame rates of the renderer and of full Kinect1 captures.
//!
//! Cases: the default scene through the Kinect simulator at 640x480 (IR depth + labels, RGB + labels and
//! the projector view; noise on and off), a 250x250 model render of the engine (the engine alone, pinhole,
//! depth + labels, as registration renders candidates), and the Open3D peer's setups
//! (`shared/peers/bench_raycast.py`: a 20k-triangle torus, alone or with a backdrop plane, 640x480 and
//! 250x250, depth only) so that the frame rates can be read as ratios against `RaycastingScene`.
//!
//! Built with the `gpu` feature, every case also runs on the wgpu renderer (`sim::gpu`) in the same run and
//! the table shows both backends side by side, plus a batch of 250x250 engine candidates (one
//! `render_mesh_views` call on the GPU, one `render_view` per candidate on the CPU) and the noise model alone
//! (applied on the CPU after either renderer).

use std::time::Instant;

use anyhow::Context;
use clap::Args;
use robots::models::system;
use robots::sensor::JointState;
use robots::{Kinect1Rig, SystemModel};
use scenes::{ObjectClass, Scene};
use serde::Serialize;
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::bench_scenes::{orbit_poses, peer_camera, torus_scene};
use sim::render::{render_view, RenderItem, RenderOptions, RenderScene};

use crate::commands::render::{t_world_ir, ARM_Q_IN_VIEW};

/// Arguments of `dsr bench render`.
#[derive(Debug, Args)]
pub struct RenderBenchArgs {
    /// Timed frames per case (after 3 warm-up frames).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Candidates in the 250x250 candidate-batch case (views rendered per timed iteration).
    #[arg(long, default_value_t = 100)]
    pub batch: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Timing of one backend on one case.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timing {
    /// Median ms per frame (per view in the candidate batch).
    pub ms_per_frame: f64,
    /// Frames per second at the median.
    pub fps: f64,
    /// Million rendered pixels (rays) per second at the median.
    pub mrays_per_s: f64,
}

impl Timing {
    #[cfg_attr(not(feature = "gpu"), allow(dead_code))]
    fn new(rays: usize, s: f64) -> Self {
        Self { ms_per_frame: 1e3 * s, fps: 1.0 / s, mrays_per_s: rays as f64 / s / 1e6 }
    }
}

/// One benchmark case.
#[derive(Debug, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Output pixels per frame (one image).
    pub pixels: usize,
    /// Pixels rendered per frame over all views (a Kinect capture renders IR, RGB and projector views).
    pub rays_per_frame: usize,
    /// Median ms per frame.
    pub ms_per_frame: f64,
    /// Frames per second at the median.
    pub fps: f64,
    /// Million rendered pixels (rays) per second at the median.
    pub mrays_per_s: f64,
    /// The same case on the GPU renderer (feature `gpu` with an adapter; absent otherwise or where the case
    /// has no GPU variant).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu: Option<Timing>,
}

/// What `dsr bench render` measured.
#[derive(Debug, Serialize)]
pub struct RenderBench {
    /// Every case.
    pub cases: Vec<CaseResult>,
    /// The GPU adapter (`name (backend, device type)`), or why the GPU column is missing.
    pub gpu: String,
}

/// The GPU renderer, or why there is none.
#[cfg(feature = "gpu")]
type Gpu = Result<sim::gpu::GpuRenderer, String>;
#[cfg(not(feature = "gpu"))]
type Gpu = Result<std::convert::Infallible, String>;

#[cfg(feature = "gpu")]
fn open_gpu() -> Gpu {
    sim::gpu::GpuRenderer::new().map_err(|e| e.to_string())
}

#[cfg(not(feature = "gpu"))]
fn open_gpu() -> Gpu {
    Err("not built (cargo run --release --features gpu -- bench render)".into())
}

/// Times `f` (`warm-up` 3 calls, then `n`), returning the median seconds.
fn median_s(n: usize, mut f: impl FnMut(usize)) -> f64 {
    for i in 0..3 {
        f(i);
    }
    let mut t: Vec<f64> = (0..n)
        .map(|i| {
            let t0 = Instant::now();
            f(i);
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn result(name: &str, triangles: usize, pixels: usize, rays: usize, s: f64) -> CaseResult {
    CaseResult {
        name: name.into(),
        triangles,
        pixels,
        rays_per_frame: rays,
        ms_per_frame: 1e3 * s,
        fps: 1.0 / s,
        mrays_per_s: rays as f64 / s / 1e6,
        gpu: None,
    }
}

/// Runs every case, on the CPU and (feature `gpu`, adapter present) on the GPU in the same run.
#[cfg_attr(not(feature = "gpu"), allow(unused_mut))] // the GPU columns are filled in only with the feature
pub fn bench(args: &RenderBenchArgs) -> anyhow::Result<RenderBench> {
    let n = args.frames.max(1);
    let mut out = Vec::new();
    let mut gpu = open_gpu();
    let gpu_line = match &gpu {
        #[cfg(feature = "gpu")]
        Ok(g) => g.adapter_summary(),
        #[cfg(not(feature = "gpu"))]
        Ok(never) => match *never {},
        Err(e) => format!("none: {e}"),
    };

    // Default scene, full Kinect captures along the head trajectory.
    let inst = Scene::resolve("oil_change").and_then(|s| s.instantiate(0)).context("default scene")?;
    let sys = system();
    let head = inst.camera_trajectory.head_poses();
    let arm = inst.robot.arm_q.unwrap_or(ARM_Q_IN_VIEW);
    let qs: Vec<Vec<f64>> = head.iter().map(|&(p, t)| SystemModel::compose_q([p, t], &arm, 0.05)).collect();
    let mut scene = RenderScene::from_instance(&inst, &sys, &qs[0]);
    let rig = Kinect1Rig::nominal().perturbed(0);
    for (name, params) in [
        ("kinect_default_scene_640x480_noise", NoiseParams::default()),
        ("kinect_default_scene_640x480_ideal", NoiseParams::ideal()),
    ] {
        let kinect = Kinect1Sim::new(rig, params, 0);
        let proj = kinect.projector_camera();
        let ir_px = (rig.ir.width() * rig.ir.height()) as usize;
        let rays = ir_px
            + (rig.rgb.width() * rig.rgb.height()) as usize
            + if params.no_noise { 0 } else { (proj.width() * proj.height()) as usize };
        let s = median_s(n, |i| {
            let q = &qs[i % qs.len()];
            scene.set_robot(&sys, &inst.robot.t_world_base, q);
            let pose = t_world_ir(&sys, &inst.robot.t_world_base, q);
            std::hint::black_box(kinect.capture(&scene, &pose, i as u64, 0.0, JointState::default()));
        });
        let mut case = result(name, scene.num_triangles(), ir_px, rays, s);
        #[cfg(feature = "gpu")]
        if let Ok(g) = &mut gpu {
            let mut err = None;
            let s = median_s(n, |i| {
                let q = &qs[i % qs.len()];
                scene.set_robot(&sys, &inst.robot.t_world_base, q);
                let pose = t_world_ir(&sys, &inst.robot.t_world_base, q);
                if let Err(e) = g.capture(&kinect, &scene, &pose, i as u64, 0.0, JointState::default()) {
                    err = Some(e);
                }
            });
            if let Some(e) = err {
                return Err(e).context(name.to_string());
            }
            case.gpu = Some(Timing::new(rays, s));
        }
        out.push(case);
    }

    // The noise model alone (depth shadows, disparity quantisation, colour noise) on renders made once:
    // both backends apply it on the CPU after rendering.
    {
        let kinect = Kinect1Sim::new(rig, NoiseParams::default(), 0);
        let pose = t_world_ir(&sys, &inst.robot.t_world_base, &qs[0]);
        scene.set_robot(&sys, &inst.robot.t_world_base, &qs[0]);
        let (_, _, views) = kinect.capture_with_views(&scene, &pose, 0, 0.0, JointState::default());
        let mut views = Some(views);
        let s = median_s(n, |i| {
            let v = views.take().expect("returned by the last call");
            let (f, _, v) = kinect.capture_from_views(&scene, &pose, v, i as u64, 0.0, JointState::default());
            std::hint::black_box(f);
            views = Some(v);
        });
        let px = (rig.ir.width() * rig.ir.height()) as usize;
        out.push(result("kinect_noise_model_only_640x480", scene.num_triangles(), px, 0, s));
    }

    // The engine alone from 1 m at 250x250 (model/candidate renders).
    let engine = inst.first_of_class(ObjectClass::Engine).context("default scene has no engine")?;
    let model = RenderScene {
        items: vec![RenderItem {
            name: engine.name.clone(),
            mesh: engine.mesh.clone(),
            t_world_item: nalgebra::Isometry3::identity(),
            class_id: ObjectClass::Engine.id(),
            instance_id: 1,
            color: engine.color,
            texture: None,
            is_robot: false,
            backface_culling: sim::render::is_closed(&engine.mesh),
        }],
        ..Default::default()
    };
    let poses = orbit_poses(n + 3, 1);
    let cam250 = peer_camera(250, 250);
    let s = median_s(n, |i| {
        std::hint::black_box(render_view(
            &model,
            &cam250,
            &poses[i % poses.len()],
            &RenderOptions::depth_only(),
        ));
    });
    let mut case = result("engine_model_250x250_depth", model.num_triangles(), 250 * 250, 250 * 250, s);
    #[cfg(feature = "gpu")]
    if let Ok(g) = &mut gpu {
        let s = gpu_median_s(n, |i| {
            g.render_view(&model, &cam250, &poses[i % poses.len()], &RenderOptions::depth_only()).map(|_| ())
        })
        .context("engine_model_250x250_depth")?;
        case.gpu = Some(Timing::new(250 * 250, s));
    }
    out.push(case);

    // A batch of candidate views of the engine (as registration renders its candidate set): per view.
    let batch = args.batch.max(1);
    let batch_poses = orbit_poses(batch, 2);
    let name = format!("engine_candidates_250x250_batch{batch}");
    let s = median_s(n.div_ceil(batch).max(3), |_| {
        for p in &batch_poses {
            std::hint::black_box(render_view(&model, &cam250, p, &RenderOptions::depth_only()));
        }
    }) / batch as f64;
    let mut case = result(&name, model.num_triangles(), 250 * 250, 250 * 250, s);
    #[cfg(feature = "gpu")]
    if let Ok(g) = &mut gpu {
        let t_camera_object: Vec<_> = batch_poses.iter().map(|p| p.inverse()).collect();
        let s = gpu_median_s(n.div_ceil(batch).max(3), |_| {
            g.render_mesh_views(&engine.mesh, ObjectClass::Engine.id(), &cam250, &t_camera_object).map(|_| ())
        })
        .context(name.clone())?;
        case.gpu = Some(Timing::new(250 * 250, s / batch as f64));
    }
    out.push(case);

    // The Open3D peer's setups.
    for (name, backdrop, w, h) in [
        ("torus_backdrop_640x480_depth", true, 640u32, 480u32),
        ("torus_alone_640x480_depth", false, 640, 480),
        ("torus_alone_250x250_depth", false, 250, 250),
    ] {
        let scene = torus_scene(backdrop);
        let cam = peer_camera(w, h);
        let px = (w * h) as usize;
        let s = median_s(n, |i| {
            std::hint::black_box(render_view(
                &scene,
                &cam,
                &poses[i % poses.len()],
                &RenderOptions::depth_only(),
            ));
        });
        let mut case = result(name, scene.num_triangles(), px, px, s);
        #[cfg(feature = "gpu")]
        if let Ok(g) = &mut gpu {
            let s = gpu_median_s(n, |i| {
                g.render_view(&scene, &cam, &poses[i % poses.len()], &RenderOptions::depth_only()).map(|_| ())
            })
            .context(name)?;
            case.gpu = Some(Timing::new(px, s));
        }
        out.push(case);
    }
    Ok(RenderBench { cases: out, gpu: gpu_line })
}

/// [`median_s`] of a fallible GPU call: the first error ends the case.
#[cfg(feature = "gpu")]
fn gpu_median_s(
    n: usize,
    mut f: impl FnMut(usize) -> Result<(), sim::gpu::GpuError>,
) -> Result<f64, sim::gpu::GpuError> {
    let mut err = None;
    let s = median_s(n, |i| {
        if err.is_none() {
            if let Err(e) = f(i) {
                err = Some(e);
            }
        }
    });
    match err {
        Some(e) => Err(e),
        None => Ok(s),
    }
}

/// Runs `dsr bench render` and prints the table or JSON.
pub fn run(args: &RenderBenchArgs) -> anyhow::Result<()> {
    let RenderBench { cases, gpu } = bench(args)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&serde_json::json!({
                "bench": "render",
                "threads": rayon::current_num_threads(),
                "gpu": gpu,
                "cases": cases
            }))?
        );
        return Ok(());
    }
    let with_gpu = cases.iter().any(|c| c.gpu.is_some());
    print!(
        "{:<38} {:>9} {:>8} {:>9} {:>9} {:>8} {:>8}",
        "case", "triangles", "pixels", "rays", "ms/frame", "fps", "Mrays/s"
    );
    if with_gpu {
        print!(" | {:>9} {:>8} {:>8} {:>7}", "gpu ms", "gpu fps", "Mrays/s", "gpu/cpu");
    }
    println!();
    for c in &cases {
        print!(
            "{:<38} {:>9} {:>8} {:>9} {:>9.2} {:>8.1} {:>8.1}",
            c.name, c.triangles, c.pixels, c.rays_per_frame, c.ms_per_frame, c.fps, c.mrays_per_s
        );
        match (&c.gpu, with_gpu) {
            (Some(g), _) => print!(
                " | {:>9.2} {:>8.1} {:>8.1} {:>6.2}x",
                g.ms_per_frame,
                g.fps,
                g.mrays_per_s,
                c.ms_per_frame / g.ms_per_frame
            ),
            (None, true) => print!(" | {:>9} {:>8} {:>8} {:>7}", "-", "-", "-", "-"),
            (None, false) => {}
        }
        println!();
    }
    println!("({} threads; gpu: {gpu})", rayon::current_num_threads());
    Ok(())
}
