//! Makes the cluttered-cell task set (issue 18 item 5; `rmplan::planning::cells`, robots/README.md): writes the
//! scene of every cell type and robot to `robots/cells/` and 20 problems per cell type and robot to
//! `robots/cells/tasks.json`.
//!
//! A goal pose is a random point of one of the cell's target regions (taken in turn, so every compartment, side or
//! window gets its share) with the tool along the cell's approach direction, tilted a little and rolled at random;
//! its IK solutions come from CLIK with the orientation. A start is a home-like IK solution (from the robot's home
//! turned towards the target) at a tip position outside the goal's region, and the goal configuration is the goal
//! solution nearest to it. All are rounded to 6 decimals first, then checked: within the limits, collision-free in
//! the scene and free of self-collision. A problem is kept only when `rrtstar` plans from the start to the goal
//! position in one of 20 tries of 1200 iterations (seeds 1 to 20; 2-10 s here, the first solutions all within
//! 5 s); the others are dropped and resampled. Deterministic: the budget is counted in iterations.
//!
//! `nice -n 10 cargo run --release --example make_cells` (progress on stderr, a summary per cell at the end).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use rmplan::batch::tip_pose_batch;
use rmplan::clik::{self, ClikSettings, ClikWorkspace};
use rmplan::planning::cells::{CellTask, CellTaskFile, CELL_TASKS};
use rmplan::planning::{plan_in, Context, ContextSpec, PlanSpec, Planner, Start};
use rmplan::{JointKind, RobotModel};

/// Problems per cell type and robot.
const PER_CELL: usize = 20;
/// The planning time (s) within which the set promises a path; also each try's time limit.
const PLAN_TIME: f64 = 10.0;
/// RRT* iterations of one feasibility try, and the most tries: a fixed budget, so that the set does not depend on
/// the machine (20 tries take 2-10 s here, the planning budget that the set promises).
const TRY_ITERATIONS: u64 = 1200;
const TRIES: u64 = 20;

struct Robot {
    name: &'static str,
    prefix: &'static str,
    urdf: &'static str,
    tip: &'static str,
    collision: Option<&'static str>,
    /// Top of the floor the robot stands on (base z): the Panda's base housing reaches 9 cm below its origin.
    floor: f64,
    /// Elbow up, tool down, facing +x roughly.
    home: Vec<f64>,
    panda: bool,
}

fn robots() -> Vec<Robot> {
    vec![
        Robot {
            name: "UR5",
            prefix: "ur5",
            urdf: "robots/ur5.urdf",
            tip: "tool0",
            collision: Some("robots/ur5_gripper.collision.json"),
            floor: 0.0,
            home: vec![std::f64::consts::PI, -1.57, 1.57, -1.57, -1.57, 0.0],
            panda: false,
        },
        Robot {
            name: "Panda",
            prefix: "panda",
            urdf: "robots/panda_collision.urdf",
            tip: "panda_hand_tcp",
            collision: None,
            floor: -0.10,
            home: vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
            panda: true,
        },
    ]
}

/// A scene object as the scene file writes it.
enum Solid {
    Cuboid([f64; 3]),
    /// Radius and length, upright.
    Cylinder(f64, f64),
}

struct Object {
    name: String,
    solid: Solid,
    position: [f64; 3],
}

/// An axis-aligned box between two corners.
fn cuboid(name: &str, lo: [f64; 3], hi: [f64; 3]) -> Object {
    Object {
        name: name.to_string(),
        solid: Solid::Cuboid([hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]),
        position: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0],
    }
}

/// An upright cylinder standing on `z`.
fn can(name: &str, radius: f64, length: f64, x: f64, y: f64, z: f64) -> Object {
    Object { name: name.to_string(), solid: Solid::Cylinder(radius, length), position: [x, y, z + length / 2.0] }
}

fn round6(v: f64) -> f64 {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn numbers(v: &[f64]) -> String {
    let text: Vec<String> = v.iter().map(|x| format!("{}", round6(*x))).collect();
    format!("[{}]", text.join(", "))
}

impl Object {
    fn json(&self) -> String {
        let shape = match self.solid {
            Solid::Cuboid(size) => format!("\"shape\": \"box\", \"size\": {}", numbers(&size)),
            Solid::Cylinder(r, l) => {
                format!("\"shape\": \"cylinder\", \"radius\": {}, \"length\": {}", round6(r), round6(l))
            }
        };
        format!("{{\"name\": \"{}\", {shape}, \"position\": {}}}", self.name, numbers(&self.position))
    }
}

/// Where goal tips go (an axis-aligned box) and how the tool enters: along `approach`, tilted by up to `tilt`.
struct Region {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    approach: Vector3<f64>,
    tilt: f64,
}

/// Where start tips go, with the tool along one of `axes` (tilted by up to `tilt`), drawn with odds `weight`;
/// one `near` a goal region (its entrance, or another side's band) is not used for that region's goals.
struct Staging {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    axes: Vec<Vector3<f64>>,
    tilt: f64,
    weight: f64,
    near: Option<usize>,
}

struct Cell {
    name: &'static str,
    about: String,
    objects: Vec<Object>,
    regions: Vec<Region>,
    stagings: Vec<Staging>,
}

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

fn region(lo: Vector3<f64>, hi: Vector3<f64>, approach: Vector3<f64>, tilt_deg: f64) -> Region {
    Region { lo, hi, approach, tilt: tilt_deg.to_radians() }
}

fn staging(lo: Vector3<f64>, hi: Vector3<f64>, axes: &[Vector3<f64>], tilt_deg: f64, weight: f64) -> Staging {
    Staging { lo, hi, axes: axes.to_vec(), tilt: tilt_deg.to_radians(), weight, near: None }
}

/// A start staging at (or in) goal region `near`: not used for that region's own goals.
fn staging_near(near: usize, lo: Vector3<f64>, hi: Vector3<f64>, axis: Vector3<f64>, tilt_deg: f64) -> Staging {
    Staging { near: Some(near), ..staging(lo, hi, &[axis], tilt_deg, 1.0) }
}

/// The floor or bench top the robot stands on, under the whole cell.
fn floor(r: &Robot) -> Object {
    cuboid("floor", [-0.8, -0.9, r.floor - 0.05], [1.2, 0.9, r.floor])
}

/// A shelf in front of the robot (+x): 3 columns × 2 rows of compartments with goods on the boards; goals inside
/// a compartment, entered along +x.
fn shelf(r: &Robot) -> Cell {
    let f = r.floor;
    // front, back, half width, divider (half) position, bottom board top, middle board, top board, goal depth
    let (x0, x1, w, d, zb, zm, zt, depth) = match r.panda {
        false => (0.42, 0.77, 0.50, 0.19, 0.10, 0.41, 0.72, (0.03, 0.14)),
        true => (0.45, 0.82, 0.60, 0.20, -0.06, 0.31, 0.74, (0.06, 0.20)),
    };
    let t = 0.02;
    let mut objects = vec![
        floor(r),
        cuboid("plinth", [x0, -w - t, f], [x1, w + t, zb]),
        cuboid("middle_board", [x0, -w, zm - t / 2.0], [x1, w, zm + t / 2.0]),
        cuboid("top_board", [x0, -w - t, zt], [x1 + t, w + t, zt + t]),
        cuboid("back_wall", [x1, -w - t, f], [x1 + t, w + t, zt]),
        cuboid("left_wall", [x0, w, f], [x1, w + t, zt]),
        cuboid("right_wall", [x0, -w - t, f], [x1, -w, zt]),
        cuboid("left_divider", [x0, d - t / 2.0, zb], [x1, d + t / 2.0, zt]),
        cuboid("right_divider", [x0, -d - t / 2.0, zb], [x1, -d + t / 2.0, zt]),
    ];
    // Goods: something at the back of every compartment and a bottle near the front of some.
    let back = x1 - 0.06;
    let low = zb;
    let high = zm + t / 2.0;
    let side = (d + w) / 2.0;
    objects.extend([
        cuboid("carton_low_left", [back - 0.05, side - 0.05, low], [back + 0.05, side + 0.07, low + 0.16]),
        can("can_low_middle", 0.035, 0.12, back, -0.08, low),
        cuboid("carton_low_middle", [back - 0.04, 0.02, low], [back + 0.04, 0.12, low + 0.10]),
        can("bottle_low_right", 0.03, 0.22, x0 + 0.07, -w + 0.05, low),
        cuboid("carton_low_right", [back - 0.06, -side - 0.06, low], [back + 0.05, -side + 0.04, low + 0.12]),
        can("bottle_high_left", 0.03, 0.22, x0 + 0.07, w - 0.05, high),
        cuboid("books_high_middle", [back - 0.08, -0.16, high], [back + 0.05, -0.04, high + 0.22]),
        can("can_high_right", 0.04, 0.14, back, -side, high),
        can("mug_high_middle", 0.04, 0.10, x0 + 0.09, d - 0.06, high),
    ]);
    let (g0, g1) = (x0 + depth.0, x0 + depth.1);
    let (margin, inset) = if r.panda { (0.12, 0.10) } else { (0.10, 0.08) };
    let rows = [(zb, zm - t / 2.0), (zm + t / 2.0, zt)];
    let columns = [(d + t / 2.0, w), (-d + t / 2.0, d - t / 2.0), (-w, -d - t / 2.0)];
    let mut regions = Vec::new();
    for (z_lo, z_hi) in rows {
        for (y_lo, y_hi) in columns {
            regions.push(region(
                v(g0, y_lo + margin, z_lo + inset),
                v(g1, y_hi - margin, z_hi - inset),
                Vector3::x(),
                15.0,
            ));
        }
    }
    // In front of the shelf (home-like), or at the entrance of another compartment (pick there, place here).
    let mut stagings = vec![staging(
        v(0.22, -0.35, zb + 0.15),
        v(x0 - 0.08, 0.35, zt - 0.1),
        &[Vector3::x(), -Vector3::z()],
        25.0,
        3.0,
    )];
    for (i, g) in regions.iter().enumerate() {
        stagings.push(staging_near(i, v(x0 - 0.07, g.lo.y, g.lo.z), v(x0, g.hi.y, g.hi.z), Vector3::x(), 15.0));
    }
    let about = format!(
        "Shelf cell for the {robot} (base frame, metres): the robot stands on a floor (top z = {f}) facing a shelf \
         unit {depth_:.2} m deep (front x = {x0}, back wall at x = {x1}), {width:.2} m wide, with a bottom board at z \
         = {zb}, a middle board at z = {zm} and a top board at z = {zt}; two dividers (y = ±{d}) make 3 × 2 \
         compartments. Cartons, cans, books and bottles stand on the boards, some of them near the compartment fronts. \
         Goals: the tip {g0:.2} to {g1:.2} m in x inside a compartment, the tool along +x.",
        robot = r.name,
        depth_ = x1 - x0,
        width = 2.0 * (w + t),
    );
    Cell { name: "shelf", about, objects, regions, stagings }
}

/// An open bin (tote) with a low divider and parts on its floor, a feeder box beside it; goals inside the bin,
/// entered from above (-z).
fn bin(r: &Robot) -> Cell {
    let f = r.floor;
    // outer x range, outer y range, wall height, divider x, divider height, goal tip heights above the bin floor
    let (bx, by, h, dx, dh, gz) = match r.panda {
        false => ((0.30, 0.80), (-0.35, 0.15), 0.32, 0.55, 0.16, (0.17, 0.27)),
        true => ((0.28, 0.76), (-0.38, 0.16), 0.28, 0.52, 0.14, (0.03, 0.17)),
    };
    let t = 0.02;
    let top = f + h;
    let bottom = f + t;
    let (cam, mid) = (top + 0.35, (by.0 + by.1) / 2.0);
    let objects = vec![
        floor(r),
        cuboid("bin_bottom", [bx.0, by.0, f], [bx.1, by.1, bottom]),
        cuboid("bin_front", [bx.0, by.0, f], [bx.0 + t, by.1, top]),
        cuboid("bin_back", [bx.1 - t, by.0, f], [bx.1, by.1, top]),
        cuboid("bin_left", [bx.0, by.1 - t, f], [bx.1, by.1, top]),
        cuboid("bin_right", [bx.0, by.0, f], [bx.1, by.0 + t, top]),
        cuboid("bin_divider", [dx - t / 2.0, by.0, f], [dx + t / 2.0, by.1, f + dh]),
        cuboid("part_1", [bx.0 + 0.08, by.0 + 0.08, bottom], [bx.0 + 0.18, by.0 + 0.16, bottom + 0.06]),
        can("part_2", 0.04, 0.08, bx.1 - 0.12, by.1 - 0.10, bottom),
        cuboid("part_3", [dx + 0.06, by.0 + 0.05, bottom], [dx + 0.12, by.0 + 0.17, bottom + 0.05]),
        cuboid("part_4", [dx - 0.10, by.1 - 0.14, bottom], [dx - 0.03, by.1 - 0.04, bottom + 0.07]),
        cuboid("feeder", [0.35, by.1 + 0.10, f], [0.55, by.1 + 0.30, f + 0.60]),
        // A camera over the bin's middle, on a boom from a gantry at its back.
        cuboid("gantry_post_right", [bx.1 + 0.02, by.0 - 0.06, f], [bx.1 + 0.06, by.0 - 0.02, cam + 0.04]),
        cuboid("gantry_post_left", [bx.1 + 0.02, by.1 + 0.02, f], [bx.1 + 0.06, by.1 + 0.06, cam + 0.04]),
        cuboid("gantry_bar", [bx.1 + 0.02, by.0 - 0.06, cam], [bx.1 + 0.06, by.1 + 0.06, cam + 0.04]),
        cuboid("camera_boom", [dx - 0.02, mid - 0.02, cam], [bx.1 + 0.02, mid + 0.02, cam + 0.04]),
        cuboid("camera", [dx - 0.05, mid - 0.06, cam - 0.08], [dx + 0.05, mid + 0.06, cam]),
    ];
    let margin = if r.panda { 0.09 } else { 0.08 };
    let (y0, y1) = (by.0 + t + margin, by.1 - t - margin);
    let regions = vec![
        region(
            v(bx.0 + t + margin, y0, bottom + gz.0),
            v(dx - t / 2.0 - margin + 0.02, y1, bottom + gz.1),
            -Vector3::z(),
            20.0,
        ),
        region(
            v(dx + t / 2.0 + margin - 0.02, y0, bottom + gz.0),
            v(bx.1 - t - margin, y1, bottom + gz.1),
            -Vector3::z(),
            20.0,
        ),
    ];
    // Beside the bin or high above it (home-like), at a station behind the feeder, or low in front of the bin.
    let feeder_back = by.1 + 0.30;
    let stagings = vec![
        staging(v(0.30, by.0 - 0.25, top + 0.05), v(0.60, by.0 - 0.10, top + 0.25), &[-Vector3::z()], 25.0, 1.0),
        staging(v(0.22, by.0, cam), v(0.42, by.1, cam + 0.12), &[-Vector3::z()], 25.0, 0.5),
        staging(
            v(0.30, feeder_back + 0.05, f + 0.25),
            v(0.60, feeder_back + 0.17, f + 0.45),
            &[-Vector3::z(), Vector3::x()],
            25.0,
            1.0,
        ),
        staging(v(0.14, by.0, f + 0.22), v(0.24, by.1, f + 0.40), &[-Vector3::z()], 25.0, 1.0),
    ];
    let about = format!(
        "Bin cell for the {robot} (base frame, metres): the robot stands on a floor (top z = {f}); in front of it an \
         open bin, outside x {bx0} to {bx1}, y {by0} to {by1}, walls {t} m thick and {h} m high (rim z = {top:.2}), \
         split by a divider at x = {dx} of {dh} m; four parts lie on its floor, a feeder box 0.60 m high stands beside \
         it (+y), and a camera (0.10 × 0.12 × 0.08) hangs over the divider at z = {c0:.2} to {cam:.2} from a boom and \
         a gantry behind the bin. Goals: the tip inside the bin, {g0} to {g1} m above its floor, the tool pointing \
         down (-z).",
        robot = r.name,
        bx0 = bx.0,
        bx1 = bx.1,
        by0 = by.0,
        by1 = by.1,
        g0 = gz.0,
        g1 = gz.1,
        c0 = cam - 0.08,
    );
    Cell { name: "bin", about, objects, regions, stagings }
}

/// A cage around the robot: posts, rails at two heights and a roof frame, a solid panel at the back (−x) and a
/// pedestal in one corner; goals near each side, the tool facing the side.
fn cage(r: &Robot) -> Cell {
    let f = r.floor;
    // half width, roof height, rail heights, goal band (distance from the base axis), goal heights
    let (a, roof, rails, band, gz) = match r.panda {
        false => (0.52, 0.85, [0.28, 0.58], (0.27, 0.36), (0.15, 0.55)),
        true => (0.58, 0.90, [0.20, 0.52], (0.30, 0.42), (0.0, 0.65)),
    };
    let lamp = if r.panda { 0.60 } else { 0.55 };
    let p = 0.02; // post half width
    let b = 0.015; // rail half width
    let mut objects = vec![floor(r)];
    for (i, (x, y)) in [(a, a), (a, 0.0), (a, -a), (0.0, -a), (-a, -a), (-a, a), (0.0, a)].into_iter().enumerate() {
        objects.push(cuboid(&format!("post_{}", i + 1), [x - p, y - p, f], [x + p, y + p, roof]));
    }
    for (level, z) in rails.into_iter().chain([roof]).enumerate() {
        let name = |side: &str| match level {
            2 => format!("roof_{side}"),
            _ => format!("rail_{side}_{}", level + 1),
        };
        objects.push(cuboid(&name("front"), [a - b, -a, z - b], [a + b, a, z + b]));
        objects.push(cuboid(&name("left"), [-a, a - b, z - b], [a, a + b, z + b]));
        objects.push(cuboid(&name("right"), [-a, -a - b, z - b], [a, -a + b, z + b]));
    }
    objects.extend([
        cuboid("roof_back", [-a - b, -a, roof - b], [-a + b, a, roof + b]),
        cuboid("roof_cross_x", [-a, -b, roof - b], [a, b, roof + b]),
        cuboid("roof_cross_y", [-b, -a, roof - b], [b, a, roof + b]),
        cuboid("back_panel", [-a - 0.01, -a, f], [-a + 0.01, a, roof]),
        cuboid("pedestal", [a - 0.22, -a + 0.06, f], [a - 0.06, -a + 0.22, f + 0.45]),
        cuboid("bench", [-0.25, -a + 0.02, f], [0.25, -a + 0.20, f + 0.22]),
        can("lamp", 0.05, roof - lamp, -0.15, 0.22, lamp),
    ]);
    let (n, m) = band;
    let w = 0.25;
    let regions = vec![
        region(v(n, -w, gz.0), v(m, w, gz.1), Vector3::x(), 15.0),
        region(v(-w, n, gz.0), v(w, m, gz.1), Vector3::y(), 15.0),
        region(v(-w, -m, gz.0), v(w, -n, gz.1), -Vector3::y(), 15.0),
        region(v(-m + 0.03, -w, gz.0), v(-n, w, gz.1), -Vector3::x(), 15.0),
    ];
    // Over the middle (home-like), or at another side: from one fixture to the next.
    let mut stagings =
        vec![staging(v(-0.22, -0.22, gz.0 + 0.25), v(0.22, 0.22, gz.1 + 0.1), &[-Vector3::z()], 30.0, 2.0)];
    for (i, g) in regions.iter().enumerate() {
        stagings.push(staging_near(i, g.lo, g.hi, g.approach, 15.0));
    }
    let about = format!(
        "Cage cell for the {robot} (base frame, metres): the robot stands on a floor (top z = {f}) inside a cage \
         {side:.2} m square (posts at x, y = ±{a} and mid-side, 4 cm thick), {height:.2} m high: rails 3 cm thick \
         along the front and both sides at z = {r0} and {r1}, a roof frame with cross bars at z = {roof}, a solid back \
         panel at x = -{a}, a pedestal 0.45 m high in the front-right corner, a bench 0.22 m high along the right side \
         (x ±0.25) and a lamp (r = 0.05) hanging from the roof to z = {lamp} at (-0.15, 0.22). Goals: the tip {n} to \
         {m} m from the base axis towards one of the four sides, the tool facing that side (±x, ±y).",
        robot = r.name,
        side = 2.0 * a,
        height = roof - f,
        r0 = rails[0],
        r1 = rails[1],
    );
    Cell { name: "cage", about, objects, regions, stagings }
}

/// A table in front of the robot, with an apron, legs, things on it and a crate under it; goals below the top,
/// entered along +x.
fn under_table(r: &Robot) -> Cell {
    let f = r.floor;
    // front edge, table top underside, apron depth, goal x range, goal heights
    let (x0, under, apron, gx, gz) = match r.panda {
        false => (0.36, 0.40, 0.05, (0.42, 0.54), (0.10, 0.26)),
        true => (0.38, 0.30, 0.05, (0.45, 0.58), (-0.02, 0.12)),
    };
    let (x1, w, t, leg) = (1.0, 0.50, 0.04, 0.05);
    let objects = vec![
        floor(r),
        cuboid("table_top", [x0, -w, under], [x1, w, under + t]),
        cuboid("apron_front", [x0 + 0.01, -w + leg, under - apron], [x0 + 0.03, w - leg, under]),
        cuboid("apron_left", [x0 + leg, w - 0.03, under - apron], [x1 - leg, w - 0.01, under]),
        cuboid("apron_right", [x0 + leg, -w + 0.01, under - apron], [x1 - leg, -w + 0.03, under]),
        cuboid("leg_front_left", [x0 + 0.01, w - leg - 0.01, f], [x0 + 0.01 + leg, w - 0.01, under]),
        cuboid("leg_front_right", [x0 + 0.01, -w + 0.01, f], [x0 + 0.01 + leg, -w + 0.01 + leg, under]),
        cuboid("leg_back_left", [x1 - leg - 0.01, w - leg - 0.01, f], [x1 - 0.01, w - 0.01, under]),
        cuboid("leg_back_right", [x1 - leg - 0.01, -w + 0.01, f], [x1 - 0.01, -w + 0.01 + leg, under]),
        cuboid("crate", [gx.1 + 0.10, -0.40, f], [0.95, -0.05, f + 0.18]),
        cuboid("monitor", [0.60, 0.10, under + t], [0.66, 0.40, under + t + 0.30]),
        can("bottle", 0.035, 0.25, 0.48, -0.25, under + t),
    ];
    let regions = vec![region(v(gx.0, -0.30, gz.0), v(gx.1, 0.30, gz.1), Vector3::x(), 20.0)];
    let top = under + t;
    // In front of the edge (home-like), above the table top, or low at the edge (the entrance).
    let stagings = vec![
        staging(v(0.15, -0.30, top + 0.10), v(x0 - 0.06, 0.30, top + 0.30), &[-Vector3::z(), Vector3::x()], 25.0, 2.0),
        staging(v(x0 + 0.06, -0.30, top + 0.18), v(x0 + 0.25, 0.0, top + 0.32), &[-Vector3::z()], 25.0, 1.0),
        staging(v(0.16, -0.30, gz.0), v(0.28, 0.30, gz.1), &[Vector3::x()], 20.0, 1.0),
    ];
    let about = format!(
        "Under-table cell for the {robot} (base frame, metres): the robot stands on a floor (top z = {f}) in front of \
         a table, top x {x0} to {x1}, y ±{w}, {t} m thick with its underside at z = {under}, a {apron} m apron round \
         it and four 5 cm legs; a crate stands under it (x {c0:.2} to 0.95, y -0.40 to -0.05, 0.18 m high), a monitor \
         and a bottle on it. Goals: the tip under the top, x {g0} to {g1}, y ±0.30, z {z0} to {z1}, the tool along \
         +x.",
        robot = r.name,
        c0 = gx.1 + 0.10,
        g0 = gx.0,
        g1 = gx.1,
        z0 = gz.0,
        z1 = gz.1,
    );
    Cell { name: "under_table", about, objects, regions, stagings }
}

/// A wall 10 cm thick beside the robot (+y) with two windows, a wide low slot and a tall narrow one, a machine
/// behind it and a cable duct along its foot; goals with the tip in or just through a window, along +y.
fn passage(r: &Robot) -> Cell {
    let f = r.floor;
    let (y0, y1) = (0.40, 0.50);
    let top = 0.85;
    // windows: x range, z range; goal tip x and z ranges inside each
    let windows = match r.panda {
        false => [
            ((0.14, 0.42), (0.16, 0.32), (0.21, 0.35), (0.21, 0.27)),
            ((0.50, 0.66), (0.30, 0.58), (0.555, 0.605), (0.38, 0.50)),
        ],
        true => [
            ((0.12, 0.46), (-0.02, 0.18), (0.22, 0.36), (0.05, 0.11)),
            ((0.52, 0.72), (0.40, 0.74), (0.59, 0.65), (0.50, 0.64)),
        ],
    };
    let ((ax, az, _, _), (bx, bz, _, _)) = (windows[0], windows[1]);
    let mut objects = vec![floor(r)];
    let mut wall =
        |name: &str, x: (f64, f64), z: (f64, f64)| objects.push(cuboid(name, [x.0, y0, z.0], [x.1, y1, z.1]));
    wall("wall_1", (-0.10, ax.0), (f, top));
    wall("wall_2", ax, (f, az.0));
    wall("wall_3", ax, (az.1, top));
    wall("wall_4", (ax.1, bx.0), (f, top));
    wall("wall_5", bx, (f, bz.0));
    wall("wall_6", bx, (bz.1, top));
    wall("wall_7", (bx.1, 0.95), (f, top));
    objects.extend([
        cuboid("machine", [0.05, y1 + 0.20, f], [0.80, y1 + 0.40, f + 0.70]),
        cuboid("cable_duct", [0.0, y0 - 0.10, f], [0.90, y0, f + 0.08]),
    ]);
    let regions: Vec<Region> = windows
        .iter()
        .map(|&(_, _, gx, gz)| region(v(gx.0, y0, gz.0), v(gx.1, y1 + 0.03, gz.1), Vector3::y(), 8.0))
        .collect();
    // On the robot's side of the wall (home-like), or at the entrance of the other window.
    let mut stagings =
        vec![staging(v(0.15, -0.15, 0.30), v(0.55, 0.20, 0.65), &[-Vector3::z(), Vector3::y()], 25.0, 2.0)];
    for (i, g) in regions.iter().enumerate() {
        stagings.push(staging_near(i, v(g.lo.x, y0 - 0.15, g.lo.z), v(g.hi.x, y0 - 0.04, g.hi.z), Vector3::y(), 8.0));
    }
    let about = format!(
        "Narrow-passage cell for the {robot} (base frame, metres): the robot stands on a floor (top z = {f}) beside a \
         wall 0.10 m thick (y {y0} to {y1}, x -0.10 to 0.95, up to z = {top}) with two windows: a low wide slot x {a0} \
         to {a1}, z {a2} to {a3} and a tall narrow one x {b0} to {b1}, z {b2} to {b3}; a machine stands 0.20 m behind \
         the wall and a cable duct 8 cm high along its foot. Goals: the tip in a window or up to 3 cm through it, the \
         tool along +y (tilted 8° at most).",
        robot = r.name,
        a0 = ax.0,
        a1 = ax.1,
        a2 = az.0,
        a3 = az.1,
        b0 = bx.0,
        b1 = bx.1,
        b2 = bz.0,
        b3 = bz.1,
    );
    Cell { name: "passage", about, objects, regions, stagings }
}

/// splitmix64: a fixed stream per cell.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    fn point(&mut self, lo: &Vector3<f64>, hi: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.range(lo.x, hi.x), self.range(lo.y, hi.y), self.range(lo.z, hi.z))
    }

    /// A tool frame whose z axis is `axis` tilted by up to `tilt` towards a random side, rolled at random.
    fn tool_frame(&mut self, axis: &Vector3<f64>, tilt: f64) -> Matrix3<f64> {
        let helper = if axis.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
        let side = helper.cross(axis).normalize();
        let turn = Rotation3::from_axis_angle(&Unit::new_normalize(*axis), self.range(0.0, std::f64::consts::TAU));
        let tilted = Rotation3::from_axis_angle(&Unit::new_normalize(turn * side), self.range(0.0, tilt)) * axis;
        let z = tilted.normalize();
        let helper = if z.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
        let x = helper.cross(&z).normalize();
        let frame = Matrix3::from_columns(&[x, z.cross(&x), z]);
        frame * Rotation3::from_axis_angle(&Vector3::z_axis(), self.range(0.0, std::f64::consts::TAU)).matrix()
    }
}

fn inside(p: &Vector3<f64>, lo: &Vector3<f64>, hi: &Vector3<f64>) -> bool {
    (0..3).all(|k| p[k] >= lo[k] - 1e-9 && p[k] <= hi[k] + 1e-9)
}

fn tip(model: &RobotModel, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
    tip_pose_batch(model, q).expect("a configuration of the chain's length")[0]
}

/// The two worlds a candidate is checked in: the task's (scene, no self-collision: what the planners check) and
/// the same with self-collision, so that no start or goal has the arm inside itself.
struct Worlds {
    ctx: Context,
    with_self: Context,
    collision: Option<PathBuf>,
    home_azimuth: f64,
}

impl Worlds {
    fn accepts(&self, q: &[f64]) -> bool {
        self.ctx.is_valid(q) && self.with_self.is_valid(q)
    }
}

/// Up to `want` distinct IK solutions of `target` with the tool frame `orientation` in `tries` CLIK runs: from the
/// home turned towards the target (plus noise) or, when `anywhere`, every other run from a uniform configuration;
/// rounded, folded, accepted by `keep`.
#[allow(clippy::too_many_arguments)]
fn solve(
    robot: &Robot,
    worlds: &Worlds,
    rng: &mut Random,
    target: &Vector3<f64>,
    orientation: Matrix3<f64>,
    (tries, want): (usize, usize),
    noise: f64,
    anywhere: bool,
    keep: &dyn Fn(&[f64]) -> bool,
) -> Vec<Vec<f64>> {
    let model = &*worlds.ctx.model;
    let mut settings = ClikSettings::new(model);
    settings.orientation = Some(orientation);
    settings.max_iterations = 400;
    let mut buffers = ClikWorkspace::new(model);
    let mut q = vec![0.0; model.dof()];
    let turn = target.y.atan2(target.x) - worlds.home_azimuth;
    let mut found: Vec<Vec<f64>> = Vec::new();
    for attempt in 0..tries {
        if found.len() >= want {
            break;
        }
        let seed: Vec<f64> = match anywhere && attempt % 2 == 1 {
            true => model
                .joints()
                .iter()
                .map(|j| rng.range(j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI)))
                .collect(),
            false => robot
                .home
                .iter()
                .zip(model.joints())
                .enumerate()
                .map(|(k, (h, j))| {
                    (h + if k == 0 { turn } else { 0.0 } + rng.range(-noise, noise)).clamp(j.lower, j.upper)
                })
                .collect(),
        };
        if clik::solve(model, &mut buffers, &seed, target, &settings, &mut q).is_none() {
            continue;
        }
        model.fold_turns(&mut q);
        let rounded: Vec<f64> = q.iter().map(|x| round6(*x)).collect();
        let new = found.iter().all(|f| model.joint_distance(f, &rounded) > 0.1);
        if new && model.within_limits(&rounded) && keep(&rounded) && worlds.accepts(&rounded) {
            found.push(rounded);
        }
    }
    found
}

/// `goal` with whole turns of its revolute joints taken on or off where the limits allow, each as near as it can
/// be to `start`: the same pose, but a joint-space goal that does not turn the UR5's ±2π joints the long way.
fn nearest_turns(model: &RobotModel, goal: &[f64], start: &[f64]) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    goal.iter()
        .zip(start)
        .zip(model.joints())
        .map(|((&g, &s), j)| {
            let turned = round6(g + tau * ((s - g) / tau).round());
            match j.kind == JointKind::Revolute && turned >= j.lower && turned <= j.upper {
                true => turned,
                false => g,
            }
        })
        .collect()
}

#[derive(Default)]
struct Tally {
    goal_poses: usize,
    goal_misses: usize,
    start_misses: usize,
    dropped: usize,
    line_blocked: usize,
    retried: usize,
    first_solution: f64,
    worst_first_solution: f64,
}

fn spec_for(root: &Path, robot: &Robot, scene: &Path) -> ContextSpec {
    ContextSpec {
        urdf: root.join(robot.urdf),
        tip: Some(robot.tip.to_string()),
        collision: robot.collision.map(|c| root.join(c)),
        scene: Some(scene.to_path_buf()),
        ..ContextSpec::default()
    }
}

/// How a feasible problem was planned: the whole planning time (s), when the first solution came (s), and in
/// which try.
struct Planned {
    seconds: f64,
    first_solution: f64,
    tries: u64,
}

/// Plans `rrtstar` from `start` to `goal` in `worlds.ctx`: up to [`TRIES`] independent tries of [`TRY_ITERATIONS`]
/// with seeds 1, 2, ... until one finds a path (an RRT* run that has found no path in a few hundred iterations
/// seldom finds one later; `--runs` restarts the same way). The budget is counted in iterations, so the verdict
/// does not depend on the machine; a try's time limit, [`PLAN_TIME`], is only a backstop (the iterations take a
/// fraction of it).
fn feasible(
    robot: &Robot,
    worlds: &Worlds,
    scene: &Path,
    start: &[f64],
    goal: Vector3<f64>,
    direction: Vector3<f64>,
) -> Result<Planned, String> {
    let mut spec = PlanSpec::new(worlds.ctx.urdf.clone(), Start::Configuration(start.to_vec()), goal, direction);
    spec.tip = Some(robot.tip.to_string());
    spec.options.scene = Some(scene.to_path_buf());
    spec.options.collision = worlds.collision.clone();
    spec.options.planner = Some(Planner::RrtStar);
    spec.options.runs = Some(1);
    spec.options.iterations = Some(TRY_ITERATIONS);
    spec.options.time = Some(PLAN_TIME);
    let t0 = Instant::now();
    let mut errors = Vec::new();
    for seed in 1..=TRIES {
        let spent = t0.elapsed().as_secs_f64();
        spec.options.seed = Some(seed);
        match plan_in(&worlds.ctx, &spec) {
            Ok(plan) => {
                let seconds = t0.elapsed().as_secs_f64();
                let first_solution = spent + plan.first_solution_time_s.unwrap_or(seconds - spent);
                return Ok(Planned { seconds, first_solution, tries: seed });
            }
            Err(e) => errors.push(e.to_string()),
        }
    }
    Err(format!("{} tries: {}", errors.len(), errors.join("; ")))
}

/// One of the stagings that may start a problem whose goal is in region `goal`, by their odds.
fn pick_staging<'a>(rng: &mut Random, stagings: &'a [Staging], goal: usize) -> &'a Staging {
    let allowed: Vec<&Staging> = stagings.iter().filter(|s| s.near != Some(goal)).collect();
    let total: f64 = allowed.iter().map(|s| s.weight).sum();
    let mut draw = rng.range(0.0, total);
    for s in &allowed {
        if draw < s.weight {
            return s;
        }
        draw -= s.weight;
    }
    allowed[allowed.len() - 1]
}

/// Writes the cell's scene and makes `count` problems in it.
fn make_cell(root: &Path, robot: &Robot, cell: &Cell, seed: u64, count: usize, tasks: &mut Vec<CellTask>) -> Tally {
    let scene_rel = format!("robots/cells/{}_{}.json", robot.prefix, cell.name);
    let scene = root.join(&scene_rel);
    let mut text = format!("{{\n  \"comment\": {},\n  \"objects\": [\n", serde_json::to_string(&cell.about).unwrap());
    let lines: Vec<String> = cell.objects.iter().map(|o| format!("    {}", o.json())).collect();
    let _ = write!(text, "{}\n  ]\n}}\n", lines.join(",\n"));
    std::fs::write(&scene, text).unwrap_or_else(|e| panic!("{}: {e}", scene.display()));
    let spec = spec_for(root, robot, &scene);
    let ctx = Context::load(&spec).unwrap_or_else(|e| panic!("{scene_rel}: {e}"));
    let with_self = Context::load(&ContextSpec { self_collision: true, ..spec.clone() }).unwrap();
    let (_, home_tip) = tip(&ctx.model, &robot.home);
    let collision = spec.collision.clone();
    let worlds = Worlds { ctx, with_self, collision, home_azimuth: home_tip.y.atan2(home_tip.x) };
    let model = Arc::clone(&worlds.ctx.model);
    let mut rng = Random(seed);
    let mut tally = Tally::default();
    let mut motion = Vec::new();
    let mut made = 0;
    let mut turn = 0;
    while made < count {
        let goal_region = turn % cell.regions.len();
        let r = &cell.regions[goal_region];
        tally.goal_poses += 1;
        let target = rng.point(&r.lo, &r.hi);
        let orientation = rng.tool_frame(&r.approach, r.tilt);
        let in_region = |q: &[f64]| inside(&tip(&model, q).1, &r.lo, &r.hi);
        let goals = solve(robot, &worlds, &mut rng, &target, orientation, (24, 4), 0.6, true, &in_region);
        if goals.is_empty() {
            tally.goal_misses += 1;
            continue;
        }
        let outside = |q: &[f64]| !inside(&tip(&model, q).1, &r.lo, &r.hi);
        let mut start = None;
        for _ in 0..10 {
            let s = pick_staging(&mut rng, &cell.stagings, goal_region);
            let axis = s.axes[(rng.next() * s.axes.len() as f64) as usize % s.axes.len()];
            let position = rng.point(&s.lo, &s.hi);
            let frame = rng.tool_frame(&axis, s.tilt);
            start = solve(robot, &worlds, &mut rng, &position, frame, (6, 1), 0.3, false, &outside).pop();
            if start.is_some() {
                break;
            }
            tally.start_misses += 1;
        }
        let Some(start) = start else { continue };
        // Of the goal's IK solutions, the one nearest the start (its turns too): the branch a cell program would use.
        let nearest = goals
            .iter()
            .map(|g| nearest_turns(&model, g, &start))
            .filter(|g| worlds.accepts(g))
            .min_by(|a, b| model.joint_distance(&start, a).total_cmp(&model.joint_distance(&start, b)));
        let Some(goal_q) = nearest.filter(|g| model.joint_distance(&start, g) >= 0.5) else {
            tally.start_misses += 1;
            continue;
        };
        let (rotation, position) = tip(&model, &goal_q);
        let position = position.map(round6);
        let direction = r.approach.map(|x| x + 0.0); // no −0
        let name = format!("{} {} {:02}", robot.name, cell.name, made + 1);
        match feasible(robot, &worlds, &scene, &start, position, direction) {
            Ok(planned) => {
                let blocked = worlds.ctx.world.motion_contact(&start, &goal_q, &mut motion).unwrap();
                tally.line_blocked += blocked.is_some() as usize;
                tally.retried += (planned.tries > 1) as usize;
                tally.first_solution += planned.first_solution;
                tally.worst_first_solution = tally.worst_first_solution.max(planned.first_solution);
                let line = blocked.map_or("free".to_string(), |o| format!("blocked by {o}"));
                eprintln!(
                    "{name}: planned in {:.2} s (try {}, first solution after {:.2} s), straight joint motion {line}",
                    planned.seconds, planned.tries, planned.first_solution,
                );
                let quaternion = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
                let mut c = quaternion.coords;
                if c.w < 0.0 {
                    c = -c;
                }
                tasks.push(CellTask {
                    name,
                    cell: cell.name.to_string(),
                    robot: robot.name.to_string(),
                    urdf: robot.urdf.to_string(),
                    tip: Some(robot.tip.to_string()),
                    collision: robot.collision.map(str::to_string),
                    scene: scene_rel.clone(),
                    start,
                    goal_q,
                    goal_position: [position.x, position.y, position.z],
                    goal_orientation: [round6(c.x), round6(c.y), round6(c.z), round6(c.w)],
                    direction: [direction.x, direction.y, direction.z],
                });
                made += 1;
                turn += 1;
            }
            Err(e) => {
                tally.dropped += 1;
                eprintln!("{name}: dropped, {e}");
            }
        }
    }
    tally
}

/// `make_cells [--trial N] [CELL...]`: a trial makes N problems per cell (of the named cell types only, when
/// given) and writes the scenes but not the task set.
fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut args = std::env::args().skip(1);
    let mut trial = None;
    let mut only = Vec::new();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--trial" => trial = args.next().and_then(|n| n.parse::<usize>().ok()),
            _ => only.push(arg),
        }
    }
    let count = trial.unwrap_or(PER_CELL);
    std::fs::create_dir_all(root.join("robots/cells")).expect("robots/cells");
    let t0 = Instant::now();
    let mut tasks = Vec::new();
    let mut summary = String::new();
    for (r, robot) in robots().iter().enumerate() {
        let cells = [shelf(robot), bin(robot), cage(robot), under_table(robot), passage(robot)];
        for (c, cell) in cells.iter().enumerate().filter(|(_, c)| only.is_empty() || only.iter().any(|o| o == c.name)) {
            let started = Instant::now();
            let tally = make_cell(&root, robot, cell, 1000 + 100 * r as u64 + c as u64, count, &mut tasks);
            let _ = writeln!(
                summary,
                "{} {}: {} goal poses sampled ({} without a valid IK solution), {} start poses missed, {} dropped \
                 (no rrtstar path in {TRIES} tries), {} of {count} straight joint motions \
                 blocked, {} solved after the first try, first solution after {:.2} s on average, {:.2} s at worst; \
                 {:.0} s",
                robot.name,
                cell.name,
                tally.goal_poses,
                tally.goal_misses,
                tally.start_misses,
                tally.dropped,
                tally.line_blocked,
                tally.retried,
                tally.first_solution / count as f64,
                tally.worst_first_solution,
                started.elapsed().as_secs_f64(),
            );
        }
    }
    print!("{summary}");
    if trial.is_some() {
        return;
    }
    let file = CellTaskFile {
        comment: Some(format!(
            "Cluttered-cell task set (issue 18 item 5; robots/README.md): {PER_CELL} problems per cell type and robot, \
             made by `cargo run --release --example make_cells`. Every start and goal configuration is within the \
             limits and collision-free in its scene (self-collision too); goal_position and goal_orientation \
             (quaternion x, y, z, w) are the tip frame's at goal_q; direction is the RM direction, the approach into \
             the cell's target region. rrtstar planned each from start to goal_position in one of {TRIES} tries of \
             {TRY_ITERATIONS} iterations (seeds 1 to {TRIES}; robots/README.md gives the times)."
        )),
        tasks,
    };
    let lines: Vec<String> = file.tasks.iter().map(|t| format!("    {}", serde_json::to_string(t).unwrap())).collect();
    let text = format!(
        "{{\n  \"comment\": {},\n  \"tasks\": [\n{}\n  ]\n}}\n",
        serde_json::to_string(&file.comment).unwrap(),
        lines.join(",\n")
    );
    std::fs::write(root.join(CELL_TASKS), text).expect("tasks.json");
    println!("{} tasks written to {CELL_TASKS} in {:.0} s", file.tasks.len(), t0.elapsed().as_secs_f64());
}
