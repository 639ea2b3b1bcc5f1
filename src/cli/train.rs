//! `rmplan train`: train the diffusion planner's noise predictor on a data set from `rmplan dataset`.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use super::plot::{plot_lines, Curve};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rmplan::diffusion::dataset::TrajectoryDataset;
use rmplan::diffusion::device::ComputeDevice;
use rmplan::diffusion::model::DiffusionModel;
use rmplan::diffusion::network::UNetConfig;
use rmplan::diffusion::training::{self, TrainSettings};
use rmplan::output::{sibling, Outputs};
use rmplan::{Error, Result};

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Data set (.safetensors from `rmplan dataset`).
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,
    /// The trained model (.dm).
    #[arg(long, value_name = "MODEL")]
    pub out: PathBuf,
    #[arg(long, default_value_t = TrainSettings::DEFAULT_STEPS)]
    pub steps: u64,
    #[arg(long, default_value_t = TrainSettings::DEFAULT_BATCH)]
    pub batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = TrainSettings::DEFAULT_LEARNING_RATE)]
    pub lr: f64,
    /// The learning rate falls by a cosine from --lr to this fraction of it at the last step (1: constant).
    #[arg(long, default_value_t = TrainSettings::DEFAULT_LR_FLOOR, value_name = "F")]
    pub lr_floor: f64,
    /// Decay of the weights' moving average (updated every 10 steps), which is what is saved: in [0, 1).
    #[arg(long, default_value_t = TrainSettings::DEFAULT_EMA_DECAY, value_name = "D")]
    pub ema_decay: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue training this model (its weights and normalisation; Adam's moments start afresh).
    #[arg(long, value_name = "MODEL")]
    pub resume: Option<PathBuf>,
    /// Write the model so far to OUT's stem + `.checkpoint.dm` every N steps (0: never).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub checkpoint_every: u64,
    /// Compute device: flex (burn's CPU backend, both cores), cuda or wgpu (builds with `--features cuda` or
    /// `--features wgpu` only).
    #[arg(long, default_value = "flex", value_name = "flex|cuda|wgpu")]
    pub device: String,
    /// Loss log (CSV: step, mean loss over the last 10 steps, seconds); default: OUT's stem + `.loss.csv`.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Loss curve (PNG); default: OUT's stem + `.loss.png`.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

const LOG_EVERY: u64 = 10;

pub fn run(args: &TrainArgs) -> Result<()> {
    let log = args.log.clone().unwrap_or_else(|| sibling(&args.out, ".loss.csv"));
    let plot = args.plot.clone().unwrap_or_else(|| sibling(&args.out, ".loss.png"));
    let checkpoint = sibling(&args.out, ".checkpoint.dm");
    let mut outputs = Outputs::new();
    outputs.declare(&args.out, "dm")?;
    outputs.declare(&log, "csv")?;
    outputs.declare(&plot, "png")?;
    if args.checkpoint_every > 0 {
        // Declared here so that no other output is the checkpoint; written (and committed) on its own below.
        outputs.declare(&checkpoint, "dm")?;
    }
    let compute = ComputeDevice::parse(&args.device)?;
    let settings = TrainSettings {
        steps: args.steps,
        batch: args.batch,
        learning_rate: args.lr,
        lr_floor: args.lr_floor,
        ema_decay: args.ema_decay,
        seed: args.seed,
        // A GPU takes the whole batch at once; on the CPU each core takes a slice of it.
        workers: if compute == ComputeDevice::Flex { TrainSettings::new(args.steps).workers } else { 1 },
        ..TrainSettings::new(args.steps)
    };
    settings.validate()?;
    let device = compute.device()?;
    let data = TrajectoryDataset::read(&args.data)?;
    let model = match &args.resume {
        Some(path) => DiffusionModel::read(path, &device)?,
        None => DiffusionModel::new(&data, UNetConfig::standard(data.info.dof()), args.seed, &device)?,
    };
    model.check_data(&data)?;
    let previous_seconds = model.info.training.seconds;
    let bar = ProgressBar::new(args.steps);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} step {pos}/{len}, loss {msg}, {per_sec}, eta {eta}")
            .expect("valid template"),
    );
    let t0 = Instant::now();
    let mut csv = String::from("step,loss,seconds\n");
    let mut curve: Vec<(f64, f64)> = Vec::new();
    let (mut window, mut window_len) = (0.0, 0u64);
    let mut wrote_checkpoint = false;
    let result = training::train(model, &data, &settings, &device, &mut |r| {
        window += r.loss;
        window_len += 1;
        if r.step % LOG_EVERY == 0 || window_len == args.steps {
            let mean = window / window_len as f64;
            csv.push_str(&format!("{},{mean:.6},{:.1}\n", r.step, t0.elapsed().as_secs_f64()));
            curve.push((r.step as f64, mean));
            bar.set_message(format!("{mean:.4}"));
            (window, window_len) = (0.0, 0);
        }
        bar.inc(1);
        if args.checkpoint_every > 0 && r.step % args.checkpoint_every == 0 {
            let mut out = Outputs::new();
            out.declare(&checkpoint, "dm")?;
            out.stage(&checkpoint, &r.snapshot().to_bytes()?)?;
            out.commit()?;
            wrote_checkpoint = true;
        }
        Ok(())
    });
    bar.finish_and_clear();
    let mut model = result?;
    model.info.training.seconds = previous_seconds + t0.elapsed().as_secs_f64();
    model.info.training.data = args.data.display().to_string();
    outputs.stage(&args.out, &model.to_bytes()?)?;
    outputs.stage(&log, csv.as_bytes())?;
    outputs.stage_with(&plot, |p| {
        plot_lines(p, "Training loss (mean of 10 steps)", ("step", "loss"), &[Curve { label: "loss", points: &curve }])
    })?;
    outputs.commit()?;
    // This run's checkpoint is superseded by the model; one it did not write is not its to delete.
    if wrote_checkpoint {
        let _ = std::fs::remove_file(&checkpoint);
    }
    let mut stdout = std::io::stdout();
    writeln!(
        stdout,
        "trained {} steps (batch {}) in {:.0} s on {}, final loss {:.4} -> {}",
        args.steps,
        args.batch,
        t0.elapsed().as_secs_f64(),
        args.device,
        model.info.training.final_loss,
        args.out.display()
    )
    .map_err(|e| Error::Invalid(e.to_string()))
}
