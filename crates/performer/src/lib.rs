//! simucap's built-in procedural performer: endless, seeded human motion on our skeleton, with no
//! external data (the demo on a fresh machine and many tests need motion without `../shared/data`).
//!
//! (seed, dt) => [`Pose`] per step. The performer starts in a T-pose (the calibration pose), stands,
//! then follows a seeded random script of activities ([`Activity`]): walking, turning, jogging,
//! squats, sitting down and standing up, jumps, waving, standing. Consecutive activities are
//! cross-faded (per-joint slerp over [`BLEND_SECONDS`]).
//!
//! # How the motion is made
//!
//! 1. *Joint angles* come from keyframed curves per activity (`activity.rs`: gait curves after
//!    Winter 2009 and Novacheck 1998), described at the angle level and converted to local
//!    rotations in `rig.rs`, where the ankle is solved so the foot has the wanted global pitch
//!    (flat during stance).
//! 2. *Root translation is not scripted.* Each frame the performer computes forward kinematics
//!    with the root at the origin and finds the four sole points (heel and ball of each foot,
//!    rigid points that touch the floor in the rest pose):
//!    - vertical: the lowest sole point is put on the floor (y = 0), so the pelvis bob of the gait
//!      emerges from the leg geometry;
//!    - horizontal: the lowest sole point is an *anchor* whose world position is held fixed while it
//!      stays the lowest (with 2 mm hysteresis); when another point takes over, it is anchored where
//!      it is. The stance foot therefore cannot slide, and the forward speed is whatever the
//!      stance leg's motion produces — the classical "root from the stance foot" of procedural
//!      animation (e.g. Kovar, Schreiner & Gleicher, "Footskate cleanup for motion capture
//!      editing", SCA 2002, which enforces the same constraint as a post-process).
//!    - flight (jog, jump): when the activity signals a flight phase, the root follows a
//!      ballistic path (take-off speed from the activity, horizontal velocity carried over)
//!      until a sole point reaches the floor again.
//!
//! The measured foot sliding and floor clearance are asserted in the tests (`tests/performer.rs`).
//! `docs/activities.png` shows frames of each activity (front and side views, left side red),
//! drawn by `cargo run -p simucap-performer --example render`.
#![forbid(unsafe_code)]

mod activity;
mod ik;
mod rig;
mod script;

pub use activity::Activity;
use activity::{evaluate, Frame, Params};
use glam::{Quat, Vec2, Vec3};
use script::Script;
use simucap_body::{forward_kinematics, Body, Joint, Pose, NUM_JOINTS};

/// Cross-fade between consecutive activities, seconds.
pub const BLEND_SECONDS: f32 = 0.8;
/// Gravity used for flight phases, m/s².
const GRAVITY: f32 = 9.81;
/// A sole point must be this much lower than the anchored one to take the anchor over, metres.
const ANCHOR_HYSTERESIS: f32 = 0.002;

/// A rigid point on a foot that touches the floor in the rest pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolePoint {
    /// Joint whose frame the point is fixed in.
    pub joint: Joint,
    /// Offset in that joint's frame, metres.
    pub offset: Vec3,
}

/// The four sole points of `body` (left heel, left toe tip, right heel, right toe tip): the
/// body model's foot contact points (`Body::foot_contact_points`, in the ankle frames).
pub fn sole_points(body: &Body) -> [SolePoint; 4] {
    let [l, r] = body.foot_contact_points();
    [
        SolePoint {
            joint: Joint::LAnkle,
            offset: l.heel,
        },
        SolePoint {
            joint: Joint::LAnkle,
            offset: l.toe,
        },
        SolePoint {
            joint: Joint::RAnkle,
            offset: r.heel,
        },
        SolePoint {
            joint: Joint::RAnkle,
            offset: r.toe,
        },
    ]
}

/// World positions of the sole points for a pose.
pub fn sole_positions(body: &Body, pose: &Pose) -> [Vec3; 4] {
    let g = forward_kinematics(body, pose);
    sole_points(body).map(|s| {
        let j = s.joint.index();
        g.positions[j] + g.rotations[j] * s.offset
    })
}

/// An activity instance of the script.
#[derive(Clone, Copy, Debug)]
struct Instance {
    activity: Activity,
    params: Params,
    /// Seconds since it started.
    t: f32,
    /// Planned duration, seconds.
    duration: f32,
}

impl Instance {
    fn frame(&self) -> Frame {
        evaluate(self.activity, &self.params, self.t)
    }
}

/// Ballistic flight state.
#[derive(Clone, Copy, Debug)]
struct Flight {
    t: f32,
    y0: f32,
    v0: f32,
    vxz: Vec2,
}

/// The procedural performer. Deterministic for a given body and seed.
#[derive(Clone, Debug)]
pub struct Performer {
    body: Body,
    soles: [SolePoint; 4],
    script: Script,
    current: Instance,
    /// The activity being faded out, and the seconds since the fade started.
    previous: Option<(Instance, f32)>,
    heading: f32,
    root_xz: Vec2,
    /// (sole point index, its world xz).
    anchor: Option<(usize, Vec2)>,
    /// Smoothed horizontal root velocity (carried into flight phases).
    velocity: Vec2,
    flight: Option<Flight>,
    /// The current flight signal was already used (one take-off per flight phase).
    flight_latched: bool,
    /// Per foot (left, right): horizontal correction applied by leg IK, metres.
    foot_offset: [Vec2; 2],
    /// Per foot: the locked sole point (index 0..4) and its world xz while the foot is planted.
    foot_lock: [Option<(usize, Vec2)>; 2],
    time: f64,
    started: bool,
}

impl Performer {
    /// A performer for `body`, its script drawn from `seed`.
    pub fn new(body: &Body, seed: u64) -> Performer {
        let mut script = Script::new(seed);
        let current = script.first();
        Performer {
            body: body.clone(),
            soles: sole_points(body),
            script,
            current,
            previous: None,
            heading: 0.0,
            root_xz: Vec2::ZERO,
            anchor: None,
            velocity: Vec2::ZERO,
            flight: None,
            flight_latched: false,
            foot_offset: [Vec2::ZERO; 2],
            foot_lock: [None; 2],
            time: 0.0,
            started: false,
        }
    }

    /// The body the performer moves.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The activity now playing (the one being faded in during a cross-fade).
    pub fn activity(&self) -> Activity {
        self.current.activity
    }

    /// The sole point (index into [`sole_points`]) that holds the body up now, `None` in a flight
    /// phase; and the horizontal IK corrections of the two feet (m).
    pub fn support(&self) -> (Option<usize>, [Vec2; 2]) {
        (
            if self.flight.is_some() {
                None
            } else {
                self.anchor.map(|a| a.0)
            },
            self.foot_offset,
        )
    }

    /// Seconds since the start.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Advance by `dt` seconds and return the pose at the new time. The first call returns the
    /// pose at t = 0 (the T-pose) whatever `dt` is. Non-finite or negative `dt` counts as 0.
    pub fn step(&mut self, dt: f32) -> Pose {
        let dt = if dt.is_finite() && dt > 0.0 {
            dt.min(0.1)
        } else {
            0.0
        };
        let dt = if self.started { dt } else { 0.0 };
        self.started = true;
        self.time += f64::from(dt);
        self.advance_script(dt);
        let frame = match &self.previous {
            Some((prev, since)) => {
                let w = rig::smooth(since / BLEND_SECONDS);
                prev.frame().blend(&self.current.frame(), w)
            }
            None => self.current.frame(),
        };
        self.heading += frame.heading_rate * dt;
        self.heading = self.heading.rem_euclid(std::f32::consts::TAU);
        self.place(&frame, dt)
    }

    fn advance_script(&mut self, dt: f32) {
        self.current.t += dt;
        if let Some((prev, since)) = &mut self.previous {
            prev.t += dt;
            *since += dt;
            if *since >= BLEND_SECONDS {
                self.previous = None;
            }
        }
        if self.current.t >= self.current.duration && self.previous.is_none() {
            let pos = Vec3::new(self.root_xz.x, 0.0, self.root_xz.y);
            let next = self.script.next(self.current.activity, pos, self.heading);
            let old = std::mem::replace(&mut self.current, next);
            self.previous = Some((old, 0.0));
        }
    }

    /// Put the pose on the floor: root from the stance foot (see the crate docs).
    fn place(&mut self, frame: &Frame, dt: f32) -> Pose {
        let mut local = frame.local;
        local[0] = (Quat::from_rotation_y(self.heading) * local[0]).normalize();
        let rel_pose = Pose {
            local,
            root: Vec3::ZERO,
        };
        let g = forward_kinematics(&self.body, &rel_pose);
        let rel: [Vec3; 4] = self.soles.map(|s| {
            let j = s.joint.index();
            g.positions[j] + g.rotations[j] * s.offset
        });
        let (lowest, low_y) = rel
            .iter()
            .enumerate()
            .fold(
                (0, f32::INFINITY),
                |acc, (i, p)| if p.y < acc.1 { (i, p.y) } else { acc },
            );
        let floor_y = -low_y;
        let xz = |v: Vec3| Vec2::new(v.x, v.z);
        let prev_xz = self.root_xz;

        // Flight phases.
        if !frame.airborne {
            self.flight_latched = false;
        } else if !self.flight_latched && self.flight.is_none() {
            self.flight_latched = true;
            self.flight = Some(Flight {
                t: 0.0,
                y0: floor_y,
                v0: frame.takeoff_speed,
                vxz: self.velocity * frame.carry,
            });
            self.anchor = None;
        }
        let mut root_y = floor_y;
        if let Some(f) = &mut self.flight {
            f.t += dt;
            let y = f.y0 + f.v0 * f.t - 0.5 * GRAVITY * f.t * f.t;
            self.root_xz += f.vxz * dt;
            if y <= floor_y {
                // Touch-down: grounded from this frame on (the anchor is set below, here).
                self.flight = None;
            } else {
                root_y = y;
            }
        }
        if self.flight.is_none() {
            let off = self.foot_offset;
            match self.anchor {
                Some((a, world)) if rel[lowest].y >= rel[a].y - ANCHOR_HYSTERESIS => {
                    self.root_xz = world - xz(rel[a]) - off[a / 2];
                }
                Some((a, world)) => {
                    // Hand the anchor over: the root stays where the old anchor puts it, and the
                    // new anchor point stays where its foot lock holds it (the difference to the
                    // pose becomes that foot's IK correction), so neither the pelvis nor the
                    // foot jumps.
                    let root = world - xz(rel[a]) - off[a / 2];
                    let foot = lowest / 2;
                    let posed = root + xz(rel[lowest]);
                    let target = match self.foot_lock[foot] {
                        Some((p, w)) if p == lowest => w,
                        _ => posed + off[foot],
                    };
                    let corr = target - posed;
                    if corr.length() <= MAX_FOOT_OFFSET {
                        self.foot_offset[foot] = corr;
                        self.anchor = Some((lowest, target));
                    } else {
                        self.anchor = Some((lowest, posed + off[foot]));
                    }
                    self.root_xz = root;
                }
                None => {
                    self.anchor = Some((lowest, self.root_xz + xz(rel[lowest]) + off[lowest / 2]));
                }
            }
        }
        if dt > 0.0 && self.flight.is_none() {
            let v = (self.root_xz - prev_xz) / dt;
            let k = (dt / 0.15).min(1.0);
            self.velocity += (v - self.velocity) * k;
        }
        let root = Vec3::new(self.root_xz.x, root_y, self.root_xz.y);
        self.lock_feet(&rel, root, dt);
        let mut pose = Pose { local, root };
        // IK, the anchor's foot first: what its leg cannot reach moves the pelvis instead (the
        // anchored foot must not slide), and the other foot's correction is adjusted to match.
        let anchor_foot = self.anchor.map_or(0, |(a, _)| a / 2);
        for foot in [anchor_foot, 1 - anchor_foot] {
            let o = self.foot_offset[foot];
            if o.length_squared() > 1e-10 {
                let miss = ik::place_foot(&self.body, &mut pose, foot, Vec3::new(o.x, 0.0, o.y));
                let miss = Vec2::new(miss.x, miss.z);
                if foot == anchor_foot && self.anchor.is_some() && miss.length() > 1e-4 {
                    pose.root += Vec3::new(miss.x, 0.0, miss.y);
                    self.root_xz += miss;
                    self.foot_offset[foot] -= miss;
                    self.foot_offset[1 - foot] -= miss;
                }
            }
        }
        pose
    }

    /// Foot locking for the foot that does not carry the anchor (Kovar et al. 2002): while a foot
    /// is down its lowest sole point keeps its world position, the difference to where the pose
    /// puts it becomes a horizontal correction that leg IK applies; in the air the correction
    /// decays (time constant [`FOOT_RELEASE_TAU`]).
    fn lock_feet(&mut self, rel: &[Vec3; 4], root: Vec3, dt: f32) {
        let anchor_foot = self.anchor.map(|(a, _)| a / 2);
        for foot in 0..2 {
            let (h, b) = (2 * foot, 2 * foot + 1);
            let low = if rel[h].y <= rel[b].y { h } else { b };
            let height = root.y + rel[low].y;
            let world_now =
                Vec2::new(root.x + rel[low].x, root.z + rel[low].z) + self.foot_offset[foot];
            let was = self.foot_lock[foot].is_some();
            let down =
                self.flight.is_none() && height < if was { FOOT_RELEASE } else { FOOT_CONTACT };
            if anchor_foot == Some(foot) {
                // The anchor already holds this foot; remember where, for when it stops being it.
                self.foot_lock[foot] = Some((low, world_now));
                continue;
            }
            if !down {
                self.foot_lock[foot] = None;
                let k = (dt / FOOT_RELEASE_TAU).min(1.0);
                self.foot_offset[foot] *= 1.0 - k;
                continue;
            }
            let lock = match self.foot_lock[foot] {
                Some((p, w)) if p == low => w,
                _ => world_now,
            };
            self.foot_lock[foot] = Some((low, lock));
            let want = lock - Vec2::new(root.x + rel[low].x, root.z + rel[low].z);
            if want.length() > MAX_FOOT_OFFSET {
                // Out of the leg's comfortable reach: let the foot go (it slides or steps).
                self.foot_lock[foot] = None;
            } else {
                self.foot_offset[foot] = want;
            }
        }
    }
}

/// A foot is put down when its lowest sole point is below this height, metres.
const FOOT_CONTACT: f32 = 0.005;
/// A planted foot is released above this height, metres.
const FOOT_RELEASE: f32 = 0.01;
/// Decay time constant of the IK correction of a foot in the air, seconds.
const FOOT_RELEASE_TAU: f32 = 0.12;
/// Largest horizontal IK correction of a planted foot, metres.
const MAX_FOOT_OFFSET: f32 = 0.3;

/// `seconds` of motion at `fps` frames per second from a fresh performer (frame 0 = t 0).
pub fn generate(body: &Body, seed: u64, seconds: f32, fps: f32) -> Vec<Pose> {
    let (n, dt) = frame_count(seconds, fps);
    let mut p = Performer::new(body, seed);
    (0..n).map(|_| p.step(dt)).collect()
}

/// Like [`generate`], also returning the activity of every frame.
pub fn generate_labelled(body: &Body, seed: u64, seconds: f32, fps: f32) -> Vec<(Pose, Activity)> {
    let (n, dt) = frame_count(seconds, fps);
    let mut p = Performer::new(body, seed);
    (0..n)
        .map(|_| {
            let pose = p.step(dt);
            (pose, p.activity())
        })
        .collect()
}

fn frame_count(seconds: f32, fps: f32) -> (usize, f32) {
    if !(fps.is_finite() && fps > 0.0 && seconds.is_finite() && seconds > 0.0) {
        return (0, 0.0);
    }
    ((seconds * fps).round() as usize, 1.0 / fps)
}

/// Number of joints (re-exported for users that only depend on this crate).
pub const JOINTS: usize = NUM_JOINTS;
