//! Mitsuba 3's `depth` integrator against the exact distance.

mod common;

use std::path::Path;

use common::*;

/// A plane facing the camera at z = 4 (perspective camera at the origin,
/// looking along +z, `fov` 60 on x, `near_clip` 0.5, box filter, 9 x 7
/// pixels). Along the direction `(sx, sy, 1)` the ray starts at the near
/// plane (Mitsuba's perspective sensor moves its origin there), so the
/// depth is `(4 - 0.5) |(sx, sy, 1)|`; each pixel's expected value is that
/// averaged over the pixel by a 64 x 64 midpoint rule (f64). The depth
/// spans up to 5% across an edge pixel (a per-sample standard deviation of
/// at most ~1.5%), so at 1024 spp a pixel mean's noise is at most ~0.05%
/// (measured at 256 spp: within ±0.31% over the 63 pixels): 0.4% holds
/// it and still catches a depth from the camera instead of the near plane
/// (+14%) or along z instead of the ray (up to -18% at the corners).
#[test]
fn depth_is_the_distance_from_the_near_plane_along_the_ray() {
    let (w, h) = (9usize, 7usize);
    let scene = load_xml(
        &format!(
            r#"<scene version="3.0.0">
        <integrator type="depth"/>
        <shape type="rectangle"><transform name="to_world"><scale value="20"/><translate z="4"/></transform></shape>
        <sensor type="perspective"><float name="fov" value="60"/><float name="near_clip" value="0.5"/>
            <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/><rfilter type="box"/></film>
        </sensor>
        </scene>"#
        ),
        Path::new("."),
    );
    let tx = (30f64).to_radians().tan();
    let ty = tx * h as f64 / w as f64;
    for backend in backends() {
        let (img, _) = render_image(&scene, backend, 1024, 1);
        for j in 0..h {
            for i in 0..w {
                let n = 64;
                let mut want = 0.0;
                for a in 0..n {
                    for b in 0..n {
                        let u = (i as f64 + (a as f64 + 0.5) / n as f64) / w as f64;
                        let v = (j as f64 + (b as f64 + 0.5) / n as f64) / h as f64;
                        let (sx, sy) = (tx * (2.0 * u - 1.0), ty * (2.0 * v - 1.0));
                        want += 3.5 * (sx * sx + sy * sy + 1.0).sqrt();
                    }
                }
                want /= (n * n) as f64;
                let got = img.pixels[j * w + i];
                for c in got {
                    assert!(
                        ((c as f64 - want) / want).abs() < 4e-3,
                        "{backend:?} pixel ({i}, {j}): {got:?}, want {want}"
                    );
                }
            }
        }
    }
    // A miss is 0.
    let empty = load_xml(
        r#"<scene version="3.0.0"><integrator type="depth"/>
        <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
        </scene>"#,
        Path::new("."),
    );
    let (img, _) = render_image(&empty, backends()[0], 4, 1);
    assert!(img.pixels.iter().all(|p| *p == [0.0; 3]));
}
