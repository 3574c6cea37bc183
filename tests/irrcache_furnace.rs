//! Irradiance caching in a closed furnace room, whose indirect irradiance is
//! exactly `pi` at every record: the records at the room's creases, and the
//! second round of record rays (`record_error`) kept unbiased.

mod common;

use std::path::Path;

use caustica::integrators::{self, Context, Integrator};
use caustica::scene::light::Lights;
use caustica::scene::{load_scene_str, Scene};
use glam::Vec3;

/// A uniform number in [0, 1) from a hashed counter (the fill's own hash).
fn rnd(state: &mut u64) -> f32 {
    *state = caustica::sampling::mix64(*state);
    caustica::sampling::u64_to_unit_f32(*state)
}

/// A closed furnace room for the crease test: the cube `[-1,1]^3`, every
/// wall Lambertian with reflectance `RHO` and emitting radiance 1 into the
/// room, the camera inside on the axis (`z = 0.9`, looking down -z, 90
/// degree field of view, square film), so that the four edges receding
/// from the camera lie on the image's diagonals, through pixel centres.
const FURNACE_RHO: f32 = 0.5;

fn furnace_room(res: u32, rays: i64) -> Scene {
    furnace_room_with(res, rays, "")
}

/// [`furnace_room`] with `extra` (XML) added to the `irrcache` block.
fn furnace_room_with(res: u32, rays: i64, extra: &str) -> Scene {
    let wall = |rot: &str, tr: &str| {
        format!(
            r#"<shape type="rectangle"><transform name="to_world">{rot}<translate {tr}/></transform>
            <bsdf type="diffuse"><rgb name="reflectance" value="{FURNACE_RHO}"/></bsdf>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#
        )
    };
    let walls = [
        wall(r#"<rotate x="1" angle="-90"/>"#, r#"y="-1""#),
        wall(r#"<rotate x="1" angle="90"/>"#, r#"y="1""#),
        wall("", r#"z="-1""#),
        wall(r#"<rotate y="1" angle="180"/>"#, r#"z="1""#),
        wall(r#"<rotate y="1" angle="90"/>"#, r#"x="-1""#),
        wall(r#"<rotate y="1" angle="-90"/>"#, r#"x="1""#),
    ]
    .join("\n");
    let xml = format!(
        r#"<scene version="3.0.0">
        <integrator type="irrcache"><integer name="sample_rays" value="{rays}"/>{extra}
            <integrator type="path"><integer name="max_depth" value="-1"/></integrator></integrator>
        <sensor type="perspective"><float name="fov" value="90"/>
            <transform name="to_world"><lookat origin="0, 0, 0.9" target="0, 0, 0" up="0, 1, 0"/></transform>
            <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
            <film type="hdrfilm"><integer name="width" value="{res}"/><integer name="height" value="{res}"/></film>
        </sensor>
        {walls}
        </scene>"#
    );
    load_scene_str(&xml, Path::new("."), &[]).unwrap()
}

/// The room's inward normal at a point on its walls (the axis the point
/// lies farthest along).
fn furnace_normal(p: Vec3) -> Vec3 {
    let a = p.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        Vec3::X * p.x.signum()
    } else if a.y >= a.z {
        Vec3::Y * p.y.signum()
    } else {
        Vec3::Z * p.z.signum()
    };
    -axis
}

/// The distance from a point on one wall to the nearest other wall (0 on
/// an edge of the room).
fn furnace_crease_distance(p: Vec3) -> f32 {
    let n = furnace_normal(p);
    let mut d = f32::INFINITY;
    for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
        if axis.dot(n).abs() < 0.5 {
            d = d.min(1.0 - p.dot(axis).abs());
        }
    }
    d
}

/// The dark pixel line along the room's receding edges. In the closed
/// furnace room every wall leaves radiance `1/(1 - rho)` = 2, so the
/// indirect irradiance (what arrives minus the emission of the surfaces it
/// leaves) is exactly `pi rho/(1 - rho)` = pi everywhere, edges included:
/// `E/pi` is 1 at every record and at every interpolated point.
///
/// Before the fix the fill's camera rays through pixel centres on the
/// image diagonals hit the room's edges exactly (to the last bit), and a
/// record made on an edge loses the rays toward the other wall (they start
/// on its plane and leave the room): those records read 0.6-0.75, and with
/// the minimum spacing stretching them a pixel wide they darken the pixel
/// line beside every receding edge (as on the Cornell box).
///
/// Checked: (1) every record within 0.02 (about half a pixel here) of an
/// edge reads `E/pi` within 0.12 of 1: a record's noise with 1024
/// path-traced rays is a few percent (measured standard deviation printed),
/// an edge record that lost a quarter of its rays or more is off by 0.25;
/// (2) the cache's interpolated `E/pi` averaged over 8 camera samples in
/// each pixel on the diagonals is within 0.03 of 1 (the mean of 512
/// lookups over some 60 records of sd ~0.018 each: its noise is well under
/// 0.01). Measured before the fix: edge records at 0.47-0.48 (check 1
/// failed); after: record sd 0.018, worst edge record +0.066, the
/// diagonal's mean 0.998.
#[test]
fn edges_of_a_furnace_room_are_not_dark() {
    let res = 32u32;
    let sc = furnace_room(res, 1024);
    let acc = common::build(&sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(&sc);
    let ctx = Context {
        scene: &sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut ic = integrators::irrcache::IrrCache::from_spec(&sc.integrator).unwrap();
    let mut log = Vec::new();
    ic.preprocess(&ctx, 1, &mut log).unwrap();
    let cache = ic.cache().expect("a cache is built");
    let pi = std::f32::consts::PI;
    let (mut worst, mut n_edge, mut sum, mut sum2, mut n_all) = (0.0f32, 0, 0.0f64, 0.0f64, 0);
    for r in cache.records() {
        let v = r.e.x / pi;
        sum += v as f64;
        sum2 += (v as f64) * (v as f64);
        n_all += 1;
        if furnace_crease_distance(r.p) < 0.02 {
            n_edge += 1;
            if (v - 1.0).abs() > worst.abs() {
                worst = v - 1.0;
                eprintln!("edge record at {:?}: E/pi = {v:.3}", r.p);
            }
        }
    }
    let mean = sum / n_all as f64;
    eprintln!(
        "{n_all} records, E/pi mean {mean:.4} sd {:.4}; {n_edge} within 0.02 of an edge, worst {worst:+.3}",
        (sum2 / n_all as f64 - mean * mean).max(0.0).sqrt()
    );
    assert!(
        n_edge > 0,
        "no record near an edge: the test lost its point"
    );
    assert!(worst.abs() < 0.12, "an edge record is off by {worst}");
    let mut st = 5u64;
    let (mut s, mut n) = (0.0f64, 0);
    for i in 0..res as usize {
        for j in [i, res as usize - 1 - i] {
            for _ in 0..8 {
                let (u, v) = (rnd(&mut st), rnd(&mut st));
                let ray = sc
                    .camera
                    .generate_ray((j as f32 + u) / res as f32, (i as f32 + v) / res as f32);
                let Some(hit) = acc.intersect(&ray) else {
                    continue;
                };
                let p = ray.o + ray.d * hit.t;
                let nrm = furnace_normal(p);
                if let Some(l) = cache
                    .lookup(p, nrm, 1.0, true)
                    .or_else(|| cache.lookup(p, nrm, 2.0, true))
                {
                    s += (l.irradiance.x / pi) as f64;
                    n += 1;
                }
            }
        }
    }
    let m = s / n as f64;
    eprintln!("interpolated E/pi on the diagonal pixels: {m:.4} over {n} lookups");
    assert!(n > 100);
    assert!((m - 1.0).abs() < 0.03, "interpolated E/pi {m}");
}

/// The second round of record rays (`record_error`) in a real fill: the
/// closed furnace room, whose indirect irradiance is exactly `pi` at every
/// record (`edges_of_a_furnace_room_are_not_dark`), with 128 path-traced
/// rays a record (noisy: Russian roulette and the path's own light
/// samples). With `record_error` 0.02 (and up to 2x the rays) most records
/// get a second round. The first round's rays, and so the records'
/// places, are the same with and without it, so the per-record difference
/// of `E/pi` isolates what the second round adds: its mean is within 4 of
/// its standard errors of 0 (no bias: a stratum's refinement never looks
/// at its own half of the strata; 4 sigma, a false alarm once in ~16,000
/// runs), and the refined records' mean is within 4 standard errors of
/// the exact 1. Measured (printout): one round sd 0.0486, refined 0.0445
/// with 2.2x the rays, 384 rays in one round 0.0293. Under a furnace's
/// even noise the strata's variance estimates (one ray a neighbour) only
/// scatter the extra rays, so they buy less than as many rays spread
/// evenly; the second round pays where the noise is concentrated
/// (`cache::hemisphere`'s tests) and across records (the noisier records
/// get the rays). The sd is printed, not asserted.
#[test]
fn second_round_keeps_a_furnace_rooms_records_unbiased() {
    let stats = |rays: i64, extra: &str| {
        let sc = furnace_room_with(16, rays, extra);
        let ic = common::irrcache_preprocessed(&sc, None);
        let rep = ic.report();
        eprintln!(
            "{rays} rays {extra}: {} second-round rays in {} records; estimated relative standard error {} before, {} after",
            rep["cache"]["second_round_rays"],
            rep["cache"]["refined_records"],
            rep["cache"]["record_rel_se_quartiles"],
            rep["cache"]["record_rel_se_after_quartiles"]
        );
        let pi = std::f32::consts::PI;
        let recs: Vec<(Vec3, f64)> = ic
            .cache()
            .expect("a cache is built")
            .records()
            .iter()
            .map(|r| (r.p, (r.e.x / pi) as f64))
            .collect();
        let refined = rep["cache"]["refined_records"].as_u64().unwrap();
        (recs, refined)
    };
    let mean_sd = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
        (m, var.sqrt(), var.sqrt() / n.sqrt())
    };
    let (one, r0) = stats(128, "");
    let (two, r1) = stats(
        128,
        r#"<float name="record_error" value="0.02"/><float name="record_extra" value="2"/>"#,
    );
    let (more, _) = stats(384, "");
    assert_eq!(r0, 0);
    assert!(
        r1 as f64 > 0.5 * two.len() as f64,
        "{r1} of {} refined",
        two.len()
    );
    assert_eq!(one.len(), two.len(), "the records' places changed");
    let e0: Vec<f64> = one.iter().map(|r| r.1).collect();
    let e1: Vec<f64> = two.iter().map(|r| r.1).collect();
    let e3: Vec<f64> = more.iter().map(|r| r.1).collect();
    let d: Vec<f64> = one
        .iter()
        .zip(&two)
        .map(|(a, b)| {
            assert_eq!(a.0, b.0, "the records' places changed");
            b.1 - a.1
        })
        .collect();
    let ((m0, sd0, _), (m1, sd1, se1), (m3, sd3, _)) = (mean_sd(&e0), mean_sd(&e1), mean_sd(&e3));
    let (md, sdd, sed) = mean_sd(&d);
    eprintln!(
        "{} records; E/pi one round mean {m0:.4} sd {sd0:.4}; second round mean {m1:.4} sd {sd1:.4}; \
         384 rays mean {m3:.4} sd {sd3:.4}; difference mean {md:.5} sd {sdd:.4}",
        d.len()
    );
    assert!(
        md.abs() < 4.0 * sed,
        "the second round moved E/pi by {md} (se {sed})"
    );
    assert!(
        (m1 - 1.0).abs() < 4.0 * se1,
        "refined E/pi mean {m1} (se {se1})"
    );
}
