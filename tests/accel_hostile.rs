//! Hostile rays at every entry point of the accelerators: a ray with
//! `tmin < 0`, `tmin > tmax`, a NaN bound, a NaN, infinite or huge origin,
//! a NaN or infinite direction, or a zero direction. Debian's libembree3 is
//! built with its assertions on and aborts the process on such a ray
//! (`assert(ray.valid())`, `assert(ray.tnear() >= 0.0f)` in its traversal
//! kernels), so each case runs in a child process (this test binary again,
//! running `hostile_child` alone) and the parent reads its exit status: an
//! abort is a signal, never a pass. Every entry point must turn each such
//! lane into a miss / not occluded, count it ([`Accel::invalid_rays`]),
//! and leave the answers of the valid lanes beside it unchanged; the Rust
//! BVH gives the same answers.

use std::process::Command;

use caustica::accel::{bvh::Bvh, Accel};
use caustica::geometry::{Hit, Ray};
use caustica::scene::{Geometry, TriangleMesh};
use glam::Vec3;

/// How a kind spoils a valid ray.
type Spoil = fn(&mut Ray);

/// The hostile kinds: a name and how it spoils a valid ray.
const KINDS: &[(&str, Spoil)] = &[
    ("tmin<0", |r| r.tmin = -1.0),
    ("tmin>tmax", |r| {
        r.tmin = 2.0;
        r.tmax = 1.0
    }),
    ("nan-tmin", |r| r.tmin = f32::NAN),
    ("nan-tmax", |r| r.tmax = f32::NAN),
    ("nan-origin", |r| r.o.x = f32::NAN),
    ("inf-origin", |r| r.o.y = f32::INFINITY),
    // Finite, beyond Embree's FLT_LARGE (1.844e18): its `valid()` fails.
    ("huge-origin", |r| r.o.z = -1e19),
    ("nan-dir", |r| r.d.y = f32::NAN),
    ("inf-dir", |r| r.d.z = f32::NEG_INFINITY),
    ("huge-dir", |r| r.d.x = 1e19),
    ("zero-dir", |r| r.d = Vec3::ZERO),
];

/// The entry points a child can exercise; the `embree:` ones are the
/// Embree wrapper's own (streams and packets of each width).
const ENTRIES: &[&str] = &[
    "intersect",
    "occluded",
    "intersect_batch",
    "intersect_batch_coherent",
    "raw_ng",
    "raw_ng_coherent",
    "occluded_batch",
    "embree:intersect_stream",
    "embree:intersect_stream_coherent",
    "embree:occluded_stream",
    "embree:occluded_stream_coherent",
    "embree:intersect_packets4",
    "embree:intersect_packets8",
    "embree:intersect_packets16",
    "embree:occluded_packets4",
    "embree:occluded_packets8",
    "embree:occluded_packets16",
];

/// A 4 x 4 grid of quads on `[0, 1]^2` at z = 0.
fn grid() -> Geometry {
    let mut m = TriangleMesh::default();
    for j in 0..5 {
        for i in 0..5 {
            m.positions
                .push(Vec3::new(i as f32 / 4.0, j as f32 / 4.0, 0.0));
        }
    }
    for j in 0..4u32 {
        for i in 0..4u32 {
            let a = j * 5 + i;
            m.indices.push([a, a + 1, a + 6]);
            m.indices.push([a, a + 6, a + 5]);
        }
    }
    Geometry::Mesh(m)
}

fn ball() -> Geometry {
    Geometry::Sphere {
        center: Vec3::new(0.5, 0.5, 0.5),
        radius: 0.2,
    }
}

/// 37 rays (partly filled last packets of every width), from above the
/// grid towards it: hits on the grid, on the ball, misses, some cut short.
fn rays() -> Vec<Ray> {
    (0..37)
        .map(|i| {
            let x = (i as f32 + 0.5) / 37.0 * 1.4 - 0.2;
            let mut r = Ray::new(Vec3::new(x, 0.5, 1.5), Vec3::new(0.0, 0.01, -1.0));
            if i % 5 == 2 {
                r.tmax = 0.5;
            }
            r
        })
        .collect()
}

/// The lanes spoiled: the first of every packet width, a middle one, the
/// last of a full 16-wide packet and the very last.
const SPOILED: [usize; 4] = [0, 7, 15, 36];

#[derive(Debug, PartialEq)]
enum Answer {
    Hits(Vec<Option<(u32, u32, u32, u32)>>),
    Occluded(Vec<bool>),
}

fn key(h: &Option<Hit>) -> Option<(u32, u32, u32, u32)> {
    h.map(|h| (h.t.to_bits(), h.geom_id, h.prim_id, h.ng.x.to_bits()))
}

/// `entry` of `a` (an Embree scene in `e` for the `embree:` entries) over
/// `rays`.
#[allow(unused_variables)]
fn answer(a: &dyn Accel, e: Option<&dyn std::any::Any>, entry: &str, rays: &[Ray]) -> Answer {
    let n = rays.len();
    let mut hits = vec![None; n];
    let mut occ = vec![false; n];
    match entry {
        "intersect" => return Answer::Hits(rays.iter().map(|r| key(&a.intersect(r))).collect()),
        "occluded" => return Answer::Occluded(rays.iter().map(|r| a.occluded(r)).collect()),
        "intersect_batch" => a.intersect_batch(rays, &mut hits),
        "intersect_batch_coherent" => a.intersect_batch_coherent(rays, &mut hits),
        "raw_ng" | "raw_ng_coherent" => {
            if a.intersect_batch_raw_ng(rays, &mut hits, entry == "raw_ng_coherent") {
                for h in hits.iter_mut().flatten() {
                    h.ng = h.ng.normalize_or_zero();
                }
            }
        }
        "occluded_batch" => {
            a.occluded_batch(rays, &mut occ);
            return Answer::Occluded(occ);
        }
        _ => {
            #[cfg(feature = "embree")]
            {
                let s = e
                    .and_then(|e| e.downcast_ref::<caustica::accel::embree::EmbreeScene>())
                    .expect("an Embree scene");
                match entry {
                    "embree:intersect_stream" => s.intersect_stream(rays, &mut hits),
                    "embree:intersect_stream_coherent" => {
                        s.intersect_stream_coherent(rays, &mut hits)
                    }
                    "embree:intersect_packets4" => s.intersect_packets4(rays, &mut hits),
                    "embree:intersect_packets8" => s.intersect_packets8(rays, &mut hits),
                    "embree:intersect_packets16" => s.intersect_packets16(rays, &mut hits),
                    _ => {
                        match entry {
                            "embree:occluded_stream" => s.occluded_stream(rays, &mut occ),
                            "embree:occluded_stream_coherent" => {
                                s.occluded_stream_coherent(rays, &mut occ)
                            }
                            "embree:occluded_packets4" => s.occluded_packets4(rays, &mut occ),
                            "embree:occluded_packets8" => s.occluded_packets8(rays, &mut occ),
                            "embree:occluded_packets16" => s.occluded_packets16(rays, &mut occ),
                            _ => panic!("unknown entry {entry}"),
                        }
                        return Answer::Occluded(occ);
                    }
                }
            }
            #[cfg(not(feature = "embree"))]
            panic!("{entry} needs the embree feature");
        }
    }
    Answer::Hits(hits.iter().map(key).collect())
}

/// Whether `x` answers a miss (not occluded) on lane `i`.
fn misses(x: &Answer, i: usize) -> bool {
    match x {
        Answer::Hits(h) => h[i].is_none(),
        Answer::Occluded(o) => !o[i],
    }
}

/// One case, `HOSTILE=kind:entry`: on each scene (the grid; the grid and
/// the ball tested in Rust; the grid and the ball in Embree) and on the
/// BVH, the clean rays and the rays with [`SPOILED`] lanes spoiled through
/// `entry`. Panics (a failing exit) on a wrong answer; Embree's assertion
/// aborts (a signal).
fn run_case(kind: &str, entry: &str) {
    let spoil = KINDS
        .iter()
        .find(|(k, _)| *k == kind)
        .unwrap_or_else(|| panic!("unknown kind {kind}"))
        .1;
    let (g, b) = (grid(), ball());
    let scenes: Vec<Vec<&Geometry>> = vec![vec![&g], vec![&g, &b], vec![&g, &b]];
    let clean = rays();
    let mut bad = clean.clone();
    for &i in &SPOILED {
        spoil(&mut bad[i]);
    }
    for (k, shapes) in scenes.iter().enumerate() {
        let bvh = Bvh::build(shapes);
        let mut accels: Vec<(String, Box<dyn std::any::Any>)> = Vec::new();
        #[cfg(feature = "embree")]
        {
            use caustica::accel::embree::{EmbreeScene, EmbreeTuning, ANALYTIC_SPHERES_MAX};
            let tuning = EmbreeTuning {
                analytic_spheres_max: if k == 2 { 0 } else { ANALYTIC_SPHERES_MAX },
                ..EmbreeTuning::default()
            };
            let s = EmbreeScene::build_tuned(shapes, &tuning).expect("Embree scene");
            accels.push((format!("embree scene {k}"), Box::new(s)));
        }
        if !entry.starts_with("embree:") && k < 2 {
            accels.push((format!("bvh scene {k}"), Box::new(bvh)));
        }
        for (name, any) in &accels {
            let a: &dyn Accel = if let Some(b) = any.downcast_ref::<Bvh>() {
                b
            } else {
                #[cfg(feature = "embree")]
                {
                    any.downcast_ref::<caustica::accel::embree::EmbreeScene>()
                        .expect("an accelerator")
                }
                #[cfg(not(feature = "embree"))]
                unreachable!()
            };
            let want = answer(a, Some(any.as_ref()), entry, &clean);
            let before = a.invalid_rays();
            let got = answer(a, Some(any.as_ref()), entry, &bad);
            let counted = a.invalid_rays() - before;
            for i in 0..clean.len() {
                if SPOILED.contains(&i) {
                    assert!(
                        misses(&got, i),
                        "{name} {entry} {kind}: lane {i} not a miss"
                    );
                } else {
                    let same = match (&got, &want) {
                        (Answer::Hits(x), Answer::Hits(y)) => x[i] == y[i],
                        (Answer::Occluded(x), Answer::Occluded(y)) => x[i] == y[i],
                        _ => false,
                    };
                    assert!(same, "{name} {entry} {kind}: valid lane {i} changed");
                }
            }
            // Every spoiled lane counted once (per call into the backend:
            // the one-ray entry points see each once too).
            assert_eq!(
                counted,
                SPOILED.len() as u64,
                "{name} {entry} {kind}: invalid rays counted"
            );
        }
    }
}

/// The child: does nothing unless `HOSTILE` names a case.
#[test]
fn hostile_child() {
    if let Ok(case) = std::env::var("HOSTILE") {
        let (kind, entry) = case.split_once(':').expect("kind:entry");
        run_case(kind, entry);
    }
}

/// Every kind at every entry point, each in a child process: each must
/// exit successfully (no abort inside Embree, every spoiled lane a miss
/// and counted, every valid lane unchanged).
#[test]
fn hostile_rays_are_misses_on_every_entry_point() {
    let exe = std::env::current_exe().expect("test binary");
    let mut failed = Vec::new();
    for (kind, _) in KINDS {
        for entry in ENTRIES {
            if entry.starts_with("embree:") && !cfg!(feature = "embree") {
                continue;
            }
            let out = Command::new(&exe)
                .args([
                    "--exact",
                    "hostile_child",
                    "--test-threads=1",
                    "--nocapture",
                ])
                .env("HOSTILE", format!("{kind}:{entry}"))
                .output()
                .expect("run the child");
            if !out.status.success() {
                let err = String::from_utf8_lossy(&out.stderr);
                let why = err
                    .lines()
                    .find(|l| {
                        l.contains("Assertion") || l.contains("panicked") || l.contains("assert")
                    })
                    .unwrap_or("")
                    .to_string();
                failed.push(format!("{kind} at {entry}: {} {why}", out.status));
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} cases failed:\n{}",
        failed.len(),
        KINDS.len() * ENTRIES.len(),
        failed.join("\n")
    );
}
