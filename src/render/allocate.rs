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
            let ring = (-1..=1i64)
                .flat_map(|dy| (-1..=1i64).map(move |dx| (x + dx, y + dy)))
                .filter(|&(qx, qy)| {
                    (qx, qy) != (x, y) && (0..w).contains(&qx) && (0..h).contains(&qy)
                })
                .map(|(qx, qy)| e[(qy * w + qx) as usize]);
            let n = ring.clone().count() as f64;
            // Each term is finite (`score`); where their sum overflows,
            // the mean of the parts cannot.
            let mut mean = ring.clone().sum::<f64>() / n.max(1.0);
            if !mean.is_finite() {
                mean = ring.map(|a| a / n).sum();
            }
            out.push(mean.sqrt());
        }
    }
    out
}

/// The scores with the floor applied: `max(a_i, SCORE_FLOOR * mean(a))`
/// (all equal if every score is 0), and how many pixels were raised to it.
pub fn floored(scores: &[f64]) -> (Vec<f64>, u64) {
    let k = scores.len().max(1) as f64;
    let mut mean = scores.iter().sum::<f64>() / k;
    if !mean.is_finite() {
        // The sum overflowed: the mean of the parts cannot.
        mean = scores.iter().map(|&a| a / k).sum::<f64>();
    }
    let floor = if mean > 0.0 { SCORE_FLOOR * mean } else { 1.0 };
    let raised = scores.iter().filter(|&&a| a < floor).count() as u64;
    (scores.iter().map(|&a| a.max(floor)).collect(), raised)
}

/// One pass's samples per pixel: water-filling `N_i = max(done_i,
/// min(λ a_i, cap))` with `λ` found by bisection so that `sum (N_i -
/// done_i)` is `pass_samples`, rounded to the nearest integer per pixel
/// (so the pass's total is within half a sample per pixel of the request).
/// `scores` are floored (positive, finite: [`floored`] makes them so; a
/// score that is not is given no samples); `cap = cap_mult * (sum done +
/// pass_samples) / npix`. Returns the counts and how many pixels reached the cap.
///
/// Only the scores' ratios matter, and they may span all of f64 (2^2098
/// from the least subnormal to `f64::MAX`), more than one f64 holds: so
/// `λ a_i` is formed from `log2 λ` and each score's exponent and mantissa
/// ([`Split`]), never as a product that could overflow or underflow, and
/// `log2 λ` is bisected between `log2(pass / sum a)` (the pass gives at most
/// `λ sum a`) and `log2(cap / min a)` (every pixel at the cap, the most a
/// pass can give), to [`LOG2_LAMBDA_TOLERANCE`].
pub fn allocate(scores: &[f64], done: &[u32], pass_samples: u64, cap_mult: f64) -> (Vec<u32>, u64) {
    let npix = scores.len().max(1) as f64;
    let total: f64 = done.iter().map(|&d| d as f64).sum::<f64>() + pass_samples as f64;
    // Above 2^80 the cap cannot bind a u32 count.
    let cap = (cap_mult * total / npix).clamp(1.0, CAP_MAX);
    let target = pass_samples as f64;
    let split: Vec<Option<Split>> = scores.iter().map(|&a| Split::of(a)).collect();
    if pass_samples == 0 {
        return (vec![0; scores.len()], 0);
    }
    let Some(top) = split.iter().flatten().map(|s| s.exp).max() else {
        // No usable score: nothing to spend the pass on.
        return (vec![0; scores.len()], 0);
    };
    // log2 of the sum and of the least score, relative to 2^top (no overflow).
    let rel_sum: f64 = split.iter().flatten().map(|s| s.at(-top)).sum();
    let least = split
        .iter()
        .flatten()
        .map(|s| s.log2())
        .fold(f64::INFINITY, f64::min);
    let cap_log = cap.log2();
    let mut lo = target.max(1.0).log2() - (top as f64 + rel_sum.log2());
    // One more octave: every pixel is at the cap whatever the rounding.
    let mut hi = (cap_log - least + 1.0).max(lo);
    let given = |t: f64| -> f64 {
        let l = Lambda::new(t);
        split
            .iter()
            .zip(done)
            .map(|(s, &d)| s.map_or(0.0, |s| (l.times(&s, cap_log).min(cap) - d as f64).max(0.0)))
            .sum()
    };
    // To 2^-40 in log2 λ: λ within 6e-13 of its own, no count below
    // 2^32 moved by 0.003 of a sample.
    for _ in 0..128 {
        let mid = 0.5 * (lo + hi);
        if hi - lo <= LOG2_LAMBDA_TOLERANCE || mid <= lo || mid >= hi {
            break;
        }
        if given(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let mut at_cap = 0u64;
    let l = Lambda::new(hi);
    let counts = split
        .iter()
        .zip(done)
        .map(|(s, &d)| {
            let Some(s) = s else { return 0 };
            let n = l.times(s, cap_log).min(cap);
            if n >= cap {
                at_cap += 1;
            }
            ((n - d as f64).max(0.0) + 0.5).floor().min(u32::MAX as f64) as u32
        })
        .collect();
    (counts, at_cap)
}

/// Where [`allocate`]'s bisection of `log2 λ` stops.
const LOG2_LAMBDA_TOLERANCE: f64 = 1.0 / (1u64 << 40) as f64;

/// The largest cap [`allocate`] applies: a count above it does not fit a u32.
const CAP_MAX: f64 = (1u128 << 80) as f64;

/// A positive finite score as `mant * 2^exp`, `mant` in `[1, 2)` (subnormals
/// included), so `λ a` can be formed for any `λ` and `a` in f64's range.
#[derive(Clone, Copy, Debug)]
struct Split {
    mant: f64,
    exp: i32,
}

impl Split {
    /// `a`'s mantissa and exponent; `None` unless `a` is finite and positive.
    fn of(a: f64) -> Option<Split> {
        if !(a.is_finite() && a > 0.0) {
            return None;
        }
        // Subnormals: scaled by 2^64 into the normal range first.
        let (b, shift) = if a < f64::MIN_POSITIVE {
            (a * pow2(64), 64)
        } else {
            (a, 0)
        };
        let bits = b.to_bits();
        let exp = ((bits >> 52) & 0x7ff) as i32 - 1023 - shift;
        let mant = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
        Some(Split { mant, exp })
    }

    /// `log2 a`.
    fn log2(&self) -> f64 {
        self.exp as f64 + self.mant.log2()
    }

    /// `a * 2^k`, 0 where it underflows (below 2^-1000).
    fn at(&self, k: i32) -> f64 {
        let e = self.exp.saturating_add(k);
        if e < -1000 {
            0.0
        } else {
            self.mant * pow2(e.min(1023))
        }
    }
}

/// `λ = m * 2^k`, `m` in `[1, 2)`, from `t = log2 λ`.
#[derive(Clone, Copy, Debug)]
struct Lambda {
    m: f64,
    k: i32,
}

impl Lambda {
    fn new(t: f64) -> Lambda {
        let k = t.floor();
        Lambda {
            m: (t - k).exp2(),
            k: k.clamp(-1e5, 1e5) as i32,
        }
    }

    /// `λ a`, or a value above `2^cap_log` where it is at least that (where
    /// the cap binds, so it need not be exact), 0 below 2^-998.
    fn times(&self, a: &Split, cap_log: f64) -> f64 {
        let e = self.k + a.exp;
        if e as f64 > cap_log + 1.0 {
            f64::MAX
        } else if e < -1000 {
            0.0
        } else {
            // m * mant is in [1, 4): the product is within 2^(e+2).
            self.m * a.mant * pow2(e)
        }
    }
}

/// `2^e` for `e` in `-1022..=1023`, exactly.
fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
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

    /// Sum of a pass's counts.
    fn spent(c: &[u32]) -> u64 {
        c.iter().map(|&n| n as u64).sum()
    }

    /// The bracket follows the scores: at any scale (main's stopped at
    /// `λ = 2^200` and bisected `[0, 2^k]` linearly: scores of 1e-70 got no
    /// samples, scores of 1e300 all reached the cap, a spread of 1e-300..1e300
    /// spent 15x the pass) the pass spends its samples to the rounding (half a
    /// sample per pixel), equal scores share them equally, and a score far
    /// above the others takes the cap while those share the rest. Exact
    /// expectations: the water-filling of each case by hand.
    #[test]
    fn extreme_scores_spend_the_pass() {
        let npix = 100usize;
        let pass = 64 * npix as u64;
        let done = vec![0u32; npix];
        let least_subnormal = f64::from_bits(1);
        for scale in [
            least_subnormal,
            1e-320,
            f64::MIN_POSITIVE,
            1e-300,
            1e-70,
            1.0,
            1e70,
            1e300,
            f64::MAX,
        ] {
            let (c, at_cap) = allocate(&vec![scale; npix], &done, pass, COUNT_CAP);
            assert!(c.iter().all(|&n| n == 64), "scale {scale:e}: {c:?}");
            assert_eq!(at_cap, 0, "scale {scale:e}");
        }
        for (low, high) in [
            (1e-30, 1e30),
            (1e-150, 1e150),
            (f64::MIN_POSITIVE, f64::MAX),
            (least_subnormal, f64::MAX),
        ] {
            let mut scores = vec![low; npix];
            scores[7] = high;
            let (c, at_cap) = allocate(&scores, &done, pass, COUNT_CAP);
            // The cap: 32 x the mean count after the pass (64).
            assert_eq!((c[7], at_cap), (32 * 64, 1), "{low:e} beside {high:e}");
            // The other 99 share 6400 - 2048 = 4352: 43.96 each, rounded.
            assert!(
                c.iter().enumerate().all(|(i, &n)| i == 7 || n == 44),
                "{c:?}"
            );
            assert!(spent(&c).abs_diff(pass) <= npix as u64 / 2, "{}", spent(&c));
        }
        // 101 scores 1e-300, 1e-294, ..., 1e300 (a factor 1e6 apart): the
        // pass of 64 x 101 = 6464 puts the top three at the cap (2048 each,
        // 6144) and the 320 left on the fourth (1e282); the next (1e276) would
        // take 320e-6 of a sample, so none.
        let scores: Vec<f64> = (0..=100).map(|i| 10f64.powi(6 * i - 300)).collect();
        let (c, at_cap) = allocate(&scores, &[0; 101], 6464, COUNT_CAP);
        assert_eq!(at_cap, 3);
        assert_eq!(&c[96..], &[0, 320, 2048, 2048, 2048], "{c:?}");
        assert_eq!(spent(&c), 6464, "{c:?}");
        // The same reversed, over samples already taken (16 each: the cap is
        // 32 x (1616 + 6464) / 101 = 2560): the first two reach it (2544
        // each), the third (1e288) takes the 1376 left, the fourth 0.
        let rev: Vec<f64> = scores.iter().rev().copied().collect();
        let (c, at_cap) = allocate(&rev, &[16; 101], 6464, COUNT_CAP);
        assert_eq!(at_cap, 2);
        assert_eq!(&c[..4], &[2544, 2544, 1376, 0], "{c:?}");
        assert_eq!(spent(&c), 6464, "{c:?}");
    }

    /// One pixel takes the whole pass whatever its score; all-equal scores
    /// over unequal samples already taken fill the least-sampled first
    /// (water-filling: every pixel ends at the same count where it can).
    #[test]
    fn a_single_pixel_and_equal_scores() {
        for a in [f64::from_bits(1), 1e-300, 1.0, 1e300, f64::MAX] {
            assert_eq!(
                allocate(&[a], &[16], 1000, COUNT_CAP),
                (vec![1000], 0),
                "{a:e}"
            );
        }
        let done = [16u32, 16, 48, 80];
        let (c, _) = allocate(&[2.0; 4], &done, 96, COUNT_CAP);
        // The last keeps its 80; the others fill to L with 3 L - 80 = 96:
        // L = 58.67, so 42.67, 42.67, 10.67 rounded (97 of 96, within 2).
        assert_eq!(c, vec![43, 43, 11, 0]);
        // No pass, no samples (main gave a sample here and there).
        assert_eq!(
            allocate(&[1.0, 1e-300], &[0, 0], 0, COUNT_CAP),
            (vec![0, 0], 0)
        );
    }

    /// NaN and overflow stop at the source: a pixel's score of NaN or
    /// infinite moments is 0; ring scores and floored scores whose sums
    /// overflow stay finite and keep their ratios (main's were +inf: every
    /// pixel then reached the cap, the pass spent 32x over); a score that
    /// is not finite anyway (an outside caller) gets no samples while the
    /// others spend the pass.
    #[test]
    fn nan_and_overflow_are_refused_at_the_source() {
        let w = |mean: f64, m2: f64| Welford { n: 16, mean, m2 };
        assert_eq!(score(&[w(f64::NAN, 1.0), w(0.0, 1.0), w(0.0, 1.0)]), 0.0);
        assert_eq!(
            score(&[w(1.0, f64::INFINITY), w(0.0, 1.0), w(0.0, 1.0)]),
            0.0
        );
        // Per pixel sum_ch w v = 3 x (7.5e306 / 15) / 0.01 = 1.5e308 (finite);
        // eight of them overflow the ring's sum. Its mean is the same 1.5e308.
        let big = [w(0.0, 7.5e306), w(0.0, 7.5e306), w(0.0, 7.5e306)];
        let e = score(&big).powi(2);
        assert!(e.is_finite() && (e / 1.5e308 - 1.0).abs() < 1e-12, "{e:e}");
        let ring = ring_scores(&vec![big; 9], 3, 3);
        // Corners 3, edges 5, the centre 8 neighbours: all the same mean.
        assert!(
            ring.iter().all(|a| (a / e.sqrt() - 1.0).abs() < 1e-12),
            "{ring:?}"
        );
        // The mean of [MAX, MAX, 1] is 2 MAX / 3: the floor is 1/16 of that.
        let (f, raised) = floored(&[f64::MAX, f64::MAX, 1.0]);
        assert_eq!(raised, 1);
        assert!((f[2] / (f64::MAX / 24.0) - 1.0).abs() < 1e-12, "{f:?}");
        // 1 : 1 : 1/24 of 245 samples: 120, 120, 5 (the cap, 2613, not reached).
        let (c, at_cap) = allocate(&f, &[0; 3], 245, COUNT_CAP);
        assert_eq!((c, at_cap), (vec![120, 120, 5], 0));
        let bad = [f64::NAN, 1.0, 1.0, f64::INFINITY, -1.0];
        let (c, at_cap) = allocate(&bad, &[0; 5], 100, COUNT_CAP);
        assert_eq!((c, at_cap), (vec![0, 50, 50, 0, 0], 0));
        let (c, _) = allocate(&[f64::NAN, f64::INFINITY, 0.0], &[0; 3], 100, COUNT_CAP);
        assert_eq!(c, vec![0, 0, 0]);
    }
}
