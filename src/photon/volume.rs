//! The volume photon map (Jensen and Christensen 1998, *Efficient
//! simulation of light transport in scenes with participating media using
//! photon maps*, SIGGRAPH 98, §4-5): photons stored where they *scatter*
//! inside a medium, in their own [`PhotonMap`] (the same 20-byte photon and
//! kd-tree as the surface maps), read back by the **volume radiance
//! estimate** (their eq. 8):
//!
//! ```text
//! (dL/dx)_in(x, w) = sigma_s(x) L_i(x, w)
//!                  ~ sum_p f(x, w'_p, w) dPhi_p / ((4/3) pi r^3)
//! ```
//!
//! over the `k` photons nearest to `x` in a *sphere* (not a disc: a medium
//! has no tangent plane), `r` the distance to the farthest of them, `f` the
//! phase function, `w'_p` the direction the photon came from (the reverse of
//! its stored travel direction) and `w` the direction toward the viewer.
//! Because photons are stored at scattering events, their density already
//! carries the scattering coefficient: the estimate is the in-scattered
//! radiance *per unit length*, `sigma_s L_i`, which the ray march of
//! [`crate::integrators::photonmapper`] multiplies by the transmittance and
//! the step length. (Jensen and Christensen divide by `sigma_s` to get
//! `L_i` and multiply by it again in the march; the two cancel.)
//!
//! # What is stored
//!
//! Single scattering — light that reaches a scattering point straight from
//! an emitter, unoccluded and not through glass — is computed exactly during
//! rendering by next-event estimation with transmittance, so (as in the
//! paper, §5.1) the first scattering event of a photon that left the light
//! and met nothing else on its way is *not* stored: the map holds multiple
//! scattering and volume caustics (light that passed through glass or off a
//! mirror first), and nothing is counted twice.
//!
//! # Bias and variance of the estimate
//!
//! For a locally uniform density `rho` (power per unit volume) of photons of
//! equal power, `N rho V(r_k)` is Gamma(k, 1)-distributed (`r_k` the k-th
//! neighbour distance of a Poisson process), so with `k` photons in the
//! numerator the estimate's mean is `rho k / (k - 1)` and its relative
//! standard deviation `1 / sqrt(k - 2)` (to first order); the tests check
//! both. Jensen's estimate keeps `k` in the numerator, as the surface
//! estimate here does, and so do we: the `k / (k - 1)` bias (1% at k = 100)
//! is far below the blur bias of any useful radius.

use glam::Vec3;

use super::kdtree::{Nearest, PhotonMap};
use crate::media::Phase;
use crate::scene::Spectrum;

/// Parameters of the volume estimate.
#[derive(Clone, Copy, Debug)]
pub struct VolumeParams {
    /// Photons in the estimate.
    pub k: usize,
    /// Largest search radius, squared.
    pub max_dist2: f32,
}

/// User flag bit of a volume photon stored at its first interaction, having
/// come straight from an emitter (single scattering, which camera rays
/// compute by next-event estimation and so skip in the estimate).
pub const FLAG_DIRECT: u16 = 1 << 2;

/// Which photons of the volume map an estimate counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scattering {
    /// All of them (single scattering included): where no next-event
    /// estimate covers single scattering (gather rays).
    All,
    /// Multiple scattering and volume caustics only: photons without
    /// [`FLAG_DIRECT`] (camera rays, which add single scattering by
    /// next-event estimation).
    Indirect,
}

/// Pack traced volume photons (powers already divided by the number
/// emitted) into a map, marking single-scattering ones with
/// [`FLAG_DIRECT`].
pub fn build_map(raw: &[super::trace::RawPhoton]) -> PhotonMap {
    PhotonMap::build(
        raw.iter()
            .map(|p| {
                let mut ph = super::photon::Photon::new(p.position, p.power, p.direction);
                if p.bounce == 1 {
                    ph.set_flags(FLAG_DIRECT);
                }
                ph
            })
            .collect(),
    )
}

/// The volume radiance estimate at `x` toward the viewer direction `wo`
/// (unit, pointing *away* from `x` toward the viewer): `sum f dPhi /
/// ((4/3) pi r^3)`, the in-scattered radiance per unit length
/// `sigma_s L_i(x, wo)` (see the module docs), with `f = phase.eval(wo,
/// wi)` for the photon's arrival direction `wi` (toward where it came from;
/// the media module's convention). `r` is the distance to the farthest of
/// the `k` photons counted, or the search radius if fewer were found; the
/// farthest photon sets `r` and is left out of the sum (unbiased for a
/// uniform density, [`Nearest::iter_inside`]). Zero without photons.
pub fn volume_estimate(
    map: &PhotonMap,
    x: Vec3,
    wo: Vec3,
    phase: &Phase,
    which: Scattering,
    params: &VolumeParams,
    buf: &mut Nearest,
) -> Spectrum {
    if map.is_empty() || params.k == 0 {
        return Vec3::ZERO;
    }
    match which {
        Scattering::All => map.k_nearest(x, params.k, params.max_dist2, buf),
        Scattering::Indirect => map.k_nearest_filtered(
            x,
            params.k,
            params.max_dist2,
            |ph| ph.flags() & FLAG_DIRECT == 0,
            buf,
        ),
    }
    if buf.is_empty() {
        return Vec3::ZERO;
    }
    let r2 = buf.max_dist2();
    if !(r2 > 0.0 && r2.is_finite()) {
        return Vec3::ZERO;
    }
    // f64 for the sum: k can be hundreds and the powers differ by orders of
    // magnitude between single photons of a caustic and of diffuse light.
    let mut sum = [0.0f64; 3];
    for (i, _) in buf.iter_inside() {
        let ph = map.photon(i);
        let f = phase.eval(wo, -ph.direction());
        if !(f > 0.0) {
            continue;
        }
        let p = ph.power() * f;
        sum[0] += p.x as f64;
        sum[1] += p.y as f64;
        sum[2] += p.z as f64;
    }
    let vol = (4.0 / 3.0) * std::f64::consts::PI * (r2 as f64).powf(1.5);
    Vec3::new(
        (sum[0] / vol) as f32,
        (sum[1] / vol) as f32,
        (sum[2] / vol) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::photon::Photon;

    const ISO: Phase = Phase::Isotropic;

    /// A small deterministic generator (SplitMix64) for the tests' photon
    /// clouds.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 40) as f32 / (1u64 << 24) as f32
        }
        fn v3(&mut self) -> Vec3 {
            Vec3::new(self.next(), self.next(), self.next())
        }
        fn dir(&mut self) -> Vec3 {
            let z = 1.0 - 2.0 * self.next();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * std::f32::consts::PI * self.next();
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        }
    }

    /// `n` photons of total power `total` (white) uniform in the unit cube,
    /// travelling in uniformly random directions.
    fn uniform_cube(n: usize, total: f32, seed: u64) -> PhotonMap {
        let mut rng = Rng(seed);
        let p = Vec3::splat(total / n as f32);
        PhotonMap::build(
            (0..n)
                .map(|_| Photon::new(rng.v3(), p, rng.dir()))
                .collect(),
        )
    }

    /// Photons of total power Phi uniform in the unit cube (density rho =
    /// Phi per unit volume), isotropic phase: the estimate's exact mean is
    /// `rho / (4 pi) * k / (k - 1)` and its relative standard deviation
    /// `k / ((k - 1) sqrt(k - 2))` (module docs; Poisson approximation of the
    /// fixed-N cloud, exact to O(k/N)). 200 query points on a 0.1-spaced grid
    /// away from the faces are farther apart than twice the radius (about
    /// 0.036 at k = 100, N = 500k), so their estimates are independent: the
    /// mean of 216 is within 4 standard errors (4 * 1.02% / sqrt(216) =
    /// 0.28%) of the exact mean, and their spread within 15% of the exact
    /// standard deviation (the sample standard deviation of 216 values has
    /// a relative standard error of about 1/sqrt(2 * 215) = 4.8%, plus the
    /// first-order approximation): a wrong volume (pi r^2, 4 pi r^3) or a
    /// missing phase factor is off by far more.
    #[test]
    fn uniform_cloud_isotropic_matches_the_analytic_in_scattering() {
        let n = 500_000;
        let phi = 3.0f32;
        let k = 100;
        let map = uniform_cube(n, phi, 7);
        let params = VolumeParams {
            k,
            max_dist2: f32::INFINITY,
        };
        let mut buf = Nearest::new(k);
        let mut v = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                for l in 0..6 {
                    let x = Vec3::new(
                        0.25 + 0.1 * i as f32,
                        0.25 + 0.1 * j as f32,
                        0.25 + 0.1 * l as f32,
                    );
                    let e =
                        volume_estimate(&map, x, Vec3::Z, &ISO, Scattering::All, &params, &mut buf);
                    assert!((e.x - e.y).abs() < 1e-6 * e.x && (e.x - e.z).abs() < 1e-6 * e.x);
                    v.push(e.x as f64);
                }
            }
        }
        let kf = k as f64;
        // The power as stored (RGBE rounds every photon's equal power the
        // same way, up to 0.4%: the exact value is of the stored power).
        let stored = map.photon(0).power().x as f64 * n as f64;
        assert!((stored / phi as f64 - 1.0).abs() < 4e-3);
        let exact = stored / (4.0 * std::f64::consts::PI) * kf / (kf - 1.0);
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        let sd_exact = exact / (kf - 2.0).sqrt();
        let se = sd_exact / (v.len() as f64).sqrt();
        assert!(
            (m - exact).abs() < 4.0 * se,
            "mean {m} vs exact {exact} (4 se = {})",
            4.0 * se
        );
        assert!(
            (sd / sd_exact - 1.0).abs() < 0.15,
            "spread {sd} vs {sd_exact}"
        );
    }

    /// All photons travel along +x; with Henyey-Greenstein g = 0.6 the
    /// estimate toward the viewer direction w is rho HG(g, -x, w) k/(k-1):
    /// forward (w = +x: light continuing) and backward (w = -x) differ by
    /// the phase function's ratio ((1+g)/(1-g))^3 = 64, to the photon
    /// directions' quantisation (0.8 degrees: under 1% in HG at g = 0.6).
    #[test]
    fn phase_function_weights_by_the_photon_direction() {
        let n = 200_000;
        let mut rng = Rng(11);
        let map = PhotonMap::build(
            (0..n)
                .map(|_| Photon::new(rng.v3(), Vec3::splat(1.0 / n as f32), Vec3::X))
                .collect(),
        );
        let k = 50;
        let params = VolumeParams {
            k,
            max_dist2: f32::INFINITY,
        };
        let mut buf = Nearest::new(k);
        let g = 0.6f32;
        let hg = Phase::hg(g as f64).unwrap();
        let x = Vec3::splat(0.5);
        let fwd = volume_estimate(&map, x, Vec3::X, &hg, Scattering::All, &params, &mut buf).x;
        let back = volume_estimate(&map, x, -Vec3::X, &hg, Scattering::All, &params, &mut buf).x;
        let ratio = fwd / back;
        let exact = ((1.0 + g) / (1.0 - g)).powi(3);
        assert!(
            (ratio / exact - 1.0).abs() < 0.02,
            "ratio {ratio} vs {exact}"
        );
        // And the forward value itself, against the isotropic estimate of
        // the same photons times HG / (1/4pi).
        let iso = volume_estimate(&map, x, Vec3::X, &ISO, Scattering::All, &params, &mut buf).x;
        let want = iso * hg.eval(Vec3::X, -Vec3::X) * 4.0 * std::f32::consts::PI;
        assert!((fwd / want - 1.0).abs() < 0.02, "{fwd} vs {want}");
    }

    /// Consistency: with k growing as sqrt(N) (the radius shrinking as
    /// N^(-1/6)), the mean squared error of the estimate of a curved density
    /// (rho(x) = 1 + 4 (x - 1/2)^2, integrated power 4/3) against its exact
    /// value falls with every tenfold increase in photons (by a factor of at
    /// least 1.5 each: the MSE of this schedule falls about as N^(-1/3),
    /// a factor 2.15 per decade).
    #[test]
    fn error_falls_with_photon_count() {
        let rho = |p: Vec3| 1.0 + 4.0 * (p.x - 0.5) * (p.x - 0.5);
        let mut last = f64::INFINITY;
        for (n, seed) in [(10_000usize, 1u64), (100_000, 2), (1_000_000, 3)] {
            // Rejection sampling of rho (max 2) in the unit cube; each
            // photon carries total / n with total = int rho = 4/3.
            let mut rng = Rng(seed);
            let mut ph = Vec::with_capacity(n);
            while ph.len() < n {
                let p = rng.v3();
                if 2.0 * rng.next() < rho(p) {
                    ph.push(Photon::new(
                        p,
                        Vec3::splat((4.0 / 3.0) / n as f32),
                        rng.dir(),
                    ));
                }
            }
            let map = PhotonMap::build(ph);
            let k = ((n as f64).sqrt() * 0.5) as usize;
            let params = VolumeParams {
                k,
                max_dist2: f32::INFINITY,
            };
            let mut buf = Nearest::new(k);
            let mut mse = 0.0f64;
            let mut m = 0;
            for i in 0..9 {
                for j in 0..3 {
                    let x = Vec3::new(0.1 + 0.1 * i as f32, 0.3 + 0.2 * j as f32, 0.5);
                    let e =
                        volume_estimate(&map, x, Vec3::Z, &ISO, Scattering::All, &params, &mut buf)
                            .x as f64
                            * 4.0
                            * std::f64::consts::PI;
                    let d = e - rho(x) as f64;
                    mse += d * d;
                    m += 1;
                }
            }
            mse /= m as f64;
            assert!(mse * 1.5 < last, "N = {n}: mse {mse} after {last}");
            last = mse;
        }
    }

    /// Single-scattering photons (bounce 1) are flagged by [`build_map`] and
    /// skipped by the `Indirect` estimate: with every other photon direct,
    /// the indirect estimate is half the full one (to the two estimates'
    /// independent k-NN noise: at k = 200, 1/sqrt(198) = 7% each, so the
    /// mean of the ratio over 27 separated points is within 3%).
    #[test]
    fn indirect_estimate_skips_single_scattering() {
        let n = 400_000;
        let mut rng = Rng(5);
        let raw: Vec<super::super::trace::RawPhoton> = (0..n)
            .map(|i| super::super::trace::RawPhoton {
                position: rng.v3(),
                power: Vec3::splat(1.0 / n as f32),
                direction: rng.dir(),
                bounce: 1 + (i % 2) as u32,
                normal: Vec3::ZERO,
            })
            .collect();
        let map = build_map(&raw);
        assert_eq!(
            map.photons()
                .iter()
                .filter(|p| p.flags() & FLAG_DIRECT != 0)
                .count(),
            n / 2
        );
        let params = VolumeParams {
            k: 200,
            max_dist2: f32::INFINITY,
        };
        let mut buf = Nearest::new(200);
        let mut r = 0.0;
        for i in 0..27 {
            let x = Vec3::new(
                0.3 + 0.2 * (i % 3) as f32,
                0.3 + 0.2 * ((i / 3) % 3) as f32,
                0.3 + 0.2 * (i / 9) as f32,
            );
            let all = volume_estimate(&map, x, Vec3::Z, &ISO, Scattering::All, &params, &mut buf);
            let ind = volume_estimate(
                &map,
                x,
                Vec3::Z,
                &ISO,
                Scattering::Indirect,
                &params,
                &mut buf,
            );
            r += (ind.x / all.x) as f64 / 27.0;
        }
        assert!((r - 0.5).abs() < 0.015, "ratio {r}");
    }

    #[test]
    fn empty_map_and_zero_k_give_zero() {
        let map = PhotonMap::build(Vec::new());
        let mut buf = Nearest::new(4);
        let p = VolumeParams {
            k: 4,
            max_dist2: 1.0,
        };
        assert_eq!(
            volume_estimate(
                &map,
                Vec3::ZERO,
                Vec3::Z,
                &ISO,
                Scattering::All,
                &p,
                &mut buf
            ),
            Vec3::ZERO
        );
        let map = uniform_cube(100, 1.0, 3);
        let p = VolumeParams {
            k: 0,
            max_dist2: 1.0,
        };
        assert_eq!(
            volume_estimate(
                &map,
                Vec3::splat(0.5),
                Vec3::Z,
                &ISO,
                Scattering::All,
                &p,
                &mut buf
            ),
            Vec3::ZERO
        );
    }

    /// The volume estimate against a uniform density, exactly: `n` photons
    /// of power 1 uniform in the unit cube with the isotropic phase function
    /// give `n / (4 pi)`. `(4/3) pi r_k^3 n ~ Gamma(k)` as on a surface, so
    /// summing all `k` photons is high by `k / (k - 1)`; the `k - 1` inside
    /// are exact. Over 160 maps x 100 queries, tolerance 4 standard errors
    /// of the per-map means (printed); the old bias must exceed 8 se.
    #[test]
    fn volume_estimate_is_unbiased_for_a_uniform_density() {
        use crate::photon::estimate::tests::uniform_density_ratio;
        let n = 20_000;
        let ks = [8usize, 50];
        let mut buf = Nearest::new(64);
        let got = uniform_density_ratio(3, n, (160, 100), ks.len(), |map, x, out| {
            for (o, &k) in out.iter_mut().zip(&ks) {
                let params = VolumeParams { k, max_dist2: 0.04 };
                let e = volume_estimate(map, x, Vec3::Z, &ISO, Scattering::All, &params, &mut buf);
                *o = e.x as f64 * 4.0 * std::f64::consts::PI / n as f64;
            }
        });
        for (&k, &(m, se)) in ks.iter().zip(&got) {
            println!("k {k} volume: {m:.5} +- {se:.5}");
            assert!((m - 1.0).abs() < 4.0 * se, "k {k}: ratio {m} +- {se}");
            let old = 1.0 / (k - 1) as f64;
            assert!(
                old > 8.0 * se,
                "k {k}: se {se} cannot see the old bias {old}"
            );
        }
    }
}
