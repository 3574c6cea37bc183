//! Mitsuba scene coverage, branch `loader6`: the `volume` texture (Mitsuba
//! 3's `src/textures/volume.cpp`, which the tutorials' `lego` scene
//! declares).
//!
//! - Lookups at world points equal the grid's trilinear/nearest value at the
//!   point mapped through the volume's `to_world` (exact where the weights
//!   are binary fractions; the same numbers Mitsuba 3.9.1 `scalar_rgb`
//!   returned for these grids and points).
//! - A 48x48 render against Mitsuba 3.9.1 (`tests/reference/volume_texture/`,
//!   made by the `make_reference.py` there), by 8x8 tile.
//! - What is refused names its line and the one thing missing.

mod common;

use std::path::Path;

use caustica::media::grid::vol_bytes;
use caustica::scene::load_scene_str;
use caustica::scene::texture::{luminance, TexPoint, Texture};
use caustica::scene::Bsdf;
use glam::{Vec2, Vec3};

/// A folder of this test process holding `g1.vol` (2 x 2 x 2, one channel,
/// voxel `i` holds `i / 8`) and `g3.vol` (2 x 1 x 1, RGB).
/// `test` names the folder, so tests running at once do not share one.
fn grids(test: &str) -> common::TempDir {
    let dir = common::TempDir::new("loader6", test);
    let unit = (Vec3::ZERO, Vec3::ONE);
    let g1: Vec<f32> = (0..8).map(|i| i as f32 / 8.0).collect();
    std::fs::write(dir.join("g1.vol"), vol_bytes([2, 2, 2], 1, unit, &g1)).unwrap();
    let g3 = [0.1, 0.2, 0.3, 0.5, 0.6, 0.7];
    std::fs::write(dir.join("g3.vol"), vol_bytes([2, 1, 1], 3, unit, &g3)).unwrap();
    dir
}

/// A scene with one diffuse rectangle whose reflectance is `texture`.
fn with_reflectance(texture: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <shape type="rectangle">
    <bsdf type="diffuse">
      {texture}
    </bsdf>
  </shape>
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

/// A grid texture over `to_world = translate(1, 0, 0) scale(2)`.
fn grid_texture(file: &str, extra: &str) -> String {
    format!(
        r#"<texture type="volume" name="reflectance">
        <volume type="gridvolume" name="volume">
          <string name="filename" value="{file}"/>{extra}
          <transform name="to_world"><scale value="2"/><translate x="1"/></transform>
        </volume>
      </texture>"#
    )
}

fn at(p: Vec3) -> TexPoint {
    TexPoint {
        p,
        // The uv must not matter.
        ..TexPoint::at_uv(Vec2::new(0.3, 0.7))
    }
}

/// World points through `to_world` to the unit cube `(p - (1, 0, 0)) / 2`:
/// a voxel centre gives the voxel, the box's centre the mean of the eight,
/// points outside are clamped (the default `wrap_mode`). Mitsuba 3.9.1 gave
/// 0, 0.4375, 0, 0.875, 0.75 at these five points; the values are binary
/// fractions and the weights 0, 1/2 or 1, so equality is exact.
#[test]
fn a_one_channel_grid_is_looked_up_at_the_world_position() {
    let dir = grids("one");
    let t = reflectance(&with_reflectance(&grid_texture("g1.vol", "")), &dir);
    assert!(matches!(t, Texture::Volume(_)), "{t:?}");
    let cases = [
        (Vec3::new(1.5, 0.5, 0.5), 0.0),
        (Vec3::new(2.0, 1.0, 1.0), 3.5 / 8.0),
        (Vec3::new(0.0, 0.0, 0.0), 0.0),
        (Vec3::new(5.0, 5.0, 5.0), 7.0 / 8.0),
        (Vec3::new(2.5, 1.5, 1.5), 7.0 / 8.0),
        (Vec3::new(1.5, 1.5, 1.5), 6.0 / 8.0),
    ];
    for (p, v) in cases {
        assert_eq!(t.eval(at(p)), Vec3::splat(v), "at {p}");
        assert_eq!(t.eval_1(at(p)), v, "eval_1 at {p}");
    }
    // Nearest and repeat: the voxel containing the point, tiled; x = 1.0
    // maps to local 0, x = 3.5 to local 1.25 (voxel 0 of the next tile),
    // x = 0.9 to -0.05 (voxel 1 of the previous tile).
    let t = reflectance(
        &with_reflectance(&grid_texture(
            "g1.vol",
            r#"<string name="filter_type" value="nearest"/><string name="wrap_mode" value="repeat"/>"#,
        )),
        &dir,
    );
    assert_eq!(t.eval(at(Vec3::new(1.2, 0.2, 0.2))), Vec3::ZERO);
    assert_eq!(t.eval(at(Vec3::new(3.5, 0.2, 0.2))), Vec3::ZERO);
    assert_eq!(t.eval(at(Vec3::new(0.9, 0.2, 1.2))), Vec3::splat(5.0 / 8.0));
}

/// An RGB grid gives its colour; `eval_1` (what a roughness reads) is the
/// colour's luminance, as Mitsuba's `gridvolume::eval_1` (Mitsuba 3.9.1:
/// 0.18595 at the first voxel). The mean is the voxels' mean luminance.
#[test]
fn an_rgb_grid_gives_colours_and_their_luminance() {
    let dir = grids("rgb");
    let t = reflectance(&with_reflectance(&grid_texture("g3.vol", "")), &dir);
    let first = Vec3::new(0.1, 0.2, 0.3);
    let second = Vec3::new(0.5, 0.6, 0.7);
    // Voxel centres at local x = 1/4 and 3/4: world x = 1.5 and 2.5.
    let p0 = Vec3::new(1.5, 0.5, 0.5);
    assert!(
        t.eval(at(p0)).abs_diff_eq(first, 1e-6),
        "{}",
        t.eval(at(p0))
    );
    assert!(t
        .eval(at(Vec3::new(2.5, 1.9, 0.1)))
        .abs_diff_eq(second, 1e-6));
    // Halfway: the mean colour (weights 1/2; 1e-6 for the f32 rounding of
    // 0.1-like values).
    assert!(t
        .eval(at(Vec3::new(2.0, 1.0, 1.0)))
        .abs_diff_eq((first + second) * 0.5, 1e-6));
    assert!((t.eval_1(at(p0)) - luminance(first)).abs() < 1e-6);
    assert!(
        (luminance(first) - 0.185_95).abs() < 1e-5,
        "Mitsuba's value"
    );
    let mean = 0.5 * (luminance(first) + luminance(second));
    assert!((t.mean() - mean).abs() < 1e-6, "{} vs {mean}", t.mean());
}

/// Without a `<volume>`, Mitsuba's default `constvolume` of 0.75; a
/// `constvolume` is its value everywhere (its `to_world` only places a
/// box, which a texture does not use).
#[test]
fn the_default_and_a_constvolume_are_constants() {
    let dir = Path::new(".");
    let t = reflectance(
        &with_reflectance(r#"<texture type="volume" name="reflectance"/>"#),
        dir,
    );
    assert_eq!(t, Texture::Constant(Vec3::splat(0.75)));
    let t = reflectance(
        &with_reflectance(
            r#"<texture type="volume" name="reflectance"><volume type="constvolume" name="volume">
                <rgb name="value" value="0.1, 0.5, 0.9"/>
                <transform name="to_world"><translate x="5"/></transform>
            </volume></texture>"#,
        ),
        dir,
    );
    assert_eq!(t, Texture::Constant(Vec3::new(0.1, 0.5, 0.9)));
}

/// The two renderers agree tile by tile: `common::assert_tiles_match`, 5
/// standard errors (from the spread of two caustica seeds at 256 spp, the
/// 4096-spp reference's variance added as 1/8 of theirs) plus 1% of the
/// tile. Over the tilted plane the lookup changes within each pixel, so a
/// lookup at the wrong point (uv, object space, a transposed or inverted
/// `to_world`) moves whole tiles by far more than that; the grey sphere's
/// nearest-voxel faces show `use_grid_bbox`.
#[test]
fn volume_textures_match_mitsuba_by_tile() {
    let dir = Path::new("tests/reference/volume_texture");
    let reference = caustica::film::read_image(&dir.join("volume-texture-mitsuba-48.exr")).unwrap();
    let render = |seed| {
        let sc = caustica::scene::load_scene(&dir.join("scene.xml"), &[]).unwrap();
        common::render_image(
            &sc,
            caustica::accel::Backend::default_available(),
            256,
            seed,
        )
        .0
    };
    let (a, b) = (render(1), render(2));
    let worst = common::assert_tiles_match("volume_texture", &a, &b, &reference);
    eprintln!("volume_texture: worst tile error / tolerance: {worst}");
}

/// What is refused: a plain value named `volume` (Mitsuba 3.9.1 refuses
/// it too), another child, an unknown parameter, a volume texture where the
/// emitter looks textures up by uv alone; each at its line.
#[test]
fn what_a_volume_texture_refuses_names_its_line() {
    let dir = grids("refuse");
    let cases = [
        (
            r#"<texture type="volume" name="reflectance">
        <float name="volume" value="0.3"/></texture>"#,
            ":5:",
            "must be a nested or referenced <volume>",
        ),
        (
            r#"<texture type="volume" name="reflectance">
        <texture type="checkerboard" name="volume"/></texture>"#,
            ":5:",
            "takes only a <volume name=\"volume\">",
        ),
        (
            r#"<texture type="volume" name="reflectance">
        <volume type="constvolume" name="volume"/><volume type="constvolume" name="volume"/></texture>"#,
            ":5:",
            "this is the second",
        ),
        (
            r#"<texture type="volume" name="reflectance">
        <float name="scale" value="2"/></texture>"#,
            ":5:",
            "scale",
        ),
        (
            r#"<texture type="volume" name="reflectance">
        <volume type="gridvolume" name="volume"><string name="filename" value="missing.vol"/></volume></texture>"#,
            ":5:",
            "missing.vol",
        ),
    ];
    for (tex, line, what) in cases {
        let e = load_err(&with_reflectance(tex), &dir);
        assert!(e.contains(line) && e.contains(what), "{e}");
    }
    let area = format!(
        r#"<scene version="3.0.0">
  <shape type="rectangle">
    <emitter type="area">
      {}
    </emitter>
  </shape>
</scene>"#,
        grid_texture("g1.vol", "").replace("reflectance", "radiance")
    );
    let e = load_err(&area, &dir);
    assert!(
        e.contains(":3:") && e.contains("'volume' radiance texture is not supported"),
        "{e}"
    );
}

// -- Curves -----------------------------------------------------------------

/// mitsuba-data's `curve_doc.txt` as a `linearcurve` (checkered by its uv)
/// and a `bsplinecurve` under a constant environment, on each backend,
/// against Mitsuba 3.9.1 (4096 spp) by 8x8 tile, at
/// `common::assert_tiles_match`'s tolerance (5 SE from two seeds + 1%).
#[test]
fn curves_match_mitsuba_by_tile_on_both_backends() {
    let dir = Path::new("tests/reference/curves");
    let reference = caustica::film::read_image(&dir.join("curves-mitsuba-48.exr")).unwrap();
    for backend in common::backends() {
        let render = |seed| {
            let sc = caustica::scene::load_scene(&dir.join("scene.xml"), &[]).unwrap();
            common::render_image(&sc, backend, 256, seed).0
        };
        let (a, b) = (render(1), render(2));
        let worst = common::assert_tiles_match(&format!("curves {backend:?}"), &a, &b, &reference);
        eprintln!("curves {backend:?}: worst tile error / tolerance: {worst}");
    }
}

/// Embree's round curves against the Rust BVH's intersector on the same
/// 20000 rays (camera, random, from the surfaces, grazing, aimed at the
/// centre lines): no disagreement that is not a tie or within the 2%
/// silhouette band (`CURVE_TOLERANCE`), and where both hit the same
/// segment, distances within 1e-4 relative (Embree solves curves in f32,
/// the B-spline by subdivision; measured 6.9e-6) and points within 1e-5 of
/// the coordinates (measured 7.5e-7). Without the back-face filter of
/// `embree_curve.rs` this failed: Embree reported the inside of a curve to
/// rays starting in it (68 rays off by up to 99% in distance, 1 hit/miss).
#[cfg(feature = "embree")]
#[test]
fn embree_round_curves_agree_with_the_rust_bvh() {
    use caustica::accel::crosscheck::{crosscheck, generate_rays};
    let sc =
        caustica::scene::load_scene(Path::new("tests/reference/curves/scene.xml"), &[]).unwrap();
    let a = common::build(&sc, caustica::accel::Backend::Embree);
    let b = common::build(&sc, caustica::accel::Backend::Bvh);
    let rays = generate_rays(&sc, 20000, 3);
    let rep = crosscheck(a.as_ref(), b.as_ref(), &rays, &sc);
    eprintln!("curves crosscheck: {rep:?}");
    assert_eq!(
        (rep.hit_mismatches, rep.id_mismatches),
        (0, 0),
        "{:#?}",
        rep.examples
    );
    assert!(rep.max_rel_distance_diff < 1e-4, "{rep:?}");
    assert!(rep.max_rel_normal_diff < 1e-5, "{rep:?}");
    assert_eq!(
        (
            rep.batch_mismatches_a,
            rep.batch_mismatches_b,
            rep.occluded_mismatches_a,
            rep.occluded_mismatches_b
        ),
        (0, 0, 0, 0),
        "{rep:?}"
    );
}

/// A bad curve file stops the load with the XML line, the curve file and
/// its line, and what was expected.
#[test]
fn a_bad_curve_file_names_its_line() {
    let dir = grids("curves");
    let cases = [
        (
            "short.txt",
            "0 0 0 1\n1 0 0\n",
            "line 2: expected 4 numbers",
        ),
        (
            "negative.txt",
            "0 0 0 1\n1 0 0 -1\n",
            "line 2: the radius must be >= 0",
        ),
        (
            "nan.txt",
            "0 0 0 1\nnan 0 0 1\n",
            "line 2: x must be finite",
        ),
    ];
    for (file, text, what) in cases {
        std::fs::write(dir.join(file), text).unwrap();
        let xml = format!(
            r#"<scene version="3.0.0">
  <shape type="linearcurve">
    <string name="filename" value="{file}"/>
  </shape>
</scene>"#
        );
        let e = load_err(&xml, &dir);
        assert!(
            e.contains(":3:") && e.contains(file) && e.contains(what),
            "{e}"
        );
    }
    let xml = r#"<scene version="3.0.0">
  <shape type="linearcurve">
    <string name="filename" value="short.txt"/>
    <emitter type="area"/>
  </shape>
</scene>"#;
    std::fs::write(dir.join("short.txt"), "0 0 0 1\n1 0 0 1\n").unwrap();
    let e = load_err(xml, &dir);
    assert!(
        e.contains(":2:") && e.contains("cannot carry an area emitter"),
        "{e}"
    );
}
