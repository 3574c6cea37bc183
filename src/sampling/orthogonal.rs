//! # `orthogonal`: orthogonal-array Latin hypercube sampling
//!
//! ```xml
//! <sampler type="orthogonal">
//!     <integer name="sample_count" value="25"/>
//!     <boolean name="jitter" value="true"/>
//!     <integer name="strength" value="2"/>
//! </sampler>
//! ```
//!
//! | Parameter | Type | Default |
//! |---|---|---|
//! | `sample_count` | integer, rounded up to `s^2`, `s` the next prime | 4 |
//! | `jitter` | boolean | true |
//! | `strength` | integer; 2 only (Bose's construction) | 2 |
//!
//! Jarosz, Enayet, Kensler, Kilpatrick and Christensen 2019, "Orthogonal
//! Array Sampling for Monte Carlo Rendering" (EGSR), section 4.2: Bose's
//! orthogonal array of strength 2, index `s` prime, has `s^2` rows `i`,
//! `i = s a_0 + a_1`, and columns `0: a_0`, `1: a_1`, `j >= 2:
//! (a_0 + (j - 1) a_1) mod s` ([`bose_column`]); any two of the first
//! `s + 1` columns hold every pair of symbols exactly once. Dimension `j` of
//! sample `i` of a pixel is `(pi_j(A[i, j]) + (sigma_j(A[i, k]) + xi) / s) /
//! s` with `k = j + 1` for even `j` and `j - 1` for odd `j`: the pair
//! `(A[i, j], A[i, k])` is distinct across the `s^2` rows, so every
//! dimension falls one sample per 1D stratum of `1 / s^2` (Latin
//! hypercube), and any two dimensions of distinct columns fall one sample
//! per `s x s` cell. The rows are shuffled once per pixel (Kensler's
//! permutation, shared by all dimensions, as it must be for the joint
//! stratification), `pi_j` and `sigma_j` per pixel and dimension; `xi` is
//! the jitter (0.5 without). This is Mitsuba 3's `orthogonal.cpp` (its
//! `bose`), with caustica's own hashes: the same stratification, not the
//! same numbers. Columns repeat with period `s` beyond `s + 1`, so
//! dimensions `s` apart are stratified only one by one. Mitsuba's other
//! strengths (Bush's construction) are refused.

/// The `s` of `spp` samples: the smallest prime with `s^2 >= spp`, at least
/// 2 (Mitsuba's rounding).
pub fn resolution(spp: u64) -> u64 {
    let is_prime = |x: u64| {
        x >= 2
            && (2..)
                .take_while(|d| d * d <= x)
                .all(|d| !x.is_multiple_of(d))
    };
    let mut s = 2u64;
    while s * s < spp || !is_prime(s) {
        s += 1;
    }
    s
}

/// Column `j` of row `i` (`i < s^2`) of Bose's orthogonal array of index `s`.
#[inline]
pub fn bose_column(i: u32, j: u32, s: u32) -> u32 {
    let (a0, a1) = (i / s, i % s);
    match j {
        0 => a0,
        1 => a1,
        _ => ((a0 as u64 + ((j - 1) % s) as u64 * a1 as u64) % s as u64) as u32,
    }
}

/// The column paired with column `j` for its sub-stratum.
#[inline]
pub fn partner(j: u32) -> u32 {
    if j % 2 == 1 {
        j - 1
    } else {
        j + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{SamplerConfig, SamplerKind};

    #[test]
    fn resolution_is_the_next_prime() {
        for (spp, s) in [
            (1, 2),
            (4, 2),
            (5, 3),
            (9, 3),
            (10, 5),
            (25, 5),
            (26, 7),
            (50, 11),
            (121, 11),
            (122, 13),
        ] {
            assert_eq!(resolution(spp), s, "{spp}");
        }
        assert_eq!(resolution(65521 * 65521), 65521);
    }

    #[test]
    fn bose_array_has_strength_two() {
        // Any two of the first s + 1 columns: every pair of symbols once.
        for s in [2u32, 3, 5, 7, 11] {
            for j in 0..=s {
                for k in 0..=s {
                    if j == k {
                        continue;
                    }
                    let mut seen = vec![false; (s * s) as usize];
                    for i in 0..s * s {
                        let c = (bose_column(i, j, s) * s + bose_column(i, k, s)) as usize;
                        assert!(!seen[c], "s {s}, columns {j} {k}: pair repeated");
                        seen[c] = true;
                    }
                }
            }
        }
    }

    /// The `n` values of dimensions `0..dims` of one pixel's samples.
    fn pixel(spp: u32, seed: u64, px: u64, dims: u32, jitter: bool) -> Vec<Vec<f32>> {
        let cfg = SamplerConfig::new(SamplerKind::Orthogonal, seed, spp).with_jitter(jitter);
        let n = cfg.sample_count();
        (0..n as u64)
            .map(|i| {
                let mut s = cfg.sampler(px, i);
                (0..dims).map(|_| s.next_1d()).collect()
            })
            .collect()
    }

    #[test]
    fn every_dimension_is_a_latin_hypercube_and_pairs_are_stratified() {
        for (spp, s) in [(25u32, 5usize), (49, 7), (10, 5)] {
            let n = s * s;
            for px in [0u64, 7, 1234] {
                let v = pixel(spp, 3, px, 2 * s as u32, true);
                assert_eq!(v.len(), n);
                let dims = v[0].len();
                for d in 0..dims {
                    let mut seen = vec![false; n];
                    for row in &v {
                        let k = (row[d] * n as f32) as usize;
                        assert!(!seen[k], "spp {spp} px {px} dim {d}: 1D stratum {k} twice");
                        seen[k] = true;
                    }
                }
                // Dimensions whose columns differ (all pairs among the
                // first s + 1): one sample per s x s cell.
                for d in 0..=s {
                    for e in d + 1..=s {
                        let mut seen = vec![false; n];
                        for row in &v {
                            let c = (row[d] * s as f32) as usize * s + (row[e] * s as f32) as usize;
                            assert!(!seen[c], "spp {spp} px {px} dims {d} {e}: cell twice");
                            seen[c] = true;
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn pixels_differ_and_jitter_off_takes_centres() {
        let a = pixel(25, 3, 0, 4, true);
        let b = pixel(25, 3, 1, 4, true);
        assert_ne!(a, b);
        let c = pixel(25, 3, 0, 4, false);
        for row in &c {
            for &x in row {
                let f = x * 25.0 - 0.5;
                assert!((f - f.round()).abs() < 1e-4, "{x} is not a stratum centre");
            }
        }
        // Unbiased: the mean of a dimension over a pixel is 1/2 (within the
        // jitter's spread, 1 / (25 sqrt(12 * 25)) = 2.3e-3; 5 sigma).
        let m: f32 = a.iter().map(|r| r[2]).sum::<f32>() / 25.0;
        assert!((m - 0.5).abs() < 0.012, "{m}");
    }
}
