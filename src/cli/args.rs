//! Arguments shared by subcommands, and number-list parsing that accepts leading minus signs.

use std::path::PathBuf;

use clap::Args;
use rmplan::{ChainSpec, Result, RobotModel};

/// `--robot URDF [--base LINK] [--tip LINK]`.
#[derive(Args, Clone, Debug)]
pub struct RobotArgs {
    /// URDF file of the robot.
    #[arg(long, value_name = "URDF")]
    pub robot: PathBuf,
    /// Base link of the chain (default: the URDF root).
    #[arg(long, value_name = "LINK")]
    pub base: Option<String>,
    /// Tip link of the chain (default: `tool0`, else the single deepest link).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

impl RobotArgs {
    pub fn load(&self) -> Result<RobotModel> {
        RobotModel::from_urdf_file(&self.robot, &ChainSpec::new(self.base.as_deref(), self.tip.as_deref()))
    }
}

/// The payload flags, shared with `rmplan plan` (the library's options type).
pub use rmplan::planning::options::PayloadOptions as PayloadArgs;

impl RobotArgs {
    /// The chain with the payload attached.
    pub fn load_with(&self, payload: &PayloadArgs) -> Result<RobotModel> {
        let mut model = self.load()?;
        if let Some(p) = payload.payload()? {
            model.attach_payload(&p);
        }
        Ok(model)
    }
}

/// A comma-separated list of numbers, e.g. `-0.5,1.2,3`.
#[derive(Clone, Debug, PartialEq)]
pub struct Numbers(pub Vec<f64>);

pub fn parse_numbers(text: &str) -> std::result::Result<Numbers, String> {
    rmplan::planning::options::parse_numbers(text).map(Numbers)
}

/// A comma-separated 3-vector.
pub use rmplan::planning::options::parse_vector3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_parse_with_leading_minus_and_spaces() {
        assert_eq!(parse_numbers("-0.5, 1.2,3").unwrap(), Numbers(vec![-0.5, 1.2, 3.0]));
        assert!(parse_numbers("1,,2").is_err());
        assert!(parse_numbers("1,a").is_err());
        assert_eq!(parse_vector3("1,0,-1").unwrap(), [1.0, 0.0, -1.0]);
        assert!(parse_vector3("1,0").is_err());
    }
}
