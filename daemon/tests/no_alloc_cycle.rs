//! The control cycle allocates nothing: a counting allocator (per thread) around the control
//! loop's `run`, with real iceoryx2 ports, states from a plant side in this process — for a
//! blocking wait answering a plant that waits on the event (the notification sent), and for
//! the spin wait answering a plant that polls (the notification left out).
use rmc_config::{LawName, Scenario};
use rmc_ipc_types::ports::RobotServices;
use rmc_ipc_types::{JointState, MAX_JOINTS, state_flags};
use rmcd::serve::rt_loop::{ControlLoop, LoopConfig, Ports, Shared};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::sync_channel;
use std::time::Duration;

#[global_allocator]
static A: rmc_rt::alloc::CountingAlloc = rmc_rt::alloc::CountingAlloc;

#[test]
fn the_control_cycle_does_not_allocate() {
    cycle_allocations(rmc_config::WaitStrategy::Block, 0, "b");
}

#[test]
fn the_spinning_cycle_for_a_polling_plant_does_not_allocate_and_does_not_notify() {
    cycle_allocations(rmc_config::WaitStrategy::Spin, state_flags::ANSWER_POLLED, "s");
}

fn cycle_allocations(wait: rmc_config::WaitStrategy, flags: u32, tag: &str) {
    let robot = format!("alloc{tag}{}", std::process::id());
    let s = Scenario::default_scenario();
    let n = s.model.dof();
    let shared = Arc::new(Shared::default());
    let (full_tx, full_rx) = sync_channel(1);
    let (spare_tx, spare_rx) = sync_channel(1);
    spare_tx.send(Box::default()).unwrap();
    let sh = shared.clone();
    let r2 = robot.clone();
    let s2 = s.clone();
    let (ready_tx, ready_rx) = sync_channel(1);
    let h = std::thread::spawn(move || {
        let svc = RobotServices::open(&format!("rmcd-{r2}"), &r2).unwrap();
        let ports = Ports::open(&svc, svc.command_publisher(Duration::from_secs(1)).unwrap()).unwrap();
        let law = rmcd::setup::controller(&s2, LawName::Paper, 10.0).unwrap();
        let nominal = rmcd::setup::nominal_model(&s2).unwrap();
        let cfg = LoopConfig {
            trigger: rmc_config::Trigger::Event,
            wait,
            period_ns: 1_000_000,
            deadline_ns: 800_000,
            spin_ns: 50_000,
            early_ns: 0,
            warm_ns: 20_000,
            stale_ns: 2_000_000_000,
            max_misses: 1_000_000,
            certified_misses: u32::MAX,
            autostart: true,
            safe: rmc_config::SafeTorque::Damping,
            kd: rmc_dynamics::joint_vector(&[1.0; 2]),
            tau_limit: rmc_dynamics::joint_vector(&[150.0, 15.0]),
            rate: Some(rmc_dynamics::joint_vector(&[1e5; 2])),
            envelope: None,
            duration_ns: None,
            stall_after_ns: None,
            busy_fraction: 0.9,
            dedicated_core: false,
        };
        let mut lp = ControlLoop::new(cfg, law, nominal, ports, sh, full_tx, spare_rx);
        lp.warm_up();
        ready_tx.send(()).unwrap();
        let before = rmc_rt::alloc::thread_allocations();
        let counters = lp.run();
        let after = rmc_rt::alloc::thread_allocations();
        (counters, after - before)
    });
    ready_rx.recv().unwrap();
    let plant = RobotServices::open(&format!("plant-{robot}"), &robot).unwrap();
    let publisher = plant.state_publisher(Duration::from_secs(1)).unwrap();
    let notifier = plant.state_notifier().unwrap();
    let sub = plant.command_subscriber().unwrap();
    let cycles = 3000u64;
    for k in 0..cycles {
        let mut st = JointState {
            seq: k,
            flags,
            joint_count: n as u32,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            ..Default::default()
        };
        st.q[0] = 0.1 * (k as f64 * 0.01).sin();
        st.stamp_ns = rmc_rt::now_ns();
        publisher.send_copy(st).unwrap();
        notifier.notify().unwrap();
        // Wait for the answer (lockstep), so every state is a cycle.
        let t0 = std::time::Instant::now();
        loop {
            if let Ok(Some(c)) = sub.receive()
                && c.seq == k
            {
                break;
            }
            assert!(t0.elapsed() < Duration::from_secs(5), "no answer to {k}");
            std::hint::spin_loop();
        }
        // Hand the metrics back as the supervisor would.
        if let Ok(mut m) = full_rx.try_recv() {
            m.reset();
            let _ = spare_tx.try_send(m);
        }
    }
    shared.stop.store(true, Ordering::Relaxed);
    notifier.notify().unwrap();
    let (counters, allocs) = h.join().unwrap();
    assert_eq!(counters.cycles, cycles);
    assert_eq!(counters.active_cycles, cycles);
    let skipped = if flags & state_flags::ANSWER_POLLED != 0 { cycles } else { 0 };
    assert_eq!(counters.notifies_skipped, skipped, "notifications left out for a polling plant only");
    // iceoryx2's own share: `send_copy` loans a sample, and a loan allocates (an Rc, see
    // ../shared/reference/iceoryx2-0.10.md); `receive`, `notify` and the listener do not.
    let cmd_pub_side = RobotServices::open(&format!("probe-{robot}"), &format!("{robot}p")).unwrap();
    let probe = cmd_pub_side.state_publisher(Duration::from_secs(1)).unwrap();
    let _probe_sub = cmd_pub_side.state_subscriber().unwrap();
    let probe_notifier = cmd_pub_side.state_notifier().unwrap();
    let st = JointState::default();
    probe.send_copy(st).unwrap();
    let b = rmc_rt::alloc::thread_allocations();
    for _ in 0..1000 {
        probe.send_copy(st).unwrap();
    }
    let per_send = (rmc_rt::alloc::thread_allocations() - b) as f64 / 1000.0;
    let b = rmc_rt::alloc::thread_allocations();
    for _ in 0..1000 {
        probe_notifier.notify().unwrap();
        let _ = sub.receive();
    }
    let per_notify_receive = (rmc_rt::alloc::thread_allocations() - b) as f64 / 1000.0;
    let per_cycle = allocs as f64 / cycles as f64;
    eprintln!(
        "allocations per control cycle: {per_cycle:.3} (iceoryx2 send_copy: {per_send:.3} per call; notify + receive: {per_notify_receive:.3})"
    );
    assert_eq!(per_notify_receive, 0.0);
    // Everything beyond iceoryx2's loan is ours, and ours is zero (a few one-time allocations
    // of the first cycles are allowed: < 1 per 30 cycles).
    assert!(
        per_cycle - per_send < 1.0 / 30.0,
        "{per_cycle} allocations per cycle, iceoryx2's send accounts for {per_send}"
    );
}
