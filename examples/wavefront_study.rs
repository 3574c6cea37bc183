//! Issue 11: the ceiling of SIMD shading. One bounce of N paths on the
//! Cornell box (`scenes/cornell-box.xml`, 128²): the camera rays' hits are
//! traced once, then the shading of those hits is timed two ways over the
//! same hits and the same sample streams:
//!
//! - scalar: the per-vertex code of `Path::trace` (`Path::vertex`: surface
//!   interaction, emission and its MIS weight, `Lights::sample_reuse`,
//!   `bsdf::eval_pdf`, the power heuristic, `bsdf::sample`, the throughput
//!   update, the spawned ray, Russian roulette), one path at a time;
//! - SIMD: `integrators::wavefront::kernel::shade`, the same maths eight
//!   lanes at a time (structure of arrays in registers, `wide::f32x8`).
//!
//! Neither side traces rays: this is the shading alone. Both draw their
//! random numbers from each path's own sampler, in the same order.
//!
//! `N=4096 REPS=300 cargo run --release --example wavefront_study`; prints
//! the median nanoseconds per hit of each (interleaved repetitions), their
//! ratio, and how many lanes agree with the scalar result. `ONLY=scalar` or
//! `ONLY=simd` runs one side only (for instruction counts under
//! cachegrind: subtract a `REPS=1` run from a `REPS=11` run). `ISA=baseline`
//! runs the kernel's baseline (SSE2) version instead of the one the CPU
//! allows (`isa` of `path`).

use std::time::Instant;

use caustica::accel::{self, Backend};
use caustica::geometry::{Hit, Ray};
use caustica::integrators::path::{Path, PathVertex, VertexStep};
use caustica::integrators::wavefront::kernel::{self, Bounce, Params, PathState};
use caustica::integrators::wavefront::prepared::Prepared;
use caustica::integrators::{Context, Stats};
use caustica::sampling::Sampler;
use caustica::scene::light::Lights;
use glam::Vec3;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// The scalar loop's body for each vertex (`Path::vertex`).
fn scalar_shade(
    ctx: &Context,
    path: &Path,
    states: &mut [PathState],
    hits: &[Hit],
    out: &mut [VertexStep],
    stats: &mut Stats,
) {
    for ((s, hit), o) in states.iter_mut().zip(hits).zip(out.iter_mut()) {
        *o = path.vertex(ctx, &mut s.v, hit, &mut s.sampler, stats, false);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let n: usize = env("N", 4096);
    let reps: usize = env("REPS", 300);
    let depth: u32 = env("DEPTH", 0);
    let only: String = env("ONLY", String::new());
    let isa = kernel::Isa::parse(&env("ISA", "auto".to_string())).unwrap();
    let defines = [("res".to_string(), "128".to_string())];
    let scene =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-box.xml"), &defines)
            .expect("scenes/cornell-box.xml");
    let accel = accel::build_for_scene(Backend::default_available(), &scene).expect("accel");
    let lights = Lights::new(&scene);
    let ctx = Context {
        scene: &scene,
        accel: accel.as_ref(),
        lights: &lights,
    };
    let prep = Prepared::new(&scene).expect("the Cornell box is inside the subset");
    let params = Params {
        max_depth: u32::MAX,
        rr_depth: 5,
        hide_emitters: false,
    };
    let path = Path {
        max_depth: params.max_depth,
        rr_depth: params.rr_depth,
        hide_emitters: params.hide_emitters,
    };
    let (w, h) = (scene.film.width, scene.film.height);
    // N camera paths (pixels in order, several samples per pixel if N is
    // larger than the image), their hits; with DEPTH=k, advanced k bounces
    // by the kernel first, so the hits are those of bounce k (incoherent).
    let mut states = Vec::new();
    for i in 0..n {
        let p = (i as u32) % (w * h);
        let (x, y) = (p % w, p / w);
        let mut sampler = Sampler::new(0, p as u64, (i as u32 / (w * h)) as u64);
        let j = sampler.next_2d();
        let ray = scene
            .camera
            .generate_ray((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32);
        states.push(PathState {
            v: PathVertex::new(ray, 0),
            sampler,
        });
    }
    let mut st = Stats::default();
    let trace = |states: Vec<PathState>| -> (Vec<PathState>, Vec<Hit>) {
        let mut keep = Vec::new();
        let mut hits = Vec::new();
        for s in states {
            if let Some(hh) = ctx.accel.intersect(&s.v.ray) {
                keep.push(s);
                hits.push(hh);
            }
        }
        (keep, hits)
    };
    let (mut states, mut hits) = trace(states);
    let mut bounce = Bounce::default();
    for _ in 0..depth {
        let idx: Vec<u32> = (0..states.len() as u32).collect();
        bounce.clear();
        kernel::shade(
            isa,
            &prep,
            &params,
            &mut states,
            &idx,
            &hits,
            &mut bounce,
            &mut st,
        );
        let alive: Vec<PathState> = bounce
            .live
            .iter()
            .map(|&i| states[i as usize].clone())
            .collect();
        (states, hits) = trace(alive);
    }
    let m = states.len();
    let idx: Vec<u32> = (0..m as u32).collect();
    println!(
        "Cornell box 128², {m} hits at bounce {depth} (of {n} paths), {reps} interleaved repetitions"
    );
    let blank = VertexStep {
        shadow: None,
        alive: false,
    };
    let mut out_s = vec![blank; m];
    let (mut ts, mut tv) = (Vec::new(), Vec::new());
    let mut res_s = states.clone();
    let mut res_v = states.clone();
    for _ in 0..reps {
        if only != "simd" {
            let mut s = states.clone();
            let t = Instant::now();
            scalar_shade(&ctx, &path, &mut s, &hits, &mut out_s, &mut st);
            ts.push(t.elapsed().as_secs_f64() * 1e9 / m as f64);
            res_s = s;
        }
        if only != "scalar" {
            let mut s = states.clone();
            bounce.clear();
            let t = Instant::now();
            kernel::shade(
                isa,
                &prep,
                &params,
                &mut s,
                &idx,
                &hits,
                &mut bounce,
                &mut st,
            );
            tv.push(t.elapsed().as_secs_f64() * 1e9 / m as f64);
            res_v = s;
        }
    }
    if !only.is_empty() {
        println!("{only} only");
        return;
    }
    let (ms, mv) = (median(&mut ts), median(&mut tv));
    println!("scalar: {ms:.1} ns per hit (median)");
    println!("simd:   {mv:.1} ns per hit (median)");
    println!("speed-up: {:.2}x", ms / mv);
    // The kernel's results per slot.
    let mut out_v: Vec<(Option<(Ray, Vec3)>, bool)> = vec![(None, false); m];
    for ((&i, r), c) in bounce
        .shadow_of
        .iter()
        .zip(&bounce.shadow)
        .zip(&bounce.contrib)
    {
        out_v[i as usize].0 = Some((*r, *c));
    }
    for &i in &bounce.live {
        out_v[i as usize].1 = true;
    }
    // Agreement, lane by lane: the same decisions, values within 1e-4
    // relative (the SIMD sine/cosine differ from libm in the last bits).
    let close =
        |a: Vec3, b: Vec3| (a - b).abs().max_element() <= 1e-4 * a.abs().max_element().max(1e-3);
    let mut same = 0;
    for i in 0..m {
        let (a, b) = (&out_s[i], &out_v[i]);
        let ok = a.alive == b.1
            && a.shadow.is_some() == b.0.is_some()
            && a.shadow.zip(b.0).is_none_or(|(x, y)| close(x.1, y.1))
            && close(res_s[i].v.l, res_v[i].v.l)
            && (!a.alive
                || (close(res_s[i].v.beta, res_v[i].v.beta)
                    && close(res_s[i].v.ray.d, res_v[i].v.ray.d)));
        same += ok as usize;
    }
    println!("lanes agreeing with the scalar result: {same} of {m}");
}
