//! The plant's ground truth, one record per period (`rmc-sim --record DIR`: `truth.csv` and
//! `truth.mcap`): the one definition of its fields and units, which the writer (`rmc-sim`) and
//! the readers (`rmcd export`, the tests) share from here, the recording format crate.
use crate::{Field, Kind, Spec};

/// The file names in a `--record` folder.
pub const CSV_FILE: &str = "truth.csv";
/// The MCAP file.
pub const MCAP_FILE: &str = "truth.mcap";

/// The fields of one period, in file order.
pub const FIELDS: [Field; 6] = [
    Field { name: "t_s", kind: Kind::F64, unit: "s", doc: "plant time at the start of the period" },
    Field { name: "seq", kind: Kind::U64, unit: "1", doc: "sample number k of the state published at its start" },
    Field {
        name: "answered",
        kind: Kind::Bool,
        unit: "1",
        doc: "a valid torque answering k arrived before the deadline",
    },
    Field {
        name: "q",
        kind: Kind::Joints,
        unit: "rad|m",
        doc: "true joint positions at its start (before sensor noise)",
    },
    Field { name: "qd", kind: Kind::Joints, unit: "rad/s|m/s", doc: "true joint velocities at its start" },
    Field {
        name: "tau",
        kind: Kind::Joints,
        unit: "N*m|N",
        doc: "torque (force) sent in the period, after the plant's limits and miss policy (with an actuation delay or --torque-at-arrival it acts from its time on)",
    },
];

/// The record kind of `truth.mcap`: one message per period on `/rmc/<robot>/truth`.
pub const SPEC: Spec = Spec {
    schema: "rmc_msgs/msg/Truth",
    title: "One period of the simulated plant (rmc-sim): the true state and the torque it applied.",
    topic: "truth",
    fields: &FIELDS,
};
