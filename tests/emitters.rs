//! Every emitter type against a closed form, through the `direct` (MIS) and
//! `path` integrators: a one-sided diffuse plane z = 0 of albedo RHO, seen
//! straight down by a narrow camera, so each pixel shows the same point's
//! outgoing radiance L = RHO / pi * E (E the irradiance there).

mod common;

use std::f32::consts::PI;
use std::sync::Arc;

use common::*;
use glam::{Mat4, Vec3};

use caustica::film::Image;
use caustica::scene::{Bsdf, Emitter, Geometry, Properties, Scene};

const RHO: f32 = 0.6;

fn plane_scene(
    extra_shapes: Vec<caustica::scene::Shape>,
    emitters: Vec<Emitter>,
    integrator: &str,
) -> Scene {
    let mut shapes = vec![shape(square(0.0, 0.0, 0.0, 50.0, false), 0, None)];
    shapes.extend(extra_shapes);
    let cam = camera(Vec3::new(0.0, 0.0, 0.5), Vec3::ZERO, Vec3::Y, 1.0, 8, 8);
    let mut sc = scene(
        shapes,
        vec![Bsdf::diffuse(Vec3::splat(RHO))],
        emitters,
        cam,
        8,
        8,
    );
    sc.integrator.kind = integrator.into();
    sc.integrator.props = Properties::default();
    if integrator == "path" {
        // Direct light only: the plane is the only surface.
        sc.integrator
            .props
            .values
            .insert("max_depth".into(), caustica::scene::Value::Integer(2));
    }
    sc
}

fn mean(sc: &Scene, spp: u32) -> f64 {
    let (img, st) = render_image(sc, caustica::accel::Backend::default_available(), spp, 5);
    assert_eq!(st.nonfinite, 0);
    img.mean()[0]
}

fn close(got: f64, expect: f64, tol: f64, what: &str) {
    assert!(
        ((got - expect) / expect).abs() < tol,
        "{what}: got {got}, expected {expect}"
    );
}

fn uniform_image(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Arc<Image> {
    let mut img = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            img.pixels[(y * w + x) as usize] = [f(x, y); 3];
        }
    }
    Arc::new(img)
}

/// A uniform sky of radiance L over a one-sided plane: E = pi L, so the
/// plane shows RHO L, for `constant` and for an `envmap` of a constant image.
/// 64 pixels x 256 spp of cosine-weighted MIS estimates of a constant: the
/// relative standard error is under 0.5%; 2% is four sigma.
#[test]
fn constant_and_uniform_envmap() {
    let l = 2.0f32;
    for integ in ["direct", "path"] {
        let c = plane_scene(
            vec![],
            vec![Emitter::Constant {
                radiance: Vec3::splat(l),
            }],
            integ,
        );
        close(
            mean(&c, 256),
            (RHO * l) as f64,
            0.02,
            &format!("constant, {integ}"),
        );
        let e = plane_scene(
            vec![],
            vec![Emitter::Envmap {
                image: uniform_image(32, 16, |_, _| l),
                scale: 1.0,
                to_world: Mat4::IDENTITY,
            }],
            integ,
        );
        close(
            mean(&e, 256),
            (RHO * l) as f64,
            0.02,
            &format!("uniform envmap, {integ}"),
        );
    }
}

/// An envmap whose upper half (v < 1/2, local +y) is L1 and lower half L2.
/// Rotated so local +y is world +z, the plane (normal +z) sees only L1;
/// rotated the other way, only L2. Importance sampling puts nearly all light
/// samples into the bright half, which tests the density's sin(theta) term
/// and the image-to-direction mapping together.
#[test]
fn two_tone_envmap_follows_to_world() {
    let (l1, l2) = (3.0f32, 0.25f32);
    let img = uniform_image(64, 32, |_, y| if y < 16 { l1 } else { l2 });
    for (angle, expect) in [(90f32, l1), (-90f32, l2)] {
        let to_world = Mat4::from_rotation_x(angle.to_radians());
        let sc = plane_scene(
            vec![],
            vec![Emitter::Envmap {
                image: img.clone(),
                scale: 1.0,
                to_world,
            }],
            "direct",
        );
        close(
            mean(&sc, 256),
            (RHO * expect) as f64,
            0.02,
            &format!("envmap rotated {angle}"),
        );
    }
}

/// `directional` with irradiance E arriving at 60 degrees from the normal:
/// L = RHO / pi * E cos(60). No noise at all but the pixel jitter.
#[test]
fn directional_light() {
    let e = 4.0f32;
    let dir = Vec3::new(60f32.to_radians().sin(), 0.0, -60f32.to_radians().cos());
    let sc = plane_scene(
        vec![],
        vec![Emitter::Directional {
            direction: dir,
            irradiance: Vec3::splat(e),
        }],
        "direct",
    );
    close(
        mean(&sc, 4),
        (RHO / PI * e * 0.5) as f64,
        1e-4,
        "directional",
    );
}

/// `spot` at height 2 aiming down: inside the beam L = RHO / pi * I / h^2;
/// aimed 45 degrees away (beyond the 20 degree cutoff) the point is dark.
#[test]
fn spot_light() {
    let i = 8.0f32;
    let down = Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0)) * Mat4::from_rotation_x(PI);
    let spot = |m: Mat4| Emitter::Spot {
        to_world: m,
        intensity: Vec3::splat(i),
        cutoff_angle: 20f32.to_radians(),
        beam_width: 15f32.to_radians(),
        texture: None,
    };
    let sc = plane_scene(vec![], vec![spot(down)], "direct");
    // The camera sees a disc of radius 0.5 tan(0.5 deg) around the origin, where
    // cos^3 of the incidence angle differs from 1 by under 1e-7.
    close(
        mean(&sc, 4),
        (RHO / PI * i / 4.0) as f64,
        1e-4,
        "spot, in the beam",
    );
    let away = down * Mat4::from_rotation_x(45f32.to_radians());
    let sc = plane_scene(vec![], vec![spot(away)], "direct");
    assert_eq!(mean(&sc, 4), 0.0, "outside the cutoff a spot is dark");
}

/// A spherical area emitter of radius r and radiance Le centred at height h
/// above the point: a sphere subtends a cone, and E = pi Le (r/h)^2 for a
/// sphere entirely above the horizon (Nusselt analogue). Tests cone
/// sampling (direct) and its MIS density (path, which also finds the sphere
/// by BSDF sampling).
#[test]
fn sphere_light_uses_the_subtended_cone() {
    let (r, h, le) = (0.5f32, 2.0f32, 10.0f32);
    let light = caustica::scene::Shape {
        geometry: Geometry::Sphere {
            center: Vec3::new(0.0, 0.0, h),
            radius: r,
        },
        bsdf: 0,
        emitter: Some(0),
        flip_normals: false,
        name: "ball".into(),
    };
    let expect = (RHO * le * (r / h) * (r / h)) as f64;
    for integ in ["direct", "path"] {
        let sc = plane_scene(
            vec![light.clone()],
            vec![Emitter::Area {
                shape: 1,
                radiance: Vec3::splat(le),
                texture: None,
            }],
            integ,
        );
        // Cone sampling of a sphere seen whole: the cosine at the plane varies
        // by under 7% over the cone, so 64 px x 128 spp give a relative
        // standard error near 0.1%; 1% is a strict bound that still passes.
        close(
            mean(&sc, 128),
            expect,
            0.01,
            &format!("sphere light, {integ}"),
        );
    }
}
