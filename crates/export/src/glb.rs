//! glTF 2.0 binary writer (Khronos, glTF 2.0 specification; section numbers below are its).
//!
//! # Layout
//!
//! - Nodes `0..24`: the joints, in [`Joint`] order, named with SMPL's names; children from
//!   [`PARENTS`]; each node's `translation` is its rest offset
//!   ([`simucap_body::Body::offsets`]; the root's is its rest position), no rest rotation (our
//!   rest pose has identity local rotations, so every joint frame is aligned with the world at
//!   rest). Node 24: the mesh node (`body`), a scene root without
//!   a transform, as §3.7.3 asks of skinned mesh nodes.
//! - Skin 0: joints = nodes 0..24, `skeleton` = node 0, inverse bind matrices = the inverse of each
//!   joint's rest global transform, which at rest is a pure translation by minus its rest
//!   position (§3.7.3.1).
//! - Mesh 0: one triangle primitive (`POSITION` with min/max, `NORMAL`, `JOINTS_0` unsigned byte,
//!   `WEIGHTS_0` float summing to 1, `u16` indices), see `mesh.rs`; one material.
//! - Animation 0 (`take`): one shared input accessor (times `f / fps` in seconds, with min/max as
//!   §3.11 requires) and one `LINEAR` sampler per channel: a rotation channel for each joint
//!   (unit quaternions x, y, z, w, made sign-continuous so that interpolation takes the short way)
//!   and a translation channel for the root (its global position: the root node is a scene root).
//! - One buffer (the GLB `BIN` chunk); one buffer view per accessor, each starting on a 4-byte
//!   boundary (§3.6.2.4: every accessor's offset must be a multiple of its component size); vertex
//!   views carry `ARRAY_BUFFER`, the index view `ELEMENT_ARRAY_BUFFER` targets. No unused objects.
use crate::mesh::body_mesh;
use crate::{continuous, ExportError, Take};
use glam::{Mat4, Quat};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::{accessor, animation, buffer, mesh, scene, Index, Root};
use serde_json::json as value;
use simucap_body::{Joint, NUM_JOINTS, PARENTS};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Write;

/// `asset.generator` of every file written.
pub const GENERATOR: &str = concat!("simucap-export ", env!("CARGO_PKG_VERSION"));

/// The binary chunk under construction.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
}

impl Bin {
    /// Append one buffer view holding `bytes`, 4-byte aligned.
    fn view(
        &mut self,
        root: &mut Root,
        bytes: &[u8],
        target: Option<buffer::Target>,
    ) -> Index<buffer::View> {
        self.data.resize(self.data.len().next_multiple_of(4), 0);
        let offset = self.data.len();
        self.data.extend_from_slice(bytes);
        root.push(buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }
}

struct AccessorSpec {
    count: usize,
    component: accessor::ComponentType,
    kind: accessor::Type,
    min: Option<serde_json::Value>,
    max: Option<serde_json::Value>,
    name: &'static str,
}

fn accessor(
    root: &mut Root,
    bin: &mut Bin,
    bytes: &[u8],
    target: Option<buffer::Target>,
    s: AccessorSpec,
) -> Index<accessor::Accessor> {
    let view = bin.view(root, bytes, target);
    root.push(accessor::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(s.count),
        component_type: Valid(accessor::GenericComponentType(s.component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(s.kind),
        min: s.min,
        max: s.max,
        name: Some(s.name.to_string()),
        normalized: false,
        sparse: None,
    })
}

fn f32_bytes<const N: usize>(v: &[[f32; N]]) -> Vec<u8> {
    v.iter()
        .flat_map(|a| a.iter().flat_map(|x| x.to_le_bytes()))
        .collect()
}

/// Build the glTF document and its binary chunk.
fn document(take: &Take) -> Result<(Root, Vec<u8>), ExportError> {
    take.check()?;
    let body = &take.body;
    let n = take.poses.len();
    let mut root = Root {
        asset: json::Asset {
            generator: Some(GENERATOR.to_string()),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin = Bin::default();

    // Joint nodes (indices 0..24 = Joint order, pushed first).
    for j in 0..NUM_JOINTS {
        let children: Vec<Index<scene::Node>> = (0..NUM_JOINTS)
            .filter(|&c| PARENTS[c] == Some(j))
            .map(|c| Index::new(c as u32))
            .collect();
        root.push(scene::Node {
            name: Some(Joint::ALL[j].name().to_string()),
            translation: Some(body.offsets[j].to_array()),
            children: (!children.is_empty()).then_some(children),
            ..Default::default()
        });
    }

    // Mesh.
    let m = body_mesh(body);
    let (lo, hi) = m.bounds();
    let positions = accessor(
        &mut root,
        &mut bin,
        &f32_bytes(&m.positions),
        Some(buffer::Target::ArrayBuffer),
        AccessorSpec {
            count: m.positions.len(),
            component: accessor::ComponentType::F32,
            kind: accessor::Type::Vec3,
            min: Some(value!(lo)),
            max: Some(value!(hi)),
            name: "positions",
        },
    );
    let normals = accessor(
        &mut root,
        &mut bin,
        &f32_bytes(&m.normals),
        Some(buffer::Target::ArrayBuffer),
        AccessorSpec {
            count: m.normals.len(),
            component: accessor::ComponentType::F32,
            kind: accessor::Type::Vec3,
            min: None,
            max: None,
            name: "normals",
        },
    );
    let joint_bytes: Vec<u8> = m.joints.iter().flatten().copied().collect();
    let joints = accessor(
        &mut root,
        &mut bin,
        &joint_bytes,
        Some(buffer::Target::ArrayBuffer),
        AccessorSpec {
            count: m.joints.len(),
            component: accessor::ComponentType::U8,
            kind: accessor::Type::Vec4,
            min: None,
            max: None,
            name: "joints",
        },
    );
    let weights = accessor(
        &mut root,
        &mut bin,
        &f32_bytes(&m.weights),
        Some(buffer::Target::ArrayBuffer),
        AccessorSpec {
            count: m.weights.len(),
            component: accessor::ComponentType::F32,
            kind: accessor::Type::Vec4,
            min: None,
            max: None,
            name: "weights",
        },
    );
    let index_bytes: Vec<u8> = m.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let indices = accessor(
        &mut root,
        &mut bin,
        &index_bytes,
        Some(buffer::Target::ElementArrayBuffer),
        AccessorSpec {
            count: m.indices.len(),
            component: accessor::ComponentType::U16,
            kind: accessor::Type::Scalar,
            min: None,
            max: None,
            name: "indices",
        },
    );
    let material = root.push(json::Material {
        name: Some("body".into()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor([0.8, 0.55, 0.4, 1.0]),
            metallic_factor: json::material::StrengthFactor(0.0),
            roughness_factor: json::material::StrengthFactor(0.8),
            ..Default::default()
        },
        ..Default::default()
    });
    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(mesh::Semantic::Positions), positions);
    attributes.insert(Valid(mesh::Semantic::Normals), normals);
    attributes.insert(Valid(mesh::Semantic::Joints(0)), joints);
    attributes.insert(Valid(mesh::Semantic::Weights(0)), weights);
    let mesh = root.push(mesh::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some("body".into()),
        primitives: vec![mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Valid(mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });

    // Skin.
    let rest = body.rest_positions();
    let ibm: Vec<[f32; 16]> = rest
        .iter()
        .map(|p| Mat4::from_translation(-*p).to_cols_array())
        .collect();
    let ibm = accessor(
        &mut root,
        &mut bin,
        &f32_bytes(&ibm),
        None,
        AccessorSpec {
            count: NUM_JOINTS,
            component: accessor::ComponentType::F32,
            kind: accessor::Type::Mat4,
            min: None,
            max: None,
            name: "inverse bind matrices",
        },
    );
    let skin = root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints: (0..NUM_JOINTS as u32).map(Index::new).collect(),
        name: Some("simucap".into()),
        skeleton: Some(Index::new(0)),
    });
    let body_node = root.push(scene::Node {
        name: Some("body".into()),
        mesh: Some(mesh),
        skin: Some(skin),
        ..Default::default()
    });
    let scene = root.push(scene::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("simucap".into()),
        nodes: vec![Index::new(0), body_node],
    });
    root.scene = Some(scene);

    // Animation.
    let mut times = Vec::with_capacity(n);
    for f in 0..n {
        let t = f as f32 / take.fps;
        if let Some(&last) = times.last() {
            if t <= last {
                return Err(ExportError::Times { frame: f, time: t });
            }
        }
        times.push(t);
    }
    let t_bytes: Vec<u8> = times.iter().flat_map(|t| t.to_le_bytes()).collect();
    let input = accessor(
        &mut root,
        &mut bin,
        &t_bytes,
        None,
        AccessorSpec {
            count: n,
            component: accessor::ComponentType::F32,
            kind: accessor::Type::Scalar,
            min: Some(value!([times.first().copied().unwrap_or(0.0)])),
            max: Some(value!([times.last().copied().unwrap_or(0.0)])),
            name: "time",
        },
    );
    let mut samplers = Vec::with_capacity(NUM_JOINTS + 1);
    let mut channels = Vec::with_capacity(NUM_JOINTS + 1);
    let mut channel = |root: &mut Root,
                       bin: &mut Bin,
                       node: usize,
                       path: animation::Property,
                       bytes: Vec<u8>,
                       kind: accessor::Type,
                       name: &'static str| {
        let output = accessor(
            root,
            bin,
            &bytes,
            None,
            AccessorSpec {
                count: n,
                component: accessor::ComponentType::F32,
                kind,
                min: None,
                max: None,
                name,
            },
        );
        samplers.push(animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input,
            interpolation: Valid(animation::Interpolation::Linear),
            output,
        });
        channels.push(animation::Channel {
            sampler: Index::new((samplers.len() - 1) as u32),
            target: animation::Target {
                extensions: None,
                extras: Default::default(),
                node: Index::new(node as u32),
                path: Valid(path),
            },
            extensions: None,
            extras: Default::default(),
        });
    };
    for j in 0..NUM_JOINTS {
        let mut prev: Option<Quat> = None;
        let mut bytes = Vec::with_capacity(16 * n);
        for p in &take.poses {
            let q = continuous(prev, p.local[j]);
            prev = Some(q);
            for x in q.to_array() {
                bytes.extend(x.to_le_bytes());
            }
        }
        channel(
            &mut root,
            &mut bin,
            j,
            animation::Property::Rotation,
            bytes,
            accessor::Type::Vec4,
            Joint::ALL[j].name(),
        );
    }
    let roots: Vec<[f32; 3]> = take.poses.iter().map(|p| p.root.to_array()).collect();
    channel(
        &mut root,
        &mut bin,
        0,
        animation::Property::Translation,
        f32_bytes(&roots),
        accessor::Type::Vec3,
        "root translation",
    );
    root.push(animation::Animation {
        extensions: None,
        extras: Default::default(),
        channels,
        name: Some("take".into()),
        samplers,
    });

    bin.data.resize(bin.data.len().next_multiple_of(4), 0);
    root.push(buffer::Buffer {
        byte_length: USize64::from(bin.data.len()),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    Ok((root, bin.data))
}

/// The take as a `.glb` file in memory.
pub fn to_glb(take: &Take) -> Result<Vec<u8>, ExportError> {
    let (root, bin) = document(take)?;
    let json = json::serialize::to_vec(&root)?;
    // 12-byte header + two 8-byte chunk headers + both chunks padded to 4 bytes (§4.4).
    let total = 28 + json.len().div_ceil(4) * 4 + bin.len();
    if total as u64 > u32::MAX as u64 {
        return Err(ExportError::TooLarge {
            bytes: total as u64,
        });
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: total as u32,
        },
        json: Cow::Owned(json),
        bin: Some(Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| ExportError::Glb(e.to_string()))
}

/// Write the take as a `.glb` file.
pub fn write_glb(take: &Take, mut out: impl Write) -> Result<(), ExportError> {
    let bytes = to_glb(take)?;
    out.write_all(&bytes)?;
    out.flush()?;
    Ok(())
}
