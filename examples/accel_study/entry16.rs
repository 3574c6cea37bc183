//! `ENTRY16=1`: Embree's entry points and build settings on a render's own
//! rays (part of `examples/accel_study.rs`).

use super::*;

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
pub(super) fn entry16() {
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
        let (rays, samplers) = pixel_samples(&scene.camera, (w, h), chunk, spp);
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
                // Embree's entry points timed alone, without the box test.
                cull: false,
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
