//! The exported body mesh: one closed cylinder per bone (parent joint → child joint, at rest),
//! plus one for the head (head joint → top of the head), each rigidly bound to the bone's proximal
//! joint (weight 1; the bone moves with the joint it hangs from, like a rigid segment of the body
//! model). Not a body shape: a stick figure with volume, enough for a viewer or Blender to show the
//! motion and for the skin to be exercised.
//!
//! Winding is counter-clockwise seen from outside (glTF front faces, spec §3.7.2.1); side normals
//! are radial, cap normals axial, all unit length.
use glam::Vec3;
use simucap_body::{Body, Joint, NUM_JOINTS, PARENTS};

/// Sides of each cylinder.
const SIDES: usize = 8;

/// Vertex and index arrays of the bind-pose mesh (world = rest pose coordinates).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Four joint indices per vertex (`JOINTS_0`, unsigned byte: 24 joints).
    pub joints: Vec<[u8; 4]>,
    /// Four weights per vertex (`WEIGHTS_0`), summing to exactly 1.
    pub weights: Vec<[f32; 4]>,
    pub indices: Vec<u16>,
}

impl Mesh {
    /// Componentwise minimum and maximum of the positions (`POSITION` needs both, spec §5.1.1).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    fn cylinder(&mut self, a: Vec3, b: Vec3, radius: f32, joint: usize) {
        let axis = b - a;
        let len = axis.length();
        if len < 1e-4 || self.positions.len() + 2 * SIDES + 2 * (SIDES + 1) > u16::MAX as usize {
            return;
        }
        let d = axis / len;
        let helper = if d.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
        let u = d.cross(helper).normalize();
        let v = d.cross(u); // u × v = d: angles grow counter-clockwise about d
        let radial = |i: usize| {
            let t = std::f32::consts::TAU * i as f32 / SIDES as f32;
            (u * t.cos() + v * t.sin()).normalize()
        };
        let j = joint as u8;
        let push = |m: &mut Mesh, p: Vec3, n: Vec3| -> u16 {
            m.positions.push(p.to_array());
            m.normals.push(n.to_array());
            m.joints.push([j, 0, 0, 0]);
            m.weights.push([1.0, 0.0, 0.0, 0.0]);
            (m.positions.len() - 1) as u16
        };
        // Sides: ring at a, ring at b, radial normals.
        let mut ring_a = [0u16; SIDES];
        let mut ring_b = [0u16; SIDES];
        for i in 0..SIDES {
            let n = radial(i);
            ring_a[i] = push(self, a + n * radius, n);
            ring_b[i] = push(self, b + n * radius, n);
        }
        for i in 0..SIDES {
            let k = (i + 1) % SIDES;
            self.indices.extend([
                ring_a[i], ring_a[k], ring_b[k], ring_a[i], ring_b[k], ring_b[i],
            ]);
        }
        // Caps: own vertices so that their normals are axial.
        for (centre, normal) in [(a, -d), (b, d)] {
            let c = push(self, centre, normal);
            let first = self.positions.len() as u16;
            for i in 0..SIDES {
                push(self, centre + radial(i) * radius, normal);
            }
            for i in 0..SIDES {
                let (p, q) = (first + i as u16, first + ((i + 1) % SIDES) as u16);
                if normal.dot(d) > 0.0 {
                    self.indices.extend([c, p, q]);
                } else {
                    self.indices.extend([c, q, p]);
                }
            }
        }
    }
}

/// Build the mesh of a body in its rest pose.
pub(crate) fn body_mesh(body: &Body) -> Mesh {
    let rest = body.rest_positions();
    let h = body.height;
    let mut m = Mesh::default();
    for j in 1..NUM_JOINTS {
        let Some(p) = PARENTS[j] else { continue };
        let (a, b) = (rest[p], rest[j]);
        let radius = (0.15 * (b - a).length()).clamp(0.012 * h, 0.035 * h);
        m.cylinder(a, b, radius, p);
    }
    let head = rest[Joint::Head.index()];
    let top = Vec3::new(head.x, head.y.max(h), head.z);
    m.cylinder(head, top, 0.05 * h, Joint::Head.index());
    m
}
