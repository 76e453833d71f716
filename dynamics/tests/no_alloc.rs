//! No algorithm allocates: a counting global allocator watches every call.
use nalgebra::DMatrix;
use rmc_dynamics::*;
#[global_allocator]
static GLOBAL: rmc_rt::alloc::CountingAlloc = rmc_rt::alloc::CountingAlloc;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = rmc_rt::alloc::thread_allocations();
    f();
    (rmc_rt::alloc::thread_allocations() - before) as usize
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
                crba_portable(&model, &mut ws, &q, &mut m);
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
