//! Photon tracing throughput: photons emitted per second (each with its full
//! path, stores included) for the global pass on the Cornell box and the
//! global and caustic passes on the glass-sphere caustic scene, on 1 and 2
//! threads. Run with `cargo run --release --example photon_study`.
//!
//! Every configuration is repeated `REPS` times (default 5), the thread
//! counts interleaved, and the median reported, so the 1- vs 2-thread ratio
//! comes from one run on a shared machine. `ONLY=<scene>:<kind>:<threads>`
//! (e.g. `ONLY=cornell:global:1`) runs one configuration alone, for
//! `perf stat` / `perf record`; `ACCEL=bvh` picks the Rust BVH;
//! `TRACER=one-ray|wave16|wave32|wave64` picks the photon tracer (default:
//! the pass's own choice, `PhotonTracer::for_context`);
//! `EMBREE_QUALITY=low|medium|high` builds Embree's scene at that quality
//! (default: `embree::default_quality`). Rates are
//! given per wall-clock second and per CPU second (`/proc/self/stat`, all
//! threads summed), the steadier figure on a loaded machine. The map build
//! that follows a pass (packing and kd-tree balance,
//! `PhotonMap::build_from_raw`) is timed apart, wall and CPU (`NO_BUILD=1`
//! skips it, for `perf stat` of the passes alone), and the photons per
//! second of the map *made* (trace + build) are given beside those of the
//! trace. Each speed-up is the median of the per-repetition ratios (1 and
//! 2 threads back to back) with their range: the run-to-run noise.
//!
//! Each thread count has one rayon pool, built before the first pass and
//! kept (as a render keeps rayon's global pool); `FRESH_POOL=1` builds a
//! new pool for every pass, as this study did before (its new threads' first
//! pass pays their start-up and fresh allocator arenas: BENCHMARKS.md,
//! photon2t). Minor page faults per pass (`/proc/self/stat`) are printed
//! beside the `ONLY` runs.

use std::time::Instant;

use caustica::accel::{self, Backend};
use caustica::integrators::Context;
use caustica::photon::kdtree::PhotonMap;
use caustica::photon::trace::{trace_photons_with, MapKind, PassOptions, PhotonTracer};
use caustica::scene::light::Lights;

struct Case {
    label: &'static str,
    file: &'static str,
    kind: MapKind,
    target: usize,
}

const CASES: [Case; 3] = [
    Case {
        label: "cornell:global",
        file: "scenes/cornell-box.xml",
        kind: MapKind::Global,
        target: 400_000,
    },
    Case {
        label: "glass:global",
        file: "scenes/glass-sphere-caustic.xml",
        kind: MapKind::Global,
        target: 400_000,
    },
    Case {
        label: "glass:caustic",
        file: "scenes/glass-sphere-caustic.xml",
        kind: MapKind::Caustic,
        target: 200_000,
    },
];

/// CPU seconds used by this process so far (user + system, all threads),
/// from `/proc/self/stat` (10 ms ticks); 0 where it cannot be read. (This
/// VM's `/proc/*/schedstat` reads 0 ns on the CPU, so there is no finer
/// clock without `unsafe`; `perf stat -e task-clock` of an `ONLY` run with
/// `NO_BUILD=1` gives the CPU time to the microsecond.)
fn cpu_seconds() -> f64 {
    let tick = |i: usize| stat_field(i);
    // utime and stime: the 12th and 13th fields after the command name.
    (tick(11) + tick(12)) / 100.0
}

/// Minor page faults of this process so far (`/proc/self/stat`'s minflt).
fn minor_faults() -> f64 {
    stat_field(7)
}

/// Field `i` after the command name of `/proc/self/stat` (0 = state), 0
/// where it cannot be read.
fn stat_field(i: usize) -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0)
}

/// The pool a pass of `threads` threads runs in: one per thread count,
/// kept for the whole study, or a new one per pass with `FRESH_POOL=1`.
fn pool(threads: usize) -> std::sync::Arc<rayon::ThreadPool> {
    use std::sync::{Arc, Mutex, OnceLock};
    /// The kept pools, by thread count.
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    let build = || {
        Arc::new(
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool"),
        )
    };
    if std::env::var_os("FRESH_POOL").is_some() {
        return build();
    }
    let mut pools = POOLS.get_or_init(Default::default).lock().expect("pools");
    if let Some((_, p)) = pools.iter().find(|(t, _)| *t == threads) {
        return p.clone();
    }
    let p = build();
    pools.push((threads, p.clone()));
    p
}

/// One pass: wall seconds, emitted, stored, CPU seconds, and the wall and
/// CPU seconds of the photon map build after it (packing into 20-byte
/// photons and the kd-tree balance, [`PhotonMap::build_from_raw`]),
/// measured separately. A photon map is *made* in `wall + build`.
struct Run {
    wall: f64,
    emitted: u64,
    stored: usize,
    cpu: f64,
    build: f64,
    build_cpu: f64,
    /// Minor page faults during the pass.
    faults: f64,
}

fn run(ctx: &Context, kind: MapKind, target: usize, threads: usize) -> Run {
    let pool = pool(threads);
    let opts = PassOptions {
        kind,
        target,
        seed: 1,
        targeting: true,
        max_depth: 64,
    };
    let f = minor_faults();
    let c = cpu_seconds();
    let t = Instant::now();
    let tracer = match std::env::var("TRACER") {
        Ok(t) => PhotonTracer::parse(&t).unwrap_or_else(|e| panic!("TRACER: {e}")),
        Err(_) => PhotonTracer::for_context(ctx),
    };
    let pass = pool.install(|| trace_photons_with(ctx, &opts, None, tracer));
    let wall = t.elapsed().as_secs_f64();
    let cpu = (cpu_seconds() - c).max(1e-6);
    let faults = minor_faults() - f;
    if std::env::var_os("NO_BUILD").is_some() {
        return Run {
            wall,
            emitted: pass.emitted,
            stored: pass.photons.len(),
            cpu,
            build: 0.0,
            build_cpu: 0.0,
            faults,
        };
    }
    let c = cpu_seconds();
    let t = Instant::now();
    let map = pool.install(|| PhotonMap::build_from_raw(&pass.photons));
    let build = t.elapsed().as_secs_f64();
    let build_cpu = cpu_seconds() - c;
    assert_eq!(map.len(), pass.photons.len());
    Run {
        wall,
        emitted: pass.emitted,
        stored: pass.photons.len(),
        cpu,
        build,
        build_cpu,
        faults,
    }
}

/// `median (min-max)` of the per-repetition ratios.
fn spread(v: &[f64]) -> String {
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    format!("{:.2} ({lo:.2}-{hi:.2})", median(v.to_vec()))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let backend = match std::env::var("ACCEL").as_deref() {
        Ok("bvh") => Backend::Bvh,
        _ => Backend::default_available(),
    };
    let only = std::env::var("ONLY").ok();
    println!(
        "photons emitted per second (M/s), median of {reps}, {backend:?}, tracer {}",
        std::env::var("TRACER").unwrap_or_else(|_| "default".into())
    );
    println!();
    println!("| pass | stored / emitted | trace, 1 thread | 2 threads | trace speed-up | made (trace + build), 1 thread | 2 threads | made speed-up | trace per CPU-s, 1 / 2 threads | trace CPU efficiency | build ms, 1 / 2 threads | build CPU ms, 1 / 2 threads |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for case in &CASES {
        if let Some(o) = &only {
            if !o.starts_with(case.label) {
                continue;
            }
        }
        let scene = caustica::scene::load_scene(std::path::Path::new(case.file), &[])
            .unwrap_or_else(|e| panic!("{}: {e}", case.file));
        let acc = match (backend, std::env::var("EMBREE_QUALITY").as_deref()) {
            #[cfg(feature = "embree")]
            (Backend::Embree, Ok(q)) => {
                use caustica::accel::embree::{BuildQuality, EmbreeScene, EmbreeTuning};
                let quality = match q {
                    "low" => BuildQuality::Low,
                    "medium" => BuildQuality::Medium,
                    "high" => BuildQuality::High,
                    _ => panic!("EMBREE_QUALITY={q}: expected low, medium or high"),
                };
                let tuning = EmbreeTuning {
                    quality,
                    robust: scene.embree_use_robust_intersections,
                    ..EmbreeTuning::default()
                };
                let inner = EmbreeScene::build_tuned(&scene.geometries(), &tuning).expect("accel");
                accel::passthrough::wrap(Box::new(inner), &scene)
            }
            _ => accel::build_for_scene(backend, &scene).expect("accel"),
        };
        let lights = Lights::new(&scene);
        let ctx = Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        };
        if let Some(o) = &only {
            let threads: usize = o
                .rsplit(':')
                .next()
                .and_then(|t| t.parse().ok())
                .unwrap_or(1);
            for _ in 0..reps {
                let r = run(&ctx, case.kind, case.target, threads);
                println!(
                    "{}: {} stored / {} emitted in {:.3} s ({:.3} CPU-s): {:.3} M/s, {:.3} M per CPU-s; {} minor faults; map build {:.1} ms",
                    case.label,
                    r.stored,
                    r.emitted,
                    r.wall,
                    r.cpu,
                    r.emitted as f64 / r.wall / 1e6,
                    r.emitted as f64 / r.cpu / 1e6,
                    r.faults,
                    r.build * 1e3
                );
            }
            continue;
        }
        let mut rate = [Vec::new(), Vec::new()];
        let mut made = [Vec::new(), Vec::new()];
        let mut cpu = [Vec::new(), Vec::new()];
        let mut build = [Vec::new(), Vec::new()];
        let mut build_cpu = [Vec::new(), Vec::new()];
        let mut counts = (0, 0);
        for _ in 0..reps {
            for (k, threads) in [1, 2].into_iter().enumerate() {
                let r = run(&ctx, case.kind, case.target, threads);
                rate[k].push(r.emitted as f64 / r.wall / 1e6);
                made[k].push(r.emitted as f64 / (r.wall + r.build) / 1e6);
                cpu[k].push(r.emitted as f64 / r.cpu / 1e6);
                build[k].push(r.build * 1e3);
                build_cpu[k].push(r.build_cpu * 1e3);
                if counts != (0, 0) {
                    assert_eq!(
                        counts,
                        (r.stored, r.emitted),
                        "{threads} threads: other photons"
                    );
                }
                counts = (r.stored, r.emitted);
            }
        }
        // The per-repetition ratios (both thread counts back to back), whose
        // median is less sensitive to load drifting between repetitions
        // than the ratio of medians; their range is the run-to-run noise.
        let ratios = |v: &[Vec<f64>; 2]| -> Vec<f64> {
            v[1].iter().zip(&v[0]).map(|(b, a)| b / a).collect()
        };
        let m = |v: &Vec<f64>| median(v.clone());
        // Per CPU second: 2-thread CPU efficiency (1.0 = no time lost to
        // serial sections or idle spinning; speed-up = 2 x this on free cores).
        let (c1, c2) = (m(&cpu[0]), m(&cpu[1]));
        println!(
            "| {} | {} / {} | {:.3} | {:.3} | {} | {:.3} | {:.3} | {} | {c1:.3} / {c2:.3} | {:.2} | {:.1} / {:.1} | {:.0} / {:.0} |",
            case.label,
            counts.0,
            counts.1,
            m(&rate[0]),
            m(&rate[1]),
            spread(&ratios(&rate)),
            m(&made[0]),
            m(&made[1]),
            spread(&ratios(&made)),
            c2 / c1,
            m(&build[0]),
            m(&build[1]),
            m(&build_cpu[0]),
            m(&build_cpu[1]),
        );
    }
}
