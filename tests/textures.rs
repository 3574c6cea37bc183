//! Texture lookups against Mitsuba 3.9.1: `bitmap` with every `filter_type` x
//! `wrap_mode`, `raw` on and off, with and without `to_uv`, and
//! `checkerboard` (with `to_uv`, with a bitmap as one colour, and its
//! defaults). The reference values come from `tests/textures/make_reference.py`
//! (it also wrote the 4 x 3 PNG they look up).
//!
//! Tolerance: 1e-3 absolute on values in [0, 1]. Mitsuba stores 8-bit images
//! in half precision (a relative rounding of at most 2^-11 = 4.9e-4 per texel,
//! and bilinear weights sum to 1); caustica keeps f32. A wrong texel, a wrong
//! wrap or a half-texel shift moves values by 0.03 or more in this image.

use std::path::Path;

use caustica::scene::texture::{uv_transform, Bitmap, Checkerboard, FilterType, Texture, WrapMode};
use glam::{Mat4, Vec2, Vec3};
use serde_json::Value;

const TOL: f32 = 1e-3;

fn reference() -> Value {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/textures/reference.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn vec3(v: &Value) -> Vec3 {
    let a: Vec<f32> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    Vec3::new(a[0], a[1], a[2])
}

/// The JSON matrices are row-major.
fn matrix(v: &Value) -> Mat4 {
    let mut rows = [[0.0f32; 4]; 4];
    for (r, row) in v.as_array().unwrap().iter().enumerate() {
        for (c, x) in row.as_array().unwrap().iter().enumerate() {
            rows[r][c] = x.as_f64().unwrap() as f32;
        }
    }
    Mat4::from_cols_array_2d(&rows).transpose()
}

fn image_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/textures/tex4x3.png")
}

#[test]
fn bitmap_and_checkerboard_match_mitsuba() {
    let r = reference();
    let uvs: Vec<Vec2> = r["uvs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Vec2::new(p[0].as_f64().unwrap() as f32, p[1].as_f64().unwrap() as f32))
        .collect();
    let to_uv = |name: &str| uv_transform(&matrix(&r["transforms"][name]));
    let mut checked = 0;
    for case in r["cases"].as_array().unwrap() {
        let tex = match case["kind"].as_str().unwrap() {
            "bitmap" => {
                let filter = FilterType::parse(case["filter_type"].as_str().unwrap()).unwrap();
                let wrap = WrapMode::parse(case["wrap_mode"].as_str().unwrap()).unwrap();
                let raw = case["raw"].as_bool().unwrap();
                let mut b = Bitmap::load(&image_path(), raw, filter, wrap).unwrap();
                b.to_uv = to_uv(case["to_uv"].as_str().unwrap());
                Texture::Bitmap(b.into())
            }
            "checkerboard" => Texture::Checkerboard(
                Checkerboard {
                    color0: Texture::Constant(Vec3::new(0.9, 0.5, 0.1)),
                    color1: Texture::Constant(Vec3::new(0.05, 0.2, 0.7)),
                    to_uv: to_uv(case["to_uv"].as_str().unwrap()),
                }
                .into(),
            ),
            "checkerboard_bitmap" => {
                let b = Bitmap::load(&image_path(), false, FilterType::Nearest, WrapMode::Repeat)
                    .unwrap();
                Texture::Checkerboard(
                    Checkerboard {
                        color0: Texture::Constant(Vec3::splat(0.4)),
                        color1: Texture::Bitmap(b.into()),
                        to_uv: glam::Affine2::IDENTITY,
                    }
                    .into(),
                )
            }
            "checkerboard_default" => {
                let t = Texture::Checkerboard(
                    Checkerboard {
                        color0: Texture::Constant(Vec3::splat(0.4)),
                        color1: Texture::Constant(Vec3::splat(0.2)),
                        to_uv: glam::Affine2::IDENTITY,
                    }
                    .into(),
                );
                let m = case["mean"].as_f64().unwrap() as f32;
                assert!((t.mean() - m).abs() < 1e-6, "mean {} vs {m}", t.mean());
                t
            }
            k => panic!("unknown case kind {k}"),
        };
        for (uv, want) in uvs.iter().zip(case["values"].as_array().unwrap()) {
            let want = vec3(want);
            let got = tex.eval_uv(*uv);
            assert!(
                got.abs_diff_eq(want, TOL),
                "{case:?}\n  at uv {uv}: caustica {got}, Mitsuba {want}",
                case = {
                    let mut c = case.clone();
                    c.as_object_mut().unwrap().remove("values");
                    c
                }
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 41 * 11);
}

#[test]
fn checkerboard_edges_and_to_uv_rule() {
    // Exactly 1/2 belongs to the lower half (Mitsuba's `frac > 0.5`).
    let c = Checkerboard {
        color0: Texture::Constant(Vec3::X),
        color1: Texture::Constant(Vec3::Y),
        to_uv: glam::Affine2::IDENTITY,
    };
    assert!(c.is_color0(Vec2::new(0.5, 0.5)));
    assert!(!c.is_color0(Vec2::new(0.5001, 0.5)));
    assert!(c.is_color0(Vec2::new(-0.25, -0.25)));
    // A translate in to_uv shifts the pattern: column 3 of the 4 x 4 matrix.
    let t = uv_transform(&Mat4::from_translation(Vec3::new(0.5, 0.0, 7.0)));
    assert_eq!(t.transform_point2(Vec2::ZERO), Vec2::new(0.5, 0.0));
    let c2 = Checkerboard { to_uv: t, ..c };
    assert!(!c2.is_color0(Vec2::new(0.1, 0.1)));
    // Non-finite uv: a colour, no panic.
    let _ = c2.eval(caustica::scene::texture::TexPoint::at_uv(Vec2::new(
        f32::NAN,
        f32::INFINITY,
    )));
}
