//! `dsr validate --traj FILE --scene SCENE [--json] [--svg OUT]`: checks a joint trajectory (JSON or CSV)
//! against the robot model and a scene before it goes to a robot; prints every violation and exits non-zero
//! if there is any.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use planning::trajectory::io;
use planning::validate::{write_svg, PlotLimits, Validator};
use scenes::Scene;

/// Arguments of `dsr validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Trajectory file: `.csv` (header `time_s,<joint>...[,vel:<joint>...]`) or JSON
    /// (`{"joint_names": [...], "points": [{"time_s", "positions", "velocities"?}]}`); seconds, radians.
    #[arg(long)]
    pub traj: PathBuf,
    /// Scene name (builtin) or scene TOML file: robot placement and obstacles.
    #[arg(long)]
    pub scene: String,
    /// Scene seed (random placements).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where to write the SVG plot of positions/velocities with limits (default: next to the trajectory).
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Collision margin (m).
    #[arg(long, default_value_t = 0.005)]
    pub margin: f64,
    /// Acceleration limit for every joint (rad/s²).
    #[arg(long)]
    pub accel_limit: Option<f64>,
    /// Jerk limit for every joint (rad/s³).
    #[arg(long)]
    pub jerk_limit: Option<f64>,
    /// Payload held at the TCP (kg), for the gravity-torque check.
    #[arg(long, default_value_t = 0.0)]
    pub payload: f64,
    /// Intended contacts, `BODY_PREFIX:OBJECT` (e.g. `left_:cap`), repeatable.
    #[arg(long = "allow")]
    pub allow: Vec<String>,
}

/// Runs `dsr validate`; returns an error (non-zero exit) on any violation.
pub fn run(args: &ValidateArgs) -> anyhow::Result<()> {
    let traj = io::load(&args.traj)?;
    let scene = Scene::resolve(&args.scene)
        .with_context(|| format!("scene '{}'", args.scene))?
        .instantiate(args.seed)
        .with_context(|| format!("instantiating scene '{}'", args.scene))?;
    let mut validator = Validator::for_scene(&scene)?;
    {
        let c = validator.config_mut();
        c.collision_margin_m = args.margin;
        c.payload_kg = args.payload;
        if let Some(a) = args.accel_limit {
            c.limits.acceleration.iter_mut().for_each(|x| *x = a);
        }
        if let Some(j) = args.jerk_limit {
            c.limits.jerk.iter_mut().for_each(|x| *x = j);
        }
    }
    for spec in &args.allow {
        let (body, object) =
            spec.split_once(':').with_context(|| format!("--allow '{spec}': expected BODY_PREFIX:OBJECT"))?;
        if validator.world_mut().allow_contact(body, object) == 0 {
            anyhow::bail!("--allow '{spec}': no robot body starting with '{body}' or no object '{object}'");
        }
    }
    let report = validator.validate(&traj);
    let svg = args.svg.clone().unwrap_or_else(|| args.traj.with_extension("svg"));
    // Plot limits in the trajectory's column order (joints it does not know get none).
    let chain = &validator.arm().chain_tcp;
    let (mut lower, mut upper, mut velocity) = (Vec::new(), Vec::new(), Vec::new());
    for name in &traj.joint_names {
        match chain.joints.iter().position(|j| &j.name == name) {
            Some(k) => {
                lower.push(chain.joints[k].lower);
                upper.push(chain.joints[k].upper);
                velocity.push(validator.config().limits.velocity[k]);
            }
            None => {
                lower.push(f64::NAN);
                upper.push(f64::NAN);
                velocity.push(f64::NAN);
            }
        }
    }
    let limits = PlotLimits { lower, upper, velocity };
    let plot = if limits.lower.iter().all(|x| x.is_finite()) {
        write_svg(&svg, &traj, &limits, Some(&report)).map(|_| Some(svg.display().to_string()))?
    } else {
        None
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "report": report, "plot": plot }))?);
    } else {
        println!("{report}");
        if let Some(p) = &plot {
            println!("plot: {p}");
        }
    }
    if report.passed() {
        Ok(())
    } else {
        anyhow::bail!("{}: {} violation(s)", args.traj.display(), report.violations.len())
    }
}
