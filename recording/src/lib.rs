//! rmc's recordings: one table of fields per record kind (name, type, unit, meaning), and
//! everything derived from it — the CSV columns, a ROS 2 message definition (`ros2msg`) whose
//! comments give each field's unit, the CDR encoding of one record, and crash-safe MCAP files
//! (the format Foxglove and the ROS 2 tooling read) that a `kill -9` leaves readable up to the
//! last finished chunk.
//!
//! A record kind is a [`Spec`]: the daemon's per-cycle record (`rmcd serve --out`) and the
//! plant's ground truth (`rmc-sim --record`) each declare one, next to their record type, and
//! both their CSV and their MCAP writers and readers go through it, so the two files cannot
//! disagree on a column.
pub mod cdr;
pub mod csv;
mod mcap_file;
pub mod truth;

pub use mcap_file::{McapRead, McapWriter, monotonic_to_unix_offset_ns, read_mcap, schema_of};

/// The type of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `uint64`.
    U64,
    /// `uint32`.
    U32,
    /// `bool` (CSV: 0 or 1).
    Bool,
    /// `float64`.
    F64,
    /// `float64[]`, one entry per joint (CSV: one column per joint, `name1..namen`).
    Joints,
}

impl Kind {
    /// The ROS 2 message type of the field.
    pub fn ros2(self) -> &'static str {
        match self {
            Kind::U64 => "uint64",
            Kind::U32 => "uint32",
            Kind::Bool => "bool",
            Kind::F64 => "float64",
            Kind::Joints => "float64[]",
        }
    }
}

/// One field of a record: its name (a ROS 2 field name, lower snake case), type, unit (SI
/// symbols; `1` for a count or a number without unit; joint vectors give the revolute unit and
/// the prismatic one, `rad|m`) and meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: &'static str,
    /// Type.
    pub kind: Kind,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

/// A borrowed value of a field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// [`Kind::U64`].
    U64(u64),
    /// [`Kind::U32`].
    U32(u32),
    /// [`Kind::Bool`].
    Bool(bool),
    /// [`Kind::F64`].
    F64(f64),
    /// [`Kind::Joints`].
    Joints(&'a [f64]),
}

impl Value<'_> {
    /// The kind of this value.
    pub fn kind(&self) -> Kind {
        match self {
            Value::U64(_) => Kind::U64,
            Value::U32(_) => Kind::U32,
            Value::Bool(_) => Kind::Bool,
            Value::F64(_) => Kind::F64,
            Value::Joints(_) => Kind::Joints,
        }
    }
}

/// An owned value of a field, as read back.
#[derive(Debug, Clone, PartialEq)]
pub enum Owned {
    /// [`Kind::U64`].
    U64(u64),
    /// [`Kind::U32`].
    U32(u32),
    /// [`Kind::Bool`].
    Bool(bool),
    /// [`Kind::F64`].
    F64(f64),
    /// [`Kind::Joints`].
    Joints(Vec<f64>),
}

impl Owned {
    /// The value as a u64 (integers and bools; 0 otherwise).
    pub fn as_u64(&self) -> u64 {
        match self {
            Owned::U64(v) => *v,
            Owned::U32(v) => *v as u64,
            Owned::Bool(b) => *b as u64,
            _ => 0,
        }
    }
    /// The value as an f64 (NaN for joint vectors).
    pub fn as_f64(&self) -> f64 {
        match self {
            Owned::F64(v) => *v,
            Owned::Joints(_) => f64::NAN,
            other => other.as_u64() as f64,
        }
    }
    /// The joint vector (empty for scalars).
    pub fn joints(&self) -> &[f64] {
        match self {
            Owned::Joints(v) => v,
            _ => &[],
        }
    }
}

/// A record kind: its ROS 2 type name (`package/msg/Name`), a one-line title, the MCAP topic
/// suffix (`/rmc/<robot>/<topic>`) and its fields, in order.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// ROS 2 type name, e.g. `rmc_msgs/msg/Cycle`.
    pub schema: &'static str,
    /// What one record is.
    pub title: &'static str,
    /// Last component of the topic.
    pub topic: &'static str,
    /// The fields, in order.
    pub fields: &'static [Field],
}

impl Spec {
    /// The MCAP topic of `robot`: `/rmc/<robot>/<topic>`.
    pub fn topic_of(&self, robot: &str) -> String {
        format!("/rmc/{robot}/{}", self.topic)
    }

    /// The ROS 2 message definition (`ros2msg` schema encoding): a comment with the title and
    /// the unit convention, then one line per field, `type name  # [unit] meaning`.
    pub fn ros2msg(&self) -> String {
        let mut s = format!("# {}\n", self.title);
        s += "# Units in brackets (SI; [1]: a count or a plain number). Joint vectors have one entry\n";
        s += "# per joint in chain order: [rad|m] is rad for a revolute joint, m for a prismatic one.\n";
        let width = self.fields.iter().map(|f| f.kind.ros2().len() + 1 + f.name.len()).max().unwrap_or(0);
        for f in self.fields {
            let decl = format!("{} {}", f.kind.ros2(), f.name);
            s += &format!("{decl:<width$}  # [{}] {}\n", f.unit, f.doc);
        }
        s
    }

    /// The units as a JSON object `{"field": "unit", …}` (for the MCAP metadata record).
    pub fn units_json(&self) -> String {
        let items: Vec<String> =
            self.fields.iter().map(|f| format!("\"{}\":\"{}\"", f.name, f.unit.replace('"', "'"))).collect();
        format!("{{{}}}", items.join(","))
    }

    /// Checks that `values` match the fields' kinds (count and type); `Err` names the first
    /// field that does not.
    pub fn check(&self, values: &[Value]) -> Result<(), String> {
        if values.len() != self.fields.len() {
            return Err(format!("{}: expected {} fields, got {}", self.schema, self.fields.len(), values.len()));
        }
        for (f, v) in self.fields.iter().zip(values) {
            if f.kind != v.kind() {
                return Err(format!("{}.{}: expected {:?}, got {:?}", self.schema, f.name, f.kind, v.kind()));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const FIELDS: [Field; 4] = [
        Field { name: "seq", kind: Kind::U64, unit: "1", doc: "sample number" },
        Field { name: "ok", kind: Kind::Bool, unit: "1", doc: "answered" },
        Field { name: "t", kind: Kind::F64, unit: "s", doc: "time" },
        Field { name: "q", kind: Kind::Joints, unit: "rad|m", doc: "positions" },
    ];
    pub(crate) const SPEC: Spec =
        Spec { schema: "rmc_msgs/msg/Test", title: "A test record", topic: "test", fields: &FIELDS };

    #[test]
    fn the_schema_names_every_field_with_its_type_and_unit() {
        let s = SPEC.ros2msg();
        for line in [
            "uint64 seq   # [1] sample number",
            "bool ok      # [1] answered",
            "float64 t    # [s] time",
            "float64[] q  # [rad|m] positions",
        ] {
            assert!(s.contains(line), "{line:?} in\n{s}");
        }
        assert!(s.starts_with("# A test record\n"));
        assert_eq!(SPEC.units_json(), r#"{"seq":"1","ok":"1","t":"s","q":"rad|m"}"#);
        assert_eq!(SPEC.topic_of("arm0"), "/rmc/arm0/test");
    }

    #[test]
    fn values_are_checked_against_the_fields() {
        let q = [1.0, 2.0];
        assert!(SPEC.check(&[Value::U64(1), Value::Bool(true), Value::F64(0.5), Value::Joints(&q)]).is_ok());
        let e = SPEC.check(&[Value::U64(1), Value::U32(1), Value::F64(0.5), Value::Joints(&q)]).unwrap_err();
        assert!(e.contains("rmc_msgs/msg/Test.ok"), "{e}");
        assert!(SPEC.check(&[Value::U64(1)]).unwrap_err().contains("expected 4 fields"));
    }
}
