//! The model manifest (`manifest.json`, written by `models/training/simucap_train/export.py`).
//!
//! Only the fields the runtime needs are typed; the rest (layout, normalisation constants, training
//! record) is kept as raw JSON in [`Manifest::layout`] and [`Manifest::training`] for the pipeline to
//! interpret. Schema (format `simucap-models`, [`MANIFEST_VERSION`]):
//!
//! ```json
//! { "format": "simucap-models", "version": 1, "config": "full", "fps": 60.0,
//!   "layout": {...}, "evaluation_order": ["vrn", ...],
//!   "nets": [{ "name": "vrn", "kind": "lstm", "file": "vrn.onnx", "sha256": "...",
//!              "inputs":  [{"name": "x", "shape": ["batch", 72], "dtype": "float32"}],
//!              "outputs": [{"name": "vel", "shape": ["batch", 18], "dtype": "float32"}],
//!              "state": {"layers": 2, "hidden": 256, "inputs": ["h", "c"], "outputs": ["h_out", "c_out"]},
//!              "init": {"file": "vrn_init.onnx", "inputs": [...], "outputs": [...], "sha256": "..."}
//!                   /* or {"zeros": true} */ }],
//!   "tsn": { "kind": "kv_cache", "file": "tsn.onnx", "window": 40,
//!            "cache": {"layers": 4, "heads": 8, "head_dim": 16, "slots": 39},
//!            "inputs": [frame, kv, age, valid], "outputs": [root_vel, kv_new] } }
//! ```
//!
//! Dimensions are integers or names. `batch` is always 1 at run time; `layers` and `hidden` are
//! resolved from the net's `state`; any other name must be dynamic in the model.
use crate::error::NetsError;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The `format` string every manifest carries.
pub const MANIFEST_FORMAT: &str = "simucap-models";
/// The manifest version this runtime reads.
pub const MANIFEST_VERSION: u32 = 1;

/// One dimension of a tensor: fixed, or named (dynamic in the model).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum Dim {
    Fixed(i64),
    Named(String),
}

impl std::fmt::Display for Dim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Dim::Fixed(n) => write!(f, "{n}"),
            Dim::Named(s) => write!(f, "{s}"),
        }
    }
}

/// A named float32 tensor of a model's interface.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct TensorSpec {
    pub name: String,
    pub shape: Vec<Dim>,
    #[serde(default = "float32")]
    pub dtype: String,
    #[serde(default)]
    pub meaning: String,
}

fn float32() -> String {
    "float32".to_string()
}

impl TensorSpec {
    /// A float32 tensor spec (for callers that build specs in code).
    pub fn new(name: &str, shape: Vec<Dim>) -> Self {
        TensorSpec {
            name: name.to_string(),
            shape,
            dtype: float32(),
            meaning: String::new(),
        }
    }
}

/// The interface a model file must have.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ModelSpec {
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    /// Bindings of named dimensions (`layers`, `hidden`; `batch` is always 1).
    pub dims: Vec<(String, i64)>,
}

impl ModelSpec {
    /// The concrete run-time shape of `t` (batch = 1, other names from [`ModelSpec::dims`]).
    pub fn concrete(&self, t: &TensorSpec) -> Option<Vec<i64>> {
        t.shape
            .iter()
            .map(|d| match d {
                Dim::Fixed(n) => Some(*n),
                Dim::Named(n) if n == "batch" => Some(1),
                Dim::Named(n) => self.dims.iter().find(|(k, _)| k == n).map(|(_, v)| *v),
            })
            .collect()
    }

    /// One-line description for error messages: `inputs x[batch, 4], h[1, batch, 8]; outputs ...`.
    pub fn describe(&self) -> String {
        let list = |ts: &[TensorSpec]| {
            ts.iter()
                .map(|t| {
                    let dims: Vec<String> = t.shape.iter().map(Dim::to_string).collect();
                    format!("{}[{}] {}", t.name, dims.join(", "), t.dtype)
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "inputs {}; outputs {}",
            list(&self.inputs),
            list(&self.outputs)
        )
    }
}

/// `state` of a recurrent net.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct StateSpec {
    pub layers: i64,
    pub hidden: i64,
    /// `[h, c]` input names.
    pub inputs: Vec<String>,
    /// `[h_out, c_out]` output names.
    pub outputs: Vec<String>,
}

/// `init` of a recurrent net: a separate init graph, or zeros.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct InitSpec {
    #[serde(default)]
    pub file: Option<String>,
    #[serde(default)]
    pub inputs: Vec<TensorSpec>,
    #[serde(default)]
    pub outputs: Vec<TensorSpec>,
    #[serde(default)]
    pub sha256: Option<String>,
    #[serde(default)]
    pub zeros: bool,
}

/// One net of `nets`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct NetEntry {
    pub name: String,
    /// `lstm` (recurrent, with `state`) or `mlp` (stateless).
    pub kind: String,
    pub file: String,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    #[serde(default)]
    pub state: Option<StateSpec>,
    #[serde(default)]
    pub init: Option<InitSpec>,
    #[serde(default)]
    pub sha256: Option<String>,
}

impl NetEntry {
    fn dims(&self) -> Vec<(String, i64)> {
        match &self.state {
            Some(s) => vec![
                ("layers".to_string(), s.layers),
                ("hidden".to_string(), s.hidden),
            ],
            None => Vec::new(),
        }
    }

    /// The step graph's interface: named inputs + state inputs, named outputs + state outputs.
    pub fn step_spec(&self) -> ModelSpec {
        let mut spec = ModelSpec {
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            dims: self.dims(),
        };
        if let Some(s) = &self.state {
            let st = || {
                vec![
                    Dim::Fixed(s.layers),
                    Dim::Named("batch".into()),
                    Dim::Fixed(s.hidden),
                ]
            };
            spec.inputs
                .extend(s.inputs.iter().map(|n| TensorSpec::new(n, st())));
            spec.outputs
                .extend(s.outputs.iter().map(|n| TensorSpec::new(n, st())));
        }
        spec
    }

    /// The init graph's interface, when the net has one.
    pub fn init_spec(&self) -> Option<ModelSpec> {
        let init = self.init.as_ref()?;
        init.file.as_ref()?;
        Some(ModelSpec {
            inputs: init.inputs.clone(),
            outputs: init.outputs.clone(),
            dims: self.dims(),
        })
    }
}

/// `tsn.cache`: the key/value cache the one-frame TSN graph reads and extends.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
pub struct CacheSpec {
    pub layers: i64,
    pub heads: i64,
    pub head_dim: i64,
    /// Frames held: the window minus the current frame.
    pub slots: i64,
}

/// The kind of `tsn` entry this runtime runs.
pub const TSN_KIND: &str = "kv_cache";

/// `tsn`: the trajectory scale network as a one-frame graph with a key/value cache
/// (`frame, kv, age, valid -> root_vel, kv_new`; see [`crate::tsn`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct TsnEntry {
    #[serde(default)]
    pub name: Option<String>,
    /// Must be [`TSN_KIND`].
    #[serde(default)]
    pub kind: String,
    pub file: String,
    /// Frames a query attends to (itself and `cache.slots` before it).
    pub window: i64,
    #[serde(default)]
    pub cache: Option<CacheSpec>,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    #[serde(default)]
    pub sha256: Option<String>,
}

impl TsnEntry {
    /// The graph's interface as the manifest states it.
    pub fn spec(&self) -> ModelSpec {
        ModelSpec {
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            dims: Vec::new(),
        }
    }
}

/// A parsed, version-checked manifest, with the directory its files are relative to.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    #[serde(default)]
    pub config: String,
    #[serde(default)]
    pub fps: Option<f64>,
    #[serde(default)]
    pub evaluation_order: Vec<String>,
    pub nets: Vec<NetEntry>,
    #[serde(default)]
    pub tsn: Option<TsnEntry>,
    /// Input layout and normalisation constants (interpreted by the pipeline).
    #[serde(default)]
    pub layout: serde_json::Value,
    #[serde(default)]
    pub training: serde_json::Value,
    /// Directory the model files are relative to (the manifest's own directory).
    #[serde(skip)]
    pub dir: PathBuf,
    /// Where the manifest was read from.
    #[serde(skip)]
    pub path: PathBuf,
}

impl Manifest {
    /// Reads and checks `manifest.json` (format, version, net names unique, recurrent nets have
    /// `state`). Model files are checked when they are loaded.
    pub fn load(path: &Path) -> Result<Manifest, NetsError> {
        let err = |message: String| NetsError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        Self::parse(&text, path)
    }

    /// [`Manifest::load`] from text; `path` is used for messages and to resolve model files.
    pub fn parse(text: &str, path: &Path) -> Result<Manifest, NetsError> {
        let err = |message: String| NetsError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        let mut m: Manifest =
            serde_json::from_str(text).map_err(|e| err(format!("not a valid manifest: {e}")))?;
        if m.format != MANIFEST_FORMAT {
            return Err(err(format!(
                "format is {:?}, expected {MANIFEST_FORMAT:?}",
                m.format
            )));
        }
        if m.version != MANIFEST_VERSION {
            return Err(err(format!(
                "version {} is not supported; this runtime reads version {MANIFEST_VERSION}",
                m.version
            )));
        }
        for (i, n) in m.nets.iter().enumerate() {
            if m.nets[..i].iter().any(|o| o.name == n.name) {
                return Err(err(format!("net {:?} is listed twice", n.name)));
            }
            if n.kind == "lstm" {
                match &n.state {
                    Some(s) if s.inputs.len() == 2 && s.outputs.len() == 2 => {}
                    _ => {
                        return Err(err(format!(
                            "recurrent net {:?} needs a state with two inputs [h, c] and two outputs [h_out, c_out]",
                            n.name
                        )))
                    }
                }
            }
        }
        if let Some(t) = &m.tsn {
            if t.kind != TSN_KIND {
                return Err(err(format!(
                    "tsn has kind {:?}; this runtime runs the one-frame TSN with a key/value cache (kind {TSN_KIND:?}): \
                     re-export the model with models/training (simucap_train)",
                    t.kind
                )));
            }
            match &t.cache {
                Some(c) if c.slots == t.window - 1 && c.slots > 0 && c.layers > 0 && c.heads > 0 && c.head_dim > 0 => {}
                _ => {
                    return Err(err(format!(
                        "tsn needs a cache {{layers, heads, head_dim, slots}} with slots = window - 1 = {}, positive sizes",
                        t.window - 1
                    )))
                }
            }
        }
        m.path = path.to_path_buf();
        m.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(m)
    }

    /// The net called `name`.
    pub fn net(&self, name: &str) -> Result<&NetEntry, NetsError> {
        self.nets
            .iter()
            .find(|n| n.name == name)
            .ok_or_else(|| NetsError::Manifest {
                path: self.path.clone(),
                message: format!(
                    "no net named {name:?}; it lists {:?}",
                    self.nets
                        .iter()
                        .map(|n| n.name.as_str())
                        .collect::<Vec<_>>()
                ),
            })
    }

    /// A model file's full path.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}
