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
