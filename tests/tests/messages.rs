//! Hostile states sent to a real `rmcd serve` by a hand-made plant in this process: duplicates,
//! replays, seq jumps, absurd magnitudes, wrong joint counts, NaN/Inf. Each is handled as
//! specified and counted; no torque that leaves the daemon is ever non-finite.
use rmc_ipc_types::ports::RobotServices;
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, command_status};
use rmc_tests::{Guard, bin, json_of, scenario_with, unique_robot};
use std::process::Command;
use std::time::{Duration, Instant};

struct Plant {
    services: RobotServices,
    publisher: rmc_ipc_types::ports::StatePublisher,
    notifier: iceoryx2::port::notifier::Notifier<rmc_ipc_types::ports::Ipc>,
    sub: rmc_ipc_types::ports::CommandSubscriber,
}

impl Plant {
    /// Opens the plant side of `robot` and waits for the daemon's command publisher.
    fn open(robot: &str) -> Plant {
        rmc_ipc_types::ports::quiet_iceoryx_logs();
        let services = RobotServices::open(&format!("msgtest-{}-{robot}", std::process::id()), robot).unwrap();
        let plant = Plant {
            publisher: services.state_publisher(Duration::from_secs(2)).unwrap(),
            notifier: services.state_notifier().unwrap(),
            sub: services.command_subscriber().unwrap(),
            services,
        };
        let t = Instant::now();
        while plant.services.command_publishers() == 0 {
            assert!(t.elapsed() < Duration::from_secs(60), "the daemon never opened its command publisher");
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(100));
        plant
    }
    fn send(&self, seq: u64, joints: u32, q: [f64; 2], qd: [f64; 2]) {
        self.send_raw(seq, rmc_rt::now_ns(), 0, joints, q, qd);
    }
    fn send_raw(&self, seq: u64, stamp_ns: u64, flags: u32, joints: u32, q: [f64; 2], qd: [f64; 2]) {
        let mut s = JointState {
            seq,
            plant_time_ns: seq.wrapping_mul(1_000_000),
            stamp_ns,
            joint_count: joints,
            flags,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
        };
        s.q[..2].copy_from_slice(&q);
        s.qd[..2].copy_from_slice(&qd);
        self.publisher.send_copy(s).unwrap();
        self.notifier.notify().unwrap();
    }
    /// The answer to `seq` within `limit`, if any (other answers are returned too, for checks).
    fn answer(&self, seq: u64, limit: Duration) -> (Option<TorqueCommand>, Vec<TorqueCommand>) {
        let t = Instant::now();
        let mut all = Vec::new();
        while t.elapsed() < limit {
            while let Ok(Some(c)) = self.sub.receive() {
                all.push(*c);
            }
            if let Some(c) = all.iter().find(|c| c.seq == seq) {
                return (Some(*c), all);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        (None, all)
    }
}

#[test]
fn hostile_states_are_handled_and_counted() {
    let robot = unique_robot("msg");
    let mut d = Command::new(bin("rmcd"));
    d.args(["serve", "--robot", &robot, "--json", "--quiet", "--priority", "0"]);
    let d = Guard::spawn(&mut d);
    let plant = Plant::open(&robot);
    let mut finite = true;
    let mut check = |c: &TorqueCommand| finite &= c.tau.iter().all(|x| x.is_finite());
    for k in 0..50 {
        plant.send(k, 2, [0.001 * k as f64, 0.0], [0.0, 0.0]);
        let (a, all) = plant.answer(k, Duration::from_secs(2));
        all.iter().for_each(&mut check);
        assert!(a.is_some(), "seq {k} answered");
    }
    // Each kind of ignored state, then a valid one (a plant that sends nothing answerable for
    // longer than the stale limit is as stale as a silent one): a duplicate of 49, a replay of
    // 40, stamps from the future (they would hide every miss and blind stale detection), flag
    // bits the protocol does not have. None is answered; each is counted.
    let ignored: [(u64, u64, u32, &str); 5] = [
        (49, 0, 0, "a duplicate"),
        (40, 0, 0, "a replay"),
        (50, 3_000_000_000, 0, "a stamp 3 s ahead"),
        (50, u64::MAX, 0, "a stamp at u64::MAX"),
        (50, 0, 1 << 20, "an unknown flag bit"),
    ];
    for (next, (seq, ahead, flags, what)) in (50u64..).zip(ignored) {
        let stamp = if ahead == u64::MAX { u64::MAX } else { rmc_rt::now_ns() + ahead };
        plant.send_raw(seq, stamp, flags, 2, [0.0, 0.0], [0.0, 0.0]);
        let (_, all) = plant.answer(u64::MAX, Duration::from_millis(100));
        assert!(all.is_empty(), "{what} is not answered: {:?}", all.iter().map(|c| c.seq).collect::<Vec<_>>());
        plant.send(next, 2, [0.0, 0.0], [0.0, 0.0]);
        assert!(plant.answer(next, Duration::from_secs(2)).0.is_some(), "seq {next} after {what}");
    }
    // A jump of five (55 → 60): answered, counted.
    plant.send(60, 2, [0.0, 0.0], [0.0, 0.0]);
    let (a, all) = plant.answer(60, Duration::from_secs(2));
    all.iter().for_each(&mut check);
    assert_eq!(a.unwrap().status & command_status::ACTIVE, command_status::ACTIVE);
    // Absurd but finite magnitudes: the law's torque overflows; the daemon faults and sends a
    // finite safe torque.
    plant.send(61, 2, [1e300, -1e300], [1e300, 0.0]);
    let (a, all) = plant.answer(61, Duration::from_secs(2));
    all.iter().for_each(&mut check);
    let a = a.expect("answered");
    assert_ne!(a.status & command_status::FAULT, 0, "status {:#x}", a.status);
    // Wrong joint count, then NaN and Inf: answered with the safe torque, counted as invalid.
    for (seq, joints, q, qd) in [
        (62, 3, [0.0, 0.0], [0.0, 0.0]),
        (63, 2, [f64::NAN, 0.0], [0.0, 0.0]),
        (64, 2, [0.0, 0.0], [f64::INFINITY, 0.0]),
    ] {
        plant.send(seq, joints, q, qd);
        let (a, all) = plant.answer(seq, Duration::from_secs(2));
        all.iter().for_each(&mut check);
        let a = a.unwrap_or_else(|| panic!("seq {seq} answered"));
        assert_eq!(
            a.status & (command_status::SAFE | command_status::FAULT),
            command_status::SAFE | command_status::FAULT
        );
    }
    // The largest seq, then a resend of it, then seq 0: no overflow; u64::MAX is answered, its
    // resend too; 0 after it starts a new count.
    for (seq, flags) in [(u64::MAX, 0), (u64::MAX, rmc_ipc_types::state_flags::RESEND), (0, 0)] {
        plant.send_raw(seq, rmc_rt::now_ns(), flags, 2, [0.0, 0.0], [0.0, 0.0]);
        let (a, all) = plant.answer(seq, Duration::from_secs(2));
        all.iter().for_each(&mut check);
        assert!(a.is_some(), "seq {seq:#x} (flags {flags}) answered");
    }
    assert!(finite, "every torque sent was finite");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_eq!(ds["duplicate_states"], 1, "{ds}");
    assert_eq!(ds["replayed_states"], 1, "{ds}");
    assert_eq!(ds["future_stamp_states"], 2, "{ds}");
    assert_eq!(ds["unknown_flag_states"], 1, "{ds}");
    assert_eq!(ds["seq_gaps"], 5 + (u64::MAX - 64 - 1), "{ds}");
    assert_eq!(ds["new_runs"], 1, "seq 0 after u64::MAX: {ds}");
    assert_eq!(ds["invalid_states"], 3, "{ds}");
    assert_eq!(ds["faults"], 1, "{ds}");
    // The certified envelope catches the absurd state first; without a certificate the
    // non-finite torque would. Either way: a fault, and a finite safe torque.
    let cause = ds["fault_cause"].as_str().unwrap();
    assert!(
        cause.starts_with("tracking error left the certified envelope")
            || cause.starts_with("the law's torque was not finite"),
        "{ds}"
    );
    assert_eq!(
        ds["cycles"], 63,
        "50 + 5 between the ignored + the jump + the absurd + 3 invalid + u64::MAX twice + 0: {ds}"
    );
}

/// The Kelly arm with joint limits (±1 rad, 2 rad/s), as a model file of its own.
fn limited_scenario() -> std::path::PathBuf {
    let model = include_str!("../../dynamics/models/kelly-2link.toml").replace(
        "axis = [0.0, 1.0, 0.0]\n",
        "axis = [0.0, 1.0, 0.0]\nlimits = { lower = -1.0, upper = 1.0, velocity = 2.0, effort = 150.0 }\n",
    );
    assert_eq!(model.matches("limits =").count(), 2);
    let dir = std::env::temp_dir().join(format!("rmc-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("kelly-limited.toml");
    std::fs::write(&path, model).unwrap();
    scenario_with(
        "limits",
        &[(r#"builtin = "kelly-2link""#, &format!("model = {:?}", path.to_str().unwrap())), rmc_tests::NO_MISS_FAULT],
    )
}

#[test]
fn joint_limits_fault_and_reset_clears_them() {
    let robot = unique_robot("limits");
    let cfg = limited_scenario();
    let mut d = Command::new(bin("rmcd"));
    d.args(["serve", "--robot", &robot, "--json", "--quiet", "--priority", "0", "--config"]).arg(&cfg);
    let d = Guard::spawn(&mut d);
    let plant = Plant::open(&robot);
    let mut seq = 0u64;
    // Sends states until the answer has `status`; the answer.
    let mut until = |q: [f64; 2], qd: [f64; 2], status: u32| -> TorqueCommand {
        let t = Instant::now();
        loop {
            plant.send(seq, 2, q, qd);
            let (a, _) = plant.answer(seq, Duration::from_secs(2));
            seq += 1;
            if let Some(a) = a.filter(|a| a.status & status == status) {
                return a;
            }
            assert!(t.elapsed() < Duration::from_secs(30), "no answer with status {status:#x}");
            std::thread::sleep(Duration::from_millis(1));
        }
    };
    until([0.0, 0.0], [0.0, 0.0], command_status::ACTIVE);
    // 1.2 rad is past the 1 rad limit (and its 0.05 rad margin): a position-limit fault.
    let a = until([1.2, 0.0], [0.0, 0.0], command_status::FAULT);
    assert!(a.tau.iter().all(|x| x.is_finite()));
    let st = rmc_tests::status(&robot).expect("status");
    assert_eq!(st["fault_cause"], "joint position limit exceeded", "{st}");
    // Only `rmcd ctl reset` clears it; requests are served while states flow.
    let reset = |plant_seq: &mut dyn FnMut() -> TorqueCommand| {
        let ctl = Guard::spawn(Command::new(bin("rmcd")).args(["ctl", "reset", "--robot", &robot]));
        let c = std::thread::spawn(move || ctl.wait(Duration::from_secs(30)));
        while !c.is_finished() {
            plant_seq();
        }
        let out = c.join().unwrap();
        assert!(out.status.success(), "reset: {}", String::from_utf8_lossy(&out.stderr));
    };
    reset(&mut || until([0.0, 0.0], [0.0, 0.0], command_status::SAFE));
    let act = Guard::spawn(Command::new(bin("rmcd")).args(["ctl", "activate", "--robot", &robot]));
    let c = std::thread::spawn(move || act.wait(Duration::from_secs(30)));
    while !c.is_finished() {
        until([0.0, 0.0], [0.0, 0.0], 0);
    }
    assert!(c.join().unwrap().status.success());
    until([0.0, 0.0], [0.0, 0.0], command_status::ACTIVE);
    // 4 rad/s is past 1.5 × the 2 rad/s limit: a velocity-limit fault.
    until([0.0, 0.0], [4.0, 0.0], command_status::FAULT);
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_eq!(ds["faults"], 2, "{ds}");
    assert_eq!(ds["fault_cause"], "joint velocity limit exceeded", "{ds}");
}
