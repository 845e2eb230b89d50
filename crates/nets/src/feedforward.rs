//! [`FeedForwardNet`]: a stateless per-frame net (manifest kind `mlp`, e.g. the GFE) with
//! preallocated, bound input and output tensors (one `IoBinding` built at load time).
//!
//! (inputs of frame t) => (outputs of frame t); no state. Same allocation profile as
//! [`crate::RecurrentNet`]: nothing in our code per run, `ort`'s `SessionOutputs` map per call.
use crate::error::NetsError;
use crate::library::Runtime;
use crate::manifest::{Manifest, NetEntry};
use crate::model::{Model, SessionOptions};
use crate::recurrent::{alloc, data, data_mut};
use ort::session::IoBinding;
use ort::value::Tensor;

/// A stateless net run frame by frame (see the module docs).
#[derive(Debug)]
pub struct FeedForwardNet {
    name: String,
    model: Model,
    binding: IoBinding,
    inputs: Vec<(String, Tensor<f32>, usize)>,
    outputs: Vec<(String, Tensor<f32>)>,
}

impl FeedForwardNet {
    /// Loads net `name` of `manifest`, checking its file against the manifest.
    pub fn from_manifest(
        rt: &Runtime,
        manifest: &Manifest,
        name: &str,
        options: SessionOptions,
    ) -> Result<FeedForwardNet, NetsError> {
        let (entry, model) = crate::model::load_step(rt, manifest, name, options)?;
        Self::new(entry, model)
    }

    /// Builds the runner from a loaded model whose interface is `entry`'s inputs and outputs.
    pub fn new(entry: &NetEntry, model: Model) -> Result<FeedForwardNet, NetsError> {
        if entry.state.is_some() {
            return Err(NetsError::Manifest {
                path: model.path.clone(),
                message: format!("net {} has state: use RecurrentNet", entry.name),
            });
        }
        let mut inputs = Vec::new();
        for t in &entry.inputs {
            let (tensor, len) = alloc(&model, t)?;
            inputs.push((t.name.clone(), tensor, len));
        }
        let mut outputs = Vec::new();
        for t in &entry.outputs {
            outputs.push((t.name.clone(), alloc(&model, t)?.0));
        }
        let context = format!("binding {}", model.path.display());
        let err = |e: ort::Error| NetsError::runtime(&context, e);
        let mut binding = model.session.create_binding().map_err(err)?;
        for (name, t, _) in &inputs {
            binding.bind_input(name.as_str(), t).map_err(err)?;
        }
        for (name, t) in outputs.iter_mut() {
            binding.bind_output(name.as_str(), &mut *t).map_err(err)?;
        }
        Ok(FeedForwardNet {
            name: entry.name.clone(),
            model,
            binding,
            inputs,
            outputs,
        })
    }

    /// The net's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Runs one frame: `inputs` in manifest order, each of its manifest length.
    pub fn run(&mut self, inputs: &[&[f32]]) -> Result<(), NetsError> {
        if inputs.len() != self.inputs.len() {
            return Err(NetsError::InputCount {
                net: self.name.clone(),
                got: inputs.len(),
                expected: self.inputs.len(),
                names: self
                    .inputs
                    .iter()
                    .map(|(n, _, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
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
        match self.model.session.run_binding(&self.binding) {
            Ok(o) => drop(o),
            Err(e) => return Err(NetsError::runtime(format!("run of {}", self.name), e)),
        }
        Ok(())
    }

    /// Output `i` (manifest order) of the last run.
    pub fn output(&self, i: usize) -> &[f32] {
        self.outputs.get(i).map(|(_, t)| data(t)).unwrap_or(&[])
    }
}
