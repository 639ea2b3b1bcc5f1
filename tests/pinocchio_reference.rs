//! The RM core against Pinocchio: mass matrix, Jacobian, tip position, RM (tip, other links, worst case) and the
//! closed-form gradient against central differences of Pinocchio's RM. Fixtures come from
//! `tests/reference/pinocchio_reference.py` (PyPI `pin`), committed so this test needs no Python.

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, Rotation3, Vector3};
use rmplan::{
    kinematics, reflected_mass, reflected_mass_gradient, unit_direction, worst_case, ChainSpec, RmOptions, RobotModel,
    Workspace,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    base: String,
    tip: String,
    joint_names: Vec<String>,
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
struct Sample {
    q: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    jacobian: Vec<Vec<f64>>,
    tip_position: [f64; 3],
    rm: Vec<DirectionalRm>,
    rm_worst: Worst,
    link_points: Vec<LinkPoint>,
}

#[derive(Deserialize)]
struct DirectionalRm {
    u: [f64; 3],
    rm: f64,
    grad_fd: Vec<f64>,
}

#[derive(Deserialize)]
struct Worst {
    rm: f64,
    direction: [f64; 3],
}

#[derive(Deserialize)]
struct LinkPoint {
    link: String,
    point: [f64; 3],
    u: [f64; 3],
    rm: f64,
}

fn load(name: &str) -> (Fixture, RobotModel) {
    let dir = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{dir}/tests/fixtures/{name}")).unwrap();
    let fixture: Fixture = serde_json::from_str(&text).unwrap();
    let model = RobotModel::from_urdf_file(
        format!("{dir}/{}", fixture.urdf),
        &ChainSpec::new(Some(&fixture.base), Some(&fixture.tip)),
    )
    .unwrap();
    assert_eq!(model.joint_names(), fixture.joint_names);
    assert!(fixture.samples.len() >= 50, "at least 50 reference configurations");
    (fixture, model)
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-300)
}

fn check_robot(name: &str) {
    let (fixture, model) = load(name);
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let opts = RmOptions::default();
    let tip = model.tip_point();
    let mut jac = DMatrix::zeros(6, n);
    let mut grad = vec![0.0; n];
    for (i, s) in fixture.samples.iter().enumerate() {
        kinematics::forward_kinematics(&model, &mut ws, &s.q);
        rmplan::crba::mass_matrix(&model, &mut ws);
        let m_ref = DMatrix::from_fn(n, n, |r, c| s.mass_matrix[r][c]);
        let m_err = (ws.mass_matrix() - &m_ref).amax() / m_ref.amax();
        assert!(m_err < 1e-9, "{name} sample {i}: mass matrix relative error {m_err:e}");

        kinematics::point_jacobian(&model, &ws, &tip, &mut jac);
        let j_ref = DMatrix::from_fn(6, n, |r, c| s.jacobian[r][c]);
        let j_err = (&jac - &j_ref).amax() / j_ref.amax();
        assert!(j_err < 1e-9, "{name} sample {i}: Jacobian relative error {j_err:e}");
        let p = kinematics::point_position(&ws, &tip);
        assert!((p - Vector3::from(s.tip_position)).amax() < 1e-12, "{name} sample {i}: tip position");

        for d in &s.rm {
            let u = unit_direction(d.u).unwrap();
            let value = reflected_mass(&model, &mut ws, &s.q, &u, &tip, &opts).unwrap();
            assert!(!value.saturated);
            assert!(rel_close(value.value, d.rm, 1e-9), "{name} sample {i}: rm {} vs {}", value.value, d.rm);
            let with_grad = reflected_mass_gradient(&model, &mut ws, &s.q, &u, &tip, &opts, &mut grad).unwrap();
            assert_eq!(with_grad, value);
            let scale = d.grad_fd.iter().fold(0.0f64, |a, g| a.max(g.abs()));
            for k in 0..n {
                // Central differences with h = 1e-6 are good to ~1e-9 of the RM; allow for that.
                let tol = 1e-6 * scale + 1e-8 * d.rm;
                assert!(
                    (grad[k] - d.grad_fd[k]).abs() < tol,
                    "{name} sample {i} joint {k}: analytic {} vs finite-difference {}",
                    grad[k],
                    d.grad_fd[k]
                );
            }
        }

        let worst = worst_case(&model, &mut ws, &s.q, &tip, &opts).unwrap();
        assert!(rel_close(worst.rm.value, s.rm_worst.rm, 1e-9), "{name} sample {i}: worst-case RM");
        assert!(worst.direction.dot(&Vector3::from(s.rm_worst.direction)).abs() > 1.0 - 1e-9);

        for lp in &s.link_points {
            let point = model.link_point(&lp.link, Vector3::from(lp.point)).unwrap();
            let u = unit_direction(lp.u).unwrap();
            let value = reflected_mass(&model, &mut ws, &s.q, &u, &point, &opts).unwrap();
            assert!(rel_close(value.value, lp.rm, 1e-9), "{name} sample {i}: RM at {} {}", lp.link, value.value);
        }
    }
}

#[test]
fn ur5_matches_pinocchio() {
    check_robot("pinocchio_ur5.json");
}

#[test]
fn panda_matches_pinocchio() {
    check_robot("pinocchio_panda.json");
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for name in ["pinocchio_ur5.json", "pinocchio_panda.json"] {
        let (fixture, model) = load(name);
        let mut ws = Workspace::new(&model);
        for s in &fixture.samples {
            kinematics::forward_kinematics(&model, &mut ws, &s.q);
            rmplan::crba::mass_matrix(&model, &mut ws);
            let m = ws.mass_matrix().clone();
            assert_eq!(m, m.transpose());
            let eigen = m.symmetric_eigenvalues();
            assert!(eigen.min() > 0.0, "{name}: M has eigenvalue {}", eigen.min());
        }
    }
}

#[test]
fn rm_is_even_in_direction_and_invariant_to_world_rotation() {
    for name in ["pinocchio_ur5.json", "pinocchio_panda.json"] {
        let (fixture, mut model) = load(name);
        let mut ws = Workspace::new(&model);
        let opts = RmOptions::default();
        let tip = model.tip_point();
        let rotation = *Rotation3::from_euler_angles(0.4, -1.1, 2.3).matrix();
        let shift = Vector3::new(0.3, -0.2, 0.9);
        let mut values = Vec::new();
        for s in &fixture.samples {
            let u = unit_direction(s.rm[3].u).unwrap();
            let plus = reflected_mass(&model, &mut ws, &s.q, &u, &tip, &opts).unwrap().value;
            let minus = reflected_mass(&model, &mut ws, &s.q, &-u, &tip, &opts).unwrap().value;
            assert!(rel_close(minus, plus, 1e-12));
            values.push((u, plus));
        }
        model.set_base_pose(rotation, shift);
        assert_eq!(model.base_pose(), (rotation, shift));
        for (s, (u, before)) in fixture.samples.iter().zip(values) {
            let rotated: Vector3<f64> = rotation * u;
            let after = reflected_mass(&model, &mut ws, &s.q, &rotated, &tip, &opts).unwrap().value;
            assert!(rel_close(after, before, 1e-10), "{name}: {after} vs {before}");
        }
    }
}

/// Payloads (`tests/reference/pinocchio_payload.py`): Pinocchio's UR5 with the body appended at `tool0`.
#[derive(Deserialize)]
struct PayloadFixture {
    urdf: String,
    base: String,
    tip: String,
    cases: Vec<PayloadCase>,
}

#[derive(Deserialize)]
struct PayloadCase {
    payload: PayloadSpec,
    samples: Vec<PayloadSample>,
}

#[derive(Deserialize)]
struct PayloadSpec {
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 6],
}

#[derive(Deserialize)]
struct PayloadSample {
    q: Vec<f64>,
    #[serde(rename = "M")]
    mass_matrix: Vec<Vec<f64>>,
    rm: Vec<DirectionalRm>,
}

#[test]
fn payload_rm_matches_pinocchio() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{dir}/tests/fixtures/pinocchio_ur5_payload.json")).unwrap();
    let fixture: PayloadFixture = serde_json::from_str(&text).unwrap();
    let plain = RobotModel::from_urdf_file(
        format!("{dir}/{}", fixture.urdf),
        &ChainSpec::new(Some(&fixture.base), Some(&fixture.tip)),
    )
    .unwrap();
    let options = RmOptions::default();
    for case in &fixture.cases {
        let p = &case.payload;
        let payload = rmplan::robot::Payload::new(p.mass, Vector3::from(p.com), p.inertia).unwrap();
        let mut model = plain.clone();
        model.attach_payload(&payload);
        let (mut ws, mut plain_ws) = (Workspace::new(&model), Workspace::new(&plain));
        let tip = model.tip_point();
        let mut gradient = vec![0.0; model.dof()];
        for s in &case.samples {
            rmplan::crba::mass_matrix(&model, {
                kinematics::forward_kinematics(&model, &mut ws, &s.q);
                &mut ws
            });
            for r in 0..6 {
                for c in 0..6 {
                    assert!((ws.mass_matrix()[(r, c)] - s.mass_matrix[r][c]).abs() < 1e-10, "M[{r}][{c}]");
                }
            }
            for d in &s.rm {
                let u = unit_direction(d.u).unwrap();
                let m = reflected_mass_gradient(&model, &mut ws, &s.q, &u, &tip, &options, &mut gradient).unwrap();
                assert!(rel_close(m.value, d.rm, 1e-10), "payload {} kg: RM {} vs {}", p.mass, m.value, d.rm);
                for k in 0..6 {
                    assert!((gradient[k] - d.grad_fd[k]).abs() < 1e-6 * (1.0 + d.rm), "gradient {k}");
                }
                // The payload is felt: RM differs from the bare arm's.
                let bare = reflected_mass(&plain, &mut plain_ws, &s.q, &u, &tip, &options).unwrap().value;
                assert!(m.value > bare + 1e-3, "payload {} kg: {} vs bare {bare}", p.mass, m.value);
            }
        }
    }
}
