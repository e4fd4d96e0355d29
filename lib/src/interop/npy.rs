//! NumPy's `.npy` format, read: the array a Python user saves with `numpy.save` (format versions
//! 1 to 3, little-endian float64 or float32, C order), as f64 values and a shape. A few lines
//! instead of a crate: the header is a Python dict literal with three keys.
//!
//! ```
//! # fn main() -> granvdf::Result {
//! use granvdf::interop::npy;
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-npy-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let p = dir.join("v.npy");
//! let v: Vec<f64> = (0..6).map(f64::from).collect();
//! std::fs::write(&p, npy::encode(&v, &[2, 3]))?;
//! let a = npy::read(&p)?;
//! assert_eq!(a.shape, [2, 3]);
//! assert_eq!(a.data[4], 4.0);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

use crate::Result;
use std::path::Path;

/// An array read from a `.npy` file: its values in C order and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    pub data: Vec<f64>,
    pub shape: Vec<usize>,
}

/// Reads a `.npy` file of little-endian float64 (`<f8`) or float32 (`<f4`) values in C order.
pub fn read(path: &Path) -> Result<NpyArray> {
    let name = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("{name}: {e}"))?;
    parse(&bytes).map_err(|e| format!("{name}: {e}").into())
}

/// The array of the bytes of a `.npy` file (see [`read`]).
pub fn parse(bytes: &[u8]) -> std::result::Result<NpyArray, String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not a NumPy .npy file (no \\x93NUMPY magic): save it with numpy.save".into());
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!(".npy format version {v} is not one of 1, 2, 3")),
    };
    let header = bytes
        .get(start..start + len)
        .ok_or("the .npy header runs past the end of the file")?;
    let header = std::str::from_utf8(header).map_err(|_| "the .npy header is not text")?;
    let descr = value_of(header, "descr")
        .and_then(|v| {
            let q = v.chars().next().filter(|&c| c == '\'' || c == '"')?;
            v[1..].split(q).next()
        })
        .ok_or("the .npy header has no 'descr' string")?;
    let width = match descr {
        "<f8" | "=f8" => 8,
        "<f4" | "=f4" => 4,
        d => {
            return Err(format!(
                "dtype {d} is not read: save the array as float64 (v.astype('<f8'))"
            ))
        }
    };
    if value_of(header, "fortran_order").is_some_and(|f| f.starts_with("True")) {
        return Err("the array is in Fortran order: save numpy.ascontiguousarray(v)".into());
    }
    let shape_text = value_of(header, "shape").ok_or("the .npy header has no 'shape'")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| format!("shape {shape_text} is not a tuple"))?;
    let shape = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|_| format!("shape ({inner}) is not a tuple of whole numbers"))?;
    let n: usize = shape.iter().product();
    let body = &bytes[start + len..];
    if body.len() != n * width {
        return Err(format!(
            "shape {shape:?} of {descr} needs {} bytes of data, the file holds {}",
            n * width,
            body.len()
        ));
    }
    let data = if width == 8 {
        body.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect()
    } else {
        body.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")) as f64)
            .collect()
    };
    Ok(NpyArray { data, shape })
}

/// The bytes of a `.npy` file (format 1.0, little-endian float64, C order) holding `data` in
/// `shape`: what `numpy.load` reads, and what [`parse`] reads back.
pub fn encode(data: &[f64], shape: &[usize]) -> Vec<u8> {
    encode_as(
        "<f8",
        shape,
        &data
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<_>>(),
    )
}

/// A format 1.0 file of dtype `descr` whose body is `body`; the header padded to 64 bytes.
fn encode_as(descr: &str, shape: &[usize], body: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
    let tuple = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {tuple}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    b.extend_from_slice(h.as_bytes());
    b.extend_from_slice(body);
    b
}

/// The text after `'key':` in a header dict, up to the next key.
fn value_of<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))?;
    let rest = header[at + key.len() + 2..]
        .trim_start()
        .strip_prefix(':')?;
    Some(rest.trim_start())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float64_and_float32_arrays_of_any_rank_are_read_in_c_order() {
        let body: Vec<u8> = (0..24)
            .flat_map(|k| (k as f64 * 0.5).to_le_bytes())
            .collect();
        let a = parse(&encode_as("<f8", &[2, 3, 4], &body)).unwrap();
        assert_eq!(a.shape, [2, 3, 4]);
        assert_eq!(a.data[23], 11.5);
        let body: Vec<u8> = (0..5).flat_map(|k| (k as f32).to_le_bytes()).collect();
        let a = parse(&encode_as("<f4", &[5], &body)).unwrap();
        assert_eq!((a.shape, a.data), (vec![5], vec![0.0, 1.0, 2.0, 3.0, 4.0]));
    }

    #[test]
    fn other_dtypes_fortran_order_and_short_data_are_refused_with_the_fix() {
        let e = parse(&encode_as("<i8", &[2], &[0; 16])).unwrap_err();
        assert!(e.contains("<i8") && e.contains("astype"), "{e}");
        let mut f = encode(&[0.0; 2], &[2]);
        let at = f.windows(5).position(|w| w == b"False").unwrap();
        f[at..at + 5].copy_from_slice(b"True ");
        let e = parse(&f).unwrap_err();
        assert!(e.contains("Fortran"), "{e}");
        let e = parse(&encode_as("<f8", &[3], &[0; 16])).unwrap_err();
        assert!(e.contains("24 bytes") && e.contains("16"), "{e}");
        assert!(parse(b"PK\x03\x04 a zip")
            .unwrap_err()
            .contains("numpy.save"));
    }
}
