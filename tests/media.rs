//! Participating media and `volpath`/`volpathmis`: analytic cases
//! (transmittance, single scattering, the furnace), Mitsuba 3 parity
//! (`tests/media/*.xml`, references made by `tests/media/make_references.py`
//! with Mitsuba 3.9.1), and the log line of a scene without media.

mod common;

use std::f64::consts::PI;
use std::path::Path;

use caustica::film::output::read_image;
use caustica::scene::load_scene;
use common::*;

/// An orthographic camera at z = 3 looking down -z over [-0.5, 0.5]^2.
fn ortho(spp: u32, res: u32, integrator: &str, max_depth: i32) -> String {
    format!(
        r#"<integrator type="{integrator}"><integer name="max_depth" value="{max_depth}"/></integrator>
    <sensor type="orthographic">
        <transform name="to_world"><scale value="0.5"/><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
        <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/><rfilter type="box"/></film>
    </sensor>"#
    )
}

/// A slab z in [z0, z0 + thickness] over |x|, |y| < 4, bounded by a null
/// cube, holding medium `id`.
fn slab(id: &str, z0: f32, thickness: f32) -> String {
    format!(
        r#"<shape type="cube">
        <transform name="to_world"><scale x="4" y="4" z="{h}"/><translate z="{c}"/></transform>
        <bsdf type="null"/>
        <ref name="interior" id="{id}"/>
    </shape>"#,
        h = thickness / 2.0,
        c = z0 + thickness / 2.0
    )
}

#[test]
fn transmittance_through_a_slab() {
    // A camera looks straight at an emitter of radiance 1 through a purely
    // absorbing slab of thickness 1: each pixel is exp(-sigma_t) (free-flight
    // sampling: a path survives with probability T, weight 1). 16 x 16 x 64
    // = 16384 paths, a Bernoulli(T) mean: standard deviation
    // sqrt(T (1 - T) / 16384) <= 0.0039, so 0.016 is 4 sigma.
    let dir = std::env::temp_dir();
    let sigma = 0.7f64;
    let emitter = r#"<shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    // Homogeneous, and a constant grid (delta tracking) of the same density.
    let vol = write_vol("const.vol", 4, |_, _, _| 1.0);
    let media = [
        format!(
            r#"<medium type="homogeneous" id="m"><float name="albedo" value="0"/><float name="sigma_t" value="{sigma}"/></medium>"#
        ),
        format!(
            r#"<medium type="heterogeneous" id="m"><float name="albedo" value="0"/><float name="scale" value="{sigma}"/>
            <volume type="gridvolume" name="sigma_t"><string name="filename" value="{}"/>
            <transform name="to_world"><scale x="8" y="8" z="1"/><translate x="-4" y="-4" z="-0.5"/></transform></volume></medium>"#,
            vol.display()
        ),
    ];
    for (k, m) in media.iter().enumerate() {
        let xml = format!(
            "<scene version=\"3.0.0\">{}{m}{}{emitter}</scene>",
            ortho(64, 16, "volpath", -1),
            slab("m", -0.5, 1.0)
        );
        let scene = load_xml(&xml, &dir);
        let run = render_run(&scene, backends()[0], 64, 1);
        let got = image_mean(&run.img);
        let want = (-sigma).exp();
        for c in got {
            assert!((c - want).abs() < 0.016, "medium {k}: {got:?} vs {want}");
        }
        assert!(
            run.log
                .iter()
                .any(|l| l.contains("volumetric path tracing")),
            "{:?}",
            run.log
        );
    }
}

#[test]
fn heterogeneous_constant_sigma_t_is_bounded_by_its_box() {
    // Mitsuba 3's `heterogeneous` medium exists only inside its sigma_t
    // volume's box (`intersect_aabb` is `m_sigmat->bbox()`, checked with
    // Mitsuba 3.9.1), and a constant sigma_t is a `constvolume` whose box
    // is `to_world` of [0, 1]^3 (a plain value: [0, 1]^3). The slab below
    // is z in [-1, 1]; the camera sees x, y in [-0.5, 0.5] straight down at
    // an emitter of radiance 1, through an absorbing medium of sigma_t 0.7.
    // Box [-0.5, 0.5]^3: every ray crosses 1 unit, T = exp(-0.7). Box
    // [0, 1]^3: a quarter of the rays cross 1 unit, the rest none,
    // T = 0.75 + 0.25 exp(-0.7). (Unbounded, as before: exp(-1.4), 0.25
    // below the first.) 16384 Bernoulli(T) paths: 4 sigma < 0.016.
    let dir = std::env::temp_dir();
    let emitter = r#"<shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    let t = (-0.7f64).exp();
    let cases = [
        (
            r#"<volume type="constvolume" name="sigma_t"><float name="value" value="0.7"/>
            <transform name="to_world"><translate value="-0.5, -0.5, -0.5"/></transform></volume>"#,
            t,
        ),
        (r#"<float name="sigma_t" value="0.7"/>"#, 0.75 + 0.25 * t),
    ];
    for (sigma_t, want) in cases {
        let xml = format!(
            r#"<scene version="3.0.0">{}
            <medium type="heterogeneous" id="m"><float name="albedo" value="0"/>{sigma_t}</medium>
            {}{emitter}</scene>"#,
            ortho(64, 16, "volpath", -1),
            slab("m", -1.0, 2.0)
        );
        let scene = load_xml(&xml, &dir);
        let got = image_mean(&render_run(&scene, backends()[0], 64, 2).img);
        for c in got {
            assert!((c - want).abs() < 0.016, "{sigma_t}: {got:?} vs {want}");
        }
    }
}

#[test]
fn shadow_rays_carry_the_transmittance() {
    // A white diffuse plane at z = 0 under a directional light of
    // irradiance 1 along -z, seen from above, with an absorbing slab of
    // optical depth tau in between: the camera ray and the light's shadow
    // ray each cross it, so L = (1/pi) exp(-2 tau). The heterogeneous slab
    // is a ramp along z, exp(-tau) with tau = scale * the integral of the
    // trilinear lookup (0.25 + 0.5 z, exact for the ramp's linear
    // interpolation between texel centres, clamped at the ends: 0.5 * the
    // mean over the slab, computed below). 16384 paths, Bernoulli(exp(-tau))
    // weights of at most 1/pi: 4 sigma < 0.006.
    let dir = std::env::temp_dir();
    let vol = write_vol("ramp.vol", 4, |_, _, z| z);
    // Trilinear lookup of the ramp (texel centres 0.125..0.875 hold their z)
    // is z clamped to [0.125, 0.875]: its mean over z in [0,1].
    let ramp_mean = {
        let n = 100000;
        (0..n)
            .map(|i| ((i as f64 + 0.5) / n as f64).clamp(0.125, 0.875))
            .sum::<f64>()
            / n as f64
    };
    let cases = [
        (
            r#"<medium type="homogeneous" id="m"><float name="albedo" value="0"/><float name="sigma_t" value="0.6"/></medium>"#.to_string(),
            0.6f64,
        ),
        (
            format!(
                r#"<medium type="heterogeneous" id="m"><float name="albedo" value="0"/><float name="scale" value="1.2"/>
                <volume type="gridvolume" name="sigma_t"><string name="filename" value="{}"/>
                <transform name="to_world"><scale x="8" y="8" z="1"/><translate x="-4" y="-4" z="0.5"/></transform></volume></medium>"#,
                vol.display()
            ),
            1.2 * ramp_mean,
        ),
    ];
    for (m, tau) in cases {
        let xml = format!(
            r#"<scene version="3.0.0">{}{m}{}
            <shape type="rectangle"><transform name="to_world"><scale value="5"/></transform>
                <bsdf type="diffuse"><rgb name="reflectance" value="1"/></bsdf></shape>
            <emitter type="directional"><vector name="direction" value="0,0,-1"/><rgb name="irradiance" value="1"/></emitter>
            </scene>"#,
            ortho(64, 16, "volpath", 2),
            slab("m", 0.5, 1.0)
        );
        let scene = load_xml(&xml, &dir);
        let got = image_mean(&render_run(&scene, backends()[0], 64, 2).img);
        let want = (-2.0 * tau).exp() / PI;
        for c in got {
            assert!((c - want).abs() < 0.006, "tau {tau}: {got:?} vs {want}");
        }
    }
}

#[test]
fn single_scattering_in_a_thin_slab() {
    // Directional light (irradiance E = 1, along -z) on a slab of
    // thickness d, seen from straight above, single scattering only
    // (max_depth 2): L = a E p(back) (1 - exp(-2 sigma d)) / 2, with
    // p(back) = (1 - g^2) / (4 pi (1 + g)^3) for HG (1/(4 pi) isotropic)
    // and 3 (1 + 1) / (16 pi) for Rayleigh.
    // For sigma 1, d 0.3, a 0.8: L ~ 0.0288 (g 0), 0.0097 (g 0.3) and
    // 0.0432 (Rayleigh). The
    // per-path estimate is bounded by a E p_max / ... ; at 16 x 16 x 256 =
    // 65536 paths its relative standard error measured below 1%; 4% is the
    // tolerance.
    let dir = std::env::temp_dir();
    let (sigma, d, a) = (1.0f64, 0.3f64, 0.8f64);
    for (phase, p_back) in [
        (r#"<phase type="isotropic"/>"#.to_string(), 1.0 / (4.0 * PI)),
        (
            r#"<phase type="hg"><float name="g" value="0.3"/></phase>"#.to_string(),
            (1.0 - 0.09) / (4.0 * PI * 1.3f64.powi(3)),
        ),
        (r#"<phase type="rayleigh"/>"#.to_string(), 3.0 / (8.0 * PI)),
    ] {
        for integ in ["volpath", "volpathmis"] {
            let xml = format!(
                r#"<scene version="3.0.0">{}
                <medium type="homogeneous" id="m"><float name="albedo" value="{a}"/><float name="sigma_t" value="{sigma}"/>{phase}</medium>
                {}
                <emitter type="directional"><vector name="direction" value="0,0,-1"/><rgb name="irradiance" value="1"/></emitter>
                </scene>"#,
                ortho(256, 16, integ, 2),
                slab("m", 0.0, d as f32)
            );
            let scene = load_xml(&xml, &dir);
            let got = image_mean(&render_run(&scene, backends()[0], 256, 3).img);
            let want = a * p_back * (1.0 - (-2.0 * sigma * d).exp()) / 2.0;
            for c in got {
                assert!(
                    ((c - want) / want).abs() < 0.04,
                    "{integ} {phase}: {got:?} vs {want}"
                );
            }
        }
    }
}

/// The inside of a unit sphere whose wall emits `le` inward and reflects
/// diffusely with `rho`, filled with medium `medium` (the sensor inside it).
fn furnace(rho: f64, medium: &str, spp: u32) -> String {
    format!(
        r#"<scene version="3.0.0">
        <integrator type="volpath"/>
        {medium}
        <sensor type="perspective"><float name="fov" value="60"/>
            <ref id="m"/>
            <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
            <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
        </sensor>
        <shape type="sphere"><float name="radius" value="1"/><boolean name="flip_normals" value="true"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="{rho}"/></bsdf>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter>
            <ref name="exterior" id="m"/>
        </shape>
        </scene>"#
    )
}

#[test]
fn furnace_with_a_lossless_medium() {
    // In a closed furnace whose wall emits Le = 1 and reflects with albedo
    // rho, the radiance is Le / (1 - rho) everywhere; a medium of albedo 1
    // inside keeps the field uniform (it scatters but loses nothing), so the
    // image must stay at 1 / (1 - rho): 10 at rho 0.9 and 1000 at 0.999,
    // whatever sigma_t and g. (A medium of albedo < 1 has no closed form in
    // this furnace; the scene format has no emitting media, which a furnace
    // at the medium's albedo would need.) Tolerances: at rho 0.9, 8 x 8 x
    // 256 paths of mean length ~10 bounces, measured relative error ~0.5%,
    // 2% allowed; at 0.999, paths of ~1000 bounces, 3%.
    let dir = std::env::temp_dir();
    for (rho, spp, tol) in [(0.9, 256, 0.02), (0.999, 128, 0.03)] {
        for m in [
            r#"<medium type="homogeneous" id="m"><float name="albedo" value="1"/><float name="sigma_t" value="2"/></medium>"#,
            r#"<medium type="homogeneous" id="m"><float name="albedo" value="1"/><float name="sigma_t" value="0.5"/><phase type="hg"><float name="g" value="0.7"/></phase></medium>"#,
        ] {
            let scene = load_xml(&furnace(rho, m, spp), &dir);
            let got = image_mean(&render_run(&scene, backends()[0], spp, 4).img);
            let want = 1.0 / (1.0 - rho);
            for c in got {
                assert!(
                    ((c - want) / want).abs() < tol,
                    "rho {rho}: {got:?} vs {want}\n{m}"
                );
            }
        }
    }
    // Black walls: the radiance is Le = 1 exactly for any lossless medium.
    let scene = load_xml(
        &furnace(
            0.0,
            r#"<medium type="homogeneous" id="m"><float name="albedo" value="1"/><float name="sigma_t" value="3"/></medium>"#,
            256,
        ),
        &dir,
    );
    let got = image_mean(&render_run(&scene, backends()[0], 256, 5).img);
    for c in got {
        assert!((c - 1.0).abs() < 0.02, "{got:?}");
    }
}

#[test]
fn media_free_scenes_render_as_path() {
    let dir = std::env::temp_dir();
    let xml = format!(
        r#"<scene version="3.0.0">{}
        <shape type="rectangle"><transform name="to_world"><scale value="5"/></transform>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape></scene>"#,
        ortho(4, 4, "volpath", -1)
    );
    let run = render_run(&load_xml(&xml, &dir), backends()[0], 4, 1);
    assert!(
        run.log
            .iter()
            .any(|l| l.contains("no participating media, so it renders as 'path'")),
        "{:?}",
        run.log
    );
    assert_eq!(run.report["estimator"], "path");
}

/// Our render of `tests/media/NAME.xml` against Mitsuba's.
fn parity(name: &str, spp: u32, mean_tol: f64, block_tol: f64) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/media");
    let scene = load_scene(&dir.join(format!("{name}.xml")), &[]).unwrap();
    let reference = read_image(&dir.join(format!("{name}.exr"))).unwrap();
    let (w, h) = (reference.width as usize, reference.height as usize);
    assert_eq!(
        (scene.film.width as usize, scene.film.height as usize),
        (w, h)
    );
    let sum = |px: &[[f32; 3]], x0: usize, y0: usize, n: usize| -> f64 {
        let mut s = 0.0;
        for y in y0..y0 + n {
            for x in x0..x0 + n {
                s += px[y * w + x].iter().map(|&v| v as f64).sum::<f64>();
            }
        }
        s
    };
    for integ in ["volpath", "volpathmis"] {
        let mut scene = scene.clone();
        scene.integrator.kind = integ.into();
        let (img, stats) = render_image(&scene, backends()[0], spp, 7);
        assert_eq!(stats.nonfinite, 0);
        let (mr, mc) = (sum(&reference.pixels, 0, 0, w), sum(&img.pixels, 0, 0, w));
        assert!(
            ((mc - mr) / mr).abs() < mean_tol,
            "{name} {integ}: mean {mc} vs Mitsuba {mr}"
        );
        for by in (0..h).step_by(16) {
            for bx in (0..w).step_by(16) {
                let r = sum(&reference.pixels, bx, by, 16);
                let c = sum(&img.pixels, bx, by, 16);
                if r < 0.02 * mr {
                    continue;
                }
                assert!(
                    ((c - r) / r).abs() < block_tol,
                    "{name} {integ}: block at ({bx}, {by}): {c} vs Mitsuba {r}"
                );
            }
        }
    }
}

// Tolerances: Mitsuba's references at 4096 spp have per-16x16-block
// relative noise well under 1%; ours at 256 spp, in these scenes, about 2%
// per block (measured) and 0.5% over the image; so 2% on the mean and 8% per
// block (16x16 blocks holding at least 2% of the image's energy) are about
// 4 sigma of our noise, and far below the error of a missing term (single
// scattering alone is 20-40% of these images). Measured at 1024 spp, the
// image means are 1.0043-1.0061 of Mitsuba's in all three scenes, and the
// same scene without its medium rendered by `path` is 1.0064 of Mitsuba's
// `path` (scalar_rgb and llvm_ad_rgb alike): that offset comes from the
// surfaces and the rectangle light, not from the media (an open question
// for the path tracer, outside these tests).
#[test]
fn homogeneous_slab_matches_mitsuba() {
    parity("slab", 256, 0.02, 0.08);
}

#[test]
fn medium_inside_glass_matches_mitsuba() {
    parity("glass", 256, 0.02, 0.08);
}

// The grid's cube stands 0.1 above the floor: with its bottom face on the
// floor, which medium a floor point's rays start in depends on which of two
// coplanar hits the intersector reports first, and the two renderers
// disagreed there by up to 34% per block (an ill-posed scene, not an
// estimator difference).
#[test]
fn heterogeneous_grid_matches_mitsuba() {
    parity("grid", 256, 0.02, 0.08);
}

#[test]
fn chromatic_extinction_for_both_weightings() {
    // sigma_t = (0.5, 1, 2) over a slab of thickness 1, absorbing: each
    // channel must come out exp(-sigma_t,c), whichever channel drew the
    // distances: volpath weights by that channel's density (weights up to
    // exp(1.5) = 4.5 when the red channel samples the blue one's), volpathmis
    // by the mean of the three. 16384 paths with weights bounded by 4.5:
    // 4 sigma under 0.035; volpathmis's weights are bounded by 3.
    let dir = std::env::temp_dir();
    let emitter = r#"<shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    for integ in ["volpath", "volpathmis"] {
        let xml = format!(
            r#"<scene version="3.0.0">{}<medium type="homogeneous" id="m"><float name="albedo" value="0"/><rgb name="sigma_t" value="0.5, 1, 2"/></medium>{}{emitter}</scene>"#,
            ortho(64, 16, integ, -1),
            slab("m", -0.5, 1.0)
        );
        let got = image_mean(&render_run(&load_xml(&xml, &dir), backends()[0], 64, 11).img);
        for (c, s) in [0.5f64, 1.0, 2.0].iter().enumerate() {
            let want = (-s).exp();
            assert!(
                (got[c] - want).abs() < 0.035,
                "{integ} channel {c}: {got:?} vs {want}"
            );
        }
    }
}

#[test]
fn chromatic_heterogeneous_extinction_for_both_weightings() {
    // A heterogeneous medium of constant sigma_t = (0.5, 1, 2) (a
    // constvolume whose box is the slab, thickness d = 1), absorbing: each
    // channel must come out exp(-sigma_t,c). Delta tracking runs against
    // the majorant mu = 2, the blue channel's sigma_t: when the real/null
    // decision took the sampling channel's sigma_t / mu, a blue-sampled
    // path could never make a null collision, and volpath's third of the
    // paths that blue samples gave red and green exp(-2) instead of their
    // own transmittance (expected red 0.449 and green 0.290, not 0.607 and
    // 0.368; the old code gave 0.451 and 0.293 here, volpathmis, whose
    // balance heuristic covers those paths by the other channels, 0.610 and
    // 0.371; Mitsuba 3.9.1 renders this scene 0.604, 0.369, 0.137 at 131072
    // paths). The decision now takes mean_c sigma_t,c / mu,
    // P_null = (1 - mean(sigma_t) / mu) = 5/12, null weights
    // sigma_n,c / (mu P_null). Standard error: the escape weight's second
    // moment over Poisson(mu d) tentative collisions is exp(-mu d + d
    // sigma_n,c^2 / (mu P_null)), so over 16384 paths the standard errors
    // are 0.0100, 0.0044 and 0.0027; the tolerance is 4 of them.
    let dir = std::env::temp_dir();
    let emitter = r#"<shape type="rectangle"><transform name="to_world"><scale value="5"/><translate z="-2"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#;
    let sigma = [0.5f64, 1.0, 2.0];
    let mu = 2.0f64;
    let p_null = 1.0 - sigma.iter().sum::<f64>() / 3.0 / mu;
    for integ in ["volpath", "volpathmis"] {
        let xml = format!(
            r#"<scene version="3.0.0">{}<medium type="heterogeneous" id="m"><float name="albedo" value="0"/>
            <volume type="constvolume" name="sigma_t"><rgb name="value" value="0.5, 1, 2"/>
            <transform name="to_world"><scale x="8" y="8" z="1"/><translate x="-4" y="-4" z="-0.5"/></transform></volume></medium>
            {}{emitter}</scene>"#,
            ortho(64, 16, integ, -1),
            slab("m", -0.5, 1.0)
        );
        let got = image_mean(&render_run(&load_xml(&xml, &dir), backends()[0], 64, 5).img);
        for (c, s) in sigma.iter().enumerate() {
            let want = (-s).exp();
            let sn = mu - s;
            let second = (-mu + sn * sn / (mu * p_null)).exp();
            let se = ((second - want * want) / 16384.0).sqrt();
            assert!(
                (got[c] - want).abs() < 4.0 * se,
                "{integ} channel {c}: {got:?} vs {want} (4 se = {})",
                4.0 * se
            );
        }
    }
}

#[test]
fn same_image_for_1_and_2_threads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/media");
    let scene = load_scene(&dir.join("grid.xml"), &[]).unwrap();
    let a = with_threads(1, || render_image(&scene, backends()[0], 4, 3).0);
    let b = with_threads(2, || render_image(&scene, backends()[0], 4, 3).0);
    assert_eq!(a.pixels, b.pixels);
}
