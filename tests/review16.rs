//! The second read of the fifteenth session's review and of the loader on
//! hostile scene files: materials whose nested BSDFs, through referenced
//! ids, grow without bound.

mod common;

use std::path::Path;
use std::time::Instant;

use caustica::scene::load_scene_str;
use common::*;

/// A scene whose BSDF `b{i}` (line `i + 2`) is `kind` around `uses` uses
/// of `b{i-1}` (`b0` a diffuse), `n` of them, on a sphere.
fn chain(kind: &str, uses: usize, n: usize) -> String {
    let mut s = String::from("<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\" id=\"b0\"/>\n");
    for i in 1..n {
        let weight = if kind == "blendbsdf" {
            r#"<float name="weight" value="0.5"/>"#
        } else {
            ""
        };
        let refs = format!(r#"<ref id="b{}"/>"#, i - 1).repeat(uses);
        s += &format!("<bsdf type=\"{kind}\" id=\"b{i}\">{weight}{refs}</bsdf>\n");
    }
    s += &format!(
        "<emitter type=\"constant\"/>\n<shape type=\"sphere\"><point name=\"center\" x=\"0\" y=\"0\" z=\"4\"/><ref id=\"b{}\"/></shape>\n\
         <sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"6\"/><integer name=\"height\" value=\"6\"/></film></sensor></scene>",
        n - 1
    );
    s
}

/// Each level using the previous id twice doubles the material: 26 levels
/// of 2 KB were 2^26 BSDFs, cloned by the build until the memory ran out
/// (24 levels: 7 GB; 20: 436 MB in 1.9 s, measured on the base). Now the
/// first material over 1024 BSDFs is refused at its own line: `b9` holds
/// 2^10 - 1 = 1023, `b10` 2047 (line 12), for `blendbsdf` and `twosided`
/// (front and back) alike, quickly (the bound: under 10 s on a loaded
/// machine, where the unbounded build did not end).
#[test]
fn a_material_doubling_through_references_is_refused_at_its_line() {
    for kind in ["blendbsdf", "twosided"] {
        let t = Instant::now();
        let e = load_scene_str(&chain(kind, 2, 30), Path::new("."), &[]).unwrap_err();
        assert_eq!(e.line, Some(12), "{kind}: {e}");
        assert_says(&e.to_string(), &["2047 BSDFs", "at most 1024"]);
        assert!(t.elapsed().as_secs() < 10, "{kind}: {:?}", t.elapsed());
        // Ten levels (1023 BSDFs) are taken.
        load_xml(&chain(kind, 2, 10), Path::new("."));
    }
}

/// A chain of single nested BSDFs is refused past 64 deep (the XML nesting
/// limit; a chain of 20000 `twosided`s by id took 420 MB at 2000 and did not
/// load in 60 s at 20000: each level cloned the one below). 64 deep still
/// loads and renders what one `twosided` around the diffuse renders (a
/// `twosided` of a `twosided` is the same material): the same pixels within
/// 1e-5 relative (the same random numbers; only the frames' flips repeat).
#[test]
fn a_chain_of_nested_bsdfs_past_64_deep_is_refused() {
    let e = load_scene_str(&chain("twosided", 1, 66), Path::new("."), &[]).unwrap_err();
    assert_eq!(e.line, Some(66), "{e}");
    assert_says(&e.to_string(), &["65 deep", "at most 1024 BSDFs 64 deep"]);
    let deep = load_xml(&chain("twosided", 1, 64), Path::new("."));
    let one = load_xml(&chain("twosided", 1, 2), Path::new("."));
    for backend in backends() {
        let (a, _) = render_image(&deep, backend, 4, 3);
        let (b, _) = render_image(&one, backend, 4, 3);
        let mut lit = 0;
        for (p, q) in a.pixels.iter().zip(&b.pixels) {
            for c in 0..3 {
                assert!(p[c].is_finite());
                assert!((p[c] - q[c]).abs() <= 1e-5 * q[c].abs(), "{p:?} {q:?}");
                lit += (q[c] > 0.0) as usize;
            }
        }
        assert!(lit > 0, "the sphere is not in the image");
    }
}

/// Mitsuba's `bsdf_blendbsdf.xml` (a roughplastic and a smooth gold
/// conductor, blended by a bitmap) rendered 4-5% brighter than Mitsuba 3.9.1
/// at 48 px, z 6-7. Traced to Mitsuba: with one bounce (`max_depth` 2)
/// under a constant environment the blend's image is exactly the mean of
/// its two components' images (f is linear in each), and caustica's is
/// (0.7804 0.7204 0.6565 against 0.7809 0.7208 0.6567, 64 spp), where
/// Mitsuba 3.9.1 `scalar_rgb` gives 0.6629 0.6367 0.6087 for the blend
/// while matching caustica on each component within 0.1%. Checked here:
/// the blend's image mean is the components' mean within 1% (about ten
/// standard errors of the 32 x 32 x 64-sample mean, ~0.1%; Mitsuba's -15%
/// fails it).
#[test]
fn a_blend_with_a_delta_component_is_the_mean_of_its_components() {
    let rp = r#"<bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/><rgb name="diffuse_reflectance" value="0"/></bsdf>"#;
    let gold = r#"<bsdf type="conductor"><spectrum name="eta" value="300:1.8, 400:1.65, 500:0.9, 600:0.2, 700:0.16, 800:0.18"/><spectrum name="k" value="300:1.92, 400:1.95, 500:1.95, 600:2.97, 700:3.8, 800:5.12"/></bsdf>"#;
    let blend =
        format!(r#"<bsdf type="blendbsdf"><float name="weight" value="0.5"/>{rp}{gold}</bsdf>"#);
    let mean = |bsdf: &str| {
        let s = load_xml(
            &format!(
                r#"<scene version="3.0.0"><integrator type="path"><integer name="max_depth" value="2"/></integrator>
                <emitter type="constant"/><shape type="sphere">{bsdf}</shape>
                <sensor type="perspective"><float name="fov" value="30"/><transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
                <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film></sensor></scene>"#
            ),
            Path::new("."),
        );
        image_mean(&render_image(&s, backends()[0], 64, 5).0)
    };
    let (a, b, m) = (mean(rp), mean(gold), mean(&blend));
    for c in 0..3 {
        let e = 0.5 * (a[c] + b[c]);
        assert!(
            (m[c] - e).abs() < 0.01 * e,
            "channel {c}: blend {m:?}, components {a:?} {b:?}"
        );
    }
    // The components differ (the check is not of two equal images).
    assert!(b[0] > 1.5 * a[0], "{a:?} {b:?}");
}

/// `n` merges, `m0` holding one sphere (line 2), each next one using the
/// previous id twice.
fn merge_chain(n: usize) -> String {
    let mut s = String::from(
        "<scene version=\"3.0.0\">\n<shape type=\"merge\" id=\"m0\"><shape type=\"sphere\"/></shape>\n",
    );
    for i in 1..n {
        s += &format!(
            "<shape type=\"merge\" id=\"m{i}\"><ref id=\"m{}\"/><ref id=\"m{}\"/></shape>\n",
            i - 1,
            i - 1
        );
    }
    s + "</scene>"
}

/// Merges repeat a referenced merge's shapes at each use, as Mitsuba 3.9.1
/// does (8 levels: 255 shapes in both, `len(scene.shapes())`); 30 levels
/// in 2 KB were 2^30 spheres, built until the memory ran out. Now more
/// than 2^20 shapes built inside merges are refused, at the line of the
/// shape that passed the bound (the sphere, line 2), within 30 s on a
/// loaded machine (the 2^20 spheres take ~3 s and ~330 MB).
#[test]
fn merges_repeating_references_are_bounded() {
    let s = load_xml(&merge_chain(8), Path::new("."));
    assert_eq!(s.shapes.len(), 255);
    let t = Instant::now();
    let e = load_scene_str(&merge_chain(30), Path::new("."), &[]).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert_says(
        &e.to_string(),
        &["more than 1048576 shapes built inside merges"],
    );
    assert!(t.elapsed().as_secs() < 30, "{:?}", t.elapsed());
}
