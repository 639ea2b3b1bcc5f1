//! Where the diffusion model's tensors live: burn's pure-Rust CPU backend (`flex`, always built), or a GPU
//! backend that the crate's `cuda` or `wgpu` cargo feature compiles in (`cargo build --release --features cuda`).
//! The GPU backends are optional because they pull in large toolchains (CubeCL, wgpu) that the CPU-only build,
//! its tests and CI do without.

use burn::tensor::Device;

use crate::error::{Error, Result};

/// A compute device by name, as `--device` takes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ComputeDevice {
    /// burn-flex on the CPU cores.
    Flex,
    /// NVIDIA CUDA, the first GPU (feature `cuda`).
    Cuda,
    /// wgpu on the best adapter it finds: Vulkan, Metal or WebGPU (feature `wgpu`).
    Wgpu,
}

impl ComputeDevice {
    pub const NAMES: [&'static str; 3] = ["flex", "cuda", "wgpu"];

    pub fn parse(name: &str) -> Result<ComputeDevice> {
        match name {
            "flex" | "cpu" => Ok(ComputeDevice::Flex),
            "cuda" => Ok(ComputeDevice::Cuda),
            "wgpu" => Ok(ComputeDevice::Wgpu),
            other => Err(Error::Invalid(format!("unknown device '{other}' (flex, cuda or wgpu)"))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ComputeDevice::Flex => "flex",
            ComputeDevice::Cuda => "cuda",
            ComputeDevice::Wgpu => "wgpu",
        }
    }

    /// Whether this build has the device's backend.
    pub fn built(self) -> bool {
        match self {
            ComputeDevice::Flex => true,
            ComputeDevice::Cuda => cfg!(feature = "cuda"),
            ComputeDevice::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// burn's device, or why this build has none.
    pub fn device(self) -> Result<Device> {
        if !self.built() {
            return Err(Error::Invalid(format!(
                "this build has no {0} backend: build with `cargo build --release --features {0}`",
                self.name()
            )));
        }
        Ok(match self {
            ComputeDevice::Flex => Device::flex(),
            #[cfg(feature = "cuda")]
            ComputeDevice::Cuda => Device::cuda(0),
            #[cfg(feature = "wgpu")]
            ComputeDevice::Wgpu => Device::wgpu(burn::tensor::DeviceKind::DefaultDevice),
            #[allow(unreachable_patterns)]
            _ => unreachable!("built() checked the feature"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_a_backend_not_built_is_refused_in_one_line() {
        for name in ComputeDevice::NAMES {
            assert_eq!(ComputeDevice::parse(name).unwrap().name(), name);
        }
        assert!(ComputeDevice::parse("tpu").unwrap_err().to_string().contains("flex, cuda or wgpu"));
        assert!(ComputeDevice::Flex.device().is_ok());
        for device in [ComputeDevice::Cuda, ComputeDevice::Wgpu] {
            match device.device() {
                Ok(_) => assert!(device.built()),
                Err(e) => {
                    assert!(!device.built());
                    let message = e.to_string();
                    assert!(message.contains(&format!("--features {}", device.name())) && !message.contains('\n'));
                }
            }
        }
    }
}
