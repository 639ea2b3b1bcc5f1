//! Planning tasks: the ISO 9283 test cube in the UR5 workspace and the source paper's own task.
//!
//! # ISO 9283 cube
//! Side 300 mm, axes aligned with `base_link`, centre at (0.40, 0.10, 0.30) m: well inside the UR5's reach,
//! above the table and clear of the cup and hand of the paper scene. Points of interest:
//! * C1–C8, the corners: C1 (−x, −y, −z), C2 (+x, −y, −z), C3 (+x, +y, −z), C4 (−x, +y, −z), and C5–C8 the same
//!   four on the top face (+z).
//! * C9–C14, the face centres: C9 bottom (−z), C10 near face (−x, towards the robot), C11 (−y), C12 (+y),
//!   C13 top (+z), C14 far face (+x).
//!
//! C10 → C14 is the paper's studied path kind: the tip mostly extends along the base x axis.
//!
//! # The paper's task
//! Start configuration (1.383, −0.933, −1.989, −1.790, 1.571, −0.188) rad (tip ≈ (0.149, 0.200, 0.434) m), goal tip
//! position (0.55, 0.0, 0.234) m, RM along the base x axis, orientation free.

use nalgebra::Vector3;

use crate::error::{Error, Result};

pub const ISO_CUBE_SIDE: f64 = 0.3;
pub const ISO_CUBE_CENTRE: [f64; 3] = [0.40, 0.10, 0.30];

/// Position of an ISO cube point of interest by name (`C1` … `C14`, case-insensitive).
pub fn iso_cube_point(name: &str) -> Option<Vector3<f64>> {
    let index: usize = name.strip_prefix(['C', 'c'])?.parse().ok()?;
    let h = ISO_CUBE_SIDE / 2.0;
    let offset = match index {
        1 => [-h, -h, -h],
        2 => [h, -h, -h],
        3 => [h, h, -h],
        4 => [-h, h, -h],
        5 => [-h, -h, h],
        6 => [h, -h, h],
        7 => [h, h, h],
        8 => [-h, h, h],
        9 => [0.0, 0.0, -h],
        10 => [-h, 0.0, 0.0],
        11 => [0.0, -h, 0.0],
        12 => [0.0, h, 0.0],
        13 => [0.0, 0.0, h],
        14 => [h, 0.0, 0.0],
        _ => return None,
    };
    Some(Vector3::from(ISO_CUBE_CENTRE) + Vector3::from(offset))
}

/// A point given as an ISO cube name or as `X,Y,Z`.
pub fn parse_point(text: &str) -> Result<Vector3<f64>> {
    if let Some(p) = iso_cube_point(text.trim()) {
        return Ok(p);
    }
    let values: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Invalid(format!("'{text}' is neither an ISO cube point (C1..C14) nor X,Y,Z")))?;
    match values.as_slice() {
        [x, y, z] if values.iter().all(|v| v.is_finite()) => Ok(Vector3::new(*x, *y, *z)),
        _ => Err(Error::Invalid(format!("'{text}' is neither an ISO cube point (C1..C14) nor X,Y,Z"))),
    }
}

/// The paper's task on the UR5.
pub const PAPER_START: [f64; 6] = [1.383, -0.933, -1.989, -1.790, 1.571, -0.188];
pub const PAPER_GOAL: [f64; 3] = [0.55, 0.0, 0.234];
pub const PAPER_DIRECTION: [f64; 3] = [1.0, 0.0, 0.0];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_points() {
        let c = Vector3::from(ISO_CUBE_CENTRE);
        let corners: Vec<_> = (1..=8).map(|i| iso_cube_point(&format!("C{i}")).unwrap()).collect();
        for a in &corners {
            assert!(((a - c).amax() - 0.15).abs() < 1e-12);
        }
        let c10 = iso_cube_point("c10").unwrap();
        let c14 = iso_cube_point("C14").unwrap();
        assert!((c14 - c10 - Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-12);
        assert!(iso_cube_point("C15").is_none() && iso_cube_point("X1").is_none());
        assert_eq!(parse_point("0.5, -0.1,0.2").unwrap(), Vector3::new(0.5, -0.1, 0.2));
        assert!(parse_point("0.5,0.1").is_err() && parse_point("C0").is_err() && parse_point("nan,0,0").is_err());
    }
}
