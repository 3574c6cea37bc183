//! Scenes built in code for whole-system tests (no scene file involved).
#![allow(dead_code)]

use glam::{Mat4, Vec3};

use caustica::accel::{self, Accel, Backend};
use caustica::film::Image;
use caustica::integrators::{self, Context};
use caustica::render::{render, render_with, RenderOptions, RenderResult, RenderSettings};
use caustica::scene::camera::FovAxis;
use caustica::scene::light::Lights;
use caustica::scene::*;

/// Mitsuba's lookat: camera-to-world with columns (left, up, dir, origin).
pub fn lookat(origin: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let dir = (target - origin).normalize();
    let left = up.cross(dir).normalize();
    let new_up = dir.cross(left);
    Mat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    )
}

/// An axis-aligned square in z = `z` of half-size `h` centred at (cx, cy);
/// normal +z (or -z with `down`).
pub fn square(cx: f32, cy: f32, z: f32, h: f32, down: bool) -> Geometry {
    let p = vec![
        Vec3::new(cx - h, cy - h, z),
        Vec3::new(cx + h, cy - h, z),
        Vec3::new(cx + h, cy + h, z),
        Vec3::new(cx - h, cy + h, z),
    ];
    let indices = if down {
        vec![[0, 2, 1], [0, 3, 2]]
    } else {
        vec![[0, 1, 2], [0, 2, 3]]
    };
    Geometry::Mesh(TriangleMesh {
        positions: p,
        indices,
        ..Default::default()
    })
}

pub fn shape(geometry: Geometry, bsdf: usize, emitter: Option<usize>) -> Shape {
    Shape {
        geometry,
        bsdf,
        emitter,
        flip_normals: false,
        name: "test".into(),
    }
}

/// A camera at `origin` looking at `target`, `fov` degrees along x.
pub fn camera(origin: Vec3, target: Vec3, up: Vec3, fov: f32, w: u32, h: u32) -> Camera {
    Camera::new(lookat(origin, target, up), fov, FovAxis::X, w, h, 1e-3, 1e6).unwrap()
}

pub fn scene(
    shapes: Vec<Shape>,
    bsdfs: Vec<Bsdf>,
    emitters: Vec<Emitter>,
    cam: Camera,
    w: u32,
    h: u32,
) -> Scene {
    Scene {
        shapes,
        bsdfs,
        emitters,
        camera: cam,
        // Box: these scenes' expectations are per-pixel means.
        film: Film::new(w, h, caustica::film::RFilter::Box),
        sampler: SamplerSpec::default(),
        integrator: IntegratorSpec::default(),
        source: None,
        media: Default::default(),
        embree_use_robust_intersections: false,
    }
}

pub fn backends() -> Vec<Backend> {
    if cfg!(feature = "embree") {
        vec![Backend::Embree, Backend::Bvh]
    } else {
        vec![Backend::Bvh]
    }
}

pub fn build(scene: &Scene, backend: Backend) -> Box<dyn Accel + '_> {
    accel::build_for_scene(backend, scene).unwrap()
}

/// What a whole render produced.
pub struct Run {
    pub img: Image,
    pub stats: integrators::Stats,
    /// The integrator's render-log lines (what it built and why).
    pub log: Vec<String>,
    /// The integrator's `--report` JSON.
    pub report: serde_json::Value,
}

/// Preprocess and render `scene` with its own integrator on the current
/// rayon pool, as the CLI does.
pub fn render_run(scene: &Scene, backend: Backend, spp: u32, seed: u64) -> Run {
    let acc = build(scene, backend);
    let lights = Lights::new(scene);
    let ctx = Context {
        scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&scene.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, seed, &mut log).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let r = render(
        &ctx,
        integ.as_ref(),
        &RenderOptions {
            spp,
            seed,
            progress: false,
        },
        &cancel,
    );
    Run {
        img: r.film.image(),
        stats: r.stats,
        log,
        report: integ.report(),
    }
}

/// [`render_run`]'s image and counters.
pub fn render_image(
    scene: &Scene,
    backend: Backend,
    spp: u32,
    seed: u64,
) -> (Image, integrators::Stats) {
    let r = render_run(scene, backend, spp, seed);
    (r.img, r.stats)
}

/// Run `f` on a rayon pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

/// An icosphere (subdivided icosahedron) of radius `r`, closed, wound
/// outward.
pub fn icosphere(levels: u32, r: f32) -> TriangleMesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut cache = std::collections::HashMap::new();
        let mut g = Vec::new();
        for [a, b, c] in f {
            let mut mid = |x: u32, y: u32| {
                *cache.entry((x.min(y), x.max(y))).or_insert_with(|| {
                    p.push(((p[x as usize] + p[y as usize]) * 0.5).normalize());
                    p.len() as u32 - 1
                })
            };
            let ab = mid(a, b);
            let bc = mid(b, c);
            let ca = mid(c, a);
            g.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = g;
    }
    TriangleMesh {
        positions: p.into_iter().map(|v| v * r).collect(),
        indices: f,
        ..Default::default()
    }
}

/// An icosphere of radius `r` wound inward (normals toward the centre).
pub fn icosphere_inward(levels: u32, r: f32) -> TriangleMesh {
    let mut m = icosphere(levels, r);
    for t in &mut m.indices {
        t.swap(1, 2);
    }
    m
}

/// The tile comparison against a Mitsuba image shared by
/// tests/bsdfs_mitsuba.rs and tests/plugins.rs: `a` and `b` are two
/// caustica renders with different seeds, `reference` Mitsuba's with 8x the
/// samples of their average. Per 8x8 tile and channel the average's mean
/// must match the reference's within 5 standard errors plus 1% of the value:
/// the standard error comes from the data (`a` and `b` differ by noise
/// alone, so `sum_p (a_p - b_p)^2 / (4 N^2)` estimates the variance of the
/// tile mean of their average; the reference's noise adds 1/8 of it), and
/// 5 sigma over 64 tiles x 3 channels leaves a false-alarm probability near
/// 1e-4 for a correct renderer (the seeds are fixed, so the test is
/// deterministic). The whole image's mean must agree within 1%. Returns the
/// worst tile's error over its tolerance.
pub fn assert_tiles_match(name: &str, a: &Image, b: &Image, reference: &Image) -> f64 {
    const TILE: u32 = 8;
    assert_eq!((a.width, a.height), (reference.width, reference.height));
    assert_eq!((b.width, b.height), (reference.width, reference.height));
    let tw = reference.width / TILE;
    let tiles = (tw * (reference.height / TILE)) as usize;
    let n = (TILE * TILE) as f64;
    let sums = |f: &dyn Fn(u32, u32, usize) -> f64| {
        let mut out = vec![[0.0f64; 3]; tiles];
        for y in 0..reference.height {
            for x in 0..reference.width {
                let t = &mut out[((y / TILE) * tw + x / TILE) as usize];
                for (c, v) in t.iter_mut().enumerate() {
                    *v += f(x, y, c);
                }
            }
        }
        out
    };
    let mean = |img: &Image| sums(&|x, y, c| img.get(x, y)[c] as f64 / n);
    let (ta, tb, tr) = (mean(a), mean(b), mean(reference));
    let tv = sums(&|x, y, c| {
        let d = (a.get(x, y)[c] - b.get(x, y)[c]) as f64;
        d * d / (4.0 * n * n)
    });
    let mut worst = 0.0f64;
    for t in 0..tiles {
        for c in 0..3 {
            let m = 0.5 * (ta[t][c] + tb[t][c]);
            let var = tv[t][c] * (1.0 + 1.0 / 8.0);
            let tol = 5.0 * var.sqrt() + 0.01 * tr[t][c].abs();
            let err = (m - tr[t][c]).abs();
            worst = worst.max(err / tol);
            assert!(
                err <= tol,
                "{name}: tile {t} ({}, {}) channel {c}: caustica {m} (renders {} and {}) vs Mitsuba {}; tolerance {tol}",
                (t as u32 % tw) * TILE,
                (t as u32 / tw) * TILE,
                ta[t][c],
                tb[t][c],
                tr[t][c]
            );
        }
    }
    let (ma, mb, mr) = (a.mean(), b.mean(), reference.mean());
    for c in 0..3 {
        let m = 0.5 * (ma[c] + mb[c]);
        assert!(
            ((m - mr[c]) / mr[c]).abs() < 0.01,
            "{name}: channel {c}: mean {m} vs Mitsuba {}",
            mr[c]
        );
    }
    worst
}

/// Runs `caustica render ARGS -o DIR/STEM.exr --report DIR/STEM.json`,
/// asserts that it succeeded (its stderr as the message otherwise) and
/// returns its stderr and the parsed report.
pub fn render_with_report(
    args: &[&str],
    dir: &std::path::Path,
    stem: &str,
) -> (String, serde_json::Value) {
    let rep = dir.join(format!("{stem}.json"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_caustica"))
        .arg("render")
        .args(args)
        .arg("-o")
        .arg(dir.join(format!("{stem}.exr")))
        .arg("--report")
        .arg(&rep)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    let v = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    (err, v)
}

/// Runs `cmd` to its end (as `Command::output` does) and measures how much
/// the machine's load stretched the run: the sum over the child's threads of
/// (time on a CPU + time runnable but waiting for one) / time on a CPU, from
/// Linux's `/proc/PID/task/TID/schedstat`, sampled every 10 ms. 1 on an idle
/// machine, about the number of runnable threads per core under load (10 at
/// a load of 20 on 2 cores). Where Linux does not tell it, 1.
///
/// A wall-clock bound's fixed slack (the tile or batch running at a
/// deadline, the write, the timer's granularity) is CPU work, so it takes
/// `stretch` times longer on a loaded machine: a test scales that slack by
/// the stretch its own run measured instead of assuming a quiet machine.
pub fn output_and_stretch(cmd: &mut std::process::Command) -> (std::process::Output, f64) {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the command starts");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let mut stretch = Stretch::new(child.id());
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for the command") {
            break s;
        }
        stretch.sample();
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let output = std::process::Output {
        status,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
    };
    (output, stretch.value())
}

/// The load stretch of a running process (see [`output_and_stretch`]):
/// call [`Stretch::sample`] every few milliseconds while it runs; a thread
/// that ends keeps its last sample.
pub struct Stretch {
    tasks: String,
    seen: std::collections::HashMap<String, (u64, u64)>,
}

impl Stretch {
    pub fn new(pid: u32) -> Stretch {
        Stretch {
            tasks: format!("/proc/{pid}/task"),
            seen: Default::default(),
        }
    }

    /// Reads each thread's (time on a CPU, time waiting for one).
    pub fn sample(&mut self) {
        if let Ok(dir) = std::fs::read_dir(&self.tasks) {
            for e in dir.flatten() {
                let f = e.path().join("schedstat");
                let Ok(text) = std::fs::read_to_string(&f) else {
                    continue;
                };
                let mut it = text.split_whitespace().map(|x| x.parse::<u64>().ok());
                if let (Some(Some(cpu)), Some(Some(wait))) = (it.next(), it.next()) {
                    self.seen
                        .insert(e.file_name().to_string_lossy().into_owned(), (cpu, wait));
                }
            }
        }
    }

    /// (cpu + wait) / cpu over the samples so far; 1 where Linux does not
    /// tell it (or nothing ran yet).
    pub fn value(&self) -> f64 {
        let (cpu, wait) = self
            .seen
            .values()
            .fold((0u64, 0u64), |(c, w), &(a, b)| (c + a, w + b));
        if cpu > 0 {
            (cpu + wait) as f64 / cpu as f64
        } else {
            1.0
        }
    }
}

/// A scratch directory under the system's temp dir, named after the test
/// file's `prefix`, `name` and the process id, made empty on creation and
/// removed on drop.
pub struct TempDir(pub std::path::PathBuf);

impl TempDir {
    pub fn new(prefix: &str, name: &str) -> TempDir {
        let d =
            std::env::temp_dir().join(format!("caustica-{prefix}-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
}

impl std::ops::Deref for TempDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TempDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A scene from XML text (relative paths against `dir`); the XML is shown
/// if it does not load.
pub fn load_xml(xml: &str, dir: &std::path::Path) -> Scene {
    load_scene_str(xml, dir, &[]).unwrap_or_else(|e| panic!("{e}\n{xml}"))
}

/// A `.vol` file of `n^3` voxels over the unit cube with values `f(x, y, z)`
/// at the voxel centres, written as `name` in a temp folder of its own
/// (removed when the returned file is dropped).
pub fn write_vol(name: &str, n: u32, f: impl Fn(f32, f32, f32) -> f32) -> TempFile {
    let mut data = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let c = |i: u32| (i as f32 + 0.5) / n as f32;
                data.push(f(c(x), c(y), c(z)));
            }
        }
    }
    let bytes = caustica::media::grid::vol_bytes([n; 3], 1, (Vec3::ZERO, Vec3::ONE), &data);
    let dir = TempDir::new("vol", name);
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    TempFile { path, _dir: dir }
}

/// A file in a [`TempDir`] of its own, removed with it on drop; derefs to
/// the file's path.
pub struct TempFile {
    path: std::path::PathBuf,
    _dir: TempDir,
}

impl std::ops::Deref for TempFile {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.path
    }
}

/// relMSE (the project's weights) over rows `y0..y1` only (a crop of
/// whole rows, e.g. the floor under a caustic).
pub fn relmse_rows(img: &Image, reference: &Image, y0: u32, y1: u32) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for y in y0..y1 {
        for x in 0..img.width {
            let (a, b) = (img.get(x, y), reference.get(x, y));
            for c in 0..3 {
                let r = b[c] as f64;
                sum += (a[c] as f64 - r).powi(2) / (r * r + caustica::report::RELMSE_EPSILON);
                n += 1;
            }
        }
    }
    sum / n as f64
}

/// Mean of every pixel of `img`, per channel (f64 sums).
pub fn image_mean(img: &caustica::film::Image) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    for p in &img.pixels {
        for c in 0..3 {
            s[c] += p[c] as f64;
        }
    }
    s.map(|v| v / img.pixels.len() as f64)
}

/// `err` names each of `words` (an error message's file, line and what was
/// expected), else the test fails showing the message.
pub fn assert_says(err: &str, words: &[&str]) {
    for w in words {
        assert!(err.contains(w), "the message should name {w:?}: {err}");
    }
}

/// The names of the entries of folder `d`, sorted (to show that a failed
/// run left no file behind).
pub fn files_in(d: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Render `scene` with `integrator` under `settings` through the driver
/// (`render_with`, as the CLI runs it) on the Rust BVH; `cancel` stops it.
pub fn render_settings_with(
    scene: &Scene,
    integrator: &dyn integrators::Integrator,
    settings: &RenderSettings,
    cancel: &std::sync::atomic::AtomicBool,
) -> RenderResult {
    let acc = build(scene, Backend::Bvh);
    let lights = Lights::new(scene);
    let ctx = Context {
        scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    render_with(&ctx, integrator, settings, cancel)
}

/// [`render_settings_with`] with the scene's own integrator, never cancelled.
pub fn render_settings(scene: &Scene, settings: &RenderSettings) -> RenderResult {
    let integ = integrators::create(&scene.integrator).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    render_settings_with(scene, integ.as_ref(), settings, &cancel)
}

/// `irrcache` from `sc`'s integrator block, preprocessed (its photon passes
/// and cache fill, seed 1) on the default backend, under a deadline `budget`
/// from now when given: the integrator whose report and cache a test reads.
pub fn irrcache_preprocessed(
    sc: &Scene,
    budget: Option<std::time::Duration>,
) -> integrators::irrcache::IrrCache {
    let acc = build(sc, Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
    if let Some(b) = budget {
        integrators::Integrator::set_deadline(&mut ic, Some(std::time::Instant::now() + b));
    }
    integrators::Integrator::preprocess(&mut ic, &ctx, 1, &mut Vec::new()).unwrap();
    ic
}
