//! Budget-driven allocation of camera samples (`--allocation variance`,
//! the default of `irrcache` and `photonmapper` under `--time` or
//! `--target-error`): the samples of a pass go where the image's error is.
//!
//! The error measured is relMSE: per pixel `i` and channel, the variance of
//! the pixel's mean weighted by `w = 1 / (m^2 + 0.01)`
//! ([`crate::report::RELMSE_EPSILON`]), averaged. With `N_i` samples of
//! per-sample variance `v_i` (summed over channels with their weights) and a
//! cost `c_i` per sample, `sum_i w_i v_i / N_i` under a fixed total cost
//! `sum_i c_i N_i` is least at `N_i ∝ sqrt(w_i v_i / c_i)` (Lagrange; the
//! adaptive sampling of Jensen's slides 14-17, with the optimum sample
//! split of Neyman 1934, stratified sampling's rule). Given the samples each
//! pixel already has, the optimum of the next pass is water-filling:
//! `N_i = max(done_i, λ a_i)` with `λ` set so the pass spends its samples
//! (the KKT conditions of the convex problem with `N_i >= done_i`).
//!
//! - **Uniform phase**: [`UNIFORM_SAMPLES`] per pixel first (the driver's
//!   usual passes), so the variance read is not itself noise.
//! - **Score** `a_i = sqrt(sum_ch w_ch v_ch)`, read from the 8 pixels
//!   around pixel `i` ([`ring_scores`]: each from its own samples of the
//!   uniform phase, Welford per channel merged in pass order, `w` from its
//!   own mean), once, when the uniform phase ends: not from pixel `i`'s
//!   samples, which would bias it, and not from samples taken after the
//!   uniform phase, whose number the allocation chose from scores that
//!   read pixel `i` (see [`ring_scores`]). The cost is taken as **uniform**: a per-pixel
//!   clock would make the allocation depend on the timing (and so on the
//!   thread count and the load), and the near-optimum is flat: samples off by
//!   a factor `r` cost `(r + 1/r) / 2` in variance, 1.06 at `r = sqrt(2)`
//!   for a pixel twice as costly as average.
//! - **Floor** ([`SCORE_FLOOR`]): `a_i >= SCORE_FLOOR * mean(a)`, so a pixel
//!   whose samples happened to agree (a zero variance estimate) still gets
//!   its share as the budget grows and converges; it costs at most that
//!   fraction of the samples.
//! - **Cap** ([`COUNT_CAP`]): no pixel above `COUNT_CAP` times the mean
//!   count after the pass (a firefly read as variance would otherwise draw
//!   the pass).
//!
//! Each pixel is the mean of its own samples only when the reconstruction
//! filter is the box (each sample lands in its pixel): a wider filter
//! averages neighbours sampled at different densities, which weights a
//! pixel's filter towards its densely sampled side (a bias at edges), so
//! with any other filter the driver stays uniform and says so. The count
//! of a pixel is read from its neighbours' samples, not its own (see
//! [`ring_scores`] for the bias that avoids); what is left is measured in
//! the tests (`tests/allocation.rs`) and BENCHMARKS.md.

use crate::film::Welford;

/// Samples every pixel takes (uniformly) before any is allocated: the
/// sample variance of `n` samples has a relative standard error of about
/// `sqrt(2 / (n - 1))` (37% at 16 for Gaussian noise), and the score, its
/// square root, half that (18%); the allocation's loss from a count off by
/// 18% is `(r + 1/r) / 2 - 1 = 1.6%`. Fewer samples leave heavy-tailed
/// pixels (a rare bright path) read as zero more often; more spend the budget
/// uniformly (16 is a quarter of the glass box's ~60 spp at Mitsuba's time).
pub const UNIFORM_SAMPLES: u32 = 16;

/// Least score, as a fraction of the mean score (module notes).
pub const SCORE_FLOOR: f64 = 1.0 / 16.0;

/// Most samples a pixel may reach, in multiples of the mean count after the
/// pass (module notes).
pub const COUNT_CAP: f64 = 32.0;

/// How the driver spreads each pass's samples over the pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Allocation {
    /// Every pixel takes the pass's samples (the image of main's driver).
    #[default]
    Uniform,
    /// After [`UNIFORM_SAMPLES`], samples in proportion to the pixel's
    /// estimated `sqrt(w v)` (module notes).
    Variance,
}

impl Allocation {
    /// Parse `uniform` or `variance`.
    pub fn parse(s: &str) -> Result<Allocation, String> {
        match s {
            "uniform" => Ok(Allocation::Uniform),
            "variance" => Ok(Allocation::Variance),
            _ => Err(format!(
                "--allocation must be uniform or variance, got '{s}'"
            )),
        }
    }

    /// The flag's name.
    pub fn name(&self) -> &'static str {
        match self {
            Allocation::Uniform => "uniform",
            Allocation::Variance => "variance",
        }
    }
}

/// The score `sqrt(sum_ch w_ch v_ch)` of a pixel from its per-channel
/// statistics (module notes), `w = 1 / (mean^2 + 0.01)`; 0 below two samples.
pub fn score(ch: &[Welford; 3]) -> f64 {
    let s: f64 = ch
        .iter()
        .map(|c| c.variance() / (c.mean * c.mean + crate::report::RELMSE_EPSILON))
        .sum();
    if s.is_finite() {
        s.sqrt()
    } else {
        0.0
    }
}

/// The scores of a `w` x `h` image read from the **neighbours**: pixel
/// `p`'s score is `sqrt` of the mean of `sum_ch w_ch v_ch` over the up to 8
/// pixels around it (each `w` from that pixel's own mean), never from `p`'s
/// own samples. A count decided from the pixel's own samples is a
/// sequential estimate and biased for heavy-tailed pixels: one whose first
/// samples missed a rare bright path reads a low variance, stops early and
/// keeps the miss, one that caught it takes many more and dilutes it, so
/// the image loses the tail's energy (measured: -1.6% of the glass box's
/// mean under `path`, BENCHMARKS.md). The neighbours' samples are
/// independent of the pixel's only where their number does not depend on
/// it: the driver passes the uniform phase's statistics only. Read from
/// every completed pass, a pixel that caught a rare bright path raised its
/// neighbours' counts, and their `v / m^2` (one hit in `N` samples reads
/// about `N`) raised its own next count, which diluted the hit: -11% of a
/// heavy-tailed integrand's mean (`tests/review14.rs`). The variance of
/// the pixels seen through a sphere, contiguous regions, is read as well
/// from the ring as from the pixel.
pub fn ring_scores(ch: &[[Welford; 3]], w: u32, h: u32) -> Vec<f64> {
    let e: Vec<f64> = ch.iter().map(|c| score(c).powi(2)).collect();
    let (w, h) = (w as i64, h as i64);
    let mut out = Vec::with_capacity(e.len());
    for y in 0..h {
        for x in 0..w {
            let (mut sum, mut n) = (0.0f64, 0u32);
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    let (qx, qy) = (x + dx, y + dy);
                    if (dx, dy) != (0, 0) && (0..w).contains(&qx) && (0..h).contains(&qy) {
                        sum += e[(qy * w + qx) as usize];
                        n += 1;
                    }
                }
            }
            out.push(if n > 0 { (sum / n as f64).sqrt() } else { 0.0 });
        }
    }
    out
}

/// The scores with the floor applied: `max(a_i, SCORE_FLOOR * mean(a))`
/// (all equal if every score is 0), and how many pixels were raised to it.
pub fn floored(scores: &[f64]) -> (Vec<f64>, u64) {
    let mean = scores.iter().sum::<f64>() / scores.len().max(1) as f64;
    let floor = if mean > 0.0 { SCORE_FLOOR * mean } else { 1.0 };
    let raised = scores.iter().filter(|&&a| a < floor).count() as u64;
    (scores.iter().map(|&a| a.max(floor)).collect(), raised)
}

/// One pass's samples per pixel: water-filling `N_i = max(done_i,
/// min(λ a_i, cap))` with `λ` found by bisection so that `sum (N_i -
/// done_i)` is `pass_samples`, rounded to the nearest integer per pixel
/// (so the pass's total is within half a sample per pixel of the request).
/// `scores` are floored (positive); `cap = cap_mult * (sum done +
/// pass_samples) / npix`. Returns the counts and how many pixels reached the cap.
pub fn allocate(scores: &[f64], done: &[u32], pass_samples: u64, cap_mult: f64) -> (Vec<u32>, u64) {
    let npix = scores.len().max(1) as f64;
    let total: f64 = done.iter().map(|&d| d as f64).sum::<f64>() + pass_samples as f64;
    let cap = (cap_mult * total / npix).max(1.0);
    let target = pass_samples as f64;
    let given = |lambda: f64| -> f64 {
        scores
            .iter()
            .zip(done)
            .map(|(&a, &d)| ((lambda * a).min(cap) - d as f64).max(0.0))
            .sum()
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut grow = 0;
    while given(hi) < target && grow < 200 {
        hi *= 2.0;
        grow += 1;
    }
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if given(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let mut at_cap = 0u64;
    let counts = scores
        .iter()
        .zip(done)
        .map(|(&a, &d)| {
            let n = (hi * a).min(cap);
            if n >= cap {
                at_cap += 1;
            }
            ((n - d as f64).max(0.0) + 0.5).floor().min(u32::MAX as f64) as u32
        })
        .collect();
    (counts, at_cap)
}

/// What the allocation did, for the log and the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AllocationReport {
    /// Whether any pass was allocated (else the reason it stayed uniform).
    pub used: bool,
    /// Why it stayed uniform, or what it read.
    pub note: String,
    /// Passes allocated by the rule (after the uniform phase).
    pub passes: u32,
    /// Samples per pixel of the uniform phase.
    pub uniform_spp: u32,
    /// Least, median and largest samples of a pixel at the end.
    pub min: u32,
    /// Median samples of a pixel.
    pub median: u32,
    /// Most samples of a pixel.
    pub max: u32,
    /// Mean samples of a pixel.
    pub mean: f64,
    /// Pixels that the last completed allocated pass put at the cap.
    pub at_cap: u64,
    /// Pixels whose score the last completed allocated pass raised to the floor.
    pub at_floor: u64,
}

impl AllocationReport {
    /// Fill the count statistics from the final per-pixel counts.
    pub fn set_counts(&mut self, counts: &[u32]) {
        let mut c = counts.to_vec();
        c.sort_unstable();
        if c.is_empty() {
            return;
        }
        self.min = c[0];
        self.median = c[c.len() / 2];
        self.max = c[c.len() - 1];
        self.mean = c.iter().map(|&x| x as f64).sum::<f64>() / c.len() as f64;
    }

    /// One line for the log.
    pub fn line(&self) -> String {
        if !self.used {
            return format!("allocation: uniform ({})", self.note);
        }
        format!(
            "allocation: variance ({}): {} spp uniform, then {} passes by sqrt(w v); samples per pixel min {} / median {} / mean {:.1} / max {}; last pass: {} pixels at the cap ({}x the mean), {} at the floor ({} of the mean score)",
            self.note,
            self.uniform_spp,
            self.passes,
            self.min,
            self.median,
            self.mean,
            self.max,
            self.at_cap,
            COUNT_CAP,
            self.at_floor,
            SCORE_FLOOR
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objective(wv: &[f64], n: &[u32]) -> f64 {
        wv.iter().zip(n).map(|(a, &b)| a / b as f64).sum()
    }

    /// Every split of `total` samples over `k` pixels with at least `lo[i]`.
    fn brute(wv: &[f64], lo: &[u32], total: u32) -> f64 {
        fn rec(wv: &[f64], lo: &[u32], left: u32, cur: &mut Vec<u32>, best: &mut f64) {
            let i = cur.len();
            if i == wv.len() - 1 {
                if left >= lo[i] {
                    cur.push(left);
                    *best = best.min(objective(wv, cur));
                    cur.pop();
                }
                return;
            }
            for n in lo[i]..=left {
                cur.push(n);
                rec(wv, lo, left - n, cur, best);
                cur.pop();
            }
        }
        let mut best = f64::INFINITY;
        rec(wv, lo, total, &mut Vec::new(), &mut best);
        best
    }

    /// The rule against the brute-force optimum of `sum wv / N` over
    /// integer splits of the same total, with and without samples already
    /// taken. Tolerance: the rule rounds a continuous optimum, and
    /// per-pixel rounding by at most half a sample of ~10 changes each term
    /// by at most ~5%; second order at the optimum, so 2% is ample and a
    /// wrong rule (uniform, or proportional to `wv` instead of its root)
    /// is 10-60% off on these cases (checked below).
    #[test]
    fn rule_matches_brute_force() {
        let cases: [(&[f64], &[u32], u64); 4] = [
            (&[1.0, 4.0, 16.0, 64.0], &[0, 0, 0, 0], 40),
            (&[1.0, 4.0, 16.0, 64.0], &[4, 4, 4, 4], 24),
            (&[100.0, 1.0, 1.0, 0.01, 9.0], &[2, 2, 2, 2, 2], 30),
            (&[2.0, 3.0, 50.0], &[10, 1, 1], 20),
        ];
        for (wv, done, pass) in cases {
            let scores: Vec<f64> = wv.iter().map(|v| v.sqrt()).collect();
            let (n, _) = allocate(&scores, done, pass, 1e9);
            let fin: Vec<u32> = n.iter().zip(done).map(|(a, b)| a + b).collect();
            let total: u32 = fin.iter().sum();
            let given: u64 = n.iter().map(|&x| x as u64).sum();
            assert!(
                given.abs_diff(pass) <= wv.len() as u64 / 2 + 1,
                "{given} vs {pass}"
            );
            let best = brute(wv, done, total);
            let got = objective(wv, &fin);
            assert!(
                got <= best * 1.02,
                "{wv:?}: {fin:?} gives {got}, optimum {best}"
            );
            // The wrong rules this test must tell apart.
            let uni = vec![total / wv.len() as u32; wv.len()];
            if uni.iter().zip(done).all(|(u, d)| u >= d) && uni.iter().sum::<u32>() == total {
                assert!(
                    objective(wv, &uni) > best * 1.1,
                    "uniform is close: case too weak"
                );
            }
        }
    }

    #[test]
    fn floor_and_cap() {
        // A zero-variance pixel gets the floor, not nothing.
        let (s, raised) = floored(&[0.0, 1.0, 1.0, 2.0]);
        assert_eq!(raised, 1);
        assert_eq!(s[0], SCORE_FLOOR);
        let (n, _) = allocate(&s, &[0; 4], 4000, 1e9);
        assert!(n[0] > 0 && n[0] < n[1], "{n:?}");
        // All zero: uniform.
        let (s, _) = floored(&[0.0; 4]);
        let (n, _) = allocate(&s, &[0; 4], 40, 1e9);
        assert_eq!(n, vec![10; 4]);
        // The cap binds a hot pixel at 2x the mean.
        let (n, at_cap) = allocate(&[100.0, 1.0, 1.0, 1.0], &[0; 4], 400, 2.0);
        assert_eq!(at_cap, 1);
        assert_eq!(n[0], 200);
        assert!(n[1..].iter().all(|&x| x == 67 || x == 66), "{n:?}");
    }

    #[test]
    fn ring_reads_the_neighbours_only() {
        // A 3 x 3 image, noise in the centre pixel only: the centre reads 0
        // (its neighbours are constant), the others read a ring holding it.
        let mut ch = vec![[Welford::default(); 3]; 9];
        for x in [0.0, 2.0, 0.0, 2.0] {
            for c in ch[4].iter_mut() {
                c.push(x);
            }
            for p in [0, 1, 2, 3, 5, 6, 7, 8] {
                for c in ch[p].iter_mut() {
                    c.push(1.0);
                }
            }
        }
        let s = ring_scores(&ch, 3, 3);
        let e = score(&ch[4]).powi(2);
        assert_eq!(s[4], 0.0);
        // A corner has 3 neighbours, an edge pixel 5.
        assert!((s[0] - (e / 3.0).sqrt()).abs() < 1e-12);
        assert!((s[1] - (e / 5.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn score_is_the_weighted_root() {
        let mut ch = [Welford::default(); 3];
        for x in [0.0, 2.0, 0.0, 2.0] {
            for c in ch.iter_mut() {
                c.push(x);
            }
        }
        // Mean 1, variance 4/3 per channel, w = 1 / 1.01.
        let want = (3.0 * (4.0 / 3.0) / 1.01f64).sqrt();
        assert!((score(&ch) - want).abs() < 1e-12);
        assert_eq!(Allocation::parse("uniform"), Ok(Allocation::Uniform));
        assert!(Allocation::parse("x").is_err());
    }
}
