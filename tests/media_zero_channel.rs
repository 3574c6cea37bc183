//! `volpath` and `volpathmis` in homogeneous media whose extinction is
//! exactly 0 in one RGB channel, sigma_t = (1, 0, 0.5) or (0.7, 0, 1.2):
//! analytic answers for absorption, single scattering and a lossless
//! furnace (multiple scattering). With the path's channel sampling the
//! distances and weighting alone (Mitsuba 3's `volpath`, caustica's before
//! `media::has_lone_zero`), the third of the paths the zero channel draws
//! never scatter, so the other channels lose their scattered light (2/3 of
//! it at single scattering), and in an unbounded medium the zero channel's
//! light escapes only on those paths (1/3 of it).

mod common;

use std::f64::consts::PI;

use common::*;

const INTEGRATORS: [&str; 2] = ["volpath", "volpathmis"];

/// A perspective camera at the origin inside medium `m`, looking down -z.
fn inside_camera(integrator: &str, spp: u32, res: u32) -> String {
    format!(
        r#"<integrator type="{integrator}"/>
        <sensor type="perspective"><float name="fov" value="60"/>
            <ref id="m"/>
            <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
            <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/><rfilter type="box"/></film>
        </sensor>"#
    )
}

#[test]
fn absorption_with_a_zero_channel() {
    // Camera at the centre of a medium of sigma_t = (0.7, 0, 1.2) and
    // albedo (0.8, 0.5, 0.6), under a constant environment of radiance 1.
    // Unbounded medium: no light of a channel with sigma_t > 0 reaches the
    // camera (every path of it collides, scatters and is absorbed), the
    // zero channel's passes unattenuated: exactly (0, 1, 0). The old
    // volpath gave green 1/3 (only the green-sampled third of the paths
    // escaped). Inside a null sphere of radius 1, albedo 0: exp(-sigma_t)
    // per channel, (0.497, 1, 0.301). Standard error: the balance weight
    // of an escape is at most 3 (green: 3 with probability 1/3, standard
    // deviation sqrt(2) per path), 16 x 16 x 64 = 16384 paths: se <= 0.011;
    // tolerance 0.05 (4.5 se; the old volpath's 0.336 is 0.66 below).
    let dir = std::env::temp_dir();
    let env = r#"<emitter type="constant"><rgb name="radiance" value="1"/></emitter>"#;
    let s = [0.7f64, 0.0, 1.2];
    for integ in INTEGRATORS {
        let unbounded = format!(
            r#"<scene version="3.0.0">{}{env}
            <medium type="homogeneous" id="m"><rgb name="albedo" value="0.8, 0.5, 0.6"/><rgb name="sigma_t" value="0.7, 0, 1.2"/></medium>
            </scene>"#,
            inside_camera(integ, 64, 16)
        );
        let sphere = format!(
            r#"<scene version="3.0.0">{}{env}
            <medium type="homogeneous" id="m"><float name="albedo" value="0"/><rgb name="sigma_t" value="0.7, 0, 1.2"/></medium>
            <shape type="sphere"><float name="radius" value="1"/><bsdf type="null"/><ref name="interior" id="m"/></shape>
            </scene>"#,
            inside_camera(integ, 64, 16)
        );
        for (xml, want) in [
            (unbounded, [0.0, 1.0, 0.0]),
            (sphere, s.map(|s| (-s).exp())),
        ] {
            let got = image_mean(&render_run(&load_xml(&xml, &dir), backends()[0], 64, 21).img);
            println!("{integ}: {got:?} (exact {want:?})");
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() < 0.05,
                    "{integ} channel {c}: {got:?} vs {want:?}\n{xml}"
                );
            }
        }
    }
}

#[test]
fn single_scattering_with_a_zero_channel() {
    // tests/media.rs's single_scattering_in_a_thin_slab with sigma_t =
    // (1, 0, 0.5) and albedo (0.8, 0.5, 0.6): a directional light
    // (irradiance 1, along -z) on a slab of thickness d = 0.3 seen from
    // straight above, max_depth 2, isotropic: L_c = a_c / (4 pi) (1 -
    // exp(-2 sigma_c d)) / 2 = (0.01436, 0, 0.00619). The old volpath gave
    // 2/3 of red and blue (the green-sampled paths never scatter: 0.00941,
    // 0.00406 here). 16 x 16 x 256 = 65536 paths; the grey slab's relative
    // error measured under 1% (tests/media.rs), 5% allowed; green exactly
    // 0.
    let dir = std::env::temp_dir();
    let (d, s, a) = (0.3f64, [1.0f64, 0.0, 0.5], [0.8f64, 0.5, 0.6]);
    let want: Vec<f64> = (0..3)
        .map(|c| a[c] / (4.0 * PI) * (1.0 - (-2.0 * s[c] * d).exp()) / 2.0)
        .collect();
    for integ in INTEGRATORS {
        let xml = format!(
            r#"<scene version="3.0.0">
            <integrator type="{integ}"><integer name="max_depth" value="2"/></integrator>
            <sensor type="orthographic">
                <transform name="to_world"><scale value="0.5"/><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
                <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
                <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/><rfilter type="box"/></film>
            </sensor>
            <medium type="homogeneous" id="m"><rgb name="albedo" value="0.8, 0.5, 0.6"/><rgb name="sigma_t" value="1, 0, 0.5"/></medium>
            <shape type="cube">
                <transform name="to_world"><scale x="4" y="4" z="{h}"/><translate z="{h}"/></transform>
                <bsdf type="null"/><ref name="interior" id="m"/>
            </shape>
            <emitter type="directional"><vector name="direction" value="0,0,-1"/><rgb name="irradiance" value="1"/></emitter>
            </scene>"#,
            h = d / 2.0
        );
        let got = image_mean(&render_run(&load_xml(&xml, &dir), backends()[0], 256, 3).img);
        println!("{integ}: {got:?} (exact {want:?})");
        assert_eq!(got[1], 0.0, "{integ}: {got:?}");
        for c in [0, 2] {
            assert!(
                ((got[c] - want[c]) / want[c]).abs() < 0.05,
                "{integ} channel {c}: {got:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn lossless_furnace_with_a_zero_channel() {
    // tests/media.rs's furnace: inside a unit sphere whose wall emits 1
    // and reflects diffusely with rho = 0.9, a medium of albedo 1 (in the
    // channels where it scatters) keeps the radiance at 1 / (1 - rho) = 10
    // in every channel whatever sigma_t: multiple scattering with an exact
    // answer. sigma_t = (1, 0, 0.5). The old volpath lost the red and blue
    // light of every scattering path the green channel drew (measured
    // 6.92 / 7.40 / 6.86 here). In this scene, whose only medium has the
    // zero channel, volpath is volpathmis, to the bit. 8 x 8 x 256 paths
    // of ~10 bounces; the balance weights are at most 3 times a grey
    // medium's, whose furnace measured ~0.5% (tests/media.rs); 3% allowed.
    let dir = std::env::temp_dir();
    for integ in INTEGRATORS {
        let xml = format!(
            r#"<scene version="3.0.0">{}
            <medium type="homogeneous" id="m"><float name="albedo" value="1"/><rgb name="sigma_t" value="1, 0, 0.5"/></medium>
            <shape type="sphere"><float name="radius" value="1"/><boolean name="flip_normals" value="true"/>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.9"/></bsdf>
                <emitter type="area"><rgb name="radiance" value="1"/></emitter>
                <ref name="exterior" id="m"/>
            </shape>
            </scene>"#,
            inside_camera(integ, 256, 8)
        );
        let got = image_mean(&render_run(&load_xml(&xml, &dir), backends()[0], 256, 4).img);
        println!("{integ}: {got:?} (exact 10)");
        for c in 0..3 {
            assert!(
                ((got[c] - 10.0) / 10.0).abs() < 0.03,
                "{integ} channel {c}: {got:?} vs 10"
            );
        }
    }
}
