//! Mesh files: a PLY file renders as the built-in shape it describes, and a broken one is
//! refused with the place of the `filename` that names it.

use crate::common::render;
use foton::mitsuba;
use std::collections::HashMap;

/// A scene with `shape` under a small area light, seen from above.
fn scene(shape: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="path"/>
    <sensor type="perspective"> <float name="fov" value="60"/>
        <transform name="to_world"> <lookat origin="0.3, 0.4, 3" target="0, 0, 0" up="0, 1, 0"/> </transform>
        <film type="hdrfilm"> <integer name="width" value="32"/> <integer name="height" value="32"/> </film> </sensor>
    {shape}
    <shape type="sphere"> <point name="center" x="0" y="0" z="2.5"/> <float name="radius" value="0.2"/>
        <emitter type="area"> <rgb name="radiance" value="10"/> </emitter> </shape>
</scene>"#
    )
}

/// Mitsuba's `rectangle` ([−1, 1]² in z = 0, one quad) as a PLY file in `format`.
fn rectangle_ply(format: &str) -> Vec<u8> {
    let corners = [[-1.0f32, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let mut out = format!(
        "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         property float u\nproperty float v\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    .into_bytes();
    let uv = |c: [f32; 2]| [(c[0] + 1.0) / 2.0, (c[1] + 1.0) / 2.0];
    if format == "ascii" {
        for c in corners {
            let [u, v] = uv(c);
            out.extend(format!("{} {} 0 {u} {v}\n", c[0], c[1]).bytes());
        }
        out.extend(b"4 0 1 2 3\n");
    } else {
        let big = format == "binary_big_endian";
        // Little-endian bytes, reversed for big endian.
        let put = |out: &mut Vec<u8>, mut b: [u8; 4]| {
            if big {
                b.reverse();
            }
            out.extend(b);
        };
        for c in corners {
            let [u, v] = uv(c);
            for x in [c[0], c[1], 0.0, u, v] {
                put(&mut out, x.to_le_bytes());
            }
        }
        out.push(4);
        for i in 0u32..4 {
            put(&mut out, i.to_le_bytes());
        }
    }
    out
}

#[test]
fn a_ply_quad_renders_as_the_built_in_rectangle() {
    let dir = std::env::temp_dir().join(format!("foton-shapes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let load = |xml: &str| {
        std::fs::write(dir.join("scene.xml"), xml).unwrap();
        mitsuba::load(&dir.join("scene.xml"), &HashMap::new()).unwrap_or_else(|e| panic!("{e}"))
    };
    let transform = r#"<transform name="to_world"> <rotate x="1" angle="-30"/> </transform> <bsdf type="diffuse"/>"#;
    let expect = render(&load(&scene(&format!(r#"<shape type="rectangle"> {transform} </shape>"#))), 4, 1);
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        std::fs::write(dir.join("quad.ply"), rectangle_ply(format)).unwrap();
        // Flat shading as the rectangle has: face normals.
        let shape = format!(
            r#"<shape type="ply"> <string name="filename" value="quad.ply"/> <boolean name="face_normals" value="true"/> {transform} </shape>"#
        );
        let img = render(&load(&scene(&shape)), 4, 1);
        assert!(img.mean().mean() > 0.01, "{format}: the quad is lit");
        assert!(img == expect, "{format}: the PLY quad renders differently from the rectangle");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_broken_ply_file_is_refused_where_it_is_named() {
    let dir = std::env::temp_dir().join(format!("foton-shapes-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut bytes = rectangle_ply("binary_little_endian");
    bytes.truncate(bytes.len() - 2);
    std::fs::write(dir.join("quad.ply"), bytes).unwrap();
    let xml = scene(r#"<shape type="ply"> <string name="filename" value="quad.ply"/> </shape>"#);
    std::fs::write(dir.join("scene.xml"), &xml).unwrap();
    let Err(e) = mitsuba::load(&dir.join("scene.xml"), &HashMap::new()) else { panic!("a truncated PLY file loaded") };
    let e = e.to_string();
    assert!(e.ends_with("scene.xml:6:24: shape 'ply': quad.ply: the file ends early"), "{e}");
    let missing = scene(r#"<shape type="ply"> <string name="filename" value="none.ply"/> </shape>"#);
    std::fs::write(dir.join("scene.xml"), &missing).unwrap();
    let Err(e) = mitsuba::load(&dir.join("scene.xml"), &HashMap::new()) else { panic!("a missing PLY file loaded") };
    assert!(e.to_string().contains("none.ply: cannot read"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_meshes_of_a_serialized_file_load_by_index() {
    // Mitsuba's material-preview object (three meshes in version 3 of the format): the counts
    // are those its file declares, and a fourth index is refused.
    let Some(dir) = crate::common::shared_scene("mitsuba-matpreview") else { return };
    let file = dir.join("matpreview.serialized");
    let shape = |index: i64| {
        format!(
            r#"<shape type="serialized"> <string name="filename" value="{}"/> <integer name="shape_index" value="{index}"/> </shape>"#,
            file.display()
        )
    };
    for (index, triangles) in [(0, 512), (1, 3936), (2, 57_152)] {
        let loaded =
            mitsuba::load_str(&scene(&shape(index)), "scene.xml", &HashMap::new()).unwrap_or_else(|e| panic!("{e}"));
        let foton::geometry::ShapeKind::Mesh(m) = &loaded.scene.shapes[0].kind else { panic!("not a mesh") };
        assert_eq!(m.indices.len(), triangles, "mesh {index}");
        assert_eq!(m.normals.len(), m.positions.len(), "mesh {index}: normals read or computed");
    }
    let Err(e) = mitsuba::load_str(&scene(&shape(3)), "scene.xml", &HashMap::new()) else { panic!("index 3 loaded") };
    assert!(e.to_string().contains("shape_index 3 is out of range: the file holds 3 meshes"), "{e}");
}

/// A cylinder of radius 2 around the axis from (1, 0, 0) to (1, 3, 0), turned 30° about y.
fn cylinder_scene(extra: &str) -> Result<foton::mitsuba::Loaded, String> {
    let xml = format!(
        r#"<scene version="3.0.0">
    <shape type="cylinder">
        <point name="p0" x="1" y="0" z="0"/> <point name="p1" x="1" y="3" z="0"/> <float name="radius" value="2"/>
        <transform name="to_world"> <rotate y="1" angle="30"/> {extra} </transform>
        <emitter type="area"> <rgb name="radiance" value="1"/> </emitter>
    </shape>
</scene>"#
    );
    foton::mitsuba::load_str(&xml, "scene.xml", &std::collections::HashMap::new()).map_err(|e| e.to_string())
}

#[test]
fn cylinders_are_hit_where_the_algebra_says() {
    use foton::geometry::Ray;
    use foton::math::Vec3;
    let loaded = cylinder_scene("").unwrap();
    let scene = &loaded.scene;
    let rot = foton::math::Mat3::from_rotation_y(30f32.to_radians());
    let axis_point = rot * Vec3::new(1.0, 0.0, 0.0);
    let up = rot * Vec3::Y;
    // Lateral area 2π r L = 12π.
    assert!((scene.shapes[0].area() - 12.0 * std::f32::consts::PI).abs() < 1e-3, "{}", scene.shapes[0].area());
    // Rays towards the axis from 10 away, perpendicular to it, at heights inside and outside
    // [0, 3]: they meet the tube 8 away, with the normal pointing back at them.
    let side = rot * Vec3::Z;
    for (h, hits) in [(0.5f32, true), (2.9, true), (-0.1, false), (3.2, false)] {
        let target = axis_point + up * h;
        let ray = Ray::new(target + side * 10.0, -side);
        match scene.intersect(&ray) {
            Some(si) => {
                assert!(hits, "height {h}: hit at {}", si.t);
                assert!((si.t - 8.0).abs() < 1e-4, "height {h}: t = {}", si.t);
                assert!((si.ng - side).length() < 1e-4, "height {h}: normal {}", si.ng);
                assert!((si.uv.y - h / 3.0).abs() < 1e-4, "height {h}: uv {}", si.uv);
            }
            None => assert!(!hits, "height {h}: missed"),
        }
        // From inside (on the axis) the tube is 2 away in every direction.
        if hits {
            let si = scene.intersect(&Ray::new(target, side)).expect("hit from inside");
            assert!((si.t - 2.0).abs() < 1e-4, "inside: t = {}", si.t);
        }
    }
    // Points sampled on it lie on it, with radial normals.
    for i in 0..100 {
        let u = foton::math::Vec2::new((i as f32 + 0.5) / 100.0, ((i * 37) % 100) as f32 / 100.0);
        let s = scene.shapes[0].sample_area(0.5, u);
        let rel = s.p - axis_point;
        let radial = rel - up * rel.dot(up);
        assert!((radial.length() - 2.0).abs() < 1e-4 && (s.n - radial / 2.0).length() < 1e-4, "{s:?}");
    }
    // An oval cross-section is refused.
    let e = cylinder_scene(r#"<scale x="2"/>"#).err().unwrap();
    assert!(e.contains("right circular cylinder"), "{e}");
}

#[test]
fn instances_render_as_the_shapes_they_copy() {
    // A group of a rectangle and a sphere, placed twice, against the same four shapes written
    // out with the composed transforms: the images agree.
    let group = r#"<shape type="shapegroup" id="g">
        <shape type="rectangle"> <transform name="to_world"> <scale value="0.3"/> </transform>
            <bsdf type="diffuse"> <rgb name="reflectance" value="0.2, 0.5, 0.8"/> </bsdf> </shape>
        <shape type="sphere"> <point name="center" x="0" y="0" z="0.2"/> <float name="radius" value="0.2"/> </shape>
    </shape>"#;
    let instances = format!(
        r#"{group}
        <shape type="instance"> <ref id="g"/> <transform name="to_world"> <translate x="-0.5"/> </transform> </shape>
        <shape type="instance"> <ref id="g"/> <transform name="to_world"> <scale value="1.5"/> <translate x="0.5"/> </transform> </shape>"#
    );
    let plain = r#"
        <shape type="rectangle"> <transform name="to_world"> <scale value="0.3"/> <translate x="-0.5"/> </transform>
            <bsdf type="diffuse"> <rgb name="reflectance" value="0.2, 0.5, 0.8"/> </bsdf> </shape>
        <shape type="sphere"> <point name="center" x="-0.5" y="0" z="0.2"/> <float name="radius" value="0.2"/> </shape>
        <shape type="rectangle"> <transform name="to_world"> <scale value="0.45"/> <translate x="0.5"/> </transform>
            <bsdf type="diffuse"> <rgb name="reflectance" value="0.2, 0.5, 0.8"/> </bsdf> </shape>
        <shape type="sphere"> <point name="center" x="0.5" y="0" z="0.3"/> <float name="radius" value="0.3"/> </shape>"#;
    let d = HashMap::new();
    let a = mitsuba::load_str(&scene(&instances), "instances.xml", &d).unwrap();
    let b = mitsuba::load_str(&scene(plain), "plain.xml", &d).unwrap();
    assert_eq!(a.scene.shapes.len(), b.scene.shapes.len());
    // (Not bit for bit: the instance's transforms compose in another order and round apart.)
    let (ia, ib) = (render(&a, 4, 1), render(&b, 4, 1));
    let worst = ia.data.iter().zip(&ib.data).map(|(p, q)| (*p - *q).map(f32::abs).max_component()).fold(0.0, f32::max);
    assert!(worst <= 1e-4, "pixels differ by up to {worst}");
    // Errors: an unknown group, an emitter in a group, a sphere scaled unevenly.
    for (body, want) in [
        (r#"<shape type="instance"> <ref id="nope"/> </shape>"#.to_string(), "'nope' is not a shapegroup"),
        (
            r#"<shape type="shapegroup" id="h"> <shape type="sphere"> <emitter type="area"/> </shape> </shape>"#.into(),
            "shapes in a shapegroup cannot carry emitters",
        ),
        (
            format!(
                r#"{group}<shape type="instance"> <ref id="g"/> <transform name="to_world"> <scale x="2"/> </transform> </shape>"#
            ),
            "an instance of a sphere may only translate, rotate and scale it uniformly",
        ),
        (r#"<shape type="shapegroup"> <shape type="sphere"/> </shape>"#.into(), "needs the attribute 'id'"),
    ] {
        let e = mitsuba::load_str(&scene(&body), "bad.xml", &d).unwrap_err().to_string();
        assert!(e.contains(want) && e.starts_with("bad.xml:"), "{e}");
    }
}
