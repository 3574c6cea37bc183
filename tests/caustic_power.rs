//! Issue 4: "A glass sphere under a point light: the caustic's power on the
//! floor matches the reference within a stated tolerance."
//!
//! The set-up: a glass sphere (IOR 1.5 against vacuum, radius 1) with its
//! centre 2 above a large diffuse floor (y = 0, half-size 30), and an
//! isotropic point light of intensity I = 10 W/sr (power 4 pi I) at height 8
//! on the sphere's axis. A path tracer cannot see a point light's caustic
//! (L S+ D with a delta light), so the reference is built two ways:
//!
//! (i) an independent numeric reference (no renderer code): the power that
//!     reaches the floor through the sphere, per ring of the floor, as a 1D
//!     integral over the angle of the light's rays, each ray traced in f64 in
//!     its meridional plane through the sphere with Fresnel splitting at every
//!     interface until what is left inside is below 1e-15; compared with the
//!     caustic-map photons `trace_photons` stores on the floor;
//! (ii) the point light replaced by a small spherical area light of the same
//!      power at the same place, and the floor under the sphere rendered
//!      with `photonmapper`, its `caustics` term compared with the numeric
//!      reference's power on that patch of floor (in CI), and the sum of its
//!      terms with `path` (`#[ignore]`d: about 25 s; see its comment).

mod common;

use common::*;
use glam::Vec3;

use caustica::integrators::{self, Context, Integrator};
use caustica::photon::trace::{trace_photons, MapKind, PassOptions};
use caustica::scene::bsdf::Dielectric;
use caustica::scene::light::Lights;
use caustica::scene::{Bsdf, Emitter, Geometry, IntegratorSpec, Scene, TriangleMesh, Value};

const R: f64 = 1.0;
const CENTRE_Y: f64 = 2.0;
const LIGHT_Y: f64 = 8.0;
const IOR: f64 = 1.5;
const INTENSITY: f64 = 10.0;
const FLOOR_HALF: f32 = 30.0;
/// Rings of the floor (distance from the axis) the power is compared in:
/// the focal spot, its surroundings, the ring of the aberrated rays, and
/// the far field, up to 25 (inside the floor's half-size of 30 in every
/// direction).
const RINGS: [f64; 5] = [0.0, 0.25, 1.0, 3.0, 25.0];

// ---------------------------------------------------------------------------
// (i) The numeric reference, in f64, in the plane of the axis and the ray.
// ---------------------------------------------------------------------------

type V2 = [f64; 2];

fn dot(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Unpolarised Fresnel reflectance for a ray with `cos_i` (> 0) on the side
/// of index `n1` meeting index `n2`; 1 under total internal reflection.
/// Also returns cos of the refraction angle.
fn fresnel(cos_i: f64, n1: f64, n2: f64) -> (f64, f64) {
    let sin_t2 = (n1 / n2).powi(2) * (1.0 - cos_i * cos_i);
    if sin_t2 >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    (0.5 * (rs * rs + rp * rp), cos_t)
}

/// Reflect `d` about the unit normal `n`.
fn reflect(d: V2, n: V2) -> V2 {
    let k = 2.0 * dot(d, n);
    unit([d[0] - k * n[0], d[1] - k * n[1]])
}

/// `v` normalised: rounding must not let a direction's length drift over
/// hundreds of internal reflections.
fn unit(v: V2) -> V2 {
    let l = dot(v, v).sqrt();
    [v[0] / l, v[1] / l]
}

/// Refract `d` through the unit normal `n` facing the incoming side.
fn refract(d: V2, n: V2, eta: f64, cos_i: f64, cos_t: f64) -> V2 {
    let k = eta * cos_i - cos_t;
    unit([eta * d[0] + k * n[0], eta * d[1] + k * n[1]])
}

/// Power landing in each ring through the sphere, in watts:
/// `I * integral of ring(alpha) dOmega` over the cone of rays that meet the
/// sphere, `dOmega = 2 pi d(cos alpha)`, by the midpoint rule with
/// `u = cos alpha` on `n` equal intervals of `[cos alpha_max, 1]`. Returns
/// (rings, power never leaving the sphere, power beyond 64 bounces), the
/// last two integrated the same way.
fn reference(n: usize) -> ([f64; 4], f64, f64) {
    let sin_max = R / (LIGHT_Y - CENTRE_Y);
    let u0 = (1.0 - sin_max * sin_max).sqrt();
    let du = (1.0 - u0) / n as f64;
    let mut acc = [0.0; 4];
    let mut kept = 0.0;
    let mut late = 0.0;
    for i in 0..n {
        let u = u0 + (i as f64 + 0.5) * du;
        let (parts, k, l) = trace_ray(u.acos());
        for (rho, w) in parts {
            if let Some(j) = (0..4).find(|&j| rho >= RINGS[j] && rho < RINGS[j + 1]) {
                acc[j] += w;
            }
        }
        kept += k;
        late += l;
    }
    let scale = INTENSITY * 2.0 * std::f64::consts::PI * du;
    (acc.map(|a| a * scale), kept * scale, late * scale)
}

/// Fraction of the circle of radius `rho` about the axis that lies in the
/// square `[-s, s]^2`: each side cuts off an arc of `2 acos(s / rho)`.
fn circle_in_square(rho: f64, s: f64) -> f64 {
    if rho <= s {
        1.0
    } else if rho >= s * std::f64::consts::SQRT_2 {
        0.0
    } else {
        1.0 - 4.0 * (s / rho).acos() / std::f64::consts::PI
    }
}

/// Power (W) the point light sends through the sphere onto the floor
/// square `[-s, s]^2`, integrated like [`reference`] (rotational symmetry:
/// a ray's part landing at distance rho counts with the fraction of its
/// circle in the square).
fn reference_in_square(s: f64, n: usize) -> f64 {
    let sin_max = R / (LIGHT_Y - CENTRE_Y);
    let u0 = (1.0 - sin_max * sin_max).sqrt();
    let du = (1.0 - u0) / n as f64;
    let mut acc = 0.0;
    for i in 0..n {
        let u = u0 + (i as f64 + 0.5) * du;
        for (rho, w) in trace_ray(u.acos()).0 {
            acc += w * circle_in_square(rho, s);
        }
    }
    acc * INTENSITY * 2.0 * std::f64::consts::PI * du
}

/// Trace one ray of the light, at angle `alpha` from the downward axis,
/// through the sphere with Fresnel splitting: where its parts land on the
/// floor (distance from the axis, fraction of the ray's power); the
/// fraction that never leaves the sphere (followed for 1000 internal hits
/// at most: only rays within a hair of grazing keep anything inside that
/// long); and the fraction the photon tracer's 64 bounces cannot follow
/// (entry = bounce 1, each internal hit one more, the floor one more:
/// whatever leaves after the 63rd hit, wherever it goes, plus what never
/// leaves).
fn trace_ray(alpha: f64) -> (Vec<(f64, f64)>, f64, f64) {
    let c = [0.0, CENTRE_Y];
    let o = [0.0, LIGHT_Y];
    let d = [alpha.sin(), -alpha.cos()];
    let mut out = Vec::new();
    // First hit: |o + t d - c|^2 = R^2, the nearer root.
    let oc = [o[0] - c[0], o[1] - c[1]];
    let b = dot(oc, d);
    let disc = b * b - (dot(oc, oc) - R * R);
    if disc < 0.0 {
        return (out, 0.0, 0.0);
    }
    let t = -b - disc.sqrt();
    let mut p = [o[0] + t * d[0], o[1] + t * d[1]];
    let n = [(p[0] - c[0]) / R, (p[1] - c[1]) / R];
    let cos_i = -dot(d, n);
    let (f, cos_t) = fresnel(cos_i, 1.0, IOR);
    // A ray leaving the sphere at p along e lands at this distance, if it
    // goes down.
    let land = |p: V2, e: V2| (e[1] < 0.0).then(|| (p[0] + e[0] * (-p[1] / e[1])).abs());
    // Reflected at the entry (bounce 1; the floor would be bounce 2).
    if let Some(rho) = land(p, reflect(d, n)) {
        out.push((rho, f));
    }
    // Inside: every chord meets the surface at the same angle.
    let mut dir = refract(d, n, 1.0 / IOR, cos_i, cos_t);
    let mut w = 1.0 - f;
    let mut late = 0.0;
    for bounce in 2..1002 {
        if w <= 1e-15 {
            break;
        }
        // Next hit from inside: the far root, t = -2 (p - c) . dir; then
        // back onto the sphere exactly (rounding).
        let pc = [p[0] - c[0], p[1] - c[1]];
        let t = -2.0 * dot(pc, dir);
        p = [p[0] + t * dir[0], p[1] + t * dir[1]];
        let n_out = unit([p[0] - c[0], p[1] - c[1]]);
        p = [c[0] + R * n_out[0], c[1] + R * n_out[1]];
        let n_in = [-n_out[0], -n_out[1]];
        let cos_i = -dot(dir, n_in);
        let (f, cos_t) = fresnel(cos_i, IOR, 1.0);
        let leave = w * (1.0 - f);
        if bounce + 1 > 64 {
            late += leave;
        }
        if leave > 0.0 {
            if let Some(rho) = land(p, refract(dir, n_in, IOR, cos_i, cos_t)) {
                out.push((rho, leave));
            }
        }
        dir = reflect(dir, n_in);
        w *= f;
    }
    (out, w, late + w)
}

// ---------------------------------------------------------------------------
// The scene in the renderer.
// ---------------------------------------------------------------------------

/// The floor y = 0, half-size `h`, normal +y.
fn floor(h: f32) -> Geometry {
    Geometry::Mesh(TriangleMesh {
        positions: vec![
            Vec3::new(-h, 0.0, -h),
            Vec3::new(h, 0.0, -h),
            Vec3::new(h, 0.0, h),
            Vec3::new(-h, 0.0, h),
        ],
        // (p1 - p0) x (p2 - p0) points to -y for [0, 1, 2]: reverse.
        indices: vec![[0, 2, 1], [0, 3, 2]],
        ..Default::default()
    })
}

fn glass_scene(light: Emitter, light_shape: Option<f32>, w: u32, h: u32) -> Scene {
    let mut shapes = vec![
        shape(floor(FLOOR_HALF), 0, None),
        shape(
            Geometry::Sphere {
                center: Vec3::new(0.0, CENTRE_Y as f32, 0.0),
                radius: R as f32,
            },
            1,
            None,
        ),
    ];
    if let Some(a) = light_shape {
        shapes.push(shape(
            Geometry::Sphere {
                center: Vec3::new(0.0, LIGHT_Y as f32, 0.0),
                radius: a,
            },
            2,
            Some(0),
        ));
    }
    // Looking straight down at the floor from between it and the sphere
    // (the camera is not in the scene, so it blocks nothing): 90 degrees
    // along x shows [-0.9, 0.9]^2 of the floor.
    let cam = camera(Vec3::new(0.0, 0.9, 0.0), Vec3::ZERO, Vec3::Z, 90.0, w, h);
    scene(
        shapes,
        vec![
            Bsdf::diffuse(Vec3::splat(0.5)),
            Bsdf::Dielectric(Dielectric::new(IOR as f32)),
            Bsdf::diffuse(Vec3::splat(0.0)),
        ],
        vec![light],
        cam,
        w,
        h,
    )
}

fn point_light() -> Emitter {
    Emitter::Point {
        position: Vec3::new(0.0, LIGHT_Y as f32, 0.0),
        intensity: Vec3::splat(INTENSITY as f32),
    }
}

/// Stored caustic power per ring, its Monte Carlo standard error, and the
/// number emitted. The estimate of a ring's power is a sum over the N
/// emitted photons of X_i (a photon's power Phi_i / N if it lands in the
/// ring, else 0: each photon stores at most once in the caustic map), so its
/// variance is estimated by sum X_i^2 - (sum X_i)^2 / N.
fn photon_rings(
    sc: &Scene,
    target: usize,
    targeting: bool,
    seed: u64,
) -> ([f64; 4], [f64; 4], u64) {
    let acc = build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let pass = trace_photons(
        &ctx,
        &PassOptions {
            kind: MapKind::Caustic,
            target,
            seed,
            targeting,
            max_depth: 64,
        },
    );
    assert!(!pass.capped);
    let n = pass.emitted as f64;
    let mut s = [0.0; 4];
    let mut s2 = [0.0; 4];
    for p in &pass.photons {
        assert!(
            p.position.y.abs() < 1e-3,
            "a caustic photon off the floor: {p:?}"
        );
        let rho = (p.position.x as f64).hypot(p.position.z as f64);
        if let Some(k) = (0..4).find(|&k| rho >= RINGS[k] && rho < RINGS[k + 1]) {
            let x = p.power.x as f64;
            s[k] += x;
            s2[k] += x * x;
        }
    }
    let se = std::array::from_fn(|k| (s2[k] - s[k] * s[k] / n).max(0.0).sqrt());
    (s, se, pass.emitted)
}

/// The reference itself: energy is conserved (what never leaves the
/// sphere after 1000 internal reflections is below 1e-9 of the total), the
/// midpoint rule has converged (n and n/2 agree to 1e-5 of the total), and
/// what the photon tracer's 64 bounces cannot follow is below 1e-6 of the
/// total.
#[test]
fn numeric_reference_is_converged() {
    let (a, kept, late) = reference(200_000);
    let (b, _, _) = reference(100_000);
    let total: f64 = a.iter().sum();
    eprintln!("reference rings {a:?} W (total {total}), never leaving {kept:e} W, beyond 64 bounces {late:e} W");
    assert!(kept < 1e-9 * total, "{kept} W stays inside");
    for k in 0..4 {
        assert!(
            (a[k] - b[k]).abs() < 1e-5 * total,
            "ring {k}: {} vs {}",
            a[k],
            b[k]
        );
    }
    assert!(late < 1e-6 * total, "{late} W beyond 64 bounces");
    // Sanity: the sphere intercepts I * 2 pi (1 - cos alpha_max); a part
    // of that goes up (reflection at the top, mostly) or lands beyond the
    // last ring, the rest lands in the rings.
    let sin_max: f64 = R / (LIGHT_Y - CENTRE_Y);
    let hit = INTENSITY * 2.0 * std::f64::consts::PI * (1.0 - (1.0 - sin_max * sin_max).sqrt());
    eprintln!(
        "intercepted {hit} W; {:.4} of it lands in the rings",
        total / hit
    );
    assert!(total < hit && total > 0.8 * hit, "{total} of {hit}");
}

/// (i) Caustic photons on the floor against the numeric reference, ring by
/// ring. Targeted at the sphere (the default), 300000 stored photons: each
/// has the same power I * Omega / N, so a ring's count is binomial and its
/// relative standard error is sqrt((1 - p) / (N p)), about 0.2% for the
/// rings with the most power. The tolerance is 4 standard errors (estimated
/// from the photons themselves) plus 2e-4 of the total for the renderer's
/// f32 geometry and Fresnel terms; without targeting, 30000 stored photons
/// (about 2M emitted, 1.5% of them reaching the floor through the sphere),
/// the same 4 sigma.
#[test]
fn caustic_photon_power_matches_the_numeric_reference() {
    let (reference, _, _) = reference(200_000);
    let total_ref: f64 = reference.iter().sum();
    let sc = glass_scene(point_light(), None, 8, 8);
    for (targeting, target) in [(true, 300_000), (false, 30_000)] {
        let (got, se, emitted) = photon_rings(&sc, target, targeting, 11);
        let total: f64 = got.iter().sum();
        let total_se = se.iter().map(|s| s * s).sum::<f64>().sqrt();
        eprintln!(
            "targeting {targeting}: {emitted} emitted; total {total:.6} W +- {total_se:.6} vs reference {total_ref:.6} W ({:+.3} sigma)",
            (total - total_ref) / total_se
        );
        for k in 0..4 {
            let tol = 4.0 * se[k] + 2e-4 * total_ref;
            eprintln!(
                "  ring [{}, {}): photons {:.6} +- {:.6} W, reference {:.6} W ({:+.2} sigma)",
                RINGS[k],
                RINGS[k + 1],
                got[k],
                se[k],
                reference[k],
                (got[k] - reference[k]) / se[k]
            );
            assert!(
                (got[k] - reference[k]).abs() < tol,
                "targeting {targeting}, ring {k}: {} vs reference {} (tolerance {tol})",
                got[k],
                reference[k]
            );
        }
        assert!((total - total_ref).abs() < 4.0 * total_se + 2e-4 * total_ref);
    }
}

// ---------------------------------------------------------------------------
// (ii) The path-traced check with a small spherical light.
// ---------------------------------------------------------------------------

/// Radius of the area light standing in for the point light.
const LIGHT_RADIUS: f32 = 0.1;

/// A sphere of radius a with radiance L emits pi (4 pi a^2) L; the point
/// light emits 4 pi I: equal for L = I / (pi a^2).
fn sphere_light_scene(w: u32, h: u32) -> Scene {
    let a = LIGHT_RADIUS as f64;
    let radiance = INTENSITY / (std::f64::consts::PI * a * a);
    glass_scene(
        Emitter::Area {
            shape: 2,
            radiance: Vec3::splat(radiance as f32),
            texture: None,
        },
        Some(LIGHT_RADIUS),
        w,
        h,
    )
}

fn render_with(sc: &Scene, spec: IntegratorSpec, spp: u32, seed: u64) -> caustica::film::Image {
    let acc = build(sc, caustica::accel::Backend::default_available());
    let lights = Lights::new(sc);
    let ctx = Context {
        scene: sc,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let mut integ = integrators::create(&spec).unwrap();
    let mut log = Vec::new();
    integ.preprocess(&ctx, seed, &mut log).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let r = caustica::render::render(
        &ctx,
        integ.as_ref() as &dyn Integrator,
        &caustica::render::RenderOptions {
            spp,
            seed,
            progress: false,
        },
        &cancel,
    );
    assert_eq!(r.stats.nonfinite, 0);
    r.film.image()
}

fn mean_pixel(img: &caustica::film::Image) -> f64 {
    img.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / img.pixels.len() as f64
}

/// The photon mapper's settings for (ii): 400000 caustic photons, k = 100,
/// search radius up to 0.05 (half of `max_radius`).
fn photonmapper_term(sc: &Scene, component: &str) -> f64 {
    let mut spec = IntegratorSpec {
        kind: "photonmapper".into(),
        ..Default::default()
    };
    let p = &mut spec.props.values;
    p.insert("caustic_photons".into(), Value::Integer(400_000));
    p.insert("caustic_lookup".into(), Value::Integer(100));
    p.insert("global_photons".into(), Value::Integer(100_000));
    p.insert("max_radius".into(), Value::Float(0.1));
    p.insert("gather_rays".into(), Value::Integer(32));
    p.insert("component".into(), Value::String(component.into()));
    mean_pixel(&render_with(sc, spec, 16, 7))
}

/// What the caustic term should average to over the view of (ii): a
/// diffuse floor of albedo 0.5 under irradiance E has radiance 0.5 E / pi,
/// and looking straight down at it every pixel covers the same floor area,
/// so the mean pixel is 0.5 / pi * P / A for the power P landing on the
/// view's A = 1.8^2. P from the numeric reference (the point light).
fn expected_caustic_pixel() -> f64 {
    0.5 / std::f64::consts::PI / (1.8 * 1.8) * reference_in_square(0.9, 200_000)
}

/// (ii, photon map half) The rendered `caustics` term over the floor under
/// the sphere, [-0.9, 0.9]^2 seen from straight above (the camera sits
/// between floor and sphere; it blocks nothing), with the sphere light of
/// radius 0.1 and the point light's power: its mean pixel against the
/// numeric reference for the point light. Tolerance 3%: the kernel blur
/// only moves caustic energy across the edge of the view, where the
/// caustic irradiance varies slowly over the 0.05 search radius (well
/// under 1%); the sphere light spreads the caustic a little more than the
/// point light (its own caustic photons put 0.06% less power in the view
/// when measured); the k-nearest estimate, sum of k photons / (pi r_k^2),
/// overestimates a uniform density by k / (k - 1) where the k-th photon
/// sets the radius (for a Poisson process r_k^2 is Gamma(k) distributed,
/// so E[1 / (pi r_k^2)] = lambda / (k - 1)): +1% at k = 100; and the photon
/// noise of the mean over 1024 pixels, about 0.3%. Measured when written:
/// 0.03304 against 0.03308 (-0.1%).
#[test]
fn rendered_caustic_matches_the_numeric_reference() {
    let sc = sphere_light_scene(32, 32);
    let caustics = photonmapper_term(&sc, "caustics");
    let want = expected_caustic_pixel();
    eprintln!("rendered caustic term {caustics:.5}, numeric reference {want:.5}");
    assert!(
        (caustics / want - 1.0).abs() < 0.03,
        "rendered caustics {caustics} vs reference {want}"
    );
}

/// (ii, path half) The same view with `path`. All of that floor is in the
/// sphere's shadow, so the path tracer sees caustic light (L S+ D) plus a
/// little indirect light (floor -> sphere -> floor) and no direct light;
/// the photonmapper's `direct` + `caustics` + `indirect` terms (here the
/// whole image: the camera sees no specular surface) must match its mean
/// pixel.
///
/// Tolerance: 4 times the path tracer's standard error, estimated from 16
/// independent renders of 1024 spp, plus 2% for the photon map's bias (see
/// the test above; the indirect term, 0.6% of the total, is final-gathered
/// from the global map). The path tracer's samples are heavy-tailed (a
/// floor point sees the 0.1 light only through the glass), so its error
/// estimate from 16 runs is itself rough. Measured when written: path
/// 0.03450 +- 0.00058, and 0.03364 +- 0.00027 with 4096 spp per run;
/// photonmapper 0.00000 + 0.03304 + 0.00020 = 0.03324; numeric reference
/// for the caustic term 0.03308.
///
/// Ignored in CI: about 25 s of path tracing on two cores. Run with
/// `cargo test --release --test caustic_power -- --ignored`.
#[test]
#[ignore = "slow: about 25 s of path tracing; the other tests cover the caustic power in CI"]
fn path_traced_caustic_matches_the_photon_map() {
    let (w, h) = (32, 32);
    let sc = sphere_light_scene(w, h);
    let mut path = IntegratorSpec {
        kind: "path".into(),
        ..Default::default()
    };
    path.props
        .values
        .insert("rr_depth".into(), Value::Integer(16));
    let runs: Vec<f64> = (0..16)
        .map(|s| mean_pixel(&render_with(&sc, path.clone(), 1024, 100 + s)))
        .collect();
    let mean = runs.iter().sum::<f64>() / runs.len() as f64;
    let var = runs.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (runs.len() - 1) as f64;
    let path_se = (var / runs.len() as f64).sqrt();

    let (direct, caustics, indirect) = (
        photonmapper_term(&sc, "direct"),
        photonmapper_term(&sc, "caustics"),
        photonmapper_term(&sc, "indirect"),
    );
    let want = expected_caustic_pixel();
    let pm_total = direct + caustics + indirect;
    eprintln!("numeric reference for the caustic term {want:.5}");
    eprintln!(
        "path {mean:.5} +- {path_se:.5} (runs {runs:?}); photonmapper direct {direct:.5} + caustics {caustics:.5} + indirect {indirect:.5} = {pm_total:.5} ({:+.2}%)",
        100.0 * (pm_total / mean - 1.0)
    );
    assert!(direct < 1e-3 * mean, "the view should be in the shadow");
    let tol = 4.0 * path_se + 0.02 * mean;
    assert!(
        (pm_total - mean).abs() < tol,
        "photonmapper {pm_total} vs path {mean} (tolerance {tol})"
    );
}
