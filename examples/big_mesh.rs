//! Loads and traces a large OBJ mesh through the real loader, reporting time and peak memory.
//!
//! `cargo run --release --example big_mesh -- 10000000` writes a bumpy sphere of about that many
//! triangles to a temporary OBJ file, loads it as a scene, and traces 1 M incoherent rays
//! three times (the best time counts). `--layout exact` or `--layout quantised` rebuilds the
//! BVH in that node layout rather than the one the loader chose by size.
//! With a folder as second argument the files stay there, with the mesh, the rays and foton's
//! hit distances as raw little-endian arrays for another ray tracer to take the same rays
//! (`bench/embree_rays.py`): `vertices.f32` (x y z), `triangles.u32` (three indices from 0),
//! `rays.f32` (origin, direction) and `hits.f32` (t, infinite for a miss).

use foton::geometry::{Accel, Layout, Ray};
use foton::math::{Vec3, warp};
use foton::sampler::Sampler;
use std::io::Write;
use std::time::Instant;

fn peak_rss_gib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb: f64 = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN);
    kb / (1024.0 * 1024.0)
}

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `--layout exact|quantised` rebuilds the BVH in that layout instead of the one chosen by size.
    let layout = match args.iter().position(|a| a == "--layout") {
        Some(i) => {
            let name = args.get(i + 1).cloned().unwrap_or_default();
            args.drain(i..(i + 2).min(args.len()));
            match name.as_str() {
                "exact" => Some(Layout::Exact),
                "quantised" => Some(Layout::Quantised),
                _ => anyhow::bail!("--layout takes exact or quantised, not '{name}'"),
            }
        }
        None => None,
    };
    let n: usize = args.first().map_or(Ok(10_000_000), |a| a.parse())?;
    let keep = args.get(1).map(std::path::PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| std::env::temp_dir().join("foton-big-mesh"));
    std::fs::create_dir_all(&dir)?;
    let obj = dir.join("mesh.obj");
    let t = Instant::now();
    let rings = ((n / 2) as f64).sqrt() as u32;
    let (mut vertices, mut triangles) = (Vec::<f32>::new(), Vec::<u32>::new());
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&obj)?);
        for i in 0..=rings {
            let theta = std::f64::consts::PI * f64::from(i) / f64::from(rings);
            for j in 0..rings {
                let phi = 2.0 * std::f64::consts::PI * f64::from(j) / f64::from(rings);
                let r = 1.0 + 0.05 * (12.0 * theta).sin() * (9.0 * phi).cos();
                let p = [r * theta.sin() * phi.cos(), r * theta.sin() * phi.sin(), r * theta.cos()];
                writeln!(w, "v {:.6} {:.6} {:.6}", p[0], p[1], p[2])?;
                // The raw copy holds what the OBJ's text gives the loader.
                vertices.extend(p.map(|c| format!("{c:.6}").parse::<f32>().unwrap_or(f32::NAN)));
            }
        }
        for i in 0..rings {
            for j in 0..rings {
                let v = |i: u32, j: u32| i * rings + (j % rings) + 1;
                let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
                triangles.extend([a, b, c, a, c, d].map(|k| k - 1));
                writeln!(
                    w,
                    "f {} {} {}\nf {} {} {}",
                    v(i, j),
                    v(i + 1, j),
                    v(i + 1, j + 1),
                    v(i, j),
                    v(i + 1, j + 1),
                    v(i, j + 1)
                )?;
            }
        }
    }
    let tris = 2 * rings as usize * rings as usize;
    println!(
        "wrote {} ({tris} triangles, {:.0} MB) in {:.1} s",
        obj.display(),
        std::fs::metadata(&obj)?.len() as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    let scene_xml = dir.join("scene.xml");
    std::fs::write(
        &scene_xml,
        r#"<scene version="3.0.0"><shape type="obj"><string name="filename" value="mesh.obj"/><boolean name="face_normals" value="true"/></shape></scene>"#,
    )?;
    let t = Instant::now();
    let mut scene = foton::mitsuba::load(&scene_xml, &Default::default())?.scene;
    if let Some(layout) = layout {
        scene.accel = Accel::build_with(&scene.shapes, layout);
    }
    println!(
        "loaded and built the BVH in {:.1} s; BVH + primitive arrays {:.2} GiB; peak RSS so far {:.2} GiB",
        t.elapsed().as_secs_f64(),
        scene.accel.memory_bytes() as f64 / (1u64 << 30) as f64,
        peak_rss_gib()
    );
    let mut s = Sampler::new(1, 2, 3);
    let rays: Vec<Ray> = (0..1_000_000)
        .map(|_| {
            Ray::new(
                Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 1.2 - Vec3::splat(0.6),
                warp::square_to_uniform_sphere(s.next_2d()),
            )
        })
        .collect();
    // The best of three runs over the same rays: the machine's speed drifts.
    let mut found = Vec::new();
    let mut secs = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        found = rays.iter().map(|r| scene.accel.intersect(&scene.shapes, r).map_or(f32::INFINITY, |h| h.t)).collect();
        secs = secs.min(t.elapsed().as_secs_f64());
    }
    let hits = found.iter().filter(|t| t.is_finite()).count();
    println!(
        "traced {} rays on one core in {secs:.2} s (best of 3) ({:.2} Mrays/s), {hits} hits; peak RSS {:.2} GiB",
        rays.len(),
        rays.len() as f64 / secs / 1e6,
        peak_rss_gib()
    );
    match keep {
        Some(dir) => {
            let raw = |name: &str, values: Vec<[u8; 4]>| std::fs::write(dir.join(name), values.concat());
            raw("vertices.f32", vertices.iter().map(|x| x.to_le_bytes()).collect())?;
            raw("triangles.u32", triangles.iter().map(|x| x.to_le_bytes()).collect())?;
            let ray_floats = rays.iter().flat_map(|r| [r.o.x, r.o.y, r.o.z, r.d.x, r.d.y, r.d.z]);
            raw("rays.f32", ray_floats.map(f32::to_le_bytes).collect())?;
            raw("hits.f32", found.iter().map(|x| x.to_le_bytes()).collect())?;
            println!("kept the mesh, the rays and the hits in {}", dir.display());
        }
        None => std::fs::remove_dir_all(&dir)?,
    }
    Ok(())
}
