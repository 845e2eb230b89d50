//! The 3D scene as plain egui painter shapes: floor grid, trajectory trail, foot-contact
//! indicators, the skeleton (bones as thick tubes, joints as discs, left / right coloured) and
//! an optional ghost (the kinematic, pre-physics pose).
//!
//! (frame, trail, camera) => `Vec<Shape>`, pure and allocation-bounded by the joint count, so it
//! is tested directly and shows up in egui_kittest snapshots (glow paint callbacks would not).
//! Bones and joints are painted far to near (painter's algorithm, sorted by view depth).

use eframe::egui::{Color32, Pos2, Shape, Stroke};
use glam::Vec3;
use simucap_body::{Joint, JOINT_NAMES, NUM_JOINTS, PARENTS};

use crate::camera::Projector;
use crate::model::ViewFrame;

/// Colour of the performer's left side.
pub const LEFT_COLOUR: Color32 = Color32::from_rgb(226, 78, 66);
/// Colour of the performer's right side.
pub const RIGHT_COLOUR: Color32 = Color32::from_rgb(66, 135, 230);
/// Colour of the spine, neck and head.
pub const CENTRE_COLOUR: Color32 = Color32::from_rgb(215, 215, 205);
/// Colour of the ghost (kinematic pose).
pub const GHOST_COLOUR: Color32 = Color32::from_rgba_premultiplied(70, 70, 70, 70);
/// Colour of the root trail (at full opacity).
pub const TRAIL_COLOUR: Color32 = Color32::from_rgb(240, 190, 60);
/// Colour of the floor grid (at full opacity).
pub const GRID_COLOUR: Color32 = Color32::from_rgb(110, 115, 125);

/// Seconds of root trajectory shown by the trail.
pub const TRAIL_SECONDS: f32 = 4.0;
/// Floor grid spacing, metres.
pub const GRID_SPACING: f32 = 0.5;
/// Floor grid half-extent, in lines either side of the centre.
pub const GRID_HALF_LINES: i32 = 12;

/// Which side of the body a joint belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Centre,
}

/// The side of joint `j` (from the SMPL name prefix `L_` / `R_`).
pub fn side(j: usize) -> Side {
    let name = JOINT_NAMES.get(j).copied().unwrap_or("");
    if name.starts_with("L_") {
        Side::Left
    } else if name.starts_with("R_") {
        Side::Right
    } else {
        Side::Centre
    }
}

/// The colour of a side.
pub fn side_colour(s: Side) -> Color32 {
    match s {
        Side::Left => LEFT_COLOUR,
        Side::Right => RIGHT_COLOUR,
        Side::Centre => CENTRE_COLOUR,
    }
}

/// Tube radius of the bone ending at joint `j`, metres (a rough human build).
fn bone_radius(j: usize) -> f32 {
    match Joint::ALL.get(j) {
        Some(Joint::LHip | Joint::RHip) => 0.05,
        Some(Joint::LKnee | Joint::RKnee) => 0.055,
        Some(Joint::LAnkle | Joint::RAnkle) => 0.045,
        Some(Joint::LFoot | Joint::RFoot) => 0.035,
        Some(Joint::Spine1 | Joint::Spine2 | Joint::Spine3) => 0.07,
        Some(Joint::Neck) => 0.045,
        Some(Joint::Head) => 0.04,
        Some(Joint::LCollar | Joint::RCollar) => 0.045,
        Some(Joint::LShoulder | Joint::RShoulder) => 0.04,
        Some(Joint::LElbow | Joint::RElbow) => 0.038,
        Some(Joint::LWrist | Joint::RWrist) => 0.032,
        _ => 0.025,
    }
}

/// A point on the root trail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrailPoint {
    pub time_us: u64,
    pub position: Vec3,
}

/// What to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneOptions {
    pub grid: bool,
    pub trail: bool,
    pub contacts: bool,
    pub ghost: bool,
    /// Added to the ghost's joints (e.g. 1 m to the side to show it beside the pose).
    pub ghost_offset: Vec3,
}

impl Default for SceneOptions {
    fn default() -> Self {
        SceneOptions {
            grid: true,
            trail: true,
            contacts: true,
            ghost: true,
            ghost_offset: Vec3::ZERO,
        }
    }
}

fn with_alpha(c: Color32, a: f32) -> Color32 {
    let a = (a.clamp(0.0, 1.0) * 255.0) as u8;
    Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), a)
}

fn lighten(c: Color32, t: f32) -> Color32 {
    let l = |v: u8| (f32::from(v) + (255.0 - f32::from(v)) * t) as u8;
    Color32::from_rgba_unmultiplied(l(c.r()), l(c.g()), l(c.b()), c.a())
}

fn darken(c: Color32, t: f32) -> Color32 {
    let d = |v: u8| (f32::from(v) * (1.0 - t)) as u8;
    Color32::from_rgba_unmultiplied(d(c.r()), d(c.g()), d(c.b()), c.a())
}

/// Floor grid lines (y = 0) around `centre` (snapped to the grid), fading towards the edges.
pub fn grid_shapes(p: &Projector, centre: Vec3, out: &mut Vec<Shape>) {
    const PIECES: i32 = 8;
    let cx = (centre.x / GRID_SPACING).round() * GRID_SPACING;
    let cz = (centre.z / GRID_SPACING).round() * GRID_SPACING;
    let half = GRID_HALF_LINES as f32 * GRID_SPACING;
    for i in -GRID_HALF_LINES..=GRID_HALF_LINES {
        let o = i as f32 * GRID_SPACING;
        let edge = 1.0 - (i.abs() as f32 / GRID_HALF_LINES as f32);
        for (a0, a1) in [
            (
                Vec3::new(cx + o, 0.0, cz - half),
                Vec3::new(cx + o, 0.0, cz + half),
            ),
            (
                Vec3::new(cx - half, 0.0, cz + o),
                Vec3::new(cx + half, 0.0, cz + o),
            ),
        ] {
            // Split each line so that its ends fade out too.
            for k in 0..PIECES {
                let t0 = k as f32 / PIECES as f32;
                let t1 = (k + 1) as f32 / PIECES as f32;
                let along = 1.0 - ((t0 + t1) - 1.0).abs();
                let alpha = 0.55 * edge.min(along).sqrt();
                if let Some(seg) = p.project_segment(a0.lerp(a1, t0), a0.lerp(a1, t1)) {
                    let width = if i == 0 { 1.5 } else { 1.0 };
                    out.push(Shape::line_segment(
                        seg,
                        Stroke::new(width, with_alpha(GRID_COLOUR, alpha)),
                    ));
                }
            }
        }
    }
}

/// The root's ground track over the last [`TRAIL_SECONDS`] before `now_us`, fading with age.
pub fn trail_shapes(p: &Projector, trail: &[TrailPoint], now_us: u64, out: &mut Vec<Shape>) {
    let horizon = (TRAIL_SECONDS * 1e6) as u64;
    for w in trail.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b.time_us > now_us || now_us - a.time_us > horizon {
            continue;
        }
        let age = (now_us - b.time_us) as f32 / horizon as f32;
        let ground = |v: Vec3| Vec3::new(v.x, 0.005, v.z);
        if let Some(seg) = p.project_segment(ground(a.position), ground(b.position)) {
            out.push(Shape::line_segment(
                seg,
                Stroke::new(2.5, with_alpha(TRAIL_COLOUR, 0.9 * (1.0 - age))),
            ));
        }
    }
}

/// A ring on the floor under each foot, filled by its contact probability.
pub fn contact_shapes(p: &Projector, frame: &ViewFrame, out: &mut Vec<Shape>) {
    const N: usize = 20;
    const RADIUS: f32 = 0.11;
    let feet = [
        (Joint::LAnkle, Joint::LFoot, Side::Left),
        (Joint::RAnkle, Joint::RFoot, Side::Right),
    ];
    for (k, (ankle, foot, s)) in feet.into_iter().enumerate() {
        let mid = (frame.joints[ankle.index()] + frame.joints[foot.index()]) * 0.5;
        let c = frame.contact[k];
        let c = if c.is_finite() {
            c.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let ring: Option<Vec<Pos2>> = (0..N)
            .map(|i| {
                let a = i as f32 / N as f32 * std::f32::consts::TAU;
                p.project(Vec3::new(
                    mid.x + RADIUS * a.cos(),
                    0.004,
                    mid.z + RADIUS * a.sin(),
                ))
            })
            .collect();
        let Some(ring) = ring else { continue };
        let colour = side_colour(s);
        let width = if c >= 0.5 { 2.5 } else { 1.0 };
        out.push(Shape::convex_polygon(
            ring,
            with_alpha(colour, 0.65 * c),
            Stroke::new(width, with_alpha(colour, 0.35 + 0.65 * c)),
        ));
    }
}

/// One paintable piece of a skeleton at a depth.
struct Item {
    depth: f32,
    shapes: [Option<Shape>; 2],
}

/// Bones and joints of one skeleton as depth-tagged items.
fn skeleton_items(p: &Projector, joints: &[Vec3; NUM_JOINTS], ghost: bool, items: &mut Vec<Item>) {
    for j in 1..NUM_JOINTS {
        let Some(parent) = PARENTS[j] else { continue };
        let (a, b) = (joints[parent], joints[j]);
        let Some(seg) = p.project_segment(a, b) else {
            continue;
        };
        let depth = p.depth((a + b) * 0.5);
        let width = (2.0 * bone_radius(j) * p.pixels_per_metre(depth)).clamp(1.5, 80.0);
        let (body, highlight) = if ghost {
            (GHOST_COLOUR, None)
        } else {
            let c = side_colour(side(j));
            (
                c,
                Some(Shape::line_segment(
                    [seg[0], seg[1]],
                    Stroke::new(width * 0.35, lighten(c, 0.35)),
                )),
            )
        };
        items.push(Item {
            depth,
            shapes: [
                Some(Shape::line_segment(seg, Stroke::new(width, body))),
                highlight,
            ],
        });
    }
    for (j, &pos) in joints.iter().enumerate() {
        let Some(c) = p.project(pos) else { continue };
        let depth = p.depth(pos);
        let ppm = p.pixels_per_metre(depth);
        let r = (bone_radius(j).max(0.03) * ppm).clamp(1.5, 60.0);
        let colour = if ghost {
            GHOST_COLOUR
        } else {
            darken(side_colour(side(j)), 0.25)
        };
        items.push(Item {
            depth,
            shapes: [Some(Shape::circle_filled(c, r, colour)), None],
        });
    }
    // The head: a sphere above the head joint, along neck → head.
    let (neck, head) = (joints[Joint::Neck.index()], joints[Joint::Head.index()]);
    let dir = (head - neck).normalize_or(Vec3::Y);
    let centre = head + dir * 0.09;
    if let Some(c) = p.project(centre) {
        let depth = p.depth(centre);
        let r = (0.11 * p.pixels_per_metre(depth)).clamp(2.0, 120.0);
        let colour = if ghost { GHOST_COLOUR } else { CENTRE_COLOUR };
        items.push(Item {
            depth,
            shapes: [
                Some(Shape::circle_filled(c, r, colour)),
                (!ghost).then(|| Shape::circle_stroke(c, r, Stroke::new(1.0, darken(colour, 0.4)))),
            ],
        });
    }
}

/// All shapes of the scene, back to front.
pub fn scene_shapes(
    p: &Projector,
    frame: Option<&ViewFrame>,
    trail: &[TrailPoint],
    grid_centre: Vec3,
    opts: &SceneOptions,
) -> Vec<Shape> {
    let mut out = Vec::with_capacity(1024);
    if opts.grid {
        grid_shapes(p, grid_centre, &mut out);
    }
    let Some(frame) = frame else { return out };
    if opts.trail {
        trail_shapes(p, trail, frame.time_us, &mut out);
    }
    if opts.contacts {
        contact_shapes(p, frame, &mut out);
    }
    let mut items = Vec::with_capacity(4 * NUM_JOINTS);
    if opts.ghost {
        if let Some(ghost) = &frame.ghost_joints {
            let moved = ghost.map(|v| v + opts.ghost_offset);
            skeleton_items(p, &moved, true, &mut items);
        }
    }
    skeleton_items(p, &frame.joints, false, &mut items);
    // Far to near; NaN depths cannot occur (non-finite points were not projected).
    items.sort_by(|a, b| b.depth.total_cmp(&a.depth));
    out.extend(
        items
            .into_iter()
            .flat_map(|i| i.shapes.into_iter().flatten()),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::OrbitCamera;
    use eframe::egui::{Rect, Vec2};
    use simucap_body::{Body, Pose};

    fn projector() -> Projector {
        OrbitCamera::default().projector(Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0)))
    }

    fn t_pose() -> ViewFrame {
        let body = Body::new(1.75, 70.0);
        let root = body.offsets[0];
        ViewFrame::from_pose(&body, 0, &Pose::rest(root))
    }

    fn thick_segments(shapes: &[Shape], colour: Color32) -> usize {
        shapes
            .iter()
            .filter(|s| matches!(s, Shape::LineSegment { stroke, .. } if stroke.color == colour && stroke.width > 3.0))
            .count()
    }

    #[test]
    fn sides_follow_the_joint_names() {
        assert_eq!(side(Joint::LKnee.index()), Side::Left);
        assert_eq!(side(Joint::RHand.index()), Side::Right);
        assert_eq!(side(Joint::Spine2.index()), Side::Centre);
        let left = (0..NUM_JOINTS).filter(|&j| side(j) == Side::Left).count();
        let right = (0..NUM_JOINTS).filter(|&j| side(j) == Side::Right).count();
        assert_eq!((left, right), (9, 9));
    }

    #[test]
    fn t_pose_draws_every_bone_once_in_its_side_colour() {
        let frame = t_pose();
        let opts = SceneOptions {
            grid: false,
            trail: false,
            contacts: false,
            ..SceneOptions::default()
        };
        let shapes = scene_shapes(&projector(), Some(&frame), &[], Vec3::ZERO, &opts);
        // 23 bones: 9 ending in a left joint, 9 right, 5 centre (spine ×3, neck, head).
        assert_eq!(thick_segments(&shapes, LEFT_COLOUR), 9);
        assert_eq!(thick_segments(&shapes, RIGHT_COLOUR), 9);
        assert_eq!(thick_segments(&shapes, CENTRE_COLOUR), 5);
        // Joints plus the head sphere.
        let discs = shapes
            .iter()
            .filter(|s| matches!(s, Shape::Circle(c) if c.fill != Color32::TRANSPARENT))
            .count();
        assert_eq!(discs, NUM_JOINTS + 1);
    }

    #[test]
    fn the_left_arm_is_on_screen_right_in_a_front_view() {
        let frame = t_pose();
        let p = OrbitCamera {
            yaw: 0.0,
            ..OrbitCamera::default()
        }
        .projector(Rect::from_min_size(Pos2::ZERO, Vec2::new(800.0, 600.0)));
        let lx = p
            .project(frame.joints[Joint::LHand.index()])
            .expect("visible")
            .x;
        let rx = p
            .project(frame.joints[Joint::RHand.index()])
            .expect("visible")
            .x;
        assert!(
            lx > 400.0 && rx < 400.0,
            "left hand at {lx}, right hand at {rx}"
        );
    }

    #[test]
    fn ghost_contacts_trail_and_grid_appear_when_asked() {
        let body = Body::new(1.75, 70.0);
        let mut frame = t_pose();
        frame.time_us = 2_000_000;
        frame.contact = [1.0, 0.0];
        let frame = frame.with_ghost(&body, &[glam::Quat::IDENTITY; NUM_JOINTS]);
        let trail: Vec<TrailPoint> = (0..=20)
            .map(|i| TrailPoint {
                time_us: i * 100_000,
                position: Vec3::new(0.0, 0.9, -2.0 + i as f32 * 0.1),
            })
            .collect();
        let p = projector();
        let all = scene_shapes(
            &p,
            Some(&frame),
            &trail,
            Vec3::ZERO,
            &SceneOptions::default(),
        );
        let none = scene_shapes(
            &p,
            Some(&frame),
            &trail,
            Vec3::ZERO,
            &SceneOptions {
                grid: false,
                trail: false,
                contacts: false,
                ghost: false,
                ghost_offset: Vec3::ZERO,
            },
        );
        let count =
            |shapes: &[Shape], f: &dyn Fn(&Shape) -> bool| shapes.iter().filter(|s| f(s)).count();
        let ghostly = |s: &Shape| match s {
            Shape::LineSegment { stroke, .. } => stroke.color == GHOST_COLOUR,
            _ => false,
        };
        assert_eq!(count(&all, &ghostly), 23);
        assert_eq!(count(&none, &ghostly), 0);
        let polygons = |s: &Shape| matches!(s, Shape::Path(_));
        assert_eq!(count(&all, &polygons), 2, "two contact rings");
        // The left ring is filled (contact 1), the right one is not (contact 0).
        let fills: Vec<Color32> = all
            .iter()
            .filter_map(|s| match s {
                Shape::Path(p) => Some(p.fill),
                _ => None,
            })
            .collect();
        assert!(fills[0].a() > 100 && fills[1].a() == 0, "{fills:?}");
        let trail_segments = |s: &Shape| match s {
            Shape::LineSegment { stroke, .. } => {
                // Colours are stored premultiplied, so compare the hue, not the channels.
                (stroke.width - 2.5).abs() < 1e-6 && stroke.color.r() > 2 * stroke.color.b()
            }
            _ => false,
        };
        assert_eq!(count(&all, &trail_segments), 20);
        assert!(all.len() > none.len() + 300, "grid lines drawn");
    }

    #[test]
    fn non_finite_joints_are_skipped_not_drawn() {
        let mut frame = t_pose();
        frame.joints[Joint::LHand.index()] = Vec3::NAN;
        frame.contact = [f32::NAN, 0.5];
        let shapes = scene_shapes(
            &projector(),
            Some(&frame),
            &[],
            Vec3::ZERO,
            &SceneOptions::default(),
        );
        assert_eq!(thick_segments(&shapes, LEFT_COLOUR), 8);
        for s in &shapes {
            let r = s.visual_bounding_rect();
            assert!(r.is_finite() || r.is_negative(), "{s:?}");
        }
    }
}
