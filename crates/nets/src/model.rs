//! Loading one ONNX model file into a session and checking it against its [`ModelSpec`].
//!
//! Sessions are single-threaded by default (`with_intra_threads(1)`: per-frame latency on a small
//! edge CPU; STACK.md measured the fixed cost of one run at about 12 us) with all graph
//! optimisations on (`GraphOptimizationLevel::All`).
use crate::error::NetsError;
use crate::library::Runtime;
use crate::manifest::{Dim, ModelSpec, TensorSpec};
use ort::session::builder::GraphOptimizationLevel;
use ort::session::Session;
use ort::value::{Outlet, TensorElementType, ValueType};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Session options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SessionOptions {
    /// Intra-op threads (default 1).
    pub intra_threads: usize,
}

impl Default for SessionOptions {
    fn default() -> Self {
        SessionOptions { intra_threads: 1 }
    }
}

/// A loaded, checked model.
#[derive(Debug)]
pub struct Model {
    pub(crate) session: Session,
    pub(crate) path: PathBuf,
    pub(crate) spec: ModelSpec,
}

impl Model {
    /// Loads `path` and checks that its inputs and outputs are exactly `spec`'s (names, float32,
    /// shapes; dynamic model dimensions match named spec dimensions; a named spec dimension that is
    /// bound (`batch` = 1, `layers`, `hidden`) also accepts that fixed size). `sha256`, when given,
    /// must match the file's hex digest.
    pub fn load(
        rt: &Runtime,
        path: &Path,
        spec: &ModelSpec,
        sha256: Option<&str>,
        options: SessionOptions,
    ) -> Result<Model, NetsError> {
        let expected = spec.describe();
        if !path.is_file() {
            return Err(NetsError::ModelMissing {
                path: path.to_path_buf(),
                expected,
            });
        }
        let corrupt = |message: String| NetsError::ModelCorrupt {
            path: path.to_path_buf(),
            message,
            expected: expected.clone(),
        };
        let bytes = std::fs::read(path).map_err(|e| corrupt(format!("cannot read: {e}")))?;
        if let Some(want) = sha256 {
            let got = hex(&Sha256::digest(&bytes));
            if !got.eq_ignore_ascii_case(want) {
                return Err(corrupt(format!(
                    "sha256 is {got}, the manifest says {want}"
                )));
            }
        }
        let session = Session::builder(&rt.env)
            .map_err(|e| corrupt(format!("session builder: {e}")))?
            .with_intra_threads(options.intra_threads.max(1))
            .map_err(|e| corrupt(format!("intra threads: {e}")))?
            .with_optimization_level(GraphOptimizationLevel::All)
            .map_err(|e| corrupt(format!("optimisation level: {e}")))?
            .commit_from_memory(&bytes)
            .map_err(|e| corrupt(format!("ONNX Runtime cannot load it: {e}")))?;
        let mismatch = |problem: String| NetsError::ModelMismatch {
            path: path.to_path_buf(),
            problem,
            expected: expected.clone(),
        };
        check_side("input", session.inputs(), &spec.inputs, spec).map_err(mismatch)?;
        check_side("output", session.outputs(), &spec.outputs, spec).map_err(mismatch)?;
        Ok(Model {
            session,
            path: path.to_path_buf(),
            spec: spec.clone(),
        })
    }

    /// The file this model was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its checked interface.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn check_side(
    side: &str,
    outlets: &[Outlet],
    want: &[TensorSpec],
    spec: &ModelSpec,
) -> Result<(), String> {
    let names: Vec<&str> = outlets.iter().map(Outlet::name).collect();
    for w in want {
        if !names.contains(&w.name.as_str()) {
            return Err(format!(
                "it has no {side} named `{}` (its {side}s: {names:?})",
                w.name
            ));
        }
    }
    for o in outlets {
        let Some(w) = want.iter().find(|w| w.name == o.name()) else {
            return Err(format!(
                "it has an unexpected {side} `{}` (expected {side}s: {:?})",
                o.name(),
                want.iter().map(|w| w.name.as_str()).collect::<Vec<_>>()
            ));
        };
        if w.dtype != "float32" {
            return Err(format!(
                "the manifest gives `{}` dtype {}, the runtime supports float32 only",
                w.name, w.dtype
            ));
        }
        let ValueType::Tensor { ty, shape, .. } = o.dtype() else {
            return Err(format!("{side} `{}` is not a tensor", o.name()));
        };
        if *ty != TensorElementType::Float32 {
            return Err(format!(
                "{side} `{}` has element type {ty:?}, expected float32",
                o.name()
            ));
        }
        let got: &[i64] = shape;
        let ok = got.len() == w.shape.len()
            && got.iter().zip(&w.shape).all(|(&g, d)| match d {
                Dim::Fixed(n) => g == *n,
                Dim::Named(n) => {
                    g < 0
                        || (n == "batch" && g == 1)
                        || spec.dims.iter().any(|(k, v)| k == n && *v == g)
                }
            });
        if !ok {
            return Err(format!(
                "{side} `{}` has shape {got:?} (-1 = dynamic), expected [{}]",
                o.name(),
                w.shape
                    .iter()
                    .map(Dim::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    Ok(())
}

/// One output of [`Model::run`].
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub name: String,
    pub shape: Vec<i64>,
    pub data: Vec<f32>,
}

impl Model {
    /// Runs the model once on `(name, shape, data)` inputs and returns every output, in the model's
    /// output order. Allocates (inputs are copied, outputs are owned): for one-off runs (init nets,
    /// tools, tests); the per-frame runners are [`crate::RecurrentNet`] and [`crate::TsnRunner`].
    pub fn run(&mut self, inputs: &[(&str, &[i64], &[f32])]) -> Result<Vec<Output>, NetsError> {
        let context = format!("running {}", self.path.display());
        let mut values: Vec<(String, ort::session::SessionInputValue<'static>)> = Vec::new();
        for (name, shape, data) in inputs {
            let n: i64 = shape.iter().product();
            if n < 0 || n as usize != data.len() {
                return Err(NetsError::InputLength {
                    net: self.path.display().to_string(),
                    input: (*name).to_string(),
                    got: data.len(),
                    expected: n.max(0) as usize,
                });
            }
            let t = ort::value::Tensor::from_array((shape.to_vec(), data.to_vec()))
                .map_err(|e| NetsError::runtime(&context, e))?;
            values.push(((*name).to_string(), t.into()));
        }
        let outputs = self
            .session
            .run(values)
            .map_err(|e| NetsError::runtime(&context, e))?;
        let mut result = Vec::new();
        for (name, value) in outputs.iter() {
            let (shape, data) = value
                .try_extract_tensor::<f32>()
                .map_err(|e| NetsError::runtime(&context, e))?;
            result.push(Output {
                name: name.to_string(),
                shape: shape.to_vec(),
                data: data.to_vec(),
            });
        }
        Ok(result)
    }
}

/// Net `name` of `manifest` and its step graph, loaded and checked against the manifest (file,
/// interface, sha256): the shared first step of every net wrapper.
pub(crate) fn load_step<'m>(
    rt: &crate::library::Runtime,
    manifest: &'m crate::manifest::Manifest,
    name: &str,
    options: SessionOptions,
) -> Result<(&'m crate::manifest::NetEntry, Model), NetsError> {
    let entry = manifest.net(name)?;
    let model = Model::load(
        rt,
        &manifest.file(&entry.file),
        &entry.step_spec(),
        entry.sha256.as_deref(),
        options,
    )?;
    Ok((entry, model))
}
