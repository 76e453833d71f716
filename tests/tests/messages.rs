//! Hostile states sent to a real `rmcd serve` by a hand-made plant in this process: duplicates,
//! replays, seq jumps, absurd magnitudes, wrong joint counts, NaN/Inf. Each is handled as
//! specified and counted; no torque that leaves the daemon is ever non-finite.
use ipc_types::ports::RobotServices;
use ipc_types::{JointState, MAX_JOINTS, TorqueCommand, command_status};
use rmc_tests::{Guard, bin, json_of, unique_robot};
use std::process::Command;
use std::time::{Duration, Instant};

struct Plant {
    services: RobotServices,
    publisher: ipc_types::ports::StatePublisher,
    notifier: iceoryx2::port::notifier::Notifier<ipc_types::ports::Ipc>,
    sub: ipc_types::ports::CommandSubscriber,
}

impl Plant {
    fn send(&self, seq: u64, joints: u32, q: [f64; 2], qd: [f64; 2]) {
        let mut s = JointState {
            seq,
            plant_time_ns: seq * 1_000_000,
            stamp_ns: rt::now_ns(),
            joint_count: joints,
            flags: 0,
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
    ipc_types::ports::quiet_iceoryx_logs();
    let services = RobotServices::open(&format!("msgtest-{}", std::process::id()), &robot).unwrap();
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
    let mut finite = true;
    let mut check = |c: &TorqueCommand| finite &= c.tau.iter().all(|x| x.is_finite());
    for k in 0..50 {
        plant.send(k, 2, [0.001 * k as f64, 0.0], [0.0, 0.0]);
        let (a, all) = plant.answer(k, Duration::from_secs(2));
        all.iter().for_each(&mut check);
        assert!(a.is_some(), "seq {k} answered");
    }
    // A duplicate of 49 and a replay of 40: no answer.
    plant.send(49, 2, [0.0, 0.0], [0.0, 0.0]);
    let (_, all) = plant.answer(u64::MAX, Duration::from_millis(100));
    assert!(all.is_empty(), "a duplicate is not answered again: {:?}", all.iter().map(|c| c.seq).collect::<Vec<_>>());
    plant.send(40, 2, [0.0, 0.0], [0.0, 0.0]);
    let (_, all) = plant.answer(u64::MAX, Duration::from_millis(100));
    assert!(all.is_empty(), "a replay is not answered");
    // A jump of ten: answered, counted.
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
    plant.send(62, 3, [0.0, 0.0], [0.0, 0.0]);
    plant.answer(62, Duration::from_secs(2)).1.iter().for_each(&mut check);
    plant.send(63, 2, [f64::NAN, 0.0], [0.0, 0.0]);
    plant.answer(63, Duration::from_secs(2)).1.iter().for_each(&mut check);
    plant.send(64, 2, [0.0, 0.0], [f64::INFINITY, 0.0]);
    let (a, all) = plant.answer(64, Duration::from_secs(2));
    all.iter().for_each(&mut check);
    assert!(a.is_some());
    assert!(finite, "every torque sent was finite");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_eq!(ds["duplicate_states"], 1, "{ds}");
    assert_eq!(ds["replayed_states"], 1, "{ds}");
    assert_eq!(ds["seq_gaps"], 10, "{ds}");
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
    assert_eq!(ds["cycles"], 55, "50 + the jump + the absurd + 3 invalid: {ds}");
}
