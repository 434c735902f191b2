// A measurement probe, kept as the record of a BENCHMARKS.md figure; it is not built. It
// decomposes the cost of photon tracing against plain rays on cornell-spheres (BENCHMARKS.md, "Where a photon's time goes").
// To run it: copy it to benches/, add to Cargo.toml
//     [[bench]]
//     name = "photon_cost_probe"
//     harness = false
// and run `cargo bench --bench photon_cost_probe`. It prints its figures to stderr.
use foton::bsdf::TransportMode;
use foton::geometry::{Ray, offset_origin};
use foton::math::{Rgb, Vec3};
use foton::photon::TraceSettings;
use foton::photon::trace::{light_distribution, trace_photon};
use foton::sampler::Sampler;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

fn best(mut f: impl FnMut() -> u64, runs: usize) -> (f64, u64) {
    let mut b = f64::MAX;
    let mut n = 0;
    for _ in 0..runs {
        let t = Instant::now();
        n = f();
        b = b.min(t.elapsed().as_secs_f64());
    }
    (b, n)
}

/// Photon tracing that keeps the stored photons raw (position, directions, flux), to be encoded
/// afterwards in one loop.
#[inline(never)]
fn copy_trace_raw(
    scene: &foton::scene::Scene,
    dist: &foton::math::Distribution1D,
    sphere: (Vec3, f32),
    s: &mut Sampler,
    raw: &mut Vec<(Vec3, Vec3, Vec3, Rgb, u32)>,
) -> u64 {
    let (li, u_sel) = dist.sample_reuse(s.next_1d());
    let u_pos = s.next_2d();
    let u_dir = s.next_2d();
    let light = &scene.lights[li];
    let Some(e) = light.sample_emission(&scene.shapes, sphere, u_sel, u_pos, u_dir) else { return 0 };
    let o = e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d));
    let (mut ray, mut flux) = (Ray::new(o, e.d), e.weight * (1.0 / dist.pmf(li)));
    let mut segs = 0u32;
    loop {
        let Some(si) = scene.intersect(&ray) else { return u64::from(segs) + 1 };
        segs += 1;
        let bsdf = scene.bsdf(&si);
        let wo = si.frame.to_local(si.wo);
        if bsdf.is_smooth_at(wo) {
            raw.push((si.p, si.wo, si.facing_normal(), flux, segs));
        }
        let u_lobe = s.next_1d();
        let Some(bs) = bsdf.sample(wo, u_lobe, s.next_2d(), TransportMode::Importance) else { return u64::from(segs) };
        let f_new = flux * bs.weight;
        let (m_old, m_new) = (flux.max_component(), f_new.max_component());
        if m_new <= 0.0 || !m_new.is_finite() {
            return u64::from(segs);
        }
        flux = f_new;
        if segs >= 5 {
            let q = (m_new / m_old).min(1.0);
            if s.next_1d() >= q {
                return u64::from(segs);
            }
            flux = f_new * (1.0 / q);
        }
        ray = si.spawn_ray(si.frame.to_world(bs.wi));
    }
}

#[inline(never)]
fn copy_trace<const EMIT: bool, const STORE: bool, const RR: bool>(
    scene: &foton::scene::Scene,
    dist: &foton::math::Distribution1D,
    sphere: (Vec3, f32),
    first: &Ray,
    s: &mut Sampler,
) -> u64 {
    let (li, u_sel) = dist.sample_reuse(s.next_1d());
    let u_pos = s.next_2d();
    let u_dir = s.next_2d();
    let (mut ray, mut flux) = if EMIT {
        let light = &scene.lights[li];
        let Some(e) = light.sample_emission(&scene.shapes, sphere, u_sel, u_pos, u_dir) else { return 0 };
        let o = e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d));
        (Ray::new(o, e.d), e.weight * (1.0 / dist.pmf(li)))
    } else {
        (*first, Rgb::ONE)
    };
    let mut segs = 0u32;
    loop {
        let Some(si) = scene.intersect(&ray) else { return u64::from(segs) + 1 };
        segs += 1;
        let bsdf = scene.bsdf(&si);
        let wo = si.frame.to_local(si.wo);
        if bsdf.is_smooth_at(wo) {
            if STORE {
                black_box(foton::photon::Photon::new(si.p, si.wo, si.facing_normal(), flux, segs));
            } else {
                black_box(si.p);
            }
        }
        let u_lobe = s.next_1d();
        let Some(bs) = bsdf.sample(wo, u_lobe, s.next_2d(), TransportMode::Importance) else { return u64::from(segs) };
        let f_new = flux * bs.weight;
        let (m_old, m_new) = (flux.max_component(), f_new.max_component());
        if m_new <= 0.0 || !m_new.is_finite() {
            return u64::from(segs);
        }
        flux = f_new;
        if segs >= 5 {
            let q = (m_new / m_old).min(1.0);
            let u = s.next_1d();
            if RR {
                if u >= q {
                    return u64::from(segs);
                }
                flux = f_new * (1.0 / q);
            } else if u >= q {
                return u64::from(segs);
            }
        }
        ray = si.spawn_ray(si.frame.to_world(bs.wi));
    }
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/cornell-spheres/scene.xml");
    let scene = foton::mitsuba::load(&path, &Default::default()).unwrap().scene;
    let dist = light_distribution(&scene).unwrap();
    let sphere = scene.bounds().bounding_sphere();
    let settings = TraceSettings { global: 0, caustic: 0, max_segments: 1024, rr_depth: 5, seed: 1 };
    let n = 20_000u64;
    // Record the rays of photon tracing (a copy of the loop) and the BSDF-sampled local dirs.
    let mut rays: Vec<Ray> = Vec::new();
    let mut locals: Vec<Vec3> = Vec::new();
    let mut starts: Vec<(Ray, u32)> = Vec::new();
    for i in 0..n {
        let mut s = Sampler::new(1, u64::MAX, i);
        let (li, u_sel) = dist.sample_reuse(s.next_1d());
        let light = &scene.lights[li];
        let u_pos = s.next_2d();
        let Some(e) = light.sample_emission(&scene.shapes, sphere, u_sel, u_pos, s.next_2d()) else { continue };
        let mut flux: Rgb = e.weight * (1.0 / dist.pmf(li));
        let o = e.n.map_or(e.o, |n| offset_origin(e.o, n, e.d));
        let mut ray = Ray::new(o, e.d);
        let first = ray;
        let mut segs = 0u32;
        let k0 = locals.len();
        loop {
            rays.push(ray);
            let Some(si) = scene.intersect(&ray) else { break };
            segs += 1;
            let bsdf = scene.bsdf(&si);
            let wo = si.frame.to_local(si.wo);
            let u_lobe = s.next_1d();
            let Some(bs) = bsdf.sample(wo, u_lobe, s.next_2d(), TransportMode::Importance) else { break };
            let f_new = flux * bs.weight;
            let (m_old, m_new) = (flux.max_component(), f_new.max_component());
            if m_new <= 0.0 {
                break;
            }
            flux = f_new;
            if segs >= 5 {
                let q = (m_new / m_old).min(1.0);
                if s.next_1d() >= q {
                    break;
                }
                flux = f_new * (1.0 / q);
            }
            locals.push(bs.wi);
            ray = si.spawn_ray(si.frame.to_world(bs.wi));
        }
        let _ = segs;
        starts.push((first, (locals.len() - k0) as u32));
    }
    let nr = rays.len() as f64;
    eprintln!("{} rays, {} photons", rays.len(), starts.len());
    let runs = 30;
    for round in 0..2 {
        let (t_trace, _) = best(
            || {
                let mut c = 0u64;
                for i in 0..n {
                    let mut s = Sampler::new(1, u64::MAX, i);
                    c += u64::from(trace_photon(&scene, &dist, sphere, &settings, true, &mut s, |p, _| {
                        black_box(p);
                    }));
                }
                c
            },
            runs,
        );
        let (t_plain, _) =
            best(|| rays.iter().filter(|r| scene.intersect(black_box(r)).is_some()).count() as u64, runs);
        // Dependent: each ray's origin depends on the previous hit's t.
        let (t_dep, _) = best(
            || {
                let mut c = 0u64;
                let mut dep = 0.0f32;
                for r in &rays {
                    let mut r = *r;
                    r.o.x += dep;
                    match scene.intersect(&r) {
                        Some(si) => {
                            dep = si.t * 0.0;
                            c += 1;
                        }
                        None => {
                            dep = 0.0 * r.d.x;
                        }
                    }
                }
                c
            },
            runs,
        );
        // Dependent, through the hit point: next ray from si.p with the recorded direction;
        // `with_bsdf` adds the BSDF lookup, `to_local` and the smooth-lobe test.
        let replay = |with_bsdf: bool| {
            let mut c = 0u64;
            let mut k = 0usize;
            for (first, segs) in &starts {
                let mut ray = *first;
                for _ in 0..*segs {
                    c += 1;
                    let Some(si) = scene.intersect(&ray) else { break };
                    if with_bsdf {
                        let wo = si.frame.to_local(si.wo);
                        if scene.bsdf(&si).is_smooth_at(wo) {
                            black_box(wo);
                        }
                    }
                    let d = si.frame.to_world(locals[k]);
                    k += 1;
                    ray = si.spawn_ray(d);
                }
                c += 1;
                black_box(scene.intersect(&ray));
            }
            c
        };
        let (t_dep_p, replayed) = best(|| replay(false), runs);
        let (t_dep_b, _) = best(|| replay(true), runs);
        let mut line = String::new();
        macro_rules! v {
            ($e:expr, $name:expr) => {{
                let (t, c) = best(
                    || {
                        let mut c = 0u64;
                        for (i, (first, _)) in starts.iter().enumerate() {
                            let mut s = Sampler::new(1, u64::MAX, i as u64);
                            c += $e(&scene, &dist, sphere, first, &mut s);
                        }
                        c
                    },
                    runs,
                );
                line += &format!(" {} {:.2} ({})", $name, c as f64 / t / 1e6, c);
            }};
        }
        v!(copy_trace::<true, true, true>, "copy");
        v!(copy_trace::<true, false, true>, "nostore");
        v!(copy_trace::<false, false, true>, "noemit-nostore");
        let mut raw = Vec::with_capacity(100_000);
        let mut enc: Vec<foton::photon::Photon> = Vec::with_capacity(100_000);
        for batched in [true, false] {
            let (t, c) = best(
                || {
                    raw.clear();
                    enc.clear();
                    let mut c = 0u64;
                    for i in 0..starts.len() {
                        let mut s = Sampler::new(1, u64::MAX, i as u64);
                        c += copy_trace_raw(&scene, &dist, sphere, &mut s, &mut raw);
                    }
                    if batched {
                        enc.extend(raw.iter().map(|&(p, w, n, f, k)| foton::photon::Photon::new(p, w, n, f, k)));
                    }
                    black_box((&raw, &enc));
                    c
                },
                runs,
            );
            line += &format!(" {} {:.2}", if batched { "batched" } else { "raw-only" }, c as f64 / t / 1e6);
        }
        eprintln!("{line}");
        eprintln!("replayed rays: {replayed}");
        eprintln!(
            "round {round}: Mrays/s trace {:.2} plain {:.2} dep-t {:.2} dep-p {:.2} dep-p+bsdf {:.2}",
            nr / t_trace / 1e6,
            nr / t_plain / 1e6,
            nr / t_dep / 1e6,
            nr / t_dep_p / 1e6,
            nr / t_dep_b / 1e6
        );
    }
}
