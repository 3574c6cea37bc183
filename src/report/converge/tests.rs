//! Tests of the error split, the reference noise, the ladder and the
//! slope.

use super::*;
use crate::film::Image;
use crate::report::RELMSE_EPSILON;
use crate::scene::Value;

/// SplitMix64 and Box–Muller: deterministic normal deviates.
struct Rng(u64);
impl Rng {
    fn u(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.u().max(1e-300), self.u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

const W: u32 = 64;
const H: u32 = 64;

fn reference(rng: &mut Rng) -> Image {
    let mut r = Image::new(W, H);
    for p in &mut r.pixels {
        *p = [0, 1, 2].map(|_| (2.0 * rng.u()) as f32);
    }
    r
}

/// `n` images: reference + beta * s + gamma * s * N(0, 1), with
/// s = sqrt(r² + 0.01), so relative bias² is beta² and relative
/// variance gamma² exactly in expectation.
fn noisy(rng: &mut Rng, r: &Image, n: usize, beta: f64, gamma: f64) -> Vec<Image> {
    (0..n)
        .map(|_| {
            let mut im = r.clone();
            for p in &mut im.pixels {
                for c in p.iter_mut() {
                    let rv = *c as f64;
                    let s = (rv * rv + RELMSE_EPSILON).sqrt();
                    *c = (rv + beta * s + gamma * s * rng.normal()) as f32;
                }
            }
            im
        })
        .collect()
}

// 64 x 64 x 3 = 12288 pixel channels, 4 seeds. Standard errors of the
// estimates: variance gamma² sqrt(2 / (3 x 12288)) ~ 0.7%; bias²
// sqrt(4 beta² gamma² / N + 2 gamma⁴ / (N (N - 1))) / sqrt(12288),
// about 2.4% of beta² = 0.01 with gamma = 0.2. Tolerances: 5% on the
// variance and 10% on bias² (4 standard errors or more).
#[test]
fn recovers_a_known_bias_and_variance() {
    let mut rng = Rng(7);
    let r = reference(&mut rng);
    let (beta, gamma) = (0.1, 0.2);
    let ims = noisy(&mut rng, &r, 4, beta, gamma);
    let e = split_error(&ims, &r).unwrap();
    let (b2, v) = (e.bias2.unwrap(), e.variance.unwrap());
    assert!((v / (gamma * gamma) - 1.0).abs() < 0.05, "variance {v}");
    assert!((b2 / (beta * beta) - 1.0).abs() < 0.10, "bias² {b2}");
    // relMSE is the sum of the two, exactly (same pixel set).
    assert!((e.relmse - (b2 + v)).abs() < 1e-12 * e.relmse, "{e:?}");
    assert!((e.relmse - (beta * beta + gamma * gamma)).abs() < 0.05 * e.relmse);
    assert_eq!((e.seeds, e.compared), (4, 3 * (W * H) as u64));
}

// Without a bias the estimate is zero within its noise: standard error
// sqrt(2 gamma⁴ / (N (N - 1)) / 12288) = 1.0e-4 for gamma = 0.2 and
// N = 3; the bound 5e-4 is 5 standard errors, 1.25% of the variance.
#[test]
fn unbiased_noise_gives_zero_bias() {
    let mut rng = Rng(11);
    let r = reference(&mut rng);
    let ims = noisy(&mut rng, &r, 3, 0.0, 0.2);
    let e = split_error(&ims, &r).unwrap();
    assert!(e.bias2.unwrap().abs() < 5e-4, "{e:?}");
    assert!((e.variance.unwrap() / 0.04 - 1.0).abs() < 0.05, "{e:?}");
    // A constant offset with no noise: all bias, exactly.
    let ims = noisy(&mut rng, &r, 2, 0.3, 0.0);
    let e = split_error(&ims, &r).unwrap();
    assert!((e.bias2.unwrap() - 0.09).abs() < 1e-6, "{e:?}");
    assert!(e.variance.unwrap() < 1e-12);
}

#[test]
fn absolute_rmse_one_seed_and_bad_input() {
    let r = Image::new(2, 1);
    let mut x = r.clone();
    x.pixels[0] = [1.0, 1.0, 1.0];
    let e = split_error(std::slice::from_ref(&x), &r).unwrap();
    assert!((e.rmse - 0.5f64.sqrt()).abs() < 1e-12);
    assert!((e.relmse - 0.5 / 0.01).abs() < 1e-9);
    assert_eq!((e.bias2, e.variance), (None, None));
    assert!(split_error(&[], &r).is_err());
    let err = split_error(&[Image::new(3, 1)], &r).unwrap_err();
    assert!(err.contains("3x1") && err.contains("2x1"), "{err}");
    // A non-finite channel in one seed leaves that channel out of all.
    let mut y = x.clone();
    y.pixels[1][2] = f32::NAN;
    let e = split_error(&[x, y], &r).unwrap();
    assert_eq!(e.compared, 5);
}

// Two halves of n1 = 100 and n2 = 300 samples of per-sample relative
// standard deviation 1: the combined reference has relative variance
// 1/400 = 2.5e-3. One difference image estimates it per channel with
// a chi-square(1) factor, so over 12288 channels within ~1.3%; bound 5%.
#[test]
fn reference_noise_from_two_halves() {
    let mut rng = Rng(3);
    let r = reference(&mut rng);
    let half = |rng: &mut Rng, n: f64| noisy(rng, &r, 1, 0.0, 1.0 / n.sqrt()).remove(0);
    let a = half(&mut rng, 100.0);
    let b = half(&mut rng, 300.0);
    let noise = reference_noise(&a, 100, &b, 300).unwrap();
    assert!((noise / 2.5e-3 - 1.0).abs() < 0.05, "{noise}");
    let c = combine_halves(&a, 100, &b, 300).unwrap();
    let p = 5;
    let want = (a.pixels[p][0] as f64 * 100.0 + b.pixels[p][0] as f64 * 300.0) / 400.0;
    assert!((c.pixels[p][0] as f64 - want).abs() < 1e-6);
    // Measured against the exact image, the combined reference's relMSE
    // is what the estimate says (the relMSE weights use the exact
    // image here, the noisy one in the estimate: close at this noise).
    let m = super::super::metrics(&c, &r).unwrap().relmse;
    assert!((m / noise - 1.0).abs() < 0.08, "{m} vs {noise}");
}

#[test]
fn ladder_slope_and_values() {
    assert_eq!(budget_ladder(8.0, 4), vec![1.0, 2.0, 4.0, 8.0]);
    assert_eq!(budget_ladder(3.0, 1), vec![3.0]);
    let s = log_slope(&[(1.0, 1.0), (10.0, 0.1), (100.0, 0.01)]).unwrap();
    assert!((s + 1.0).abs() < 1e-12);
    assert_eq!(log_slope(&[(1.0, 1.0), (1.0, 0.5)]), None);
    assert_eq!(parse_value("16"), Value::Integer(16));
    assert_eq!(parse_value("0.5"), Value::Float(0.5));
    assert_eq!(parse_value("false"), Value::Boolean(false));
    assert_eq!(parse_value("cone"), Value::String("cone".into()));
}
