//! White furnace: a closed diffuse sphere of albedo rho that emits Le on its
//! inside, seen from its centre. Every ray sees L = Le + rho L, so
//! L = Le / (1 - rho) exactly, in expectation, at every pixel.

mod common;

use common::*;
use glam::Vec3;

use caustica::scene::{Bsdf, Emitter, Geometry, Properties, Shape, Value};

fn furnace(rho: f32, le: f32, mesh: bool) -> caustica::scene::Scene {
    let geometry = if mesh {
        Geometry::Mesh(common::icosphere_inward(4, 1.0))
    } else {
        Geometry::Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        }
    };
    let shapes = vec![Shape {
        geometry,
        bsdf: 0,
        emitter: Some(0),
        // The front side of an analytic sphere is its outside: flip it.
        flip_normals: !mesh,
        name: "furnace".into(),
    }];
    let cam = camera(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), Vec3::Y, 90.0, 32, 32);
    let mut sc = scene(
        shapes,
        vec![Bsdf::diffuse(Vec3::splat(rho))],
        vec![Emitter::Area {
            shape: 0,
            radiance: Vec3::splat(le),
            texture: None,
        }],
        cam,
        32,
        32,
    );
    sc.integrator.kind = "path".into();
    sc.integrator.props = Properties::default();
    sc.integrator
        .props
        .values
        .insert("max_depth".into(), Value::Integer(-1));
    sc
}

fn mean_of(rho: f32, spp: u32, mesh: bool) -> (f64, caustica::integrators::Stats) {
    let sc = furnace(rho, 1.0, mesh);
    let (img, stats) = render_image(&sc, caustica::accel::Backend::Bvh, spp, 7);
    (img.mean()[0], stats)
}

/// rho = 0.8: L = 5. 1024 pixels x 64 spp = 65536 paths; Russian roulette
/// from depth 5 on is the only randomness (next-event estimation inside a
/// sphere is exact: cos cos / d^2 is constant there), giving a relative
/// standard error near 0.1%; 0.5% is the bar and about 5 sigma.
#[test]
fn furnace_albedo_0_8_analytic_sphere() {
    let (m, stats) = mean_of(0.8, 64, false);
    assert_eq!(stats.nonfinite, 0);
    assert!((m - 5.0).abs() / 5.0 < 5e-3, "mean {m}, expected 5");
}

#[test]
fn furnace_albedo_0_8_inward_mesh() {
    let (m, _) = mean_of(0.8, 64, true);
    // The icosphere's inscribed polyhedron is still a closed furnace: L = 5.
    assert!((m - 5.0).abs() / 5.0 < 5e-3, "mean {m}, expected 5");
}

/// rho = 0.99: L = 100 and paths average 100 bounces. 1024 pixels x 32 spp:
/// the path length is geometric, relative standard deviation about 1 per
/// path beyond depth 5, so the mean's is about 1/sqrt(32768) = 0.55%; the
/// issue's 2% bar is well over 3 sigma. (Mitsuba's 0.95 survival cap gives
/// infinite variance here; see Q_MAX.)
#[test]
fn furnace_albedo_0_99() {
    let (m, stats) = mean_of(0.99, 32, false);
    assert_eq!(stats.nonfinite, 0);
    assert!((m - 100.0).abs() / 100.0 < 0.02, "mean {m}, expected 100");
}
