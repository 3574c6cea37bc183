//! Embree vs the Rust BVH: build time and Mrays/s for camera rays and for
//! incoherent rays, on 1 and 2 threads. Prints a Markdown table for
//! BENCHMARKS.md. Run with `cargo run --release --example accel_study`.
//!
//! Scenes: the default Cornell box, a tessellated sphere of about 1M
//! triangles, and 1M random small triangles. Every figure of one row comes
//! from the same run, so the Embree/BVH ratio is meaningful on a noisy
//! machine even where the absolute numbers drift.
//!
//! A second table compares Embree's entry points behind
//! [`Accel::intersect_batch`] / [`Accel::occluded_batch`] on the Cornell box:
//! one `rtcIntersect1` per ray, `rtcIntersect1M` streams (with the default
//! and the coherent context, and on a scene built with
//! `RTC_SCENE_FLAG_ROBUST`), `rtcIntersect8` packets
//! (and the same for occlusion), interleaved repetitions, median. Scenes
//! are built with `RTC_SCENE_FLAG_NONE` unless the row says otherwise.
//! `ENTRY_ONLY=1` prints that table alone.
//!
//! `REPLAY=1` compares a `path` render with Embree alone on the same rays
//! (issue 11): it records every closest-hit and shadow ray a `path` render
//! of the Cornell box (128², `SPP` samples per pixel, default 16) traces,
//! then times, interleaved, the render (the integrator over every pixel and
//! sample, as the render driver calls it, without the film) and Embree's
//! `rtcIntersect1` / `rtcOccluded1` over the recorded rays in the same
//! order, on 1 and 2 threads; rays per wall-clock and per CPU second,
//! median of 5.

use std::time::Instant;

use glam::{Mat4, Vec3};
use rayon::prelude::*;

use caustica::accel::{self, Accel, Backend};
use caustica::geometry::Ray;
use caustica::sampling::{warp, Sampler};
use caustica::scene::{camera::FovAxis, Camera, Geometry, TriangleMesh};

#[cfg(feature = "embree")]
#[path = "accel_study/entry16.rs"]
mod entry16;
#[cfg(feature = "embree")]
#[path = "accel_study/sphere_count.rs"]
mod sphere_count;

fn uv_sphere(rings: u32, segments: u32) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for r in 0..=rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            m.positions.push(Vec3::new(
                th.sin() * ph.cos(),
                th.sin() * ph.sin(),
                th.cos(),
            ));
        }
    }
    for r in 0..rings {
        for s in 0..segments {
            let a = r * segments + s;
            let b = r * segments + (s + 1) % segments;
            let c = a + segments;
            let d = b + segments;
            if r > 0 {
                m.indices.push([a, c, b]);
            }
            if r + 1 < rings {
                m.indices.push([b, c, d]);
            }
        }
    }
    m
}

fn random_triangles(n: u32) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for i in 0..n {
        let mut s = Sampler::new(42, i as u64, 0);
        let c = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) * 2.0 - Vec3::ONE;
        for _ in 0..3 {
            let d = Vec3::new(s.next_1d(), s.next_1d(), s.next_1d()) - Vec3::splat(0.5);
            m.positions.push(c + d * 0.02);
        }
        m.indices.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    m
}

/// The camera rays of every sample of `pixels` (`spp` each, on a `w x h`
/// film) and their samplers, drawn as the render driver draws them (seed
/// 0, the camera jitter first): what `WavefrontPath::trace` takes.
#[cfg(feature = "embree")]
fn pixel_samples(
    cam: &Camera,
    (w, h): (u32, u32),
    pixels: &[u32],
    spp: u32,
) -> (Vec<Ray>, Vec<Sampler>) {
    let (mut rays, mut samplers) = (Vec::new(), Vec::new());
    for &p in pixels {
        let (x, y) = (p % w, p / w);
        for i in 0..spp {
            let mut sampler = Sampler::new(0, p as u64, i as u64);
            let j = sampler.next_2d();
            rays.push(cam.generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32));
            samplers.push(sampler);
        }
    }
    (rays, samplers)
}

fn camera_rays(cam: &Camera, n: usize) -> Vec<Ray> {
    let side = (n as f32).sqrt() as usize;
    (0..side * side)
        .map(|i| {
            let (x, y) = (i % side, i / side);
            cam.generate_ray(
                (x as f32 + 0.5) / side as f32,
                (y as f32 + 0.5) / side as f32,
            )
        })
        .collect()
}

fn random_rays(lo: Vec3, hi: Vec3, n: usize) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(7, i as u64, 0);
            let o = lo + (hi - lo) * Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
            Ray::new(o, warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect()
}

/// Best of three: Mrays/s of closest-hit queries over `rays` on `threads`.
fn throughput(a: &dyn Accel, rays: &[Ray], threads: usize) -> (f64, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut best = 0.0f64;
    let mut hits = 0;
    for _ in 0..3 {
        let t = Instant::now();
        hits = pool.install(|| {
            rays.par_chunks(1024)
                .map(|c| c.iter().filter(|r| a.intersect(r).is_some()).count())
                .sum::<usize>()
        });
        best = best.max(rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6);
    }
    (best, hits)
}

fn study(name: &str, geoms: &[&Geometry], cam: &Camera, n_rays: usize) {
    let b = geoms
        .iter()
        .fold(caustica::geometry::Aabb::EMPTY, |b, g| b.union(&g.bounds()));
    let cam_rays = camera_rays(cam, n_rays);
    let rnd_rays = random_rays(b.min, b.max, n_rays);
    let tris: usize = geoms.iter().map(|g| g.primitive_count()).sum();
    let mut rows = Vec::new();
    let mut builds = Vec::new();
    for backend in [Backend::Embree, Backend::Bvh] {
        let t = Instant::now();
        let a = accel::build(backend, geoms).expect("build");
        let bt = t.elapsed().as_secs_f64() * 1e3;
        builds.push(bt);
        let mut r = Vec::new();
        for rays in [&cam_rays, &rnd_rays] {
            for threads in [1, 2] {
                let (m, hits) = throughput(a.as_ref(), rays, threads);
                r.push((m, hits));
            }
        }
        rows.push(r);
    }
    println!(
        "| {name} | {tris} | {:.0} / {:.0} ms | {} |",
        builds[0],
        builds[1],
        (0..4)
            .map(|k| {
                let (e, he) = rows[0][k];
                let (v, hv) = rows[1][k];
                if he != hv {
                    eprintln!(
                        "{name}, measurement {k}: hit counts differ, Embree {he} vs BVH {hv}"
                    );
                }
                format!("{e:.2} / {v:.2} ({:.2}x)", e / v)
            })
            .collect::<Vec<_>>()
            .join(" | ")
    );
}

/// CPU seconds used by this process so far (user + system, all threads),
/// from `/proc/self/stat` (10 ms ticks); 0 where it cannot be read. On a
/// loaded machine rays per CPU second is the steadier figure: wall clock
/// counts the time other processes hold the cores.
#[cfg(feature = "embree")]
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name: utime and stime are the
    // 12th and 13th (fields 14 and 15 of the whole line).
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// (wall, CPU) seconds of one run of `f` on a pool of `threads` (CPU time
/// at least 10 ms, the tick of `cpu_seconds`).
#[cfg(feature = "embree")]
fn timed(threads: usize, f: &(dyn Fn() + Sync)) -> (f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let c = cpu_seconds();
    let t = Instant::now();
    pool.install(f);
    (t.elapsed().as_secs_f64(), (cpu_seconds() - c).max(0.01))
}

/// (wall, CPU) Mrays/s of `f` over `rays` in chunks of 256 (a wavefront's
/// size) on `threads`, one run; the CPU rate is rays per CPU second.
#[cfg(feature = "embree")]
fn batch_rate(rays: &[Ray], threads: usize, f: &(dyn Fn(&[Ray]) -> usize + Sync)) -> (f64, f64) {
    let (wall, cpu) = timed(threads, &|| {
        std::hint::black_box(rays.par_chunks(256).map(f).sum::<usize>());
    });
    (
        rays.len() as f64 / wall / 1e6,
        rays.len() as f64 / cpu / 1e6,
    )
}

#[cfg(feature = "embree")]
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Embree's entry points against each other (and the BVH's batch, a scalar
/// loop), closest hit and occlusion, camera and incoherent rays.
#[cfg(feature = "embree")]
fn entry_points(name: &str, geoms: &[&Geometry], cam: &Camera, n_rays: usize) {
    use caustica::accel::embree::EmbreeScene;
    use caustica::geometry::Hit;
    let b = geoms
        .iter()
        .fold(caustica::geometry::Aabb::EMPTY, |b, g| b.union(&g.bounds()));
    let e = EmbreeScene::build(geoms).expect("embree");
    let er = EmbreeScene::build_with(geoms, true).expect("embree, robust");
    let bvh = accel::build(Backend::Bvh, geoms).expect("bvh");
    type Run<'a> = Box<dyn Fn(&[Ray]) -> usize + Sync + 'a>;
    type HitsFn<'a> = &'a dyn Fn(&[Ray], &mut [Option<Hit>]);
    let hits = |f: HitsFn, r: &[Ray]| {
        let mut h = [None; 256];
        f(r, &mut h[..r.len()]);
        h.iter().filter(|h| h.is_some()).count()
    };
    let occ = |f: &dyn Fn(&[Ray], &mut [bool]), r: &[Ray]| {
        let mut o = [false; 256];
        f(r, &mut o[..r.len()]);
        o.iter().filter(|&&o| o).count()
    };
    let modes: Vec<(&str, Run)> = vec![
        (
            "intersect: rtcIntersect1",
            Box::new(|r: &[Ray]| r.iter().filter(|r| e.intersect(r).is_some()).count()),
        ),
        (
            "intersect: rtcIntersect1M",
            Box::new(|r: &[Ray]| hits(&|r, h| e.intersect_stream(r, h), r)),
        ),
        (
            "intersect: rtcIntersect1M, coherent context",
            Box::new(|r: &[Ray]| hits(&|r, h| e.intersect_stream_coherent(r, h), r)),
        ),
        (
            "intersect: rtcIntersect1M, robust scene",
            Box::new(|r: &[Ray]| hits(&|r, h| er.intersect_stream(r, h), r)),
        ),
        (
            "intersect: rtcIntersect8",
            Box::new(|r: &[Ray]| hits(&|r, h| e.intersect_packets8(r, h), r)),
        ),
        (
            "intersect: BVH batch",
            Box::new(|r: &[Ray]| hits(&|r, h| bvh.intersect_batch(r, h), r)),
        ),
        (
            "occluded: rtcOccluded1",
            Box::new(|r: &[Ray]| r.iter().filter(|r| e.occluded(r)).count()),
        ),
        (
            "occluded: rtcOccluded1M",
            Box::new(|r: &[Ray]| occ(&|r, o| e.occluded_stream(r, o), r)),
        ),
        (
            "occluded: rtcOccluded1M, robust scene",
            Box::new(|r: &[Ray]| occ(&|r, o| er.occluded_stream(r, o), r)),
        ),
        (
            "occluded: rtcOccluded8",
            Box::new(|r: &[Ray]| occ(&|r, o| e.occluded_packets8(r, o), r)),
        ),
        (
            "occluded: BVH batch",
            Box::new(|r: &[Ray]| occ(&|r, o| bvh.occluded_batch(r, o), r)),
        ),
    ];
    let sets = [camera_rays(cam, n_rays), random_rays(b.min, b.max, n_rays)];
    let reps = 5;
    println!();
    println!("{name}: Embree entry points, Mrays/s, median of {reps} interleaved runs, batches of 256 rays");
    println!();
    println!("| entry point | camera, 1 thread | camera, 2 threads | incoherent, 1 thread | incoherent, 2 threads |");
    println!("|---|---|---|---|---|");
    // rate[mode][set * 2 + threads - 1][rep], and the same per CPU second
    let mut rate = vec![vec![Vec::new(); 4]; modes.len()];
    let mut cpu_rate = rate.clone();
    for _ in 0..reps {
        for (k, rays) in sets.iter().enumerate() {
            for threads in [1, 2] {
                for (m, (_, f)) in modes.iter().enumerate() {
                    let (w, c) = batch_rate(rays, threads, f.as_ref());
                    rate[m][k * 2 + threads - 1].push(w);
                    cpu_rate[m][k * 2 + threads - 1].push(c);
                }
            }
        }
    }
    for (m, (label, _)) in modes.iter().enumerate() {
        println!(
            "| {label} | {} |",
            rate[m]
                .iter()
                .map(|v| format!("{:.2}", median(v.clone())))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    println!();
    println!("The same per CPU second (Mrays per CPU-s, all threads' time summed):");
    println!();
    println!("| entry point | camera, 1 thread | camera, 2 threads | incoherent, 1 thread | incoherent, 2 threads |");
    println!("|---|---|---|---|---|");
    let rate = cpu_rate;
    for (m, (label, _)) in modes.iter().enumerate() {
        println!(
            "| {label} | {} |",
            rate[m]
                .iter()
                .map(|v| format!("{:.2}", median(v.clone())))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
}

/// An accelerator that records every ray it is asked about (one thread).
#[cfg(feature = "embree")]
struct Recorder<'a> {
    inner: &'a dyn Accel,
    rays: std::sync::Mutex<(Vec<Ray>, Vec<Ray>)>,
    /// The batches asked through the batch entry points, in order.
    batches: std::sync::Mutex<Vec<(BatchKind, Vec<Ray>)>>,
}

/// Which batch entry point a recorded batch came through.
#[cfg(feature = "embree")]
#[derive(Clone, Copy, PartialEq)]
enum BatchKind {
    Coherent,
    Closest,
    Shadow,
    /// The shadow rays of the camera hits (the batch after the camera batch).
    ShadowFirst,
}

#[cfg(feature = "embree")]
impl Accel for Recorder<'_> {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn intersect(&self, ray: &Ray) -> Option<caustica::geometry::Hit> {
        self.rays.lock().unwrap().0.push(*ray);
        self.inner.intersect(ray)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.rays.lock().unwrap().1.push(*ray);
        self.inner.occluded(ray)
    }
    fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<caustica::geometry::Hit>]) {
        self.rays.lock().unwrap().0.extend_from_slice(rays);
        let b = (BatchKind::Closest, rays.to_vec());
        self.batches.lock().unwrap().push(b);
        self.inner.intersect_batch(rays, hits)
    }
    fn intersect_batch_coherent(&self, rays: &[Ray], hits: &mut [Option<caustica::geometry::Hit>]) {
        self.rays.lock().unwrap().0.extend_from_slice(rays);
        let b = (BatchKind::Coherent, rays.to_vec());
        self.batches.lock().unwrap().push(b);
        self.inner.intersect_batch_coherent(rays, hits)
    }
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        self.rays.lock().unwrap().1.extend_from_slice(rays);
        let mut batches = self.batches.lock().unwrap();
        // The recording render runs on one thread: a shadow batch right
        // after the camera batch holds the camera hits' shadow rays.
        let first = matches!(batches.last(), Some((BatchKind::Coherent, _)));
        let kind = if first {
            BatchKind::ShadowFirst
        } else {
            BatchKind::Shadow
        };
        batches.push((kind, rays.to_vec()));
        drop(batches);
        self.inner.occluded_batch(rays, out)
    }
}

/// `REPLAY=1`: a `path` render against Embree alone on the render's own rays.
#[cfg(feature = "embree")]
fn replay() {
    use caustica::integrators::{path::Path, wavefront::WavefrontPath, Context, Integrator, Stats};
    use caustica::scene::light::Lights;
    let spp: u32 = std::env::var("SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16);
    let defines = [("res".to_string(), "128".to_string())];
    let scene =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-box.xml"), &defines)
            .expect("scenes/cornell-box.xml");
    let e = accel::build(Backend::Embree, &scene.geometries()).expect("embree");
    let lights = Lights::new(&scene);
    let path = Path {
        max_depth: u32::MAX,
        rr_depth: 5,
        hide_emitters: false,
    };
    let (w, h) = (scene.film.width, scene.film.height);
    let pixels: Vec<u32> = (0..w * h).collect();
    // One chunk of pixels, every sample of each, as the driver traces them.
    let render = |accel: &dyn Accel, chunk: &[u32]| -> (f32, Stats) {
        let ctx = Context {
            scene: &scene,
            accel,
            lights: &lights,
        };
        let mut st = Stats::default();
        let mut sum = 0.0f32;
        for &p in chunk {
            let (x, y) = (p % w, p / w);
            for i in 0..spp {
                let mut sampler = Sampler::new(0, p as u64, i as u64);
                let j = sampler.next_2d();
                let ray = scene
                    .camera
                    .generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32);
                sum += path.li(&ctx, &ray, &mut sampler, &mut st).x;
            }
        }
        (sum, st)
    };
    let rec = Recorder {
        inner: e.as_ref(),
        rays: Default::default(),
        batches: Default::default(),
    };
    let (_, st) = render(&rec, &pixels);
    let (closest, shadow) = rec.rays.into_inner().unwrap();
    assert_eq!(closest.len() as u64, st.rays);
    assert_eq!(shadow.len() as u64, st.shadow_rays);
    let n = (closest.len() + shadow.len()) as f64;
    println!(
        "Cornell box 128², {spp} spp: {} closest-hit and {} shadow rays ({:.2} per path)",
        closest.len(),
        shadow.len(),
        n / (pixels.len() as f64 * spp as f64)
    );
    let run_path = || {
        let s: f32 = pixels
            .par_chunks(256)
            .map(|c| render(e.as_ref(), c).0)
            .sum();
        std::hint::black_box(s);
    };
    let run_embree = || {
        let a = closest
            .par_chunks(256)
            .map(|c| c.iter().filter(|r| e.intersect(r).is_some()).count())
            .sum::<usize>();
        let b = shadow
            .par_chunks(256)
            .map(|c| c.iter().filter(|r| e.occluded(r)).count())
            .sum::<usize>();
        std::hint::black_box(a + b);
    };
    // The same samples through the wavefront (`li_batch`), as the render
    // driver hands them over: every sample of a chunk's pixels at once.
    let mut wf = WavefrontPath::new(path.clone());
    let wf_line = wf.prepare(&Context {
        scene: &scene,
        accel: e.as_ref(),
        lights: &lights,
    });
    let render_wf = |accel: &dyn Accel, chunk: &[u32]| -> (f32, Stats) {
        let ctx = Context {
            scene: &scene,
            accel,
            lights: &lights,
        };
        let mut st = Stats::default();
        let (rays, samplers) = pixel_samples(&scene.camera, (w, h), chunk, spp);
        let mut out = vec![Vec3::ZERO; rays.len()];
        wf.trace(&ctx, &rays, &samplers, &mut out, &mut st);
        (out.iter().map(|v| v.x).sum(), st)
    };
    let wf_rec = Recorder {
        inner: e.as_ref(),
        rays: Default::default(),
        batches: Default::default(),
    };
    let (_, wst) = render_wf(&wf_rec, &pixels);
    println!(
        "{wf_line}: {} closest-hit and {} shadow rays (scalar: {} and {})",
        wst.rays, wst.shadow_rays, st.rays, st.shadow_rays
    );
    // The wavefront's own batches (camera batch, later bounces, shadow
    // rays), replayed through each of Embree's batch entry points.
    let batches = wf_rec.batches.into_inner().unwrap();
    let n_wf = batches.iter().map(|b| b.1.len()).sum::<usize>() as f64;
    let es = caustica::accel::embree::EmbreeScene::build(&scene.geometries()).expect("embree");
    type Way<'a> = (&'a str, [Box<dyn Fn(&[Ray]) -> usize + Sync + 'a>; 4]);
    type HitsFn<'a> = &'a dyn Fn(&[Ray], &mut [Option<caustica::geometry::Hit>]);
    let hits = |f: HitsFn, r: &[Ray]| {
        let mut h = vec![None; r.len()];
        f(r, &mut h);
        h.iter().filter(|h| h.is_some()).count()
    };
    let occ = |f: &dyn Fn(&[Ray], &mut [bool]), r: &[Ray]| {
        let mut o = vec![false; r.len()];
        f(r, &mut o);
        o.iter().filter(|&&o| o).count()
    };
    let ways: Vec<Way> = vec![
        (
            "rtcIntersect1M / rtcOccluded1M, camera batch coherent",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream_coherent(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream(r, o), r)),
            ],
        ),
        (
            "rtcIntersect1M / rtcOccluded1M, all incoherent",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream(r, o), r)),
            ],
        ),
        (
            "rtcIntersect8 / rtcOccluded8",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_packets8(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_packets8(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_packets8(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_packets8(r, o), r)),
            ],
        ),
        (
            "camera batch coherent 1M, then rtcIntersect8 / rtcOccluded8",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream_coherent(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_packets8(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_packets8(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_packets8(r, o), r)),
            ],
        ),
        (
            "rtcIntersect1M / rtcOccluded1M, camera batch and its shadow batch coherent",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream_coherent(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream_coherent(r, o), r)),
            ],
        ),
        (
            "rtcIntersect1M / rtcOccluded1M, camera batch and every shadow batch coherent",
            [
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream_coherent(r, h), r)),
                Box::new(|r: &[Ray]| hits(&|r, h| es.intersect_stream(r, h), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream_coherent(r, o), r)),
                Box::new(|r: &[Ray]| occ(&|r, o| es.occluded_stream_coherent(r, o), r)),
            ],
        ),
    ];
    let run_way = |w: &Way| {
        let k = batches
            .par_iter()
            .map(|(kind, r)| match kind {
                BatchKind::Coherent => w.1[0](r),
                BatchKind::Closest => w.1[1](r),
                BatchKind::Shadow => w.1[2](r),
                BatchKind::ShadowFirst => w.1[3](r),
            })
            .sum::<usize>();
        std::hint::black_box(k);
    };
    let run_wf = || {
        let s: f32 = pixels
            .par_chunks(256)
            .map(|c| render_wf(e.as_ref(), c).0)
            .sum();
        std::hint::black_box(s);
    };
    let reps = 5;
    println!();
    println!(
        "Embree alone on the wavefront's {} batches ({n_wf} rays), median of {reps}:",
        batches.len()
    );
    println!();
    println!("| entry points | threads | Mrays/s (wall) | Mrays per CPU-s |");
    println!("|---|---|---|---|");
    for threads in [1, 2] {
        let mut rw = vec![Vec::new(); ways.len()];
        let mut rc = rw.clone();
        for _ in 0..reps {
            for (k, w) in ways.iter().enumerate() {
                let (wall, cpu) = timed(threads, &|| run_way(w));
                rw[k].push(n_wf / wall / 1e6);
                rc[k].push(n_wf / cpu / 1e6);
            }
        }
        for (k, w) in ways.iter().enumerate() {
            println!(
                "| {} | {threads} | {:.2} | {:.2} |",
                w.0,
                median(rw[k].clone()),
                median(rc[k].clone())
            );
        }
    }
    println!();
    println!("| | threads | Mrays/s (wall) | Mrays per CPU-s |");
    println!("|---|---|---|---|");
    for threads in [1, 2] {
        let (mut pw, mut pc, mut ew, mut ec) = (vec![], vec![], vec![], vec![]);
        let (mut fw, mut fc) = (vec![], vec![]);
        for _ in 0..reps {
            let (w, c) = timed(threads, &run_path);
            pw.push(n / w / 1e6);
            pc.push(n / c / 1e6);
            let (w, c) = timed(threads, &run_embree);
            ew.push(n / w / 1e6);
            ec.push(n / c / 1e6);
            let (w, c) = timed(threads, &run_wf);
            fw.push(n / w / 1e6);
            fc.push(n / c / 1e6);
        }
        let (pw, pc, ew, ec) = (median(pw), median(pc), median(ew), median(ec));
        let (fw, fc) = (median(fw), median(fc));
        println!("| `path` render | {threads} | {pw:.2} | {pc:.2} |");
        println!("| Embree alone, same rays | {threads} | {ew:.2} | {ec:.2} |");
        println!(
            "| ratio render / Embree | {threads} | {:.2} | {:.2} |",
            pw / ew,
            pc / ec
        );
        println!("| wavefront `path` render | {threads} | {fw:.2} | {fc:.2} |");
        println!(
            "| ratio wavefront render / Embree | {threads} | {:.2} | {:.2} |",
            fw / ew,
            fc / ec
        );
    }
}

fn main() {
    #[cfg(feature = "embree")]
    if std::env::var("SPHERE_COUNT").is_ok() {
        sphere_count::sphere_count();
        return;
    }
    #[cfg(feature = "embree")]
    if std::env::var("ENTRY16").is_ok() {
        entry16::entry16();
        return;
    }
    #[cfg(feature = "embree")]
    if std::env::var("REPLAY").is_ok() {
        replay();
        return;
    }
    if std::env::var("ENTRY_ONLY").is_ok() {
        #[cfg(feature = "embree")]
        if let Ok(scene) =
            caustica::scene::load_scene(std::path::Path::new("scenes/cornell-box.xml"), &[])
        {
            entry_points("Cornell box", &scene.geometries(), &scene.camera, 1 << 20);
        }
        return;
    }
    let n_rays: usize = std::env::var("RAYS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1 << 20);
    println!(
        "rays per measurement: {n_rays}; Mrays/s as Embree / BVH (ratio Embree÷BVH), best of 3"
    );
    println!();
    println!("| scene | triangles | build Embree / BVH | camera, 1 thread | camera, 2 threads | incoherent, 1 thread | incoherent, 2 threads |");
    println!("|---|---|---|---|---|---|---|");
    if let Ok(scene) =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-box.xml"), &[])
    {
        study("Cornell box", &scene.geometries(), &scene.camera, n_rays);
        #[cfg(feature = "embree")]
        entry_points("Cornell box", &scene.geometries(), &scene.camera, n_rays);
    }
    let look = |o: Vec3| {
        Camera::new(
            {
                // Mitsuba's lookat: columns (left, up, dir, origin).
                let dir = (Vec3::ZERO - o).normalize();
                let left = Vec3::Y.cross(dir).normalize();
                let up = dir.cross(left);
                Mat4::from_cols(
                    left.extend(0.0),
                    up.extend(0.0),
                    dir.extend(0.0),
                    o.extend(1.0),
                )
            },
            40.0,
            FovAxis::X,
            512,
            512,
            0.01,
            1e4,
        )
        .unwrap()
    };
    let sphere = Geometry::Mesh(uv_sphere(708, 708));
    study(
        "tessellated sphere",
        &[&sphere],
        &look(Vec3::new(0.0, 0.5, 3.0)),
        n_rays,
    );
    let soup = Geometry::Mesh(random_triangles(1_000_000));
    study(
        "random small triangles",
        &[&soup],
        &look(Vec3::new(0.0, 0.5, 3.5)),
        n_rays,
    );
}
