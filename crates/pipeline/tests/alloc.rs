//! Heap allocations per steady-state `Pipeline::step`, counted by a global allocator wrapper (this
//! test binary only; ONNX Runtime's own C++ allocations are not visible to it).
//!
//! Our code allocates nothing per frame (the normalisation and 6D decoding are checked to allocate
//! exactly 0); what remains is `ort`'s `run_binding`, which builds a small output map per net run
//! (`simucap_nets::recurrent` docs), and the physics optimiser only on a Clarabel fallback. The test
//! pins the count: exactly 2 per bound output per frame (ort), plus at most 8 per Clarabel fallback
//! solve of the physics step.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
#![allow(unsafe_code)] // a counting GlobalAlloc needs `unsafe impl`; test-only.
mod common;

use simucap_body::Body;
use simucap_pipeline::{layout, Config, Pipeline};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(mut f: impl FnMut()) -> usize {
    let before = ALLOCS.load(Ordering::Relaxed);
    f();
    ALLOCS.load(Ordering::Relaxed) - before
}

/// `ort`'s allocations per bound output of a `run_binding` (simucap_nets' tests/alloc.rs measures
/// 6 for a recurrent net with 3 bound outputs, 4 for the TSN with 2).
const ORT_PER_OUTPUT: usize = 2;
const STEPS: usize = 200;

fn dense_fallbacks(p: &Pipeline) -> u64 {
    p.physics_health().map_or(0, |h| h.dense_fallbacks)
}

// One test function: the counter is process-wide, so parallel tests would pollute it.
#[test]
fn steady_state_allocations_per_step() {
    // The pure stages: exactly zero.
    let body = Body::default();
    let take = common::performer_take(&body, 2, 6.0);
    let g = simucap_body::forward_kinematics(&body, &take.poses[100]);
    let mut x = [0.0f32; layout::INPUT_DIM];
    let mut r6 = [0.0f32; layout::POSE_DIM];
    let n = count(|| {
        for f in &take.frames {
            layout::normalise_imu(&f.bone, &f.acceleration, 30.0, &mut x);
            layout::pose_r6d(&g.rotations, &mut r6);
            for k in 0..15 {
                std::hint::black_box(layout::r6d_to_quat(&r6[6 * k..6 * k + 6]));
            }
        }
    });
    assert_eq!(n, 0, "normalisation / 6D decoding allocated");

    if !common::runtime_or_skip("steady_state_allocations_per_step") {
        return;
    }
    for config in Config::ALL {
        let mut p = common::pipeline(config, &body);
        let text = std::fs::read_to_string(
            common::models_dir()
                .join(config.name())
                .join("manifest.json"),
        )
        .unwrap();
        let m: serde_json::Value = serde_json::from_str(&text).unwrap();
        let nets = m["nets"].as_array().unwrap();
        // Bound outputs per frame: each net's outputs (+ h_out, c_out when recurrent), + the TSN's
        // (root_vel, kv_new).
        let outputs: usize = nets
            .iter()
            .map(|n| {
                n["outputs"].as_array().unwrap().len() + 2 * usize::from(n["state"].is_object())
            })
            .sum::<usize>()
            + 2 * usize::from(config.has_tsn());
        let runs = nets.len() + usize::from(config.has_tsn());
        let frames = &take.frames;
        for (k, f) in frames.iter().enumerate().take(30) {
            p.step(&common::all_present(k, *f)).unwrap();
        }
        let d0 = dense_fallbacks(&p);
        let a = count(|| {
            for k in 30..30 + STEPS {
                p.step(&common::all_present(k, frames[k % frames.len()]))
                    .unwrap();
            }
        });
        let clarabel = (dense_fallbacks(&p) - d0) as usize;
        let ort = STEPS * ORT_PER_OUTPUT * outputs;
        println!(
            "{config}: {:.2} Rust heap allocations per step over {STEPS} steps ({runs} ONNX runs, {outputs} bound outputs per frame); {} beyond ort's {ORT_PER_OUTPUT} per output, with {clarabel} Clarabel fallback solves",
            a as f64 / STEPS as f64,
            a as i64 - ort as i64
        );
        assert!(a >= ort, "{config}: {a} allocations; ort alone makes {ort}");
        assert!(
            a - ort <= 8 * clarabel,
            "{config}: {} allocations beyond ort's with {clarabel} Clarabel solves",
            a - ort
        );
    }
}
