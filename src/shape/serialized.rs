//! Mitsuba's `.serialized` meshes (`serialized` shape): a file of one or more zlib-compressed
//! triangle meshes, each after a 4-byte header (magic 0x041C, version 3 or 4), with a table of
//! their offsets at the end of the file (u32 offsets in version 3, u64 in version 4, then the
//! u32 mesh count). A mesh holds: u32 flags, its name (version 4, null-terminated), u64 vertex
//! and triangle counts, positions, then normals, texture coordinates and colours as the flags
//! say, in single or double precision, and u32 vertex indices. Little endian throughout.
//!
//! ```xml
//! <shape type="serialized"> <string name="filename" value="scene.serialized"/> <integer name="shape_index" value="1"/> </shape>
//! ```

use crate::geometry::TriangleMesh;
use crate::math::{Vec2, Vec3};
use flate2::read::ZlibDecoder;
use std::io::Read;
use std::path::Path;

const MAGIC: u16 = 0x041C;
const HAS_NORMALS: u32 = 0x0001;
const HAS_TEXCOORDS: u32 = 0x0002;
const HAS_COLORS: u32 = 0x0008;
const FACE_NORMALS: u32 = 0x0010;
const DOUBLE_PRECISION: u32 = 0x2000;

/// A mesh read from the file, and whether its flags ask for face normals.
pub struct Serialized {
    /// The triangles.
    pub mesh: TriangleMesh,
    /// The file asks for face normals (as `face_normals` = true would).
    pub face_normals: bool,
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Reads mesh `index` of a `.serialized` file.
pub fn read_serialized(path: &Path, index: usize) -> Result<Serialized, String> {
    let bytes = crate::file::read(path)?;
    parse(&bytes, index)
}

/// Parses mesh `index` of the bytes of a `.serialized` file.
pub fn parse(bytes: &[u8], index: usize) -> Result<Serialized, String> {
    let header = |at: usize| -> Result<u16, String> {
        if u16_at(bytes, at) != Some(MAGIC) {
            return Err("not a Mitsuba .serialized file (no 0x041C header)".into());
        }
        match u16_at(bytes, at + 2) {
            Some(v @ (3 | 4)) => Ok(v),
            v => Err(format!("unknown .serialized version {v:?} (3 and 4 are read)")),
        }
    };
    let version = header(0)?;
    let offset = if index == 0 {
        0
    } else {
        let n = bytes.len();
        let count = n.checked_sub(4).and_then(|at| u32_at(bytes, at)).ok_or("the file is too short")? as usize;
        if index >= count {
            return Err(format!("shape_index {index} is out of range: the file holds {count} meshes"));
        }
        // The table of offsets ends just before the count.
        let entry = if version == 4 { 8 } else { 4 };
        let at = n.checked_sub(4 + entry * (count - index)).ok_or("the table of meshes is cut short")?;
        let offset =
            if version == 4 { u64_at(bytes, at).map(|o| o as usize) } else { u32_at(bytes, at).map(|o| o as usize) };
        let offset = offset.ok_or("the table of meshes is cut short")?;
        header(offset)?;
        offset
    };
    let compressed = bytes.get(offset + 4..).ok_or("the mesh lies past the end of the file")?;
    // zlib expands at most ~1032-fold: decompress no more than that, whatever the counts say.
    let limit = (compressed.len() as u64).saturating_mul(1100);
    let mut data = Vec::new();
    ZlibDecoder::new(compressed)
        .take(limit)
        .read_to_end(&mut data)
        .map_err(|e| format!("mesh {index}: the compressed data is broken: {e}"))?;
    mesh(&data, version, index)
}

/// The mesh from its decompressed data.
fn mesh(data: &[u8], version: u16, index: usize) -> Result<Serialized, String> {
    let short = || format!("mesh {index}: the data ends early");
    let flags = u32_at(data, 0).ok_or_else(short)?;
    let mut at = 4;
    if version == 4 {
        // The name, null-terminated.
        at += data[at..].iter().position(|&b| b == 0).ok_or_else(short)? + 1;
    }
    let vertices = u64_at(data, at).ok_or_else(short)?;
    let triangles = u64_at(data, at + 8).ok_or_else(short)?;
    at += 16;
    if vertices > u64::from(u32::MAX) {
        return Err(format!("mesh {index} has {vertices} vertices, more than foton indexes"));
    }
    let (nv, nt) = (vertices as usize, usize::try_from(triangles).map_err(|_| short())?);
    let size = if flags & DOUBLE_PRECISION != 0 { 8 } else { 4 };
    // Every array must fit in what was decompressed before anything is allocated for it.
    let mut need = nv.checked_mul(3 * size);
    for (flag, dim) in [(HAS_NORMALS, 3), (HAS_TEXCOORDS, 2), (HAS_COLORS, 3)] {
        if flags & flag != 0 {
            need = need.and_then(|n| n.checked_add(nv.checked_mul(dim * size)?));
        }
    }
    let need = need.and_then(|n| n.checked_add(nt.checked_mul(12)?)).ok_or_else(short)?;
    if data.len() < at + need {
        return Err(short());
    }
    let mut floats = |count: usize| -> Vec<f32> {
        let out = (0..count)
            .map(|i| {
                let p = at + i * size;
                if size == 8 {
                    f64::from_le_bytes(data[p..p + 8].try_into().unwrap_or_default()) as f32
                } else {
                    f32::from_le_bytes(data[p..p + 4].try_into().unwrap_or_default())
                }
            })
            .collect();
        at += count * size;
        out
    };
    let positions = floats(3 * nv).chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
    let mut mesh = TriangleMesh { positions, ..TriangleMesh::default() };
    if flags & HAS_NORMALS != 0 {
        mesh.normals = floats(3 * nv).chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])).collect();
    }
    if flags & HAS_TEXCOORDS != 0 {
        mesh.uvs = floats(2 * nv).chunks_exact(2).map(|t| Vec2::new(t[0], t[1])).collect();
    }
    if flags & HAS_COLORS != 0 {
        floats(3 * nv);
    }
    mesh.indices =
        (0..nt).map(|t| std::array::from_fn(|k| u32_at(data, at + 12 * t + 4 * k).unwrap_or(u32::MAX))).collect();
    super::validate(&mesh).map_err(|e| format!("mesh {index}: {e}"))?;
    Ok(Serialized { mesh, face_normals: flags & FACE_NORMALS != 0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::Compression;
    use flate2::write::ZlibEncoder;
    use std::io::Write;

    /// One mesh's compressed record: a triangle whose vertices are offset by `shift`, with
    /// normals and texture coordinates, in single or double precision.
    fn record(version: u16, double: bool, shift: f32) -> Vec<u8> {
        let mut raw = Vec::new();
        let flags = HAS_NORMALS | HAS_TEXCOORDS | if double { DOUBLE_PRECISION } else { 0x1000 };
        raw.extend(flags.to_le_bytes());
        if version == 4 {
            raw.extend(b"triangle\0");
        }
        raw.extend(3u64.to_le_bytes());
        raw.extend(1u64.to_le_bytes());
        let put = |raw: &mut Vec<u8>, x: f32| {
            if double {
                raw.extend(f64::from(x).to_le_bytes());
            } else {
                raw.extend(x.to_le_bytes());
            }
        };
        for p in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            p.iter().for_each(|&x| put(&mut raw, x + shift));
        }
        for _ in 0..3 {
            [0.0, 0.0, 1.0].iter().for_each(|&x| put(&mut raw, x));
        }
        for t in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]] {
            t.iter().for_each(|&x| put(&mut raw, x));
        }
        for i in [0u32, 1, 2] {
            raw.extend(i.to_le_bytes());
        }
        let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
        z.write_all(&raw).unwrap();
        let mut out = MAGIC.to_le_bytes().to_vec();
        out.extend(version.to_le_bytes());
        out.extend(z.finish().unwrap());
        out
    }

    /// A file of three meshes shifted by 0, 10 and 20, with its table of offsets.
    fn file(version: u16, double: bool) -> Vec<u8> {
        let mut out = Vec::new();
        let mut offsets = Vec::new();
        for k in 0..3 {
            offsets.push(out.len());
            out.extend(record(version, double, 10.0 * k as f32));
        }
        for o in offsets {
            if version == 4 {
                out.extend((o as u64).to_le_bytes());
            } else {
                out.extend((o as u32).to_le_bytes());
            }
        }
        out.extend(3u32.to_le_bytes());
        out
    }

    #[test]
    fn every_mesh_of_both_versions_and_precisions() {
        for (version, double) in [(3, false), (4, false), (4, true), (3, true)] {
            let bytes = file(version, double);
            for k in 0..3 {
                let s = parse(&bytes, k).unwrap_or_else(|e| panic!("v{version} double={double} mesh {k}: {e}"));
                let shift = 10.0 * k as f32;
                assert_eq!(s.mesh.positions[1], Vec3::new(1.0 + shift, shift, shift));
                assert_eq!(s.mesh.normals[2], Vec3::Z);
                assert_eq!(s.mesh.uvs[2], Vec2::new(0.0, 1.0));
                assert_eq!(s.mesh.indices, vec![[0, 1, 2]]);
                assert!(!s.face_normals);
            }
        }
    }

    #[test]
    fn bad_files_are_errors() {
        let good = file(4, false);
        let mut wrong_magic = good.clone();
        wrong_magic[0] = 0;
        // A flipped byte in the compressed data, and a record cut short: either the stream
        // is refused or what it gives is too short.
        let mut broken = good.clone();
        broken[10] ^= 0xff;
        let mut cut = record(3, false, 0.0);
        cut.truncate(cut.len() - 5);
        let cases: Vec<(Vec<u8>, usize, &str)> = vec![
            (wrong_magic, 0, "not a Mitsuba .serialized file"),
            (good.clone(), 3, "shape_index 3 is out of range: the file holds 3 meshes"),
            (broken, 0, "mesh 0: "),
            (cut, 0, "mesh 0: "),
            (b"\x1c\x04\x09\x00".to_vec(), 0, "unknown .serialized version"),
            (b"\x1c\x04\x03\x00".to_vec(), 1, "the table of meshes is cut short"),
        ];
        for (bytes, index, expect) in cases {
            let e = parse(&bytes, index).err().unwrap_or_else(|| panic!("parsed: expected {expect:?}"));
            assert!(e.contains(expect), "{e:?} does not say {expect:?}");
        }
    }
}
