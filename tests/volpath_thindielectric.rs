//! `thindielectric` in the volumetric path tracer behaves as Mitsuba 3's
//! `volpath` has it: Mitsuba flags the sheet's transmission lobe `Null`
//! (`src/bsdfs/thindielectric.cpp`), so a path stepping through it counts
//! no bounce against `max_depth`, and a shadow ray passes through it,
//! scaled by `eval_null_transmission = 1 - R'`. Found on Mitsuba's own test
//! scene `tests/scenes/participating_media/test_homo_area_light_volpath.xml`
//! (a medium inside a thin-dielectric sphere, `max_depth` 6), which rendered
//! 10% darker than Mitsuba while the sheet counted as a bounce and blocked
//! light sampling.
//!
//! The cases are analytic: a pane of `int_ior` 1.5 seen and lit at normal
//! incidence, where one interface reflects `R = (0.5 / 2.5)^2 = 0.04` and
//! the sheet `R' = 2R / (1 + R)`, transmits `T' = 1 - R'`.

mod common;

use std::f64::consts::PI;

use caustica::scene::load_scene_str;
use common::*;

/// An orthographic camera at z = 3 looking down -z over [-0.5, 0.5]^2.
fn ortho(spp: u32, res: u32, max_depth: i32) -> String {
    format!(
        r#"<integrator type="volpath"><integer name="max_depth" value="{max_depth}"/></integrator>
    <sensor type="orthographic">
        <transform name="to_world"><scale value="0.5"/><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
        <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/><rfilter type="box"/></film>
    </sensor>"#
    )
}

/// An absorbing slab z in [z0, z0 + 1] (optical depth `tau`) in a null cube.
fn slab(z0: f32, tau: f64) -> String {
    format!(
        r#"<medium type="homogeneous" id="m"><float name="albedo" value="0"/><float name="sigma_t" value="{tau}"/></medium>
        <shape type="cube">
        <transform name="to_world"><scale x="4" y="4" z="0.5"/><translate z="{c}"/></transform>
        <bsdf type="null"/><ref name="interior" id="m"/>
    </shape>"#,
        c = z0 + 0.5
    )
}

/// A thin-dielectric pane at height `z`, covering the view.
fn pane(z: f32) -> String {
    format!(
        r#"<shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="{z}"/></transform>
        <bsdf type="thindielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf></shape>"#
    )
}

/// `T'` of the pane at normal incidence.
fn t_sheet() -> f64 {
    let r = (0.5f64 / 2.5).powi(2);
    1.0 - 2.0 * r / (1.0 + r)
}

#[test]
fn stepping_through_a_pane_is_not_a_bounce() {
    // With max_depth 1 only emission reached without a bounce counts. The
    // camera looks through the pane and an absorbing slab (tau 0.7) at an
    // emitter of radiance 1: the pane's transmission, chosen with
    // probability T' at weight 1, is no bounce, so L = T' exp(-tau); were it
    // a bounce, the image would be black. Per path a Bernoulli(T' exp(-tau))
    // outcome: 16384 paths, standard deviation <= 0.0039, so 0.016 is
    // 4 sigma.
    let tau = 0.7f64;
    let xml = format!(
        r#"<scene version="3.0.0">{}{}{}
        <shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape></scene>"#,
        ortho(64, 16, 1),
        pane(2.0),
        slab(-0.5, tau)
    );
    let scene = load_scene_str(&xml, &std::env::temp_dir(), &[]).unwrap();
    let got = image_mean(&render_run(&scene, backends()[0], 64, 1).img);
    let want = t_sheet() * (-tau).exp();
    for c in got {
        assert!((c - want).abs() < 0.016, "{got:?} vs {want}");
    }
}

#[test]
fn shadow_rays_pass_through_a_pane() {
    // A white diffuse floor at z = 0 under a directional light of irradiance
    // 1 along -z, seen from above through a pane (z = 2) and an absorbing
    // slab (z in [0.5, 1.5], tau 0.6). The camera path steps through the
    // pane with probability T' (weight 1); the light's shadow ray crosses the
    // slab and the pane: L = T' (1/pi) exp(-2 tau) T'. max_depth 2 keeps
    // the floor's direct light only; were the pane opaque to shadow rays,
    // the image would be black. Bernoulli-like weights of at most 1/pi over
    // 16384 paths: 4 sigma < 0.006.
    let tau = 0.6f64;
    let xml = format!(
        r#"<scene version="3.0.0">{}{}{}
        <shape type="rectangle"><transform name="to_world"><scale value="5"/></transform>
            <bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf></shape>
        <emitter type="directional"><vector name="direction" value="0,0,-1"/><rgb name="irradiance" value="1"/></emitter>
        </scene>"#,
        ortho(64, 16, 2),
        pane(2.0),
        slab(0.5, tau)
    );
    let scene = load_scene_str(&xml, &std::env::temp_dir(), &[]).unwrap();
    let got = image_mean(&render_run(&scene, backends()[0], 64, 2).img);
    let want = t_sheet() * t_sheet() * (-2.0 * tau).exp() / PI;
    for c in got {
        assert!((c - want).abs() < 0.006, "{got:?} vs {want}");
    }
}
