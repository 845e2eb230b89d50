//! [`ModelSet`]: every model of a manifest loaded and checked at start, in evaluation order.
use crate::error::NetsError;
use crate::feedforward::FeedForwardNet;
use crate::library::Runtime;
use crate::manifest::Manifest;
use crate::model::SessionOptions;
use crate::recurrent::RecurrentNet;
use crate::tsn::TsnRunner;

/// One net of a [`ModelSet`].
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // a handful of nets, built once at start: size is irrelevant
pub enum Net {
    /// A net with `state` (LSTM step graph, optional init graph).
    Recurrent(RecurrentNet),
    /// A stateless per-frame net.
    FeedForward(FeedForwardNet),
}

impl Net {
    /// The net's manifest name.
    pub fn name(&self) -> &str {
        match self {
            Net::Recurrent(n) => n.name(),
            Net::FeedForward(n) => n.name(),
        }
    }
}

/// All models of one configuration.
#[derive(Debug)]
pub struct ModelSet {
    /// In the manifest's `evaluation_order` (then any net it does not list, in file order).
    pub nets: Vec<Net>,
    /// The TSN, when the configuration has one.
    pub tsn: Option<TsnRunner>,
}

impl ModelSet {
    /// Loads and checks every file the manifest lists; the first problem is the error.
    pub fn load(
        rt: &Runtime,
        manifest: &Manifest,
        options: SessionOptions,
    ) -> Result<ModelSet, NetsError> {
        let mut order: Vec<&str> = Vec::new();
        for n in &manifest.evaluation_order {
            manifest.net(n)?;
            order.push(n);
        }
        for n in &manifest.nets {
            if !order.contains(&n.name.as_str()) {
                order.push(&n.name);
            }
        }
        let mut nets = Vec::new();
        for name in order {
            let entry = manifest.net(name)?;
            nets.push(if entry.state.is_some() {
                Net::Recurrent(RecurrentNet::from_manifest(rt, manifest, name, options)?)
            } else {
                Net::FeedForward(FeedForwardNet::from_manifest(rt, manifest, name, options)?)
            });
        }
        let tsn = match manifest.tsn {
            Some(_) => Some(TsnRunner::from_manifest(rt, manifest, options)?),
            None => None,
        };
        Ok(ModelSet { nets, tsn })
    }

    /// The net called `name`.
    pub fn net_mut(&mut self, name: &str) -> Option<&mut Net> {
        self.nets.iter_mut().find(|n| n.name() == name)
    }
}
