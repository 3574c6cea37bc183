//! The `mask` BSDF as Bitterli's kitchen uses it (its blinds: a `mask` of
//! opacity 0.612 over a `twosided` diffuse on a thin sheet whose two faces
//! are 0.26 mm apart), against Mitsuba 3.9.1 and against the closed form.
//!
//! - A textured mask (four bands of opacity 0.25 to 1) on a two-faced sheet
//!   between a "window" light and a small front light, over a floor and in
//!   front of a wall: per 8x8 tile against Mitsuba at 8192 spp
//!   (`tests/reference/mask_window/`). A ray that crosses one face of the
//!   sheet does not see the other, as in Mitsuba, whose `spawn_ray` past a
//!   pass-through surface leaves out a slab of (1 + max |p_i|) 8.9e-5 along
//!   the normal (`src/accel/passthrough.rs`); before that the sheet passed
//!   light with probability (1 - a)^2 instead of 1 - a, and the kitchen
//!   rendered 3% dark.
//! - A directly lit mask of opacity `a` renders at `a` of its opaque value
//!   with `path` (exact: opacity `a` of a surface means `a` of its
//!   radiance). Mitsuba 3.9.1's own `path` renders it at `a^2` when nothing
//!   is behind the mask: its `path.cpp` zeroes the whole sample of a ray
//!   whose only interaction was a `null` crossing (`valid_ray`), the light
//!   it gathered at the mask before the crossing included; its `direct`
//!   gives `a`. caustica follows the closed form.

mod common;

use std::path::Path;

/// Per 8x8 tile (tolerance 5 SE of two 256-spp seeds + 1% of the tile,
/// `common::assert_tiles_match`; the image mean within 1%), both backends.
#[test]
fn a_textured_mask_on_a_two_faced_sheet_matches_mitsuba() {
    let dir = Path::new("tests/reference/mask_window");
    let reference = caustica::film::read_image(&dir.join("mask-window-mitsuba-48.exr")).unwrap();
    let sc = caustica::scene::load_scene(&dir.join("scene.xml"), &[]).unwrap();
    for backend in common::backends() {
        let render = |seed| common::render_image(&sc, backend, 256, seed).0;
        let (a, b) = (render(1), render(2));
        let worst =
            common::assert_tiles_match(&format!("mask window {backend:?}"), &a, &b, &reference);
        eprintln!("mask window {backend:?}: worst tile error / tolerance: {worst}");
    }
}

/// A mask plane of opacity `a` over a white-ish `twosided` diffuse
/// (reflectance `rho`), a point light of intensity `I` at height `h` above
/// it, the camera far above looking down, nothing else: every camera ray
/// meets the surface with probability `a` and then sees
/// `rho / pi * I * h / r^3`, or passes and escapes. The image mean is `a`
/// times the mean of that over the film's footprint (a plane parallel to
/// the film maps to it linearly: a midpoint sum over 400 x 400 points).
/// Tolerance 5 standard errors of the `N` camera rays (the meet/pass choice
/// and the spread of `v` over the footprint: 1.6% of the mean at a = 0.6);
/// `a^2`, Mitsuba's `path`, is 40% away.
#[test]
fn a_directly_lit_mask_renders_at_its_opacity_with_path() {
    let (res, spp) = (32u32, 64u32);
    let (h, intensity, rho) = (1.0f64, 2.0f64, 0.5f64);
    let (dist, fov) = (50.0f64, 1.0f64);
    let half = dist * (fov.to_radians() / 2.0).tan();
    let k = 400;
    let (mut mean_v, mut mean_v2) = (0.0f64, 0.0f64);
    for i in 0..k {
        for j in 0..k {
            let x = (2.0 * (i as f64 + 0.5) / k as f64 - 1.0) * half;
            let y = (2.0 * (j as f64 + 0.5) / k as f64 - 1.0) * half;
            let r = (x * x + y * y + h * h).sqrt();
            let v = rho / std::f64::consts::PI * intensity * h / (r * r * r);
            mean_v += v;
            mean_v2 += v * v;
        }
    }
    mean_v /= (k * k) as f64;
    mean_v2 /= (k * k) as f64;
    for a in [0.6f64, 1.0] {
        let xml = format!(
            r#"<scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="8"/></integrator>
            <sensor type="perspective">
                <float name="fov" value="{fov}"/>
                <transform name="to_world"><lookat origin="0, 0, {dist}" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
                <rfilter type="box"/></film>
            </sensor>
            <emitter type="point"><point name="position" x="0" y="0" z="{h}"/>
                <rgb name="intensity" value="{intensity}"/></emitter>
            <shape type="rectangle">
                <transform name="to_world"><scale value="10"/></transform>
                <bsdf type="mask"><float name="opacity" value="{a}"/>
                    <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="{rho}"/></bsdf></bsdf></bsdf>
            </shape>
            </scene>"#
        );
        let sc = common::load_xml(&xml, Path::new("."));
        let n = (res * res * spp) as f64;
        let want = a * mean_v;
        // One camera ray's value is v(x) with probability a, else 0:
        // variance a E[v^2] - a^2 E[v]^2 (x uniform over the footprint).
        let sigma = ((a * mean_v2 - a * a * mean_v * mean_v) / n).sqrt();
        for backend in common::backends() {
            let img = common::render_image(&sc, backend, spp, 3).0;
            let m = img.mean()[0];
            assert!(
                (m - want).abs() < 5.0 * sigma,
                "{backend:?}: opacity {a}: mean {m} vs a v = {want} ± {sigma} (a^2 v = {})",
                a * a * mean_v
            );
        }
    }
}
