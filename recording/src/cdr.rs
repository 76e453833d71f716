//! CDR, the encoding of ROS 2 messages (OMG XCDR1, little endian, `CDR_LE`): a 4-byte
//! encapsulation header `00 01 00 00`, then each field in order, every primitive aligned to its
//! own size counted from the end of the header (u64/f64 to 8, u32 to 4, bool to 1); a sequence
//! is its length as a u32, then its elements. This is what Foxglove, `mcap cat` and rosbag2
//! decode with the `ros2msg` schema of [`crate::Spec::ros2msg`].
use crate::{Kind, Owned, Spec, Value};

/// The encapsulation header of little-endian plain CDR.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The longest joint vector a decoder accepts (a corrupt length is an error, not an allocation).
pub const MAX_SEQUENCE: usize = 1024;

fn pad(out: &mut Vec<u8>, align: usize) {
    let at = out.len() - HEADER.len();
    out.resize(out.len() + (align - at % align) % align, 0);
}

/// Encodes `values` (in the order of their fields) into `out`, which is cleared first. No
/// allocation once `out` has grown to one message's size.
pub fn encode(values: &[Value], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&HEADER);
    for v in values {
        match *v {
            Value::U64(x) => {
                pad(out, 8);
                out.extend_from_slice(&x.to_le_bytes());
            }
            Value::U32(x) => {
                pad(out, 4);
                out.extend_from_slice(&x.to_le_bytes());
            }
            Value::Bool(b) => out.push(b as u8),
            Value::F64(x) => {
                pad(out, 8);
                out.extend_from_slice(&x.to_le_bytes());
            }
            Value::Joints(xs) => {
                pad(out, 4);
                out.extend_from_slice(&(xs.len() as u32).to_le_bytes());
                if !xs.is_empty() {
                    pad(out, 8);
                }
                for x in xs {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
        }
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn align(&mut self, a: usize) {
        let rel = self.at - HEADER.len();
        self.at += (a - rel % a) % a;
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => Err(format!("{what}: the message ends at byte {}, {n} more expected", self.b.len())),
        }
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        self.align(8);
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        self.align(4);
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
}

/// Decodes one message of `spec`. `Err` names the field and what was wrong (a wrong header,
/// a message that ends early, a bool that is neither 0 nor 1, an absurd sequence length).
pub fn decode(bytes: &[u8], spec: &Spec) -> Result<Vec<Owned>, String> {
    if bytes.len() < HEADER.len() || bytes[..2] != HEADER[..2] {
        return Err(format!(
            "expected the CDR_LE encapsulation header 00 01, got {:02x?}",
            &bytes[..bytes.len().min(2)]
        ));
    }
    let mut r = Reader { b: bytes, at: HEADER.len() };
    let mut out = Vec::with_capacity(spec.fields.len());
    for f in spec.fields {
        let v = match f.kind {
            Kind::U64 => Owned::U64(r.u64(f.name)?),
            Kind::U32 => Owned::U32(r.u32(f.name)?),
            Kind::F64 => Owned::F64(f64::from_bits(r.u64(f.name)?)),
            Kind::Bool => match r.take(1, f.name)?[0] {
                0 => Owned::Bool(false),
                1 => Owned::Bool(true),
                b => return Err(format!("{}: expected a bool (0 or 1), got {b}", f.name)),
            },
            Kind::Joints => {
                let n = r.u32(f.name)? as usize;
                if n > MAX_SEQUENCE {
                    return Err(format!("{}: expected at most {MAX_SEQUENCE} joints, got {n}", f.name));
                }
                if n > 0 {
                    r.align(8);
                }
                let raw = r.take(8 * n, f.name)?;
                Owned::Joints(raw.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
            }
        };
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::SPEC;

    #[test]
    fn layout_is_xcdr1_with_alignment_from_the_header() {
        let q = [1.5, -2.0];
        let mut b = Vec::new();
        encode(&[Value::U64(7), Value::Bool(true), Value::F64(0.25), Value::Joints(&q)], &mut b);
        // header 4 | seq 8 | bool 1 | pad 7 | t 8 | len 4 | pad 4 | 2 × 8
        assert_eq!(b.len(), 4 + 8 + 1 + 7 + 8 + 4 + 4 + 16);
        assert_eq!(&b[..4], &HEADER);
        assert_eq!(&b[4..12], &7u64.to_le_bytes());
        assert_eq!(b[12], 1);
        assert_eq!(&b[20..28], &0.25f64.to_le_bytes());
        assert_eq!(&b[28..32], &2u32.to_le_bytes());
        assert_eq!(&b[36..44], &1.5f64.to_le_bytes());
        let back = decode(&b, &SPEC).unwrap();
        assert_eq!(back, vec![Owned::U64(7), Owned::Bool(true), Owned::F64(0.25), Owned::Joints(q.to_vec())]);
    }

    #[test]
    fn nan_and_extremes_round_trip_bit_for_bit() {
        let q = [f64::NAN, f64::MIN_POSITIVE, -0.0, f64::MAX];
        let mut b = Vec::new();
        encode(&[Value::U64(u64::MAX), Value::Bool(false), Value::F64(f64::INFINITY), Value::Joints(&q)], &mut b);
        let back = decode(&b, &SPEC).unwrap();
        let bits: Vec<u64> = back[3].joints().iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits, q.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        assert_eq!(back[0], Owned::U64(u64::MAX));
    }

    #[test]
    fn damaged_messages_are_errors_naming_the_field() {
        let q = [1.0];
        let mut b = Vec::new();
        encode(&[Value::U64(1), Value::Bool(true), Value::F64(0.0), Value::Joints(&q)], &mut b);
        for cut in 0..b.len() {
            assert!(decode(&b[..cut], &SPEC).is_err(), "a message cut at {cut} is an error");
        }
        let mut bad = b.clone();
        bad[12] = 2;
        assert!(decode(&bad, &SPEC).unwrap_err().starts_with("ok: expected a bool"));
        let mut long = b.clone();
        long[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&long, &SPEC).unwrap_err().starts_with("q: expected at most"));
        assert!(decode(&[1, 0, 0, 0, 0], &SPEC).unwrap_err().contains("encapsulation header"));
    }
}
