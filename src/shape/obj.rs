//! Wavefront OBJ meshes (`obj` shape), as Mitsuba reads them: `v` positions, `vt` texture
//! coordinates, `vn` normals and `f` faces of three or more corners (`v`, `v/vt`, `v//vn` or
//! `v/vt/vn`; negative indices count back from the latest vertex), fanned into triangles.
//! All objects and groups become one mesh; materials, lines, points and smoothing groups are
//! read past. Normals (texture coordinates) are kept when every face corner has one.
//!
//! ```xml
//! <shape type="obj">
//!     <string name="filename" value="meshes/bunny.obj"/>
//!     <boolean name="flip_tex_coords" value="true"/>   <!-- default: v ← 1 − v, as Mitsuba -->
//! </shape>
//! ```

use crate::geometry::TriangleMesh;
use crate::math::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// Reads an OBJ file into one mesh.
pub fn read_obj(path: &Path, flip_tex_coords: bool) -> Result<TriangleMesh, String> {
    parse(&crate::file::read(path)?, flip_tex_coords)
}

/// One face corner: indices (from 0) into positions, texture coordinates and normals.
type Corner = (u32, Option<u32>, Option<u32>);

/// Parses the bytes of an OBJ file.
pub fn parse(bytes: &[u8], flip_tex_coords: bool) -> Result<TriangleMesh, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text (byte {})", e.valid_up_to() + 1))?;
    let (mut positions, mut uvs, mut normals) = (Vec::new(), Vec::new(), Vec::new());
    let mut faces: Vec<[Corner; 3]> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let err = |msg: String| format!("line {}: {msg}", n + 1);
        let mut words = line.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "v" => positions.push(Vec3::from(floats::<3>(&mut words).map_err(err)?)),
            "vn" => normals.push(Vec3::from(floats::<3>(&mut words).map_err(err)?)),
            "vt" => {
                // u, then v (0 if absent) and an optional w that is read past.
                let u = float(words.next(), "u").map_err(err)?;
                let v = words.next().map_or(Ok(0.0), |w| float(Some(w), "v")).map_err(err)?;
                uvs.push(Vec2::new(u, if flip_tex_coords { 1.0 - v } else { v }));
            }
            "f" => {
                let counts = (positions.len(), uvs.len(), normals.len());
                let corners = words.map(|w| corner(w, counts)).collect::<Result<Vec<_>, _>>().map_err(err)?;
                if corners.len() < 3 {
                    return Err(err(format!("a face needs three corners, not {}", corners.len())));
                }
                // A fan about the first corner.
                faces.extend(corners.windows(2).skip(1).map(|w| [corners[0], w[0], w[1]]));
            }
            _ if key.starts_with('#') => {}
            "o" | "g" | "s" | "usemtl" | "mtllib" | "l" | "p" | "vp" => {}
            other => return Err(err(format!("unknown statement '{other}'"))),
        }
    }
    let keep_uvs = faces.iter().flatten().all(|c| c.1.is_some());
    let keep_normals = faces.iter().flatten().all(|c| c.2.is_some());
    // One vertex per distinct corner, in order of first use.
    let mut mesh = TriangleMesh::default();
    let mut vertex: HashMap<Corner, u32> = HashMap::new();
    for face in &faces {
        let mut tri = [0u32; 3];
        for (slot, &c) in tri.iter_mut().zip(face) {
            let key = (c.0, c.1.filter(|_| keep_uvs), c.2.filter(|_| keep_normals));
            *slot = *vertex.entry(key).or_insert_with(|| {
                mesh.positions.push(positions[key.0 as usize]);
                if let Some(t) = key.1 {
                    mesh.uvs.push(uvs[t as usize]);
                }
                if let Some(n) = key.2 {
                    mesh.normals.push(normals[n as usize]);
                }
                mesh.positions.len() as u32 - 1
            });
        }
        mesh.indices.push(tri);
    }
    super::validate(&mesh)?;
    Ok(mesh)
}

fn float(word: Option<&str>, what: &str) -> Result<f32, String> {
    let w = word.ok_or_else(|| format!("missing {what}"))?;
    w.parse::<f32>().map_err(|_| format!("'{w}' is not a number"))
}

fn floats<const N: usize>(words: &mut std::str::SplitAsciiWhitespace) -> Result<[f32; N], String> {
    let mut out = [0.0; N];
    for (i, x) in out.iter_mut().enumerate() {
        *x = float(words.next(), ["x", "y", "z"][i.min(2)])?;
    }
    Ok(out)
}

/// `v`, `v/vt`, `v//vn` or `v/vt/vn`, resolved against the counts of (v, vt, vn) so far.
fn corner(word: &str, (nv, nt, nn): (usize, usize, usize)) -> Result<Corner, String> {
    let mut parts = word.split('/');
    let v = index(parts.next(), nv, "vertex", word)?.ok_or_else(|| format!("'{word}' has no vertex index"))?;
    let t = index(parts.next(), nt, "texture coordinate", word)?;
    let n = index(parts.next(), nn, "normal", word)?;
    if parts.next().is_some() {
        return Err(format!("'{word}' is not a face corner"));
    }
    Ok((v, t, n))
}

/// An OBJ index (1-based, or negative from the end) as a 0-based index below `count`.
fn index(part: Option<&str>, count: usize, what: &str, word: &str) -> Result<Option<u32>, String> {
    let Some(p) = part.filter(|p| !p.is_empty()) else { return Ok(None) };
    let i: i64 = p.parse().map_err(|_| format!("'{word}' is not a face corner"))?;
    let count = count as i64;
    let at = if i > 0 { i - 1 } else { count + i };
    if i == 0 || at < 0 || at >= count {
        return Err(format!("'{word}' refers to {what} {i}, but {count} are defined so far"));
    }
    u32::try_from(at).map(Some).map_err(|_| format!("'{word}': too many vertices"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_quads_ngons_negative_indices_normals_and_uvs() {
        let text = "# a quad and a pentagon\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                    vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\nv 2 0 0\nf -5/1/1 -4/2/1 -1/3/1 -3/3/1 -2/4/1\n";
        let m = parse(text.as_bytes(), false).unwrap();
        assert_eq!(m.indices.len(), 2 + 3);
        assert_eq!((m.normals.len(), m.uvs.len()), (m.positions.len(), m.positions.len()));
        assert_eq!(m.uvs[2], Vec2::new(1.0, 1.0));
        let flipped = parse(text.as_bytes(), true).unwrap();
        assert_eq!(flipped.uvs[1], Vec2::new(1.0, 1.0));
    }

    #[test]
    fn drops_normals_unless_every_corner_has_one() {
        let m = parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3\n", false).unwrap();
        assert!(m.normals.is_empty() && m.uvs.is_empty());
        assert_eq!(m.positions.len(), 3);
    }

    #[test]
    fn broken_files_are_errors_with_their_line() {
        for (text, want) in [
            ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: '3' refers to vertex 3, but 2 are defined so far"),
            ("v 0 0\n", "line 1: missing z"),
            ("v 0 0 x\n", "line 1: 'x' is not a number"),
            ("v 0 0 0\nf 1 1\n", "line 2: a face needs three corners, not 2"),
            ("v 0 0 0\nf 0 1 1\n", "line 2: '0' refers to vertex 0"),
            ("v 0 0 0\nf 1/2 1 1\n", "line 2: '1/2' refers to texture coordinate 2, but 0"),
            ("v 0 0 0\nvt 0 0\nvn 0 0 1\nf 1/1/1/1 1 1\n", "line 4: '1/1/1/1' is not a face corner"),
            ("bogus 1\n", "line 1: unknown statement 'bogus'"),
            ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite position"),
            ("v 0 0 0\n", "no faces"),
        ] {
            let e = parse(text.as_bytes(), true).unwrap_err();
            assert!(e.contains(want), "{text:?}: {e}");
        }
        assert!(parse(&[0xff, 0xfe], true).unwrap_err().contains("not UTF-8"));
    }
}
