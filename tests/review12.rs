//! Findings of the review of the twelfth session's changes (branch
//! `review`), each a test that failed before its fix.

mod common;

use caustica::geometry::Ray;
use glam::Vec3;
use std::path::Path;

/// A fully transparent `mask` on the plane z = 0 ([-1, 1]^2) and an opaque
/// wall on the plane x = 0.05 behind it, perpendicular to it.
fn mask_and_wall() -> caustica::scene::Scene {
    common::load_xml(
        r#"<scene version="3.0.0">
        <shape type="rectangle">
            <bsdf type="mask"><float name="opacity" value="0"/><bsdf type="diffuse"/></bsdf>
        </shape>
        <shape type="rectangle">
            <transform name="to_world"><rotate y="1" angle="-90"/><translate x="0.05"/></transform>
            <bsdf type="diffuse"/>
        </shape>
        </scene>"#,
        Path::new("."),
    )
}

/// A ray crossing the mask at grazing incidence (|n . d| = 1e-3) meets the
/// wall 0.05 past the mask, 5e-5 below the mask's plane. Mitsuba 3.9.1
/// sees the wall there: `si.spawn_ray` moves the origin by mag = (1 + max
/// |p|) 8.9e-5 along the normal and keeps the direction, so the spawned
/// ray meets the wall 1.4e-4 lower, at total t = 1.0500005 (scalar_rgb,
/// `scene.ray_intersect(si.spawn_ray(d))`). The slab Mitsuba leaves out is
/// the surfaces the offset ray starts beyond (a second face parallel to the
/// mask, within mag of it), not every surface within mag / |n . d| of ray
/// parameter past the crossing: that window is 0.18 here, and the
/// pass-through wrapper skipped the wall and missed. The hit must be the
/// wall's, at the t of the same ray without the mask (exact: the wall's
/// hit is the backend's answer to the same ray).
#[test]
fn a_grazing_ray_past_a_mask_sees_a_wall_within_the_slab_window() {
    let sc = mask_and_wall();
    let d = Vec3::new(1.0, 0.0, -0.001).normalize();
    let ray = Ray::new(Vec3::new(-1.0, 0.0, 0.001), d);
    for backend in common::backends() {
        let acc = common::build(&sc, backend);
        let h = acc.intersect(&ray);
        let h = h.unwrap_or_else(|| panic!("{backend:?}: the wall behind the mask is missed"));
        assert_eq!(h.geom_id, 1, "{backend:?}: hit {h:?}");
        assert!((h.t - 1.05).abs() < 1e-4, "{backend:?}: t {}", h.t);
        assert!(
            acc.occluded(&Ray { tmax: 2.0, ..ray }),
            "{backend:?}: occluded"
        );
    }
}

/// The other side of the rule: at the same grazing incidence an opaque
/// face parallel to the mask 5e-5 behind it (within mag = 1.8e-4 of its
/// plane) is left out, and the ray meets a wall at x = 0.5 (Mitsuba 3.9.1:
/// `spawn_ray` past the mask hits the wall at total t = 1.5000007, not the
/// face). A guard that the fix above keeps the thin sheet's single
/// crossing at grazing incidence too (it passed before the fix as well).
/// Exact up to the wall's t (1e-4: the wall is at t = 1.5 / 0.9999995).
#[test]
fn a_grazing_ray_past_a_mask_leaves_out_a_parallel_face_within_the_slab() {
    let sc = common::load_xml(
        r#"<scene version="3.0.0">
        <shape type="rectangle">
            <bsdf type="mask"><float name="opacity" value="0"/><bsdf type="diffuse"/></bsdf>
        </shape>
        <shape type="rectangle">
            <transform name="to_world"><translate z="-5e-5"/></transform>
            <bsdf type="diffuse"/>
        </shape>
        <shape type="rectangle">
            <transform name="to_world"><rotate y="1" angle="-90"/><translate x="0.5"/></transform>
            <bsdf type="diffuse"/>
        </shape>
        </scene>"#,
        Path::new("."),
    );
    let d = Vec3::new(1.0, 0.0, -0.001).normalize();
    let ray = Ray::new(Vec3::new(-1.0, 0.0, 0.001), d);
    for backend in common::backends() {
        let acc = common::build(&sc, backend);
        let h = acc.intersect(&ray).expect("the wall");
        assert_eq!(h.geom_id, 2, "{backend:?}: hit {h:?}");
        assert!((h.t - 1.5).abs() < 1e-4, "{backend:?}: t {}", h.t);
    }
}

/// The glass + mirror box with `irrcache` over a `photonmapper` (50k
/// global photons, as `tests/irrcache.rs` has it) at 8².
fn irrcache_both_maps() -> caustica::scene::Scene {
    use caustica::scene::{IntegratorSpec, Value};
    let defines = [("res".to_string(), "8".to_string())];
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
    sc.integrator
        .props
        .values
        .insert("sample_rays".into(), Value::Integer(16));
    sc
}

/// Under `--time`, irrcache's render-time choices (`light_samples` 2,
/// `caustic_lookups` 0.5, "unless given", as its parameter block says) are
/// the same whether the preprocess is run or loaded (`--save-preprocess`,
/// then `--load-preprocess` with `--time`): they were made in `preprocess`
/// alone, so a loaded cache rendered with one light sample and every
/// caustic read under a budget. Exact: the values are constants.
#[test]
fn budget_render_choices_hold_for_a_loaded_preprocess() {
    // With the caustic map's irradiance precomputed (the budget's default,
    // `caustic_precomputed_fraction`) every sample reads it and the roulette
    // is not chosen (q = 1); without it the budget's roulette is q = 0.5.
    for (fraction, q) in [(None, 1.0), (Some(0.0), 0.5)] {
        budget_render_choices_hold_with(fraction, q);
    }
}

fn budget_render_choices_hold_with(fraction: Option<f64>, q: f64) {
    use caustica::integrators::{irrcache::IrrCache, Context, Integrator};
    use caustica::scene::Value;
    let mut sc = irrcache_both_maps();
    if let Some(f) = fraction {
        sc.integrator
            .props
            .values
            .insert("caustic_precomputed_fraction".into(), Value::Float(f));
    }
    let acc = common::build(&sc, caustica::accel::Backend::default_available());
    let lights = caustica::scene::light::Lights::new(&sc);
    let ctx = Context {
        scene: &sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let deadline = || Some(std::time::Instant::now() + std::time::Duration::from_secs(20));
    let mut built = IrrCache::from_spec(&sc.integrator).unwrap();
    built.set_deadline(deadline());
    built.preprocess(&ctx, 1, &mut Vec::new()).unwrap();
    let saved = built.save_preprocess().unwrap();
    let mut loaded = IrrCache::from_spec(&sc.integrator).unwrap();
    loaded.set_deadline(deadline());
    loaded
        .load_preprocess(&ctx, &saved, &mut Vec::new())
        .unwrap();
    for k in ["light_samples", "caustic_lookups"] {
        let (b, l) = (&built.report()["cache"][k], &loaded.report()["cache"][k]);
        assert_eq!(b, l, "{k}: built {b}, loaded {l}");
    }
    assert_eq!(
        loaded.report()["cache"]["caustic_lookups"].as_f64(),
        Some(q)
    );
}
