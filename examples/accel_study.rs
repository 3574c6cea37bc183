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
        let (mut rays, mut samplers) = (Vec::new(), Vec::new());
        for &p in chunk {
            let (x, y) = (p % w, p / w);
            for i in 0..spp {
                let mut sampler = Sampler::new(0, p as u64, i as u64);
                let j = sampler.next_2d();
                rays.push(
                    scene
                        .camera
                        .generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32),
                );
                samplers.push(sampler);
            }
        }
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

/// `ENTRY16=1`: Embree's entry points and build settings on a render's own
/// rays (`SCENE`, default `scenes/cornell-box.xml`, at 128², `SPP` samples,
/// default 8): the wavefront `path`'s batches as it hands them to
/// [`Accel`] (or, where the scene runs the scalar loop, its rays in the
/// order traced, 256 at a time), replayed through `rtcIntersect1` /
/// `rtcOccluded1`, the `1M` streams (incoherent context, and the coherent
/// one for the camera batch), the 4-, 8- and 16-wide packets, and the
/// streams on scenes built with other device configurations (`isa=`),
/// build qualities and scene flags. Rows name main's entry points on
/// main's high-quality scene unless they say otherwise. `REPS` interleaved repetitions
/// (default 7) on 1 and 2 threads; wall Mrays/s, median and range; and per
/// way the number of rays whose answer differs from `rtcIntersect1`'s in
/// any bit.
#[cfg(feature = "embree")]
fn entry16() {
    use caustica::accel::embree::{embree_runs_avx512, BuildQuality, EmbreeScene, EmbreeTuning};
    use caustica::geometry::Hit;
    use caustica::integrators::{path::Path, wavefront::WavefrontPath, Context, Stats};
    use caustica::scene::light::Lights;
    let env = |k: &str, d: u32| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (spp, reps) = (env("SPP", 8), env("REPS", 7) as usize);
    let file = std::env::var("SCENE").unwrap_or_else(|_| "scenes/cornell-box.xml".into());
    let defines = [("res".to_string(), "128".to_string())];
    let scene = caustica::scene::load_scene(std::path::Path::new(&file), &defines).expect(&file);
    let geoms = scene.geometries();
    // Main's scene: high build quality (this branch's default is low),
    // spheres in Embree (this branch's default tests a few analytically).
    let e = EmbreeScene::build_tuned(
        &geoms,
        &EmbreeTuning {
            quality: BuildQuality::High,
            analytic_spheres_max: 0,
            ..EmbreeTuning::default()
        },
    )
    .expect("embree");
    let lights = Lights::new(&scene);
    let path = Path {
        max_depth: u32::MAX,
        rr_depth: 5,
        hide_emitters: false,
    };
    let (w, h) = (scene.film.width, scene.film.height);
    let rec = Recorder {
        inner: &e,
        rays: Default::default(),
        batches: Default::default(),
    };
    let ctx = Context {
        scene: &scene,
        accel: &rec,
        lights: &lights,
    };
    let mut wf = WavefrontPath::new(path.clone());
    let line = wf.prepare(&ctx);
    let mut st = Stats::default();
    // Chunks of 256 pixels, every sample of each, as the render driver
    // hands them over.
    let pixels: Vec<u32> = (0..w * h).collect();
    for chunk in pixels.chunks(256) {
        let (mut rays, mut samplers) = (Vec::new(), Vec::new());
        for &p in chunk {
            let (x, y) = (p % w, p / w);
            for i in 0..spp {
                let mut sampler = Sampler::new(0, p as u64, i as u64);
                let j = sampler.next_2d();
                rays.push(
                    scene
                        .camera
                        .generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32),
                );
                samplers.push(sampler);
            }
        }
        let mut out = vec![Vec3::ZERO; rays.len()];
        wf.trace(&ctx, &rays, &samplers, &mut out, &mut st);
    }
    let mut batches = rec.batches.into_inner().unwrap();
    let (closest, shadow) = rec.rays.into_inner().unwrap();
    let batched: usize = batches.iter().map(|b| b.1.len()).sum();
    if batched == 0 {
        // The scalar loop: its rays in the order traced, 256 at a time.
        for c in closest.chunks(256) {
            batches.push((BatchKind::Closest, c.to_vec()));
        }
        for c in shadow.chunks(256) {
            batches.push((BatchKind::Shadow, c.to_vec()));
        }
    }
    let n: usize = batches.iter().map(|b| b.1.len()).sum();
    let count = |k: BatchKind| {
        batches
            .iter()
            .filter(|b| b.0 == k)
            .map(|b| b.1.len())
            .sum::<usize>()
    };
    println!(
        "{file} 128², {spp} spp, {line}: {} batches, {n} rays ({} camera, {} other closest-hit, {} shadow){}",
        batches.len(),
        count(BatchKind::Coherent),
        count(BatchKind::Closest),
        count(BatchKind::Shadow) + count(BatchKind::ShadowFirst),
        if batched == 0 {
            " (scalar loop's rays, 256 at a time)"
        } else {
            ""
        }
    );
    let tuned = |device_config: &str, quality, robust, compact| {
        EmbreeScene::build_tuned(
            &geoms,
            &EmbreeTuning {
                device_config: device_config.into(),
                quality,
                robust,
                compact,
                analytic_spheres_max: 0,
            },
        )
        .expect("embree")
    };
    if std::env::var("VERBOSE").is_ok() {
        // Embree's own account of the device and of each build.
        for q in [BuildQuality::High, BuildQuality::Medium, BuildQuality::Low] {
            println!("--- build quality {q:?}, verbose=2");
            drop(tuned("verbose=2", q, false, false));
        }
        return;
    }
    let avx2 = tuned("isa=avx2", BuildQuality::High, false, false);
    let avx512 = tuned("isa=avx512", BuildQuality::High, false, false);
    let sse42 = tuned("isa=sse4.2", BuildQuality::High, false, false);
    let medium = tuned("", BuildQuality::Medium, false, false);
    let low = tuned("", BuildQuality::Low, false, false);
    let robust = tuned("", BuildQuality::High, true, false);
    let compact = tuned("", BuildQuality::High, false, true);

    type HitsFn<'a> = Box<dyn Fn(&[Ray], &mut [Option<Hit>]) + Sync + 'a>;
    type OccFn<'a> = Box<dyn Fn(&[Ray], &mut [bool]) + Sync + 'a>;
    // (label, camera batch, other closest-hit batches, shadow batches)
    type Way<'a> = (String, HitsFn<'a>, HitsFn<'a>, OccFn<'a>);
    let one = |s: &'static EmbreeScene| -> (HitsFn, OccFn) {
        (
            Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| {
                for (r, h) in r.iter().zip(h.iter_mut()) {
                    *h = s.intersect(r);
                }
            }),
            Box::new(move |r: &[Ray], o: &mut [bool]| {
                for (r, o) in r.iter().zip(o.iter_mut()) {
                    *o = s.occluded(r);
                }
            }),
        )
    };
    // The scenes live to the end of the program; leaking them gives the
    // closures a 'static borrow.
    let leak = |s: EmbreeScene| -> &'static EmbreeScene { Box::leak(Box::new(s)) };
    let e: &'static EmbreeScene = leak(e);
    let stream = |label: &str, s: &'static EmbreeScene, coherent_camera: bool| -> Way {
        (
            label.to_string(),
            if coherent_camera {
                Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| s.intersect_stream_coherent(r, h))
            } else {
                Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| s.intersect_stream(r, h))
            },
            Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| s.intersect_stream(r, h)),
            Box::new(move |r: &[Ray], o: &mut [bool]| s.occluded_stream(r, o)),
        )
    };
    let mut ways: Vec<Way> = Vec::new();
    {
        let (a, o) = one(e);
        let (b, _) = one(e);
        ways.push(("rtcIntersect1 / rtcOccluded1".into(), a, b, o));
    }
    ways.push(stream(
        "rtcIntersect1M / rtcOccluded1M, incoherent",
        e,
        false,
    ));
    ways.push(stream("1M, camera batch coherent (main)", e, true));
    ways.push((
        "rtcIntersect4 / rtcOccluded4".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets4(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets4(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| e.occluded_packets4(r, o)),
    ));
    ways.push((
        "rtcIntersect8 / rtcOccluded8".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets8(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets8(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| e.occluded_packets8(r, o)),
    ));
    ways.push((
        "rtcIntersect16 / rtcOccluded16".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| e.occluded_packets16(r, o)),
    ));
    ways.push((
        "1M coherent camera, then rtcIntersect16 / rtcOccluded16".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_stream_coherent(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| e.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| e.occluded_packets16(r, o)),
    ));
    let low: &'static EmbreeScene = leak(low);
    // What the `Accel` trait's batch methods choose on this machine.
    let via_trait = |label: &str, s: &'static EmbreeScene| -> Way {
        (
            format!(
                "{label} (`Accel` batch methods: {})",
                if embree_runs_avx512("") {
                    "16-wide packets"
                } else {
                    "streams"
                }
            ),
            Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| s.intersect_batch_coherent(r, h)),
            Box::new(move |r: &[Ray], h: &mut [Option<Hit>]| s.intersect_batch(r, h)),
            Box::new(move |r: &[Ray], o: &mut [bool]| s.occluded_batch(r, o)),
        )
    };
    ways.push(via_trait("this branch, high quality", e));
    ways.push(via_trait(
        "this branch, low quality, spheres in Embree",
        low,
    ));
    // The default build: low quality, a few spheres analytic.
    let default: &'static EmbreeScene = leak(EmbreeScene::build(&geoms).expect("embree"));
    let analytic_way = ways.len();
    ways.push(via_trait(
        "this branch's default: low quality, analytic spheres",
        default,
    ));
    ways.push((
        "build quality low, 1M coherent camera, then rtcIntersect16 / rtcOccluded16".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| low.intersect_stream_coherent(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| low.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| low.occluded_packets16(r, o)),
    ));
    let avx2: &'static EmbreeScene = leak(avx2);
    ways.push(stream("main's streams, device isa=avx2", avx2, true));
    ways.push((
        "device isa=avx2, rtcIntersect8 / rtcOccluded8".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| avx2.intersect_packets8(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| avx2.intersect_packets8(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| avx2.occluded_packets8(r, o)),
    ));
    ways.push((
        "device isa=avx2, rtcIntersect16 / rtcOccluded16".into(),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| avx2.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], h: &mut [Option<Hit>]| avx2.intersect_packets16(r, h)),
        Box::new(|r: &[Ray], o: &mut [bool]| avx2.occluded_packets16(r, o)),
    ));
    ways.push(stream(
        "main's streams, device isa=avx512",
        leak(avx512),
        true,
    ));
    ways.push(stream(
        "main's streams, device isa=sse4.2",
        leak(sse42),
        true,
    ));
    ways.push(stream(
        "main's streams, build quality medium",
        leak(medium),
        true,
    ));
    ways.push(stream("main's streams, build quality low", low, true));
    ways.push(stream(
        "main's streams, RTC_SCENE_FLAG_ROBUST",
        leak(robust),
        true,
    ));
    ways.push(stream(
        "main's streams, RTC_SCENE_FLAG_COMPACT",
        leak(compact),
        true,
    ));

    let run = |way: &Way, keep: bool| -> Vec<(Vec<Option<Hit>>, Vec<bool>)> {
        batches
            .par_iter()
            .map(|(kind, r)| {
                let (mut hits, mut occ) = (vec![None; r.len()], vec![false; r.len()]);
                match kind {
                    BatchKind::Coherent => way.1(r, &mut hits),
                    BatchKind::Closest => way.2(r, &mut hits),
                    BatchKind::Shadow | BatchKind::ShadowFirst => way.3(r, &mut occ),
                }
                if keep {
                    (hits, occ)
                } else {
                    std::hint::black_box((hits, occ));
                    (Vec::new(), Vec::new())
                }
            })
            .collect()
    };
    // Answers against rtcIntersect1's, bit for bit (Hit's PartialEq
    // compares f32 fields by value; -0 vs 0 aside, the same as bits).
    let reference = run(&ways[0], true);
    let main_ref = run(&ways[2], true);
    let diff_against = |reference: &Vec<(Vec<Option<Hit>>, Vec<bool>)>| -> Vec<usize> {
        ways.iter()
            .map(|w| {
                run(w, true)
                    .iter()
                    .zip(reference)
                    .map(|(a, b)| {
                        let h = a.0.iter().zip(&b.0).filter(|(x, y)| match (x, y) {
                            (Some(x), Some(y)) => {
                                (
                                    x.t.to_bits(),
                                    x.u.to_bits(),
                                    x.v.to_bits(),
                                    x.ng.to_array().map(f32::to_bits),
                                    x.geom_id,
                                    x.prim_id,
                                ) != (
                                    y.t.to_bits(),
                                    y.u.to_bits(),
                                    y.v.to_bits(),
                                    y.ng.to_array().map(f32::to_bits),
                                    y.geom_id,
                                    y.prim_id,
                                )
                            }
                            (x, y) => x.is_some() != y.is_some(),
                        });
                        h.count() + a.1.iter().zip(&b.1).filter(|(x, y)| x != y).count()
                    })
                    .sum()
            })
            .collect()
    };
    if let Ok(k) = std::env::var("DUMP") {
        // The first differing answers of way `k` against main's and
        // rtcIntersect1's.
        let k: usize = k.parse().unwrap_or(0);
        let mine = run(&ways[k], true);
        let mut shown = 0;
        for (bi, ((a, b), c)) in mine.iter().zip(&main_ref).zip(&reference).enumerate() {
            for (i, (x, y)) in a.0.iter().zip(&b.0).enumerate() {
                if x != y && shown < 12 {
                    shown += 1;
                    println!("batch {bi} ray {i}: {:?}\n  way: {x:?}\n  main: {y:?}\n  rtcIntersect1: {:?}", batches[bi].1[i], c.0[i]);
                }
            }
            for (i, (x, y)) in a.1.iter().zip(&b.1).enumerate() {
                if x != y && shown < 12 {
                    shown += 1;
                    println!(
                        "batch {bi} shadow ray {i}: {:?} way {x} main {y} one {}",
                        batches[bi].1[i], c.1[i]
                    );
                }
            }
        }
    }
    let diffs = diff_against(&reference);
    let diffs_main = diff_against(&main_ref);
    {
        // The analytic spheres' answers against main's (Embree's spheres):
        // the same ids, `t` within a relative tolerance.
        let mine = run(&ways[analytic_way], true);
        let (mut hits, mut ids, mut hit_miss, mut occ) = (0usize, 0usize, 0usize, 0usize);
        let (mut sphere_dt, mut tri_dt, mut spheres) = (0f32, 0f32, 0usize);
        let (mut worst_t, mut over) = (0f32, 0usize);
        for (a, b) in mine.iter().zip(&main_ref) {
            for (x, y) in a.0.iter().zip(&b.0) {
                match (x, y) {
                    (Some(x), Some(y)) => {
                        hits += 1;
                        if (x.geom_id, x.prim_id) != (y.geom_id, y.prim_id) {
                            ids += 1;
                            continue;
                        }
                        let dt = (x.t - y.t).abs() / y.t.abs().max(f32::MIN_POSITIVE);
                        if matches!(
                            scene.shapes[x.geom_id as usize].geometry,
                            Geometry::Sphere { .. }
                        ) {
                            spheres += 1;
                            over += (dt > 1e-5) as usize;
                            if dt > sphere_dt {
                                (sphere_dt, worst_t) = (dt, y.t);
                            }
                        } else {
                            tri_dt = tri_dt.max(dt);
                        }
                    }
                    (x, y) => hit_miss += (x.is_some() != y.is_some()) as usize,
                }
            }
            occ += a.1.iter().zip(&b.1).filter(|(x, y)| x != y).count();
        }
        println!(
            "analytic spheres vs main's Embree spheres: {hits} hits both ({spheres} on spheres), \
             {ids} on other primitives, {hit_miss} hit/miss, {occ} shadow answers differing; \
             max relative t difference on spheres {sphere_dt:.3e} (at t = {worst_t:.3e}; \
             {over} above 1e-5), on triangles {tri_dt:.3e}"
        );
    }
    // rate[way][threads - 1][rep], wall Mrays/s, interleaved.
    let mut rate = vec![vec![Vec::new(); 2]; ways.len()];
    for _ in 0..reps {
        for threads in [1, 2] {
            for (k, way) in ways.iter().enumerate() {
                let (wall, _) = timed(threads, &|| {
                    run(way, false);
                });
                rate[k][threads - 1].push(n as f64 / wall / 1e6);
            }
        }
    }
    println!();
    println!("| entry point / setting | 1 thread, Mrays/s (min-max) | 2 threads (min-max) | vs main, 1 / 2 threads | rays differing from rtcIntersect1 / from main |");
    println!("|---|---|---|---|---|");
    let med: Vec<[f64; 2]> = rate
        .iter()
        .map(|r| [median(r[0].clone()), median(r[1].clone())])
        .collect();
    for (k, way) in ways.iter().enumerate() {
        let lo_hi = |v: &Vec<f64>| {
            let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = v.iter().cloned().fold(0.0, f64::max);
            format!("{lo:.2}-{hi:.2}")
        };
        println!(
            "| {} | {:.2} ({}) | {:.2} ({}) | {:.2} / {:.2} | {} / {} |",
            way.0,
            med[k][0],
            lo_hi(&rate[k][0]),
            med[k][1],
            lo_hi(&rate[k][1]),
            med[k][0] / med[2][0],
            med[k][1] / med[2][1],
            diffs[k],
            diffs_main[k]
        );
    }
}

/// One pass of [`sphere_count`]'s queries: `rays` through
/// [`Accel::intersect_batch`] and `shadows` through
/// [`Accel::occluded_batch`], 256 at a time; the number of hits and of
/// blocked shadow rays. Not inlined, so that `valgrind --tool=callgrind
/// --toggle-collect='*sphere_count_queries*'` counts these alone.
#[cfg(feature = "embree")]
#[inline(never)]
fn sphere_count_queries(s: &dyn Accel, rays: &[Ray], shadows: &[Ray]) -> (usize, usize) {
    let (mut hits, mut occ) = ([None; 256], [false; 256]);
    let (mut nh, mut no) = (0, 0);
    for c in rays.chunks(256) {
        s.intersect_batch(c, &mut hits[..c.len()]);
        nh += hits[..c.len()].iter().filter(|h| h.is_some()).count();
    }
    for c in shadows.chunks(256) {
        s.occluded_batch(c, &mut occ[..c.len()]);
        no += occ[..c.len()].iter().filter(|&&o| o).count();
    }
    (nh, no)
}

/// `SPHERE_COUNT=1`: where analytic spheres stop paying. The glass box's
/// room (`scenes/cornell-both-maps.xml` without its spheres) with `N`
/// spheres of radius 0.12 on a jittered grid inside it (`NS`, default
/// `1,2,4,8,16,32,64`), built with the spheres analytic and in Embree
/// (`MODE=analytic|embree`, default both); `RAYS` (default 20,000)
/// closest-hit rays from uniform points in the room in uniform directions
/// and as many shadow rays from them to uniform points of the light,
/// through the batch methods ([`sphere_count_queries`]). Prints wall
/// Mrays/s (interleaved, `REPS`, default 5, median) and, under callgrind
/// with `--toggle-collect='*sphere_count_queries*'`, the instruction count
/// is per N and mode (run one `NS`/`MODE` pair per process, `REPS=1`).
#[cfg(feature = "embree")]
fn sphere_count() {
    use caustica::accel::embree::{EmbreeScene, EmbreeTuning};
    let env = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (n_rays, reps) = (env("RAYS", 20_000), env("REPS", 5));
    let ns: Vec<usize> = std::env::var("NS")
        .unwrap_or_else(|_| "1,2,4,8,16,32,64".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let mode = std::env::var("MODE").unwrap_or_default();
    let scene =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-both-maps.xml"), &[])
            .expect("scenes/cornell-both-maps.xml");
    let room: Vec<&Geometry> = scene
        .geometries()
        .into_iter()
        .filter(|g| !matches!(g, Geometry::Sphere { .. }))
        .collect();
    let mut sm = Sampler::new(77, 0, 0);
    let mut in_room = || Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 1.9 - 0.95;
    let rays: Vec<Ray> = (0..n_rays)
        .map(|i| {
            let mut s = Sampler::new(78, i as u64, 0);
            Ray::new(in_room(), warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect();
    let shadows: Vec<Ray> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut s = Sampler::new(79, i as u64, 0);
            let p = Vec3::new(0.5 * s.next_1d() - 0.25, 0.99, 0.4 * s.next_1d() - 0.2);
            let mut sh = Ray::new(r.o, p - r.o);
            sh.tmax = 1.0 - 1e-3;
            sh
        })
        .collect();
    println!(
        "| spheres | mode | hits | shadow rays blocked | Mrays/s 1 thread (median of {reps}) |"
    );
    println!("|---|---|---|---|---|");
    for &n in &ns {
        // A jittered k x k x k grid, the first n cells.
        let k = (n as f64).cbrt().ceil() as usize;
        let mut sj = Sampler::new(80, n as u64, 0);
        let balls: Vec<Geometry> = (0..n)
            .map(|i| {
                let cell = Vec3::new((i % k) as f32, ((i / k) % k) as f32, (i / (k * k)) as f32);
                let j = Vec3::new(sj.next_1d(), sj.next_1d(), sj.next_1d());
                Geometry::Sphere {
                    center: (cell + 0.25 + 0.5 * j) / k as f32 * 1.7 - 0.85,
                    radius: 0.12,
                }
            })
            .collect();
        let mut geoms = room.clone();
        geoms.extend(balls.iter());
        let modes: Vec<(&str, usize)> = [("analytic", usize::MAX), ("embree", 0)]
            .into_iter()
            .filter(|(m, _)| mode.is_empty() || mode == *m)
            .collect();
        let scenes: Vec<(&str, EmbreeScene)> = modes
            .iter()
            .map(|&(m, max)| {
                let tuning = EmbreeTuning {
                    quality: caustica::accel::embree::default_quality(&geoms),
                    analytic_spheres_max: max,
                    ..EmbreeTuning::default()
                };
                (
                    m,
                    EmbreeScene::build_tuned(&geoms, &tuning).expect("embree"),
                )
            })
            .collect();
        let mut rates = vec![Vec::new(); scenes.len()];
        let mut counts = vec![(0, 0); scenes.len()];
        for _ in 0..reps {
            for (k, (_, s)) in scenes.iter().enumerate() {
                let t0 = Instant::now();
                counts[k] = sphere_count_queries(s, &rays, &shadows);
                rates[k].push(2.0 * n_rays as f64 / t0.elapsed().as_secs_f64() / 1e6);
            }
        }
        for (k, (m, _)) in scenes.iter().enumerate() {
            println!(
                "| {n} | {m} | {} | {} | {:.2} |",
                counts[k].0,
                counts[k].1,
                median(rates[k].clone())
            );
        }
    }
}

fn main() {
    #[cfg(feature = "embree")]
    if std::env::var("SPHERE_COUNT").is_ok() {
        sphere_count();
        return;
    }
    #[cfg(feature = "embree")]
    if std::env::var("ENTRY16").is_ok() {
        entry16();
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
