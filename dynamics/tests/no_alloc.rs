//! No algorithm allocates: a counting global allocator watches every call.
use dynamics::*;
use nalgebra::DMatrix;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn no_algorithm_allocates() {
    for name in BUILTIN_NAMES {
        let model = builtin(name).unwrap();
        let n = model.dof();
        let mut ws = Workspace::new();
        let mut m = JointMatrix::zeros();
        let mut c = JointMatrix::zeros();
        let mut y = DMatrix::zeros(n, model.parameter_count());
        let q = joint_vector(&[0.1, -0.4, 0.3, -1.5, 0.2, 1.1, 0.4][..n]);
        let qd = joint_vector(&[0.5, 0.2, -0.3, 0.1, 0.7, -0.2, 0.3][..n]);
        let qdd = joint_vector(&[1.0, -2.0, 0.5, 0.3, -0.1, 0.2, 0.9][..n]);
        let mut sink = 0.0;
        let count = allocations_during(|| {
            for _ in 0..10 {
                sink += rnea(&model, &mut ws, &q, &qd, &qdd)[0];
                sink += modified_rnea(&model, &mut ws, &q, &qd, &qdd, &qd, Gravity::On)[0];
                sink += gravity(&model, &mut ws, &q)[0];
                sink += bias(&model, &mut ws, &q, &qd)[0];
                crba(&model, &mut ws, &q, &mut m);
                coriolis_matrix(&model, &mut ws, &q, &qd, &mut c);
                sink += forward_dynamics_aba(&model, &mut ws, &q, &qd, &qdd)[0];
                sink += forward_dynamics_cholesky(&model, &mut ws, &q, &qd, &qdd)[0];
                sink += kinetic_energy(&model, &mut ws, &q, &qd) + potential_energy(&model, &mut ws, &q);
                regressor(&model, &mut ws, &q, &qd, &qd, &qdd, &mut y).unwrap();
            }
        });
        assert!(sink.is_finite());
        assert_eq!(count, 0, "{name}: {count} allocations in the dynamics calls");
    }
    // The counter itself works.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
}
