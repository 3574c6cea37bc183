use super::*;
use crate::sampling::Sampler;

#[test]
fn envmap_uv_round_trip() {
    for i in 0..1000 {
        let mut s = Sampler::new(1, i, 0);
        let uv = Vec2::new(s.next_1d(), 0.01 + 0.98 * s.next_1d());
        let (d, _) = envmap_direction(uv);
        let back = envmap_uv(d);
        // Angles in f32: a few 1e-6 of a turn.
        assert!(
            (back - uv).length() < 1e-5 || (back.x - uv.x).abs() > 0.99,
            "{uv} {back}"
        );
    }
    // Mitsuba: +y is v = 0 (top row), -z is u = 0.
    assert!(envmap_uv(Vec3::Y).y < 1e-6);
    assert!(envmap_uv(-Vec3::Z).x.abs() < 1e-6);
}

/// `envmap_lookup` against Mitsuba 3.9.1's `envmap` (scalar_rgb) on a 4x3
/// ramp image (R = column, G = row): `emitter.eval` along the direction of
/// (u, v) returned these values (`bench/mitsuba_refs.py`'s envmap failures
/// came from the row convention: texel-centred v put row 0 at v = 1/6).
/// Bilinear interpolation of a linear ramp is exact, so the tolerance is f32
/// rounding only.
#[test]
fn envmap_lookup_matches_mitsuba_texel_convention() {
    let (w, h) = (4, 3);
    let img = Image {
        width: w,
        height: h,
        pixels: (0..h)
            .flat_map(|y| (0..w).map(move |x| [x as f32, y as f32, 1.0]))
            .collect(),
    };
    // (u, v, R, G) from Mitsuba: u texel-centred and wrapping, v align-corners.
    let cases = [
        (0.125, 0.5, 0.0, 1.0),
        (0.0625, 0.5, 0.75, 1.0),
        (0.25, 0.5, 0.5, 1.0),
        (0.375, 0.5, 1.0, 1.0),
        (0.5, 0.5, 1.5, 1.0),
        (0.125, 0.1, 0.0, 0.2),
        (0.125, 1.0 / 6.0, 0.0, 1.0 / 3.0),
        (0.125, 0.75, 0.0, 1.5),
        (0.125, 1.0, 0.0, 2.0),
        (0.125, 0.0, 0.0, 0.0),
    ];
    for (u, v, r, g) in cases {
        let c = envmap_lookup(&img, Vec2::new(u, v));
        assert!(
            (c.x - r).abs() < 1e-5 && (c.y - g).abs() < 1e-5 && (c.z - 1.0).abs() < 1e-5,
            "uv ({u}, {v}): {c}, Mitsuba ({r}, {g}, 1)"
        );
    }
}

#[test]
fn sphere_cone_samples_hit_the_visible_cap_with_the_right_density() {
    let (c, r) = (Vec3::new(0.0, 0.0, 5.0), 1.5);
    let x = Vec3::ZERO;
    let mut mean_inv_pdf = 0.0f64;
    let n = 20_000;
    for i in 0..n {
        let mut s = Sampler::new(2, i, 0);
        let (p, pdf) = sample_sphere_cone(x, c, r, false, s.next_2d()).unwrap();
        assert!(((p.p - c).length() - r).abs() < 1e-5);
        // Visible from x: the outward normal faces x.
        assert!((x - p.p).dot(p.n) >= -1e-4);
        mean_inv_pdf += 1.0 / pdf as f64;
    }
    // E[1/pdf] = the cone's solid angle, exactly (constant pdf).
    let omega = 2.0 * std::f64::consts::PI * (1.0 - (1.0 - (r as f64 / 5.0).powi(2)).sqrt());
    assert!((mean_inv_pdf / n as f64 - omega).abs() < 1e-4 * omega);
}

#[test]
fn one_2d_sample_gives_the_same_light_estimate() {
    // `sample_reuse` (emitter, triangle and point from one 2D sample)
    // against `sample` (four dimensions), as estimators of the same
    // integrals at a point: the irradiance E = int L cos, per channel,
    // and the luminance-weighted first moments of the direction, int
    // lum(L) cos wi.x and .y. Two emitters of different power (choice
    // by power), one a box scaled so its triangles differ in area
    // (choice by area), with faces toward and away from the point.
    // Each estimate has n = 400k independent samples; the two must
    // agree within 5 standard errors of their difference (a false
    // alarm once in ~1.7 million runs per quantity); both sample
    // streams are fixed, so the test is deterministic.
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <shape type="rectangle">
            <transform name="to_world"><rotate x="1" angle="180"/><translate value="0 0 3"/></transform>
            <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter>
        </shape>
        <shape type="cube">
            <transform name="to_world"><scale value="0.5, 1, 1.5"/><translate value="2 0.5 4"/></transform>
            <emitter type="area"><rgb name="radiance" value="4, 1, 0.5"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let lights = Lights::new(&scene);
    let n = Vec3::Z;
    let it = Interaction {
        point: SurfacePoint {
            p: Vec3::ZERO,
            p_error: Vec3::ZERO,
            n,
        },
        shading: Frame::from_normal(n),
        uv: Vec2::ZERO,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        wo: n,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    };
    let count = 400_000u64;
    let estimate = |reuse: bool| {
        let (mut sum, mut sum2) = ([0.0f64; 5], [0.0f64; 5]);
        let mut dark = 0u64;
        for i in 0..count {
            let mut s = Sampler::new(if reuse { 11 } else { 12 }, i, 0);
            let ls = if reuse {
                lights.sample_reuse(&scene, &it, s.next_2d())
            } else {
                let (c, u, e) = (s.next_1d(), s.next_2d(), s.next_1d());
                lights.sample(&scene, &it, c, u, e)
            };
            let v = match ls {
                Ok(ls) => {
                    let c = ls.weight * ls.wi.z.max(0.0);
                    let lum = luminance(c);
                    [c.x, c.y, c.z, lum * ls.wi.x, lum * ls.wi.y].map(|x| x as f64)
                }
                Err(NoSample::Dark) => {
                    dark += 1;
                    [0.0; 5]
                }
                Err(NoSample::Guarded) => panic!("guarded sample"),
            };
            for k in 0..5 {
                sum[k] += v[k];
                sum2[k] += v[k] * v[k];
            }
        }
        let m = count as f64;
        let mean = sum.map(|s| s / m);
        let var = std::array::from_fn::<f64, 5, _>(|k| (sum2[k] / m - mean[k] * mean[k]) / m);
        (mean, var, dark)
    };
    let (a, va, dark_a) = estimate(true);
    let (b, vb, dark_b) = estimate(false);
    // Both see dark samples (the box's far faces), in the same share.
    assert!(
        dark_a > count / 20 && dark_b > count / 20,
        "{dark_a} {dark_b}"
    );
    for k in 0..5 {
        let se = (va[k] + vb[k]).sqrt();
        assert!(a[k].abs() > 10.0 * se, "quantity {k} not resolved: {a:?}");
        assert!(
            (a[k] - b[k]).abs() <= 5.0 * se,
            "quantity {k}: {a:?} vs {b:?}, se {se}"
        );
    }
}

#[test]
fn spot_falloff_is_mitsubas() {
    let (c, b) = (20f32.to_radians(), 15f32.to_radians());
    assert_eq!(spot_falloff(1.0, c, b), 1.0);
    assert_eq!(spot_falloff(25f32.to_radians().cos(), c, b), 0.0);
    assert!((spot_falloff(17.5f32.to_radians().cos(), c, b) - 0.5).abs() < 1e-4);
}

/// Irradiance at `x` (normal `n`) from a Lambertian polygon of radiance 1
/// whose vertices `v` run anticlockwise seen from its emitting side
/// (Lambert's formula: `E = 1/2 sum_i Theta_i n . normalize(v_i x
/// v_{i+1})`, vertices relative to `x`, in f64; the polygon wholly above
/// the receiver's plane).
fn lambert_polygon(x: Vec3, n: Vec3, v: &[Vec3]) -> f64 {
    let n = n.as_dvec3();
    let mut e = 0.0;
    for i in 0..v.len() {
        let a = (v[i] - x).as_dvec3().normalize();
        let b = (v[(i + 1) % v.len()] - x).as_dvec3().normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        e += theta * n.dot(a.cross(b).normalize());
    }
    0.5 * e.abs()
}

/// Solid-angle sampling of a `rectangle` emitter (two triangles) is
/// unbiased: the irradiance it estimates at receivers far from, near and
/// beside the light, facing it or tilted, matches Lambert's exact polygon
/// formula within 5 standard errors (n = 200k samples each, a fixed
/// stream; a false alarm once in ~1.7 million); area sampling (the
/// default) matches it too; the density `pdf_area` reports for each
/// sampled point is the sample's own (the MIS weights' consistency): to two
/// ulps by solid angle (`p / Omega` against `(1 / Omega) p`), to 1e-3 by
/// area (recomputed here from the shadow ray's end, which is offset by the
/// point's error bound: measured 1.2e-4 relative where `cos_l` is 0.01);
/// and near the light solid-angle sampling has the smaller
/// variance (the reason for it).
#[test]
fn solid_angle_sampling_gives_lamberts_irradiance() {
    use solid_angle::LightSampling;
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <shape type="rectangle">
            <transform name="to_world"><scale value="0.4, 0.3, 1"/><rotate x="1" angle="180"/><translate value="0.1 0 1"/></transform>
            <emitter type="area"><rgb name="radiance" value="1, 1, 1"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    // The rectangle's corners, anticlockwise seen from below (its emitting
    // side after the 180-degree turn).
    let corners = [
        Vec3::new(-0.3, 0.3, 1.0),
        Vec3::new(0.5, 0.3, 1.0),
        Vec3::new(0.5, -0.3, 1.0),
        Vec3::new(-0.3, -0.3, 1.0),
    ];
    let sa = Lights::with_sampling(&scene, LightSampling::SolidAngle);
    let area = Lights::with_sampling(&scene, LightSampling::Area);
    assert!(sa.solid_angle_mesh(0).is_some() && area.solid_angle_mesh(0).is_none());
    let receivers = [
        ("below, far", Vec3::new(0.0, 0.0, -3.0), Vec3::Z),
        ("below, near", Vec3::new(0.2, 0.1, 0.9), Vec3::Z),
        (
            "beside, tilted",
            Vec3::new(1.0, 0.2, 0.8),
            Vec3::new(-0.6, 0.0, 0.8),
        ),
        (
            "almost in its plane",
            Vec3::new(0.9, 0.0, 0.995),
            Vec3::new(-1.0, 0.0, 0.0),
        ),
    ];
    for (name, x, n) in receivers {
        let n = n.normalize();
        let it = Interaction {
            point: SurfacePoint {
                p: x,
                p_error: Vec3::ZERO,
                n,
            },
            shading: Frame::from_normal(n),
            uv: Vec2::ZERO,
            dp_du: Vec3::X,
            dp_dv: Vec3::Y,
            wo: n,
            shape: 0,
            prim: 0,
            bary: Vec2::ZERO,
        };
        let exact = lambert_polygon(x, n, &corners);
        let by_solid_angle = |l: &Lights| {
            l.solid_angle_mesh(0)
                .and_then(|m| m.solid_angle(x))
                .is_some()
        };
        let count = 200_000u64;
        let estimate = |lights: &Lights| {
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for i in 0..count {
                let mut s = Sampler::new(31, i, 0);
                let v = match lights.sample_reuse(&scene, &it, s.next_2d()) {
                    Ok(ls) => {
                        let on = SurfacePoint {
                            p: ls.shadow.o + ls.shadow.d,
                            p_error: Vec3::ZERO,
                            n: -Vec3::Z,
                        };
                        let pdf = lights.pdf_area(&scene, 0, &it.point, &on);
                        let tol = if by_solid_angle(lights) { 2.4e-7 } else { 1e-3 };
                        assert!(
                            (pdf / ls.pdf - 1.0).abs() <= tol,
                            "{name}: {pdf} vs {}",
                            ls.pdf
                        );
                        (ls.weight.x * ls.wi.dot(n).max(0.0)) as f64
                    }
                    Err(NoSample::Dark) => 0.0,
                    Err(NoSample::Guarded) => panic!("{name}: guarded sample"),
                };
                sum += v;
                sum2 += v * v;
            }
            let m = count as f64;
            let mean = sum / m;
            (mean, (sum2 / m - mean * mean) / m)
        };
        let (e_sa, v_sa) = estimate(&sa);
        let (e_area, v_area) = estimate(&area);
        for (what, e, v) in [("solid angle", e_sa, v_sa), ("area", e_area, v_area)] {
            assert!(
                (e - exact).abs() <= 5.0 * v.sqrt() + 1e-6 * exact,
                "{name}, {what}: {e} vs exact {exact} (se {})",
                v.sqrt()
            );
        }
        if name == "below, near" {
            assert!(
                v_sa < 0.5 * v_area,
                "{name}: variance {v_sa:e} vs {v_area:e}"
            );
        }
    }
}

/// Solid-angle sampling of a `cube` emitter (12 triangles, some facing
/// away) estimates the same integrals as area sampling (the quantities
/// and tolerance of [`one_2d_sample_gives_the_same_light_estimate`]), and
/// a far point takes the area fallback (the same samples, bit for bit).
#[test]
fn solid_angle_sampling_of_a_cube_agrees_with_area_sampling() {
    use solid_angle::LightSampling;
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <shape type="cube">
            <transform name="to_world"><scale value="0.5, 1, 1.5"/><translate value="1 0.5 2"/></transform>
            <emitter type="area"><rgb name="radiance" value="4, 1, 0.5"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let sa = Lights::with_sampling(&scene, LightSampling::SolidAngle);
    let area = Lights::with_sampling(&scene, LightSampling::Area);
    let at = |p: Vec3| Interaction {
        point: SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n: Vec3::Z,
        },
        shading: Frame::from_normal(Vec3::Z),
        uv: Vec2::ZERO,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        wo: Vec3::Z,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    };
    let it = at(Vec3::ZERO);
    let count = 400_000u64;
    let estimate = |lights: &Lights| {
        let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
        for i in 0..count {
            let mut s = Sampler::new(32, i, 0);
            let v = match lights.sample_reuse(&scene, &it, s.next_2d()) {
                Ok(ls) => {
                    let c = ls.weight * ls.wi.z.max(0.0);
                    let lum = luminance(c);
                    [c.x, lum * ls.wi.x, lum * ls.wi.y].map(|x| x as f64)
                }
                Err(NoSample::Dark) => [0.0; 3],
                Err(NoSample::Guarded) => panic!("guarded sample"),
            };
            for k in 0..3 {
                sum[k] += v[k];
                sum2[k] += v[k] * v[k];
            }
        }
        let m = count as f64;
        let mean = sum.map(|s| s / m);
        let var = std::array::from_fn::<f64, 3, _>(|k| (sum2[k] / m - mean[k] * mean[k]) / m);
        (mean, var)
    };
    let (a, va) = estimate(&sa);
    let (b, vb) = estimate(&area);
    for k in 0..3 {
        let se = (va[k] + vb[k]).sqrt();
        assert!(a[k].abs() > 10.0 * se, "quantity {k} not resolved: {a:?}");
        assert!(
            (a[k] - b[k]).abs() <= 5.0 * se,
            "quantity {k}: {a:?} vs {b:?}, se {se}"
        );
    }
    // 1e4 units away every face subtends < 3e-4 sr: area sampling, the
    // same bits as the area sampler's.
    let far = at(Vec3::new(0.0, 0.0, -1e4));
    assert_eq!(
        sa.solid_angle_mesh(0).unwrap().solid_angle(far.point.p),
        None
    );
    for i in 0..100 {
        let mut s = Sampler::new(33, i, 0);
        let u = s.next_2d();
        let (x, y) = (
            sa.sample_reuse(&scene, &far, u),
            area.sample_reuse(&scene, &far, u),
        );
        match (x, y) {
            (Ok(x), Ok(y)) => assert!(x.wi == y.wi && x.pdf == y.pdf && x.weight == y.weight),
            (Err(x), Err(y)) => assert_eq!(x, y),
            _ => panic!("one sampled, one not"),
        }
    }
}

#[test]
fn an_emitter_whose_power_overflows_f32_is_still_chosen_by_its_power() {
    // Sphere light 0: radiance 3e37 over a radius-10 sphere, so
    // pi A L = pi * 4 pi 100 * 3e37 ~ 1.2e41, beyond f32::MAX (3.4e38);
    // light 1: radiance 1 over a unit sphere (power pi * 4 pi ~ 39.5).
    // By power, light 0's probability is 1 - 3.3e-40 (1 in f32), light 1's
    // ~3.3e-40; a power computed in f32 was infinite, taken as 0, and the
    // brighter light was never chosen (probability 0, light 1 always).
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <shape type="sphere">
            <point name="center" x="0" y="0" z="30"/><float name="radius" value="10"/>
            <emitter type="area"><rgb name="radiance" value="3e37"/></emitter>
        </shape>
        <shape type="sphere">
            <point name="center" x="0" y="0" z="-5"/><float name="radius" value="1"/>
            <emitter type="area"><rgb name="radiance" value="1"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let lights = Lights::new(&scene);
    assert_eq!(lights.choice_pmf(0), 1.0);
    assert!(lights.choice_pmf(1) < 1e-30, "{}", lights.choice_pmf(1));
    assert_eq!(lights.choose_emitter(0.5).map(|c| c.0), Some(0));
}

/// A shading point at the origin, normal +z.
fn receiver_at_origin() -> Interaction {
    let n = Vec3::Z;
    Interaction {
        point: SurfacePoint {
            p: Vec3::ZERO,
            p_error: Vec3::ZERO,
            n,
        },
        shading: Frame::from_normal(n),
        uv: Vec2::ZERO,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        wo: n,
        shape: 0,
        prim: 0,
        bary: Vec2::ZERO,
    }
}

#[test]
fn light_samples_alone_give_the_analytic_irradiance_for_every_emitter_choice() {
    // Two sphere lights above the receiver's horizon: sphere 1 at (0, 0, 3),
    // r = 1, L = 2; sphere 2 at (2, 0, 2), r = 0.5, L = 40. A uniform sphere
    // wholly above the horizon gives E = pi L sin^2(alpha) cos(theta)
    // exactly (alpha its angular radius, theta the angle of its centre from
    // the normal). Powers pi 4 pi r^2 L are 8 pi^2 and 40 pi^2 (1 : 5), so
    // the choice's pmf is (1 - m) (1/6, 5/6) + m (1/2, 1/2). For each choice
    // the light-sample-only estimator (no shadow rays: nothing occludes)
    // must match E within 5 standard errors (a false alarm once in 1.7
    // million per estimate; the sample streams are fixed, so the test is
    // deterministic), the emitters must be drawn with the pmf the MIS
    // weights use (`nee_pmf`, within 5 binomial SE), and each sample's
    // density must be `pdf_area`'s (the same f32 operations: 1e-6).
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <shape type="sphere">
            <point name="center" x="0" y="0" z="3"/><float name="radius" value="1"/>
            <emitter type="area"><rgb name="radiance" value="2"/></emitter>
        </shape>
        <shape type="sphere">
            <point name="center" x="2" y="0" z="2"/><float name="radius" value="0.5"/>
            <emitter type="area"><rgb name="radiance" value="40"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let e1 = (PI * 2.0 / 9.0) as f64;
    let e2 = (PI * 40.0 * (0.25 / 8.0) * std::f32::consts::FRAC_1_SQRT_2) as f64;
    let it = receiver_at_origin();
    for m in [0.0, 0.25, 0.5, 1.0] {
        let lights = Lights::with_choice(
            &scene,
            LightSampling::Area,
            EmitterChoice { uniform_share: m },
        );
        let want = [(1.0 - m) / 6.0 + m / 2.0, (1.0 - m) * 5.0 / 6.0 + m / 2.0];
        for (i, w) in want.iter().enumerate() {
            assert!(
                (lights.nee_pmf(i) as f64 - w).abs() < 1e-6,
                "m {m}: pmf({i}) {} want {w}",
                lights.nee_pmf(i)
            );
        }
        // Photon emission keeps the choice by power.
        assert!((lights.choice_pmf(1) as f64 - 5.0 / 6.0).abs() < 1e-6);
        for reuse in [false, true] {
            let count = 200_000u64;
            let (mut sum, mut sum2, mut chosen) = (0.0f64, 0.0f64, [0u64; 2]);
            for i in 0..count {
                let mut s = Sampler::new(41, i, 0);
                let ls = if reuse {
                    lights.sample_reuse(&scene, &it, s.next_2d())
                } else {
                    let (c, u, e) = (s.next_1d(), s.next_2d(), s.next_1d());
                    lights.sample(&scene, &it, c, u, e)
                };
                let ls = ls.expect("both spheres face the receiver");
                chosen[ls.emitter] += 1;
                let on = SurfacePoint {
                    p: ls.shadow.o + ls.shadow.d,
                    p_error: Vec3::ZERO,
                    n: -ls.wi,
                };
                let pdf = lights.pdf_area(&scene, ls.emitter, &it.point, &on);
                assert!((pdf / ls.pdf - 1.0).abs() <= 1e-6, "{pdf} vs {}", ls.pdf);
                let v = (ls.weight.x * ls.wi.z.max(0.0)) as f64;
                sum += v;
                sum2 += v * v;
            }
            let n = count as f64;
            let mean = sum / n;
            let se = ((sum2 / n - mean * mean) / n).sqrt();
            assert!(
                (mean - (e1 + e2)).abs() < 5.0 * se,
                "m {m} reuse {reuse}: {mean} vs {} (SE {se})",
                e1 + e2
            );
            for (i, w) in want.iter().enumerate() {
                let f = chosen[i] as f64 / n;
                let se = (w * (1.0 - w) / n).sqrt();
                assert!(
                    (f - w).abs() < 5.0 * se,
                    "m {m}: emitter {i} drawn {f}, pmf {w}"
                );
            }
        }
    }
}

#[test]
fn env_and_area_light_samples_have_the_mis_density_for_every_emitter_choice() {
    // A constant sky (L = 1) and a sphere light (centre (0, 0, 3), r = 1,
    // L = 2; its power 8 pi^2 against the sky's pi^2 R^2 L, R the scene's
    // bounding radius: the choices differ). MIS weighs a light sample by
    // `pdf_env` (sky) or `pdf_area` (sphere); each must equal the density
    // the sample was drawn with, `ls.pdf` (relative 1e-6, the same f32
    // operations), whatever the choice: with `choice_pmf` (power) in place
    // of the sampled pmf it fails for m > 0 by the ratio of the two pmfs
    // (> 1.2 here). Light samples alone (nothing occludes: sums of the two
    // integrals) must give E = pi (sky over the upper hemisphere) + pi 2/9
    // (the sphere) within 5 SE.
    let scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0">
        <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
        <shape type="sphere">
            <point name="center" x="0" y="0" z="3"/><float name="radius" value="1"/>
            <emitter type="area"><rgb name="radiance" value="2"/></emitter>
        </shape>
        </scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let want = (PI * (1.0 + 2.0 / 9.0)) as f64;
    let it = receiver_at_origin();
    let sky = (0..scene.emitters.len())
        .find(|&i| matches!(scene.emitters[i], Emitter::Constant { .. }))
        .unwrap();
    for m in [0.0, 0.625, 1.0] {
        let lights = Lights::with_choice(
            &scene,
            LightSampling::Area,
            EmitterChoice { uniform_share: m },
        );
        let pmf_gap = (lights.nee_pmf(sky) / lights.choice_pmf(sky) - 1.0).abs();
        assert!(
            m == 0.0 || pmf_gap > 0.2,
            "m {m}: the choices barely differ"
        );
        let count = 200_000u64;
        let (mut sum, mut sum2, mut from_sky) = (0.0f64, 0.0f64, 0u64);
        for i in 0..count {
            let mut s = Sampler::new(45, i, 0);
            let ls = match lights.sample_reuse(&scene, &it, s.next_2d()) {
                Ok(ls) => ls,
                Err(NoSample::Guarded) => continue,
                Err(NoSample::Dark) => panic!("both emitters have power"),
            };
            let pdf = if ls.emitter == sky {
                from_sky += 1;
                lights.pdf_env(&scene, ls.wi)
            } else {
                let on = SurfacePoint {
                    p: ls.shadow.o + ls.shadow.d,
                    p_error: Vec3::ZERO,
                    n: -ls.wi,
                };
                lights.pdf_area(&scene, ls.emitter, &it.point, &on)
            };
            assert!(
                (pdf / ls.pdf - 1.0).abs() <= 1e-6,
                "m {m}, emitter {}: MIS pdf {pdf}, sampled {}",
                ls.emitter,
                ls.pdf
            );
            let v = (ls.weight.x * ls.wi.z.max(0.0)) as f64;
            sum += v;
            sum2 += v * v;
        }
        let n = count as f64;
        let (mean, w) = (sum / n, lights.nee_pmf(sky) as f64);
        let se = ((sum2 / n - mean * mean) / n).sqrt();
        assert!(
            (mean - want).abs() < 5.0 * se,
            "m {m}: {mean} vs {want} (SE {se})"
        );
        let f = from_sky as f64 / n;
        assert!(
            (f - w).abs() < 5.0 * (w * (1.0 - w) / n).sqrt(),
            "m {m}: the sky drawn {f}, pmf {w}"
        );
    }
}

/// An 8 x 5 lat-long image, black but for pixel (3, 2) = (1, 2, 3) and
/// pixel (6, 0) = 4 (on the pole row), as a scene's only emitter.
fn sparse_envmap_scene() -> Scene {
    let (w, h) = (8u32, 5u32);
    let mut pixels = vec![[0.0f32; 3]; (w * h) as usize];
    pixels[(2 * w + 3) as usize] = [1.0, 2.0, 3.0];
    pixels[6] = [4.0; 3];
    let mut scene = crate::scene::load_scene_str(
        r#"<scene version="3.0.0"><emitter type="constant"/></scene>"#,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    scene.emitters[0] = Emitter::Envmap {
        image: std::sync::Arc::new(Image {
            width: w,
            height: h,
            pixels,
        }),
        scale: 1.5,
        to_world: Mat4::from_rotation_x(0.3),
    };
    scene
}

#[test]
fn envmap_light_samples_have_pdf_env_and_cover_every_lit_direction() {
    // The envmap's sampling grid follows `envmap_lookup`'s rows (v = j/(H-1))
    // and bilinear footprint: (1) each sample's density is `pdf_env` of its
    // direction (the same cell: relative 1e-3 for the f32 round trip
    // direction -> uv; a sample within ~1e-6 of a cell edge may land in the
    // neighbour, so up to 0.1% of samples may differ); (2) light samples
    // alone estimate int L dw (luminance) within 5 SE of a 2000^2 midpoint
    // quadrature over uv (dw = 2 pi^2 sin(pi v) du dv; the integrand is
    // piecewise bilinear times sin, its quadrature error ~1e-6 relative, far
    // below the 5 SE). With the grid's rows at (j + 0.5)/H (the lookup's old
    // placement) the light between rows was never sampled, and (2) failed;
    // (3) no direction whose radiance is positive has pdf_env 0.
    let scene = sparse_envmap_scene();
    let lights = Lights::new(&scene);
    let Emitter::Envmap {
        image,
        scale,
        to_world,
    } = &scene.emitters[0]
    else {
        unreachable!()
    };
    let it = receiver_at_origin();
    let count = 400_000u64;
    let (mut sum, mut sum2, mut differ) = (0.0f64, 0.0f64, 0u64);
    for i in 0..count {
        let mut s = Sampler::new(43, i, 0);
        let v = match lights.sample_reuse(&scene, &it, s.next_2d()) {
            Ok(ls) => {
                let p = lights.pdf_env(&scene, ls.wi);
                if (p / ls.pdf - 1.0).abs() > 1e-3 {
                    differ += 1;
                }
                luminance(ls.weight) as f64
            }
            Err(NoSample::Guarded) => 0.0,
            Err(NoSample::Dark) => panic!("the envmap has power"),
        };
        sum += v;
        sum2 += v * v;
    }
    assert!(
        differ * 1000 <= count,
        "{differ} of {count} samples: pdf != pdf_env"
    );
    let n = count as f64;
    let mean = sum / n;
    let se = ((sum2 / n - mean * mean) / n).sqrt();
    let k = 2000;
    let mut quad = 0.0f64;
    for a in 0..k {
        for b in 0..k {
            let uv = Vec2::new((a as f32 + 0.5) / k as f32, (b as f32 + 0.5) / k as f32);
            let l = luminance(envmap_lookup(image, uv) * *scale) as f64;
            quad += l * (std::f64::consts::PI * uv.y as f64).sin();
        }
    }
    quad *= 2.0 * std::f64::consts::PI.powi(2) / (k * k) as f64;
    assert!(
        (mean - quad).abs() < 5.0 * se,
        "light samples {mean} (SE {se}), quadrature {quad}"
    );
    for i in 0..20_000u64 {
        let mut s = Sampler::new(44, i, 0);
        let local = warp::square_to_uniform_sphere(s.next_2d());
        let wi = to_world.transform_vector3(local);
        if luminance(envmap_lookup(image, envmap_uv(local))) > 0.0 {
            assert!(
                lights.pdf_env(&scene, wi) > 0.0,
                "lit direction {wi} has pdf 0"
            );
        }
    }
}
