//! [`Pipeline`]: one frame `(time, calibrated sensor frame) → PoseFrame` (crate docs for the flow).
use crate::board::Board;
use crate::layout::{
    normalise_imu, pose_r6d, r6d_to_quat, ModelLayout, INPUT_DIM, JVEL_DIM, POSE_DIM,
    REDUCED_JOINTS, TSN_FEATURES, VEL_DIM,
};
use crate::translation::{FootLock, FEET};
use crate::{Config, Health, InputFrame, PipelineError, PipelineOptions, PoseFrame, StageTimings};
use glam::{Quat, Vec3};
use simucap_body::{
    forward_kinematics, Body, FootContacts, Joint, Pose, Sensor, NUM_JOINTS, NUM_SENSORS, PARENTS,
};
use simucap_nets::{Dim, Manifest, ModelSet, Net, SessionOptions, TensorSpec, TsnRunner};
use simucap_physics::{
    Foot, KinematicFrame, PhysicsConfig, PhysicsOptimiser, StepStatus, NUM_CONTACT_POINTS,
};
use std::path::Path;
use std::time::Instant;

/// Most named inputs one net may have (the full configuration's PRN has 5).
const MAX_NET_INPUTS: usize = 8;
/// Ankle of each entry of `Body::foot_contact_points` (`[left, right]`).
const SOLE_ANKLES: [Joint; 2] = [Joint::LAnkle, Joint::RAnkle];
/// A frame later than this many frame periods after the previous one counts as a time gap.
const GAP_PERIODS: f64 = 1.5;

/// Where a net reads and writes its tensors on the board.
#[derive(Debug)]
struct NetPlan {
    name: String,
    inputs: Vec<usize>,
    outputs: Vec<usize>,
    init_inputs: Vec<usize>,
}

/// The per-frame pipeline of one configuration (crate docs).
pub struct Pipeline {
    config: Config,
    body: Body,
    layout: ModelLayout,
    manifest_version: String,
    nets: Vec<Net>,
    plans: Vec<NetPlan>,
    tsn: Option<TsnRunner>,
    physics: Option<PhysicsOptimiser>,
    /// Foot of each physics contact point (0 left, 1 right).
    point_foot: [usize; NUM_CONTACT_POINTS],
    /// Heel and toe of each foot in its ankle frame (the kinematic floor constraint).
    soles: [FootContacts; 2],
    board: Board,
    slot_x: usize,
    slot_init_pose: usize,
    slot_init_vel: usize,
    slot_pose: usize,
    slot_contact: usize,
    slot_jvel: usize,
    /// Index into the pose output of each joint, `None` for joints the nets do not predict.
    reduced_index: [Option<usize>; NUM_JOINTS],
    // Per-take state.
    held_bone: [Quat; NUM_SENSORS],
    held_acc: [Vec3; NUM_SENSORS],
    x: [f32; INPUT_DIM],
    rel: [Quat; REDUCED_JOINTS.len()],
    last_contact: [f32; 2],
    last_time: Option<u64>,
    foot_lock: FootLock,
    prev_physics_root: Vec3,
    tsn_root: Vec3,
    tsn_features: [f32; TSN_FEATURES],
    health: Health,
    out: PoseFrame,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("config", &self.config)
            .field("manifest_version", &self.manifest_version)
            .field("nets", &self.plans)
            .field("tsn", &self.tsn.is_some())
            .field("physics", &self.physics.is_some())
            .field("health", &self.health)
            .finish_non_exhaustive()
    }
}

fn width(t: &TensorSpec) -> Option<usize> {
    match t.shape.as_slice() {
        [Dim::Named(b), Dim::Fixed(w)] if b == "batch" && *w > 0 => Some(*w as usize),
        [Dim::Fixed(1), Dim::Fixed(w)] if *w > 0 => Some(*w as usize),
        _ => None,
    }
}

fn net_output(net: &Net, k: usize) -> &[f32] {
    match net {
        Net::Recurrent(n) => n.output(k),
        Net::FeedForward(n) => n.output(k),
    }
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn copy_into(dst: &mut [f32], src: &[f32]) {
    let n = dst.len().min(src.len());
    dst[..n].copy_from_slice(&src[..n]);
}

/// Initial state of a recurrent net: its init graph on the board's init inputs, else zeros.
fn init_net(net: &mut Net, plan: &NetPlan, board: &Board) -> Result<(), simucap_nets::NetsError> {
    let Net::Recurrent(n) = net else {
        return Ok(());
    };
    if !n.has_init() {
        n.reset();
        return Ok(());
    }
    let mut args: [&[f32]; MAX_NET_INPUTS] = [&[]; MAX_NET_INPUTS];
    for (k, &s) in plan.init_inputs.iter().enumerate().take(MAX_NET_INPUTS) {
        args[k] = board.get(s);
    }
    let r = n.init(&args[..plan.init_inputs.len().min(MAX_NET_INPUTS)]);
    if r.is_err() {
        n.reset();
    }
    r
}

/// A pose with every non-finite value replaced (identity rotations, the body's standing root).
fn sanitize_pose(body: &Body, p: &Pose) -> Pose {
    let mut out = *p;
    for q in out.local.iter_mut() {
        *q = if q.is_finite() && q.length_squared() > 0.25 {
            q.normalize()
        } else {
            Quat::IDENTITY
        };
    }
    if !out.root.is_finite() {
        out.root = body.offsets[0];
    }
    out
}

impl Pipeline {
    /// Loads `<models_dir>/<config>/manifest.json` and every model it lists (checked: names, shapes,
    /// sha256), checks the layout against this runtime's normalisation and the nets' wiring, builds
    /// the physics optimiser for `body` when the configuration has one, and starts a take from
    /// `body`'s T-pose standing on the floor ([`crate::standing_pose`]).
    pub fn new(opts: &PipelineOptions, body: &Body) -> Result<Pipeline, PipelineError> {
        let config = opts.config;
        let path = opts.models_dir.join(config.name()).join("manifest.json");
        if !path.is_file() {
            return Err(PipelineError::ModelsMissing {
                path,
                config: config.name(),
            });
        }
        let manifest = Manifest::load(&path)?;
        let bad = |message: String| PipelineError::Layout {
            path: path.clone(),
            message,
        };
        if manifest.config != config.name() {
            return Err(bad(format!(
                "it is for configuration {:?}, expected {:?}",
                manifest.config,
                config.name()
            )));
        }
        let layout = ModelLayout::from_manifest(&path, &manifest.layout, manifest.fps)?;
        if config.has_tsn() && manifest.tsn.is_none() {
            return Err(bad(format!(
                "configuration {} needs a TSN but the manifest has no `tsn` entry",
                config.name()
            )));
        }
        let rt = simucap_nets::runtime(opts.ort_library.as_deref())?;
        let session = SessionOptions {
            intra_threads: opts.threads.max(1),
        };
        let models = ModelSet::load(rt, &manifest, session)?;
        let ModelSet { nets, tsn } = models;
        let tsn = if config.has_tsn() { tsn } else { None };
        if let Some(t) = &tsn {
            if t.features() != TSN_FEATURES {
                return Err(bad(format!(
                    "the TSN takes {} features per frame, expected {TSN_FEATURES} (root velocity 3 + accelerations 18)",
                    t.features()
                )));
            }
        }

        let mut board = Board::default();
        let slot_x = board.add(&path, "x", INPUT_DIM)?;
        let slot_init_pose = board.add(&path, "init_pose", POSE_DIM)?;
        let slot_init_vel = board.add(&path, "init_vel", VEL_DIM)?;
        let mut plans = Vec::new();
        for net in &nets {
            let entry = manifest.net(net.name())?;
            let lookup = |board: &Board, t: &TensorSpec, what: &str| {
                let slot = board.find(&t.name).ok_or_else(|| {
                    bad(format!(
                        "net {} {what} `{}`, which is neither x, init_pose, init_vel nor the output of an earlier net",
                        entry.name, t.name
                    ))
                })?;
                let w = width(t);
                if w != Some(board.len_of(slot)) {
                    return Err(bad(format!(
                        "net {} {what} `{}` with shape {:?}, expected [batch, {}]",
                        entry.name,
                        t.name,
                        t.shape,
                        board.len_of(slot)
                    )));
                }
                Ok(slot)
            };
            let mut inputs = Vec::new();
            for t in &entry.inputs {
                inputs.push(lookup(&board, t, "reads")?);
            }
            if inputs.len() > MAX_NET_INPUTS {
                return Err(bad(format!(
                    "net {} has {} inputs; this runtime supports at most {MAX_NET_INPUTS}",
                    entry.name,
                    inputs.len()
                )));
            }
            let mut init_inputs = Vec::new();
            if let Some(init) = entry.init.as_ref().filter(|i| i.file.is_some()) {
                for t in &init.inputs {
                    init_inputs.push(lookup(&board, t, "initialises from")?);
                }
            }
            if init_inputs.len() > MAX_NET_INPUTS {
                return Err(bad(format!("net {} has too many init inputs", entry.name)));
            }
            let mut outputs = Vec::new();
            for t in &entry.outputs {
                let w = width(t).ok_or_else(|| {
                    bad(format!(
                        "net {} output `{}` has shape {:?}, expected [batch, width]",
                        entry.name, t.name, t.shape
                    ))
                })?;
                outputs.push(board.add(&path, &t.name, w)?);
            }
            plans.push(NetPlan {
                name: entry.name.clone(),
                inputs,
                outputs,
                init_inputs,
            });
        }
        let need = |name: &str, w: usize| {
            let slot = board.find(name).ok_or_else(|| {
                bad(format!(
                    "no net produces `{name}` ({w} values), which the pipeline needs"
                ))
            })?;
            if board.len_of(slot) != w {
                return Err(bad(format!(
                    "`{name}` has {} values, expected {w}",
                    board.len_of(slot)
                )));
            }
            Ok(slot)
        };
        let slot_pose = need("pose", POSE_DIM)?;
        let slot_contact = need("contact", 2)?;
        let slot_jvel = need("jvel", JVEL_DIM)?;

        let (physics, point_foot) = if config.has_physics() {
            let cfg = PhysicsConfig {
                dt: 1.0 / layout.fps,
                ..PhysicsConfig::default()
            };
            let p = PhysicsOptimiser::new(body, cfg).map_err(PipelineError::Physics)?;
            let mut feet = [0usize; NUM_CONTACT_POINTS];
            for (f, c) in feet.iter_mut().zip(p.contact_points()) {
                *f = match c.foot {
                    Foot::Left => 0,
                    Foot::Right => 1,
                };
            }
            (Some(p), feet)
        } else {
            (None, [0; NUM_CONTACT_POINTS])
        };

        let mut reduced_index = [None; NUM_JOINTS];
        for (k, &j) in REDUCED_JOINTS.iter().enumerate() {
            reduced_index[j] = Some(k);
        }
        let tiny = manifest.training["config"]["tiny"]
            .as_bool()
            .unwrap_or(false);
        let manifest_version = format!(
            "{} v{} ({}{})",
            manifest.format,
            manifest.version,
            manifest.config,
            if tiny { ", tiny" } else { "" }
        );
        let start = crate::standing_pose(body, simucap_calibration::CalibrationPose::TPose);
        let g = forward_kinematics(body, &start);
        let out = PoseFrame {
            time_us: 0,
            local: start.local,
            joints: g.positions,
            root: start.root,
            physics_root: start.root,
            kinematic_local: start.local,
            contact: [1.0, 1.0],
            contact_force: [Vec3::ZERO; 2],
            timings: StageTimings::default(),
            health: Health::default(),
        };
        let mut p = Pipeline {
            config,
            body: body.clone(),
            layout,
            manifest_version,
            nets,
            plans,
            tsn,
            physics,
            point_foot,
            soles: body.foot_contact_points(),
            board,
            slot_x,
            slot_init_pose,
            slot_init_vel,
            slot_pose,
            slot_contact,
            slot_jvel,
            reduced_index,
            held_bone: [Quat::IDENTITY; NUM_SENSORS],
            held_acc: [Vec3::ZERO; NUM_SENSORS],
            x: [0.0; INPUT_DIM],
            rel: [Quat::IDENTITY; REDUCED_JOINTS.len()],
            last_contact: [1.0, 1.0],
            last_time: None,
            foot_lock: FootLock::new(start.root, [Vec3::ZERO; 2]),
            prev_physics_root: start.root,
            tsn_root: start.root,
            tsn_features: [0.0; TSN_FEATURES],
            health: Health::default(),
            out,
        };
        p.reset_with(&start, &[0.0; VEL_DIM])?;
        Ok(p)
    }

    /// Start (or restart) a take from the calibration pose `initial` (local rotations; its root
    /// should stand on the floor, e.g. [`crate::standing_pose`]): runs the init nets once on
    /// `init_pose` = 6D of `initial`'s global rotations and `init_vel` = 0 (standing still), resets
    /// the physics state, the TSN window, the translation, the held samples and the health counters.
    ///
    /// An init graph that fails at run time leaves that net at zero state and is counted in
    /// [`Health::net_resets`] (use [`Pipeline::reset_with`] to see the error).
    pub fn reset(&mut self, initial: &Pose) {
        if self.reset_with(initial, &[0.0; VEL_DIM]).is_err() {
            self.health.net_resets += 1;
            self.out.health = self.health;
        }
    }

    /// [`Pipeline::reset`] with an explicit initial velocity-site vector (`init_vel`, the VRN
    /// init input; layout.velocity_sites): for replaying a take that starts in motion, and for the
    /// golden-vector tests. Returns the first init-graph error (the take is reset anyway; failing
    /// nets start from zeros).
    pub fn reset_with(
        &mut self,
        initial: &Pose,
        init_vel: &[f32; VEL_DIM],
    ) -> Result<(), PipelineError> {
        let initial = sanitize_pose(&self.body, initial);
        let g = forward_kinematics(&self.body, &initial);
        self.board.clear();
        let mut init_pose = [0.0f32; POSE_DIM];
        pose_r6d(&g.rotations, &mut init_pose);
        copy_into(self.board.get_mut(self.slot_init_pose), &init_pose);
        // The pose output starts as the initial pose (a first frame whose nets fail holds it).
        copy_into(self.board.get_mut(self.slot_pose), &init_pose);
        let vel: [f32; VEL_DIM] = init_vel.map(|v| if v.is_finite() { v } else { 0.0 });
        copy_into(self.board.get_mut(self.slot_init_vel), &vel);
        copy_into(self.board.get_mut(self.slot_contact), &[1.0, 1.0]);
        let mut first_err = None;
        for (net, plan) in self.nets.iter_mut().zip(&self.plans) {
            if let Err(e) = init_net(net, plan, &self.board) {
                first_err.get_or_insert(PipelineError::Inference {
                    net: format!("{} init", plan.name),
                    source: e,
                });
            }
        }
        for s in Sensor::ALL {
            self.held_bone[s.index()] = g.rotations[s.segment().index()];
        }
        self.held_acc = [Vec3::ZERO; NUM_SENSORS];
        for (k, &j) in REDUCED_JOINTS.iter().enumerate() {
            self.rel[k] = (g.rotations[0].inverse() * g.rotations[j]).normalize();
        }
        self.last_contact = [1.0, 1.0];
        self.last_time = None;
        let feet = FEET.map(|f| g.positions[f.index()] - initial.root);
        self.foot_lock = FootLock::new(initial.root, feet);
        if let Some(p) = self.physics.as_mut() {
            p.reset(&initial, Vec3::ZERO);
        }
        if let Some(t) = self.tsn.as_mut() {
            t.reset();
        }
        self.prev_physics_root = initial.root;
        self.tsn_root = initial.root;
        self.tsn_features = [0.0; TSN_FEATURES];
        self.health = Health::default();
        self.out = PoseFrame {
            time_us: 0,
            local: initial.local,
            joints: g.positions,
            root: initial.root,
            physics_root: initial.root,
            kinematic_local: initial.local,
            contact: [1.0, 1.0],
            contact_force: [Vec3::ZERO; 2],
            timings: StageTimings::default(),
            health: self.health,
        };
        match first_err {
            Some(e) => {
                self.health.net_resets += 1;
                self.out.health = self.health;
                Err(e)
            }
            None => Ok(()),
        }
    }

    /// One frame (crate docs for the stages). Allocation-free in our code in steady state (what
    /// ONNX Runtime's bindings allocate per run is documented in `simucap_nets::recurrent`).
    /// Missing or non-finite sensor samples are replaced by the last good ones and counted; every
    /// output value is finite. An error is an ONNX Runtime failure while running a net; the take
    /// can go on with the next frame (or be [`Pipeline::reset`]).
    pub fn step(&mut self, input: &InputFrame) -> Result<&PoseFrame, PipelineError> {
        let t0 = Instant::now();
        self.health.frames += 1;
        self.take_input(input);
        normalise_imu(
            &self.held_bone,
            &self.held_acc,
            self.layout.acc_scale,
            &mut self.x,
        );
        copy_into(self.board.get_mut(self.slot_x), &self.x);
        let t1 = Instant::now();
        self.run_nets()?;
        let (kin_local, jvel_world, contact) = self.decode();
        let t2 = Instant::now();

        let mut local = kin_local;
        let mut contact_force = [Vec3::ZERO; 2];
        let root;
        let pre_tsn_root;
        let mut t_tsn = 0u64;
        if let Some(physics) = self.physics.as_mut() {
            let frame = KinematicFrame {
                local: kin_local,
                joint_velocity: jvel_world,
                contact,
            };
            let out = *physics.step(&frame);
            if out.status == StepStatus::Kinematic {
                self.health.physics_fallbacks += 1;
            }
            local = out.pose.local;
            for (c, &foot) in out.contacts.iter().zip(&self.point_foot) {
                if c.force.is_finite() {
                    contact_force[foot] += c.force;
                }
            }
            let phys_root = out.pose.root;
            let t3 = Instant::now();
            if let Some(tsn) = self.tsn.as_mut() {
                let fps = self.layout.fps as f32;
                let v_old = (phys_root - self.prev_physics_root) * fps;
                let v_old = if v_old.is_finite() { v_old } else { Vec3::ZERO };
                self.tsn_features[..3].copy_from_slice(&v_old.to_array());
                let s = self.layout.acc_scale as f32;
                for i in 0..NUM_SENSORS {
                    let a = self.held_acc[i] / s;
                    self.tsn_features[3 + 3 * i..6 + 3 * i].copy_from_slice(&a.to_array());
                }
                let rv = tsn
                    .push(&self.tsn_features)
                    .map_err(|e| PipelineError::Inference {
                        net: "tsn".into(),
                        source: e,
                    })?;
                let v = match rv {
                    [x, y, z, ..] => Vec3::new(*x, *y, *z),
                    _ => Vec3::NAN,
                };
                let v = if v.is_finite() {
                    v
                } else {
                    self.health.non_finite_guards += 1;
                    v_old
                };
                // Horizontal translation from the TSN, height from the physics (module docs).
                self.tsn_root.x += v.x / fps;
                self.tsn_root.z += v.z / fps;
                self.tsn_root.y = phys_root.y;
                root = self.tsn_root;
            } else {
                root = phys_root;
            }
            self.prev_physics_root = phys_root;
            pre_tsn_root = phys_root;
            t_tsn = t3.elapsed().as_nanos() as u64;
        } else {
            let rel = forward_kinematics(
                &self.body,
                &Pose {
                    local: kin_local,
                    root: Vec3::ZERO,
                },
            );
            let feet = FEET.map(|f| rel.positions[f.index()]);
            let r = self
                .foot_lock
                .step(feet, contact, jvel_world[0], 1.0 / self.layout.fps as f32);
            // No penetration: the lowest sole point (heel / toe of either foot) is kept at or
            // above the floor (y = 0).
            let mut lowest = f32::INFINITY;
            for (f, ankle) in self.soles.iter().zip(SOLE_ANKLES) {
                let j = ankle.index();
                for p in [f.heel, f.toe] {
                    lowest = lowest.min(rel.positions[j].y + (rel.rotations[j] * p).y);
                }
            }
            if lowest.is_finite() && r.y + lowest < 0.0 {
                self.foot_lock.root.y = -lowest;
            }
            root = self.foot_lock.root;
            pre_tsn_root = root;
        }
        let t4 = Instant::now();
        let g = forward_kinematics(&self.body, &Pose { local, root });
        let finite = root.is_finite()
            && local.iter().all(|q| q.is_finite())
            && g.positions.iter().all(|p| p.is_finite());
        if finite {
            self.out.local = local;
            self.out.joints = g.positions;
            self.out.root = root;
            self.out.physics_root = pre_tsn_root;
            self.out.contact_force = contact_force;
        } else {
            // Hold the previous output (counted).
            self.health.non_finite_guards += 1;
        }
        self.out.time_us = input.time_us;
        self.out.kinematic_local = kin_local;
        self.out.contact = contact;
        let total = t0.elapsed().as_nanos() as u64;
        let physics_ns = if self.physics.is_some() {
            (t4 - t2).as_nanos() as u64 - t_tsn.min((t4 - t2).as_nanos() as u64)
        } else {
            0
        };
        self.out.timings = StageTimings {
            normalise_ns: (t1 - t0).as_nanos() as u64,
            nets_ns: (t2 - t1).as_nanos() as u64,
            physics_ns,
            tsn_ns: t_tsn,
            total_ns: total,
        };
        self.out.health = self.health;
        Ok(&self.out)
    }

    /// Holds missing / non-finite samples, counts gaps (module docs of the crate).
    fn take_input(&mut self, input: &InputFrame) {
        let mut missing = 0u8;
        for i in 0..NUM_SENSORS {
            let q = input.frame.bone[i];
            let a = input.frame.acceleration[i];
            let good = q.is_finite() && q.length_squared() > 0.25 && a.is_finite();
            if input.present[i] && good {
                self.held_bone[i] = q.normalize();
                self.held_acc[i] = a;
            } else {
                if input.present[i] {
                    self.health.non_finite_guards += 1;
                }
                self.health.held_sensor_samples += 1;
                missing += 1;
            }
        }
        self.health.sensors_missing_now = missing;
        if let Some(prev) = self.last_time {
            let period = 1e6 / self.layout.fps;
            let dt = input.time_us as f64 - prev as f64;
            if dt <= 0.0 || dt > GAP_PERIODS * period {
                self.health.time_gaps += 1;
            }
        }
        self.last_time = Some(input.time_us);
    }

    /// Every net in evaluation order on the board; a net whose outputs or state are not finite
    /// keeps its previous outputs and is re-initialised (counted).
    fn run_nets(&mut self) -> Result<(), PipelineError> {
        for (net, plan) in self.nets.iter_mut().zip(&self.plans) {
            let n_in = plan.inputs.len().min(MAX_NET_INPUTS);
            let mut args: [&[f32]; MAX_NET_INPUTS] = [&[]; MAX_NET_INPUTS];
            for (k, &s) in plan.inputs.iter().enumerate().take(MAX_NET_INPUTS) {
                args[k] = self.board.get(s);
            }
            let r = match net {
                Net::Recurrent(n) => n.step(&args[..n_in]),
                Net::FeedForward(n) => n.run(&args[..n_in]),
            };
            if let Err(e) = r {
                return Err(PipelineError::Inference {
                    net: plan.name.clone(),
                    source: e,
                });
            }
            let state_ok = match net {
                Net::Recurrent(n) => n.state_is_finite(),
                Net::FeedForward(_) => true,
            };
            let outputs_ok = (0..plan.outputs.len()).all(|k| all_finite(net_output(net, k)));
            if outputs_ok {
                for (k, &s) in plan.outputs.iter().enumerate() {
                    copy_into(self.board.get_mut(s), net_output(net, k));
                }
            } else {
                self.health.non_finite_guards += 1;
            }
            if !(state_ok && outputs_ok) {
                self.health.net_resets += 1;
                let _ = init_net(net, plan, &self.board);
            }
        }
        Ok(())
    }

    /// Pose, joint velocities and contacts from the board (crate docs, "Decoding").
    fn decode(&mut self) -> ([Quat; NUM_JOINTS], [Vec3; NUM_JOINTS], [f32; 2]) {
        let root_q = self.held_bone[0];
        let pose = self.board.get(self.slot_pose);
        let mut bad = 0u64;
        for k in 0..REDUCED_JOINTS.len() {
            match pose.get(6 * k..6 * k + 6).and_then(r6d_to_quat) {
                Some(q) => self.rel[k] = q,
                None => bad += 1,
            }
        }
        let mut global = [root_q; NUM_JOINTS];
        let mut local = [Quat::IDENTITY; NUM_JOINTS];
        local[0] = root_q;
        for j in 1..NUM_JOINTS {
            let p = PARENTS[j].unwrap_or(0);
            match self.reduced_index[j] {
                Some(k) => {
                    global[j] = (root_q * self.rel[k]).normalize();
                    local[j] = (global[p].inverse() * global[j]).normalize();
                }
                None => global[j] = global[p],
            }
        }
        let jv = self.board.get(self.slot_jvel);
        let mut vel = [Vec3::ZERO; NUM_JOINTS];
        for (j, v) in vel.iter_mut().enumerate() {
            let r = jv.get(3 * j..3 * j + 3).map(Vec3::from_slice);
            match r.map(|r| root_q * r).filter(|w| w.is_finite()) {
                Some(w) => *v = w,
                None => bad += 1,
            }
        }
        let c = self.board.get(self.slot_contact);
        for (i, last) in self.last_contact.iter_mut().enumerate() {
            match c.get(i).copied().filter(|v| v.is_finite()) {
                Some(v) => *last = v.clamp(0.0, 1.0),
                None => bad += 1,
            }
        }
        self.health.non_finite_guards += bad;
        (local, vel, self.last_contact)
    }

    /// The configuration.
    pub fn config(&self) -> Config {
        self.config
    }

    /// The manifest's format and version, its configuration and whether it is a tiny model, e.g.
    /// `simucap-models v1 (full)`.
    pub fn manifest_version(&self) -> &str {
        &self.manifest_version
    }

    /// The body the pipeline was built for.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The layout constants read from the manifest.
    pub fn layout(&self) -> &ModelLayout {
        &self.layout
    }

    /// The counters since the last reset.
    pub fn health(&self) -> &Health {
        &self.health
    }

    /// The physics optimiser's own counters (QP failures, relaxed solves, dense-solver fallbacks to
    /// Clarabel, ...), when the configuration has physics.
    pub fn physics_health(&self) -> Option<&simucap_physics::Health> {
        self.physics.as_ref().map(|p| p.health())
    }

    /// The last frame's output (the initial pose before the first step).
    pub fn output(&self) -> &PoseFrame {
        &self.out
    }

    /// The last frame's normalised network input `x` (72 values; layout module docs).
    pub fn features(&self) -> &[f32; INPUT_DIM] {
        &self.x
    }

    /// The last frame's value of a named tensor (`x`, `init_pose`, `init_vel` or any net output by
    /// its manifest name, activated as the graph returns it).
    pub fn tensor(&self, name: &str) -> Option<&[f32]> {
        self.board.by_name(name)
    }

    /// Names of the nets in evaluation order.
    pub fn net_names(&self) -> impl Iterator<Item = &str> {
        self.plans.iter().map(|p| p.name.as_str())
    }

    /// The last TSN input frame (physics root velocity, accelerations / acc_scale); zeros without
    /// a TSN.
    pub fn tsn_features(&self) -> &[f32; TSN_FEATURES] {
        &self.tsn_features
    }

    /// Where the manifest of `config` lives under `models_dir`.
    pub fn manifest_path(models_dir: &Path, config: Config) -> std::path::PathBuf {
        models_dir.join(config.name()).join("manifest.json")
    }
}
