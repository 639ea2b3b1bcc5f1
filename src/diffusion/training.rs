//! Training the noise predictor with the simplified DDPM loss (Ho et al. 2020; the paper's Eq. 4):
//! `‖ε − ε_θ(√ᾱ_t τ_0 + √(1 − ᾱ_t) ε, t)‖²`, t uniform in 1..=T.
//!
//! The first waypoint of the noisy trajectory is set to its clean value and left out of the loss, exactly as
//! sampling imposes the start configuration (inpainting). Adam, a learning rate that is constant or falls by a
//! cosine to a floor (`lr_floor`) over the run, and an exponential moving average (EMA) of the weights, which is
//! what is saved. Deterministic per seed: batches, steps and noise
//! come from one ChaCha stream, the initial weights from the backend's seeded generator.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::diffusion::dataset::TrajectoryDataset;
use crate::diffusion::model::{DiffusionModel, ModelInfo};
use crate::diffusion::network::TemporalUNet;
use crate::diffusion::schedule::NoiseSchedule;
use crate::error::{Error, Result};

#[derive(Clone, Debug)]
pub struct TrainSettings {
    pub steps: u64,
    pub batch: usize,
    pub learning_rate: f64,
    /// The learning rate at the last step, as a fraction of `learning_rate` (a cosine between them; 1: constant).
    pub lr_floor: f64,
    pub seed: u64,
    pub ema_decay: f64,
    /// EMA updates every this many steps, with the decay warmed up as `min(decay, (1 + u) / (10 + u))` after u
    /// updates, so the average follows the fast early changes and short runs are not left with stale weights.
    pub ema_every: u64,
    /// Threads that share each batch (data parallel: each runs the forward and backward pass on its slice and
    /// the gradients are summed). The CPU backend's kernels stay on one core at this network's sizes, so on
    /// the CPU this is the core count; on a GPU one. Not part of the model: the gradient is the same sum.
    pub workers: usize,
}

impl TrainSettings {
    /// 6,000 steps with the rate falling by a cosine to 0.1 × at the last: 777 s on the two cores (each takes half
    /// of every batch), and the model passes the shipped UR5 model's tests, smoothness included (BENCHMARKS.md,
    /// issue 21). The shipped model was trained with 10,000 steps at a constant rate (`--lr-floor 1`), 48 min on
    /// one core; 4,000 steps with the decay were 8.5% rougher than the data.
    pub const DEFAULT_STEPS: u64 = 6_000;
    pub const DEFAULT_LR_FLOOR: f64 = 0.1;
    pub const DEFAULT_BATCH: usize = 64;
    /// Higher than Diffuser's 2e-4: with a CPU budget of several thousand steps, 1e-3 reaches a loss at step 100
    /// that 2e-4 reaches only after several hundred (measured in BENCHMARKS.md).
    pub const DEFAULT_LEARNING_RATE: f64 = 1e-3;
    /// The EMA's decay per update (every `ema_every` steps): an average over the last ~2,000 steps.
    pub const DEFAULT_EMA_DECAY: f64 = 0.995;
    pub const MAX_BATCH: usize = 4096;
    pub const MAX_STEPS: u64 = 100_000_000;

    pub fn new(steps: u64) -> TrainSettings {
        TrainSettings {
            steps,
            batch: Self::DEFAULT_BATCH,
            learning_rate: Self::DEFAULT_LEARNING_RATE,
            lr_floor: Self::DEFAULT_LR_FLOOR,
            seed: 0,
            ema_decay: Self::DEFAULT_EMA_DECAY,
            ema_every: 10,
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }

    /// The learning rate of step `k` (1..=steps) of this run: a cosine from `learning_rate` to
    /// `lr_floor × learning_rate` at the last step.
    pub fn learning_rate_at(&self, k: u64) -> f64 {
        let progress = if self.steps <= 1 { 1.0 } else { (k.saturating_sub(1)) as f64 / (self.steps - 1) as f64 };
        let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress.min(1.0)).cos());
        self.learning_rate * (self.lr_floor + (1.0 - self.lr_floor) * cosine)
    }

    pub fn validate(&self) -> Result<()> {
        if self.steps == 0 || self.steps > Self::MAX_STEPS {
            return Err(Error::Invalid(format!("--steps must be 1..{}, got {}", Self::MAX_STEPS, self.steps)));
        }
        if self.batch == 0 || self.batch > Self::MAX_BATCH {
            return Err(Error::Invalid(format!("--batch must be 1..{}, got {}", Self::MAX_BATCH, self.batch)));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0 && self.learning_rate < 1.0) {
            return Err(Error::Invalid(format!("--lr must be in (0, 1), got {}", self.learning_rate)));
        }
        if !(self.lr_floor.is_finite() && self.lr_floor > 0.0 && self.lr_floor <= 1.0) {
            return Err(Error::Invalid(format!("--lr-floor must be in (0, 1], got {}", self.lr_floor)));
        }
        if self.workers == 0 {
            return Err(Error::Invalid("training needs at least one worker thread".into()));
        }
        if !(0.0..1.0).contains(&self.ema_decay) || self.ema_every == 0 {
            return Err(Error::Invalid("the EMA decay must be in [0, 1) and its period positive".into()));
        }
        Ok(())
    }
}

/// What the caller sees after each step.
pub struct StepReport<'a> {
    pub step: u64,
    pub loss: f64,
    /// The EMA network (what would be saved now) and the model's header.
    pub ema: &'a TemporalUNet,
    pub info: &'a ModelInfo,
    pub settings: &'a TrainSettings,
    pub data_count: usize,
}

impl StepReport<'_> {
    /// The model as it would be saved after this step.
    pub fn snapshot(&self) -> DiffusionModel {
        let mut info = self.info.clone();
        record(&mut info, self.settings, self.step, self.loss, self.data_count);
        DiffusionModel { schedule: NoiseSchedule::cosine(info.diffusion_steps), network: self.ema.clone(), info }
    }
}

/// Every float parameter, flattened, in visiting order.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        let count = value.dims().iter().product::<usize>();
        self.0.push(value.reshape([count]));
    }
}

/// `p ← decay · p + (1 − decay) · other`, parameter by parameter in visiting order.
struct Blend {
    others: std::vec::IntoIter<Tensor<1>>,
    decay: f64,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let other = self.others.next().expect("same network structure");
        let decay = self.decay;
        param.map(|p| {
            let dims = p.dims();
            p * decay + other.reshape(dims) * (1.0 - decay)
        })
    }
}

/// Adds one slice's gradients into the batch's, parameter by parameter.
struct AddGradients<'a> {
    total: &'a mut GradientsParams,
    other: GradientsParams,
}

impl ModuleVisitor for AddGradients<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let Some(slice) = self.other.remove::<D>(param.id) else { return };
        let sum = match self.total.remove::<D>(param.id) {
            Some(so_far) => so_far + slice,
            None => slice,
        };
        self.total.register::<D>(param.id, sum);
    }
}

/// `workers` contiguous slices of a batch of `batch`, as even as they come (none empty).
fn batch_slices(batch: usize, workers: usize) -> Vec<(usize, usize)> {
    let parts = workers.clamp(1, batch.max(1));
    (0..parts).map(|k| (k * batch / parts, (k + 1) * batch / parts)).collect()
}

fn blend(ema: TemporalUNet, current: &TemporalUNet, decay: f64) -> TemporalUNet {
    let mut collect = Collect(Vec::new());
    current.visit(&mut collect);
    ema.map(&mut Blend { others: collect.0.into_iter(), decay })
}

/// Train `model` (fresh or resumed) on `data`; `report` is called after every step. Returns the model with the EMA
/// weights and its training record updated.
pub fn train(
    model: DiffusionModel,
    data: &TrajectoryDataset,
    settings: &TrainSettings,
    device: &Device,
    report: &mut dyn FnMut(&StepReport) -> Result<()>,
) -> Result<DiffusionModel> {
    settings.validate()?;
    model.check_data(data)?;
    let (h, n) = (model.info.horizon, model.dof());
    let DiffusionModel { mut info, network, schedule } = model;
    let count = data.count();
    // The data in model units, once.
    let norm = &info.normalization;
    let mut unit: Vec<f32> = Vec::with_capacity(data.trajectories.len());
    let mut starts: Vec<f32> = Vec::with_capacity(count * n);
    for trajectory in data.trajectories.chunks_exact(h * n) {
        let q0 = &trajectory[..n];
        starts.extend((0..n).map(|k| norm.start_unit(k, q0[k] as f64) as f32));
        for w in trajectory.chunks_exact(n) {
            unit.extend((0..n).map(|k| norm.motion_unit(k, w[k] as f64, q0[k] as f64) as f32));
        }
    }
    let steps_total = schedule.steps();
    // The loss ignores the imposed first waypoint.
    let mut mask_values = vec![1.0f32; h * n];
    mask_values[..n].iter_mut().for_each(|v| *v = 0.0);
    let autodiff = device.clone().autodiff();
    let mask = Tensor::<1>::from_floats(mask_values.as_slice(), &autodiff).reshape([1, h, n]);
    let loss_norm = 1.0 / (settings.batch * (h - 1) * n) as f64;

    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let first_step = info.training.steps;
    let mut network = network.fork(&autodiff).train();
    let mut ema = network.valid();
    let mut optimizer = AdamConfig::new().init();
    let (b, len) = (settings.batch, h * n);
    let mut clean = vec![0.0f32; b * len];
    let mut start_batch = vec![0.0f32; b * n];
    let mut noisy = vec![0.0f32; b * len];
    let mut noise = vec![0.0f32; b * len];
    let mut t_batch = vec![0usize; b];
    let mut last_loss = f64::NAN;
    for step in first_step + 1..=first_step + settings.steps {
        for j in 0..b {
            let i = rng.random_range(0..count);
            clean[j * len..(j + 1) * len].copy_from_slice(&unit[i * len..(i + 1) * len]);
            start_batch[j * n..(j + 1) * n].copy_from_slice(&starts[i * n..(i + 1) * n]);
            let t = rng.random_range(1..=steps_total);
            t_batch[j] = t;
            let (a, s) = schedule.forward_coefficients(t);
            for e in 0..len {
                let eps: f32 = rng.sample(StandardNormal);
                noise[j * len + e] = eps;
                // The start waypoint stays clean (zero motion: it is imposed when sampling).
                noisy[j * len + e] =
                    if e < n { clean[j * len + e] } else { a as f32 * clean[j * len + e] + s as f32 * eps };
            }
        }
        // Slices of the batch, one per worker, each through a replica with its own autodiff graph (replicas
        // sharing parameter nodes would share one locked graph); the loss is a sum, so are the gradients.
        let slices = batch_slices(b, settings.workers);
        // On rayon's pool, so that the kernels' own parallel loops run on the same threads instead of queueing.
        let replicas: Vec<TemporalUNet> = slices.iter().map(|_| network.valid().train()).collect();
        let slice_results: Vec<(f64, GradientsParams)> = slices
            .par_iter()
            .zip(replicas.into_par_iter())
            .map(|(&(from, to), replica)| {
                let m = to - from;
                let x = Tensor::<1>::from_floats(&noisy[from * len..to * len], &autodiff).reshape([m, h, n]);
                let target = Tensor::<1>::from_floats(&noise[from * len..to * len], &autodiff).reshape([m, h, n]);
                let start = Tensor::<1>::from_floats(&start_batch[from * n..to * n], &autodiff).reshape([m, n]);
                let predicted = replica.forward(x, start, &t_batch[from..to]);
                let error = (predicted - target) * mask.clone();
                let loss = (error.clone() * error).sum() * loss_norm;
                let value = loss.clone().into_scalar::<f32>() as f64;
                (value, GradientsParams::from_grads(loss.backward(), &replica))
            })
            .collect();
        let mut loss_value = 0.0;
        let mut grads = GradientsParams::new();
        for (value, slice_grads) in slice_results {
            loss_value += value;
            network.visit(&mut AddGradients { total: &mut grads, other: slice_grads });
        }
        if !loss_value.is_finite() {
            return Err(Error::Invalid(format!("training diverged at step {step} (loss {loss_value})")));
        }
        network = optimizer.step(settings.learning_rate_at(step - first_step), network, grads);
        if step % settings.ema_every == 0 {
            let updates = ((step - first_step) / settings.ema_every) as f64;
            let decay = settings.ema_decay.min((1.0 + updates) / (10.0 + updates));
            ema = blend(ema, &network.valid(), decay);
        }
        last_loss = loss_value;
        report(&StepReport { step, loss: loss_value, ema: &ema, info: &info, settings, data_count: count })?;
    }
    record(&mut info, settings, first_step + settings.steps, last_loss, count);
    Ok(DiffusionModel { network: ema, schedule, info })
}

fn record(info: &mut ModelInfo, settings: &TrainSettings, steps: u64, loss: f64, data_count: usize) {
    let record = &mut info.training;
    record.steps = steps;
    record.batch = settings.batch;
    record.learning_rate = settings.learning_rate;
    record.seed = settings.seed;
    record.ema_decay = settings.ema_decay;
    record.final_loss = loss;
    record.data_count = data_count;
}

impl DiffusionModel {
    /// The data must be for the model's joints and horizon.
    pub fn check_data(&self, data: &TrajectoryDataset) -> Result<()> {
        if data.info.joint_names != self.info.joint_names || data.info.horizon != self.info.horizon {
            return Err(Error::Invalid(format!(
                "the data ({} waypoints of [{}]) does not match the model ({} waypoints of [{}])",
                data.info.horizon,
                data.info.joint_names.join(", "),
                self.info.horizon,
                self.info.joint_names.join(", ")
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::diffusion::dataset::{DatasetInfo, TrajectoryDataset};
    use crate::diffusion::network::UNetConfig;

    /// Smooth synthetic trajectories: each joint a random line plus a small bump.
    pub(crate) fn tiny_data(count: usize, horizon: usize, dof: usize) -> TrajectoryDataset {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut trajectories = Vec::new();
        for _ in 0..count {
            let (a, b): (Vec<f64>, Vec<f64>) =
                (0..dof).map(|_| (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).unzip();
            for i in 0..horizon {
                let s = i as f64 / (horizon - 1) as f64;
                for k in 0..dof {
                    trajectories.push((a[k] + (b[k] - a[k]) * s + 0.1 * (std::f64::consts::PI * s).sin()) as f32);
                }
            }
        }
        TrajectoryDataset {
            info: DatasetInfo {
                robot: "toy".into(),
                urdf: "toy.urdf".into(),
                base: "base".into(),
                tip: "tip".into(),
                joint_names: (0..dof).map(|k| format!("j{k}")).collect(),
                horizon,
                seed: 0,
            },
            trajectories,
            endpoints: vec![0.0; count * 6],
        }
    }

    pub(crate) fn tiny_network(dof: usize) -> UNetConfig {
        UNetConfig { dof, dim: 8, multipliers: vec![1, 2], kernel: 5, groups: 4 }
    }

    fn run(seed: u64, steps: u64) -> (Vec<f64>, DiffusionModel) {
        run_on(seed, steps, 1)
    }

    fn run_on(seed: u64, steps: u64, workers: usize) -> (Vec<f64>, DiffusionModel) {
        let data = tiny_data(64, 16, 3);
        let device = Device::flex();
        let model = DiffusionModel::new(&data, tiny_network(3), seed, &device).unwrap();
        let mut settings = TrainSettings::new(steps);
        settings.batch = 16;
        settings.seed = seed;
        settings.learning_rate = 3e-3;
        settings.workers = workers;
        settings.lr_floor = 1.0;
        let mut losses = Vec::new();
        let model = train(model, &data, &settings, &device, &mut |r| {
            losses.push(r.loss);
            Ok(())
        })
        .unwrap();
        (losses, model)
    }

    #[test]
    fn the_learning_rate_falls_by_a_cosine_to_its_floor() {
        let settings = TrainSettings { learning_rate: 1e-3, lr_floor: 0.1, ..TrainSettings::new(101) };
        assert!((settings.learning_rate_at(1) - 1e-3).abs() < 1e-15);
        assert!((settings.learning_rate_at(51) - 0.55e-3).abs() < 1e-15);
        assert!((settings.learning_rate_at(101) - 1e-4).abs() < 1e-15);
        assert!((1..101).all(|k| settings.learning_rate_at(k + 1) < settings.learning_rate_at(k)));
        let constant = TrainSettings { lr_floor: 1.0, ..settings.clone() };
        assert!((1..=101).all(|k| constant.learning_rate_at(k) == 1e-3));
        for bad in [0.0, 1.5, f64::NAN] {
            let e = TrainSettings { lr_floor: bad, ..settings.clone() }.validate().unwrap_err().to_string();
            assert!(e.contains("--lr-floor"), "{e}");
        }
    }

    #[test]
    fn a_tiny_model_lowers_its_loss_and_training_is_deterministic() {
        let (losses, model) = run(5, 120);
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        let (first, last) = (mean(&losses[..20]), mean(&losses[100..]));
        assert!(last < 0.6 * first, "loss {first:.3} -> {last:.3}");
        assert_eq!(model.info.training.steps, 120);
        assert!((model.info.training.final_loss - losses[119]).abs() < 1e-12);
        let (again, _) = run(5, 120);
        assert_eq!(again, losses, "same seed, same losses");
        let (other, _) = run(6, 120);
        assert_ne!(other, losses);
    }

    #[test]
    fn batches_split_evenly_among_the_workers() {
        assert_eq!(batch_slices(64, 2), vec![(0, 32), (32, 64)]);
        assert_eq!(batch_slices(5, 3), vec![(0, 1), (1, 3), (3, 5)]);
        assert_eq!(batch_slices(2, 8), vec![(0, 1), (1, 2)], "never an empty slice");
        assert_eq!(batch_slices(7, 1), vec![(0, 7)]);
    }

    #[test]
    fn workers_sharing_the_batch_train_the_same_network() {
        // The gradient is a sum over the batch, so slicing it changes only the order of float additions.
        let (alone, one) = run_on(5, 30, 1);
        let (shared, two) = run_on(5, 30, 3);
        for (a, b) in alone.iter().zip(&shared) {
            assert!((a - b).abs() <= 1e-4 * a.abs().max(1e-3), "losses {a} and {b}");
        }
        let weights = |m: &DiffusionModel| {
            let mut collect = Collect(Vec::new());
            m.network.visit(&mut collect);
            collect.0.into_iter().flat_map(|t| t.into_data().iter::<f32>().collect::<Vec<f32>>()).collect::<Vec<f32>>()
        };
        let (w1, w3) = (weights(&one), weights(&two));
        assert_eq!(w1.len(), w3.len());
        let largest = w1.iter().zip(&w3).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(largest < 1e-3, "weights differ by up to {largest}");
        let e = TrainSettings { workers: 0, ..TrainSettings::new(1) }.validate().unwrap_err().to_string();
        assert!(e.contains("worker"), "{e}");
    }

    #[test]
    fn bad_settings_and_mismatched_data_are_refused() {
        let data = tiny_data(8, 16, 3);
        let device = Device::flex();
        let model = DiffusionModel::new(&data, tiny_network(3), 0, &device).unwrap();
        let mut settings = TrainSettings::new(1);
        settings.batch = 0;
        assert!(settings.validate().unwrap_err().to_string().contains("--batch"));
        settings = TrainSettings::new(0);
        assert!(settings.validate().unwrap_err().to_string().contains("--steps"));
        settings = TrainSettings::new(1);
        settings.learning_rate = f64::NAN;
        assert!(settings.validate().is_err());
        let other = tiny_data(8, 24, 3);
        let error = train(model, &other, &TrainSettings::new(1), &device, &mut |_| Ok(())).err().unwrap();
        assert!(error.to_string().contains("does not match"), "{error}");
    }
}
