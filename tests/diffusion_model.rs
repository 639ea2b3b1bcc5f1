//! The shipped diffusion models (`robots/ur5_diffusion.dm`, `robots/panda_diffusion.dm`): their samples against
//! the data they were trained on.

use std::path::Path;

use nalgebra::Vector3;
use rmplan::collision::ObstacleFilter;
use rmplan::diffusion::dataset::{generate, DatasetSpec};
use rmplan::diffusion::model::DiffusionModel;
use rmplan::diffusion::sampling::{sample, GuidanceSettings, RmGuidance, SampleRequest};
use rmplan::kinematics::{forward_kinematics, point_position};
use rmplan::metrics::{dimensionless_jerk, index_jerk, max_joint_step, summed_squared_jerk};
use rmplan::objective::RmSense;
use rmplan::planning::planner::diffusion::{spline_nodes, SPLINE_NODES};
use rmplan::planning::post::timing::smooth_and_time;
use rmplan::planning::task::{PAPER_GOAL, PAPER_START};
use rmplan::planning::timing_limits;
use rmplan::{ChainSpec, RobotModel, Workspace};

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * p).round() as usize]
}

/// A shipped robot with its model, and the generator settings its data set was made with.
struct Shipped {
    robot: RobotModel,
    model: DiffusionModel,
    device: burn::tensor::Device,
    data: DatasetSpec,
}

fn setup(urdf: &str, tip: Option<&str>, model: &str, scene: &str) -> Shipped {
    let chain = ChainSpec::new(None, tip);
    let robot = RobotModel::from_urdf_file(repo(urdf), &chain).unwrap();
    let device = burn::tensor::Device::flex();
    let model = DiffusionModel::read(&repo(model), &device).unwrap();
    // Held-out trajectories from the same generator (another seed than the training data's 0).
    let data = DatasetSpec {
        urdf: repo(urdf),
        base: None,
        tip: tip.map(str::to_string),
        count: 400,
        horizon: 48,
        seed: 12345,
        scene: Some(repo(scene)),
        filter: ObstacleFilter::Named(vec!["table".into()]),
        collision: None,
    };
    Shipped { robot, model, device, data }
}

fn ur5() -> Shipped {
    setup("robots/ur5.urdf", None, "robots/ur5_diffusion.dm", "robots/ur5_paper_scene.json")
}

fn panda() -> Shipped {
    setup("robots/panda_collision.urdf", Some("panda_hand_tcp"), "robots/panda_diffusion.dm", "robots/panda_scene.json")
}

#[test]
fn unguided_samples_are_within_limits_and_as_smooth_as_the_data() {
    check_unguided(ur5(), 1.0);
}

#[test]
fn the_panda_models_unguided_samples_are_within_limits_and_as_smooth_as_the_data() {
    // Measured: the dimensionless jerk's 95th percentile 1.024 × the data's (BENCHMARKS.md, issue 21).
    check_unguided(panda(), 1.05);
}

/// `shape_slack`: how much above the data's the samples' dimensionless jerk may be (95th percentiles).
fn check_unguided(shipped: Shipped, shape_slack: f64) {
    let Shipped { robot, model, device, data: spec } = shipped;
    assert_eq!(model.info.horizon, 48);
    assert_eq!(model.info.joint_names, robot.joint_names());
    let (data, _) = generate(&spec, &|| {}).unwrap();
    let n = robot.dof();
    // float32 storage can put a waypoint generated at a joint limit a few ulps past it (the Panda's 2.8973).
    let (low, high): (Vec<f64>, Vec<f64>) = robot.joints().iter().map(|j| (j.lower, j.upper)).unzip();
    let to_path = |t: &[f32]| -> Vec<Vec<f64>> {
        t.chunks(n).map(|w| w.iter().enumerate().map(|(k, &v)| (v as f64).clamp(low[k], high[k])).collect()).collect()
    };
    let data_paths: Vec<Vec<Vec<f64>>> = (0..data.count()).map(|i| to_path(data.trajectory(i))).collect();
    let mut data_step: Vec<f64> = data_paths.iter().map(|p| max_joint_step(p)).collect();
    let mut data_raw_jerk: Vec<f64> = data_paths.iter().map(|p| index_jerk(p)).collect();
    // Smoothness as the planners output it: the spline through 8 evenly spaced waypoints, timed.
    let timing = timing_limits(&robot);
    let lower: Vec<f64> = robot.joints().iter().map(|j| j.lower).collect();
    let upper: Vec<f64> = robot.joints().iter().map(|j| j.upper).collect();
    // (summed squared jerk, dimensionless squared jerk, duration)
    let timed_jerk = |path: &[Vec<f64>]| {
        let nodes = spline_nodes(path, SPLINE_NODES);
        let (t, _) = smooth_and_time(&nodes, &lower, &upper, &timing, 48, 0.02, &mut |_| true).unwrap();
        let duration = t.times[t.times.len() - 1];
        (summed_squared_jerk(&t.times, &t.positions), dimensionless_jerk(&t.times, &t.positions), duration)
    };
    let data_timed: Vec<(f64, f64, f64)> = data_paths.iter().map(|p| timed_jerk(p)).collect();
    let mut data_jerk: Vec<f64> = data_timed.iter().map(|j| j.0).collect();
    let mut data_shape_jerk: Vec<f64> = data_timed.iter().map(|j| j.1).collect();
    let mut data_duration: Vec<f64> = data_timed.iter().map(|j| j.2).collect();

    // No guidance at all: the model's own distribution, from four held-out starts.
    let guidance = GuidanceSettings { goal_weight: 0.0, ..GuidanceSettings::new(None) };
    let (mut steps, mut jerks, mut raw_jerks) = (Vec::new(), Vec::new(), Vec::new());
    let (mut shape_jerks, mut durations) = (Vec::new(), Vec::new());
    for (k, start) in data_paths.iter().step_by(100).map(|p| &p[0]).enumerate() {
        let request = SampleRequest { start, goal: Vector3::zeros(), batch: 16, seed: k as u64, guidance: &guidance };
        for path in sample(&model, &robot, &request, &device).unwrap().trajectories {
            assert_eq!(&path[0], start, "the start is imposed");
            assert!(path.iter().all(|q| robot.within_limits(q)), "a sample leaves the joint limits");
            steps.push(max_joint_step(&path));
            let (jerk, shape_jerk, duration) = timed_jerk(&path);
            jerks.push(jerk);
            shape_jerks.push(shape_jerk);
            durations.push(duration);
            raw_jerks.push(index_jerk(&path));
        }
    }
    let (s95, d95) = (percentile(&mut steps, 0.95), percentile(&mut data_step, 0.95));
    let (j95, dj95) = (percentile(&mut jerks, 0.95), percentile(&mut data_jerk, 0.95));
    let (r95, dr95) = (percentile(&mut raw_jerks, 0.95), percentile(&mut data_raw_jerk, 0.95));
    let (x95, dx95) = (percentile(&mut shape_jerks, 0.95), percentile(&mut data_shape_jerk, 0.95));
    let (t50, dt50) = (percentile(&mut durations, 0.5), percentile(&mut data_duration, 0.5));
    eprintln!(
        "95th percentiles: max joint step {s95:.4} (data {d95:.4}); timed jerk {j95:.0} (data {dj95:.0}); \
         dimensionless jerk {x95:.0} (data {dx95:.0}); raw waypoint jerk {r95:.5} (data {dr95:.5}); \
         median duration {t50:.2} s (data {dt50:.2} s)"
    );
    assert!(s95 <= d95, "max joint step: samples {s95:.4} vs data {d95:.4}");
    // As smooth as the data: the dimensionless squared jerk (independent of the motion's duration and size).
    assert!(x95 <= shape_slack * dx95, "dimensionless jerk: samples {x95:.0} vs data {dx95:.0}");
    // The summed squared jerk grows as L² / T⁵: unguided samples (no goal) make shorter motions than the data's
    // cube-to-cube ones, and timed at the same limits those carry more of it. Measured with the shipped model:
    // 1.11× the data's at the 95th percentile (1.18× on 512 samples, BENCHMARKS.md); this guards that level.
    assert!(j95 <= 1.3 * dj95, "timed jerk: samples {j95:.0} vs data {dj95:.0}");
}

#[test]
fn guided_samples_reach_the_goal_and_rm_guidance_lowers_rm() {
    let summary = check_guided(&ur5(), &PAPER_START, Vector3::from(PAPER_GOAL), Vector3::x());
    assert!(summary[0].0 >= 16 && summary[1].0 >= 16, "half the samples end within 5 cm: {summary:?}");
    assert!(summary[1].1 < 0.8 * summary[0].1, "RM guidance lowers the batch's mean cumulative RM: {summary:?}");
}

#[test]
fn the_panda_models_guided_samples_reach_the_goal_and_rm_guidance_lowers_rm() {
    // The held-out set's Panda task C10 → C14 along y, from a held-out trajectory's start near C10.
    let shipped = panda();
    let (data, _) = generate(&DatasetSpec { count: 40, ..shipped.data.clone() }, &|| {}).unwrap();
    let n = shipped.robot.dof();
    let c10 = Vector3::new(0.25, 0.10, 0.30);
    let mut ws = Workspace::new(&shipped.robot);
    let start: Vec<f64> = (0..data.count())
        .map(|i| data.trajectory(i)[..n].iter().map(|&v| v as f64).collect::<Vec<f64>>())
        .min_by(|a, b| {
            let mut d = |q: &[f64]| {
                forward_kinematics(&shipped.robot, &mut ws, q);
                (point_position(&ws, &shipped.robot.tip_point()) - c10).norm()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let summary = check_guided(&shipped, &start, Vector3::new(0.55, 0.10, 0.30), Vector3::y());
    assert!(summary[0].0 >= 16 && summary[1].0 >= 16, "half the samples end within 5 cm: {summary:?}");
    // Measured: 32 of 32 reach it either way, and RM guidance lowers the mean by 17% (BENCHMARKS.md, issue 21).
    assert!(summary[1].1 < 0.9 * summary[0].1, "RM guidance lowers the batch's mean cumulative RM: {summary:?}");
}

/// For goal guidance alone and with RM guidance: (samples ending within 5 cm of `goal`, mean cumulative RM along
/// `u`) of a batch of 32 from `start`.
fn check_guided(shipped: &Shipped, start: &[f64], goal: Vector3<f64>, u: Vector3<f64>) -> Vec<(usize, f64)> {
    let Shipped { robot, model, device, .. } = shipped;
    let mut ws = Workspace::new(robot);
    let tip = robot.tip_point();
    let mut summary = Vec::new();
    for rm in [
        None,
        Some(RmGuidance {
            direction: u,
            sense: RmSense::Minimize,
            weight: GuidanceSettings::DEFAULT_RM_WEIGHT,
            near_goal_nullspace: true,
        }),
    ] {
        let guidance = GuidanceSettings::new(rm);
        let request = SampleRequest { start, goal, batch: 32, seed: 7, guidance: &guidance };
        let batch = sample(model, robot, &request, device).unwrap();
        let mut reached = 0;
        let mut rm_sum = 0.0;
        for path in &batch.trajectories {
            forward_kinematics(robot, &mut ws, path.last().unwrap());
            if (point_position(&ws, &tip) - goal).norm() < 0.05 {
                reached += 1;
            }
            for q in path {
                rm_sum += rmplan::reflected_mass(robot, &mut ws, q, &u, &tip, &Default::default()).unwrap().value;
            }
        }
        summary.push((reached, rm_sum / batch.trajectories.len() as f64));
    }
    eprintln!("goal-guided: {:?}, with RM guidance: {:?}", summary[0], summary[1]);
    summary
}
