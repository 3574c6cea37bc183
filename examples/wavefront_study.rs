//! Issue 11: the ceiling of SIMD shading. One bounce of N paths on the
//! Cornell box (`scenes/cornell-box.xml`, 128²): the camera rays' hits are
//! traced once, then the shading of those hits is timed two ways over the
//! same hits and the same sample streams:
//!
//! - scalar: today's per-vertex code of `Path::trace` (surface interaction,
//!   emission and its MIS weight, `Lights::sample`, `bsdf::eval_pdf`, the
//!   power heuristic, `bsdf::sample`, the throughput update, the spawned
//!   ray, Russian roulette), one path at a time;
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
//! cachegrind: subtract a `REPS=1` run from a `REPS=11` run).

use std::time::Instant;

use caustica::accel::{self, Backend};
use caustica::geometry::Hit;
use caustica::integrators::path::{power_heuristic, Q_MAX};
use caustica::integrators::wavefront::kernel::{self, Params, PathState, Shaded};
use caustica::integrators::wavefront::prepared::Prepared;
use caustica::integrators::{Context, Stats};
use caustica::sampling::Sampler;
use caustica::scene::bsdf;
use caustica::scene::light::{area_emission, Lights};
use caustica::scene::shape::surface_interaction;
use caustica::scene::Emitter;
use glam::Vec3;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// The scalar loop's body for one vertex, writing what the kernel writes.
fn scalar_shade(
    ctx: &Context,
    params: &Params,
    states: &mut [PathState],
    hits: &[Hit],
    out: &mut [Shaded],
    stats: &mut Stats,
) {
    let scene = ctx.scene;
    for ((s, hit), o) in states.iter_mut().zip(hits).zip(out.iter_mut()) {
        *o = Shaded {
            alive: false,
            shadow: None,
            contrib: Vec3::ZERO,
        };
        let si = hit.geom_id as usize;
        let shape = &scene.shapes[si];
        let it = surface_interaction(shape, si, &s.ray, hit);
        if let Some(e) = shape.emitter {
            if let Emitter::Area { radiance, .. } = &scene.emitters[e] {
                if !(s.depth == 0 && params.hide_emitters) {
                    let le = area_emission(*radiance, &it.point, it.wo);
                    if le != Vec3::ZERO {
                        let w = if s.prev_pdf.is_infinite() {
                            1.0
                        } else {
                            let from = caustica::geometry::SurfacePoint {
                                p: s.prev_p,
                                p_error: Vec3::ZERO,
                                n: Vec3::Z,
                            };
                            power_heuristic(
                                s.prev_pdf,
                                ctx.lights.pdf_area(scene, e, &from, &it.point),
                            )
                        };
                        s.l += s.beta * le * w;
                    }
                }
            }
        }
        if s.depth + 1 >= params.max_depth {
            continue;
        }
        let b = &scene.bsdfs[shape.bsdf];
        let sm = &mut s.sampler;
        let u_choice = sm.next_1d();
        let u = sm.next_2d();
        let u_extra = sm.next_1d();
        match ctx.lights.sample(scene, &it, u_choice, u, u_extra) {
            Ok(ls) => {
                let (f, bsdf_pdf) = bsdf::eval_pdf(b, &it, ls.wi);
                if f != Vec3::ZERO {
                    stats.shadow_rays += 1;
                    o.shadow = Some(ls.shadow);
                    o.contrib = s.beta * f * ls.weight * power_heuristic(ls.pdf, bsdf_pdf);
                }
            }
            Err(caustica::scene::light::NoSample::Guarded) => stats.guarded += 1,
            Err(_) => {}
        }
        let u_lobe = sm.next_1d();
        let u = sm.next_2d();
        let u_rr = sm.next_1d();
        let Some(bs) = bsdf::sample(b, &it, u_lobe, u) else {
            continue;
        };
        s.beta *= bs.weight;
        s.prev_p = it.point.p;
        s.prev_pdf = bs.pdf;
        s.ray = it.point.spawn_ray(bs.wi);
        s.depth += 1;
        let m = s.beta.max_element();
        if m <= 0.0 {
            continue;
        }
        if s.depth >= params.rr_depth {
            let q = m.min(Q_MAX);
            if u_rr >= q {
                continue;
            }
            s.beta /= q;
        }
        o.alive = true;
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
            ray,
            beta: Vec3::ONE,
            l: Vec3::ZERO,
            prev_p: Vec3::ZERO,
            prev_pdf: f32::INFINITY,
            eta_scale: 1.0,
            depth: 0,
            out: i as u32,
            sampler,
        });
    }
    let mut st = Stats::default();
    let trace = |states: Vec<PathState>| -> (Vec<PathState>, Vec<Hit>) {
        let mut keep = Vec::new();
        let mut hits = Vec::new();
        for s in states {
            if let Some(hh) = ctx.accel.intersect(&s.ray) {
                keep.push(s);
                hits.push(hh);
            }
        }
        (keep, hits)
    };
    let (mut states, mut hits) = trace(states);
    for _ in 0..depth {
        let mut out = vec![
            Shaded {
                alive: false,
                shadow: None,
                contrib: Vec3::ZERO
            };
            states.len()
        ];
        kernel::shade(&prep, &params, &mut states, &hits, &mut out, &mut st);
        let alive: Vec<PathState> = states
            .into_iter()
            .zip(&out)
            .filter(|(_, o)| o.alive)
            .map(|(s, _)| s)
            .collect();
        (states, hits) = trace(alive);
    }
    let m = states.len();
    println!(
        "Cornell box 128², {m} hits at bounce {depth} (of {n} paths), {reps} interleaved repetitions"
    );
    let blank = Shaded {
        alive: false,
        shadow: None,
        contrib: Vec3::ZERO,
    };
    let mut out_s = vec![blank; m];
    let mut out_v = vec![blank; m];
    let (mut ts, mut tv) = (Vec::new(), Vec::new());
    let mut res_s = states.clone();
    let mut res_v = states.clone();
    for _ in 0..reps {
        if only != "simd" {
            let mut s = states.clone();
            let t = Instant::now();
            scalar_shade(&ctx, &params, &mut s, &hits, &mut out_s, &mut st);
            ts.push(t.elapsed().as_secs_f64() * 1e9 / m as f64);
            res_s = s;
        }
        if only != "scalar" {
            let mut s = states.clone();
            let t = Instant::now();
            kernel::shade(&prep, &params, &mut s, &hits, &mut out_v, &mut st);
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
    // Agreement, lane by lane: the same decisions, values within 1e-4
    // relative (the SIMD sine/cosine differ from libm in the last bits).
    let close =
        |a: Vec3, b: Vec3| (a - b).abs().max_element() <= 1e-4 * a.abs().max_element().max(1e-3);
    let mut same = 0;
    for i in 0..m {
        let (a, b) = (&out_s[i], &out_v[i]);
        let ok = a.alive == b.alive
            && a.shadow.is_some() == b.shadow.is_some()
            && (a.shadow.is_none() || close(a.contrib, b.contrib))
            && close(res_s[i].l, res_v[i].l)
            && (!a.alive
                || (close(res_s[i].beta, res_v[i].beta) && close(res_s[i].ray.d, res_v[i].ray.d)));
        same += ok as usize;
    }
    println!("lanes agreeing with the scalar result: {same} of {m}");
}
