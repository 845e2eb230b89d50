//! Does a physics step allocate? A counting global allocator around `step` (after a warm-up).
//!
//! Our code allocates nothing per frame. Clarabel 0.11 does, once per `solve`: its internal timers
//! (a `HashMap<&str, InnerTimer>` that cannot be switched off) re-insert their sub-timers, one
//! ~400-byte allocation (set `ALLOC_BT=1` to print the backtrace of the first one). The dense
//! solver (default) allocates nothing. The test asserts at most one allocation per Clarabel solve
//! (with the dense solver: per fallback to Clarabel) and prints the count.
#![allow(clippy::unwrap_used)] // tests may unwrap
#![allow(unsafe_code)] // GlobalAlloc is an unsafe trait; this test only forwards to the system allocator.
use simucap_body::{Body, Pose};
use simucap_physics::{KinematicFrame, PhysicsConfig, PhysicsOptimiser};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);
static BT: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
            if BT.load(Ordering::Relaxed) {
                ON.store(false, Ordering::SeqCst);
                eprintln!(
                    "ALLOC size {} {}",
                    l.size(),
                    std::backtrace::Backtrace::force_capture()
                );
            }
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    let body = Body::default();
    let mut opt = PhysicsOptimiser::new(&body, PhysicsConfig::default()).unwrap();
    let mut pose = Pose::rest(body.offsets[0]);
    let mut frame = KinematicFrame::still(&pose);
    for _ in 0..5 {
        opt.step(&frame);
    }
    // Moving targets (one foot lifting, so the active set changes) and a NaN input.
    let mut steps = 0;
    BT.store(std::env::var_os("ALLOC_BT").is_some(), Ordering::SeqCst);
    ON.store(true, Ordering::SeqCst);
    for k in 0..60 {
        pose.local[1] = glam::Quat::from_rotation_x(-0.3 * (k as f32 / 60.0));
        frame.local = pose.local;
        frame.contact = [if k > 30 { 0.0 } else { 1.0 }, 1.0];
        if k == 40 {
            frame.joint_velocity[3].x = f32::NAN;
        }
        opt.step(&frame);
        steps += 1;
    }
    ON.store(false, Ordering::SeqCst);
    let n = COUNT.load(Ordering::SeqCst);
    let h = *opt.health();
    // One solve per step, a second one (relaxed) after each failed full QP.
    let solves = steps + h.qp_failures as usize;
    // Only Clarabel allocates (one timer map per solve): with the dense solver (default) that is
    // only the solves that fell back to it.
    let clarabel_solves = match opt.config().qp_solver {
        simucap_physics::QpSolver::Clarabel => solves,
        simucap_physics::QpSolver::Dense => h.dense_fallbacks as usize,
    };
    println!(
        "allocations in {steps} steps ({solves} QP solves, {clarabel_solves} by Clarabel): {n} (health {h:?})"
    );
    assert!(
        n <= clarabel_solves,
        "the physics step allocated {n} times in {steps} steps ({clarabel_solves} Clarabel solves)"
    );
}
