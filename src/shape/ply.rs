//! PLY meshes (Turk's Stanford polygon format), as Mitsuba's `ply` shape reads them:
//! ASCII or binary (little or big endian); a `vertex` element with `x y z`, optionally
//! `nx ny nz` and texture coordinates (`u v`, `s t` or `texture_u texture_v`); a `face`
//! element with a list `vertex_indices` (or `vertex_index`) of three or more vertices, fanned
//! into triangles. Other elements and properties are read and skipped.
//!
//! ```xml
//! <shape type="ply"> <string name="filename" value="bunny.ply"/> <boolean name="face_normals" value="false"/> </shape>
//! ```

use crate::geometry::TriangleMesh;
use crate::math::{Vec2, Vec3};
use std::path::Path;

/// A scalar type of the format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

/// A property: a scalar, or a list with its count type and item type.
#[derive(Clone, Debug)]
struct Property {
    name: String,
    count: Option<Scalar>,
    item: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Little,
    Big,
}

/// The header: format, elements, and where the data starts.
fn header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), String> {
    const END: &[u8] = b"end_header";
    let at = bytes.windows(END.len()).position(|w| w == END).ok_or("no 'end_header' line")?;
    // The data starts after the end of the end_header line (\n or \r\n).
    let nl = bytes[at..].iter().position(|&b| b == b'\n').ok_or("the file ends in its header")?;
    let text = std::str::from_utf8(&bytes[..at]).map_err(|_| "the header is not text")?;
    let mut lines = text.lines().map(str::trim).enumerate();
    if lines.next().map(|(_, l)| l) != Some("ply") {
        return Err("not a PLY file (no 'ply' on the first line)".into());
    }
    let (mut format, mut elements) = (None, Vec::<Element>::new());
    for (i, line) in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        let bad = |what: &str| format!("header line {}: {what}: '{line}'", i + 1);
        match words.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, "1.0"] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    _ => return Err(bad("unknown format")),
                });
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| bad("bad element count"))?;
                elements.push(Element { name: (*name).into(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("a property before any element"))?;
                let count = Scalar::parse(count).ok_or_else(|| bad("unknown type"))?;
                if matches!(count, Scalar::F32 | Scalar::F64) {
                    return Err(bad("a list's count must be an integer type"));
                }
                let item = Scalar::parse(item).ok_or_else(|| bad("unknown type"))?;
                e.properties.push(Property { name: (*name).into(), count: Some(count), item });
            }
            ["property", item, name] => {
                let e = elements.last_mut().ok_or_else(|| bad("a property before any element"))?;
                let item = Scalar::parse(item).ok_or_else(|| bad("unknown type"))?;
                e.properties.push(Property { name: (*name).into(), count: None, item });
            }
            _ => return Err(bad("cannot read this line")),
        }
    }
    Ok((format.ok_or("no 'format' line")?, elements, at + nl + 1))
}

/// Reads values one at a time from the data section.
enum Reader<'a> {
    Ascii(std::str::SplitAsciiWhitespace<'a>),
    Binary { data: &'a [u8], at: usize, big: bool },
}

impl Reader<'_> {
    fn next(&mut self, t: Scalar) -> Result<f64, String> {
        match self {
            Reader::Ascii(words) => {
                let w = words.next().ok_or("the file ends early")?;
                let v: f64 = w.parse().map_err(|_| format!("'{w}' is not a number"))?;
                if !matches!(t, Scalar::F32 | Scalar::F64) && v.fract() != 0.0 {
                    return Err(format!("'{w}' is not an integer"));
                }
                Ok(v)
            }
            Reader::Binary { data, at, big } => {
                let n = t.size();
                let b = data.get(*at..*at + n).ok_or("the file ends early")?;
                *at += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if *big {
                    a[..n].reverse();
                }
                Ok(match t {
                    Scalar::I8 => f64::from(a[0] as i8),
                    Scalar::U8 => f64::from(a[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([a[0], a[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }
}

/// Reads a PLY file into a triangle mesh.
pub fn read_ply(path: &Path) -> Result<TriangleMesh, String> {
    let bytes = crate::file::read(path)?;
    parse(&bytes)
}

/// Parses the bytes of a PLY file.
pub fn parse(bytes: &[u8]) -> Result<TriangleMesh, String> {
    let (format, elements, start) = header(bytes)?;
    let data = &bytes[start..];
    let mut r = match format {
        Format::Ascii => {
            Reader::Ascii(std::str::from_utf8(data).map_err(|_| "the ASCII data is not text")?.split_ascii_whitespace())
        }
        Format::Little => Reader::Binary { data, at: 0, big: false },
        Format::Big => Reader::Binary { data, at: 0, big: true },
    };
    let mut mesh = TriangleMesh::default();
    let mut seen_vertices = false;
    for e in &elements {
        let index =
            |names: &[&str]| e.properties.iter().position(|p| p.count.is_none() && names.contains(&p.name.as_str()));
        // Counts come from the file: reserve no more than the data could hold (each property
        // takes at least a byte), and skip an element of no properties, which holds nothing.
        let cap = e.count.min(data.len() / e.properties.len().max(1));
        if e.properties.is_empty() {
            continue;
        }
        match e.name.as_str() {
            "vertex" => {
                seen_vertices = true;
                let (x, y, z) = (index(&["x"]), index(&["y"]), index(&["z"]));
                let (Some(x), Some(y), Some(z)) = (x, y, z) else {
                    return Err("the vertex element lacks x, y or z".into());
                };
                let n = [index(&["nx"]), index(&["ny"]), index(&["nz"])];
                let n = if n.iter().all(Option::is_some) { Some(n.map(Option::unwrap)) } else { None };
                let u = index(&["u", "s", "texture_u", "texture_s"]);
                let v = index(&["v", "t", "texture_v", "texture_t"]);
                let uv = u.zip(v);
                mesh.positions.reserve(cap);
                let mut values = vec![0.0f64; e.properties.len()];
                for _ in 0..e.count {
                    for (k, p) in e.properties.iter().enumerate() {
                        values[k] = read_property(&mut r, p)?;
                    }
                    let f = |k: usize| values[k] as f32;
                    mesh.positions.push(Vec3::new(f(x), f(y), f(z)));
                    if let Some([a, b, c]) = n {
                        mesh.normals.push(Vec3::new(f(a), f(b), f(c)));
                    }
                    if let Some((a, b)) = uv {
                        mesh.uvs.push(Vec2::new(f(a), f(b)));
                    }
                }
            }
            "face" => {
                let list = e
                    .properties
                    .iter()
                    .position(|p| p.count.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"))
                    .ok_or("the face element has no list 'vertex_indices'")?;
                mesh.indices.reserve(cap);
                let mut face = Vec::new();
                for f in 0..e.count {
                    for (k, p) in e.properties.iter().enumerate() {
                        if k == list {
                            read_list(&mut r, p, &mut face)?;
                        } else {
                            read_property(&mut r, p)?;
                        }
                    }
                    if face.len() < 3 {
                        return Err(format!("face {f} has {} vertices", face.len()));
                    }
                    let index = |v: f64| {
                        if v >= 0.0 && v <= f64::from(u32::MAX) {
                            Ok(v as u32)
                        } else {
                            Err(format!("face {f} refers to vertex {v}"))
                        }
                    };
                    // A polygon (v0, v1, …, vn) as the fan (v0, vi, vi+1).
                    let v0 = index(face[0])?;
                    for w in face[1..].windows(2) {
                        mesh.indices.push([v0, index(w[0])?, index(w[1])?]);
                    }
                }
            }
            _ => {
                for _ in 0..e.count {
                    for p in &e.properties {
                        read_property(&mut r, p)?;
                    }
                }
            }
        }
    }
    if !seen_vertices {
        return Err("the file has no vertex element".into());
    }
    super::validate(&mesh)?;
    Ok(mesh)
}

/// Reads one property: a scalar's value, or a list (skipped, returning 0).
fn read_property(r: &mut Reader, p: &Property) -> Result<f64, String> {
    match p.count {
        None => r.next(p.item),
        Some(_) => {
            let mut skip = Vec::new();
            read_list(r, p, &mut skip)?;
            Ok(0.0)
        }
    }
}

/// Reads a list property into `out`.
fn read_list(r: &mut Reader, p: &Property, out: &mut Vec<f64>) -> Result<(), String> {
    let count = r.next(p.count.unwrap_or(Scalar::U8))?;
    if !(0.0..=1e6).contains(&count) {
        return Err(format!("a list of {count} items"));
    }
    out.clear();
    for _ in 0..count as usize {
        out.push(r.next(p.item)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square (a quad) and a triangle: positions, normals and UVs.
    const VERTICES: [[f32; 8]; 5] = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0],
        [1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0],
        [0.5, 0.5, 1.0, 0.0, 1.0, 0.0, 0.5, 0.5],
    ];
    const FACES: [&[u32]; 2] = [&[0, 1, 2, 3], &[0, 1, 4]];

    fn header(format: &str) -> String {
        format!(
            "ply\nformat {format} 1.0\ncomment made by a test\nelement vertex 5\nproperty float x\nproperty float y\n\
             property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\n\
             element face 2\nproperty list uchar int vertex_indices\nproperty uchar flags\nend_header\n"
        )
    }

    fn binary(big: bool) -> Vec<u8> {
        let mut out = header(if big { "binary_big_endian" } else { "binary_little_endian" }).into_bytes();
        for v in VERTICES {
            for x in v {
                out.extend(if big { x.to_be_bytes() } else { x.to_le_bytes() });
            }
        }
        for f in FACES {
            out.push(f.len() as u8);
            for &i in f {
                out.extend(if big { (i as i32).to_be_bytes() } else { (i as i32).to_le_bytes() });
            }
            out.push(7);
        }
        out
    }

    fn ascii() -> Vec<u8> {
        let mut out = header("ascii");
        for v in VERTICES {
            out += &v.map(|x| x.to_string()).join(" ");
            out += "\n";
        }
        for f in FACES {
            out += &format!("{} {} 7\n", f.len(), f.iter().map(u32::to_string).collect::<Vec<_>>().join(" "));
        }
        out.into_bytes()
    }

    #[test]
    fn ascii_and_both_binary_orders_read_the_same_mesh() {
        for (name, bytes) in [("ascii", ascii()), ("little", binary(false)), ("big", binary(true))] {
            let m = parse(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(m.positions.len(), 5, "{name}");
            assert_eq!(m.positions[4], Vec3::new(0.5, 0.5, 1.0), "{name}");
            assert_eq!(m.normals[4], Vec3::new(0.0, 1.0, 0.0), "{name}");
            assert_eq!(m.uvs[1], Vec2::new(1.0, 0.0), "{name}");
            // The quad fanned into two triangles, then the triangle.
            assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]], "{name}");
        }
    }

    #[test]
    fn bad_files_are_errors() {
        let good = ascii();
        let text = String::from_utf8(good.clone()).unwrap();
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"solid cube\n".to_vec(), "no 'end_header' line"),
            (text.replace("ply\n", "plx\n").into_bytes(), "not a PLY file"),
            (text.replace("format ascii 1.0", "format ebcdic 1.0").into_bytes(), "unknown format"),
            (text.replace("property float x", "property quad x").into_bytes(), "unknown type"),
            (text.replace("element vertex 5", "element vertex 9").into_bytes(), "ends early"),
            (text.replace("4 0 1 2 3", "4 0 1 2 9").into_bytes(), "refers to a missing vertex"),
            (text.replace("3 0 1 4", "2 0 1").into_bytes(), "face 1 has 2 vertices"),
            (text.replace("3 0 1 4", "3 0 -1 4").into_bytes(), "refers to vertex -1"),
            (text.replace("0.5 0.5 1 0 1 0", "NaN 0.5 1 0 1 0").into_bytes(), "non-finite position"),
            (text.replace("property float x\n", "").into_bytes(), "lacks x, y or z"),
            (good[..good.len() - 6].to_vec(), "ends early"),
            (binary(false)[..binary(false).len() - 3].to_vec(), "ends early"),
            // A huge element of no properties holds nothing; the vertices are still missing.
            (
                text.replace("element vertex 5", "element dummy 1000000000000000000\nelement vertex 9").into_bytes(),
                "ends early",
            ),
        ];
        for (bytes, expect) in cases {
            let e = parse(&bytes).err().unwrap_or_else(|| panic!("parsed: expected {expect:?}"));
            assert!(e.contains(expect), "{e:?} does not say {expect:?}");
        }
    }
}
