//! Sampling one irradiance record: stratified cosine-weighted hemisphere
//! sampling (the seed, slide 38) with the harmonic mean distance of Ward,
//! Rubinstein and Clear (1988) and the rotational and translational
//! gradients of Ward and Heckbert (1992), all from the same `T x P` strata.

use glam::Vec3;

use crate::geometry::Frame;

/// What one hemisphere of samples yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemisphereSample {
    /// Irradiance `E ~ pi/(T P) sum L(theta_t, phi_p)` (the seed, slide 38).
    pub irradiance: Vec3,
    /// `N / sum 1/d_j` over the sample rays (misses count as infinitely far
    /// and add nothing to the sum); infinite if every ray missed.
    pub harmonic_mean_distance: f32,
    /// Translational gradient `dE/dx` per colour channel (Ward and Heckbert
    /// 1992, eq. 9), in world space, tangent to the surface.
    pub translational: [Vec3; 3],
    /// Rotational gradient per channel (Ward and Heckbert 1992, eq. 6): the
    /// change of `E` when the normal turns about an axis is
    /// `axis . rotational`.
    pub rotational: [Vec3; 3],
}

/// Strata `(T, P)` for about `rays` sample rays, with `P ~ pi T` so that the
/// strata are roughly square in solid angle (Ward and Heckbert 1992).
pub fn strata_for(rays: u32) -> (u32, u32) {
    let t = ((rays as f64 / std::f64::consts::PI).sqrt().round() as u32).max(1);
    let p = ((rays as f64 / t as f64).round() as u32).max(1);
    (t, p)
}

/// Sample the hemisphere about `frame.n` with `t_strata x p_strata` strata:
/// `theta_t = asin(sqrt((t + xi)/T))`, `phi_p = 2 pi (p + psi)/P`, one ray per
/// stratum, jitter `(xi, psi)` from `jitter(index)`. `incident(dir)` returns
/// the radiance arriving from `dir` and the distance to what the ray hit
/// (`f32::INFINITY` for a miss).
pub fn sample_hemisphere(
    frame: &Frame,
    t_strata: u32,
    p_strata: u32,
    jitter: impl FnMut(u32) -> (f32, f32),
    incident: impl FnMut(u32, Vec3) -> (Vec3, f32),
) -> HemisphereSample {
    sample_hemisphere_refined(frame, t_strata, p_strata, None, jitter, incident).0
}

/// A second round of rays on a record's noisiest strata (Ward and
/// Heckbert 1992, section 3's adaptive subdivision; Jensen 2001, 11.2):
/// where the first round's estimated relative standard error of the
/// irradiance (luminance) exceeds `target`, up to `max_extra` more rays go
/// to the strata with the largest estimated variance, `per_stratum` each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refine {
    /// Relative standard error of `E` below which no ray is added.
    pub target: f32,
    /// Most rays added to one record.
    pub max_extra: u32,
    /// Rays a refined stratum gets each time it is picked (at least 1).
    pub per_stratum: u32,
}

/// What [`sample_hemisphere_refined`]'s second round did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Refined {
    /// The first round's estimated relative standard error of `E`
    /// (luminance; 0 where `E` is 0).
    pub rel_se: f32,
    /// The same after the second round (its prediction from the first
    /// round's stratum variances: `rel_se` where nothing was added).
    pub rel_se_after: f32,
    /// Rays added.
    pub extra_rays: u32,
}

/// Luminance (Mitsuba 3's Rec. 709 weights: `scene::texture::luminance`).
fn lum(c: Vec3) -> f64 {
    crate::scene::texture::luminance(c) as f64
}

/// The half of the strata stratum `(j, k)` belongs to: a checkerboard in
/// `(theta, phi)`, so that its neighbours in both directions are in the
/// other half (but across the `phi` seam where `P` is odd).
fn half_of(j: usize, k: usize) -> usize {
    (j + k) % 2
}

/// Per stratum, an estimate of the variance of its one sample (luminance)
/// from its neighbours in `theta` and `phi` that lie in the **other** half
/// ([`half_of`]) alone: their sample variance (0 with fewer than two).
/// It counts the change of the mean across strata as variance (it is large
/// at an edge of the incident radiance and where the rays' own radiance is
/// noisy), and it does not look at the stratum's own ray, nor at any ray of
/// its own half.
fn other_half_variances(l: &[Vec3], tn: usize, pn: usize) -> Vec<f64> {
    let mut v = vec![0.0f64; tn * pn];
    for j in 0..tn {
        for k in 0..pn {
            let mut vals = [0.0f64; 4];
            let mut m = 0;
            let mut add = |jj: usize, kk: usize| {
                if half_of(jj, kk) != half_of(j, k) {
                    vals[m] = lum(l[jj * pn + kk]);
                    m += 1;
                }
            };
            if pn > 2 {
                add(j, (k + 1) % pn);
                add(j, (k + pn - 1) % pn);
            } else if pn == 2 {
                add(j, 1 - k);
            }
            if j > 0 {
                add(j - 1, k);
            }
            if j + 1 < tn {
                add(j + 1, k);
            }
            if m > 1 {
                let mean = vals[..m].iter().sum::<f64>() / m as f64;
                let ss: f64 = vals[..m].iter().map(|x| (x - mean) * (x - mean)).sum();
                v[j * pn + k] = ss / (m - 1) as f64;
            }
        }
    }
    v
}

/// [`sample_hemisphere`] with an optional second round ([`Refine`]).
/// The strata split into two halves ([`half_of`]); each half's second
/// round is chosen from the **other** half's first-round rays alone: a
/// stratum's variance `sigma_i^2` is estimated from its neighbours in the
/// other half ([`other_half_variances`]), the half's share of the
/// estimate's relative variance is `sum_i sigma_i^2 / (N mean_o)^2`
/// (`mean_o` the other half's mean radiance), and while that exceeds the
/// half's share of `target^2` the stratum of largest `sigma_i^2 / n_i` gets
/// `per_stratum` new rays (jitter and radiance indices from `N` on), within
/// the half's share of `max_extra`. A stratum's value is then the mean of
/// all its `n_i` rays, the first included. Unbiased: whether, and how
/// often, a stratum is refined depends only on rays of the other half,
/// which are independent of its own rays, so given them its mean's
/// expectation is the stratum's mean (the choice of Ward and Heckbert
/// 1992 from a stratum's own ray would bias it: the ray that looks an
/// outlier is the one replaced). The harmonic mean distance is the first
/// round's; the gradients use the refined stratum values. `refine` `None`
/// (or a first round already below the target) returns
/// [`sample_hemisphere`]'s result bit for bit.
pub fn sample_hemisphere_refined(
    frame: &Frame,
    t_strata: u32,
    p_strata: u32,
    refine: Option<Refine>,
    mut jitter: impl FnMut(u32) -> (f32, f32),
    mut incident: impl FnMut(u32, Vec3) -> (Vec3, f32),
) -> (HemisphereSample, Refined) {
    let (tn, pn) = (t_strata.max(1) as usize, p_strata.max(1) as usize);
    let mut l = vec![Vec3::ZERO; tn * pn];
    let mut r = vec![f32::INFINITY; tn * pn];
    let mut sum = glam::DVec3::ZERO;
    let mut inv_d = 0.0f64;
    let two_pi = std::f32::consts::TAU;
    let dir_in = |j: usize, k: usize, (xi, psi): (f32, f32)| {
        let sin2 = ((j as f32 + xi) / tn as f32).min(1.0);
        let (sin_t, cos_t) = (sin2.sqrt(), (1.0 - sin2).max(0.0).sqrt());
        let phi = two_pi * (k as f32 + psi) / pn as f32;
        let local = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
        frame.to_world(local).normalize()
    };
    for j in 0..tn {
        for k in 0..pn {
            let idx = (j * pn + k) as u32;
            let dir = dir_in(j, k, jitter(idx));
            let (li, d) = incident(idx, dir);
            let li = if li.is_finite() { li } else { Vec3::ZERO };
            l[j * pn + k] = li;
            r[j * pn + k] = if d > 0.0 { d } else { f32::INFINITY };
            sum += li.as_dvec3();
            if d > 0.0 && d.is_finite() {
                inv_d += 1.0 / d as f64;
            }
        }
    }
    let n = (tn * pn) as f64;
    let mut refined = Refined::default();
    if let Some(rf) = refine {
        let sigma2 = other_half_variances(&l, tn, pn);
        let half = |s: usize| half_of(s / pn, s % pn);
        let (mut hsum, mut hn) = ([0.0f64; 2], [0u32; 2]);
        for (s, v) in l.iter().enumerate() {
            hsum[half(s)] += lum(*v);
            hn[half(s)] += 1;
        }
        // Relative variance of E from a sum of stratum variances:
        // (pi/N)^2 sum sigma_i^2 / (pi mean)^2.
        let rel_var = |total: f64, mean: f64| {
            if mean > 0.0 {
                total / (n * n * mean * mean)
            } else {
                0.0
            }
        };
        let mean_all = lum((sum / n).as_vec3());
        let total: f64 = sigma2.iter().sum();
        refined.rel_se = rel_var(total, mean_all).sqrt() as f32;
        let per = rf.per_stratum.max(1);
        let target2 = (rf.target as f64).powi(2);
        // Per stratum: the sum and count of its rays (the first included).
        let mut acc: Vec<(glam::DVec3, u32)> = l.iter().map(|v| (v.as_dvec3(), 1)).collect();
        let mut left_all = 0.0;
        let mut next = (tn * pn) as u32;
        for h in 0..2 {
            let o = 1 - h;
            if hn[h] == 0 || hn[o] == 0 {
                left_all += (0..tn * pn)
                    .filter(|&s| half(s) == h)
                    .map(|s| sigma2[s])
                    .sum::<f64>();
                continue;
            }
            let mean_o = hsum[o] / hn[o] as f64;
            let share = hn[h] as f64 / n;
            let budget = (rf.max_extra as f64 * share) as u32;
            let mut left: f64 = (0..tn * pn)
                .filter(|&s| half(s) == h)
                .map(|s| sigma2[s])
                .sum();
            let mut heap: std::collections::BinaryHeap<(u64, std::cmp::Reverse<u32>)> = (0..tn
                * pn)
                .filter(|&s| half(s) == h && sigma2[s] > 0.0)
                // Non-negative f64s order as their bits; ties by index, so
                // the order is deterministic.
                .map(|s| (sigma2[s].to_bits(), std::cmp::Reverse(s as u32)))
                .collect();
            let mut extra = 0u32;
            while rel_var(left, mean_o) > target2 * share && extra + per <= budget {
                let Some((_, std::cmp::Reverse(si))) = heap.pop() else {
                    break;
                };
                let s = si as usize;
                let (j, k) = (s / pn, s % pn);
                for _ in 0..per {
                    let dir = dir_in(j, k, jitter(next));
                    let (li, _) = incident(next, dir);
                    next += 1;
                    if li.is_finite() {
                        acc[s].0 += li.as_dvec3();
                    }
                }
                let before = sigma2[s] / acc[s].1 as f64;
                acc[s].1 += per;
                let now = sigma2[s] / acc[s].1 as f64;
                extra += per;
                left -= before - now;
                heap.push((now.to_bits(), std::cmp::Reverse(si)));
            }
            refined.extra_rays += extra;
            left_all += left.max(0.0);
        }
        refined.rel_se_after = rel_var(left_all, mean_all).sqrt() as f32;
        if refined.extra_rays > 0 {
            for (v, (a, c)) in l.iter_mut().zip(&acc) {
                if *c > 1 {
                    *v = (*a / *c as f64).as_vec3();
                }
            }
            sum = l.iter().map(|v| v.as_dvec3()).sum();
        } else {
            refined.rel_se_after = refined.rel_se;
        }
    }
    let irradiance = (sum * (std::f64::consts::PI / n)).as_vec3();
    let harmonic_mean_distance = if inv_d > 0.0 {
        (n / inv_d) as f32
    } else {
        f32::INFINITY
    };

    // Ward and Heckbert (1992): gradients from differences of neighbouring
    // strata. `u_k` points along the centre of azimuth stratum k, `v_k-`
    // along the boundary between strata k-1 and k turned by pi/2.
    let inv_min = |a: f32, b: f32| {
        let m = a.min(b);
        if m.is_finite() && m > 0.0 {
            1.0 / m
        } else {
            0.0
        }
    };
    let mut trans = [Vec3::ZERO; 3];
    let mut rot = [Vec3::ZERO; 3];
    for k in 0..pn {
        let km = (k + pn - 1) % pn;
        let phi_c = two_pi * (k as f32 + 0.5) / pn as f32;
        let phi_b = two_pi * k as f32 / pn as f32;
        let u_k = frame.s * phi_c.cos() + frame.t * phi_c.sin();
        let v_c = -frame.s * phi_c.sin() + frame.t * phi_c.cos();
        let v_b = -frame.s * phi_b.sin() + frame.t * phi_b.cos();
        let mut polar = Vec3::ZERO; // theta differences within column k
        let mut azim = Vec3::ZERO; // phi differences across the boundary
        let mut tan_sum = Vec3::ZERO;
        for j in 0..tn {
            let s_lo = (j as f32 / tn as f32).sqrt();
            let s_hi = ((j + 1) as f32 / tn as f32).sqrt();
            let here = l[j * pn + k];
            if j > 0 {
                let cos2_lo = 1.0 - j as f32 / tn as f32;
                let below = l[(j - 1) * pn + k];
                polar +=
                    (here - below) * (s_lo * cos2_lo * inv_min(r[j * pn + k], r[(j - 1) * pn + k]));
            }
            azim +=
                (here - l[j * pn + km]) * ((s_hi - s_lo) * inv_min(r[j * pn + k], r[j * pn + km]));
            // Turning the normal about v = n x u_k by delta raises cos theta
            // of a direction at azimuth u_k by delta sin theta, so each
            // sample adds L tan theta (Ward and Heckbert write -tan theta
            // with v = u_k x n). tan theta at the stratum's centre stays
            // bounded (the last stratum's is sqrt(2T - 1)).
            let c = (j as f32 + 0.5) / tn as f32;
            tan_sum += here * (c / (1.0 - c)).sqrt();
        }
        let scale_polar = two_pi / pn as f32;
        for c in 0..3 {
            trans[c] += u_k * (polar[c] * scale_polar) + v_b * azim[c];
            rot[c] += v_c * tan_sum[c];
        }
    }
    let rot_scale = std::f32::consts::PI / (tn * pn) as f32;
    for g in &mut rot {
        *g *= rot_scale;
    }
    (
        HemisphereSample {
            irradiance,
            harmonic_mean_distance,
            translational: trans,
            rotational: rot,
        },
        refined,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Irradiance at `x` with normal `n` from a uniformly emitting
    /// (radiance 1) convex polygon wholly above the point's horizon, by
    /// Lambert's formula: `E = 1/2 sum_i beta_i (n . gamma_i)`, with `beta_i`
    /// the angle edge i subtends and `gamma_i` the unit normal of the plane
    /// through `x` and the edge.
    fn polygon_irradiance(x: glam::DVec3, n: glam::DVec3, poly: &[glam::DVec3]) -> f64 {
        let mut e = 0.0;
        for i in 0..poly.len() {
            let a = (poly[i] - x).normalize();
            let b = (poly[(i + 1) % poly.len()] - x).normalize();
            let beta = a.dot(b).clamp(-1.0, 1.0).acos();
            let g = a.cross(b).normalize();
            e += beta * n.dot(g);
        }
        0.5 * e.abs()
    }

    /// Radiance 1 and distance along `d` from `x` to the square
    /// `[0,1]x[0,1]` at height `h` (z up), else (0, inf).
    fn square(x: Vec3, d: Vec3, h: f32) -> (Vec3, f32) {
        if d.z <= 0.0 {
            return (Vec3::ZERO, f32::INFINITY);
        }
        let t = (h - x.z) / d.z;
        let p = x + d * t;
        if (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y) {
            (Vec3::ONE, t)
        } else {
            (Vec3::ZERO, f32::INFINITY)
        }
    }

    fn poly(h: f64) -> Vec<glam::DVec3> {
        use glam::DVec3;
        vec![
            DVec3::new(0.0, 0.0, h),
            DVec3::new(1.0, 0.0, h),
            DVec3::new(1.0, 1.0, h),
            DVec3::new(0.0, 1.0, h),
        ]
    }

    fn jitter_hash(i: u32) -> (f32, f32) {
        let h = crate::sampling::mix64(i as u64 ^ 0x9e37_79b9);
        (
            crate::sampling::u64_to_unit_f32(h),
            crate::sampling::u64_to_unit_f32(crate::sampling::mix64(h)),
        )
    }

    /// Keyed jitter for record `rec` (a different hemisphere per record).
    fn jitter_keyed(rec: u32) -> impl FnMut(u32) -> (f32, f32) {
        move |i| {
            let u = crate::sampling::Sampler::new(0x5eed, rec as u64, i as u64).next_2d();
            (u.x, u.y)
        }
    }

    /// Mean signed relative error, RMS relative error and mean rays added
    /// over `records` independent records (record `rec`: jitter and
    /// radiance keyed by `rec`) of irradiance `exact` with 6 x 19 strata,
    /// radiance `incident(rec, index, dir)`, second round `refine`.
    fn records_error(
        exact: f64,
        refine: Option<Refine>,
        records: u32,
        mut incident: impl FnMut(u32, u32, Vec3) -> (Vec3, f32),
    ) -> (f64, f64, f64) {
        let f = Frame::from_normal(Vec3::Z);
        let (mut s, mut s2, mut extra) = (0.0, 0.0, 0.0);
        for rec in 0..records {
            let (h, r) = sample_hemisphere_refined(&f, 6, 19, refine, jitter_keyed(rec), |i, d| {
                incident(rec, i, d)
            });
            let e = (h.irradiance.x as f64 - exact) / exact;
            s += e;
            s2 += e * e;
            extra += r.extra_rays as f64;
        }
        let m = records as f64;
        (s / m, (s2 / m).sqrt(), extra / m)
    }

    fn refine(target: f32) -> Refine {
        Refine {
            target,
            max_extra: 114,
            per_stratum: 4,
        }
    }

    /// The second round on an analytic case: a unit square emitter beside
    /// the point (Lambert's formula gives `E`), so that a few strata hold
    /// its edge. 4000 records of 114 rays each, up to 114 more. Unbiased:
    /// at each target the mean relative error is within 4 of its standard
    /// errors of 0 (4 sigma: a false alarm once in ~16,000 runs; measured
    /// 0.0007-0.0012, at most 1.3 standard errors; choosing from a
    /// stratum's own ray, this branch's first design, measured +0.0047 to
    /// +0.0054 with 2000 records, 6 standard errors). It lowers the error:
    /// the RMS error at target 0.04 is below 0.8x one round's (measured
    /// 0.120 to 0.057, 0.48x, 112 rays added of 114); and a target above
    /// every record's error is one round bit for bit.
    #[test]
    fn second_round_is_unbiased_at_an_edge() {
        let x = Vec3::new(1.3, 0.4, 0.0);
        let exact = polygon_irradiance(x.as_dvec3(), glam::DVec3::Z, &poly(1.0));
        let m = 4000;
        let sq = |_: u32, _: u32, d: Vec3| square(x, d, 1.0);
        let (mean0, rms0, _) = records_error(exact, None, m, sq);
        eprintln!("one round: mean {mean0:.5} rms {rms0:.4}");
        for target in [0.08f32, 0.04, 0.02] {
            let (mean, rms, extra) = records_error(exact, Some(refine(target)), m, sq);
            eprintln!("target {target}: mean {mean:.5} rms {rms:.4} extra {extra:.1}");
            let se = rms / (m as f64).sqrt();
            assert!(
                mean.abs() < 4.0 * se,
                "target {target}: mean error {mean} (se {se})"
            );
            assert!(extra > 0.0 && extra <= 114.0, "{extra}");
            if target == 0.04 {
                assert!(rms < 0.8 * rms0, "RMS {rms} against {rms0} in one round");
            }
        }
        let f = Frame::from_normal(Vec3::Z);
        let one = sample_hemisphere(&f, 6, 19, jitter_keyed(3), |_, d| square(x, d, 1.0));
        let (two, r) =
            sample_hemisphere_refined(&f, 6, 19, Some(refine(1.0)), jitter_keyed(3), |_, d| {
                square(x, d, 1.0)
            });
        assert_eq!((one, r.extra_rays), (two, 0));
        assert!(r.rel_se > 0.0 && r.rel_se < 1.0);
    }

    /// A noisy furnace: radiance of mean 1 from every direction, so
    /// `E = pi` exactly; in the quadrant `0 <= phi < pi/2` each ray's
    /// radiance is 4 with probability 1/4, else 0 (variance 3), elsewhere
    /// exactly 1 (no variance). The second round is meant for that
    /// quadrant: at least 80% of its rays go there (a quarter would be
    /// blind; measured in the printout). It is unbiased where the first
    /// ray's value picked by its own outliers would not be: the mean
    /// relative error over 4000 records is within 4 standard errors of 0
    /// (measured -0.00096, 1.0 standard errors); and it lowers the RMS
    /// error below 0.9x one round's (measured 0.0794 to 0.0635, 0.80x:
    /// not the 0.45x of five rays in each noisy stratum, because a noisy
    /// stratum whose two or three neighbours in the other half all drew 0
    /// looks noiseless and gets none; 92% of the rays went to the
    /// quadrant).
    #[test]
    fn second_round_goes_to_the_noisy_strata_of_a_furnace() {
        let in_quadrant = |d: Vec3| d.x >= 0.0 && d.y >= 0.0;
        let noisy = |rec: u32, i: u32, d: Vec3| {
            let l = if in_quadrant(d) {
                let u = crate::sampling::Sampler::new(0xf0, rec as u64, i as u64).next_1d();
                if u < 0.25 {
                    4.0
                } else {
                    0.0
                }
            } else {
                1.0
            };
            (Vec3::splat(l), 1.0)
        };
        let m = 4000;
        let exact = std::f64::consts::PI;
        let (mean0, rms0, _) = records_error(exact, None, m, noisy);
        let (mut inside, mut outside) = (0u32, 0u32);
        let (mean, rms, extra) = records_error(exact, Some(refine(0.02)), m, |rec, i, d| {
            if i >= 114 {
                if in_quadrant(d) {
                    inside += 1;
                } else {
                    outside += 1;
                }
            }
            noisy(rec, i, d)
        });
        eprintln!(
            "one round: mean {mean0:.5} rms {rms0:.4}; second: mean {mean:.5} rms {rms:.4} \
             extra {extra:.1}, {inside} rays in the quadrant, {outside} outside"
        );
        let se = rms / (m as f64).sqrt();
        assert!(mean.abs() < 4.0 * se, "mean error {mean} (se {se})");
        let se0 = rms0 / (m as f64).sqrt();
        assert!(
            mean0.abs() < 4.0 * se0,
            "one round: mean error {mean0} (se {se0})"
        );
        assert!(
            inside as f64 >= 0.8 * (inside + outside) as f64,
            "{inside} in, {outside} out"
        );
        assert!(rms < 0.9 * rms0, "RMS {rms} against {rms0} in one round");
    }

    #[test]
    fn strata_are_about_square() {
        assert_eq!(strata_for(1000), (18, 56));
        let (t, p) = strata_for(5000);
        assert!((t * p) as i32 - 5000 < 60 && p > 3 * t && p < 4 * t);
        assert_eq!(strata_for(1), (1, 1));
    }

    /// Under a uniform sky every stratum sees the same radiance, so the
    /// estimate is exact: `E = pi L` whatever the jitter.
    #[test]
    fn uniform_sky_is_exact() {
        let f = Frame::from_normal(Vec3::new(0.3, -0.2, 0.9).normalize());
        let s = sample_hemisphere(&f, 7, 22, jitter_hash, |_, _| {
            (Vec3::splat(2.0), f32::INFINITY)
        });
        assert!(
            (s.irradiance - Vec3::splat(2.0 * std::f32::consts::PI))
                .abs()
                .max_element()
                < 1e-5
        );
        assert!(s.harmonic_mean_distance.is_infinite());
        for c in 0..3 {
            assert!(s.rotational[c].length() < 1e-3 * 8.0, "{:?}", s.rotational);
            assert_eq!(s.translational[c], Vec3::ZERO);
        }
    }

    /// Irradiance, and both gradients, against Lambert's closed form and its
    /// finite differences, for a unit square emitter above and beside the
    /// point. With 40 x 126 strata the irradiance is within 1% (stratified
    /// error of an edge-discontinuous integrand, measured 0.17%); the
    /// gradients are first-order estimates from stratum differences and
    /// agree within 10% of their magnitude (measured 1.6% translational,
    /// 0.3% rotational).
    #[test]
    fn gradients_match_finite_differences() {
        use glam::DVec3;
        let h = 1.0f32;
        let x = Vec3::new(1.3, 0.4, 0.0);
        let f = Frame::from_normal(Vec3::Z);
        let s = sample_hemisphere(&f, 40, 126, jitter_hash, |_, d| square(x, d, h));
        let e_exact = polygon_irradiance(x.as_dvec3(), DVec3::Z, &poly(h as f64));
        let rel = (s.irradiance.x as f64 - e_exact).abs() / e_exact;
        assert!(rel < 0.01, "E {} vs {e_exact}", s.irradiance.x);

        let eps = 1e-4;
        let fd = |dx: DVec3| {
            (polygon_irradiance(x.as_dvec3() + dx * eps, DVec3::Z, &poly(h as f64))
                - polygon_irradiance(x.as_dvec3() - dx * eps, DVec3::Z, &poly(h as f64)))
                / (2.0 * eps)
        };
        let grad = DVec3::new(fd(DVec3::X), fd(DVec3::Y), 0.0);
        let got = s.translational[0].as_dvec3();
        assert!(
            (got - grad).length() < 0.10 * grad.length(),
            "translational {got:?} vs {grad:?}"
        );

        // Rotation of the normal about axis `a` by a small angle.
        let rot = |a: DVec3| {
            let n1 = (DVec3::Z + a.cross(DVec3::Z) * eps).normalize();
            let n0 = (DVec3::Z - a.cross(DVec3::Z) * eps).normalize();
            (polygon_irradiance(x.as_dvec3(), n1, &poly(h as f64))
                - polygon_irradiance(x.as_dvec3(), n0, &poly(h as f64)))
                / (2.0 * eps)
        };
        let rgrad = DVec3::new(rot(DVec3::X), rot(DVec3::Y), 0.0);
        let rgot = s.rotational[0].as_dvec3();
        assert!(
            (rgot - rgrad).length() < 0.10 * rgrad.length(),
            "rotational {rgot:?} vs {rgrad:?}"
        );
    }
}
