//! The named tensors of one frame ("blackboard"): `x`, `init_pose`, `init_vel` and every network
//! output, each a fixed slice of one preallocated buffer. Names are global (config.py: every name
//! other than the three inputs is the output of exactly one network), so a net's inputs are looked
//! up by name once at construction and read by index per frame.
use crate::PipelineError;
use std::path::Path;

#[derive(Clone, Debug)]
struct Slot {
    name: String,
    offset: usize,
    len: usize,
}

/// Preallocated storage of the frame's named tensors.
#[derive(Clone, Debug, Default)]
pub(crate) struct Board {
    data: Vec<f32>,
    slots: Vec<Slot>,
}

impl Board {
    /// Adds tensor `name` of `len` values (zeros); an error if the name is taken.
    pub(crate) fn add(
        &mut self,
        path: &Path,
        name: &str,
        len: usize,
    ) -> Result<usize, PipelineError> {
        if self.find(name).is_some() {
            return Err(PipelineError::Layout {
                path: path.to_path_buf(),
                message: format!("tensor name `{name}` is produced twice"),
            });
        }
        let offset = self.data.len();
        self.data.resize(offset + len, 0.0);
        self.slots.push(Slot {
            name: name.to_string(),
            offset,
            len,
        });
        Ok(self.slots.len() - 1)
    }

    pub(crate) fn find(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.name == name)
    }

    pub(crate) fn len_of(&self, slot: usize) -> usize {
        self.slots.get(slot).map_or(0, |s| s.len)
    }

    pub(crate) fn get(&self, slot: usize) -> &[f32] {
        match self.slots.get(slot) {
            Some(s) => &self.data[s.offset..s.offset + s.len],
            None => &[],
        }
    }

    pub(crate) fn get_mut(&mut self, slot: usize) -> &mut [f32] {
        match self.slots.get(slot) {
            Some(s) => &mut self.data[s.offset..s.offset + s.len],
            None => &mut [],
        }
    }

    pub(crate) fn by_name(&self, name: &str) -> Option<&[f32]> {
        self.find(name).map(|i| self.get(i))
    }

    pub(crate) fn clear(&mut self) {
        self.data.fill(0.0);
    }
}
