//! `direct` with several emitter samples and delta lights: where caustica
//! departs from Mitsuba 3 on purpose.
//!
//! Mitsuba 3.9.1's `direct` (`src/integrators/direct.cpp`, line 180) weights
//! an emitter sample by `select(ds.delta, 1, mis * m_weight_lum)`: a point or
//! spot light sampled `emitter_samples` = N times per shading point is summed
//! N times without the 1/N, so it comes out N times too bright. The one
//! public scene that shows it, mitsuba-data `scenes/hello.xml` (N = 4, point
//! lights), is the coverage run's `mean-off` row: caustica 0.0086, Mitsuba
//! 0.0346 at 32 px (Mitsuba at N = 1 gives 0.008596 at 128 x 96, caustica
//! 0.008601; `scenes/README.md`). caustica divides by N for every light.
//! These tests hold that against the closed form, so a change that copied
//! Mitsuba's weight would fail them (by a factor N = 4).

mod common;

use common::*;
use std::f32::consts::PI;

/// A diffuse plane z = 0 of albedo `rho` under a point light of intensity
/// `I` at height 2, seen straight down through a 2° field of view from
/// height 1: L = rho/pi * I / 4 at the foot of the light, and across the
/// field (radius tan(1°) = 0.0175 on the plane) cos(theta)/d^2 changes by
/// (1 + r^2/4)^-1.5 - 1 = -1.1e-4. The render's only randomness is the
/// pixel position, so the image mean must be within 1e-3 of L (the 1.1e-4
/// of the footprint plus f32 rounding, far below the factor 4 of the bug).
fn point_light_xml(emitter_samples: u32, bsdf_samples: u32) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="direct">
        <integer name="emitter_samples" value="{emitter_samples}"/>
        <integer name="bsdf_samples" value="{bsdf_samples}"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="2"/>
        <transform name="to_world">
            <lookat origin="0, 0, 1" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="8"/>
            <integer name="height" value="8"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="point">
        <point name="position" x="0" y="0" z="2"/>
        <rgb name="intensity" value="10"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world"><scale value="10"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
</scene>"#
    )
}

fn image_mean(xml: &str) -> f64 {
    let dir = std::env::temp_dir();
    let sc = load_xml(xml, &dir);
    let (img, stats) = render_image(&sc, caustica::accel::Backend::default_available(), 16, 1);
    assert_eq!(stats.nonfinite, 0);
    let (w, h) = (8, 8);
    let mut s = 0.0f64;
    for y in 0..h {
        for x in 0..w {
            s += img.get(x, y)[0] as f64;
        }
    }
    s / (w * h) as f64
}

#[test]
fn point_light_sampled_n_times_is_weighted_by_one_over_n() {
    let analytic = (0.5 / PI * 10.0 / 4.0) as f64;
    for (ne, nb) in [(1, 0), (4, 0), (4, 1), (7, 3)] {
        let m = image_mean(&point_light_xml(ne, nb));
        let rel = m / analytic - 1.0;
        assert!(
            rel.abs() < 1e-3,
            "emitter_samples={ne} bsdf_samples={nb}: mean {m} against rho/pi I/h^2 = {analytic} ({:+.4}%)",
            100.0 * rel
        );
    }
}
