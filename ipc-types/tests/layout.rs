//! The wire format is fixed: a change of size, alignment or offset fails here.
use core::mem::{align_of, offset_of, size_of};
use iceoryx2::prelude::ZeroCopySend;
use rmc_ipc_types::*;

#[test]
fn joint_state_layout() {
    assert_eq!(size_of::<JointState>(), 288);
    assert_eq!(align_of::<JointState>(), 8);
    assert_eq!(offset_of!(JointState, seq), 0);
    assert_eq!(offset_of!(JointState, plant_time_ns), 8);
    assert_eq!(offset_of!(JointState, stamp_ns), 16);
    assert_eq!(offset_of!(JointState, joint_count), 24);
    assert_eq!(offset_of!(JointState, flags), 28);
    assert_eq!(offset_of!(JointState, q), 32);
    assert_eq!(offset_of!(JointState, qd), 32 + 8 * MAX_JOINTS);
}

#[test]
fn torque_command_layout() {
    assert_eq!(size_of::<TorqueCommand>(), 160);
    assert_eq!(align_of::<TorqueCommand>(), 8);
    assert_eq!(offset_of!(TorqueCommand, seq), 0);
    assert_eq!(offset_of!(TorqueCommand, state_stamp_ns), 8);
    assert_eq!(offset_of!(TorqueCommand, stamp_ns), 16);
    assert_eq!(offset_of!(TorqueCommand, joint_count), 24);
    assert_eq!(offset_of!(TorqueCommand, status), 28);
    assert_eq!(offset_of!(TorqueCommand, tau), 32);
}

#[test]
fn type_names_are_explicit_and_versioned() {
    assert_eq!(unsafe { JointState::type_name() }, "rmc::JointState.v1");
    assert_eq!(unsafe { TorqueCommand::type_name() }, "rmc::TorqueCommand.v1");
}

#[test]
fn validation() {
    let mut s = JointState { joint_count: 2, ..Default::default() };
    assert!(s.validate(2).is_ok());
    assert_eq!(s.validate(3), Err(MessageError::JointCount { expected: 3, got: 2 }));
    s.qd[1] = f64::NAN;
    assert_eq!(s.validate(2), Err(MessageError::NonFinite { field: "qd", joint: 1 }));
    s.qd[1] = 0.0;
    s.q[5] = f64::NAN; // past joint_count: ignored
    assert!(s.validate(2).is_ok());
    let mut c = TorqueCommand { joint_count: 17, ..Default::default() };
    assert!(c.validate(17).is_err(), "more than MAX_JOINTS");
    c.joint_count = 1;
    c.tau[0] = f64::INFINITY;
    assert_eq!(c.validate(1).unwrap_err().to_string(), "tau[0]: expected a finite number");
}

#[test]
fn service_names() {
    let mut buf = [0u8; SERVICE_NAME_BYTES];
    assert_eq!(service_name(&mut buf, "arm0", Channel::State), "rmc/arm0/state");
    assert_eq!(service_name(&mut buf, "arm0", Channel::Command), "rmc/arm0/command");
    assert!(validate_robot_name("arm_0-left").is_ok());
    assert!(validate_robot_name("").is_err());
    assert!(validate_robot_name("a/b").is_err());
    assert!(validate_robot_name(&"x".repeat(49)).is_err());
    assert_eq!(service_name(&mut buf, "arm0", Channel::RemoteControl), "rmc/arm0/remote-control");
    let longest = "y".repeat(MAX_ROBOT_NAME);
    assert!(service_name(&mut buf, &longest, Channel::RemoteControl).ends_with("/remote-control"));
    let long = "y".repeat(80);
    assert_eq!(service_name(&mut buf, &long, Channel::Control).len(), SERVICE_NAME_BYTES);
}

#[test]
fn status_and_control_layout() {
    assert_eq!(size_of::<DaemonStatus>(), 216);
    assert_eq!(offset_of!(DaemonStatus, boot_id), 128);
    assert_eq!(offset_of!(DaemonStatus, host), 144);
    assert_eq!(offset_of!(DaemonStatus, remote_control), 208);
    assert_eq!(offset_of!(DaemonStatus, remote_refused), 212);
    assert_eq!(offset_of!(DaemonStatus, pid), 112);
    assert_eq!(offset_of!(DaemonStatus, started_ns), 120);
    assert_eq!(offset_of!(DaemonStatus, response_ns), 40);
    assert_eq!(offset_of!(DaemonStatus, state), 88);
    assert_eq!(size_of::<ControlRequest>(), 16);
    assert_eq!(unsafe { DaemonStatus::type_name() }, "rmc::DaemonStatus.v3");
    assert_eq!(unsafe { ControlRequest::type_name() }, "rmc::ControlRequest.v1");
}
