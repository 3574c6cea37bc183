//! Furnaces around coarse smooth-shaded meshes with the non-dielectric
//! BSDFs, against Mitsuba 3.9.1: a uniform environment of radiance 1 around
//! an 8x4 UV sphere (closed) or its upper half (an open cap facing the
//! camera), vertex normals the sphere's, so shading and geometric normals
//! differ by up to ~25 degrees. Where they disagree about a direction's
//! side, Mitsuba 3 keeps the sample and the ray goes where it points: into
//! a closed `twosided` object, whose inside reflects it until it leaves by
//! another such sample; through the open cap to the sky behind it. caustica
//! dropped those samples until parity18 (`src/scene/bsdf/mod.rs`, "Sides")
//! and was 0.6-1.5% darker (table in BENCHMARKS.md, "parity18").
//!
//! The expected means are Mitsuba 3.9.1 `scalar_rgb` `path` renders of the
//! same scenes (32x32, box filter, `independent` sampler), 256 spp x 12
//! seeds: made once by `bench/smooth_furnace.py --mitsuba` (the scenes of
//! [`furnace_xml`], the meshes of [`uv_sphere_obj`] written as `%f`), not at
//! test time.

mod common;

use common::*;

/// The 8x4 UV sphere of radius 1 (poles on z), smooth-shaded by its unit
/// position vectors, as OBJ text with six decimals; `cap` keeps the two
/// rings of faces around +z only (an open hemisphere).
fn uv_sphere_obj(cap: bool) -> String {
    let (nu, nv) = (8usize, 4usize);
    let rows = if cap { nv / 2 } else { nv };
    let mut v = Vec::new();
    for j in 0..=rows {
        let th = std::f64::consts::PI * j as f64 / nv as f64;
        for i in 0..=nu {
            let ph = 2.0 * std::f64::consts::PI * i as f64 / nu as f64;
            v.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
        }
    }
    let idx = |i: usize, j: usize| j * (nu + 1) + i + 1;
    let mut f = Vec::new();
    for j in 0..rows {
        for i in 0..nu {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            if j > 0 {
                f.push((a, c, b));
            }
            if j < nv - 1 {
                f.push((a, d, c));
            }
        }
    }
    let mut s = String::new();
    for p in &v {
        s += &format!("v {:.6} {:.6} {:.6}\n", p[0], p[1], p[2]);
    }
    for p in &v {
        s += &format!("vn {:.6} {:.6} {:.6}\n", p[0], p[1], p[2]);
    }
    for (a, b, c) in f {
        s += &format!("f {a}//{a} {b}//{b} {c}//{c}\n");
    }
    s
}

/// The furnace scene: camera at distance 4, fov 40, 32x32, `path` with
/// unbounded depth, the mesh `mesh.obj` with `bsdf`.
fn furnace_xml(bsdf: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="obj"><string name="filename" value="mesh.obj"/>
    {bsdf}
  </shape>
</scene>"#
    )
}

/// The image mean (over pixels and channels) of the furnace with `bsdf`
/// on the sphere or the cap, at `spp` and seed 3.
fn furnace_mean(cap: bool, bsdf: &str, spp: u32) -> f64 {
    let dir = std::env::temp_dir().join(format!(
        "caustica-smooth-brdf-furnace-{}-{cap}-{}",
        std::process::id(),
        bsdf.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("mesh.obj"), uv_sphere_obj(cap)).unwrap();
    let sc = load_xml(&furnace_xml(bsdf), &dir);
    let (img, stats) = render_image(&sc, caustica::accel::Backend::Bvh, spp, 3);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(stats.nonfinite, 0);
    let m = image_mean(&img);
    (m[0] + m[1] + m[2]) / 3.0
}

/// 1024 pixels x 512 spp. The spread of an image's mean over seeds is
/// 2.5e-4 to 4.2e-4 at 256 spp (Mitsuba, twelve seeds; caustica's alike),
/// so 1.2e-4 to 2.1e-4 at 512, and Mitsuba's means have standard errors of
/// 0.7e-4 to 1.2e-4: 2e-3 is over 8 combined standard errors, and a third
/// of the smallest gap of the old code (0.0055 on the plastic cap; 0.0063,
/// 0.0147 and 0.0074 for the others, at a 128-spp seed-3 run).
const TOL: f64 = 2e-3;
const SPP: u32 = 512;

fn check(cap: bool, bsdf: &str, mitsuba: f64, old: f64) {
    let m = furnace_mean(cap, bsdf, SPP);
    assert!(
        (m - mitsuba).abs() < TOL,
        "mean {m}, Mitsuba 3.9.1 {mitsuba} (before parity18: {old})"
    );
}

#[test]
fn twosided_diffuse_sphere_furnace_is_mitsubas() {
    check(
        false,
        r#"<bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.9"/></bsdf></bsdf>"#,
        MI_TWOSIDED_DIFFUSE,
        0.94212,
    );
}

#[test]
fn twosided_roughconductor_sphere_furnace_is_mitsubas() {
    check(
        false,
        r#"<bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf></bsdf>"#,
        MI_TWOSIDED_ROUGHCONDUCTOR,
        0.95923,
    );
}

#[test]
fn mirror_cap_furnace_is_mitsubas() {
    check(
        true,
        r#"<bsdf type="conductor"/>"#,
        MI_CAP_CONDUCTOR,
        0.96998,
    );
}

#[test]
fn plastic_cap_furnace_is_mitsubas() {
    check(
        true,
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.8"/></bsdf>"#,
        MI_CAP_PLASTIC,
        0.91340,
    );
}

// Mitsuba 3.9.1 scalar_rgb, 256 spp, mean of twelve seeds' image means
// (standard errors 7e-5, 1.2e-4, 1.0e-4, 7e-5).
const MI_TWOSIDED_DIFFUSE: f64 = 0.94829;
const MI_TWOSIDED_ROUGHCONDUCTOR: f64 = 0.97356;
const MI_CAP_CONDUCTOR: f64 = 0.97731;
const MI_CAP_PLASTIC: f64 = 0.91921;
