//! The ISO 9283 test cube in the UR5 workspace (the cube points of tasks, data sets and benchmarks).
//!
//! Side 300 mm, axes aligned with `base_link`, centre at (0.40, 0.10, 0.30) m: well inside the UR5's reach,
//! above the table and clear of the cup and hand of the paper scene. Points of interest:
//! * C1–C8, the corners: C1 (−x, −y, −z), C2 (+x, −y, −z), C3 (+x, +y, −z), C4 (−x, +y, −z), and C5–C8 the same
//!   four on the top face (+z).
//! * C9–C14, the face centres: C9 bottom (−z), C10 near face (−x, towards the robot), C11 (−y), C12 (+y),
//!   C13 top (+z), C14 far face (+x).
//!
//! C10 → C14 is the paper's studied path kind: the tip mostly extends along the base x axis.

use nalgebra::Vector3;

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
