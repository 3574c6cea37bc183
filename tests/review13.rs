//! Findings and checks of the review of the thirteenth session's changes
//! (branch `review`).

mod common;

use caustica::geometry::Ray;
use glam::Vec3;
use std::path::Path;

/// The scene of `tests/review12.rs` scaled by `s`: a fully transparent
/// `mask` on the plane z = 0 ([-s, s]^2) and behind it either an opaque
/// wall on the plane x = 0.05 s (`parallel` false) or an opaque face
/// parallel to the mask at z = -5e-5 s and a wall at x = 0.5 s.
fn scaled_mask_scene(s: f32, parallel: bool) -> caustica::scene::Scene {
    let mask = format!(
        r#"<shape type="rectangle">
            <transform name="to_world"><scale value="{s:e}"/></transform>
            <bsdf type="mask"><float name="opacity" value="0"/><bsdf type="diffuse"/></bsdf>
        </shape>"#
    );
    let wall = |x: f32| {
        format!(
            r#"<shape type="rectangle">
            <transform name="to_world"><scale value="{s:e}"/><rotate y="1" angle="-90"/><translate x="{:e}"/></transform>
            <bsdf type="diffuse"/>
        </shape>"#,
            x * s
        )
    };
    let face = format!(
        r#"<shape type="rectangle">
            <transform name="to_world"><scale value="{s:e}"/><translate z="{:e}"/></transform>
            <bsdf type="diffuse"/>
        </shape>"#,
        -5e-5 * s
    );
    let body = if parallel {
        format!("{mask}{face}{}", wall(0.5))
    } else {
        format!("{mask}{}", wall(0.05))
    };
    common::load_xml(
        &format!("<scene version=\"3.0.0\">{body}</scene>"),
        Path::new("."),
    )
}

/// The pass-through wrapper's slab (`in_spawn_slab`) at scene scales 1e-4,
/// 1 and 1e5 against Mitsuba 3.9.1 (`scalar_rgb`: `ray_intersect`, then
/// `si.spawn_ray(d)` and `ray_intersect` again, on the same scenes and the
/// ray from (-s, 0, 0.001 s) along (1, 0, -0.001)): which surface the ray
/// meets past the mask. Mitsuba's offset `mag = (1 + max |p|) 8.9e-5` is
/// absolute near the origin, where the ray crosses the mask, so it is
/// 0.89 s at s = 1e-4 (the parallel face 5e-9 behind is left out), 8.9e-5 at
/// s = 1e5 (the face 5 behind is seen, at t = 1.05 s):
///
/// | s | wall case | parallel-face case |
/// |---|---|---|
/// | 1e-4 | wall | wall (t/s 1.5009 in Mitsuba's shifted ray) |
/// | 1 | wall | wall |
/// | 1e5 | wall | face (t/s 1.05) |
///
/// The surface must be Mitsuba's; t is the caller's ray's (the wrapper
/// keeps the ray), so within 1e-4 relative of 1.05 s or 1.5 s (the ray's
/// direction is not axis-aligned: 1.05 / 0.9999995 and its f32 rounding).
#[test]
fn the_mask_slab_is_mitsubas_at_scene_scales_1e_minus_4_to_1e5() {
    let d = Vec3::new(1.0, 0.0, -0.001).normalize();
    for (s, parallel, want_id, want_t) in [
        (1e-4f32, false, 1u32, 1.05f32),
        (1e-4, true, 2, 1.5),
        (1.0, false, 1, 1.05),
        (1.0, true, 2, 1.5),
        (1e5, false, 1, 1.05),
        (1e5, true, 1, 1.05),
    ] {
        let sc = scaled_mask_scene(s, parallel);
        let ray = Ray::new(Vec3::new(-s, 0.0, 0.001 * s), d);
        for backend in common::backends() {
            let acc = common::build(&sc, backend);
            let what = format!("{backend:?} s {s:e} parallel {parallel}");
            let h = acc
                .intersect(&ray)
                .unwrap_or_else(|| panic!("{what}: missed"));
            assert_eq!(h.geom_id, want_id, "{what}: hit {h:?}");
            assert!(
                (h.t / s - want_t).abs() < 1e-4 * want_t,
                "{what}: t / s {}",
                h.t / s
            );
        }
    }
}

/// The glass + mirror box at 16² under `irrcache` around `photonmapper`
/// (50k global photons), caustics only, with `caustic_precomputed_fraction`
/// given as `fraction`.
fn caustic_box(fraction: f64) -> caustica::scene::Scene {
    use caustica::scene::{IntegratorSpec, Value};
    let defines = [("res".to_string(), "16".to_string())];
    let mut sc =
        caustica::scene::load_scene(Path::new("scenes/cornell-both-maps.xml"), &defines).unwrap();
    let mut nested = IntegratorSpec {
        kind: "photonmapper".into(),
        ..Default::default()
    };
    nested
        .props
        .values
        .insert("global_photons".into(), Value::Integer(50_000));
    sc.integrator = IntegratorSpec {
        kind: "irrcache".into(),
        nested: Some(Box::new(nested)),
        ..Default::default()
    };
    for (k, v) in [
        ("sample_rays", Value::Integer(16)),
        ("component", Value::String("caustics".into())),
        ("caustic_precomputed_fraction", Value::Float(fraction)),
    ] {
        sc.integrator.props.values.insert(k.into(), v);
    }
    sc
}

/// `caustic_precomputed_fraction` 0 given where the preprocess is loaded
/// (`-P caustic_precomputed_fraction=0 --load-preprocess FILE`, FILE saved
/// with 0.25: the key holds the scene, the integrator's name and the seed,
/// not its parameters) reads the full estimate at every sample, as its
/// parameter block says 0 does: the loaded precomputed values were read
/// instead. Exact: the photon maps and the cache do not depend on the
/// fraction (it only keeps the caustic photons for the precomputation), so
/// the image is the one preprocessed with 0, bit for bit, and no sample
/// reads a precomputed value.
#[test]
fn a_fraction_of_0_given_at_load_reads_the_full_caustic_estimate() {
    use caustica::integrators::{irrcache::IrrCache, Context, Integrator};
    let run = |save: f64, load: Option<f64>| {
        let mut load_log = Vec::new();
        let sc = caustic_box(save);
        let acc = common::build(&sc, caustica::accel::Backend::default_available());
        let lights = caustica::scene::light::Lights::new(&sc);
        let ctx = Context {
            scene: &sc,
            accel: acc.as_ref(),
            lights: &lights,
        };
        let mut ic = IrrCache::from_spec(&sc.integrator).unwrap();
        ic.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
        if let Some(f) = load {
            let bytes = ic.save_preprocess().unwrap();
            ic = IrrCache::from_spec(&caustic_box(f).integrator).unwrap();
            ic.load_preprocess(&ctx, &bytes, &mut load_log).unwrap();
        }
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let r = caustica::render::render(
            &ctx,
            &ic as &dyn Integrator,
            &caustica::render::RenderOptions {
                spp: 4,
                seed: 3,
                progress: false,
            },
            &cancel,
        );
        let reads = ic.report()["caustic_read"]["caustic_precomputed_reads"]
            .as_u64()
            .unwrap();
        (r.film.image(), reads, load_log)
    };
    let (full, full_reads, _) = run(0.0, None);
    let (kept, kept_reads, _) = run(0.25, Some(0.25));
    let (off, off_reads, _) = run(0.25, Some(0.0));
    assert_eq!(full_reads, 0);
    // The case can fail: the saved file's map is read where 0.25 is given.
    assert!(kept_reads > 0 && kept.pixels != full.pixels);
    assert_eq!(off_reads, 0, "loaded with 0: precomputed values read");
    assert!(
        off.pixels == full.pixels,
        "loaded with 0: not the full estimate's image"
    );
    // Saved with 0, loaded with 0.25: nothing to read (the loaded caustic
    // map cannot give the values), the full estimate's image, and the log
    // says why the given fraction is not honoured.
    let (up, up_reads, up_log) = run(0.0, Some(0.25));
    assert_eq!(up_reads, 0);
    assert!(up.pixels == full.pixels);
    assert!(
        up_log
            .iter()
            .any(|l| l.contains("holds no precomputed caustic irradiance")),
        "{up_log:?}"
    );
}

/// The refill's lane emission (`photon/trace/lanes.rs`) on the lanes it
/// drops and the lanes it leaves to `emit`. Three sphere lights over a
/// floor: a blue one (radiance (0, 0, 7e36), radius 1) and a red one
/// ((9.5e36, 0, 0), radius 0.5) of equal luminance power 2e37, so each is
/// chosen with p = 1/2 (the choice weighs luminance, 0.0722 B against
/// 0.2126 R), and a textured one (not the lanes' case). A blue photon's
/// power `pi A L / p` is 5.5e38 in its blue channel, past f32's 3.4e38:
/// infinite, dropped at the source and counted as guarded; a red one's
/// 1.9e38 is finite and traced. The wavefront's
/// passes (16, 32 and 64 lanes, 1 and 2 threads, both backends) are the
/// one-ray tracer's: the same emitted and guarded counts and the same
/// photons bit for bit. `lane_emission_is_the_area_emission` draws no
/// dropped lane (its dark light is never chosen), so this is the test of
/// that arm (passes: a guard). Exact: the lanes run the one-photon code's
/// IEEE operations.
#[test]
fn lane_emission_drops_overflowing_photons_as_the_one_ray_tracer() {
    use caustica::photon::trace::{trace_photons_with, MapKind, PassOptions, PhotonTracer};
    let sc = common::load_xml(
        r#"<scene version="3.0.0">
        <shape type="rectangle">
            <transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
            <bsdf type="diffuse"/>
        </shape>
        <shape type="sphere">
            <point name="center" x="-2" y="0" z="1"/><float name="radius" value="1"/>
            <emitter type="area"><rgb name="radiance" value="0, 0, 7e36"/></emitter>
        </shape>
        <shape type="sphere">
            <point name="center" x="0" y="0" z="1"/><float name="radius" value="0.5"/>
            <emitter type="area"><texture type="checkerboard" name="radiance"/></emitter>
        </shape>
        <shape type="sphere">
            <point name="center" x="2" y="0" z="1"/><float name="radius" value="0.5"/>
            <emitter type="area"><rgb name="radiance" value="9.5e36, 0, 0"/></emitter>
        </shape>
        </scene>"#,
        Path::new("."),
    );
    let lights = caustica::scene::light::Lights::new(&sc);
    let bits = |p: &[caustica::photon::trace::RawPhoton]| -> Vec<[u32; 9]> {
        p.iter()
            .map(|p| {
                let mut w = [0; 9];
                for (i, v) in [p.position, p.power, p.direction].iter().enumerate() {
                    for (j, x) in v.to_array().iter().enumerate() {
                        w[3 * i + j] = x.to_bits();
                    }
                }
                w
            })
            .collect()
    };
    for backend in common::backends() {
        let acc = common::build(&sc, backend);
        let ctx = caustica::integrators::Context {
            scene: &sc,
            accel: acc.as_ref(),
            lights: &lights,
        };
        let o = PassOptions {
            kind: MapKind::Global,
            target: 20_000,
            seed: 5,
            targeting: false,
            max_depth: 8,
        };
        let want = common::with_threads(1, || {
            trace_photons_with(&ctx, &o, None, PhotonTracer::OneRay)
        });
        // Both arms are taken: a share of the photons dropped, most stored.
        assert!(
            want.guarded > 10_000 && want.photons.len() >= 20_000,
            "{} guarded",
            want.guarded
        );
        for t in [
            PhotonTracer::Wavefront16,
            PhotonTracer::Wavefront32,
            PhotonTracer::Wavefront64,
        ] {
            for threads in [1, 2] {
                let got = common::with_threads(threads, || trace_photons_with(&ctx, &o, None, t));
                let what = format!("{backend:?} {t:?} {threads} threads");
                assert_eq!(
                    (got.emitted, got.guarded, got.photons.len()),
                    (want.emitted, want.guarded, want.photons.len()),
                    "{what}"
                );
                assert!(
                    bits(&got.photons) == bits(&want.photons),
                    "{what}: photons differ"
                );
            }
        }
    }
}

/// The precomputed caustic irradiance's edge cases (`RadianceMap`, read by
/// `irrcache/caustic.rs`): a caustic map of 10 photons, fewer than k = 50,
/// all within 0.1 of the origin on the plane z = 0, under a search limit of
/// 0.3.
/// - fraction 1: every photon gets a value; with fewer than k photons the
///   estimate's radius is the limit (`disc_search`), so each stored radius
///   is the limit (to one step, 0.3 / 16383) and each value the box
///   estimate over all ten, `sum / (pi 0.3^2)`, which
///   `irradiance_estimate` gives at the photon; both within RGBE's
///   precision (a map photon's power is stored as RGBE, 2^-8 of its
///   largest channel, and the radiance photon's value again: 2^-7 in all);
/// - a query 0.25 from the origin lies within every photon's own disc
///   that is within 0.3 of it, so the lookup finds one; a query 0.45 from
///   the origin is beyond the limit of all, and the caller falls back to
///   the full estimate (`None`);
/// - a fraction of 1e-30 (its stride saturating) keeps one photon; 0 none.
#[test]
fn radiance_photons_of_a_map_with_fewer_photons_than_k() {
    use caustica::photon::estimate::{EstimateParams, Filter};
    use caustica::photon::kdtree::{Nearest, PhotonMap};
    use caustica::photon::precomputed::{irradiance_estimate, RadianceMap};
    use caustica::photon::trace::RawPhoton;
    let raw: Vec<RawPhoton> = (0..10)
        .map(|i| {
            let a = i as f32 * 0.7;
            RawPhoton {
                position: Vec3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.0) * (i as f32 / 10.0),
                power: Vec3::new(1.0, 0.5, 0.25) * (1.0 + i as f32),
                direction: Vec3::new(0.1, 0.0, -1.0).normalize(),
                bounce: 2,
                normal: Vec3::Z,
            }
        })
        .collect();
    let map = PhotonMap::build_from_raw(&raw);
    let params = EstimateParams {
        k: 50,
        max_dist2: 0.09,
        filter: Filter::Box,
        disc: 0.1,
    };
    let rm = RadianceMap::build(&map, &raw, 1.0, &params);
    assert_eq!(rm.len(), 10);
    let sum: Vec3 = raw.iter().map(|p| p.power).sum();
    let want = sum / (std::f32::consts::PI * 0.09);
    let mut buf = Nearest::new(50);
    for ((p, e, n), r) in rm.photons().zip(rm.radii()) {
        assert!((r - 0.3).abs() <= 0.3 / 16383.0 * 1.01, "radius {r}");
        let direct = irradiance_estimate(&map, p, n, &params, &mut buf);
        assert!(
            (direct - want).abs().max_element() <= want.max_element() / 256.0,
            "{direct}"
        );
        assert!(
            (e - want).abs().max_element() <= want.max_element() / 128.0,
            "{e} {want}"
        );
    }
    let half = params.disc * 0.3;
    let near = rm.lookup_in_own_disc(Vec3::new(0.25, 0.0, 0.0), Vec3::Z, 0.09, half, 1.0);
    assert!(near.is_some_and(|e| (e - want).abs().max_element() <= want.max_element() / 128.0));
    let far = rm.lookup_in_own_disc(Vec3::new(0.45, 0.0, 0.0), Vec3::Z, 0.09, half, 1.0);
    assert_eq!(far, None);
    assert_eq!(RadianceMap::build(&map, &raw, 1e-30, &params).len(), 1);
    assert_eq!(RadianceMap::build(&map, &raw, 0.0, &params).len(), 0);
}
