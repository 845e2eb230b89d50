//! [`TsnRunner`]: the trajectory scale network (SIMU-Cap sec. 2.5, eqs. 16-17) one frame at a time,
//! with a key/value cache.
//!
//! The TSN is a causal Transformer with sliding-window attention: in every layer a frame attends to
//! itself and the `W - 1` frames before it, positions entering only as relative (ALiBi) biases
//! (`models/training/simucap_train/nets.py`, `TSN`). So a frame's keys and values in every layer
//! depend on its own past alone and stay valid for as long as later frames can see them: the
//! exported graph takes this frame's features plus the cached keys and values of the last `W - 1`
//! frames and returns the velocity and this frame's keys and values. A frame costs one token's
//! projections, not a whole window's: against re-running a 40-frame window each frame that is about
//! 40 times less arithmetic, and the same result as the model run over the whole clip (tested).
//!
//! The cache is a ring of `slots = W - 1` entries in one preallocated tensor
//! `kv [layers, 2 (key, value), heads, slots, head_dim]`. Attention does not care about the order
//! of its keys, so entries are never shifted: `age [slots]` (frames between an entry and now, the
//! ALiBi distance) and `valid [slots]` (0 for empty slots before the clip start) say what each slot
//! holds. After a step `kv_new [layers, 2, heads, head_dim]` is copied into the oldest slot
//! (`layers × 2 × heads` runs of `head_dim` floats: 64 × 16 for the committed TSN), its age becomes
//! 0 and every age grows by one. Every tensor is allocated and bound once, at load time.
use crate::error::NetsError;
use crate::library::Runtime;
use crate::manifest::{CacheSpec, Manifest, TsnEntry};
use crate::model::{Model, SessionOptions};
use crate::recurrent::{alloc, data, data_mut};
use ort::session::IoBinding;
use ort::value::Tensor;

/// The TSN with its key/value cache (see the module docs).
#[derive(Debug)]
pub struct TsnRunner {
    model: Model,
    binding: IoBinding,
    frame: Tensor<f32>,
    kv: Tensor<f32>,
    age: Tensor<f32>,
    valid: Tensor<f32>,
    output: Tensor<f32>,
    kv_new: Tensor<f32>,
    cache: CacheSpec,
    window: usize,
    features: usize,
    /// Slot the next frame's keys and values go to (the oldest).
    slot: usize,
    /// Frames seen since the last reset (saturates at the window).
    filled: usize,
}

const INPUTS: [&str; 4] = ["frame", "kv", "age", "valid"];
const OUTPUTS: [&str; 2] = ["root_vel", "kv_new"];

impl TsnRunner {
    /// Loads the manifest's `tsn` entry.
    pub fn from_manifest(
        rt: &Runtime,
        manifest: &Manifest,
        options: SessionOptions,
    ) -> Result<TsnRunner, NetsError> {
        let entry = manifest.tsn.as_ref().ok_or_else(|| NetsError::Manifest {
            path: manifest.path.clone(),
            message: "it has no tsn entry".into(),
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

    /// Builds the runner from a loaded model with the interface `frame [1, F], kv [layers, 2,
    /// heads, slots, head_dim], age [slots], valid [slots] -> root_vel [1, K], kv_new [layers, 2,
    /// heads, head_dim]` (checked against `entry.cache`).
    pub fn new(entry: &TsnEntry, model: Model) -> Result<TsnRunner, NetsError> {
        let err = |message: String| NetsError::Manifest {
            path: model.path.clone(),
            message,
        };
        let cache = entry
            .cache
            .clone()
            .ok_or_else(|| err("the tsn entry has no cache".into()))?;
        let c = &cache;
        let find = |list: &[crate::manifest::TensorSpec], name: &str| {
            list.iter()
                .find(|t| t.name == name)
                .cloned()
                .ok_or_else(|| err(format!("the TSN graph needs a tensor named {name}")))
        };
        let shape = |t: &crate::manifest::TensorSpec| {
            model
                .spec
                .concrete(t)
                .ok_or_else(|| err(format!("{} cannot be sized", t.name)))
        };
        let [frame_s, kv_s, age_s, valid_s] = INPUTS.map(|n| find(&entry.inputs, n));
        let [out_s, new_s] = OUTPUTS.map(|n| find(&entry.outputs, n));
        let (frame_s, kv_s, age_s, valid_s, out_s, new_s) =
            (frame_s?, kv_s?, age_s?, valid_s?, out_s?, new_s?);
        let features = match shape(&frame_s)?.as_slice() {
            [1, f] if *f > 0 => *f as usize,
            s => return Err(err(format!("frame must be [1, features], not {s:?}"))),
        };
        let want = |t: &crate::manifest::TensorSpec, dims: Vec<i64>| -> Result<(), NetsError> {
            let got = shape(t)?;
            if got == dims {
                Ok(())
            } else {
                Err(err(format!(
                    "{} is {got:?}; the cache {{layers {}, heads {}, head_dim {}, slots {}}} needs {dims:?}",
                    t.name, c.layers, c.heads, c.head_dim, c.slots
                )))
            }
        };
        want(&kv_s, vec![c.layers, 2, c.heads, c.slots, c.head_dim])?;
        want(&age_s, vec![c.slots])?;
        want(&valid_s, vec![c.slots])?;
        want(&new_s, vec![c.layers, 2, c.heads, c.head_dim])?;
        if entry.window != c.slots + 1 {
            return Err(err(format!(
                "window {} but {} cache slots (the window is the slots plus the current frame)",
                entry.window, c.slots
            )));
        }
        let (frame, _) = alloc(&model, &frame_s)?;
        let (kv, _) = alloc(&model, &kv_s)?;
        let (age, _) = alloc(&model, &age_s)?;
        let (valid, _) = alloc(&model, &valid_s)?;
        let (mut output, _) = alloc(&model, &out_s)?;
        let (mut kv_new, _) = alloc(&model, &new_s)?;
        let context = format!("binding {}", model.path.display());
        let e = |x: ort::Error| NetsError::runtime(&context, x);
        let mut binding = model.session.create_binding().map_err(e)?;
        binding.bind_input("frame", &frame).map_err(e)?;
        binding.bind_input("kv", &kv).map_err(e)?;
        binding.bind_input("age", &age).map_err(e)?;
        binding.bind_input("valid", &valid).map_err(e)?;
        binding.bind_output("root_vel", &mut output).map_err(e)?;
        binding.bind_output("kv_new", &mut kv_new).map_err(e)?;
        let mut r = TsnRunner {
            model,
            binding,
            frame,
            kv,
            age,
            valid,
            output,
            kv_new,
            window: entry.window as usize,
            cache,
            features,
            slot: 0,
            filled: 0,
        };
        r.reset();
        Ok(r)
    }

    /// Frames a query attends to: itself and `window - 1` cached frames.
    pub fn window_len(&self) -> usize {
        self.window
    }

    /// Features per frame F.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Frames in view now (at most the window).
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// The cache's sizes.
    pub fn cache(&self) -> &CacheSpec {
        &self.cache
    }

    /// Empties the cache (the next frame is treated as a clip's first).
    pub fn reset(&mut self) {
        data_mut(&mut self.kv).fill(0.0);
        data_mut(&mut self.valid).fill(0.0);
        for (i, a) in data_mut(&mut self.age).iter_mut().enumerate() {
            *a = (i + 1) as f32;
        }
        self.slot = 0;
        self.filled = 0;
    }

    /// Runs frame t (F values) with the cached frames before it; returns its output and caches its
    /// keys and values. On error the cache is unchanged.
    pub fn push(&mut self, frame: &[f32]) -> Result<&[f32], NetsError> {
        if frame.len() != self.features {
            return Err(NetsError::InputLength {
                net: self.model.path.display().to_string(),
                input: "frame".into(),
                got: frame.len(),
                expected: self.features,
            });
        }
        data_mut(&mut self.frame).copy_from_slice(frame);
        match self.model.session.run_binding(&self.binding) {
            Ok(o) => drop(o),
            Err(e) => {
                return Err(NetsError::runtime(
                    format!("TSN step of {}", self.model.path.display()),
                    e,
                ))
            }
        }
        let (slots, dk) = (self.cache.slots as usize, self.cache.head_dim as usize);
        let new = data(&self.kv_new);
        let kv = data_mut(&mut self.kv);
        // kv_new[r, :] (r over layer × key/value × head) goes to kv[r, slot, :].
        for (r, src) in new.chunks_exact(dk).enumerate() {
            let at = (r * slots + self.slot) * dk;
            kv[at..at + dk].copy_from_slice(src);
        }
        for a in data_mut(&mut self.age).iter_mut() {
            *a += 1.0;
        }
        data_mut(&mut self.age)[self.slot] = 1.0;
        data_mut(&mut self.valid)[self.slot] = 1.0;
        self.slot = (self.slot + 1) % slots;
        self.filled = (self.filled + 1).min(self.window);
        Ok(data(&self.output))
    }

    /// The output of the last push.
    pub fn output(&self) -> &[f32] {
        data(&self.output)
    }
}
