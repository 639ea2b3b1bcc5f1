//! Many configurations at once, in parallel (rayon), one workspace per worker thread.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::kinematics::{forward_kinematics, tip_pose};
use crate::reflected_mass::{reflected_mass, reflected_mass_gradient, worst_case, ReflectedMass, RmOptions, WorstCase};
use crate::robot::{BodyPoint, RobotModel};
use crate::workspace::Workspace;

fn rows(model: &RobotModel, configurations: &[f64]) -> Result<usize> {
    let n = model.dof();
    if !configurations.len().is_multiple_of(n) {
        return Err(Error::WrongDof { expected: n, got: configurations.len() % n });
    }
    Ok(configurations.len() / n)
}

/// RM for each configuration of `configurations` (row-major, `dof` values per row).
pub fn reflected_mass_batch(
    model: &RobotModel,
    configurations: &[f64],
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
) -> Result<Vec<ReflectedMass>> {
    rows(model, configurations)?;
    configurations
        .par_chunks(model.dof())
        .map_init(|| Workspace::new(model), |ws, q| reflected_mass(model, ws, q, u, point, options))
        .collect()
}

/// RM and gradient for each configuration; gradients are written row-major into `gradients`
/// (same shape as `configurations`).
pub fn reflected_mass_gradient_batch(
    model: &RobotModel,
    configurations: &[f64],
    u: &Vector3<f64>,
    point: &BodyPoint,
    options: &RmOptions,
    gradients: &mut [f64],
) -> Result<Vec<ReflectedMass>> {
    rows(model, configurations)?;
    if gradients.len() != configurations.len() {
        return Err(Error::Invalid("gradient buffer must have the shape of the configurations".into()));
    }
    let n = model.dof();
    configurations
        .par_chunks(n)
        .zip(gradients.par_chunks_mut(n))
        .map_init(|| Workspace::new(model), |ws, (q, g)| reflected_mass_gradient(model, ws, q, u, point, options, g))
        .collect()
}

/// Worst-case direction and its RM for each configuration (row-major, `dof` values per row).
pub fn worst_case_batch(
    model: &RobotModel,
    configurations: &[f64],
    point: &BodyPoint,
    options: &RmOptions,
) -> Result<Vec<WorstCase>> {
    rows(model, configurations)?;
    configurations
        .par_chunks(model.dof())
        .map_init(|| Workspace::new(model), |ws, q| worst_case(model, ws, q, point, options))
        .collect()
}

/// World placement (rotation, position) of the tip link frame for each configuration.
pub fn tip_pose_batch(model: &RobotModel, configurations: &[f64]) -> Result<Vec<(Matrix3<f64>, Vector3<f64>)>> {
    rows(model, configurations)?;
    configurations
        .par_chunks(model.dof())
        .map_init(
            || Workspace::new(model),
            |ws, q| {
                model.check_configuration(q)?;
                forward_kinematics(model, ws, q);
                Ok(tip_pose(model, ws))
            },
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::ChainSpec;

    #[test]
    fn batch_equals_one_by_one() {
        let model =
            RobotModel::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf"), &ChainSpec::default())
                .unwrap();
        let u = Vector3::new(0.0, 1.0, 0.0);
        let tip = model.tip_point();
        let opts = RmOptions::default();
        let qs: Vec<f64> = (0..600).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 6.0).collect();
        let mut grads = vec![0.0; qs.len()];
        let batch = reflected_mass_gradient_batch(&model, &qs, &u, &tip, &opts, &mut grads).unwrap();
        let values = reflected_mass_batch(&model, &qs, &u, &tip, &opts).unwrap();
        let mut ws = Workspace::new(&model);
        let mut g = vec![0.0; 6];
        for (i, q) in qs.chunks(6).enumerate() {
            let one = reflected_mass_gradient(&model, &mut ws, q, &u, &tip, &opts, &mut g).unwrap();
            assert_eq!(one, batch[i]);
            assert_eq!(one, values[i]);
            assert_eq!(&g[..], &grads[i * 6..i * 6 + 6]);
        }
        assert!(reflected_mass_batch(&model, &qs[..7], &u, &tip, &opts).is_err());
        let worst = worst_case_batch(&model, &qs, &tip, &opts).unwrap();
        let poses = tip_pose_batch(&model, &qs).unwrap();
        for (i, q) in qs.chunks(6).enumerate() {
            assert_eq!(worst_case(&model, &mut ws, q, &tip, &opts).unwrap(), worst[i]);
            forward_kinematics(&model, &mut ws, q);
            assert_eq!(tip_pose(&model, &ws), poses[i]);
        }
        assert!(tip_pose_batch(&model, &[f64::NAN; 6]).is_err());
    }
}
