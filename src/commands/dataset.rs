//! `dsr dataset`: render a segmentation dataset of randomised oil-change scenes (see `sim::dataset`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use sim::dataset::{write_dataset, DatasetConfig};

/// Arguments of `dsr dataset`.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// Output directory (created): train/, heldout/, heldout_frames/ and dataset.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Total number of images (train + held-out).
    #[arg(long, default_value_t = 3000)]
    pub images: usize,
    /// Master seed: same seed, same dataset.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Image size WxH: 640x480 divided by an integer (the network takes 320x240).
    #[arg(long, default_value = "320x240")]
    pub size: String,
    /// Fraction of the images in the held-out split (scenes with unseen clutter and layouts).
    #[arg(long, default_value_t = 0.15)]
    pub heldout_fraction: f64,
    /// Held-out samples also written as full 640x480 Kinect frames with truth (heldout_frames/).
    #[arg(long, default_value_t = 24)]
    pub heldout_frames: usize,
    /// Print one JSON object (dataset.json) instead of the table.
    #[arg(long)]
    pub json: bool,
}

fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s.split_once('x').with_context(|| format!("--size {s}: expected WxH, e.g. 320x240"))?;
    let (w, h): (u32, u32) = (w.trim().parse()?, h.trim().parse()?);
    if w == 0 || h == 0 {
        bail!("--size {s}: width and height must be positive");
    }
    Ok((w, h))
}

/// Runs `dsr dataset`.
pub fn run(args: &DatasetArgs) -> anyhow::Result<()> {
    let (width, height) = parse_size(&args.size)?;
    let cfg = DatasetConfig {
        images: args.images,
        seed: args.seed,
        width,
        height,
        heldout_fraction: args.heldout_fraction,
        heldout_frames: args.heldout_frames,
    };
    let bar = if args.json { ProgressBar::hidden() } else { ProgressBar::new(args.images as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let summary = write_dataset(&cfg, &args.out, &|n| bar.set_position(n as u64))
        .with_context(|| format!("writing the dataset to {}", args.out.display()))?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
        return Ok(());
    }
    println!("out          {}", args.out.display());
    println!("size         {}x{}", summary.width, summary.height);
    println!("train        {} images (clutter: {})", summary.train, summary.train_clutter.join(", "));
    println!("held-out     {} images (clutter: {})", summary.heldout, summary.heldout_clutter.join(", "));
    println!(
        "time         {:.1} s ({:.0} ms/image)",
        t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64() * 1e3 / args.images.max(1) as f64
    );
    println!("class pixels (train, held-out):");
    for (i, name) in summary.classes.iter().enumerate() {
        println!(
            "  {i} {name:<12} {:6.2} % {:6.2} %",
            100.0 * summary.train_class_fraction[i],
            100.0 * summary.heldout_class_fraction[i]
        );
    }
    Ok(())
}
