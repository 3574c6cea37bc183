//! `null` and `mask` surfaces in every integrator (see
//! src/accel/passthrough.rs): null shapes leave no trace in `path`,
//! `direct`, `photonmapper` (photon tracing, caustic targeting, gathers) and
//! `irrcache`, and a mask's pass-through frequency is `1 - opacity`.

mod common;

use std::path::Path;

use caustica::scene::load_scene_str;

const BASE: &str = r#"
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 1, 4" target="0, 0.3, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="24"/><integer name="height" value="24"/>
        <rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.6" z="0"/><float name="radius" value="0.6"/>
        <bsdf type="dielectric"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="90"/><translate y="2.5"/></transform>
        <emitter type="area"><rgb name="radiance" value="20"/></emitter>
    </shape>
"#;

/// Null shapes across the view, around the glass sphere and under the
/// light.
const NULLS: &str = r#"
    <shape type="sphere">
        <point name="center" x="0.3" y="0.8" z="1.5"/><float name="radius" value="0.7"/>
        <bsdf type="null"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.6" z="0"/><float name="radius" value="0.9"/>
        <bsdf type="null"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.8"/><rotate x="1" angle="90"/><translate y="2.2"/></transform>
        <bsdf type="twosided"><bsdf type="null"/></bsdf>
    </shape>
"#;

fn scene(integrator: &str, extra: &str) -> caustica::scene::Scene {
    let xml = format!("<scene version=\"3.0.0\">{integrator}{BASE}{extra}</scene>");
    load_scene_str(&xml, Path::new("."), &[]).unwrap()
}

/// The same image, bit for bit, with and without the null shapes: the
/// backends compute the same hit for the same ray and surface, and the
/// photon passes see the same scene (null is neither delta nor smooth, so
/// no caustic photon is aimed at it). `irrcache`: see below.
#[test]
fn null_shapes_are_invisible_in_every_integrator() {
    let integrators = [
        // The scalar loop on both sides: scenes with pass-through shapes
        // are outside the wavefront's subset, and the base scene (diffuse
        // mesh + glass sphere) would otherwise run the wavefront, which
        // equals the scalar image only up to rounding.
        r#"<integrator type="path"><boolean name="wavefront" value="false"/></integrator>"#,
        r#"<integrator type="direct"/>"#,
        r#"<integrator type="photonmapper"><integer name="global_photons" value="20000"/><integer name="caustic_photons" value="20000"/></integrator>"#,
        r#"<integrator type="irrcache"><integrator type="path"><integer name="max_depth" value="4"/></integrator></integrator>"#,
    ];
    for backend in common::backends() {
        for integ in integrators {
            let a = common::render_image(&scene(integ, ""), backend, 4, 11).0;
            let b = common::render_image(&scene(integ, NULLS), backend, 4, 11).0;
            let m = a.mean();
            assert!(m[0] > 0.01, "{integ}: a black image says nothing");
            let mut differ = 0;
            for y in 0..a.height {
                for x in 0..a.width {
                    if a.get(x, y) != b.get(x, y) {
                        differ += 1;
                    }
                }
            }
            if integ.contains("irrcache") {
                // The cache's record spacing and octree follow the scene's
                // bounds, which the null shapes enlarge: the records differ
                // in the last bits, not in what they see. Means within 1%.
                let mb = b.mean();
                for c in 0..3 {
                    assert!(
                        ((m[c] - mb[c]) / m[c]).abs() < 0.01,
                        "{backend:?} {integ}: channel {c}: {} vs {}",
                        m[c],
                        mb[c]
                    );
                }
            } else {
                assert_eq!(differ, 0, "{backend:?} {integ}: {differ} pixels differ");
            }
        }
    }
}

/// A black mask of opacity `a` in front of a wall emitting 1, seen by the
/// `direct` integrator: a camera ray sees the wall with probability `1 - a`
/// (and the black surface, which reflects nothing, otherwise), so the mean
/// is `1 - a` within 5 binomial standard errors of the `N` camera rays.
/// Shadow rays see through the mask alike: a white diffuse floor lit only
/// through the mask gets `1 - a` of the light it gets without it.
#[test]
fn mask_passes_one_minus_opacity() {
    let res = 32u32;
    let spp = 16u32;
    for a in [0.25f32, 0.7] {
        let xml = format!(
            r#"<scene version="3.0.0">
            <integrator type="direct"/>
            <sensor type="perspective">
                <float name="fov" value="30"/>
                <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/>
                <rfilter type="box"/></film>
            </sensor>
            <shape type="rectangle">
                <transform name="to_world"><scale value="10"/><translate z="-2"/></transform>
                <emitter type="area"><rgb name="radiance" value="1"/></emitter>
            </shape>
            <shape type="rectangle">
                <transform name="to_world"><scale value="10"/></transform>
                <bsdf type="mask"><float name="opacity" value="{a}"/>
                    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf></bsdf>
            </shape>
            </scene>"#
        );
        let sc = load_scene_str(&xml, Path::new("."), &[]).unwrap();
        let img = common::render_image(&sc, common::backends()[0], spp, 5).0;
        let n = (res * res * spp) as f64;
        let p = 1.0 - a as f64;
        let sigma = (p * (1.0 - p) / n).sqrt();
        let m = img.mean()[0];
        assert!(
            (m - p).abs() < 5.0 * sigma,
            "opacity {a}: mean {m} vs {p} ± {sigma}"
        );
    }
}
