//! The noise predictor ε_θ(τ_t, t): the temporal U-Net of Janner et al. 2022 (Diffuser), which the source paper
//! uses. 1-D convolutions over the horizon (kernel 5), group norm, Mish, a sinusoidal step embedding added in
//! every residual block, two down-samplings (stride-2 convolutions) and two up-samplings (transposed
//! convolutions) with skip connections.
//!
//! The start configuration conditions the network: its `dof` values are extra input channels, constant over the
//! horizon, beside the noisy trajectory (see [`crate::diffusion::model::Normalization`] for the representation).
//!
//! Layout: trajectories are `[batch, horizon, dof]` outside and `[batch, channels, horizon]` inside.

use burn::module::Module;
use burn::nn::conv::{Conv1d, Conv1dConfig, ConvTranspose1d, ConvTranspose1dConfig};
use burn::nn::{GroupNorm, GroupNormConfig, Linear, LinearConfig, PaddingConfig1d};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// Sizes of the network (stored in the model file).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct UNetConfig {
    /// Joints per waypoint (input and output channels).
    pub dof: usize,
    /// Channels of the first level; level k has `dim · multipliers[k]`.
    pub dim: usize,
    pub multipliers: Vec<usize>,
    pub kernel: usize,
    pub groups: usize,
}

/// Bounds on a network's shape, far above any model trained here and low enough that a config within them cannot
/// overflow a size or allocate more than a few gigabytes.
pub const MAX_DOF: usize = 64;
pub const MAX_DIM: usize = 1024;
pub const MAX_LEVELS: usize = 8;
pub const MAX_KERNEL: usize = 63;
pub const MAX_CHANNELS: usize = 8192;

impl UNetConfig {
    /// ~1 M parameters: `rmplan train`'s defaults take 13 min on two CPU cores (BENCHMARKS.md).
    pub fn standard(dof: usize) -> UNetConfig {
        UNetConfig { dof, dim: 32, multipliers: vec![1, 2, 4], kernel: 5, groups: 8 }
    }

    /// The horizon must halve evenly at every down-sampling.
    pub fn horizon_divisor(&self) -> usize {
        1 << (self.multipliers.len() - 1)
    }

    /// Checks every field before anything is allocated: a model file's header is untrusted input (a zero group
    /// count divides by zero, a dimension of 2⁴⁰ overflows burn's shapes, a kernel of 10⁹ allocates terabytes).
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_DOF).contains(&self.dof) {
            return Err(format!("network: {} joints, expected 1..{MAX_DOF}", self.dof));
        }
        if !(2..=MAX_DIM).contains(&self.dim) || !self.dim.is_multiple_of(2) {
            return Err(format!("network: dim {} must be even, in 2..{MAX_DIM}", self.dim));
        }
        if !(2..=MAX_LEVELS).contains(&self.multipliers.len()) {
            return Err(format!("network: {} levels, expected 2..{MAX_LEVELS}", self.multipliers.len()));
        }
        if self.kernel.is_multiple_of(2) || self.kernel > MAX_KERNEL {
            return Err(format!("network: kernel {} must be odd, at most {MAX_KERNEL}", self.kernel));
        }
        if self.groups == 0 {
            return Err("network: 0 groups".into());
        }
        for &m in &self.multipliers {
            if m == 0 || self.dim.checked_mul(m).is_none_or(|c| c > MAX_CHANNELS) {
                return Err(format!("network: level multiplier {m} (channels 1..{MAX_CHANNELS})"));
            }
            if !(self.dim * m).is_multiple_of(self.groups) {
                return Err(format!("network: channel counts must be multiples of {} groups", self.groups));
            }
        }
        Ok(())
    }

    /// The number of trainable values of [`TemporalUNet`] for a config that [`UNetConfig::validate`] accepts,
    /// computed without building it (a model file's weights must hold at least this many).
    pub fn parameter_count(&self) -> usize {
        let conv = |cin: usize, cout: usize, k: usize| cin * cout * k + cout;
        let linear = |cin: usize, cout: usize| cin * cout + cout;
        let block = |cin: usize, cout: usize| conv(cin, cout, self.kernel) + 2 * cout;
        let residual = |cin: usize, cout: usize| {
            block(cin, cout)
                + block(cout, cout)
                + linear(self.dim, cout)
                + if cin != cout { conv(cin, cout, 1) } else { 0 }
        };
        let mut channels = vec![2 * self.dof];
        channels.extend(self.multipliers.iter().map(|m| self.dim * m));
        let levels = channels.len() - 1;
        let mut count = linear(self.dim, 4 * self.dim) + linear(4 * self.dim, self.dim);
        for (k, pair) in channels.windows(2).enumerate() {
            let (cin, cout) = (pair[0], pair[1]);
            count += residual(cin, cout) + residual(cout, cout);
            if k + 1 < levels {
                count += conv(cout, cout, 3);
            }
            if k > 0 {
                count += residual(2 * cout, cin) + residual(cin, cin) + conv(cin, cin, 4);
            }
        }
        let deepest = channels[levels];
        count + 2 * residual(deepest, deepest) + block(self.dim, self.dim) + conv(self.dim, self.dof, 1)
    }

    /// The network with weights drawn from the backend's generator seeded with `seed`. The generator is
    /// per device and process-wide: one lock keeps concurrent constructions (tests, threads) from interleaving
    /// their draws, and every parameter is drawn before it is released (burn initialises parameters lazily).
    pub fn init(&self, seed: u64, device: &Device) -> TemporalUNet {
        static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _guard = INIT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        device.seed(seed);
        let network = TemporalUNet::new(self, device);
        network.visit(&mut Materialize);
        network
    }
}

/// Reads every parameter, which makes burn initialise it now.
struct Materialize;

impl burn::module::ModuleVisitor for Materialize {
    fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
        let _ = param.val();
    }
}

/// Mish, x · tanh(softplus(x)), in the exp-only form x · n / (n + 2), n = e (e + 2), e = exp(min(x, 20)): the same
/// function (tanh(ln(1 + e)) = ((1+e)² − 1) / ((1+e)² + 1)), several times faster on the CPU backend.
pub fn mish<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let e = x.clone().clamp_max(20.0).exp();
    let n = e.clone() * (e + 2.0);
    x * n.clone() / (n + 2.0)
}

/// Conv1d (same padding) → GroupNorm → Mish.
#[derive(Module, Debug)]
pub struct ConvBlock {
    conv: Conv1d,
    norm: GroupNorm,
}

impl ConvBlock {
    fn new(channels_in: usize, channels_out: usize, config: &UNetConfig, device: &Device) -> ConvBlock {
        ConvBlock {
            conv: Conv1dConfig::new(channels_in, channels_out, config.kernel)
                .with_padding(PaddingConfig1d::Explicit(config.kernel / 2, config.kernel / 2))
                .init(device),
            norm: GroupNormConfig::new(config.groups, channels_out).init(device),
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        mish(self.norm.forward(self.conv.forward(x)))
    }
}

/// Two conv blocks, the step embedding added between them, and a residual 1×1 convolution.
#[derive(Module, Debug)]
pub struct ResidualBlock {
    first: ConvBlock,
    second: ConvBlock,
    time: Linear,
    residual: Option<Conv1d>,
}

impl ResidualBlock {
    fn new(channels_in: usize, channels_out: usize, config: &UNetConfig, device: &Device) -> ResidualBlock {
        ResidualBlock {
            first: ConvBlock::new(channels_in, channels_out, config, device),
            second: ConvBlock::new(channels_out, channels_out, config, device),
            time: LinearConfig::new(config.dim, channels_out).init(device),
            residual: (channels_in != channels_out)
                .then(|| Conv1dConfig::new(channels_in, channels_out, 1).init(device)),
        }
    }

    /// `x`: `[batch, channels_in, length]`, `t`: the step embedding `[batch, dim]`.
    fn forward(&self, x: Tensor<3>, t: Tensor<2>) -> Tensor<3> {
        let shift: Tensor<3> = self.time.forward(mish(t)).unsqueeze_dim(2);
        let h = self.second.forward(self.first.forward(x.clone()) + shift);
        let skip = match &self.residual {
            Some(conv) => conv.forward(x),
            None => x,
        };
        h + skip
    }
}

#[derive(Module, Debug)]
pub struct DownLevel {
    first: ResidualBlock,
    second: ResidualBlock,
    down: Option<Conv1d>,
}

#[derive(Module, Debug)]
pub struct UpLevel {
    first: ResidualBlock,
    second: ResidualBlock,
    up: ConvTranspose1d,
}

#[derive(Module, Debug)]
pub struct TemporalUNet {
    time_in: Linear,
    time_out: Linear,
    downs: Vec<DownLevel>,
    mid_first: ResidualBlock,
    mid_second: ResidualBlock,
    ups: Vec<UpLevel>,
    final_block: ConvBlock,
    final_conv: Conv1d,
    dim: usize,
    dof: usize,
}

impl TemporalUNet {
    fn new(config: &UNetConfig, device: &Device) -> TemporalUNet {
        // The first level reads the noisy trajectory and the start (conditioning) channels.
        let mut channels = vec![2 * config.dof];
        channels.extend(config.multipliers.iter().map(|m| config.dim * m));
        let pairs: Vec<(usize, usize)> = channels.windows(2).map(|w| (w[0], w[1])).collect();
        let levels = pairs.len();
        let downs = pairs
            .iter()
            .enumerate()
            .map(|(k, &(cin, cout))| DownLevel {
                first: ResidualBlock::new(cin, cout, config, device),
                second: ResidualBlock::new(cout, cout, config, device),
                down: (k + 1 < levels).then(|| {
                    Conv1dConfig::new(cout, cout, 3)
                        .with_stride(2)
                        .with_padding(PaddingConfig1d::Explicit(1, 1))
                        .init(device)
                }),
            })
            .collect();
        let deepest = *channels.last().expect("levels");
        let ups = pairs[1..]
            .iter()
            .rev()
            .map(|&(cin, cout)| UpLevel {
                first: ResidualBlock::new(2 * cout, cin, config, device),
                second: ResidualBlock::new(cin, cin, config, device),
                up: ConvTranspose1dConfig::new([cin, cin], 4).with_stride(2).with_padding(1).init(device),
            })
            .collect();
        TemporalUNet {
            time_in: LinearConfig::new(config.dim, 4 * config.dim).init(device),
            time_out: LinearConfig::new(4 * config.dim, config.dim).init(device),
            downs,
            mid_first: ResidualBlock::new(deepest, deepest, config, device),
            mid_second: ResidualBlock::new(deepest, deepest, config, device),
            ups,
            final_block: ConvBlock::new(config.dim, config.dim, config, device),
            final_conv: Conv1dConfig::new(config.dim, config.dof, 1).init(device),
            dof: config.dof,
            dim: config.dim,
        }
    }

    /// Sinusoidal embedding of the diffusion steps `[batch]` → `[batch, dim]`.
    fn step_embedding(&self, steps: &[usize], device: &Device) -> Tensor<2> {
        let half = self.dim / 2;
        let scale = (10_000f64).ln() / (half as f64 - 1.0).max(1.0);
        let mut values = Vec::with_capacity(steps.len() * self.dim);
        for &t in steps {
            let (mut sin, mut cos) = (Vec::with_capacity(half), Vec::with_capacity(half));
            for k in 0..half {
                let angle = t as f64 * (-(k as f64) * scale).exp();
                sin.push(angle.sin() as f32);
                cos.push(angle.cos() as f32);
            }
            values.extend(sin);
            values.extend(cos);
        }
        Tensor::<1>::from_floats(values.as_slice(), device).reshape([steps.len(), self.dim])
    }

    /// ε̂ for noisy trajectories `x` `[batch, horizon, dof]` with starts `start` `[batch, dof]` at diffusion steps
    /// `steps` (one per trajectory).
    pub fn forward(&self, x: Tensor<3>, start: Tensor<2>, steps: &[usize]) -> Tensor<3> {
        let device = x.device();
        let [batch, horizon, _] = x.dims();
        let t = self.step_embedding(steps, &device);
        let t = self.time_out.forward(mish(self.time_in.forward(t)));
        let condition: Tensor<3> = start.unsqueeze_dim::<3>(2).expand([batch, self.dof, horizon]);
        let mut h = Tensor::cat(vec![x.swap_dims(1, 2), condition], 1);
        let mut skips = Vec::with_capacity(self.downs.len());
        for level in &self.downs {
            h = level.first.forward(h, t.clone());
            h = level.second.forward(h, t.clone());
            skips.push(h.clone());
            if let Some(down) = &level.down {
                h = down.forward(h);
            }
        }
        h = self.mid_first.forward(h, t.clone());
        h = self.mid_second.forward(h, t.clone());
        for level in &self.ups {
            let skip = skips.pop().expect("one skip per level");
            h = Tensor::cat(vec![h, skip], 1);
            h = level.first.forward(h, t.clone());
            h = level.second.forward(h, t.clone());
            h = level.up.forward(h);
        }
        self.final_conv.forward(self.final_block.forward(h)).swap_dims(1, 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_has_the_input_shape_and_parameter_count_is_about_a_million() {
        let device = Device::flex();
        let net = UNetConfig::standard(6).init(0, &device);
        let x = Tensor::<3>::zeros([3, 48, 6], &device);
        let y = net.forward(x, Tensor::<2>::zeros([3, 6], &device), &[1, 10, 25]);
        assert_eq!(y.dims(), [3, 48, 6]);
        let params = net.num_params();
        assert!((700_000..1_500_000).contains(&params), "{params} parameters");
        assert_eq!(UNetConfig::standard(6).parameter_count(), params);
        // Another joint count and horizon.
        let net7 = UNetConfig::standard(7).init(0, &device);
        let start = Tensor::<2>::zeros([2, 7], &device);
        assert_eq!(net7.forward(Tensor::<3>::zeros([2, 16, 7], &device), start, &[3, 4]).dims(), [2, 16, 7]);
    }

    #[test]
    fn parameter_count_matches_the_built_network_and_bad_configs_are_refused() {
        let device = Device::flex();
        for config in [
            UNetConfig { dof: 7, dim: 8, multipliers: vec![1, 2], kernel: 3, groups: 4 },
            UNetConfig { dof: 2, dim: 4, multipliers: vec![2, 1, 3], kernel: 1, groups: 2 },
        ] {
            config.validate().unwrap();
            assert_eq!(config.parameter_count(), config.init(0, &device).num_params(), "{config:?}");
        }
        let good = UNetConfig::standard(6);
        let bad = [
            UNetConfig { groups: 0, ..good.clone() },
            UNetConfig { dim: 1 << 40, ..good.clone() },
            UNetConfig { dim: 31, groups: 1, ..good.clone() },
            UNetConfig { kernel: 1_000_000_001, ..good.clone() },
            UNetConfig { dof: 0, ..good.clone() },
            UNetConfig { multipliers: vec![1, usize::MAX], ..good.clone() },
            UNetConfig { multipliers: vec![1; 100], ..good.clone() },
        ];
        for config in bad {
            assert!(config.validate().is_err(), "{config:?}");
        }
    }

    #[test]
    fn mish_matches_its_definition() {
        let device = Device::flex();
        let xs = [-30.0f32, -3.0, -0.5, 0.0, 0.7, 4.0, 25.0];
        let y: Vec<f32> = mish(Tensor::<1>::from_floats(xs, &device)).into_data().try_to_vec().unwrap();
        for (x, y) in xs.iter().zip(&y) {
            let x = *x as f64;
            let expected = x * (x.exp().ln_1p()).tanh();
            assert!(
                (*y as f64 - expected).abs() < 1e-5 * (1.0 + expected.abs()),
                "mish({x}) = {y}, expected {expected}"
            );
        }
    }
}
