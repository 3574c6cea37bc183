//! Photon tracing throughput: photons emitted per second (each with its full
//! path, stores included) for the global pass on the Cornell box and the
//! global and caustic passes on the glass-sphere caustic scene, on 1 and 2
//! threads. Run with `cargo run --release --example photon_study`.
//!
//! Every configuration is repeated `REPS` times (default 5), the thread
//! counts interleaved, and the median reported, so the 1- vs 2-thread ratio
//! comes from one run on a shared machine. `ONLY=<scene>:<kind>:<threads>`
//! (e.g. `ONLY=cornell:global:1`) runs one configuration alone, for
//! `perf stat` / `perf record`; `ACCEL=bvh` picks the Rust BVH. Rates are
//! given per wall-clock second and per CPU second (`/proc/self/stat`, all
//! threads summed), the steadier figure on a loaded machine.

use std::time::Instant;

use caustica::accel::{self, Backend};
use caustica::integrators::Context;
use caustica::photon::trace::{trace_photons, MapKind, PassOptions};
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
/// from `/proc/self/stat` (10 ms ticks); 0 where it cannot be read.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // utime and stime: the 12th and 13th fields after the command name.
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// (wall seconds, emitted, stored, CPU seconds) of one pass on `threads`.
fn run(ctx: &Context, kind: MapKind, target: usize, threads: usize) -> (f64, u64, usize, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let opts = PassOptions {
        kind,
        target,
        seed: 1,
        targeting: true,
        max_depth: 64,
    };
    let c = cpu_seconds();
    let t = Instant::now();
    let pass = pool.install(|| trace_photons(ctx, &opts));
    let wall = t.elapsed().as_secs_f64();
    (
        wall,
        pass.emitted,
        pass.photons.len(),
        (cpu_seconds() - c).max(0.01),
    )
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
    println!("photons emitted per second (M/s), median of {reps}, {backend:?}");
    println!();
    println!("| pass | stored / emitted | 1 thread | 2 threads | speed-up | per CPU-s, 1 thread | per CPU-s, 2 threads | CPU efficiency |");
    println!("|---|---|---|---|---|---|---|---|");
    for case in &CASES {
        if let Some(o) = &only {
            if !o.starts_with(case.label) {
                continue;
            }
        }
        let scene = caustica::scene::load_scene(std::path::Path::new(case.file), &[])
            .unwrap_or_else(|e| panic!("{}: {e}", case.file));
        let acc = accel::build_for_scene(backend, &scene).expect("accel");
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
                let (s, e, n, c) = run(&ctx, case.kind, case.target, threads);
                println!(
                    "{}: {n} stored / {e} emitted in {s:.3} s ({c:.2} CPU-s): {:.3} M/s, {:.3} M per CPU-s",
                    case.label,
                    e as f64 / s / 1e6,
                    e as f64 / c / 1e6
                );
            }
            continue;
        }
        let mut rate = [Vec::new(), Vec::new()];
        let mut cpu = [Vec::new(), Vec::new()];
        let mut counts = (0, 0);
        for _ in 0..reps {
            for (k, threads) in [1, 2].into_iter().enumerate() {
                let (s, e, n, c) = run(&ctx, case.kind, case.target, threads);
                rate[k].push(e as f64 / s / 1e6);
                cpu[k].push(e as f64 / c / 1e6);
                counts = (n, e);
            }
        }
        let (r1, r2) = (median(rate[0].clone()), median(rate[1].clone()));
        // The per-repetition ratios, whose median is less sensitive to load
        // drifting between repetitions than the ratio of medians.
        let ratios: Vec<f64> = rate[1].iter().zip(&rate[0]).map(|(b, a)| b / a).collect();
        // Per CPU second: 2-thread CPU efficiency (1.0 = no time lost to
        // serial sections or idle spinning; speed-up = 2 x this on free cores).
        let (c1, c2) = (median(cpu[0].clone()), median(cpu[1].clone()));
        println!(
            "| {} | {} / {} | {r1:.3} | {r2:.3} | {:.2} (ratio of medians {:.2}) | {c1:.3} | {c2:.3} | {:.2} |",
            case.label,
            counts.0,
            counts.1,
            median(ratios),
            r2 / r1,
            c2 / c1
        );
    }
}
