//! [`RecurrentNet`]: a single-step recurrent graph (`inputs.., h, c -> outputs.., h_out, c_out`)
//! whose state persists across frames.
//!
//! ONNX Runtime is stateless (STACK.md), so the state is fed back by the caller. Here it lives in two
//! preallocated pairs of ONNX Runtime tensors, `state[0]` and `state[1]`, and two `IoBinding`s built
//! once at load time: binding `k` reads `h, c` from `state[k]` and writes `h_out, c_out` into
//! `state[1 - k]` (double buffering: no copy of the state, no tensor allocated per frame). The named
//! inputs and outputs are preallocated tensors bound in both bindings; a step copies the caller's
//! input slices into the input tensors, runs the binding of the current parity and flips it.
//!
//! What still allocates per step (measured by `tests/alloc.rs` with a counting global allocator):
//! `ort`'s `run_binding` builds its `SessionOutputs` map on the Rust heap — 6 allocations per step for
//! the fixture LSTM (3 bound outputs), 2 per push for the window model (1 output), constant over
//! 100 and 300 steps — and ONNX Runtime itself may allocate inside its kernels with its own C++
//! allocator (not visible to a Rust allocator, not measured). Our own code allocates nothing per
//! step. Removing the remaining ones would need a lower-level run call than `ort` 2.0.0-rc.15 offers.
//!
//! Learnable initialisation (PIP's RNNWithInit; SIMU-Cap sec. 2.2): an optional init graph
//! (`init inputs -> h, c`) run once by [`RecurrentNet::init`], which overwrites the current state.
//! [`RecurrentNet::reset`] sets the state to zeros.
use crate::error::NetsError;
use crate::library::Runtime;
use crate::manifest::{Manifest, ModelSpec, NetEntry, TensorSpec};
use crate::model::{Model, SessionOptions};
use ort::session::IoBinding;
use ort::value::Tensor;

/// A preallocated float tensor with its run-time shape.
pub(crate) fn alloc(model: &Model, t: &TensorSpec) -> Result<(Tensor<f32>, usize), NetsError> {
    let shape = model.spec.concrete(t).ok_or_else(|| NetsError::Manifest {
        path: model.path.clone(),
        message: format!("tensor {} has a dimension the runtime cannot size", t.name),
    })?;
    let dims: Vec<usize> = shape.iter().map(|&d| d.max(0) as usize).collect();
    let len = dims.iter().product();
    let context = format!("allocating {} for {}", t.name, model.path.display());
    let mut tensor = Tensor::<f32>::new(model.session.allocator(), dims)
        .map_err(|e| NetsError::runtime(&context, e))?;
    tensor
        .try_extract_tensor_mut::<f32>()
        .map_err(|e| NetsError::runtime(&context, e))?
        .1
        .fill(0.0);
    Ok((tensor, len))
}

pub(crate) fn data(t: &Tensor<f32>) -> &[f32] {
    t.try_extract_tensor::<f32>().map(|(_, d)| d).unwrap_or(&[])
}

pub(crate) fn data_mut(t: &mut Tensor<f32>) -> &mut [f32] {
    t.try_extract_tensor_mut::<f32>()
        .map(|(_, d)| d)
        .unwrap_or(&mut [])
}

/// A recurrent network with persistent state (see the module docs).
#[derive(Debug)]
pub struct RecurrentNet {
    name: String,
    model: Model,
    bindings: Vec<IoBinding>,
    inputs: Vec<(String, Tensor<f32>, usize)>,
    outputs: Vec<(String, Tensor<f32>)>,
    h: [Tensor<f32>; 2],
    c: [Tensor<f32>; 2],
    state_len: usize,
    /// Index of the state pair that the next step reads.
    cur: usize,
    init: Option<Model>,
}

impl RecurrentNet {
    /// Loads net `name` of `manifest` (and its init graph, if any), checking both files.
    pub fn from_manifest(
        rt: &Runtime,
        manifest: &Manifest,
        name: &str,
        options: SessionOptions,
    ) -> Result<RecurrentNet, NetsError> {
        let (entry, model) = crate::model::load_step(rt, manifest, name, options)?;
        let init = match (
            entry.init_spec(),
            entry.init.as_ref().and_then(|i| i.file.as_ref()),
        ) {
            (Some(spec), Some(file)) => Some(Model::load(
                rt,
                &manifest.file(file),
                &spec,
                entry.init.as_ref().and_then(|i| i.sha256.as_deref()),
                options,
            )?),
            _ => None,
        };
        Self::new(entry, model, init)
    }

    /// Builds the runner from an already loaded step model (and optional init model); `entry`
    /// names the inputs, outputs and state.
    pub fn new(
        entry: &NetEntry,
        model: Model,
        init: Option<Model>,
    ) -> Result<RecurrentNet, NetsError> {
        let manifest_err = |message: String| NetsError::Manifest {
            path: model.path.clone(),
            message,
        };
        let state = entry
            .state
            .as_ref()
            .ok_or_else(|| manifest_err(format!("net {} has no state", entry.name)))?;
        let (Some(h_in), Some(c_in), Some(h_out), Some(c_out)) = (
            state.inputs.first(),
            state.inputs.get(1),
            state.outputs.first(),
            state.outputs.get(1),
        ) else {
            return Err(manifest_err(format!(
                "net {} needs state inputs [h, c] and outputs [h_out, c_out]",
                entry.name
            )));
        };
        let spec: &ModelSpec = &model.spec;
        let state_spec = spec
            .inputs
            .iter()
            .find(|t| &t.name == h_in)
            .cloned()
            .ok_or_else(|| manifest_err(format!("state input {h_in} missing")))?;
        let mut inputs = Vec::new();
        for t in &entry.inputs {
            let (tensor, len) = alloc(&model, t)?;
            inputs.push((t.name.clone(), tensor, len));
        }
        let mut outputs = Vec::new();
        for t in &entry.outputs {
            outputs.push((t.name.clone(), alloc(&model, t)?.0));
        }
        let (h0, state_len) = alloc(&model, &state_spec)?;
        let mut h = [h0, alloc(&model, &state_spec)?.0];
        let mut c = [alloc(&model, &state_spec)?.0, alloc(&model, &state_spec)?.0];
        let context = format!("binding {}", model.path.display());
        let err = |e: ort::Error| NetsError::runtime(&context, e);
        let mut bindings = Vec::new();
        for k in 0..2 {
            let mut b = model.session.create_binding().map_err(err)?;
            for (name, t, _) in &inputs {
                b.bind_input(name.as_str(), t).map_err(err)?;
            }
            for (name, t) in outputs.iter_mut() {
                b.bind_output(name.as_str(), &mut *t).map_err(err)?;
            }
            b.bind_input(h_in.as_str(), &h[k]).map_err(err)?;
            b.bind_input(c_in.as_str(), &c[k]).map_err(err)?;
            b.bind_output(h_out.as_str(), &mut h[1 - k]).map_err(err)?;
            b.bind_output(c_out.as_str(), &mut c[1 - k]).map_err(err)?;
            bindings.push(b);
        }
        Ok(RecurrentNet {
            name: entry.name.clone(),
            model,
            bindings,
            inputs,
            outputs,
            h,
            c,
            state_len,
            cur: 0,
            init,
        })
    }

    /// The net's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Names of the per-frame inputs, in the order [`RecurrentNet::step`] takes them.
    pub fn input_names(&self) -> Vec<&str> {
        self.inputs.iter().map(|(n, _, _)| n.as_str()).collect()
    }

    /// One frame: `inputs` in [`RecurrentNet::input_names`] order, each of its manifest length
    /// (batch 1). Afterwards the outputs are in [`RecurrentNet::output`] and the state has advanced.
    /// On error the state is unchanged.
    pub fn step(&mut self, inputs: &[&[f32]]) -> Result<(), NetsError> {
        if inputs.len() != self.inputs.len() {
            return Err(NetsError::InputCount {
                net: self.name.clone(),
                got: inputs.len(),
                expected: self.inputs.len(),
                names: self.input_names().join(", "),
            });
        }
        for ((name, _, len), x) in self.inputs.iter().zip(inputs) {
            if x.len() != *len {
                return Err(NetsError::InputLength {
                    net: self.name.clone(),
                    input: name.clone(),
                    got: x.len(),
                    expected: *len,
                });
            }
        }
        for ((_, t, _), x) in self.inputs.iter_mut().zip(inputs) {
            data_mut(t).copy_from_slice(x);
        }
        let binding = self
            .bindings
            .get(self.cur)
            .ok_or_else(|| NetsError::Runtime {
                context: self.name.clone(),
                message: "binding missing".into(),
            })?;
        match self.model.session.run_binding(binding) {
            Ok(outputs) => drop(outputs),
            Err(e) => return Err(NetsError::runtime(format!("step of {}", self.name), e)),
        }
        self.cur = 1 - self.cur;
        Ok(())
    }

    /// Output `i` (manifest order) of the last step; zeros before the first step.
    pub fn output(&self, i: usize) -> &[f32] {
        self.outputs.get(i).map(|(_, t)| data(t)).unwrap_or(&[])
    }

    /// The output called `name`, if there is one.
    pub fn output_by_name(&self, name: &str) -> Option<&[f32]> {
        self.outputs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| data(t))
    }

    /// The current hidden state `h` (`[layers, 1, hidden]`, row-major), read by the next step.
    pub fn hidden(&self) -> &[f32] {
        data(&self.h[self.cur])
    }

    /// The current cell state `c`.
    pub fn cell(&self) -> &[f32] {
        data(&self.c[self.cur])
    }

    /// Length of `h` (and of `c`): layers × hidden.
    pub fn state_len(&self) -> usize {
        self.state_len
    }

    /// Whether the state is finite (numerical health; STYLE.md practice 9). The caller decides what
    /// to do on failure (typically [`RecurrentNet::reset`] or [`RecurrentNet::init`] and count it).
    pub fn state_is_finite(&self) -> bool {
        self.hidden()
            .iter()
            .chain(self.cell())
            .all(|v| v.is_finite())
    }

    /// Sets the state to zeros (a net without an init graph starts like this).
    pub fn reset(&mut self) {
        let k = self.cur;
        data_mut(&mut self.h[k]).fill(0.0);
        data_mut(&mut self.c[k]).fill(0.0);
    }

    /// Sets the state explicitly (each slice [`RecurrentNet::state_len`] long).
    pub fn set_state(&mut self, h: &[f32], c: &[f32]) -> Result<(), NetsError> {
        for (what, v) in [("h", h), ("c", c)] {
            if v.len() != self.state_len {
                return Err(NetsError::InputLength {
                    net: self.name.clone(),
                    input: what.into(),
                    got: v.len(),
                    expected: self.state_len,
                });
            }
        }
        let k = self.cur;
        data_mut(&mut self.h[k]).copy_from_slice(h);
        data_mut(&mut self.c[k]).copy_from_slice(c);
        Ok(())
    }

    /// Whether the net has a learnable initialisation graph.
    pub fn has_init(&self) -> bool {
        self.init.is_some()
    }

    /// Learnable initialisation: runs the init graph once on `inputs` (its manifest inputs in order,
    /// e.g. the calibrated initial pose features) and sets `h, c` from its outputs (named `h` and
    /// `c`, else the first two). Without an init graph this is [`RecurrentNet::reset`] when `inputs`
    /// is empty and an error otherwise.
    pub fn init(&mut self, inputs: &[&[f32]]) -> Result<(), NetsError> {
        let Some(model) = self.init.as_mut() else {
            if inputs.is_empty() {
                self.reset();
                return Ok(());
            }
            return Err(NetsError::InputCount {
                net: format!("{} (no init graph)", self.name),
                got: inputs.len(),
                expected: 0,
                names: String::new(),
            });
        };
        let specs = model.spec.inputs.clone();
        if specs.len() != inputs.len() {
            return Err(NetsError::InputCount {
                net: format!("{} init", self.name),
                got: inputs.len(),
                expected: specs.len(),
                names: specs
                    .iter()
                    .map(|t| t.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let shapes: Vec<Vec<i64>> = specs
            .iter()
            .map(|t| model.spec.concrete(t).unwrap_or_default())
            .collect();
        let args: Vec<(&str, &[i64], &[f32])> = specs
            .iter()
            .zip(&shapes)
            .zip(inputs)
            .map(|((t, s), x)| (t.name.as_str(), s.as_slice(), *x))
            .collect();
        let outs = model.run(&args)?;
        let pick = |name: &str, idx: usize| {
            outs.iter()
                .find(|o| o.name == name)
                .or_else(|| outs.get(idx))
                .map(|o| o.data.clone())
        };
        let (Some(h), Some(c)) = (pick("h", 0), pick("c", 1)) else {
            return Err(NetsError::Runtime {
                context: format!("{} init", self.name),
                message: "the init graph returned fewer than two outputs".into(),
            });
        };
        self.set_state(&h, &c)
    }
}
