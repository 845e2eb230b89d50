//! [`WindowRunner`]: a causal window model (the TSN; TIP-style causal Transformer over the last W
//! frames, SIMU-Cap eqs. 16-17) fed from a ring buffer.
//!
//! (frame t) => ring buffer of frames t-W+1..t => window tensor `[1, W, F]`, oldest first, zeros
//! before the start, plus `valid [1, W]` (1 for real frames, 0 for the padding at the front) when
//! the model has that input => the model's output for frame t.
//!
//! Only the past is used (causal): frame t's output depends on frames <= t. The window and valid
//! tensors are preallocated and bound once; a push copies the W × F ring into them in time order
//! (W × F floats: 840 for the TSN, cheaper than any run) so the ring itself is never shifted.
use crate::error::NetsError;
use crate::library::Runtime;
use crate::manifest::{Manifest, WindowEntry};
use crate::model::{Model, SessionOptions};
use crate::recurrent::{alloc, data, data_mut};
use ort::session::IoBinding;
use ort::value::Tensor;

/// A causal window runner (see the module docs).
#[derive(Debug)]
pub struct WindowRunner {
    model: Model,
    binding: IoBinding,
    window: Tensor<f32>,
    valid: Option<Tensor<f32>>,
    output: Tensor<f32>,
    ring: Vec<f32>,
    /// Window length W.
    len: usize,
    /// Features per frame F.
    features: usize,
    /// Ring slot the next frame goes to.
    head: usize,
    /// Frames pushed since the last reset (saturates at W).
    filled: usize,
}

impl WindowRunner {
    /// Loads the manifest's `tsn` entry.
    pub fn from_manifest(
        rt: &Runtime,
        manifest: &Manifest,
        options: SessionOptions,
    ) -> Result<WindowRunner, NetsError> {
        let entry = manifest.tsn.as_ref().ok_or_else(|| NetsError::Manifest {
            path: manifest.path.clone(),
            message: "it has no tsn (window model) entry".into(),
        })?;
        let model = Model::load(
            rt,
            &manifest.file(&entry.file),
            &entry.spec(),
            entry.sha256.as_deref(),
            options,
        )?;
        Self::new(entry, model)
    }

    /// Builds the runner from a loaded model: input 0 is the window `[batch, W, F]`, an optional
    /// input named `valid` is `[batch, W]`; output 0 is the result.
    pub fn new(entry: &WindowEntry, model: Model) -> Result<WindowRunner, NetsError> {
        let err = |message: String| NetsError::Manifest {
            path: model.path.clone(),
            message,
        };
        let win_spec = entry
            .inputs
            .iter()
            .find(|t| t.name != "valid")
            .ok_or_else(|| err("the window model needs a window input".into()))?;
        let shape = model
            .spec
            .concrete(win_spec)
            .ok_or_else(|| err("window shape cannot be sized".into()))?;
        let (len, features) = match shape.as_slice() {
            [1, w, f] if *w == entry.window && *w > 0 && *f > 0 => (*w as usize, *f as usize),
            _ => {
                return Err(err(format!(
                    "window input {} must be [batch, {}, features], the manifest gives {shape:?}",
                    win_spec.name, entry.window
                )))
            }
        };
        let out_spec = entry
            .outputs
            .first()
            .ok_or_else(|| err("the window model needs an output".into()))?;
        let (window, _) = alloc(&model, win_spec)?;
        let valid = match entry.inputs.iter().find(|t| t.name == "valid") {
            Some(t) => Some(alloc(&model, t)?.0),
            None => None,
        };
        let (mut output, _) = alloc(&model, out_spec)?;
        let context = format!("binding {}", model.path.display());
        let e = |x: ort::Error| NetsError::runtime(&context, x);
        let mut binding = model.session.create_binding().map_err(e)?;
        binding
            .bind_input(win_spec.name.as_str(), &window)
            .map_err(e)?;
        if let Some(v) = &valid {
            binding.bind_input("valid", v).map_err(e)?;
        }
        binding
            .bind_output(out_spec.name.as_str(), &mut output)
            .map_err(e)?;
        Ok(WindowRunner {
            model,
            binding,
            window,
            valid,
            output,
            ring: vec![0.0; len * features],
            len,
            features,
            head: 0,
            filled: 0,
        })
    }

    /// Window length W.
    pub fn window_len(&self) -> usize {
        self.len
    }

    /// Features per frame F.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Frames in the window now (at most W).
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// Forgets every frame (the next window is all padding but the new frame).
    pub fn reset(&mut self) {
        self.ring.fill(0.0);
        self.head = 0;
        self.filled = 0;
    }

    /// Appends frame t (F values) and runs the model on frames t-W+1..t; returns its output.
    /// On error nothing is appended.
    pub fn push(&mut self, frame: &[f32]) -> Result<&[f32], NetsError> {
        if frame.len() != self.features {
            return Err(NetsError::InputLength {
                net: self.model.path.display().to_string(),
                input: "window frame".into(),
                got: frame.len(),
                expected: self.features,
            });
        }
        let (f, w) = (self.features, self.len);
        let at = self.head * f;
        self.ring[at..at + f].copy_from_slice(frame);
        self.head = (self.head + 1) % w;
        self.filled = (self.filled + 1).min(w);
        // Oldest first: the ring from `head` to the end, then from 0 to `head`.
        let win = data_mut(&mut self.window);
        let split = self.head * f;
        let tail = self.ring.len() - split;
        win[..tail].copy_from_slice(&self.ring[split..]);
        win[tail..].copy_from_slice(&self.ring[..split]);
        if let Some(v) = self.valid.as_mut() {
            let v = data_mut(v);
            let pad = w - self.filled;
            v[..pad].fill(0.0);
            v[pad..].fill(1.0);
        }
        match self.model.session.run_binding(&self.binding) {
            Ok(o) => drop(o),
            Err(e) => {
                return Err(NetsError::runtime(
                    format!("window step of {}", self.model.path.display()),
                    e,
                ))
            }
        }
        Ok(data(&self.output))
    }

    /// The output of the last push.
    pub fn output(&self) -> &[f32] {
        data(&self.output)
    }
}
