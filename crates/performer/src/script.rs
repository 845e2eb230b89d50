//! The seeded script: which activity comes next, for how long, with which parameters.
//!
//! The first activities are fixed (T-pose 2 s, stand 2 s: a calibration a live demo can rely on);
//! after that a weighted random choice (ChaCha8, seeded) that never repeats an activity twice in a
//! row and steers turns back towards the origin when the performer has wandered more than
//! [`HOME_RADIUS`] metres away (keeps the demo in view).
use crate::activity::{Activity, Params};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Beyond this distance from the origin, turns head home.
const HOME_RADIUS: f32 = 4.0;

/// Relative weights of the activities after the opening.
const WEIGHTS: [(Activity, f32); 8] = [
    (Activity::Walk, 26.0),
    (Activity::Turn, 16.0),
    (Activity::Jog, 12.0),
    (Activity::Squat, 8.0),
    (Activity::SitStand, 8.0),
    (Activity::Jump, 8.0),
    (Activity::Wave, 8.0),
    (Activity::Stand, 8.0),
];

/// Gentle curvature of straight walks and jogs back towards the origin once the performer is
/// more than half of [`HOME_RADIUS`] away: turn by the angle to home over the activity, at most
/// 0.5 rad/s.
fn home_turn_rate(pos: Vec3, heading: f32, duration: f32) -> f32 {
    let dist = (pos.x * pos.x + pos.z * pos.z).sqrt();
    if dist < 0.5 * HOME_RADIUS || duration <= 0.0 {
        return 0.0;
    }
    let facing = (heading.sin(), heading.cos());
    let home = (-pos.x / dist, -pos.z / dist);
    let cross = facing.1 * home.0 - facing.0 * home.1;
    let dot = facing.0 * home.0 + facing.1 * home.1;
    (cross.atan2(dot) / duration).clamp(-0.5, 0.5)
}

#[derive(Clone, Debug)]
pub(crate) struct Script {
    rng: ChaCha8Rng,
    opening: usize,
}

impl Script {
    pub(crate) fn new(seed: u64) -> Script {
        Script {
            rng: ChaCha8Rng::seed_from_u64(seed),
            opening: 0,
        }
    }

    /// The first instance (T-pose).
    pub(crate) fn first(&mut self) -> super::Instance {
        self.opening = 1;
        super::Instance {
            activity: Activity::TPose,
            params: Params::default(),
            t: 0.0,
            duration: 2.0,
        }
    }

    /// The instance after `last`; `pos` and `heading` (rad, 0 = facing +z, positive = turning
    /// left) steer turns.
    pub(crate) fn next(&mut self, last: Activity, pos: Vec3, heading: f32) -> super::Instance {
        if self.opening == 1 {
            self.opening = 2;
            return super::Instance {
                activity: Activity::Stand,
                params: Params::default(),
                t: 0.0,
                duration: 2.0,
            };
        }
        let activity = loop {
            let total: f32 = WEIGHTS.iter().map(|w| w.1).sum();
            let mut x = self.rng.random_range(0.0..total);
            let mut pick = Activity::Walk;
            for (a, w) in WEIGHTS {
                if x < w {
                    pick = a;
                    break;
                }
                x -= w;
            }
            if pick != last {
                break pick;
            }
        };
        let r = &mut self.rng;
        let mut p = Params {
            lean: r.random_range(0.0..5.0),
            arm: r.random_range(0.7..1.3),
            ..Params::default()
        };
        let duration;
        match activity {
            Activity::Walk | Activity::Turn => {
                p.amp = r.random_range(0.8..1.15);
                p.period = r.random_range(1.0..1.25) * p.amp.sqrt();
                let cycles = r.random_range(4..9) as f32;
                duration = cycles * p.period;
                if activity == Activity::Turn {
                    let angle = r.random_range(60.0f32..180.0).to_radians();
                    let mut sign = if r.random_bool(0.5) { 1.0 } else { -1.0 };
                    let dist = (pos.x * pos.x + pos.z * pos.z).sqrt();
                    if dist > HOME_RADIUS {
                        // Turn towards the origin: sign of the cross product facing × to-origin.
                        let facing = (heading.sin(), heading.cos());
                        let home = (-pos.x, -pos.z);
                        let cross = facing.1 * home.0 - facing.0 * home.1;
                        sign = if cross >= 0.0 { 1.0 } else { -1.0 };
                    }
                    p.turn_rate = sign * angle / duration;
                } else {
                    p.turn_rate = home_turn_rate(pos, heading, duration);
                }
            }
            Activity::Jog => {
                p.amp = r.random_range(0.85..1.1);
                p.period = r.random_range(0.68..0.8);
                duration = r.random_range(5..11) as f32 * p.period;
                p.turn_rate = home_turn_rate(pos, heading, duration);
            }
            Activity::Squat => {
                p.amp = r.random_range(0.6..1.0);
                p.period = r.random_range(3.0..4.0);
                duration = r.random_range(1..3) as f32 * p.period;
            }
            Activity::SitStand => {
                p.amp = 1.0;
                p.period = r.random_range(6.0..8.0);
                duration = p.period;
            }
            Activity::Jump => {
                p.amp = r.random_range(0.7..1.1);
                p.period = r.random_range(2.0..2.4);
                duration = r.random_range(1..3) as f32 * p.period;
            }
            Activity::Wave => {
                p.period = r.random_range(0.8..1.2);
                duration = r.random_range(2.5..4.5);
            }
            Activity::Stand | Activity::TPose => {
                duration = r.random_range(1.5..3.5);
            }
        }
        super::Instance {
            activity,
            params: p,
            t: 0.0,
            duration,
        }
    }
}
