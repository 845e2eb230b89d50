//! No algorithm allocates after `Data::new` (Pinocchio / MuJoCo practice): a counting global
//! allocator around the calls.
#![allow(clippy::unwrap_used)] // tests may unwrap (developers' guide)
#![allow(unsafe_code)] // reason: a GlobalAlloc impl is unsafe by definition; it only forwards to System.
mod common;

use common::Rng;
use glam::DVec3;
use simucap_body::Body;
use simucap_dynamics::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn algorithms_do_not_allocate() {
    let model = Model::from_body(&Body::default());
    let mut data = Data::new(&model);
    let mut rng = Rng(3);
    let (q, v, a) = (rng.q(), rng.v(1.0), rng.v(1.0));
    let mut j6 = [[0.0; NV]; 6];
    let mut j3 = [[0.0; NV]; 3];
    let (mut q1, mut dv) = ([0.0; NQ], [0.0; NV]);
    // Only this thread's calls run between the two reads (the test harness is idle meanwhile:
    // this file holds one test).
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..3 {
        rnea(&model, &mut data, &q, &v, &a);
        nonlinear_effects(&model, &mut data, &q, &v);
        crba(&model, &mut data, &q);
        let tau = data.tau;
        aba(&model, &mut data, &q, &v, &tau);
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_v(&model, &mut data, &q, &v);
        forward_kinematics_va(&model, &mut data, &q, &v, &a);
        frame_jacobian(
            &model,
            &data,
            Joint::LFoot,
            DVec3::new(0.1, 0.0, 0.1),
            &mut j6,
        );
        point_jacobian(&model, &data, Joint::RFoot, DVec3::ZERO, &mut j3);
        frame_classical_acceleration(&data, Joint::LFoot, DVec3::ZERO);
        jacobian_center_of_mass(&model, &mut data, &mut j3);
        compute_all_terms(&model, &mut data, &q, &v);
        integrate(&q, &v, &mut q1);
        difference(&q, &q1, &mut dv);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert_eq!(
        after - before,
        0,
        "{} allocations in the algorithms",
        after - before
    );
    // The counter works: a Vec allocates.
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCS.load(Ordering::SeqCst) > after, "{}", v.len());
}
