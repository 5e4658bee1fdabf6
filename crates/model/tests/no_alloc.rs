//! Kinematics on a caller-owned workspace allocate nothing per call: a
//! counting global allocator (this test binary only) proves it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DMatrix, Vector3};
use robocal_model::{joint_jacobian, parameter_jacobian, reference, tip_pose, Workspace};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged, only counting calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn kinematics_calls_do_not_allocate() {
    let model = reference::puma560();
    let mut ws = Workspace::new(&model);
    let mut jq = DMatrix::zeros(6, model.dof());
    let mut jp = DMatrix::zeros(6, model.n_params());
    let point = Vector3::new(0.05, 0.0, 0.1);
    let q = [0.1, -0.4, 0.7, 0.2, -1.1, 0.5];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut acc = 0.0;
    for _ in 0..100 {
        acc += tip_pose(&model, &q, &mut ws).translation.vector.x;
        joint_jacobian(&model, &q, &point, &mut ws, &mut jq);
        parameter_jacobian(&model, &q, &point, &mut ws, &mut jp);
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "allocations during 300 kinematics calls");
}
