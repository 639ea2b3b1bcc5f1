//! Criterion benchmarks of the RM core: value, value + gradient, and a parallel batch of 10⁵ configurations,
//! on the UR5 and the Panda. Single-configuration timings loop over the Pinocchio fixture configurations, the
//! same ones `benches/pinocchio/compare.sh` feeds to Pinocchio's C++.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rmplan::batch::reflected_mass_batch;
use rmplan::{reflected_mass, reflected_mass_gradient, ChainSpec, RmOptions, RobotModel, Workspace};

struct Case {
    name: &'static str,
    model: RobotModel,
    configurations: Vec<Vec<f64>>,
}

fn case(name: &'static str, fixture: &str) -> Case {
    let dir = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{dir}/tests/fixtures/{fixture}")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let spec = ChainSpec::new(v["base"].as_str(), v["tip"].as_str());
    let model = RobotModel::from_urdf_file(format!("{dir}/{}", v["urdf"].as_str().unwrap()), &spec).unwrap();
    let configurations = v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    Case { name, model, configurations }
}

fn cases() -> Vec<Case> {
    vec![case("ur5", "pinocchio_ur5.json"), case("panda", "pinocchio_panda.json")]
}

fn single(c: &mut Criterion) {
    let u = Vector3::x();
    let opts = RmOptions::default();
    for case in cases() {
        let m = &case.model;
        let tip = m.tip_point();
        let mut ws = Workspace::new(m);
        let mut grad = vec![0.0; m.dof()];
        let mut group = c.benchmark_group(format!("rm_core/{}", case.name));
        group.throughput(Throughput::Elements(case.configurations.len() as u64));
        group.bench_function("value", |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for q in &case.configurations {
                    sum += reflected_mass(m, &mut ws, black_box(q), &u, &tip, &opts).unwrap().value;
                }
                sum
            })
        });
        group.bench_function("value_and_gradient", |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for q in &case.configurations {
                    sum += reflected_mass_gradient(m, &mut ws, black_box(q), &u, &tip, &opts, &mut grad).unwrap().value;
                    sum += grad[0];
                }
                sum
            })
        });
        group.finish();
    }
}

fn batch(c: &mut Criterion) {
    let u = Vector3::x();
    let opts = RmOptions::default();
    for case in cases() {
        let m = &case.model;
        let n = m.dof();
        // 10⁵ configurations: the fixture ones, cycled, each offset a little so no two are equal.
        let count = case.configurations.len();
        let flat: Vec<f64> = (0..100_000)
            .flat_map(|i| {
                let offset = 1e-6 * (i / count) as f64;
                case.configurations[i % count].iter().map(move |v| v + offset)
            })
            .collect();
        assert_eq!(flat.len(), 100_000 * n);
        let mut group = c.benchmark_group(format!("rm_batch/{}", case.name));
        group.throughput(Throughput::Elements(100_000));
        group.sample_size(10);
        group.bench_function("value_1e5", |b| {
            b.iter(|| reflected_mass_batch(m, black_box(&flat), &u, &m.tip_point(), &opts).unwrap())
        });
        group.finish();
    }
}

/// Time-optimal timing of the TOPP-RA fixture's curves (rmplan plans' paths and 48-waypoint trajectories), each
/// resampled at 48 waypoints and checked every millisecond: one iteration times every curve once.
fn timing(c: &mut Criterion) {
    use rmplan::planning::post::time_optimal::time_optimal;
    use rmplan::planning::post::timing::{smooth, Curve, Shape, TimingLimits};
    let dir = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{dir}/tests/fixtures/toppra_timing.json")).unwrap();
    let fixture: serde_json::Value = serde_json::from_str(&text).unwrap();
    let numbers =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let curves: Vec<(Curve, Shape, TimingLimits)> = fixture["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|case| {
            let nodes: Vec<Vec<f64>> = case["nodes"].as_array().unwrap().iter().map(numbers).collect();
            let n = nodes[0].len();
            let limits = TimingLimits {
                max_velocity: numbers(&case["max_velocity"]),
                max_acceleration: numbers(&case["max_acceleration"]),
            };
            let (curve, shape) = smooth(&nodes, &vec![-10.0; n], &vec![10.0; n], 0.02, &mut |_| true).unwrap();
            (curve, shape, limits)
        })
        .collect();
    let mut group = c.benchmark_group("timing");
    group.throughput(Throughput::Elements(curves.len() as u64));
    group.bench_function("time_optimal_48_waypoints", |b| {
        b.iter(|| {
            for (curve, shape, limits) in &curves {
                let n = limits.max_velocity.len();
                black_box(time_optimal(curve, *shape, limits, 48, &vec![-10.0; n], &vec![10.0; n]).unwrap());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, single, batch, timing);
criterion_main!(benches);
