//! Heap allocations per steady-state step of `RecurrentNet` and `TsnRunner`, counted by a global
//! allocator wrapper (this test binary only). Counts only Rust-heap allocations: ONNX Runtime's own
//! C++ allocations inside its kernels are not visible here.
//!
//! Our code allocates nothing per step; what remains is `ort`'s `run_binding`, which builds a
//! `SessionOutputs` map per call. The test pins that number (it must not grow with the number of
//! steps, and must stay small) and prints it for the record.
#![allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
#![allow(unsafe_code)] // a counting GlobalAlloc needs `unsafe impl`; test-only.
mod common;

use simucap_nets::{Manifest, RecurrentNet, SessionOptions, TsnRunner};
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

// One test function: the counter is process-wide, so parallel tests would pollute it.
#[test]
fn steady_state_allocations_per_step() {
    let Some(rt) = common::runtime_or_skip("steady_state_allocations_per_step") else {
        return;
    };
    let m = Manifest::load(&common::fixtures().join("manifest.json")).unwrap();
    let mut net = RecurrentNet::from_manifest(rt, &m, "pose", SessionOptions::default()).unwrap();
    let x = [0.1f32, 0.2, 0.3, 0.4];
    for _ in 0..10 {
        net.step(&[&x]).unwrap();
    }
    let a100 = count(|| {
        for _ in 0..100 {
            net.step(&[&x]).unwrap();
        }
    });
    let a300 = count(|| {
        for _ in 0..300 {
            net.step(&[&x]).unwrap();
        }
    });
    let per_step = a300 as f64 / 300.0;
    println!("RecurrentNet::step: {per_step:.2} Rust heap allocations per step (100 steps: {a100}, 300 steps: {a300})");
    assert_eq!(a300, 3 * a100, "allocations must be a constant per step");
    assert!(per_step <= 16.0, "{per_step} allocations per step");

    let mut win = TsnRunner::from_manifest(rt, &m, SessionOptions::default()).unwrap();
    let frame = [0.5f32, -0.5];
    for _ in 0..10 {
        win.push(&frame).unwrap();
    }
    let w = count(|| {
        for _ in 0..100 {
            win.push(&frame).unwrap();
        }
    });
    println!(
        "TsnRunner::push: {:.2} Rust heap allocations per push",
        w as f64 / 100.0
    );
    assert!(w as f64 / 100.0 <= 16.0);
}
