//! Pass 2 reads the maps back: the radiance estimate (the seed, slides
//! 54-58) `L(x, w) ~ sum_p f_r(x, w_p, w) dPhi_p / (pi r^2)` over the k
//! photons nearest to x, r the distance to the farthest of them; the sum
//! leaves that farthest one out (it sits on the boundary: the `k - 1`
//! inside make the estimate unbiased for a uniform density, where all `k`
//! are high by `k / (k - 1)`; [`Nearest::iter_inside`]).
//!
//! Photons count only if they arrived from the front of the surface (their
//! travel direction points into it) and lie near its tangent plane: the
//! search is a disc, not a sphere, so photons on the far side of a thin wall
//! or on a perpendicular surface around a corner do not leak into the
//! estimate (the back-side leaks and corner darkening/brightening that users
//! of other photon mappers report).
//!
//! Filters (Jensen, *Realistic Image Synthesis Using Photon Mapping*, §7.1):
//! `cone` weights a photon at distance d by `1 - d / (k r)` and normalises by
//! `1 - 2 / (3k)`; `gaussian` weights by Jensen's
//! `alpha [1 - (1 - exp(-beta d^2 / (2 r^2))) / (1 - exp(-beta))]` with
//! alpha = 0.918, beta = 1.953, normalised here by its exact mean over the
//! disc (0.5311…), so that a uniform photon density is reproduced exactly.

use glam::Vec3;

use super::kdtree::{Nearest, PhotonMap};
use crate::scene::bsdf;
use crate::scene::shape::Interaction;
use crate::scene::{Bsdf, Spectrum};

/// Density-estimation filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Constant weight (the plain estimate).
    Box,
    /// Cone filter with constant `k >= 1`.
    Cone(f32),
    /// Jensen's Gaussian filter.
    Gaussian,
}

impl Filter {
    /// The filter named by `filter` (`none`/`box`, `cone` with `k = 1.1`, `gaussian`), or an error.
    pub fn parse(s: &str) -> Result<Filter, String> {
        match s {
            "none" | "box" => Ok(Filter::Box),
            "cone" => Ok(Filter::Cone(1.1)),
            "gaussian" => Ok(Filter::Gaussian),
            _ => Err(format!(
                "unknown photon filter '{s}'; expected none, cone or gaussian"
            )),
        }
    }
}

const GAUSS_ALPHA: f32 = 0.918;
const GAUSS_BETA: f32 = 1.953;

/// Mean of Jensen's Gaussian weight over the unit disc:
/// `alpha (1 - (1 - (2/beta)(1 - e^(-beta/2))) / (1 - e^(-beta)))`.
fn gaussian_mean() -> f32 {
    let b = GAUSS_BETA;
    GAUSS_ALPHA * (1.0 - (1.0 - (2.0 / b) * (1.0 - (-b / 2.0).exp())) / (1.0 - (-b).exp()))
}

/// Weight of a photon at squared distance `d2` in a disc of squared radius
/// `r2`, already divided by the filter's normalisation.
#[inline]
pub fn filter_weight(f: Filter, d2: f32, r2: f32) -> f32 {
    match f {
        Filter::Box => 1.0,
        Filter::Cone(k) => (1.0 - (d2 / r2).sqrt() / k) / (1.0 - 2.0 / (3.0 * k)),
        Filter::Gaussian => {
            let w = GAUSS_ALPHA
                * (1.0
                    - (1.0 - (-GAUSS_BETA * d2 / (2.0 * r2)).exp()) / (1.0 - (-GAUSS_BETA).exp()));
            w / gaussian_mean()
        }
    }
}

/// Parameters of one map's estimate.
#[derive(Clone, Copy, Debug)]
pub struct EstimateParams {
    /// Photons in the estimate.
    pub k: usize,
    /// Largest search radius (squared).
    pub max_dist2: f32,
    /// Weighting of the photons (Jensen 2001, §7.1).
    pub filter: Filter,
    /// Half-thickness of the search disc, as a fraction of the largest
    /// search radius.
    pub disc: f32,
}

/// The k-nearest search of the disc estimate (the seed's slide 56): the
/// photons of `map` within the largest radius around `x`, in the disc of
/// half-thickness `disc * radius` about the plane of `n` (unit, the side the
/// viewer is on), that arrived from that side, left in `buf`. Returns the
/// estimate's radius squared — the farthest photon kept, or the search limit
/// if fewer than k were found (the estimate then covers the whole disc
/// searched) — or `None` if no photon or a zero radius.
pub fn disc_search(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    params: &EstimateParams,
    buf: &mut Nearest,
) -> Option<f32> {
    let half = params.disc * params.max_dist2.sqrt();
    map.k_nearest_filtered(
        x,
        params.k,
        params.max_dist2,
        |ph| {
            let d = ph.position() - x;
            d.dot(n).abs() <= half && ph.direction().dot(n) < 0.0
        },
        buf,
    );
    if buf.is_empty() {
        return None;
    }
    let r2 = if buf.len() >= params.k {
        buf.max_dist2()
    } else {
        params.max_dist2
    };
    if !(r2 > 0.0) {
        return None;
    }
    Some(r2)
}

/// Reflected radiance at `it` toward `it.wo` from the photons of `map`, with
/// `b` the surface's BSDF (only its non-delta part; delta lobes see no
/// photon). `buf` is a reusable query buffer.
pub fn radiance_estimate(
    map: &PhotonMap,
    it: &Interaction,
    b: &Bsdf,
    params: &EstimateParams,
    buf: &mut Nearest,
) -> Spectrum {
    if map.is_empty() {
        return Vec3::ZERO;
    }
    let x = it.point.p;
    // The side the viewer is on: photons must arrive on that side.
    let n = if it.wo.dot(it.point.n) >= 0.0 {
        it.point.n
    } else {
        -it.point.n
    };
    let Some(r2) = disc_search(map, x, n, params, buf) else {
        return Vec3::ZERO;
    };
    let mut sum = Vec3::ZERO;
    for (i, d2) in buf.iter_inside() {
        let ph = map.photon(i);
        let wi = -ph.direction();
        let cos = it.shading.n.dot(wi).abs();
        if !(cos > 1e-6) {
            continue;
        }
        // f cos(theta_i) over cos: f alone, with the photon passes'
        // geometric test (`bsdf::eval_geometric`: photons arrive on the
        // geometric side they were stored on).
        let f = bsdf::eval_geometric(b, it, wi) / cos;
        sum += f * ph.power() * filter_weight(params.filter, d2, r2);
    }
    sum / (std::f32::consts::PI * r2)
}

/// [`radiance_estimate`] on a Lambertian surface of reflectance `rho`,
/// seen from the side `(n_s, n_g)` (the shading and geometric normals as
/// the BSDF evaluates them: negated where `twosided` shows its back): the
/// same photons count (travelling into the surface, `wi . n_s > 0` and
/// `wi . n_g > 0`, as `bsdf::eval_geometric` of `diffuse` requires), each with the
/// constant `f = rho / pi`, so the sum of their filtered powers is
/// multiplied by `f` once instead of evaluating the BSDF (its frame, its
/// texture) per photon. The result is [`radiance_estimate`]'s to rounding
/// (test `lambertian_estimate_is_the_general_one`); zero if `wo` is not on
/// the `n_s`, `n_g` side.
pub fn lambertian_radiance_estimate(
    map: &PhotonMap,
    it: &Interaction,
    (n_s, n_g): (Vec3, Vec3),
    rho: Spectrum,
    params: &EstimateParams,
    buf: &mut Nearest,
) -> Spectrum {
    if map.is_empty() || !(rho.max_element() > 0.0) {
        return Vec3::ZERO;
    }
    if !(it.wo.dot(n_s) > 0.0 && it.wo.dot(n_g) > 0.0) {
        return Vec3::ZERO;
    }
    let x = it.point.p;
    // The disc of `radiance_estimate`: on the viewer's side of `it.point.n`.
    let n = if it.wo.dot(it.point.n) >= 0.0 {
        it.point.n
    } else {
        -it.point.n
    };
    let Some(r2) = disc_search(map, x, n, params, buf) else {
        return Vec3::ZERO;
    };
    let mut sum = Vec3::ZERO;
    for (i, d2) in buf.iter_inside() {
        let ph = map.photon(i);
        let wi = -ph.direction();
        // `radiance_estimate`'s grazing cut, then `diffuse`'s sides.
        if !(it.shading.n.dot(wi).abs() > 1e-6 && wi.dot(n_s) > 0.0 && wi.dot(n_g) > 0.0) {
            continue;
        }
        sum += ph.power() * filter_weight(params.filter, d2, r2);
    }
    rho * std::f32::consts::FRAC_1_PI * sum / (std::f32::consts::PI * r2)
}

/// A search radius set by the photon density, the rule every map uses
/// (global, caustic and volume): twice the median distance to the `k`-th
/// nearest photon, over up to 512 of the map's photons spread evenly through
/// it; also returns the median. `None` for fewer than `k` photons.
pub fn density_radius(map: &PhotonMap, k: usize) -> Option<(f32, f32)> {
    let n = map.len();
    if n < k.max(2) {
        return None;
    }
    let samples = n.min(512);
    let mut buf = Nearest::new(k);
    let mut d: Vec<f32> = (0..samples)
        .filter_map(|i| {
            let p = map.photon(i * n / samples).position();
            map.k_nearest(p, k, f32::INFINITY, &mut buf);
            let r2 = buf.farthest_dist2();
            (r2 > 0.0 && r2.is_finite()).then(|| r2.sqrt())
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f32::total_cmp);
    let med = d[d.len() / 2];
    Some((2.0 * med, med))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn filters_are_normalised_over_the_disc() {
        // Mean weight over the unit disc by a fine radial midpoint rule in
        // s = d^2 / r^2 (area-uniform): must be 1 to 1e-4.
        for f in [
            Filter::Box,
            Filter::Cone(1.0),
            Filter::Cone(1.1),
            Filter::Gaussian,
        ] {
            let n = 100_000;
            let m: f64 = (0..n)
                .map(|i| filter_weight(f, (i as f32 + 0.5) / n as f32, 1.0) as f64)
                .sum::<f64>()
                / n as f64;
            assert!((m - 1.0).abs() < 1e-4, "{f:?}: mean weight {m}");
        }
    }

    /// The Lambertian estimate against the general one on the same photons:
    /// 400 photons on the plane z = 0 arriving from every direction (above,
    /// below, grazing), read at points with a tilted shading normal, seen
    /// from either side, for `diffuse` and `twosided` `diffuse`, with each
    /// filter. They sum the same photons' powers times `f = rho / pi`, one
    /// per photon and one for all, so they agree to f32 rounding over 400
    /// terms: relative 1e-5 (measured 4.2e-7 at most); a photon admitted by one
    /// and not the other would move the sum by a quarter percent or more.
    #[test]
    fn lambertian_estimate_is_the_general_one() {
        use crate::geometry::{Frame, SurfacePoint};
        use crate::photon::photon::Photon;
        use crate::scene::bsdf::{Diffuse, TwoSided};
        let mut st = 0x5eed_u64;
        let mut rnd = || {
            st = crate::sampling::mix64(st);
            crate::sampling::u64_to_unit_f32(st)
        };
        let photons: Vec<Photon> = (0..400)
            .map(|_| {
                let p = Vec3::new(rnd() - 0.5, rnd() - 0.5, (rnd() - 0.5) * 1e-3);
                let d = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                Photon::new(p, Vec3::new(rnd(), rnd(), rnd()), d)
            })
            .collect();
        let map = PhotonMap::build(photons);
        let rho = Vec3::new(0.7, 0.5, 0.3);
        let diffuse = Bsdf::Diffuse(Diffuse::new(rho));
        let two = Bsdf::TwoSided(TwoSided {
            front: Box::new(diffuse.clone()),
            back: None,
        });
        let mut buf = Nearest::new(64);
        let mut checked = 0;
        for filter in [Filter::Box, Filter::Cone(1.1), Filter::Gaussian] {
            let params = EstimateParams {
                k: 50,
                max_dist2: 0.25,
                filter,
                disc: 0.1,
            };
            for q in 0..40 {
                let x = Vec3::new(0.4 * (rnd() - 0.5), 0.4 * (rnd() - 0.5), 0.0);
                let ns = Vec3::new(0.2 * (rnd() - 0.5), 0.2 * (rnd() - 0.5), 1.0).normalize();
                let below = q % 3 == 0;
                let wo =
                    Vec3::new(rnd() - 0.5, rnd() - 0.5, if below { -1.0 } else { 1.0 }).normalize();
                let it = Interaction {
                    point: SurfacePoint {
                        p: x,
                        p_error: Vec3::ZERO,
                        n: Vec3::Z,
                    },
                    shading: Frame::from_normal(ns),
                    uv: glam::Vec2::ZERO,
                    dp_du: Vec3::X,
                    dp_dv: Vec3::Y,
                    wo,
                    shape: 0,
                    prim: 0,
                    bary: glam::Vec2::ZERO,
                };
                for b in [&diffuse, &two] {
                    let sides = match b {
                        Bsdf::TwoSided(t) => {
                            let (_, it2) = t.resolve(&it).unwrap();
                            (it2.shading.n, it2.point.n)
                        }
                        _ => (it.shading.n, it.point.n),
                    };
                    let general = radiance_estimate(&map, &it, b, &params, &mut buf);
                    let fast =
                        lambertian_radiance_estimate(&map, &it, sides, rho, &params, &mut buf);
                    let scale = general.max_element().max(1e-30);
                    assert!(
                        (general - fast).abs().max_element() <= 1e-5 * scale,
                        "{filter:?} query {q}: general {general} fast {fast}"
                    );
                    if general.max_element() > 0.0 {
                        checked += 1;
                    }
                }
            }
        }
        // Most queries see photons (the back of one-sided `diffuse` not).
        assert!(checked > 150, "only {checked} non-zero estimates");
    }

    /// Means and standard errors of the `m` ratios `est(map, x)` (each an
    /// estimate over its exact value for photons of power 1, written into
    /// the slice; divided here by the stored photons' decoded power) over
    /// `seeds` maps of `n` photons of power 1, uniform in the unit square at z = 0
    /// (`dim = 2`, travelling down) or the unit cube (`dim = 3`), each read
    /// at `queries` points uniform in the central half (the estimates' radii
    /// stay well inside). The errors are those of the per-map means
    /// (estimates of one map overlap and correlate; maps are independent).
    pub(crate) fn uniform_density_ratio(
        dim: usize,
        n: usize,
        (seeds, queries): (u64, usize),
        m: usize,
        mut est: impl FnMut(&PhotonMap, Vec3, &mut [f64]),
    ) -> Vec<(f64, f64)> {
        use crate::photon::photon::Photon;
        let mut means = vec![Vec::new(); m];
        let mut one = vec![0.0f64; m];
        for seed in 0..seeds {
            let mut st = 0x6b62_6961_u64 ^ (seed << 32);
            let mut rnd = || {
                st = crate::sampling::mix64(st);
                crate::sampling::u64_to_unit_f32(st)
            };
            let photons: Vec<Photon> = (0..n)
                .map(|_| {
                    let z = if dim == 3 { rnd() } else { 0.0 };
                    let p = Vec3::new(rnd(), rnd(), z);
                    Photon::new(p, Vec3::ONE, -Vec3::Z)
                })
                .collect();
            let map = PhotonMap::build(photons);
            let mut sum = vec![0.0f64; m];
            for _ in 0..queries {
                let z = if dim == 3 { 0.25 + 0.5 * rnd() } else { 0.0 };
                let x = Vec3::new(0.25 + 0.5 * rnd(), 0.25 + 0.5 * rnd(), z);
                est(&map, x, &mut one);
                for (s, o) in sum.iter_mut().zip(&one) {
                    *s += o;
                }
            }
            // The power the map holds: RGBE decodes 1 as 1 + 1/256.
            let p = map.photon(0).power().x as f64;
            for (c, s) in means.iter_mut().zip(&sum) {
                c.push(s / (queries as f64 * p));
            }
        }
        means
            .iter()
            .map(|c| {
                let mean = c.iter().sum::<f64>() / c.len() as f64;
                let var = c.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (c.len() - 1) as f64;
                (mean, (var / c.len() as f64).sqrt())
            })
            .collect()
    }

    /// The k-nearest estimates against a uniform density, exactly: `n`
    /// photons of power 1 uniform in the unit square have density `n`, so
    /// the irradiance is `n` and the radiance of a white Lambertian surface
    /// `n / pi`. For a Poisson (or, here, binomial) density, `pi r_k^2 n ~
    /// Gamma(k)` (`Beta(k, n - k + 1)` of the unit area), so dividing the sum
    /// of all `k` photons by `pi r_k^2` is high by `k / (k - 1)` (1.143 at
    /// k = 8, 1.020 at k = 50) and with a filter by `1 + w(r_k) / (k - 1)`;
    /// the `k - 1` photons strictly inside give `n` exactly
    /// ([`Nearest::iter_inside`]). Over 160 maps x 100 queries: tolerance 4
    /// standard errors of the per-map means (printed; 0.0013-0.0040
    /// measured); that the box filter's old bias `1 / (k - 1)` exceeds 8 se
    /// is asserted too, so the test can fail on it (and did, before the fix).
    #[test]
    fn k_nearest_estimates_are_unbiased_for_a_uniform_density() {
        use crate::geometry::{Frame, SurfacePoint};
        use crate::photon::precomputed::irradiance_estimate;
        use crate::scene::bsdf::Diffuse;
        let n = 20_000;
        let lambda = n as f64;
        let pi = std::f64::consts::PI;
        let white = Bsdf::Diffuse(Diffuse::new(Vec3::ONE));
        let it = |x: Vec3| Interaction {
            point: SurfacePoint {
                p: x,
                p_error: Vec3::ZERO,
                n: Vec3::Z,
            },
            shading: Frame::from_normal(Vec3::Z),
            uv: glam::Vec2::ZERO,
            dp_du: Vec3::X,
            dp_dv: Vec3::Y,
            wo: Vec3::Z,
            shape: 0,
            prim: 0,
            bary: glam::Vec2::ZERO,
        };
        let mut params = Vec::new();
        for k in [8usize, 50] {
            for filter in [Filter::Box, Filter::Cone(1.1), Filter::Gaussian] {
                params.push(EstimateParams {
                    k,
                    max_dist2: 0.04,
                    filter,
                    disc: 0.1,
                });
            }
        }
        let mut buf = Nearest::new(64);
        let got = uniform_density_ratio(2, n, (160, 100), 3 * params.len(), |map, x, out| {
            let it = it(x);
            for (j, p) in params.iter().enumerate() {
                let l = radiance_estimate(map, &it, &white, p, &mut buf);
                let sides = (Vec3::Z, Vec3::Z);
                let fast = lambertian_radiance_estimate(map, &it, sides, Vec3::ONE, p, &mut buf);
                let e = irradiance_estimate(map, x, Vec3::Z, p, &mut buf);
                out[3 * j] = l.x as f64 * pi / lambda;
                out[3 * j + 1] = fast.x as f64 * pi / lambda;
                out[3 * j + 2] = e.x as f64 / lambda;
            }
        });
        let mut bad = Vec::new();
        for (c, &(m, se)) in got.iter().enumerate() {
            let p = &params[c / 3];
            let name = ["radiance", "lambertian", "irradiance"][c % 3];
            let (k, filter) = (p.k, p.filter);
            println!("k {k} {filter:?} {name}: {m:.5} +- {se:.5}");
            let old = 1.0 / (k - 1) as f64;
            if !((m - 1.0).abs() < 4.0 * se && old > 8.0 * se) {
                bad.push(format!("k {k} {filter:?} {name}: ratio {m} +- {se}"));
            }
        }
        assert!(bad.is_empty(), "{bad:#?}");
    }
}
