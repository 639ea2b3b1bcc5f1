//! Fuzz-style tests of the two file loaders that read untrusted bytes: the diffusion model (`.dm`) and the
//! trajectory data set (safetensors). Random byte flips, truncations and header edits must give an error or a
//! usable value, never a panic (issue 19, class 1).

use std::panic::{catch_unwind, AssertUnwindSafe};

use burn::tensor::Device;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rmplan::diffusion::dataset::{DatasetInfo, TrajectoryDataset};
use rmplan::diffusion::model::{DiffusionModel, MAGIC};

const SHIPPED_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5_diffusion.dm");

/// Splits a model file into its JSON header and the weights block (with its length prefix).
fn split_model(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let rest = &bytes[MAGIC.len()..];
    let len = u64::from_le_bytes(rest[..8].try_into().unwrap()) as usize;
    let header = serde_json::from_slice(&rest[8..8 + len]).unwrap();
    (header, rest[8 + len..].to_vec())
}

fn join_model(header: &serde_json::Value, weights: &[u8]) -> Vec<u8> {
    let header = serde_json::to_vec(header).unwrap();
    let mut bytes = MAGIC.to_vec();
    bytes.extend((header.len() as u64).to_le_bytes());
    bytes.extend(header);
    bytes.extend(weights);
    bytes
}

/// Loads `bytes` as a model and fails the test, naming `what`, if the loader panics.
fn load_model(bytes: &[u8], what: &str, device: &Device) -> Result<DiffusionModel, String> {
    match catch_unwind(AssertUnwindSafe(|| DiffusionModel::from_bytes(bytes, device))) {
        Ok(result) => result,
        Err(_) => panic!("the model loader panicked on: {what}"),
    }
}

/// Every numeric leaf of a JSON value, as a path of keys and indices.
fn numeric_paths(value: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        serde_json::Value::Number(_) => out.push(path.clone()),
        serde_json::Value::Object(map) => {
            for (key, v) in map {
                path.push(key.clone());
                numeric_paths(v, path, out);
                path.pop();
            }
        }
        serde_json::Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push(i.to_string());
                numeric_paths(v, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(value: &'a mut serde_json::Value, path: &[String]) -> &'a mut serde_json::Value {
    path.iter().fold(value, |v, key| match v {
        serde_json::Value::Array(items) => &mut items[key.parse::<usize>().unwrap()],
        other => &mut other[key.as_str()],
    })
}

#[test]
fn model_header_edits_are_errors_not_panics() {
    let device = Device::flex();
    let bytes = std::fs::read(SHIPPED_MODEL).unwrap();
    let (header, weights) = split_model(&bytes);
    load_model(&bytes, "the shipped model", &device).expect("the shipped model loads");

    // The issue's cases, by name.
    let named: [(&str, serde_json::Value); 9] = [
        ("/network/groups", 0.into()),
        ("/network/dim", (1u64 << 40).into()),
        ("/network/kernel", 1_000_000_001u64.into()),
        ("/network/dof", 0.into()),
        ("/network/multipliers", serde_json::json!([1, 2, u64::MAX])),
        ("/horizon", (1u64 << 40).into()),
        ("/diffusion_steps", 0.into()),
        ("/normalization/motion_scale/0", (-1.0).into()),
        ("/joint_names", serde_json::json!([])),
    ];
    for (pointer, value) in named {
        let mut edited = header.clone();
        *edited.pointer_mut(pointer).unwrap() = value.clone();
        let error =
            load_model(&join_model(&edited, &weights), &format!("{pointer} = {value}"), &device).expect_err(pointer);
        assert!(!error.is_empty() && !error.contains('\n'), "{pointer}: {error}");
    }

    // Every numeric field set to extreme values.
    let mut paths = Vec::new();
    numeric_paths(&header, &mut Vec::new(), &mut paths);
    assert!(paths.len() > 20, "{} numeric fields", paths.len());
    let extremes: [serde_json::Value; 7] =
        [0.into(), (-1).into(), 1e300.into(), u64::MAX.into(), (1u64 << 33).into(), 3.into(), serde_json::Value::Null];
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    for path in &paths {
        // The training record and normalisation have one value per joint; sample them, test the network fully.
        let is_network = path[0] == "network" || path[0] == "horizon" || path[0] == "diffusion_steps";
        let tries: Vec<&serde_json::Value> =
            if is_network { extremes.iter().collect() } else { vec![&extremes[rng.random_range(0..extremes.len())]] };
        for value in tries {
            let mut edited = header.clone();
            *at(&mut edited, path) = value.clone();
            let what = format!("{} = {value}", path.join("/"));
            // Either refused, or (a training-record number, say) a model that loads: never a panic.
            let _ = load_model(&join_model(&edited, &weights), &what, &device);
        }
    }
}

#[test]
fn model_byte_flips_and_truncations_are_errors_not_panics() {
    let device = Device::flex();
    let bytes = std::fs::read(SHIPPED_MODEL).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let header_end = MAGIC.len() + 8 + split_model(&bytes).0.to_string().len() + 8;
    for trial in 0..120 {
        let mut flipped = bytes.clone();
        // Half the trials hit the header and the weights' record metadata (its first kilobytes), half anywhere.
        let span = if trial % 2 == 0 { header_end + 4096 } else { bytes.len() };
        let flips = rng.random_range(1..=8);
        let mut at = Vec::new();
        for _ in 0..flips {
            let i = rng.random_range(0..span);
            flipped[i] ^= rng.random_range(1..=255u8);
            at.push(i);
        }
        let _ = load_model(&flipped, &format!("bytes flipped at {at:?}"), &device);
    }
    for _ in 0..40 {
        let cut = rng.random_range(0..bytes.len());
        load_model(&bytes[..cut], &format!("cut at {cut}"), &device).expect_err("a truncated model");
    }
}

fn tiny_dataset() -> TrajectoryDataset {
    let (count, horizon, dof) = (3, 8, 2);
    TrajectoryDataset {
        info: DatasetInfo {
            robot: "r".into(),
            urdf: "r.urdf".into(),
            base: "base".into(),
            tip: "tip".into(),
            joint_names: vec!["a".into(), "b".into()],
            horizon,
            seed: 0,
        },
        trajectories: (0..count * horizon * dof).map(|i| i as f32 * 0.01).collect(),
        endpoints: vec![0.5; count * 6],
    }
}

fn load_dataset(bytes: &[u8], what: &str) -> Result<TrajectoryDataset, String> {
    match catch_unwind(|| TrajectoryDataset::from_bytes(bytes)) {
        Ok(result) => result,
        Err(_) => panic!("the data set loader panicked on: {what}"),
    }
}

#[test]
fn dataset_byte_flips_and_header_edits_are_errors_not_panics() {
    let bytes = tiny_dataset().to_bytes().unwrap();
    load_dataset(&bytes, "the data set").expect("it loads");
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..2000 {
        let mut flipped = bytes.clone();
        let mut at = Vec::new();
        for _ in 0..rng.random_range(1..=4) {
            let i = rng.random_range(0..bytes.len());
            flipped[i] ^= rng.random_range(1..=255u8);
            at.push(i);
        }
        if let Ok(data) = load_dataset(&flipped, &format!("bytes flipped at {at:?}")) {
            // What loads is consistent: its sizes agree and its values are finite.
            assert_eq!(data.trajectories.len(), data.count() * data.info.horizon * data.info.dof());
            assert!(data.trajectories.iter().all(|v| v.is_finite()));
        }
    }
    for cut in 0..bytes.len() {
        load_dataset(&bytes[..cut], &format!("cut at {cut}")).expect_err("a truncated data set");
    }
    // Metadata edits: counts and horizons that do not fit the tensors, or overflow.
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + header_len]).unwrap();
    for (key, value) in [
        ("count", "0"),
        ("count", "18446744073709551615"),
        ("horizon", "0"),
        ("horizon", "4611686018427387904"),
        ("count", "-3"),
        ("joint_names", "[]"),
        ("joint_names", "{}"),
        ("format", "rmplan-trajectories-2"),
    ] {
        let mut edited = header.clone();
        edited["__metadata__"][key] = value.into();
        let text = serde_json::to_vec(&edited).unwrap();
        let mut file = (text.len() as u64).to_le_bytes().to_vec();
        file.extend(text);
        file.extend(&bytes[8 + header_len..]);
        load_dataset(&file, &format!("{key} = {value}")).expect_err(key);
    }
}
