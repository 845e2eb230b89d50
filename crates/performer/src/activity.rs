//! The activities: each maps (parameters, time since it started) to a [`Frame`].
//!
//! Gait curves are keyframed per gait-cycle phase (0 = this leg's heel strike), shaped after the
//! normal sagittal joint-angle curves of Winter, *Biomechanics and Motor Control of Human Movement*
//! (4th ed., 2009), ch. 1 / fig. of hip, knee and ankle angles over a stride: hip ≈ +25° at heel
//! strike, ≈ −12° at 50 %, peak flexion ≈ +30° late in swing; knee with a loading-response bump
//! (≈ 17°) and a swing peak (≈ 60° at 73 %); the foot rolls heel → flat → toe. The right leg runs half
//! a cycle behind the left; arms swing in counter-phase to the legs on the same side, pelvis yaw
//! and obliquity follow the stance leg, the thorax counter-rotates and the head stays level.
//! Running curves follow the same scheme with the larger ranges reported by Novacheck,
//! "The biomechanics of running", *Gait & Posture* 7 (1998), fig. 4–6 (stance ≈ 40 % of the
//! cycle, knee ≈ 100° in swing, forward trunk lean).
//!
//! Only joint angles come from here; the root translation is *not* scripted: the performer derives
//! it from the stance foot (see `lib.rs`), so the stride length and the pelvis bob emerge from the
//! leg geometry and the feet cannot slide.
use crate::rig::{arm, elbow, periodic, ry, rz, smooth, Rig, L, R};
use glam::{Quat, Vec3};
use simucap_body::NUM_JOINTS;

/// What the performer is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Activity {
    /// Rest pose, arms out (the calibration pose).
    TPose,
    /// Relaxed standing with a slow weight shift.
    Stand,
    /// Walking straight.
    Walk,
    /// Walking on a curve (changing heading).
    Turn,
    /// Jogging, with a flight phase.
    Jog,
    /// Squats (feet planted).
    Squat,
    /// Sitting down (onto an imagined chair), sitting, standing up.
    SitStand,
    /// Vertical jumps: crouch, push-off, flight, landing.
    Jump,
    /// Waving the right hand.
    Wave,
}

impl Activity {
    /// Every activity.
    pub const ALL: [Activity; 9] = [
        Activity::TPose,
        Activity::Stand,
        Activity::Walk,
        Activity::Turn,
        Activity::Jog,
        Activity::Squat,
        Activity::SitStand,
        Activity::Jump,
        Activity::Wave,
    ];

    /// Stable lower-case name (logs, dataset metadata).
    pub const fn name(self) -> &'static str {
        match self {
            Activity::TPose => "tpose",
            Activity::Stand => "stand",
            Activity::Walk => "walk",
            Activity::Turn => "turn",
            Activity::Jog => "jog",
            Activity::Squat => "squat",
            Activity::SitStand => "sit_stand",
            Activity::Jump => "jump",
            Activity::Wave => "wave",
        }
    }
}

/// Per-instance parameters, drawn from the seeded script.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Params {
    /// Gait-cycle (stride) period, or the period of one squat / jump / sit-stand, seconds.
    pub period: f32,
    /// Amplitude scale of the movement (stride length, squat depth, jump height).
    pub amp: f32,
    /// Heading rate for turning, rad/s (signed: positive turns left).
    pub turn_rate: f32,
    /// Arm swing scale.
    pub arm: f32,
    /// Style: forward lean of the trunk, degrees.
    pub lean: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            period: 1.1,
            amp: 1.0,
            turn_rate: 0.0,
            arm: 1.0,
            lean: 2.0,
        }
    }
}

/// One evaluated activity frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    /// Local rotations; `local[0]` is the pelvis tilt without the heading.
    pub local: [Quat; NUM_JOINTS],
    /// Heading change rate, rad/s.
    pub heading_rate: f32,
    /// The activity is in a flight phase (both feet should leave the ground).
    pub airborne: bool,
    /// Vertical take-off speed for a flight phase, m/s.
    pub takeoff_speed: f32,
    /// Fraction of the horizontal root velocity carried through a flight phase.
    pub carry: f32,
}

impl Frame {
    fn grounded(rig: &Rig) -> Frame {
        Frame {
            local: rig.local_rotations(),
            heading_rate: 0.0,
            airborne: false,
            takeoff_speed: 0.0,
            carry: 0.0,
        }
    }

    /// Blend `self` (weight 1 − w) with `other` (weight w): slerp per joint.
    pub(crate) fn blend(&self, other: &Frame, w: f32) -> Frame {
        let mut local = self.local;
        for (a, b) in local.iter_mut().zip(other.local.iter()) {
            *a = a.slerp(*b, w).normalize();
        }
        let pick = w >= 0.5;
        Frame {
            local,
            heading_rate: self.heading_rate + (other.heading_rate - self.heading_rate) * w,
            airborne: if pick { other.airborne } else { self.airborne },
            takeoff_speed: if pick {
                other.takeoff_speed
            } else {
                self.takeoff_speed
            },
            carry: if pick { other.carry } else { self.carry },
        }
    }
}

// ---- gait keyframes (phase, degrees); phase 0 = this leg's heel strike -------------------------

const WALK_HIP: [(f32, f32); 6] = [
    (0.0, 24.0),
    (0.12, 20.0),
    (0.5, -12.0),
    (0.62, -4.0),
    (0.86, 28.0),
    (0.95, 26.0),
];
const WALK_KNEE: [(f32, f32); 7] = [
    (0.0, 3.0),
    (0.14, 16.0),
    (0.4, 4.0),
    (0.6, 38.0),
    (0.73, 60.0),
    (0.87, 25.0),
    (0.97, 3.0),
];
/// Global foot pitch (toes down positive): heel strike toes-up, flat in mid stance, heel rise,
/// toe-off, toes up again for clearance.
const WALK_FOOT: [(f32, f32); 8] = [
    (0.0, -14.0),
    (0.08, 0.0),
    (0.38, 0.0),
    (0.5, 12.0),
    (0.6, 34.0),
    (0.7, 18.0),
    (0.8, -4.0),
    (0.92, -12.0),
];

const JOG_HIP: [(f32, f32); 6] = [
    (0.0, 30.0),
    (0.18, 8.0),
    (0.38, -14.0),
    (0.55, 2.0),
    (0.8, 42.0),
    (0.93, 36.0),
];
const JOG_KNEE: [(f32, f32); 7] = [
    (0.0, 16.0),
    (0.14, 36.0),
    (0.36, 18.0),
    (0.55, 70.0),
    (0.7, 100.0),
    (0.86, 55.0),
    (0.96, 20.0),
];
const JOG_FOOT: [(f32, f32); 7] = [
    (0.0, -6.0),
    (0.1, 0.0),
    (0.28, 4.0),
    (0.4, 28.0),
    (0.55, 30.0),
    (0.72, 6.0),
    (0.9, -8.0),
];
/// Jogging stance fraction: each foot is down for [0, DUTY) of its cycle; the rest of the time
/// before the other foot lands is flight.
const JOG_DUTY: f32 = 0.4;

/// A keyframe curve: (phase, degrees).
type Keys = &'static [(f32, f32)];

/// Gait (walk / turn / jog) at cycle phase `phase` (left leg's phase).
fn gait(p: &Params, phase: f32, jog: bool) -> Frame {
    let (hipk, kneek, footk): (Keys, Keys, Keys) = if jog {
        (&JOG_HIP, &JOG_KNEE, &JOG_FOOT)
    } else {
        (&WALK_HIP, &WALK_KNEE, &WALK_FOOT)
    };
    let mut rig = Rig::standing();
    let two_pi = std::f32::consts::TAU;
    let phases = [phase, phase + 0.5];
    let mut hip_flex = [0.0; 2];
    for side in [L, R] {
        let ph = phases[side];
        // Amplitude scales the excursion about the mean posture (stride length).
        let mean_hip = 8.0;
        let flex = mean_hip + (periodic(hipk, ph) - mean_hip) * p.amp;
        hip_flex[side] = flex;
        rig.knee[side] = periodic(kneek, ph) * p.amp.sqrt();
        rig.foot[side] = [periodic(footk, ph) * p.amp.sqrt(), 6.0];
        rig.hip[side] = Vec3::new(flex, 0.0, 3.0);
    }
    // Pelvis: yaw with the swinging leg, obliquity (swing side drops), lateral sway over the
    // stance leg made by both hips ab/adducting together (the root follows the stance foot).
    let c = (two_pi * phase).cos();
    let s = (two_pi * phase).sin();
    let (yaw_amp, roll_amp, sway_amp) = if jog {
        (7.0, 5.0, 1.0)
    } else {
        (5.0, 4.0, 1.6)
    };
    let pelvis_yaw = -yaw_amp * c * p.amp;
    let pelvis_roll = roll_amp * s;
    let lean = p.lean + if jog { 7.0 } else { 0.0 };
    rig.pelvis = Vec3::new(pelvis_yaw, lean * 0.3, pelvis_roll);
    let sway = -sway_amp * s; // leg global roll
    for side in [L, R] {
        let out = if side == L { 1.0 } else { -1.0 };
        // hip.y is abduction in the mirrored sense: convert the common global roll.
        rig.hip[side].y = 2.0 + out * (sway - pelvis_roll);
    }
    // Trunk counter-rotates and keeps the shoulders level; the head faces forwards.
    rig.trunk = Vec3::new(-pelvis_yaw * 1.6, lean * 0.7, -pelvis_roll * 0.8);
    rig.head = Vec3::new(
        -(pelvis_yaw + rig.trunk.x),
        -lean * 0.6,
        -(pelvis_roll + rig.trunk.z) * 0.5,
    );
    // Arms swing opposite to the same-side leg.
    let (swing, elbow_base, elbow_gain) = if jog {
        (1.1, 80.0, 0.3)
    } else {
        (0.55, 14.0, 0.5)
    };
    for side in [L, R] {
        let f = -(hip_flex[side] - 8.0) * swing * p.arm;
        rig.shoulder[side] = arm(side, 76.0, f + if jog { 10.0 } else { 2.0 });
        rig.elbow[side] = elbow(side, elbow_base + elbow_gain * f.max(0.0));
    }
    let mut frame = Frame::grounded(&rig);
    frame.heading_rate = p.turn_rate;
    if jog {
        // Flight between one foot's toe-off and the other's landing.
        let ph = phase.rem_euclid(0.5);
        frame.airborne = ph >= JOG_DUTY;
        let flight_time = (0.5 - JOG_DUTY) * p.period;
        frame.takeoff_speed = 9.81 * flight_time * 0.5;
        frame.carry = 1.0;
    }
    frame
}

/// Standing with a slow weight shift and breathing.
fn stand(t: f32) -> Frame {
    let mut rig = Rig::standing();
    let shift = (t * 0.9).sin();
    for side in [L, R] {
        let out = if side == L { 1.0 } else { -1.0 };
        rig.hip[side].y = 2.0 - out * 1.2 * shift;
    }
    rig.trunk = Vec3::new(0.0, 1.0 + 0.6 * (t * 1.6).sin(), 0.8 * shift);
    rig.head = Vec3::new(4.0 * (t * 0.35).sin(), 2.0, -0.5 * shift);
    Frame::grounded(&rig)
}

/// T-pose: everything identity except a level, flat stance.
fn tpose() -> Frame {
    Frame {
        local: [Quat::IDENTITY; NUM_JOINTS],
        heading_rate: 0.0,
        airborne: false,
        takeoff_speed: 0.0,
        carry: 0.0,
    }
}

/// A crouch of depth `d` in [0, 1] (0 = standing, 1 = deep squat), feet flat; arms raised
/// forwards by `arms` degrees (balance).
fn crouch(rig: &mut Rig, d: f32, lean: f32) {
    let pelvis_tilt = 15.0 * d;
    for side in [L, R] {
        rig.hip[side] = Vec3::new(2.0 + 98.0 * d, 6.0 + 6.0 * d, 6.0 + 6.0 * d);
        rig.knee[side] = 2.0 + 113.0 * d;
        rig.foot[side] = [0.0, 8.0];
    }
    rig.pelvis = Vec3::new(0.0, pelvis_tilt, 0.0);
    rig.trunk = Vec3::new(0.0, lean + 18.0 * d, 0.0);
    rig.head = Vec3::new(0.0, -(pelvis_tilt + 18.0 * d) * 0.6, 0.0);
}

fn squat(p: &Params, t: f32) -> Frame {
    let ph = (t / p.period).rem_euclid(1.0);
    // down 40 %, hold 12 %, up 40 %, pause 8 %
    let d = if ph < 0.4 {
        smooth(ph / 0.4)
    } else if ph < 0.52 {
        1.0
    } else if ph < 0.92 {
        1.0 - smooth((ph - 0.52) / 0.4)
    } else {
        0.0
    };
    let d = d * p.amp;
    let mut rig = Rig::standing();
    crouch(&mut rig, d, p.lean);
    for side in [L, R] {
        rig.shoulder[side] = arm(side, 78.0, 4.0 + 80.0 * d);
        rig.elbow[side] = elbow(side, 12.0 + 10.0 * d);
    }
    Frame::grounded(&rig)
}

fn sit_stand(p: &Params, t: f32) -> Frame {
    let ph = (t / p.period).rem_euclid(1.0);
    // sit down 25 %, seated 40 %, stand up 25 %, stand 10 %
    let (d, transit) = if ph < 0.25 {
        let s = ph / 0.25;
        (smooth(s), (std::f32::consts::PI * s).sin())
    } else if ph < 0.65 {
        (1.0, 0.0)
    } else if ph < 0.9 {
        let s = (ph - 0.65) / 0.25;
        (1.0 - smooth(s), (std::f32::consts::PI * s).sin())
    } else {
        (0.0, 0.0)
    };
    let mut rig = Rig::standing();
    // Seated: thighs horizontal, shanks vertical, trunk upright; the trunk leans forwards while
    // the weight moves over the feet during the transitions.
    let seated_t = (ph - 0.25) / 0.4;
    let fidget = if (0.0..1.0).contains(&seated_t) {
        (seated_t * 9.0).sin() * 3.0
    } else {
        0.0
    };
    for side in [L, R] {
        rig.hip[side] = Vec3::new(
            2.0 + 88.0 * d + 10.0 * transit,
            4.0 + 4.0 * d,
            4.0 + 8.0 * d,
        );
        rig.knee[side] = 2.0 + 88.0 * d + 12.0 * transit;
        rig.foot[side] = [0.0, 8.0];
    }
    let pelvis_tilt = 8.0 * transit - 6.0 * d * (1.0 - transit);
    rig.pelvis = Vec3::new(0.0, pelvis_tilt, 0.0);
    rig.trunk = Vec3::new(fidget, p.lean + 30.0 * transit + 4.0 * d, 0.0);
    rig.head = Vec3::new(-fidget, -(pelvis_tilt + rig.trunk.y) * 0.6, 0.0);
    for side in [L, R] {
        rig.shoulder[side] = arm(side, 78.0 - 8.0 * d, 4.0 + 30.0 * transit + 25.0 * d);
        rig.elbow[side] = elbow(side, 12.0 + 45.0 * d);
    }
    Frame::grounded(&rig)
}

/// Jump timing (fractions of the period): crouch, push-off, flight, landing, recovery.
const JUMP_CROUCH: f32 = 0.24;
const JUMP_PUSH: f32 = 0.33;
const JUMP_FLIGHT: f32 = 0.53;
const JUMP_LAND: f32 = 0.7;

fn jump(p: &Params, t: f32) -> Frame {
    let ph = (t / p.period).rem_euclid(1.0);
    let mut rig = Rig::standing();
    let height = 0.22 * p.amp; // apex height of the centre of mass, m
    let (d, toes, arms, tuck) = if ph < JUMP_CROUCH {
        let s = smooth(ph / JUMP_CROUCH);
        (0.5 * s, 0.0, -45.0 * s, 0.0)
    } else if ph < JUMP_PUSH {
        let s = smooth((ph - JUMP_CROUCH) / (JUMP_PUSH - JUMP_CROUCH));
        (0.5 * (1.0 - s), 25.0 * s, -45.0 + 200.0 * s, 0.0)
    } else if ph < JUMP_FLIGHT {
        let s = (ph - JUMP_PUSH) / (JUMP_FLIGHT - JUMP_PUSH);
        let tuck = (std::f32::consts::PI * s).sin();
        (0.0, 25.0 * (1.0 - smooth(s * 1.3)), 155.0 - 60.0 * s, tuck)
    } else if ph < JUMP_LAND {
        let s = (ph - JUMP_FLIGHT) / (JUMP_LAND - JUMP_FLIGHT);
        (
            0.4 * (std::f32::consts::PI * s * 0.5).sin(),
            0.0,
            95.0 - 60.0 * s,
            0.0,
        )
    } else {
        let s = smooth((ph - JUMP_LAND) / (1.0 - JUMP_LAND));
        (0.4 * (1.0 - s), 0.0, 35.0 * (1.0 - s), 0.0)
    };
    crouch(&mut rig, d, p.lean);
    for side in [L, R] {
        rig.hip[side].x += 22.0 * tuck;
        rig.knee[side] += 35.0 * tuck;
        rig.foot[side][0] = toes;
        rig.shoulder[side] = arm(side, 78.0, 4.0 + arms.clamp(-50.0, 160.0));
        rig.elbow[side] = elbow(side, 15.0 + 15.0 * tuck);
    }
    let mut frame = Frame::grounded(&rig);
    frame.airborne = (JUMP_PUSH..JUMP_FLIGHT).contains(&ph);
    frame.takeoff_speed = (2.0 * 9.81 * height).sqrt();
    frame.carry = 0.0;
    frame
}

fn wave(p: &Params, t: f32) -> Frame {
    let mut rig = Rig::standing();
    let raise = smooth(t / 0.6);
    let osc = (t * std::f32::consts::TAU * 1.8 / p.period.max(0.5)).sin();
    // Right upper arm out to the side and a little raised and forwards, forearm up, waving in the
    // frontal plane (rotation of the elbow about the body's forward axis).
    let up = arm(R, 78.0, 4.0).slerp(ry(25.0) * rz(-20.0), raise);
    rig.shoulder[R] = up;
    rig.elbow[R] = elbow(R, 12.0).slerp(rz(-95.0 - 22.0 * osc), raise);
    rig.collar[R] = 8.0 * raise;
    rig.head = Vec3::new(-10.0 * raise, 2.0, 0.0);
    rig.wrist[R] = rz(-8.0 * osc * raise);
    let mut f = Frame::grounded(&rig);
    // Keep the stance of `stand` (same leg angles).
    let base = stand(t);
    for j in [1, 2, 4, 5, 7, 8, 10, 11] {
        f.local[j] = base.local[j];
    }
    f.local[0] = base.local[0];
    f
}

/// Evaluate `activity` with parameters `p` at `t` seconds after it started.
pub(crate) fn evaluate(activity: Activity, p: &Params, t: f32) -> Frame {
    match activity {
        Activity::TPose => tpose(),
        Activity::Stand => stand(t),
        Activity::Walk | Activity::Turn => gait(p, t / p.period, false),
        Activity::Jog => gait(p, t / p.period, true),
        Activity::Squat => squat(p, t),
        Activity::SitStand => sit_stand(p, t),
        Activity::Jump => jump(p, t),
        Activity::Wave => wave(p, t),
    }
}
