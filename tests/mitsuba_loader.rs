//! Loader features that Mitsuba 3 scene files use (see the "Mitsuba scene
//! coverage" section of `scenes/README.md`): one-channel OpenEXR bitmaps,
//! the bitmap `format` parameter and the `rawconstant` texture, each against
//! what Mitsuba 3.9.1 returns (references in `tests/mitsuba_loader/`, made
//! by its `make_refs.py`); what is still refused stops with the file, line
//! and the one missing thing.

mod common;

use std::path::{Path, PathBuf};

use caustica::scene::load_scene_str;
use caustica::scene::texture::Texture;
use caustica::scene::Bsdf;
use glam::Vec3;

fn refs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba_loader")
}

/// A scene with one diffuse rectangle whose reflectance is `texture`.
fn with_reflectance(texture: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
  <shape type="rectangle">
    <bsdf type="diffuse">
      {texture}
    </bsdf>
  </shape>
  <emitter type="constant"/>
</scene>"#
    )
}

fn reflectance(xml: &str, dir: &Path) -> Texture {
    let scene = common::load_xml(xml, dir);
    match &scene.bsdfs[0] {
        Bsdf::Diffuse(d) => d.reflectance.clone(),
        other => panic!("expected a diffuse BSDF, got {other:?}"),
    }
}

fn load_err(xml: &str, dir: &Path) -> String {
    match load_scene_str(xml, dir, &[]) {
        Ok(_) => panic!("the scene should be refused:\n{xml}"),
        Err(e) => e.to_string(),
    }
}

/// A one-channel (`Y`) OpenEXR file written by Mitsuba reads as grey
/// texels equal to what Mitsuba's `bitmap` returns at each texel centre
/// (`y_values.txt`): exact, since both keep the stored float32 values.
/// With an alpha channel (`YA`) the alpha is dropped, as for RGBA images.
#[test]
fn one_channel_exr_bitmaps_read_as_mitsuba_reads_them() {
    let expect: Vec<f32> = std::fs::read_to_string(refs().join("y_values.txt"))
        .unwrap()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect();
    for file in ["y.exr", "ya.exr"] {
        let tex = reflectance(
            &with_reflectance(&format!(
                r#"<texture type="bitmap" name="reflectance"><string name="filename" value="{file}"/><string name="filter_type" value="nearest"/><boolean name="raw" value="true"/></texture>"#
            )),
            &refs(),
        );
        let Texture::Bitmap(b) = &tex else {
            panic!("{file}: {tex:?}")
        };
        assert_eq!((b.width, b.height), (3, 2), "{file}");
        for (k, &v) in expect.iter().enumerate() {
            assert_eq!(b.texels[k], Vec3::splat(v), "{file}: texel {k}");
            let uv = glam::Vec2::new(((k % 3) as f32 + 0.5) / 3.0, ((k / 3) as f32 + 0.5) / 2.0);
            assert_eq!(
                tex.eval_1(caustica::scene::texture::TexPoint::at_uv(uv)),
                v,
                "{file}: eval_1 at texel {k}"
            );
        }
    }
}

/// `format`: "variant" and "auto" keep the texels as stored; "float16"
/// (or "fp16", which Mitsuba 3.9.1 also takes) rounds each to the nearest half-precision value (0.1 becomes
/// 0.0999755859375 = 1638 / 2^14, exactly); anything else is refused with
/// the line and the accepted values.
#[test]
fn bitmap_format_parameter() {
    let d = common::TempDir::new("loader", "format");
    let img = image::Rgb32FImage::from_raw(1, 1, vec![0.1, 0.5, 3.0]).unwrap();
    image::DynamicImage::ImageRgb32F(img)
        .save(d.join("c.exr"))
        .unwrap();
    let tex = |format: &str| {
        with_reflectance(&format!(
            r#"<texture type="bitmap" name="reflectance"><string name="filename" value="c.exr"/><string name="format" value="{format}"/></texture>"#
        ))
    };
    for f in ["variant", "auto"] {
        let Texture::Bitmap(b) = reflectance(&tex(f), &d.0) else {
            panic!()
        };
        assert_eq!(b.texels[0], Vec3::new(0.1, 0.5, 3.0), "{f}");
    }
    for f in ["float16", "fp16"] {
        let Texture::Bitmap(b) = reflectance(&tex(f), &d.0) else {
            panic!()
        };
        assert_eq!(b.texels[0], Vec3::new(1638.0 / 16384.0, 0.5, 3.0), "{f}");
    }
    let e = load_err(&tex("uint8"), &d.0);
    assert!(
        e.contains(":5:") && e.contains("format \"uint8\" is not supported"),
        "{e}"
    );
}

/// `rawconstant` returns its value unconverted: a vector as it is (what a
/// `normalmap` reads an identity normal (0.5, 0.5, 1) from), a float as
/// grey; a missing or non-finite value is refused.
#[test]
fn rawconstant_texture() {
    let d = std::env::temp_dir();
    let t = reflectance(
        &with_reflectance(
            r#"<texture type="rawconstant" name="reflectance"><vector name="value" value="0.5, 0.25, 1"/></texture>"#,
        ),
        &d,
    );
    assert_eq!(t, Texture::Constant(Vec3::new(0.5, 0.25, 1.0)));
    let t = reflectance(
        &with_reflectance(
            r#"<texture type="rawconstant" name="reflectance"><float name="value" value="0.375"/></texture>"#,
        ),
        &d,
    );
    assert_eq!(t, Texture::Constant(Vec3::splat(0.375)));
    let e = load_err(
        &with_reflectance(r#"<texture type="rawconstant" name="reflectance"/>"#),
        &d,
    );
    assert!(e.contains(":5:") && e.contains("needs"), "{e}");
    // The identity normal map of mitsuba-data's
    // test_normalmap_identity_roughconductor_path.xml loads.
    let scene = common::load_xml(
        r#"<scene version="3.0.0">
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
  <shape type="sphere">
    <bsdf type="normalmap">
      <texture name="normalmap" type="rawconstant"><vector name="value" value="0.5, 0.5, 1.0"/></texture>
      <bsdf type="roughconductor"/>
    </bsdf>
  </shape>
  <emitter type="constant"/>
</scene>"#,
        &d,
    );
    assert_eq!(scene.shapes.len(), 1);
}

/// Each ray of `hits` (a file `make_refs.py` wrote: o, d, and Mitsuba's
/// uv, dp_du, dp_dv and n of its hit) hits the one shape of `xml` where
/// Mitsuba's did, with its uv, tangents and normal. Tolerances: 2e-4 in uv
/// and normal, 2e-3 relative in the tangents (f32 rounding through a
/// transform and its inverse, in both renderers; a dropped rotation or
/// scale changes them by O(1)). Both backends.
fn hits_match_mitsuba(xml: &str, hits: &str) {
    use caustica::geometry::Ray;
    use caustica::scene::shape::surface_interaction;
    let scene = caustica::scene::load_scene(&refs().join(xml), &[]).unwrap();
    let rows: Vec<Vec<f32>> = std::fs::read_to_string(refs().join(hits))
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 24);
    let v3 = |r: &[f32], i: usize| Vec3::new(r[i], r[i + 1], r[i + 2]);
    for backend in common::backends() {
        let accel = common::build(&scene, backend);
        for (k, r) in rows.iter().enumerate() {
            let ray = Ray::new(v3(r, 0), v3(r, 3));
            let hit = accel
                .intersect(&ray)
                .unwrap_or_else(|| panic!("{xml} {backend:?} ray {k} misses"));
            let it = surface_interaction(&scene.shapes[0], 0, &ray, &hit);
            let uv = glam::Vec2::new(r[6], r[7]);
            // u wraps at the seam (phi = 0): compare on the circle.
            let du = (it.uv.x - uv.x + 0.5).rem_euclid(1.0) - 0.5;
            assert!(
                du.abs() < 2e-4 && (it.uv.y - uv.y).abs() < 2e-4,
                "{xml} {backend:?} ray {k}: uv {} vs Mitsuba {uv}",
                it.uv
            );
            for (name, got, want) in [
                ("dp_du", it.dp_du, v3(r, 8)),
                ("dp_dv", it.dp_dv, v3(r, 11)),
            ] {
                assert!(
                    (got - want).length() <= 2e-3 * want.length().max(1e-3),
                    "{xml} {backend:?} ray {k}: {name} {got} vs Mitsuba {want}"
                );
            }
            let n = it.point.n;
            assert!(
                n.abs_diff_eq(v3(r, 14), 2e-4),
                "{xml} {backend:?} ray {k}: n {n} vs Mitsuba {}",
                v3(r, 14)
            );
        }
    }
}

/// A rotated, scaled and moved sphere: Mitsuba takes its uv and tangents
/// in the sphere's object space, so they turn with it.
#[test]
fn rotated_sphere_uv_and_tangents_match_mitsuba() {
    hits_match_mitsuba("rotated_sphere.xml", "sphere_uv.txt");
}

/// A cylinder under a non-uniform scale (as mitsuba-data's
/// test_various_shapes_path.xml has) is Mitsuba's elliptic cylinder.
#[test]
fn non_uniformly_scaled_cylinder_matches_mitsuba() {
    hits_match_mitsuba("elliptic_cylinder.xml", "cylinder_uv.txt");
}

/// A scene written the way Bitterli's Mitsuba 3 ports (`scene_v3.xml`) are:
/// `$var` defaults for the resolution, spp and depth, a perspective sensor
/// with `fov_axis`, `multijitter`, an `hdrfilm` with a `gaussian` (and,
/// second run, `tent`) rfilter, `twosided` `roughplastic`,
/// `roughconductor` with `eta`/`k`, `dielectric`, `thindielectric`, a
/// `bitmap`, `obj` and `ply` meshes, an `area` emitter and an `envmap`
/// (first run) or `constant` one. It loads unmodified (and with `-D` overrides) and renders
/// finite, non-negative pixels with some light on every channel.
#[test]
fn bitterli_style_scene_loads_and_renders() {
    let dir =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mitsuba_corpus/mitsuba-data/common");
    let xml = |rfilter: &str, env: &str| {
        format!(
            r#"<scene version="3.0.0">
  <default name="spp" value="4"/>
  <default name="resx" value="24"/>
  <default name="resy" value="16"/>
  <default name="max_depth" value="6"/>
  <integrator type="path"><integer name="max_depth" value="$max_depth"/></integrator>
  <sensor type="perspective">
    <string name="fov_axis" value="x"/>
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 1, 6.8" target="0, 1, 0" up="0, 1, 0"/></transform>
    <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm">
      <integer name="width" value="$resx"/><integer name="height" value="$resy"/>
      <string name="file_format" value="openexr"/><string name="pixel_format" value="rgb"/>
      {rfilter}
    </film>
  </sensor>
  <bsdf type="twosided" id="floor">
    <bsdf type="roughplastic">
      <float name="alpha" value="0.1"/><string name="distribution" value="ggx"/>
      <float name="int_ior" value="1.5"/><boolean name="nonlinear" value="true"/>
      <texture type="bitmap" name="diffuse_reflectance"><string name="filename" value="textures/carrot.png"/></texture>
    </bsdf>
  </bsdf>
  <bsdf type="roughconductor" id="metal">
    <float name="alpha" value="0.2"/><string name="distribution" value="ggx"/>
    <rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.2"/>
  </bsdf>
  <bsdf type="dielectric" id="glass"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>
  <bsdf type="thindielectric" id="pane"><float name="int_ior" value="1.5"/></bsdf>
  <shape type="obj"><string name="filename" value="meshes/cbox/floor.obj"/><ref id="floor"/>
    <transform name="to_world"><scale value="0.01"/></transform></shape>
  <shape type="ply"><string name="filename" value="meshes/teapot.ply"/><ref id="metal"/>
    <transform name="to_world"><scale value="0.3"/><rotate x="1" angle="-90"/></transform></shape>
  <shape type="sphere"><point name="center" x="1.5" y="0.5" z="0"/><float name="radius" value="0.5"/><ref id="glass"/></shape>
  <shape type="rectangle"><ref id="pane"/><transform name="to_world"><translate x="-1.5" y="0.5"/></transform></shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="90"/><translate y="3"/></transform>
    <emitter type="area"><rgb name="radiance" value="5, 5, 5"/></emitter>
  </shape>
  {env}
</scene>"#
        )
    };
    for (rfilter, env) in [
        (
            r#"<rfilter type="gaussian"><float name="stddev" value="0.5"/></rfilter>"#,
            r#"<emitter type="envmap"><string name="filename" value="textures/museum.exr"/><float name="scale" value="0.5"/></emitter>"#,
        ),
        (
            r#"<rfilter type="tent"/>"#,
            r#"<emitter type="constant"><rgb name="radiance" value="0.05"/></emitter>"#,
        ),
    ] {
        for defines in [vec![], vec![("resx".to_string(), "20".to_string())]] {
            let scene = load_scene_str(&xml(rfilter, env), &dir, &defines)
                .unwrap_or_else(|e| panic!("{rfilter}: {e}"));
            let w = if defines.is_empty() { 24 } else { 20 };
            assert_eq!((scene.film.width, scene.film.height), (w, 16));
            assert_eq!(scene.shapes.len(), 5);
            assert_eq!(scene.emitters.len(), 2);
            let run = common::render_run(&scene, common::backends()[0], 4, 3);
            assert!(run
                .img
                .pixels
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0));
            let mean = common::image_mean(&run.img);
            assert!(mean.iter().all(|&m| m > 0.0), "{rfilter}: {mean:?}");
        }
    }
}
