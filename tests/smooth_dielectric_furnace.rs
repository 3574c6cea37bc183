//! A furnace around smooth-shaded glass: a closed, lossless dielectric
//! mesh with interpolated vertex normals in a uniform environment of
//! radiance 1. Each path's throughput is a product of lobe weights `R / R`,
//! `T / T` and radiance scalings that telescope to `(n_camera / n_sky)^2 =
//! 1`, so every pixel is 1 in expectation (Russian roulette is the only
//! randomness; a scattering medium of albedo 1 inside keeps it so). The
//! samples where the shading and geometric normals disagree about a side
//! are where a renderer can lose or make light: the old geometric test
//! dropped them (image mean 0.990 for glass, 0.989 for thin glass on this
//! mesh; 0.971 on an 8x4 UV sphere), and Mitsuba 3's lobe-based scaling
//! makes 0.9999 on that UV sphere (`src/scene/bsdf/mod.rs`, "Sides").

mod common;

use common::*;

/// A level-1 icosphere (80 faces: shading and geometric normals differ by
/// up to ~16 degrees) of radius 1 with unit vertex normals, as OBJ text.
fn smooth_icosphere_obj() -> String {
    let m = icosphere(1, 1.0);
    let mut s = String::new();
    for p in &m.positions {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for p in &m.positions {
        let n = p.normalize();
        s += &format!("vn {} {} {}\n", n.x, n.y, n.z);
    }
    for t in &m.indices {
        let [a, b, c] = t.map(|i| i + 1);
        s += &format!("f {a}//{a} {b}//{b} {c}//{c}\n");
    }
    s
}

/// The furnace with `bsdf` (XML) on the sphere, `inside` (XML, may be
/// empty) nested in the shape, rendered by `integrator`; its image mean
/// and worst pixel.
fn furnace_mean(integrator: &str, bsdf: &str, inside: &str, spp: u32) -> (f64, f64) {
    let dir = std::env::temp_dir().join(format!(
        "caustica-smooth-furnace-{}-{integrator}-{}",
        std::process::id(),
        bsdf.len() + inside.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("sphere.obj"), smooth_icosphere_obj()).unwrap();
    let xml = format!(
        r#"<scene version="3.0.0">
  <integrator type="{integrator}"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="obj"><string name="filename" value="sphere.obj"/>
    {bsdf}
    {inside}
  </shape>
</scene>"#
    );
    let sc = load_xml(&xml, &dir);
    let (img, stats) = render_image(&sc, caustica::accel::Backend::Bvh, spp, 3);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(stats.nonfinite, 0);
    let worst = img
        .pixels
        .iter()
        .map(|p| (p[0] as f64 - 1.0).abs())
        .fold(0.0, f64::max);
    (image_mean(&img)[0], worst)
}

/// 1024 pixels x 64 spp = 65536 paths; the roulette's survival
/// `1 - 2^-12` per bounce after depth 5 gives each path a relative variance
/// near `2^-12` per bounce, a standard error of the mean near 1e-4 for ten
/// bounces: 2e-3 is some 20 standard errors, and 5x under the old code's
/// loss (1%).
const TOL: f64 = 2e-3;

#[test]
fn smooth_glass_furnace_is_one() {
    let (m, _) = furnace_mean(
        "path",
        r#"<bsdf type="dielectric"><float name="int_ior" value="1.5"/></bsdf>"#,
        "",
        64,
    );
    assert!((m - 1.0).abs() < TOL, "mean {m}, expected 1");
}

#[test]
fn smooth_thin_glass_furnace_is_one() {
    let (m, worst) = furnace_mean(
        "path",
        r#"<bsdf type="thindielectric"><float name="int_ior" value="1.5"/></bsdf>"#,
        "",
        64,
    );
    assert!((m - 1.0).abs() < TOL, "mean {m}, expected 1");
    // A thin sheet has no radiance scaling: every path is 1 but for the
    // roulette's 1/q, so no pixel strays beyond a few terminated paths.
    assert!(worst < 0.05, "worst pixel off by {worst}");
}

/// volpath, with a non-absorbing scattering medium inside the glass (the
/// case of mitsuba-data's `test_homo_dielectric_envmap`): still 1.
#[test]
fn smooth_glass_with_a_scattering_medium_furnace_is_one() {
    let (m, _) = furnace_mean(
        "volpath",
        r#"<bsdf type="dielectric"><float name="int_ior" value="1.5"/></bsdf>"#,
        r#"<medium type="homogeneous" name="interior">
             <rgb name="albedo" value="1"/><float name="sigma_t" value="2"/>
           </medium>"#,
        64,
    );
    assert!((m - 1.0).abs() < TOL, "mean {m}, expected 1");
}
