//! `dsr bench render`: frame rates of the renderer and of full Kinect1 captures.
//!
//! Cases: the default scene through the Kinect simulator at 640x480 (IR depth + labels, RGB + labels and
//! the projector view; noise on and off), a 250x250 model render of the engine (the engine alone, pinhole,
//! depth + labels, as registration renders candidates), and the Open3D peer's setups
//! (`shared/peers/bench_raycast.py`: a 20k-triangle torus, alone or with a backdrop plane, 640x480 and
//! 250x250, depth only) so that the frame rates can be read as ratios against `RaycastingScene`.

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
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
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
    }
}

/// Runs every case.
pub fn bench(args: &RenderBenchArgs) -> anyhow::Result<Vec<CaseResult>> {
    let n = args.frames.max(1);
    let mut out = Vec::new();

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
        out.push(result(name, scene.num_triangles(), ir_px, rays, s));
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
    out.push(result("engine_model_250x250_depth", model.num_triangles(), 250 * 250, 250 * 250, s));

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
        out.push(result(name, scene.num_triangles(), px, px, s));
    }
    Ok(out)
}

/// Runs `dsr bench render` and prints the table or JSON.
pub fn run(args: &RenderBenchArgs) -> anyhow::Result<()> {
    let cases = bench(args)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(
                &serde_json::json!({ "bench": "render", "threads": rayon::current_num_threads(), "cases": cases })
            )?
        );
        return Ok(());
    }
    println!(
        "{:<38} {:>9} {:>8} {:>9} {:>9} {:>8} {:>8}",
        "case", "triangles", "pixels", "rays", "ms/frame", "fps", "Mrays/s"
    );
    for c in &cases {
        println!(
            "{:<38} {:>9} {:>8} {:>9} {:>9.2} {:>8.1} {:>8.1}",
            c.name, c.triangles, c.pixels, c.rays_per_frame, c.ms_per_frame, c.fps, c.mrays_per_s
        );
    }
    println!("({} threads)", rayon::current_num_threads());
    Ok(())
}
