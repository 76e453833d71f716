//! The CSV form of a [`Spec`]'s records: one column per scalar field, `name1..namen` for a
//! joint vector of n joints; integers in decimal, bools as 0/1, floats in Rust's shortest
//! round-trip form (`{:?}`: `0.1`, `NaN`, `inf`), so a value reads back bit for bit.
use crate::{Kind, Owned, Spec, Value};
use std::fmt::Write as _;

/// The column names for `n` joints.
pub fn columns(spec: &Spec, n: usize) -> Vec<String> {
    let mut c = Vec::new();
    for f in spec.fields {
        match f.kind {
            Kind::Joints => c.extend((1..=n).map(|i| format!("{}{i}", f.name))),
            _ => c.push(f.name.to_string()),
        }
    }
    c
}

/// The header line (no newline) for `n` joints.
pub fn header(spec: &Spec, n: usize) -> String {
    columns(spec, n).join(",")
}

/// Appends `values` as comma-separated CSV fields (no trailing comma or newline).
pub fn write_values(values: &[Value], out: &mut String) {
    let mut first = true;
    let mut sep = |out: &mut String| {
        if !std::mem::replace(&mut first, false) {
            out.push(',');
        }
    };
    for v in values {
        match *v {
            Value::U64(x) => {
                sep(out);
                let _ = write!(out, "{x}");
            }
            Value::U32(x) => {
                sep(out);
                let _ = write!(out, "{x}");
            }
            Value::Bool(b) => {
                sep(out);
                out.push(if b { '1' } else { '0' });
            }
            Value::F64(x) => {
                sep(out);
                let _ = write!(out, "{x:?}");
            }
            Value::Joints(xs) => {
                for x in xs {
                    sep(out);
                    let _ = write!(out, "{x:?}");
                }
            }
        }
    }
}

/// Parses the fields of one CSV line of `spec` with `n` joints; `cols` are the column names
/// (for errors, which name the column and the text found).
pub fn parse_values<'a>(spec: &Spec, fields: &[&'a str], cols: &[&'a str], n: usize) -> Result<Vec<Owned>, String> {
    let mut i = 0;
    let mut next = |what: &'static str| -> Result<(&'a str, &'a str), String> {
        let f = fields.get(i).ok_or_else(|| format!("expected a value for {what}, the line ends"))?;
        let c = cols.get(i).copied().unwrap_or(what);
        i += 1;
        Ok((f, c))
    };
    let int =
        |(f, c): (&str, &str)| f.parse::<u64>().map_err(|_| format!("column {c}: expected an integer, got {f:?}"));
    let num = |(f, c): (&str, &str)| f.parse::<f64>().map_err(|_| format!("column {c}: expected a number, got {f:?}"));
    let mut out = Vec::with_capacity(spec.fields.len());
    for fd in spec.fields {
        out.push(match fd.kind {
            Kind::U64 => Owned::U64(int(next(fd.name)?)?),
            Kind::U32 => {
                let (f, c) = next(fd.name)?;
                Owned::U32(f.parse::<u32>().map_err(|_| format!("column {c}: expected an integer (u32), got {f:?}"))?)
            }
            Kind::Bool => match next(fd.name)? {
                ("0", _) => Owned::Bool(false),
                ("1", _) => Owned::Bool(true),
                (f, c) => return Err(format!("column {c}: expected 0 or 1, got {f:?}")),
            },
            Kind::F64 => Owned::F64(num(next(fd.name)?)?),
            Kind::Joints => {
                let mut v = Vec::with_capacity(n);
                for _ in 0..n {
                    v.push(num(next(fd.name)?)?);
                }
                Owned::Joints(v)
            }
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::SPEC;

    #[test]
    fn lines_round_trip() {
        let q = [0.1, f64::NAN];
        let mut s = String::new();
        write_values(&[Value::U64(3), Value::Bool(true), Value::F64(-1e-300), Value::Joints(&q)], &mut s);
        assert_eq!(s, "3,1,-1e-300,0.1,NaN");
        assert_eq!(header(&SPEC, 2), "seq,ok,t,q1,q2");
        let cols = columns(&SPEC, 2);
        let cols: Vec<&str> = cols.iter().map(|c| c.as_str()).collect();
        let f: Vec<&str> = s.split(',').collect();
        let v = parse_values(&SPEC, &f, &cols, 2).unwrap();
        assert_eq!(v[2], Owned::F64(-1e-300));
        assert!(v[3].joints()[1].is_nan());
        let e = parse_values(&SPEC, &["3", "2", "0", "0", "0"], &cols, 2).unwrap_err();
        assert_eq!(e, "column ok: expected 0 or 1, got \"2\"");
        let e = parse_values(&SPEC, &["3", "1", "0", "x", "0"], &cols, 2).unwrap_err();
        assert_eq!(e, "column q1: expected a number, got \"x\"");
        assert!(parse_values(&SPEC, &["3", "1"], &cols, 2).unwrap_err().contains("line ends"));
    }
}
