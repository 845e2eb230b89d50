#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
#![allow(dead_code)]
//! Shared test helpers: fixture paths, the runtime-or-skip rule (as crates/nets), golden files,
//! and a performer take with its synthesised sensors.
use glam::{Quat, Vec3};
use simucap_body::{Body, Pose, NUM_SENSORS};
use simucap_pipeline::{CalibratedFrame, Config, InputFrame, Pipeline, PipelineOptions};
use std::path::PathBuf;

pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

pub fn models_dir() -> PathBuf {
    fixtures().join("models")
}

/// Whether ONNX Runtime is available; with env `CI` set a missing library FAILS the test (the
/// project's venv has it), otherwise the test is skipped with a message.
pub fn runtime_or_skip(test: &str) -> bool {
    match simucap_nets::runtime(None) {
        Ok(_) => true,
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("{test}: CI is set but ONNX Runtime is not available: {e}")
        }
        Err(e) => {
            eprintln!("SKIPPED {test}: ONNX Runtime not available: {e}");
            false
        }
    }
}

pub fn pipeline(config: Config, body: &Body) -> Pipeline {
    let opts = PipelineOptions {
        models_dir: models_dir(),
        config,
        ort_library: None,
        threads: 1,
    };
    Pipeline::new(&opts, body).unwrap()
}

/// A golden file's tensors (f32, little-endian) by name, with shapes.
pub struct Golden {
    pub tensors: Vec<(String, Vec<usize>, Vec<f32>)>,
}

impl Golden {
    pub fn load(config: &str) -> Golden {
        let path = fixtures()
            .join("golden")
            .join(config)
            .join("golden_0.safetensors");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        let mut tensors = Vec::new();
        for (name, view) in st.tensors() {
            assert_eq!(view.dtype(), safetensors::Dtype::F32, "{name}");
            let data = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            tensors.push((name, view.shape().to_vec(), data));
        }
        tensors.sort_by(|a, b| a.0.cmp(&b.0));
        Golden { tensors }
    }

    pub fn get(&self, name: &str) -> &[f32] {
        &self
            .tensors
            .iter()
            .find(|t| t.0 == name)
            .unwrap_or_else(|| panic!("golden tensor {name} missing"))
            .2
    }

    pub fn frames(&self) -> usize {
        self.get("x").len() / 72
    }

    /// Row `t` of a `[T, w]` tensor.
    pub fn row(&self, name: &str, t: usize) -> &[f32] {
        let d = self.get(name);
        let w = d.len() / self.frames();
        &d[t * w..(t + 1) * w]
    }

    /// The raw sensor frame `t` as the pipeline's input (global orientations xyzw, free acc).
    pub fn input(&self, t: usize) -> InputFrame {
        let ori = self.row("imu_ori", t);
        let acc = self.row("imu_acc", t);
        let bone = std::array::from_fn(|i| {
            Quat::from_xyzw(ori[4 * i], ori[4 * i + 1], ori[4 * i + 2], ori[4 * i + 3])
        });
        let acceleration = std::array::from_fn(|i| Vec3::from_slice(&acc[3 * i..3 * i + 3]));
        InputFrame::all_present(
            (t as u64 * 1_000_000) / 60,
            CalibratedFrame { bone, acceleration },
        )
    }
}

pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// A performer take: poses and the calibrated frames ideally mounted sensors would give (the
/// synthesiser's orientations are the segment orientations, its accelerations world free
/// accelerations).
pub struct Take {
    pub poses: Vec<Pose>,
    pub frames: Vec<CalibratedFrame>,
}

pub fn performer_take(body: &Body, seed: u64, seconds: f32) -> Take {
    let poses = simucap_performer::generate(body, seed, seconds, 60.0);
    let imu = simucap_imusim::synthesize(body, &poses, 60.0);
    let frames = imu
        .iter()
        .map(|f| CalibratedFrame {
            bone: f.ori,
            acceleration: f.free_acc,
        })
        .collect();
    Take { poses, frames }
}

pub fn time_us(k: usize) -> u64 {
    (k as u64 * 1_000_000) / 60
}

pub fn all_present(k: usize, frame: CalibratedFrame) -> InputFrame {
    InputFrame {
        time_us: time_us(k),
        frame,
        present: [true; NUM_SENSORS],
    }
}
