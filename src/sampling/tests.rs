use super::*;

const ALL: [SamplerKind; 6] = [
    SamplerKind::Independent,
    SamplerKind::Stratified,
    SamplerKind::Lhs,
    SamplerKind::Multijitter,
    SamplerKind::Halton,
    SamplerKind::Sobol,
];

#[test]
fn samples_are_a_function_of_the_key() {
    let mut a = Sampler::new(7, 1234, 5);
    let mut b = Sampler::new(7, 1234, 5);
    for _ in 0..100 {
        assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits());
    }
    let mut c = Sampler::new(8, 1234, 5);
    let mut a = Sampler::new(7, 1234, 5);
    let same = (0..100).filter(|_| a.next_1d() == c.next_1d()).count();
    assert!(same < 3, "different seeds must give different streams");
}

#[test]
fn every_kind_is_a_function_of_the_key() {
    for kind in ALL {
        let cfg = SamplerConfig::new(kind, 3, 16);
        let draw = |pixel: u64, index: u64| {
            let mut s = cfg.sampler(pixel, index);
            let mut v = Vec::new();
            for _ in 0..10 {
                let p = s.next_2d();
                v.push(p.x.to_bits());
                v.push(p.y.to_bits());
                v.push(s.next_1d().to_bits());
            }
            v
        };
        assert_eq!(draw(5, 3), draw(5, 3), "{kind:?}");
        assert_ne!(draw(5, 3), draw(6, 3), "{kind:?}: pixels must differ");
        assert_ne!(draw(5, 3), draw(5, 4), "{kind:?}: samples must differ");
        let other = SamplerConfig::new(kind, 4, 16);
        let mut s = other.sampler(5, 3);
        let first = s.next_2d();
        let mut t = cfg.sampler(5, 3);
        assert_ne!(first, t.next_2d(), "{kind:?}: seeds must differ");
    }
}

/// `skip(1)` leaves every kind's stream where an unused `next_1d` leaves
/// it (the wavefront's diffuse lanes skip the lobe dimension): the draws
/// after it are the same bits, over the path layout 2d, 1d, 2d, 1d.
#[test]
fn skip_is_an_unused_draw() {
    for kind in ALL {
        let cfg = SamplerConfig::new(kind, 3, 16);
        for (pixel, index) in [(0, 0), (5, 3), (77, 15), (1 << 20, 1 << 33)] {
            let (mut a, mut b) = (cfg.sampler(pixel, index), cfg.sampler(pixel, index));
            for _ in 0..8 {
                assert_eq!(a.next_2d(), b.next_2d(), "{kind:?}");
                a.next_1d();
                b.skip(1);
                assert_eq!(a.dimension(), b.dimension());
                assert_eq!(a.next_2d(), b.next_2d(), "{kind:?}");
                assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits(), "{kind:?}");
            }
        }
    }
}

/// `next_diffuse_vertex` is `next_2d`, `skip(1)`, `next_2d`, `next_1d`
/// bit for bit (values and the dimension left), for every kind (the
/// orthogonal arrays too: 9 and 49 samples) and keys far apart, over
/// vertices in a row and after an odd dimension (a 1D camera draw).
#[test]
fn the_diffuse_vertex_draw_is_the_four_calls() {
    let mut cfgs: Vec<SamplerConfig> = ALL.map(|k| SamplerConfig::new(k, 3, 16)).to_vec();
    cfgs.push(SamplerConfig::new(SamplerKind::Orthogonal, 5, 9));
    cfgs.push(SamplerConfig::new(SamplerKind::Orthogonal, 5, 49));
    for cfg in &cfgs {
        for (pixel, index) in [(0, 0), (5, 3), (77, 15), (1 << 20, 1 << 33)] {
            for lead in [0, 1, 2] {
                let (mut a, mut b) = (cfg.sampler(pixel, index), cfg.sampler(pixel, index));
                for _ in 0..lead {
                    a.next_1d();
                    b.next_1d();
                }
                for _ in 0..8 {
                    let ul = a.next_2d();
                    a.skip(1);
                    let ub = a.next_2d();
                    let ur = a.next_1d();
                    let (vl, vb, vr) = b.next_diffuse_vertex();
                    let bits = |v: Vec2| (v.x.to_bits(), v.y.to_bits());
                    assert_eq!(
                        (bits(ul), bits(ub), ur.to_bits()),
                        (bits(vl), bits(vb), vr.to_bits()),
                        "{:?}",
                        cfg.kind()
                    );
                    assert_eq!(a.dimension(), b.dimension());
                }
            }
        }
    }
}

#[test]
fn the_independent_config_is_the_old_sampler() {
    let cfg = SamplerConfig::independent(42);
    for (p, i) in [(0u64, 0u64), (17, 3), (123_456, 999)] {
        let mut a = Sampler::new(42, p, i);
        let mut b = cfg.sampler(p, i);
        for _ in 0..20 {
            assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits());
            assert_eq!(a.next_2d(), b.next_2d());
        }
        assert_eq!(a.dimension(), 60);
    }
    // The stream itself is pinned (the construction the module documentation
    // gives): a 1D call at dimension d is the top 24 bits of the hash of
    // (base, d); a 2D call at d is the top and the next 24 bits of it.
    let base = mix64(mix64(mix64(0x9e37_79b9_7f4a_7c15)));
    let h = |d: u64| mix64(base ^ d.wrapping_mul(0xd1b5_4a32_d192_ed03));
    let mut s = Sampler::new(0, 0, 0);
    assert_eq!(s.next_1d(), ((h(0) >> 40) as f32) / 16_777_216.0);
    let v = s.next_2d();
    assert_eq!(v.x, ((h(1) >> 40) as f32) / 16_777_216.0);
    assert_eq!(v.y, (((h(1) >> 16) & 0xff_ffff) as f32) / 16_777_216.0);
    assert_eq!(s.next_1d(), ((h(3) >> 40) as f32) / 16_777_216.0);
}

/// A call's values are a function of the key and the call's dimension
/// alone (not of the calls before it): 200 random patterns of 1D and 2D
/// calls, each call compared with the hash at its dimension, exactly.
#[test]
fn independent_calls_depend_only_on_their_dimension() {
    for trial in 0..200u64 {
        let mut s = Sampler::new(11, trial, 3);
        let r = Sampler::new(11, trial, 3);
        let mut pattern = mix64(trial);
        while s.dimension() < 40 {
            let d = s.dimension();
            let h = r.hash_at(d);
            if pattern & 1 == 0 {
                assert_eq!(s.next_1d().to_bits(), u64_to_unit_f32(h).to_bits());
            } else {
                let v = s.next_2d();
                assert_eq!(v.x.to_bits(), u64_to_unit_f32(h).to_bits(), "trial {trial}");
                assert_eq!(v.y.to_bits(), u64_low_to_unit_f32(h).to_bits());
            }
            pattern >>= 1;
        }
    }
}

/// The two values of one 2D call (one hash) and two consecutive 1D calls
/// are uniform on the square: chi-square of 64 000 points over a 16 x 16
/// grid (255 degrees of freedom: mean 255, standard deviation 22.6; the
/// bound 360 is 4.6 standard deviations, a false alarm about once in 10^5),
/// and the correlation of the two coordinates is within 5 standard errors
/// (1/sqrt(n)) of 0.
#[test]
fn independent_pairs_fill_the_square_uniformly() {
    for two_d in [true, false] {
        let n = 64_000u64;
        let mut c = vec![0u32; 256];
        let (mut sxy, mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let mut s = Sampler::new(5, i / 16, i % 16);
            s.next_1d();
            let (x, y) = if two_d {
                let v = s.next_2d();
                (v.x, v.y)
            } else {
                (s.next_1d(), s.next_1d())
            };
            c[(y * 16.0) as usize * 16 + (x * 16.0) as usize] += 1;
            let (x, y) = (x as f64, y as f64);
            sxy += x * y;
            sx += x;
            sy += y;
            sxx += x * x;
            syy += y * y;
        }
        let e = n as f64 / 256.0;
        let chi2: f64 = c.iter().map(|&k| (k as f64 - e).powi(2) / e).sum();
        assert!(chi2 < 360.0, "2d {two_d}: chi2 {chi2}");
        let nf = n as f64;
        let cov = sxy / nf - sx / nf * sy / nf;
        let corr = cov / ((sxx / nf - (sx / nf).powi(2)) * (syy / nf - (sy / nf).powi(2))).sqrt();
        assert!(
            corr.abs() < 5.0 / nf.sqrt(),
            "2d {two_d}: correlation {corr}"
        );
    }
}

#[test]
fn uniform_moments() {
    // Mean 1/2 and variance 1/12 of U[0,1): with n = 200k samples the
    // standard error of the mean is sqrt(1/12/n) ~ 6.5e-4; allow 5 sigma.
    let n = 200_000u64;
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for i in 0..n {
        let mut sm = Sampler::new(1, i, 0);
        let x = sm.next_1d() as f64;
        assert!((0.0..1.0).contains(&x));
        s += x;
        s2 += x * x;
    }
    let mean = s / n as f64;
    let var = s2 / n as f64 - mean * mean;
    assert!((mean - 0.5).abs() < 3.3e-3, "mean {mean}");
    assert!((var - 1.0 / 12.0).abs() < 2e-3, "var {var}");
}

#[test]
fn every_kind_is_uniform() {
    // Each sample of every kind is uniform on [0,1) (randomised QMC and
    // stratification are unbiased): the mean over 256 pixels x 16 samples of
    // several dimensions is 1/2 within 5 standard errors of independent
    // sampling (stratification only makes it closer).
    for kind in ALL {
        let cfg = SamplerConfig::new(kind, 9, 16);
        let mut sum = [0.0f64; 5];
        let n = 256 * 16;
        for p in 0..256 {
            for i in 0..16 {
                let mut s = cfg.sampler(p, i);
                let a = s.next_2d();
                let b = s.next_1d();
                let c = s.next_2d();
                for (k, v) in [a.x, a.y, b, c.x, c.y].into_iter().enumerate() {
                    assert!((0.0..1.0).contains(&v), "{kind:?}: {v}");
                    sum[k] += v as f64;
                }
            }
        }
        let tol = 5.0 * (1.0f64 / 12.0 / n as f64).sqrt();
        for (k, s) in sum.iter().enumerate() {
            let m = s / n as f64;
            assert!((m - 0.5).abs() < tol, "{kind:?} dimension {k}: mean {m}");
        }
    }
}

/// Cell counts of points in an `nx` x `ny` grid.
fn cells(pts: &[Vec2], nx: usize, ny: usize) -> Vec<u32> {
    let mut c = vec![0u32; nx * ny];
    for p in pts {
        let x = ((p.x as f64) * nx as f64) as usize;
        let y = ((p.y as f64) * ny as f64) as usize;
        c[y * nx + x] += 1;
    }
    c
}

fn strata(xs: &[f32], n: usize) -> Vec<u32> {
    let mut c = vec![0u32; n];
    for &x in xs {
        c[((x as f64) * n as f64) as usize] += 1;
    }
    c
}

/// The samples `0..n` of `pixel`: for each, [next_2d, next_1d, next_2d].
fn draws(cfg: &SamplerConfig, pixel: u64, first: u64, n: u64) -> (Vec<Vec2>, Vec<f32>, Vec<Vec2>) {
    let (mut a, mut b, mut c) = (vec![], vec![], vec![]);
    for i in first..first + n {
        let mut s = cfg.sampler(pixel, i);
        a.push(s.next_2d());
        b.push(s.next_1d());
        c.push(s.next_2d());
    }
    (a, b, c)
}

#[test]
fn stratified_uses_every_stratum_once_per_pixel() {
    for spp in [1u32, 4, 16, 64] {
        let cfg = SamplerConfig::new(SamplerKind::Stratified, 1, spp);
        let r = (spp as f64).sqrt() as usize;
        for pixel in [0u64, 1, 77, 100_000] {
            // Two patterns: samples 0..spp and spp..2 spp (a render that
            // goes past the nominal count starts a fresh pattern).
            for block in 0..2 {
                let (a, b, c) = draws(&cfg, pixel, block * spp as u64, spp as u64);
                assert!(cells(&a, r, r).iter().all(|&k| k == 1), "spp {spp}");
                assert!(cells(&c, r, r).iter().all(|&k| k == 1), "spp {spp}");
                assert!(strata(&b, spp as usize).iter().all(|&k| k == 1));
            }
        }
    }
    // Strata orders differ between pixels and between dimensions.
    let cfg = SamplerConfig::new(SamplerKind::Stratified, 1, 16);
    let (a0, _, c0) = draws(&cfg, 0, 0, 16);
    let (a1, _, _) = draws(&cfg, 1, 0, 16);
    let cell = |p: &Vec2| ((p.x * 4.0) as u32, (p.y * 4.0) as u32);
    assert_ne!(
        a0.iter().map(cell).collect::<Vec<_>>(),
        a1.iter().map(cell).collect::<Vec<_>>()
    );
    assert_ne!(
        a0.iter().map(cell).collect::<Vec<_>>(),
        c0.iter().map(cell).collect::<Vec<_>>()
    );
}

#[test]
fn stratified_rounds_up_to_a_square_as_mitsuba() {
    assert_eq!(round_sample_count("stratified", 10), 16);
    assert_eq!(round_sample_count("stratified", 16), 16);
    assert_eq!(round_sample_count("stratified", 17), 25);
    assert_eq!(round_sample_count("stratified", 1), 1);
    assert_eq!(
        SamplerConfig::new(SamplerKind::Stratified, 0, 2).sample_count(),
        4
    );
    assert_eq!(round_sample_count("multijitter", 10), 12);
    assert_eq!(round_sample_count("multijitter", 16), 16);
    assert_eq!(round_sample_count("ldsampler", 1), 4);
    assert_eq!(round_sample_count("ldsampler", 5), 16);
    assert_eq!(round_sample_count("ldsampler", 64), 64);
    assert_eq!(round_sample_count("ldsampler", 65), 256);
    for name in ["independent", "lhs", "halton", "sobol"] {
        assert_eq!(round_sample_count(name, 10), 10);
    }
    assert!(round_sample_count("stratified", u32::MAX) > 0);
    assert!(round_sample_count("ldsampler", u32::MAX) > 0);
    assert!(round_sample_count("multijitter", u32::MAX) > 0);
}

#[test]
fn jitter_false_takes_stratum_centres() {
    let cfg = SamplerConfig::new(SamplerKind::Stratified, 1, 4).with_jitter(false);
    let (a, b, _) = draws(&cfg, 3, 0, 4);
    for p in a {
        assert!(p.x == 0.25 || p.x == 0.75, "{p}");
        assert!(p.y == 0.25 || p.y == 0.75, "{p}");
    }
    for x in b {
        assert!([0.125, 0.375, 0.625, 0.875].contains(&x), "{x}");
    }
}

#[test]
fn lhs_marginals_use_each_stratum_once() {
    for spp in [1u32, 3, 10, 64, 100] {
        let cfg = SamplerConfig::new(SamplerKind::Lhs, 5, spp);
        assert_eq!(cfg.sample_count(), spp);
        for pixel in [0u64, 9, 4242] {
            let (a, b, c) = draws(&cfg, pixel, 0, spp as u64);
            let n = spp as usize;
            for xs in [
                a.iter().map(|p| p.x).collect::<Vec<_>>(),
                a.iter().map(|p| p.y).collect(),
                b,
                c.iter().map(|p| p.x).collect(),
                c.iter().map(|p| p.y).collect(),
            ] {
                assert!(strata(&xs, n).iter().all(|&k| k == 1), "spp {spp}");
            }
        }
    }
}

#[test]
fn multijitter_is_stratified_in_2d_and_in_1d() {
    for spp in [4u32, 12, 16, 30, 64] {
        let cfg = SamplerConfig::new(SamplerKind::Multijitter, 2, spp);
        let n = cfg.sample_count() as usize;
        let m = (n as f64).sqrt() as usize;
        let k = n / m;
        assert_eq!(m * k, n);
        for pixel in [0u64, 31, 5000] {
            let (a, b, c) = draws(&cfg, pixel, 0, n as u64);
            for pts in [&a, &c] {
                assert!(cells(pts, m, k).iter().all(|&q| q == 1), "n {n}");
                let xs: Vec<f32> = pts.iter().map(|p| p.x).collect();
                let ys: Vec<f32> = pts.iter().map(|p| p.y).collect();
                assert!(strata(&xs, n).iter().all(|&q| q == 1), "n {n} x");
                assert!(strata(&ys, n).iter().all(|&q| q == 1), "n {n} y");
            }
            assert!(strata(&b, n).iter().all(|&q| q == 1));
        }
    }
}

#[test]
fn halton_keeps_elementary_intervals_in_every_pixel() {
    let cfg = SamplerConfig::new(SamplerKind::Halton, 11, 1);
    for pixel in [0u64, 1, 999] {
        // Dimension 0 (base 2): 64 samples, one per 1/64; dimension 1
        // (base 3): 81 samples, one per 1/81; dimension 2 (base 5): 125.
        for (d, b, k) in [(0usize, 2usize, 6u32), (1, 3, 4), (2, 5, 3), (3, 7, 2)] {
            let n = b.pow(k);
            let xs: Vec<f32> = (0..n as u64)
                .map(|i| {
                    let mut s = cfg.sampler(pixel, i);
                    (0..d).for_each(|_| {
                        s.next_1d();
                    });
                    s.next_1d()
                })
                .collect();
            assert!(strata(&xs, n).iter().all(|&q| q == 1), "base {b}");
        }
        // In 2D (bases 2 and 3): the first 2^3 3^2 = 72 samples put one point
        // in each of the 8 x 9 boxes, and 4 x 3 boxes take 6 each.
        let pts: Vec<Vec2> = (0..72).map(|i| cfg.sampler(pixel, i).next_2d()).collect();
        assert!(cells(&pts, 8, 9).iter().all(|&q| q == 1));
        assert!(cells(&pts, 4, 3).iter().all(|&q| q == 6));
    }
    // Different pixels are scrambled differently.
    let a: Vec<Vec2> = (0..8).map(|i| cfg.sampler(0, i).next_2d()).collect();
    let b: Vec<Vec2> = (0..8).map(|i| cfg.sampler(1, i).next_2d()).collect();
    assert_ne!(a, b);
}

#[test]
fn halton_falls_back_to_independent_past_the_last_prime() {
    let cfg = SamplerConfig::new(SamplerKind::Halton, 3, 1);
    let mut h = cfg.sampler(12, 34);
    let mut r = Sampler::new(3, 12, 34);
    for _ in 0..PRIMES.len() {
        h.next_1d();
        r.next_1d();
    }
    for _ in 0..10 {
        assert_eq!(h.next_1d(), r.next_1d());
    }
}

/// Whether 2^m points form a (0, m, 2)-net in base 2: one point in every
/// elementary interval of area 2^-m.
fn is_net(pts: &[Vec2], m: u32) -> bool {
    (0..=m).all(|a| cells(pts, 1 << a, 1 << (m - a)).iter().all(|&q| q == 1))
}

#[test]
fn sobol_prefixes_are_02_nets_in_every_call() {
    for kind in [SamplerKind::Sobol] {
        let cfg = SamplerConfig::new(kind, 21, 1024);
        for pixel in [0u64, 3, 65_536] {
            for m in 0..=10u32 {
                let (a, b, c) = draws(&cfg, pixel, 0, 1 << m);
                assert!(is_net(&a, m), "pixel {pixel}, 2^{m}, call 0");
                assert!(is_net(&c, m), "pixel {pixel}, 2^{m}, call 2");
                assert!(strata(&b, 1 << m).iter().all(|&q| q == 1));
            }
        }
    }
    // Calls are decorrelated: the first and third calls differ.
    let cfg = SamplerConfig::new(SamplerKind::Sobol, 21, 16);
    let (a, _, c) = draws(&cfg, 0, 0, 16);
    assert_ne!(a, c);
}

#[test]
fn setup_reads_the_sampler_element() {
    use crate::scene::{Properties, Value};
    let spec = |kind: &str, props: &[(&str, Value)]| SamplerSpec {
        kind: kind.into(),
        sample_count: 10,
        props: Properties {
            values: props
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
            ..Default::default()
        },
    };
    let s = setup_from_spec(&spec("stratified", &[]), 5, 10).unwrap();
    assert_eq!(s.config.kind(), SamplerKind::Stratified);
    assert_eq!(s.config.sample_count(), 16);
    assert_eq!(s.requested, 10);
    assert_eq!(s.config.seed(), 5);
    let s = setup_from_spec(&spec("ldsampler", &[]), 5, 10).unwrap();
    assert_eq!(s.config.kind(), SamplerKind::Sobol);
    assert_eq!(s.config.sample_count(), 16);
    assert_eq!(s.name, "ldsampler");
    let s = setup_from_spec(
        &spec(
            "independent",
            &[
                ("seed", Value::Integer(3)),
                ("adaptive_threshold", Value::Float(0.02)),
                ("adaptive_min_samples", Value::Integer(8)),
            ],
        ),
        5,
        10,
    )
    .unwrap();
    assert_eq!(s.config.seed(), 8, "the file's seed is an offset");
    assert_eq!(s.adaptive_threshold, Some(0.02));
    assert_eq!(s.adaptive_min_samples, Some(8));
    let s = setup_from_spec(
        &spec("multijitter", &[("jitter", Value::Boolean(false))]),
        0,
        10,
    )
    .unwrap();
    assert_eq!(s.config.sample_count(), 12);

    let e = setup_from_spec(&spec("pmj02bn", &[]), 0, 4).unwrap_err();
    assert!(e.contains("unknown sampler 'pmj02bn'"), "{e}");
    for name in SAMPLERS {
        assert!(e.contains(name), "{e}");
    }
    let e =
        setup_from_spec(&spec("halton", &[("jitter", Value::Boolean(true))]), 0, 4).unwrap_err();
    assert!(
        e.contains("no parameter 'jitter'") && e.contains("adaptive_threshold"),
        "{e}"
    );
    let e = setup_from_spec(&spec("lhs", &[("jitter", Value::Integer(1))]), 0, 4).unwrap_err();
    assert!(e.contains("boolean"), "{e}");
    for bad in [
        Value::Float(0.0),
        Value::Float(-1.0),
        Value::Float(f64::NAN),
    ] {
        let e = setup_from_spec(&spec("sobol", &[("adaptive_threshold", bad)]), 0, 4).unwrap_err();
        assert!(e.contains("positive"), "{e}");
    }
    let e = setup_from_spec(
        &spec("sobol", &[("adaptive_min_samples", Value::Integer(0))]),
        0,
        4,
    )
    .unwrap_err();
    assert!(e.contains("positive"), "{e}");
}

/// RMSE of the N-sample estimate of the integral of `f` over [0,1]^2, over
/// `pixels` independent pixels, taking the 2D sample from the call `call`
/// (0: the first next_2d, the camera-jitter dimensions; 1: a next_2d after
/// a next_2d and a next_1d, dimensions 3-4).
fn rmse(
    kind: SamplerKind,
    n: u32,
    pixels: u64,
    call: usize,
    f: fn(f64, f64) -> f64,
    exact: f64,
) -> f64 {
    let cfg = SamplerConfig::new(kind, 1234, n);
    let mut se = 0.0f64;
    for p in 0..pixels {
        let mut sum = 0.0f64;
        for i in 0..n as u64 {
            let mut s = cfg.sampler(p, i);
            let u = if call == 0 {
                s.next_2d()
            } else {
                s.next_2d();
                s.next_1d();
                s.next_2d()
            };
            sum += f(u.x as f64, u.y as f64);
        }
        let e = sum / n as f64 - exact;
        se += e * e;
    }
    (se / pixels as f64).sqrt()
}

/// Least-squares slope of log RMSE against log N.
fn slope(ns: &[u32], r: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = r.iter().map(|v| v.ln()).collect();
    let k = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// exp(-(x^2 + y^2)): its integral over the unit square is
/// (sqrt(pi)/2 erf(1))^2.
fn gauss(x: f64, y: f64) -> f64 {
    (-(x * x + y * y)).exp()
}
const GAUSS_1D: f64 = 0.746_824_132_812_427;

fn additive(x: f64, y: f64) -> f64 {
    (-(x * x)).exp() + (-(y * y)).exp()
}

/// The measured convergence rates (printed with `--nocapture`).
///
/// Tolerances: each RMSE is over 128 pixels (independent randomisations),
/// so it carries a relative sampling error of about 1/sqrt(2 * 128) ~ 6%,
/// i.e. ~0.06 in log; over five sizes spanning ln(4096/16) = 5.5 the
/// least-squares slope then has a standard error of about 0.015. The
/// independent window [-0.6, -0.4] is six of those either side of the
/// theoretical -1/2; the others are required to be below -0.7 where theory
/// gives -1 (jittered grids in 2D: variance ~ N^-2) or about -1.5 (scrambled
/// nets: variance ~ N^-3 log N). The run is deterministic (fixed seeds), so
/// these are measurements, not flaky draws.
///
/// Latin hypercube sampling stratifies each axis only, so on the product
/// integrand exp(-x^2) exp(-y^2) its error is dominated by the interaction
/// term and keeps the N^-1/2 rate (with a smaller constant); on an additive
/// integrand it is as steep as the others. Both are asserted.
#[test]
fn rmse_slopes_on_a_smooth_integrand() {
    let ns = [16u32, 64, 256, 1024, 4096];
    let exact = GAUSS_1D * GAUSS_1D;
    let pixels = 128;
    for call in [0usize, 1] {
        for kind in ALL {
            let r: Vec<f64> = ns
                .iter()
                .map(|&n| rmse(kind, n, pixels, call, gauss, exact))
                .collect();
            let s = slope(&ns, &r);
            let rs: Vec<String> = r.iter().map(|v| format!("{v:.3e}")).collect();
            println!(
                "{:12} call {call}: slope {s:+.3}, rmse {}",
                kind.name(),
                rs.join(" ")
            );
            match kind {
                SamplerKind::Independent => {
                    assert!((-0.6..=-0.4).contains(&s), "independent slope {s}")
                }
                SamplerKind::Lhs => {
                    assert!((-0.65..=-0.4).contains(&s), "lhs slope {s} (product)");
                    let ind = rmse(SamplerKind::Independent, 1024, pixels, call, gauss, exact);
                    assert!(r[3] < 0.5 * ind, "lhs must still beat independent");
                    let ra: Vec<f64> = ns
                        .iter()
                        .map(|&n| rmse(kind, n, pixels, call, additive, 2.0 * GAUSS_1D))
                        .collect();
                    let sa = slope(&ns, &ra);
                    println!(
                        "{:12} call {call}: slope {sa:+.3} on the additive integrand",
                        "lhs"
                    );
                    assert!(sa < -0.7, "lhs slope {sa} (additive)");
                }
                _ => assert!(s < -0.7, "{kind:?} slope {s}"),
            }
        }
    }
}

/// The construction [`SamplerConfig::sampler`] had before
/// [`SamplerConfig::pixel`] split it (three hashes a sample), kept as the
/// reference the split must equal.
fn sampler_before_the_pixel_split(cfg: &SamplerConfig, pixel: u64, index: u64) -> Sampler {
    let mut s = Sampler::new(cfg.seed, pixel, index);
    let n = cfg.pattern.max(1);
    s.mode = match cfg.kind {
        SamplerKind::Independent => Mode::Independent,
        SamplerKind::Stratified => {
            let res = floor_sqrt(n as u64) as u32;
            Mode::Stratified {
                n: res * res,
                res,
                jitter: cfg.jitter,
            }
        }
        SamplerKind::Lhs => Mode::Lhs {
            n,
            jitter: cfg.jitter,
        },
        SamplerKind::Multijitter => {
            let m = floor_sqrt(n as u64) as u32;
            let k = n.div_ceil(m);
            Mode::Multijitter {
                n: m * k,
                m,
                k,
                jitter: cfg.jitter,
            }
        }
        SamplerKind::Orthogonal => Mode::Orthogonal {
            s: floor_sqrt(n as u64) as u32,
            jitter: cfg.jitter,
        },
        SamplerKind::Halton => Mode::Halton,
        SamplerKind::Sobol => Mode::Sobol,
    };
    if s.mode != Mode::Independent {
        s.key = mix64(mix64(cfg.seed ^ 0x5851_f42d_4c95_7f2d) ^ pixel);
    }
    s
}

/// One pixel's streams ([`SamplerConfig::pixel`], what the render driver
/// calls once a pixel) are the previous per-sample construction bit for
/// bit: the same state, and the same 1D, 2D and diffuse-vertex draws, for
/// every kind (jittered and not, orthogonal arrays of 9 and 49), seeds and
/// pixels far apart, and a pixel's indices in a row as the driver takes them.
#[test]
fn pixel_samplers_are_the_per_sample_construction() {
    let mut cfgs: Vec<SamplerConfig> = Vec::new();
    for seed in [0u64, 3, u64::MAX] {
        for k in ALL {
            for spp in [1, 16, 100] {
                cfgs.push(SamplerConfig::new(k, seed, spp));
                cfgs.push(SamplerConfig::new(k, seed, spp).with_jitter(false));
            }
        }
        cfgs.push(SamplerConfig::new(SamplerKind::Orthogonal, seed, 9));
        cfgs.push(SamplerConfig::new(SamplerKind::Orthogonal, seed, 49));
        cfgs.push(SamplerConfig::independent(seed));
    }
    for cfg in &cfgs {
        for pixel in [0u64, 1, 77, 16_383, 1 << 40] {
            let px = cfg.pixel(pixel);
            for index in (0u64..20).chain([255, 1 << 33]) {
                let (mut a, mut b) = (
                    sampler_before_the_pixel_split(cfg, pixel, index),
                    px.sampler(index),
                );
                assert_eq!(
                    (a.mode, a.base, a.key, a.index, a.dim),
                    (b.mode, b.base, b.key, b.index, b.dim),
                    "{cfg:?} pixel {pixel} index {index}"
                );
                for _ in 0..6 {
                    assert_eq!(a.next_1d().to_bits(), b.next_1d().to_bits());
                    let (u, v) = (a.next_2d(), b.next_2d());
                    assert_eq!(
                        (u.x.to_bits(), u.y.to_bits()),
                        (v.x.to_bits(), v.y.to_bits())
                    );
                    let (u, v) = (a.next_diffuse_vertex(), b.next_diffuse_vertex());
                    assert_eq!(format!("{u:?}"), format!("{v:?}"));
                }
            }
        }
    }
}
