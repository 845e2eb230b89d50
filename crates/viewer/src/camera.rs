//! An orbit camera and its pinhole projection (world → screen points), so the 3D view can be drawn
//! with plain egui painter shapes.
//!
//! (yaw, pitch, distance, target) => eye; view space is the usual right-handed camera frame
//! (x right, y up, looking down −z); a point at view depth `d = −z > near` lands at
//! `centre + f · (x, −y) / d` pixels with `f = (h / 2) / tan(fov_y / 2)` (the pinhole model,
//! e.g. Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., 2004, §6.1).

use eframe::egui::{Pos2, Rect, Vec2};
use glam::Vec3;

/// Nearest depth drawn, metres.
pub const NEAR: f32 = 0.05;

/// An orbit camera around a target point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at (world, metres).
    pub target: Vec3,
    /// Rotation of the eye about +y from the +z axis, radians (0: the eye is on +z, looking at a
    /// performer who faces +z from the front).
    pub yaw: f32,
    /// Elevation of the eye above the target's horizontal plane, radians (clamped to ±85°).
    pub pitch: f32,
    /// Eye–target distance, metres (clamped to 0.3..50).
    pub distance: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    /// Three-quarter front view of a standing person at the origin.
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::new(0.0, 0.9, 0.0),
            yaw: 0.55,
            pitch: 0.22,
            distance: 3.6,
            fov_y: 45f32.to_radians(),
        }
    }
}

/// The camera fixed to one screen rectangle for one frame.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    centre: Pos2,
    focal_px: f32,
}

impl OrbitCamera {
    const MAX_PITCH: f32 = 85.0 * std::f32::consts::PI / 180.0;

    /// Eye position (world).
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Orbit by a mouse drag of `delta` pixels (0.01 rad per pixel).
    pub fn orbit(&mut self, delta: Vec2) {
        self.yaw -= delta.x * 0.01;
        self.pitch = (self.pitch + delta.y * 0.01).clamp(-Self::MAX_PITCH, Self::MAX_PITCH);
    }

    /// Pan by a mouse drag of `delta` pixels in a view `height_px` tall: the target moves with
    /// the camera's right and up axes so that the point under the cursor follows it.
    pub fn pan(&mut self, delta: Vec2, height_px: f32) {
        let p = self.projector(Rect::from_min_size(Pos2::ZERO, Vec2::new(1.0, height_px)));
        let metres_per_px = self.distance / p.focal_px.max(1e-3);
        self.target += (-delta.x * p.right + delta.y * p.up) * metres_per_px;
    }

    /// Zoom by a factor (> 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance / factor).clamp(0.3, 50.0);
        }
    }

    /// The projection onto `rect` (pixels, egui points).
    pub fn projector(&self, rect: Rect) -> Projector {
        let eye = self.eye();
        let forward = (self.target - eye).normalize_or(Vec3::NEG_Z);
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let half_h = rect.height().max(1.0) * 0.5;
        Projector {
            eye,
            right,
            up,
            forward,
            centre: rect.center(),
            focal_px: half_h / (self.fov_y * 0.5).tan().max(1e-3),
        }
    }
}

impl Projector {
    /// View-space depth of `p` (metres in front of the eye; negative behind).
    pub fn depth(&self, p: Vec3) -> f32 {
        (p - self.eye).dot(self.forward)
    }

    /// Screen position of `p`, or `None` if it is not finite or nearer than [`NEAR`].
    pub fn project(&self, p: Vec3) -> Option<Pos2> {
        if !p.is_finite() {
            return None;
        }
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z < NEAR {
            return None;
        }
        let x = d.dot(self.right);
        let y = d.dot(self.up);
        Some(Pos2::new(
            self.centre.x + self.focal_px * x / z,
            self.centre.y - self.focal_px * y / z,
        ))
    }

    /// A segment clipped to the near plane and projected, or `None` if it is wholly behind it.
    pub fn project_segment(&self, a: Vec3, b: Vec3) -> Option<[Pos2; 2]> {
        if !a.is_finite() || !b.is_finite() {
            return None;
        }
        let (za, zb) = (self.depth(a), self.depth(b));
        if za < NEAR && zb < NEAR {
            return None;
        }
        // Clip a little in front of the near plane so that rounding cannot put the clipped end
        // behind it again.
        let clip = |inside: Vec3, zi: f32, outside: Vec3, zo: f32| {
            let t = ((zi - 1.01 * NEAR) / (zi - zo)).clamp(0.0, 1.0);
            inside + (outside - inside) * t
        };
        let (a, b) = if za < NEAR {
            (clip(b, zb, a, za), b)
        } else if zb < NEAR {
            (a, clip(a, za, b, zb))
        } else {
            (a, b)
        };
        Some([self.project(a)?, self.project(b)?])
    }

    /// Pixels per metre at depth `depth` (for line widths and radii of world-sized things).
    pub fn pixels_per_metre(&self, depth: f32) -> f32 {
        self.focal_px / depth.max(NEAR)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> Rect {
        Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(800.0, 600.0))
    }

    #[test]
    fn target_projects_to_the_centre_and_up_is_up() {
        let cam = OrbitCamera::default();
        let p = cam.projector(rect());
        let c = p.project(cam.target).expect("target visible");
        assert!((c - rect().center()).length() < 1e-3, "{c:?}");
        let above = p.project(cam.target + Vec3::Y * 0.5).expect("visible");
        assert!(
            above.y < c.y,
            "a point above the target is higher on screen"
        );
        assert!((p.depth(cam.target) - cam.distance).abs() < 1e-4);
    }

    #[test]
    fn front_view_puts_the_performers_left_on_screen_right() {
        // Eye on +z looking at a performer facing +z: their left (+x) is on the viewer's right.
        let cam = OrbitCamera {
            yaw: 0.0,
            pitch: 0.0,
            ..OrbitCamera::default()
        };
        let p = cam.projector(rect());
        let l = p.project(cam.target + Vec3::X * 0.3).expect("visible");
        let r = p.project(cam.target - Vec3::X * 0.3).expect("visible");
        assert!(l.x > r.x);
        // Pinhole scale: 0.3 m at 3.6 m with f = 300 / tan(22.5°).
        let f = 300.0 / (22.5f32).to_radians().tan();
        assert!((l.x - rect().center().x - f * 0.3 / 3.6).abs() < 1e-2);
    }

    #[test]
    fn points_behind_the_eye_are_not_drawn_and_segments_are_clipped() {
        let cam = OrbitCamera::default();
        let p = cam.projector(rect());
        let behind = cam.eye() + (cam.eye() - cam.target);
        assert!(p.project(behind).is_none());
        assert!(p.project(Vec3::NAN).is_none());
        let seg = p.project_segment(cam.target, behind).expect("half visible");
        assert!(seg[0].x.is_finite() && seg[1].x.is_finite());
        assert!(p.project_segment(behind, behind * 2.0).is_none());
    }

    #[test]
    fn orbit_zoom_and_pan_stay_in_range() {
        let mut cam = OrbitCamera::default();
        cam.orbit(Vec2::new(0.0, 1e6));
        assert!(cam.pitch <= 85f32.to_radians() + 1e-6);
        cam.zoom(1e9);
        assert!((cam.distance - 0.3).abs() < 1e-6);
        cam.zoom(f32::NAN);
        assert!((cam.distance - 0.3).abs() < 1e-6);
        let before = cam.target;
        cam.pan(Vec2::new(100.0, 0.0), 600.0);
        assert!((cam.target - before).length() > 0.0);
        assert!(
            (cam.target.y - before.y).abs() < 1e-3,
            "horizontal drag pans sideways"
        );
    }
}
