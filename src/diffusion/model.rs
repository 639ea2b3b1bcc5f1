//! A trained diffusion model: the network, its schedule, the per-joint normalisation and the robot it was trained
//! for, in one file.
//!
//! # File format (`.dm`)
//! `RMPLAN-DM1\n`, then a little-endian u64 byte count and that many bytes of JSON ([`ModelInfo`]), then a u64
//! byte count and the network's weights as a burnpack record (burn's own format). See [`Normalization`] for how
//! trajectories are represented.

use std::path::Path;

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

use crate::diffusion::dataset::{TrajectoryDataset, MAX_HORIZON};
use crate::diffusion::network::{TemporalUNet, UNetConfig};
use crate::diffusion::schedule::NoiseSchedule;
use crate::error::{Error, Result};
use crate::robot::RobotModel;

pub const MAGIC: &[u8] = b"RMPLAN-DM1\n";
pub const DEFAULT_STEPS: usize = 25;
/// Smallest normalisation half-range (rad or m): a joint that never moves in the data is not divided by zero.
const MIN_SCALE: f64 = 1e-3;

/// How trajectories enter the network. The network denoises each waypoint's change from the start,
/// `Δ_i = q_i − q_0`, scaled per joint by twice its standard deviation over the data (`x_i = Δ_i / motion_scale`;
/// the range would let the few wrist turns of 2π squeeze every other motion), so the start is
/// imposed by construction (`x_0 = 0` at every step); the start itself is a conditioning input, scaled to [−1, 1]
/// over the data's starts (`c = (q_0 − start_offset) / start_scale`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    pub start_offset: Vec<f64>,
    pub start_scale: Vec<f64>,
    pub motion_scale: Vec<f64>,
    /// The data's largest |x| per joint: predictions of the clean trajectory are clipped to it.
    pub motion_limit: Vec<f64>,
}

impl Normalization {
    pub fn from_data(data: &TrajectoryDataset) -> Normalization {
        let (n, h) = (data.info.dof(), data.info.horizon);
        let mut lo = vec![f64::INFINITY; n];
        let mut hi = vec![f64::NEG_INFINITY; n];
        let mut motion = vec![0.0f64; n];
        let mut squares = vec![0.0f64; n];
        for trajectory in data.trajectories.chunks_exact(h * n) {
            let start = &trajectory[..n];
            for k in 0..n {
                lo[k] = lo[k].min(start[k] as f64);
                hi[k] = hi[k].max(start[k] as f64);
            }
            for waypoint in trajectory.chunks_exact(n) {
                for k in 0..n {
                    let d = (waypoint[k] - start[k]) as f64;
                    motion[k] = motion[k].max(d.abs());
                    squares[k] += d * d;
                }
            }
        }
        let samples = (data.trajectories.len() / n).max(1) as f64;
        let scale: Vec<f64> = squares.iter().map(|q| (2.0 * (q / samples).sqrt()).max(MIN_SCALE)).collect();
        Normalization {
            start_offset: lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect(),
            start_scale: lo.iter().zip(&hi).map(|(a, b)| (0.5 * (b - a)).max(MIN_SCALE)).collect(),
            motion_scale: scale.clone(),
            motion_limit: motion.iter().zip(&scale).map(|(m, s)| (m / s).max(1.0)).collect(),
        }
    }

    /// The conditioning input for start `q0`.
    pub fn start_unit(&self, k: usize, q0: f64) -> f64 {
        (q0 - self.start_offset[k]) / self.start_scale[k]
    }

    /// Whether a start lies within the data's range of starts.
    pub fn start_is_inside(&self, q0: &[f64]) -> bool {
        q0.iter().enumerate().all(|(k, v)| self.start_unit(k, *v).abs() <= 1.0)
    }

    pub fn motion_unit(&self, k: usize, q: f64, q0: f64) -> f64 {
        (q - q0) / self.motion_scale[k]
    }

    pub fn to_joint(&self, k: usize, x: f64, q0: f64) -> f64 {
        q0 + self.motion_scale[k] * x
    }

    fn is_consistent(&self, n: usize) -> bool {
        let all = || self.start_offset.iter().chain(&self.start_scale).chain(&self.motion_scale);
        self.start_offset.len() == n
            && self.start_scale.len() == n
            && self.motion_scale.len() == n
            && self.motion_limit.len() == n
            && all().chain(&self.motion_limit).all(|v| v.is_finite())
            && self.start_scale.iter().chain(&self.motion_scale).all(|s| *s > 0.0)
    }
}

/// How the model was trained (for the record; not used by sampling).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    pub steps: u64,
    pub batch: usize,
    pub learning_rate: f64,
    pub seed: u64,
    pub ema_decay: f64,
    pub final_loss: f64,
    pub seconds: f64,
    pub data: String,
    pub data_count: usize,
}

/// The JSON header of a model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    pub robot: String,
    pub base: String,
    pub tip: String,
    pub joint_names: Vec<String>,
    pub horizon: usize,
    pub diffusion_steps: usize,
    pub network: UNetConfig,
    pub normalization: Normalization,
    pub training: TrainingRecord,
    /// dm-rm's RM guidance weight λ₁ for this model where the user gives none: the guidance shifts waypoints in
    /// the model's units, so its weight is tuned per model (absent: the planner's default, the UR5 model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rm_guidance: Option<f64>,
}

#[derive(Debug)]
pub struct DiffusionModel {
    pub info: ModelInfo,
    pub network: TemporalUNet,
    pub schedule: NoiseSchedule,
}

impl DiffusionModel {
    /// A fresh (untrained) model for this data.
    pub fn new(data: &TrajectoryDataset, network: UNetConfig, seed: u64, device: &Device) -> Result<DiffusionModel> {
        network.validate().map_err(Error::Invalid)?;
        if network.dof != data.info.dof() {
            return Err(Error::Invalid(format!("network for {} joints, data has {}", network.dof, data.info.dof())));
        }
        if !data.info.horizon.is_multiple_of(network.horizon_divisor()) {
            return Err(Error::Invalid(format!(
                "the horizon ({}) must be a multiple of {}",
                data.info.horizon,
                network.horizon_divisor()
            )));
        }
        let info = ModelInfo {
            robot: data.info.robot.clone(),
            base: data.info.base.clone(),
            tip: data.info.tip.clone(),
            joint_names: data.info.joint_names.clone(),
            horizon: data.info.horizon,
            diffusion_steps: DEFAULT_STEPS,
            normalization: Normalization::from_data(data),
            network: network.clone(),
            training: TrainingRecord::default(),
            rm_guidance: None,
        };
        Ok(DiffusionModel { network: network.init(seed, device), schedule: NoiseSchedule::cosine(DEFAULT_STEPS), info })
    }

    pub fn dof(&self) -> usize {
        self.info.joint_names.len()
    }

    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let header = serde_json::to_vec(&self.info).map_err(|e| Error::Invalid(format!("model header: {e}")))?;
        let weights = self
            .network
            .clone()
            .into_record()
            .into_bytes()
            .map_err(|e| Error::Invalid(format!("model weights: {e}")))?;
        let mut bytes = Vec::with_capacity(MAGIC.len() + 16 + header.len() + weights.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&(header.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&header);
        bytes.extend_from_slice(&(weights.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&weights);
        Ok(bytes)
    }

    pub fn read(path: &Path, device: &Device) -> Result<DiffusionModel> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io { path: path.to_path_buf(), reason: e.to_string() })?;
        Self::from_bytes(&bytes, device).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason: format!("not a usable rmplan diffusion model: {reason}"),
        })
    }

    pub fn from_bytes(bytes: &[u8], device: &Device) -> std::result::Result<DiffusionModel, String> {
        let rest = bytes.strip_prefix(MAGIC).ok_or("it does not start with RMPLAN-DM1")?;
        let (header, rest) = take_block(rest, "header")?;
        let info: ModelInfo = serde_json::from_slice(header).map_err(|e| format!("bad header: {e}"))?;
        let (weights, rest) = take_block(rest, "weights")?;
        if !rest.is_empty() {
            return Err(format!("{} bytes after the weights", rest.len()));
        }
        info.network.validate()?;
        let n = info.joint_names.len();
        let consistent = info.network.dof == n
            && info.normalization.is_consistent(n)
            && (2..=MAX_HORIZON).contains(&info.horizon)
            && info.horizon.is_multiple_of(info.network.horizon_divisor())
            && (1..=1000).contains(&info.diffusion_steps)
            && info.rm_guidance.is_none_or(|w| w.is_finite() && w >= 0.0);
        if !consistent {
            return Err(
                "the header's joint count, normalisation, horizon, step count or RM guidance weight are inconsistent"
                    .into(),
            );
        }
        // Sizes against the weights before anything is allocated: four bytes per value at least.
        let values = info.network.parameter_count();
        if weights.len() / 4 < values {
            return Err(format!(
                "the header's network has {values} values, the weights hold at most {}",
                weights.len() / 4
            ));
        }
        let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(weights.to_vec()))
            .map_err(|e| format!("bad weights: {e}"))?;
        let network = info
            .network
            .init(0, device)
            .try_load_record(record)
            .map_err(|e| format!("the weights do not fit the network: {e}"))?;
        let mut finite = FiniteCheck(true);
        network.visit(&mut finite);
        if !finite.0 {
            return Err("the weights have NaN or infinite values".into());
        }
        Ok(DiffusionModel { schedule: NoiseSchedule::cosine(info.diffusion_steps), network, info })
    }

    /// The model must be for this chain: same joints in the same order.
    pub fn check_robot(&self, model: &RobotModel) -> Result<()> {
        if self.info.joint_names != model.joint_names() {
            return Err(Error::Invalid(format!(
                "the diffusion model was trained for {} with joints [{}], not for this chain [{}]",
                self.info.robot,
                self.info.joint_names.join(", "),
                model.joint_names().join(", ")
            )));
        }
        Ok(())
    }
}

/// Whether every parameter is finite (a NaN weight would make every sample NaN, reported far from its cause).
struct FiniteCheck(bool);

impl burn::module::ModuleVisitor for FiniteCheck {
    fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<burn::tensor::Tensor<D>>) {
        if self.0 {
            let values = param.val().into_data();
            self.0 = values.iter::<f32>().all(f32::is_finite);
        }
    }
}

fn take_block<'a>(bytes: &'a [u8], what: &str) -> std::result::Result<(&'a [u8], &'a [u8]), String> {
    let truncated = || format!("truncated ({what})");
    let len: [u8; 8] = bytes.get(..8).ok_or_else(truncated)?.try_into().expect("8 bytes");
    let len = usize::try_from(u64::from_le_bytes(len)).map_err(|_| truncated())?;
    let end = 8usize.checked_add(len).ok_or_else(truncated)?;
    let block = bytes.get(8..end).ok_or_else(truncated)?;
    Ok((block, &bytes[end..]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::training::tests::{tiny_data, tiny_network};

    #[test]
    fn file_round_trip_and_bad_files() {
        let device = Device::flex();
        let data = tiny_data(4, 16, 3);
        let model = DiffusionModel::new(&data, tiny_network(3), 0, &device).unwrap();
        let bytes = model.to_bytes().unwrap();
        let back = DiffusionModel::from_bytes(&bytes, &device).unwrap();
        assert_eq!(back.info, model.info);
        assert_eq!(back.schedule, model.schedule);
        // Same weights: the same output.
        let x = burn::tensor::Tensor::<3>::ones([1, 16, 3], &device);
        let c = burn::tensor::Tensor::<2>::ones([1, 3], &device);
        let (a, b) = (model.network.forward(x.clone(), c.clone(), &[3]), back.network.forward(x, c, &[3]));
        let diff: f32 = (a - b).abs().max().into_scalar::<f32>();
        assert!(diff < 1e-6);
        for cut in [0, 5, 20, bytes.len() / 2, bytes.len() - 1] {
            let error = DiffusionModel::from_bytes(&bytes[..cut], &device).err().unwrap();
            assert!(error.contains("truncated") || error.contains("RMPLAN-DM1") || error.contains("bad"), "{error}");
        }
        assert!(DiffusionModel::from_bytes(b"RMPLAN-DM1\n\x02\0\0\0\0\0\0\0{}", &device).is_err());
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(DiffusionModel::from_bytes(&longer, &device).unwrap_err().contains("after the weights"));
        // A header that does not fit the weights (another network size).
        let weights_at = MAGIC.len() + 8 + serde_json::to_vec(&model.info).unwrap().len();
        let with_dim = |dim: usize| {
            let mut other = model.info.clone();
            other.network.dim = dim;
            let header = serde_json::to_vec(&other).unwrap();
            let mut swapped = MAGIC.to_vec();
            swapped.extend((header.len() as u64).to_le_bytes());
            swapped.extend(&header);
            swapped.extend(&bytes[weights_at..]);
            DiffusionModel::from_bytes(&swapped, &device).unwrap_err()
        };
        let error = with_dim(16);
        assert!(error.contains("the weights hold at most"), "{error}");
        // Fewer values than the weights: the sizes pass, the record does not fit.
        let error = with_dim(4);
        assert!(error.contains("do not fit"), "{error}");
        // The model's own RM guidance weight: kept through a file, refused where it is no weight.
        let with_guidance = |weight: f64| {
            let mut other = DiffusionModel::from_bytes(&bytes, &device).unwrap();
            other.info.rm_guidance = Some(weight);
            DiffusionModel::from_bytes(&other.to_bytes().unwrap(), &device)
        };
        assert_eq!(with_guidance(0.5).unwrap().info.rm_guidance, Some(0.5));
        assert!(model.info.rm_guidance.is_none() && !String::from_utf8_lossy(&bytes).contains("rm_guidance"));
        for bad in [-1.0, -1e-9] {
            assert!(with_guidance(bad).unwrap_err().contains("RM guidance weight"), "{bad}");
        }
    }

    /// Turns every weight into NaN.
    struct Poison;

    impl burn::module::ModuleMapper for Poison {
        fn map_float<const D: usize>(
            &mut self,
            param: burn::module::Param<burn::tensor::Tensor<D>>,
        ) -> burn::module::Param<burn::tensor::Tensor<D>> {
            param.map(|t| t.mul_scalar(f32::NAN))
        }
    }

    #[test]
    fn nan_weights_are_refused_on_load() {
        let device = Device::flex();
        let mut model = DiffusionModel::new(&tiny_data(4, 16, 3), tiny_network(3), 0, &device).unwrap();
        model.network = model.network.map(&mut Poison);
        let error = DiffusionModel::from_bytes(&model.to_bytes().unwrap(), &device).unwrap_err();
        assert!(error.contains("NaN"), "{error}");
    }
}
