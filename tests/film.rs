//! The film's reconstruction filters against Mitsuba 3, energy, thread-count
//! independence, and the sensors (crop window, thin lens, orthographic).
//!
//! References: `tests/film_refs/*.exr`, made by `tests/film_refs/make_refs.py`
//! (Mitsuba 3.9.1, llvm_ad_rgb, 4096 spp) from `tests/film_refs/scene.xml`
//! with the rfilter under test in place of its RFILTER comment.

mod common;

use std::path::Path;

use common::*;

use caustica::film::{read_image, Image};
use caustica::scene::{load_scene_str, Scene};

const REFS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/film_refs");

/// The rfilter elements, as make_refs.py has them ("" is no rfilter).
const CASES: &[(&str, &str)] = &[
    ("box", r#"<rfilter type="box"/>"#),
    ("tent", r#"<rfilter type="tent"/>"#),
    (
        "tent15",
        r#"<rfilter type="tent"><float name="radius" value="1.5"/></rfilter>"#,
    ),
    ("gaussian", ""),
    (
        "gaussian03",
        r#"<rfilter type="gaussian"><float name="stddev" value="0.3"/></rfilter>"#,
    ),
    ("mitchell", r#"<rfilter type="mitchell"/>"#),
    ("catmullrom", r#"<rfilter type="catmullrom"/>"#),
    ("lanczos", r#"<rfilter type="lanczos"/>"#),
    (
        "lanczos2",
        r#"<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>"#,
    ),
];

fn edge_scene(rfilter: &str) -> Scene {
    let text = sensor_scene("perspective", PINHOLE, "", rfilter);
    load_scene_str(&text, Path::new(REFS), &[]).unwrap()
}

fn reference(name: &str) -> Image {
    read_image(&Path::new(REFS).join(format!("{name}.exr"))).unwrap()
}

/// Largest and mean absolute difference over all pixels and channels.
fn diff(a: &Image, b: &Image) -> (f64, f64) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mut max, mut sum) = (0.0f64, 0.0f64);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let d = (p[c] as f64 - q[c] as f64).abs();
            max = max.max(d);
            sum += d;
        }
    }
    (max, sum / (a.pixels.len() * 3) as f64)
}

/// Each filter's image of a sharp slanted edge matches Mitsuba's. Both are
/// noisy only in the pixels the edge crosses: a box-filtered edge pixel has
/// a standard deviation of at most 0.5/sqrt(spp) (radiance 1, coverage
/// 1/2): 0.011 here at 2048 spp and 0.0078 in the 4096-spp reference, so
/// their difference has at most 0.0135; the other filters average more
/// samples per pixel and are less noisy. Tolerances: 0.055 on any pixel and
/// channel (4 standard deviations of the worst case), 0.002 on the mean
/// absolute difference. And the reference must identify the filter: each
/// image is nearer (in mean absolute difference) to its own filter's
/// reference than to every other filter's.
#[test]
fn each_filter_matches_mitsuba() {
    let backend = backends()[0];
    let refs: Vec<Image> = CASES.iter().map(|(n, _)| reference(n)).collect();
    let mut report = String::new();
    let mut failed = false;
    for (k, &(name, xml)) in CASES.iter().enumerate() {
        let sc = edge_scene(xml);
        let (img, stats) = render_image(&sc, backend, 2048, 3);
        assert_eq!(stats.nonfinite, 0);
        let (max, mean) = diff(&img, &refs[k]);
        let (nearest, nmean) = CASES
            .iter()
            .zip(&refs)
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, ((n, _), r))| (*n, diff(&img, r).1))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        report += &format!(
            "{name}: max {max:.4} mean {mean:.5}; nearest other reference {nearest} at mean {nmean:.5}\n"
        );
        failed |= max > 0.055 || mean > 0.002 || nmean <= mean;
    }
    eprintln!("{report}");
    assert!(!failed, "{report}");
}

/// The filters move energy between pixels but keep the image's mean: each
/// filtered image's mean is within 1% of the box-filtered one (the edge
/// lies well inside the frame, so little weight is lost at the borders;
/// noise on the mean at 1024 spp is below 0.1%).
#[test]
fn filters_keep_the_mean() {
    let backend = backends()[0];
    let (boxed, _) = render_image(&edge_scene(CASES[0].1), backend, 1024, 5);
    let m0 = boxed.mean();
    for &(name, xml) in &CASES[1..] {
        let (img, _) = render_image(&edge_scene(xml), backend, 1024, 5);
        let m = img.mean();
        for c in 0..3 {
            assert!(
                (m[c] - m0[c]).abs() <= 0.01 * m0[c],
                "{name}: mean {m:?} vs box {m0:?}"
            );
        }
    }
}

fn bits(i: &Image) -> Vec<u32> {
    i.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect()
}

/// Samples near tile edges land in neighbouring tiles' pixels: still the
/// same bits for 1 and 2 threads, for the widest filter too (a 48 x 40
/// image has tiles of 32, so edges cross it both ways).
#[test]
fn filtered_film_is_the_same_for_one_and_two_threads() {
    for xml in [
        "",
        r#"<rfilter type="lanczos"/>"#,
        r#"<rfilter type="box"/>"#,
    ] {
        let mut sc = edge_scene(xml);
        sc.film.height = 40;
        sc.camera = caustica::scene::Camera::new(
            sc.camera.to_world,
            30.0,
            caustica::scene::camera::FovAxis::X,
            48,
            40,
            0.01,
            1e4,
        )
        .unwrap();
        for backend in backends() {
            let (a, _) = with_threads(1, || render_image(&sc, backend, 9, 2));
            let (b, _) = with_threads(2, || render_image(&sc, backend, 9, 2));
            assert_eq!(bits(&a), bits(&b), "{xml} {backend:?}");
        }
    }
}

const PINHOLE: &str = r#"<float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>"#;

/// The edge scene with a sensor, its parameters and film parameters, as
/// make_refs.py builds it.
fn sensor_scene(kind: &str, sensor: &str, film: &str, rfilter: &str) -> String {
    std::fs::read_to_string(Path::new(REFS).join("scene.xml"))
        .unwrap()
        .replace("<!--RFILTER-->", rfilter)
        .replace("<!--SENSOR-->", sensor)
        .replace("<!--FILM-->", film)
        .replace(
            r#"<sensor type="perspective">"#,
            &format!(r#"<sensor type="{kind}">"#),
        )
}

fn load(text: &str) -> Scene {
    load_scene_str(text, Path::new(REFS), &[]).unwrap()
}

/// Tolerances as in [`each_filter_matches_mitsuba`] (box filter, 2048 spp
/// against 4096): 0.055 on any pixel, 0.002 on the mean absolute difference.
fn assert_matches(name: &str, img: &Image, reference: &Image) {
    let (max, mean) = diff(img, reference);
    eprintln!("{name}: max {max:.4} mean {mean:.5}");
    assert!(
        max <= 0.055 && mean <= 0.002,
        "{name}: max {max} mean {mean}"
    );
}

/// thinlens (in and out of focus), orthographic, fov_axis y and the crop
/// window against Mitsuba's renders of the same files. The plane of focus
/// is sharp: the focused thin lens matches the pinhole (box) reference
/// within the same tolerance, and the defocused one does not.
#[test]
fn sensors_match_mitsuba() {
    let backend = backends()[0];
    let boxf = r#"<rfilter type="box"/>"#;
    let lens = |f: &str| {
        format!(
            r#"{PINHOLE}<float name="aperture_radius" value="0.2"/><float name="focus_distance" value="{f}"/>"#
        )
    };
    let ortho = r#"<transform name="to_world"><scale x="1.5" y="1.5"/>
        <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>"#;
    let fov_y = PINHOLE.replace(
        r#"value="30"/>"#,
        r#"value="25"/><string name="fov_axis" value="y"/>"#,
    );
    let crop = r#"<integer name="crop_offset_x" value="10"/><integer name="crop_offset_y" value="6"/>
        <integer name="crop_width" value="20"/><integer name="crop_height" value="16"/>"#;
    let cases = [
        (
            "thinlens_focused",
            sensor_scene("thinlens", &lens("4"), "", boxf),
        ),
        (
            "thinlens_near",
            sensor_scene("thinlens", &lens("2.5"), "", boxf),
        ),
        ("ortho", sensor_scene("orthographic", ortho, "", boxf)),
        ("fov_y", sensor_scene("perspective", &fov_y, "", boxf)),
        ("crop", sensor_scene("perspective", PINHOLE, crop, boxf)),
    ];
    let mut imgs = Vec::new();
    for (name, text) in &cases {
        let (img, _) = render_image(&load(text), backend, 2048, 4);
        assert_matches(name, &img, &reference(name));
        imgs.push(img);
    }
    let pinhole = reference("box");
    assert_matches("focused lens vs pinhole", &imgs[0], &pinhole);
    let (max, _) = diff(&imgs[1], &pinhole);
    assert!(max > 0.2, "out of focus must blur the edge: {max}");
    // The crop is the whole film's render at the same pixels.
    let mut cut = Image::new(20, 16);
    for y in 0..16 {
        for x in 0..20 {
            cut.pixels[(y * 20 + x) as usize] = pinhole.get(x + 10, y + 6);
        }
    }
    assert_matches("crop vs cropped full render", &imgs[4], &cut);
}

/// The film of a scene with its own integrator (to see extra channels).
fn render_film(sc: &Scene, spp: u32, seed: u64) -> caustica::film::Film {
    use caustica::integrators::{self, Context};
    let acc = build(sc, backends()[0]);
    let lights = caustica::scene::light::Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&sc.integrator).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, seed, &mut log).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    caustica::render::render(
        &ctx,
        integ.as_ref(),
        &caustica::render::RenderOptions {
            spp,
            seed,
            progress: false,
        },
        &cancel,
    )
    .film
}

/// Every channel of our film against the same-named channel of Mitsuba's
/// EXR, with the image tolerances scaled by the channel's largest value (a
/// depth of 4 at an edge pixel is as noisy as a radiance of 4). Returns the
/// names compared.
fn channels_match(name: &str, film: &caustica::film::Film, skip: &[&str]) -> Vec<String> {
    let path = Path::new(REFS).join(format!("{name}.exr"));
    let refs = caustica::film::output::read_exr_channels(&path).unwrap();
    let img = film.image();
    let mut ours: Vec<(String, Vec<f32>)> = (0..3)
        .map(|c| {
            (
                ["R", "G", "B"][c].to_string(),
                img.pixels.iter().map(|p| p[c]).collect(),
            )
        })
        .collect();
    ours.extend(film.extra_channels());
    let mut seen = Vec::new();
    for (n, v) in &ours {
        if skip.contains(&n.as_str()) {
            continue;
        }
        let r = &refs
            .iter()
            .find(|(k, _)| k == n)
            .unwrap_or_else(|| panic!("{name}: Mitsuba wrote no channel {n}"))
            .1;
        let scale = r.iter().fold(1.0f32, |m, x| m.max(x.abs())) as f64;
        let (mut max, mut sum) = (0.0f64, 0.0f64);
        for (a, b) in v.iter().zip(r) {
            let d = (*a as f64 - *b as f64).abs();
            max = max.max(d);
            sum += d;
        }
        let mean = sum / v.len() as f64;
        eprintln!("{name}.{n}: max {max:.4} mean {mean:.5} (scale {scale})");
        assert!(
            max <= 0.055 * scale && mean <= 0.002 * scale,
            "{name} channel {n}: max {max} mean {mean}"
        );
        seen.push(n.clone());
    }
    seen
}

/// `moment`: R, G, B and the first and second moments in XYZ match
/// Mitsuba's channels of the same names (Gaussian filter, the default).
#[test]
fn moment_channels_match_mitsuba() {
    let text = sensor_scene("perspective", PINHOLE, "", "").replace(
        r#"<integrator type="path"><integer name="max_depth" value="2"/></integrator>"#,
        r#"<integrator type="moment"><integrator type="path" name="nested"><integer name="max_depth" value="2"/></integrator></integrator>"#,
    );
    let film = render_film(&load(&text), 2048, 6);
    let seen = channels_match("moment", &film, &[]);
    assert_eq!(seen.len(), 9, "{seen:?}");
}

/// `aov` with Mitsuba's syntax: the nested image, depth, normals, position
/// and uv match Mitsuba's channels. `shape_index` is Mitsuba's scalar
/// convention (shapes from 1 in scene order; the llvm reference holds a
/// registry id instead, 2 here), so it is checked on its own: with one
/// shape and no environment it equals the hit coverage `my_image.A`.
#[test]
fn aov_channels_match_mitsuba() {
    let text = sensor_scene("perspective", PINHOLE, "", "").replace(
        r#"<integrator type="path"><integer name="max_depth" value="2"/></integrator>"#,
        r#"<integrator type="aov"><string name="aovs" value="dd.y:depth,nn:sh_normal,pp:position,gg:geo_normal,si:shape_index,uv:uv"/>
        <integrator type="path" name="my_image"><integer name="max_depth" value="2"/></integrator></integrator>"#,
    );
    let film = render_film(&load(&text), 2048, 6);
    let seen = channels_match("aov", &film, &["si.I"]);
    assert!(seen.contains(&"dd.y.T".to_string()) && seen.contains(&"uv.V".to_string()));
    let ch = film.extra_channels();
    let get = |n: &str| &ch.iter().find(|(k, _)| k == n).unwrap().1;
    for (s, a) in get("si.I").iter().zip(get("my_image.A")) {
        assert!((s - a).abs() < 1e-5, "{s} vs {a}");
    }
}
