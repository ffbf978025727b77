//! `dsr render`: simulated Kinect1 frames of a scene along its camera (head) trajectory.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Isometry3;
use robots::models::{names, system};
use robots::sensor::{Frame, FrameDirWriter, FrameTruth, JointState};
use robots::{Kinect1Device, SystemModel};
use scenes::{Scene, SceneInstance};
use serde::Serialize;
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

/// An arm pose reaching over the table inside the head camera's view (J1..J7, rad), used when the scene
/// gives none.
pub const ARM_Q_IN_VIEW: [f64; 7] = [0.0, 0.8, 0.0, -1.2, 0.0, 1.0, 0.0];

/// Gripper opening while rendering (m).
const GRIPPER_OPENING_M: f64 = 0.05;

/// Frame period of the simulated Kinect1 (30 Hz), seconds.
pub const FRAME_PERIOD_S: f64 = 1.0 / 30.0;

/// Arguments of `dsr render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Builtin scene name (e.g. oil_change) or path to a scene TOML file.
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Number of frames; the head follows the scene's trajectory, cycling if it has fewer poses.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Output frame directory (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the scene instance and the sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Which Kinect renders: the true device `robots::Kinect1Device::true_device(seed)` (perturbed
    /// intrinsics, distortion, `T_ir_rgb` and head mounting), the one `dsr calibrate --device-seed` recovers.
    #[arg(long, default_value_t = robots::kinect_device::DEFAULT_DEVICE_SEED)]
    pub device_seed: u64,
    /// Ideal depth (mm-rounded, holes only out of range) and noise-free colour.
    #[arg(long)]
    pub no_noise: bool,
    /// Arm joints J1..J7 (rad, comma separated); default: the scene's arm pose, else a pose in view.
    #[arg(long, value_delimiter = ',', num_args = 7)]
    pub arm_q: Option<Vec<f64>>,
    /// Which renderer: `cpu` (the ray-caster, always built) or `gpu` (wgpu; needs a build with
    /// `--features gpu` and a Vulkan, Metal, DX12 or GL adapter). Same frames up to a thin silhouette band.
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub backend: Backend,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The renderer behind `dsr render` and `dsr bench render`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The CPU ray-caster (`sim::render`).
    #[default]
    Cpu,
    /// The wgpu rasteriser (`sim::gpu`, feature `gpu`).
    Gpu,
}

/// A Kinect1 frame source: the CPU path, or the GPU renderer with the same noise model.
pub enum FrameRenderer {
    /// `Kinect1Sim::capture`.
    Cpu,
    /// `sim::gpu::GpuRenderer::capture`.
    #[cfg(feature = "gpu")]
    Gpu(Box<sim::gpu::GpuRenderer>),
}

impl FrameRenderer {
    /// Opens `backend`. `gpu` fails with one line pointing to `--backend cpu` when the binary was built
    /// without the `gpu` feature or no usable adapter exists.
    pub fn open(backend: Backend) -> anyhow::Result<Self> {
        match backend {
            Backend::Cpu => Ok(Self::Cpu),
            #[cfg(feature = "gpu")]
            Backend::Gpu => {
                let r = sim::gpu::GpuRenderer::new().context("opening the GPU renderer")?;
                tracing::info!(adapter = %r.adapter_summary(), "gpu renderer");
                Ok(Self::Gpu(Box::new(r)))
            }
            #[cfg(not(feature = "gpu"))]
            Backend::Gpu => bail!(
                "--backend gpu: this dsr was built without the gpu feature (cargo build --release --features gpu); \
                 use --backend cpu"
            ),
        }
    }

    /// The adapter in one line (`cpu` for the CPU path).
    pub fn describe(&self) -> String {
        match self {
            Self::Cpu => "cpu".into(),
            #[cfg(feature = "gpu")]
            Self::Gpu(r) => format!("gpu: {}", r.adapter_summary()),
        }
    }

    /// One Kinect1 capture (see `Kinect1Sim::capture`), IR optical frame at `t_world_ir`.
    pub fn capture(
        &mut self,
        kinect: &Kinect1Sim,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> anyhow::Result<(Frame, FrameTruth)> {
        match self {
            Self::Cpu => Ok(kinect.capture(scene, t_world_ir, index, time_s, joints)),
            #[cfg(feature = "gpu")]
            Self::Gpu(r) => Ok(r.capture(kinect, scene, t_world_ir, index, time_s, joints)?),
        }
    }
}

/// What `dsr render` reports.
#[derive(Debug, Serialize)]
pub struct RenderSummary {
    /// Scene name.
    pub scene: String,
    /// Frames written.
    pub frames: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Seed.
    pub seed: u64,
    /// Noise model on?
    pub noise: bool,
    /// Renderer used.
    pub backend: Backend,
    /// The renderer in one line (`cpu`, or `gpu: <adapter> (<backend>, <device type>)`).
    pub renderer: String,
    /// Triangles drawn per frame (scene + robot).
    pub triangles: usize,
    /// Mean fraction of valid depth pixels, percent.
    pub valid_depth_percent: f64,
    /// Mean render + noise time per frame (ms), without PNG writing.
    pub ms_per_frame_render: f64,
    /// Mean wall time per frame including writing (ms).
    pub ms_per_frame_total: f64,
}

/// `T_world_ir` of the head camera at system configuration `q`, robot base at `t_world_base`, with the URDF's
/// (nominal) camera mounting; the true device's camera is at [`robots::Kinect1Device::t_root_ir`].
pub fn t_world_ir(sys: &SystemModel, t_world_base: &Isometry3<f64>, q: &[f64]) -> Isometry3<f64> {
    t_world_base * sys.tree.link_pose(q, sys.links.kinect_ir)
}

/// The joint state a robot driver would publish for `q`.
pub fn joint_state(sys: &SystemModel, q: &[f64]) -> JointState {
    let names: Vec<String> = sys.tree.joint_names().iter().map(|s| s.to_string()).collect();
    let positions = names.iter().map(|n| sys.tree.q_index(n).map(|i| q[i]).unwrap_or(0.0)).collect();
    JointState { names, positions }
}

fn arm_pose(args: &RenderArgs, inst: &SceneInstance) -> anyhow::Result<[f64; 7]> {
    match &args.arm_q {
        Some(v) => {
            let Ok(a) = <[f64; 7]>::try_from(v.as_slice()) else {
                bail!("--arm-q needs 7 values, got {}", v.len())
            };
            Ok(a)
        }
        None => Ok(inst.robot.arm_q.unwrap_or(ARM_Q_IN_VIEW)),
    }
}

/// Runs `dsr render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let summary = render(args)?;
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!("scene        {}", summary.scene);
        println!("frames       {}", summary.frames);
        println!("out          {}", summary.out.display());
        println!("noise        {}", if summary.noise { "on" } else { "off" });
        println!("renderer     {}", summary.renderer);
        println!("triangles    {}", summary.triangles);
        println!("valid depth  {:.1} %", summary.valid_depth_percent);
        println!(
            "ms/frame     {:.1} render, {:.1} with writing",
            summary.ms_per_frame_render, summary.ms_per_frame_total
        );
    }
    Ok(())
}

/// Renders the frames and returns the summary.
pub fn render(args: &RenderArgs) -> anyhow::Result<RenderSummary> {
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let mut renderer = FrameRenderer::open(args.backend)?;
    let scene = Scene::resolve(&args.scene).with_context(|| format!("loading scene {}", args.scene))?;
    let inst = scene.instantiate(args.seed).with_context(|| format!("instantiating scene {}", scene.name))?;
    let sys = system();
    let arm = arm_pose(args, &inst)?;
    let device =
        Kinect1Device::true_device(&sys.tree, args.device_seed).context("the true Kinect1 device")?;
    let params = if args.no_noise { NoiseParams::ideal() } else { NoiseParams::default() };
    let kinect = Kinect1Sim::new(device.rig, params, args.seed);
    let head = inst.camera_trajectory.head_poses();
    let head = if head.is_empty() { vec![(inst.robot.head_pan, inst.robot.head_tilt)] } else { head };
    let mut writer = FrameDirWriter::create(&args.out)
        .with_context(|| format!("creating frame directory {}", args.out.display()))?;
    tracing::info!(scene = %inst.name, frames = args.frames, seed = args.seed, noise = !args.no_noise, camera = names::KINECT_IR, "rendering");
    let bar = if args.json { ProgressBar::hidden() } else { ProgressBar::new(args.frames as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let q0 = SystemModel::compose_q([head[0].0, head[0].1], &arm, GRIPPER_OPENING_M);
    let mut render_scene = RenderScene::from_instance(&inst, &sys, &q0);
    let t_start = Instant::now();
    let (mut render_s, mut valid_sum) = (0.0, 0.0);
    for i in 0..args.frames {
        let (pan, tilt) = head[i % head.len()];
        let q = SystemModel::compose_q([pan, tilt], &arm, GRIPPER_OPENING_M);
        render_scene.set_robot(&sys, &inst.robot.t_world_base, &q);
        let t0 = Instant::now();
        let pose = inst.robot.t_world_base * device.t_root_ir(&sys, &q);
        let (frame, truth) = renderer
            .capture(
                &kinect,
                &render_scene,
                &pose,
                i as u64,
                i as f64 * FRAME_PERIOD_S,
                joint_state(&sys, &q),
            )
            .with_context(|| format!("rendering frame {i}"))?;
        render_s += t0.elapsed().as_secs_f64();
        let valid = frame.depth_mm.pixels().filter(|p| p[0] > 0).count() as f64 / frame.depth_mm.len() as f64;
        valid_sum += valid;
        tracing::debug!(frame = i, pan, tilt, valid_depth = valid, "captured");
        writer
            .write(&frame, &truth)
            .with_context(|| format!("writing frame {i} to {}", args.out.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n = args.frames as f64;
    Ok(RenderSummary {
        scene: inst.name.clone(),
        frames: args.frames,
        out: args.out.clone(),
        seed: args.seed,
        noise: !args.no_noise,
        backend: args.backend,
        renderer: renderer.describe(),
        triangles: render_scene.num_triangles(),
        valid_depth_percent: 100.0 * valid_sum / n,
        ms_per_frame_render: 1e3 * render_s / n,
        ms_per_frame_total: 1e3 * t_start.elapsed().as_secs_f64() / n,
    })
}
