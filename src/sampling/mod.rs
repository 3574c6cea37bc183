//! Sample generators keyed by (seed, pixel, sample index, dimension), and the
//! warps that turn samples into directions and points.
//!
//! Every sample value is a pure function of its key, so an image does not
//! depend on how pixels are spread over threads (the render driver sums each
//! pixel's samples in index order).
//!
//! # The samplers
//!
//! Integrators see one type, [`Sampler`], and call only [`Sampler::next_1d`]
//! and [`Sampler::next_2d`]. Which sequence stands behind it is chosen by
//! `<sampler type=…>` ([`SamplerKind`]):
//!
//! - `independent`: the seed's "fixed (random) sequence": the key (seed,
//!   pixel, sample index) is hashed once per sample into a 64-bit `base`,
//!   and each call is one SplitMix64 hash of (`base`, its first dimension
//!   `d`): `next_1d` takes the hash's top 24 bits, `next_2d` the top and the
//!   next 24 bits (issue 11: one hash per call instead of one per
//!   dimension). A call's values are a pure function of (seed, pixel,
//!   index, `d`), so images do not depend on threads or tiles; they differ
//!   from earlier versions' (which hashed the second dimension of a 2D call
//!   on its own), so the same seed gives a different noise pattern.
//! - `stratified` (Mitsuba 3's, `jitter` true by default): for `n = r^2`
//!   samples per pixel, every `next_2d` call is an `r x r` jittered grid and
//!   every `next_1d` call `n` jittered 1D strata; sample `i` of a pixel takes
//!   stratum `permute(i, n, h)` where `permute` is Kensler's hash-based
//!   permutation and `h` hashes (seed, pixel, dimension): each stratum is
//!   used exactly once per pixel, in an order that differs per pixel and per
//!   dimension. A `sample_count` that is not a square is rounded up to the
//!   next square, as Mitsuba does.
//! - `lhs` (Latin hypercube, the seed's slide 17): every dimension is `n`
//!   jittered 1D strata, independently permuted per dimension; any `n`.
//! - `multijitter` (Mitsuba 3's name): multi-jittered sampling (Chiu,
//!   Shirley and Wang 1994) built with Kensler's permutations, for
//!   `next_2d`: an `m x k` grid, `m = floor(sqrt(n))`, `k = ceil(n / m)`,
//!   one sample per cell *and* one per 1D stratum of either axis; `next_1d`
//!   as `lhs`. `n` is rounded up to `m k`. Mitsuba 3's `multijitter` is
//!   Kensler's *correlated* variant (one shuffle shared by all columns): the
//!   same stratification, a different point set, and in our measurement a
//!   slower convergence on smooth integrands, so the sample values differ
//!   from Mitsuba's.
//! - `halton` (the seed's slide 18): dimension `d` is the radical inverse in
//!   the `d`-th prime base, with Owen's nested scrambling per pixel and per
//!   dimension (random affine digit permutations, see
//!   [`sequences::owen_radical_inverse`]); every pixel uses sample indices
//!   `0, 1, 2, ...` of its own scrambled copy of the sequence. Nested
//!   scrambling maps each elementary interval `[j/b^k, (j+1)/b^k)` onto one
//!   of the same size, so the sequence's stratification (one sample per
//!   interval of `1/b^k` in the first `b^k` samples, one per box of
//!   `2^-a x 3^-c` in the first `2^a 3^c` in dimensions 0-1, ...) is kept in
//!   every pixel, and each sample is uniform (the estimate is unbiased). A
//!   per-pixel Cranley-Patterson rotation would not keep it (a rotated
//!   interval wraps around), and taking the pixel's samples from a shared
//!   sequence would tie the image to the film size. Dimensions past the
//!   256th prime fall back to `independent`.
//! - `sobol` (Burley 2020, "Practical Hash-based Owen Scrambling"): every
//!   `next_2d` call is Sobol dimensions 0 and 1 (a (0,2)-sequence) and every
//!   `next_1d` call dimension 0, with the sample index Owen-scrambled
//!   (shuffled) and each coordinate Owen-scrambled by hashes of (seed, pixel,
//!   dimension). This is padding: calls are decorrelated from each other by
//!   their hashes instead of taking higher Sobol dimensions, so there is no
//!   dimension limit. The first `2^m` samples of a pixel form a (0,m,2)-net in
//!   every 2D call. Mitsuba's `ldsampler` is the same construction (a
//!   (0,2)-sequence per dimension pair, shuffled and scrambled per pixel and
//!   dimension, after Kollig and Keller) with a weaker (XOR) scramble; it is
//!   accepted as this sampler with Mitsuba's rounding of the count (up to a
//!   power of 4).
//! - `orthogonal` (Mitsuba 3's; Jarosz et al. 2019): orthogonal-array Latin
//!   hypercube sampling, Bose's construction: for `n = s^2`, `s` prime (the
//!   count rounded up, as Mitsuba does), every dimension is `n` jittered 1D
//!   strata and any two of the first `s + 1` dimensions one sample per
//!   `s x s` cell (see [`orthogonal`]).
//!
//! The stratified kinds (`stratified`, `lhs`, `multijitter`, `orthogonal`) build their
//! pattern for the nominal spp `n`; sample `i` belongs to pattern `i / n`,
//! each pattern permuted afresh, so a render that goes past `n` samples
//! (`--time`) keeps every block of `n` samples stratified.

pub mod distribution;
pub mod orthogonal;
pub mod sequences;
pub mod warp;

pub use distribution::Distribution1D;

use glam::Vec2;

use crate::scene::SamplerSpec;
use sequences::{
    f64_to_unit_f32, hash32, owen_radical_inverse, owen_scramble_base2, permute, sobol,
    u32_to_unit_f32, PRIMES,
};

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer
/// with full avalanche, used to hash sample keys.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A `u64` to a float uniformly in `[0, 1)`, from its top 24 bits (exactly
/// representable in f32, so the result is never 1).
#[inline]
pub fn u64_to_unit_f32(x: u64) -> f32 {
    // Through u32: `u64 as f32` compiles to a branchy unsigned conversion on
    // x86-64, `u32 as f32` to one instruction; the value (< 2^24) is exact
    // either way, so the bits are the same.
    ((x >> 40) as u32) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Bits 16..40 of a `u64` as a float uniformly in `[0, 1)`: the second
/// 24-bit field of a hash whose top 24 bits [`u64_to_unit_f32`] takes.
#[inline]
pub fn u64_low_to_unit_f32(x: u64) -> f32 {
    (((x >> 16) as u32) & 0x00ff_ffff) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// The sample generators (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// `independent`: one hash per call, no stratification.
    Independent,
    /// `stratified`: jittered `r x r` grids, count rounded up to a square.
    Stratified,
    /// `lhs`: Latin hypercube, `n` permuted strata per dimension.
    Lhs,
    /// `multijitter`: multi-jittered sampling (Chiu, Shirley and Wang 1994).
    Multijitter,
    /// `orthogonal`: orthogonal-array Latin hypercubes (Jarosz et al. 2019).
    Orthogonal,
    /// `halton`: Owen-scrambled Halton sequence.
    Halton,
    /// `sobol` (and Mitsuba's `ldsampler`): Owen-scrambled Sobol pairs (Burley 2020).
    Sobol,
}

/// The `<sampler type=…>` names this build accepts.
pub const SAMPLERS: &[&str] = &[
    "independent",
    "stratified",
    "lhs",
    "multijitter",
    "orthogonal",
    "halton",
    "sobol",
    "ldsampler",
];

impl SamplerKind {
    /// The kind behind a `<sampler type=…>` name.
    pub fn parse(name: &str) -> Result<SamplerKind, String> {
        Ok(match name {
            "independent" => SamplerKind::Independent,
            "stratified" => SamplerKind::Stratified,
            "lhs" => SamplerKind::Lhs,
            "multijitter" => SamplerKind::Multijitter,
            "orthogonal" => SamplerKind::Orthogonal,
            "halton" => SamplerKind::Halton,
            "sobol" | "ldsampler" => SamplerKind::Sobol,
            other => {
                return Err(format!(
                    "unknown sampler '{other}'; this build has: {}",
                    SAMPLERS.join(", ")
                ))
            }
        })
    }

    /// The `<sampler type=…>` name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Lhs => "lhs",
            SamplerKind::Multijitter => "multijitter",
            SamplerKind::Orthogonal => "orthogonal",
            SamplerKind::Halton => "halton",
            SamplerKind::Sobol => "sobol",
        }
    }

    /// Whether the kind takes Mitsuba's `jitter` parameter.
    fn has_jitter(self) -> bool {
        matches!(
            self,
            SamplerKind::Stratified
                | SamplerKind::Lhs
                | SamplerKind::Multijitter
                | SamplerKind::Orthogonal
        )
    }
}

/// The sample count that sampler `name` uses when asked for `spp`: Mitsuba's
/// rounding for `stratified` (up to a square) and `ldsampler` (up to a square
/// power of two: 4, 16, 64, ...), up to `m * ceil(spp / m)` with
/// `m = floor(sqrt(spp))` for `multijitter`, and `spp` for the others.
/// Saturates below `u32::MAX` (a pattern smaller than the count is then
/// repeated, which is still correct).
pub fn round_sample_count(name: &str, spp: u32) -> u32 {
    let r = rounded_count(name, spp);
    if r > u32::MAX as u64 {
        // Largest square (and m * k) below 2^32.
        match name {
            "multijitter" => 65535 * 65537,
            "orthogonal" => 65521 * 65521,
            _ => 65535 * 65535,
        }
    } else {
        r as u32
    }
}

/// The rounded count of [`round_sample_count`] before it saturates.
fn rounded_count(name: &str, spp: u32) -> u64 {
    let spp = spp.max(1) as u64;
    match name {
        "stratified" => {
            let r = ceil_sqrt(spp);
            r * r
        }
        "multijitter" => {
            let m = floor_sqrt(spp);
            m * spp.div_ceil(m)
        }
        "orthogonal" => {
            let r = orthogonal::resolution(spp);
            r * r
        }
        "ldsampler" => {
            let mut r = 2u64;
            while r * r < spp {
                r = (r + 1).next_power_of_two();
            }
            r * r
        }
        _ => spp,
    }
}

/// Refuse a count that sampler `name` cannot round up within 32 bits (a
/// rounding must never give fewer samples than asked for).
pub fn check_sample_count(name: &str, spp: u32) -> Result<(), String> {
    let r = rounded_count(name, spp);
    if r <= u32::MAX as u64 {
        return Ok(());
    }
    let largest = match name {
        "ldsampler" => 32768u64 * 32768,
        "multijitter" => 65535 * 65537,
        "orthogonal" => 65521 * 65521,
        _ => 65535 * 65535,
    };
    Err(format!(
        "sampler '{name}' would round {spp} samples per pixel up to {r}, beyond the largest \
         count 4294967295; ask for at most {largest}"
    ))
}

fn floor_sqrt(x: u64) -> u64 {
    let mut r = (x as f64).sqrt() as u64;
    while r * r > x {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= x {
        r += 1;
    }
    r.max(1)
}

fn ceil_sqrt(x: u64) -> u64 {
    let r = floor_sqrt(x);
    if r * r < x {
        r + 1
    } else {
        r
    }
}

/// Which sampler, with what seed, for how many samples per pixel: everything
/// a [`Sampler`] of one pixel and sample index needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplerConfig {
    kind: SamplerKind,
    seed: u64,
    pattern: u32,
    jitter: bool,
}

impl SamplerConfig {
    /// The independent sampler with `seed` (what [`Sampler::new`] gives).
    pub fn independent(seed: u64) -> SamplerConfig {
        SamplerConfig {
            kind: SamplerKind::Independent,
            seed,
            pattern: 1,
            jitter: true,
        }
    }

    /// `kind` for `spp` samples per pixel (rounded as
    /// [`round_sample_count`] rounds for the kind's own name), jittered.
    pub fn new(kind: SamplerKind, seed: u64, spp: u32) -> SamplerConfig {
        SamplerConfig {
            kind,
            seed,
            pattern: round_sample_count(kind.name(), spp),
            jitter: true,
        }
    }

    /// Mitsuba's `jitter = false`: stratum centres instead of jittered
    /// positions (stratified kinds only; the others ignore it).
    pub fn with_jitter(mut self, jitter: bool) -> SamplerConfig {
        self.jitter = jitter;
        self
    }

    /// The sequence behind the samples.
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// The seed every sample key starts from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Samples per pixel the pattern is built for (after rounding).
    pub fn sample_count(&self) -> u32 {
        self.pattern
    }

    /// The sample stream of sample `index` of pixel `pixel` (a linear index).
    #[inline]
    pub fn sampler(&self, pixel: u64, index: u64) -> Sampler {
        self.pixel(pixel).sampler(index)
    }

    /// The streams of every sample of pixel `pixel`: [`SamplerConfig::sampler`]
    /// with what depends on the pixel alone (its hashes, the pattern's
    /// sizes) computed once, for a caller that takes many samples of one
    /// pixel.
    #[inline]
    pub fn pixel(&self, pixel: u64) -> PixelSamplers {
        let n = self.pattern.max(1);
        let mode = match self.kind {
            SamplerKind::Independent => Mode::Independent,
            SamplerKind::Stratified => {
                let res = floor_sqrt(n as u64) as u32;
                Mode::Stratified {
                    n: res * res,
                    res,
                    jitter: self.jitter,
                }
            }
            SamplerKind::Lhs => Mode::Lhs {
                n,
                jitter: self.jitter,
            },
            SamplerKind::Multijitter => {
                let m = floor_sqrt(n as u64) as u32;
                let k = n.div_ceil(m);
                Mode::Multijitter {
                    n: m * k,
                    m,
                    k,
                    jitter: self.jitter,
                }
            }
            SamplerKind::Orthogonal => Mode::Orthogonal {
                s: floor_sqrt(n as u64) as u32,
                jitter: self.jitter,
            },
            SamplerKind::Halton => Mode::Halton,
            SamplerKind::Sobol => Mode::Sobol,
        };
        let key = if mode != Mode::Independent {
            mix64(mix64(self.seed ^ 0x5851_f42d_4c95_7f2d) ^ pixel)
        } else {
            0
        };
        PixelSamplers {
            mode,
            prefix: Sampler::pixel_prefix(self.seed, pixel),
            key,
        }
    }
}

/// The sample streams of one pixel ([`SamplerConfig::pixel`]): sample
/// `index`'s [`Sampler`] is the one [`SamplerConfig::sampler`] gives, bit
/// for bit, for one hash instead of three.
#[derive(Clone, Copy, Debug)]
pub struct PixelSamplers {
    mode: Mode,
    /// The first two hashes of the independent stream's key (seed, pixel).
    prefix: u64,
    /// Hash of (seed, pixel) of the patterned kinds; 0 for `independent`.
    key: u64,
}

impl PixelSamplers {
    /// The stream of sample `index` of this pixel.
    #[inline]
    pub fn sampler(&self, index: u64) -> Sampler {
        Sampler {
            mode: self.mode,
            base: mix64(self.prefix ^ index),
            key: self.key,
            index,
            dim: 0,
        }
    }
}

/// What `<sampler>` asked for, checked: the sampler, and the adaptive
/// sampling parameters it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerSetup {
    /// The sampler as built (kind, seed, rounded count, jitter).
    pub config: SamplerConfig,
    /// The type name as written (`ldsampler` stays `ldsampler` here).
    pub name: String,
    /// The sample count asked for, before rounding.
    pub requested: u32,
    /// `adaptive_threshold`: the relative standard error at which a pixel
    /// stops (see [`crate::render`]).
    pub adaptive_threshold: Option<f64>,
    /// `adaptive_min_samples`: samples a pixel takes before it may stop.
    pub adaptive_min_samples: Option<u32>,
}

/// Check a `<sampler>` element and build its sampler for `spp` samples per
/// pixel (the file's `sample_count` unless the caller overrides it) and the
/// caller's `seed` (plus the element's `seed` offset, as in Mitsuba).
/// Unknown types and parameters are errors that list what is accepted.
/// Errors name the place in the scene file of the parameter (or sampler)
/// they are about, when the spec came from a file.
pub fn setup_from_spec(spec: &SamplerSpec, seed: u64, spp: u32) -> Result<SamplerSetup, String> {
    setup_unlocated(spec, seed, spp).map_err(|e| spec.props.locate(&e).unwrap_or(e))
}

fn setup_unlocated(spec: &SamplerSpec, seed: u64, spp: u32) -> Result<SamplerSetup, String> {
    let kind = SamplerKind::parse(&spec.kind)?;
    let name = spec.kind.as_str();
    check_sample_count(name, spp)?;
    let mut known = vec!["seed", "adaptive_threshold", "adaptive_min_samples"];
    if kind.has_jitter() {
        known.push("jitter");
    }
    if kind == SamplerKind::Orthogonal {
        known.push("strength");
    }
    for k in spec.props.values.keys() {
        if !known.contains(&k.as_str()) {
            return Err(format!(
                "sampler '{name}' has no parameter '{k}'; it takes: sample_count, {}",
                known.join(", ")
            ));
        }
    }
    let err = |e: String| format!("sampler '{name}': {e}");
    let offset = spec.props.integer("seed", 0).map_err(err)?;
    let jitter = spec.props.boolean("jitter", true).map_err(err)?;
    let strength = spec.props.integer("strength", 2).map_err(err)?;
    if strength != 2 {
        return Err(format!(
            "sampler 'orthogonal': only strength 2 (Bose's construction) is supported, got {strength}"
        ));
    }
    let adaptive_threshold = match spec.props.get("adaptive_threshold") {
        None => None,
        Some(_) => {
            let t = spec.props.float("adaptive_threshold", 0.0).map_err(err)?;
            if !(t.is_finite() && t > 0.0) {
                return Err(format!(
                    "sampler '{name}': adaptive_threshold must be a positive number, got {t}"
                ));
            }
            Some(t)
        }
    };
    let adaptive_min_samples = match spec.props.get("adaptive_min_samples") {
        None => None,
        Some(_) => {
            let m = spec.props.integer("adaptive_min_samples", 0).map_err(err)?;
            if !(1..=u32::MAX as i64).contains(&m) {
                return Err(format!(
                    "sampler '{name}': adaptive_min_samples must be a positive integer, got {m}"
                ));
            }
            Some(m as u32)
        }
    };
    let config = SamplerConfig {
        kind,
        seed: seed.wrapping_add(offset as u64),
        pattern: round_sample_count(name, spp),
        jitter,
    };
    Ok(SamplerSetup {
        config,
        name: name.to_string(),
        requested: spp,
        adaptive_threshold,
        adaptive_min_samples,
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Independent,
    Stratified {
        n: u32,
        res: u32,
        jitter: bool,
    },
    Lhs {
        n: u32,
        jitter: bool,
    },
    Multijitter {
        n: u32,
        m: u32,
        k: u32,
        jitter: bool,
    },
    /// Bose's orthogonal array of index `s` (`s^2` samples).
    Orthogonal {
        s: u32,
        jitter: bool,
    },
    Halton,
    Sobol,
}

/// The sample stream of one sample of one pixel: dimension after dimension,
/// drawn by the integrator with [`Sampler::next_1d`] and
/// [`Sampler::next_2d`] (each call takes one or two dimensions).
#[derive(Clone, Debug)]
pub struct Sampler {
    mode: Mode,
    /// Hash of (seed, pixel, index): the independent stream, and the jitter.
    base: u64,
    /// Hash of (seed, pixel): permutations and scrambles.
    key: u64,
    index: u64,
    dim: u32,
}

impl Sampler {
    /// The independent sampler's stream of sample `index` of pixel `pixel`
    /// (a linear index): the seed's "fixed (random) sequence".
    pub fn new(seed: u64, pixel: u64, index: u64) -> Sampler {
        let base = mix64(Sampler::pixel_prefix(seed, pixel) ^ index);
        Sampler {
            mode: Mode::Independent,
            base,
            key: 0,
            index,
            dim: 0,
        }
    }

    /// What the independent stream's key hashes before the sample index:
    /// `mix64(mix64(seed ^ C) ^ pixel)` (one pixel's samples share it).
    #[inline(always)]
    fn pixel_prefix(seed: u64, pixel: u64) -> u64 {
        mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ pixel)
    }

    /// The hash of the independent stream's call at dimension `d`.
    #[inline(always)]
    fn hash_at(&self, d: u32) -> u64 {
        mix64(self.base ^ (d as u64).wrapping_mul(0xd1b5_4a32_d192_ed03))
    }

    /// Independent uniform for dimension `d` of this sample (what
    /// [`Sampler::next_1d`] gives at dimension `d`; random access, for the
    /// jitter of the patterned kinds and Halton's fallback).
    #[inline(always)]
    fn uniform(&self, d: u32) -> f32 {
        u64_to_unit_f32(self.hash_at(d))
    }

    #[inline]
    fn jitter(&self, d: u32, on: bool) -> f64 {
        if on {
            self.uniform(d) as f64
        } else {
            0.5
        }
    }

    /// Position within the pattern of `n` samples, and the hash that picks
    /// the permutation of dimension `d` of this pattern.
    #[inline]
    fn pattern(&self, n: u32, d: u32) -> (u32, u32) {
        let n = n.max(1) as u64;
        let block = self.index / n;
        let h = hash32(
            self.key ^ block.wrapping_mul(0x9e37_79b9_7f4a_7c15),
            d as u64,
        );
        ((self.index % n) as u32, h)
    }

    /// Jittered 1D strata: sample `j` of `n` takes stratum `permute(j)`.
    #[inline]
    fn stratum_1d(&self, n: u32, d: u32, jitter: bool) -> f32 {
        let (j, h) = self.pattern(n, d);
        let s = permute(j, n, h);
        f64_to_unit_f32((s as f64 + self.jitter(d, jitter)) / n as f64)
    }

    /// Dimension `d` of this sample of an orthogonal-array pattern of
    /// index `s` (see [`orthogonal`]): the row shuffled once per pixel (the
    /// hash of a dimension no call reaches), strata and sub-strata per
    /// dimension.
    #[inline]
    fn orthogonal_1d(&self, s: u32, d: u32, jitter: bool) -> f32 {
        let n = s * s;
        let (j, h_row) = self.pattern(n, u32::MAX);
        let i = permute(j, n, h_row);
        let (_, h) = self.pattern(n, d);
        let stratum = permute(orthogonal::bose_column(i, d, s), s, h);
        let sub = permute(
            orthogonal::bose_column(i, orthogonal::partner(d), s),
            s,
            hash32(h as u64, 1 << 40),
        );
        let sf = s as f64;
        f64_to_unit_f32((stratum as f64 + (sub as f64 + self.jitter(d, jitter)) / sf) / sf)
    }

    /// The shuffled Sobol index and the scramble seed of the call at `d`.
    #[inline]
    fn sobol_index(&self, d: u32) -> (u32, u64) {
        let seed = hash32(self.key ^ (self.index >> 32), d as u64);
        (
            owen_scramble_base2(self.index as u32, seed),
            seed as u64 ^ self.key,
        )
    }

    /// The next dimension, uniform in `[0, 1)`.
    #[inline(always)]
    pub fn next_1d(&mut self) -> f32 {
        // The independent stream (the default, and the one every path
        // vertex draws from) inline: one hash; the other kinds out of line.
        if self.mode == Mode::Independent {
            let d = self.dim;
            self.dim += 1;
            return self.uniform(d);
        }
        self.next_1d_patterned()
    }

    /// [`Sampler::next_1d`] of the kinds other than `independent`.
    #[inline(never)]
    fn next_1d_patterned(&mut self) -> f32 {
        let d = self.dim;
        self.dim += 1;
        match self.mode {
            Mode::Independent => self.uniform(d),
            Mode::Stratified { n, jitter, .. }
            | Mode::Lhs { n, jitter }
            | Mode::Multijitter { n, jitter, .. } => self.stratum_1d(n, d, jitter),
            Mode::Orthogonal { s, jitter } => self.orthogonal_1d(s, d, jitter),
            Mode::Halton => match PRIMES.get(d as usize) {
                Some(&b) => owen_radical_inverse(b, self.index, self.key ^ d as u64),
                None => self.uniform(d),
            },
            Mode::Sobol => {
                let (i, s) = self.sobol_index(d);
                u32_to_unit_f32(owen_scramble_base2(sobol(i, 0), hash32(s, 0)))
            }
        }
    }

    /// The next two dimensions.
    #[inline(always)]
    pub fn next_2d(&mut self) -> Vec2 {
        if self.mode == Mode::Independent {
            let d = self.dim;
            self.dim += 2;
            // One hash for both values: its top and next 24 bits.
            let h = self.hash_at(d);
            return Vec2::new(u64_to_unit_f32(h), u64_low_to_unit_f32(h));
        }
        self.next_2d_patterned()
    }

    /// [`Sampler::next_2d`] of the kinds other than `independent`.
    #[inline(never)]
    fn next_2d_patterned(&mut self) -> Vec2 {
        let d = self.dim;
        match self.mode {
            Mode::Independent | Mode::Lhs { .. } | Mode::Orthogonal { .. } | Mode::Halton => {
                let a = self.next_1d();
                let b = self.next_1d();
                Vec2::new(a, b)
            }
            Mode::Stratified { n, res, jitter } => {
                self.dim += 2;
                let (j, h) = self.pattern(n, d);
                let s = permute(j, n, h);
                let (cx, cy) = ((s % res) as f64, (s / res) as f64);
                let r = res as f64;
                Vec2::new(
                    f64_to_unit_f32((cx + self.jitter(d, jitter)) / r),
                    f64_to_unit_f32((cy + self.jitter(d + 1, jitter)) / r),
                )
            }
            Mode::Multijitter { n, m, k, jitter } => {
                // Multi-jittered (Chiu, Shirley and Wang 1994) with Kensler's
                // permutations: sample j takes cell (s % m, s / m) of an
                // m x k grid, s = permute(j); within it, the sub-stratum
                // along x is a permutation of the rows chosen per column, and
                // along y a permutation of the columns chosen per row, so
                // the n values of either axis fall one per 1D stratum.
                // (Kensler's "correlated" variant uses one permutation for
                // all columns; measured here it converged more slowly on
                // smooth integrands, N^-0.76 against N^-1.05.)
                self.dim += 2;
                let (j, p) = self.pattern(n, d);
                let s = permute(j, n, p.wrapping_mul(0x5163_3e2d));
                let (col, row) = (s % m, s / m);
                let sx = permute(col, m, hash32(p as u64, row as u64 | 1 << 40)) as f64;
                let sy = permute(row, k, hash32(p as u64, col as u64 | 2 << 40)) as f64;
                let (mf, kf) = (m as f64, k as f64);
                let x = (col as f64 + (sy + self.jitter(d, jitter)) / kf) / mf;
                let y = (row as f64 + (sx + self.jitter(d + 1, jitter)) / mf) / kf;
                Vec2::new(f64_to_unit_f32(x), f64_to_unit_f32(y))
            }
            Mode::Sobol => {
                self.dim += 2;
                let (i, s) = self.sobol_index(d);
                Vec2::new(
                    u32_to_unit_f32(owen_scramble_base2(sobol(i, 0), hash32(s, 0))),
                    u32_to_unit_f32(owen_scramble_base2(sobol(i, 1), hash32(s, 1))),
                )
            }
        }
    }

    /// The dimensions a diffuse path vertex draws, in the order the scalar
    /// `path` loop draws them: a 2D sample (the light), one dimension
    /// stepped over (the BSDF's lobe choice, which a one-lobe BSDF does not
    /// draw), a 2D sample (the BSDF direction) and a 1D sample (Russian
    /// roulette). The values, and the dimension after, of
    /// [`Sampler::next_2d`], [`Sampler::skip`]`(1)`, [`Sampler::next_2d`],
    /// [`Sampler::next_1d`] bit for bit, with the kind tested once.
    #[inline(always)]
    pub fn next_diffuse_vertex(&mut self) -> (Vec2, Vec2, f32) {
        if self.mode == Mode::Independent {
            let d = self.dim;
            self.dim = d.wrapping_add(6);
            let hl = self.hash_at(d);
            let hb = self.hash_at(d.wrapping_add(3));
            let hr = self.hash_at(d.wrapping_add(5));
            return (
                Vec2::new(u64_to_unit_f32(hl), u64_low_to_unit_f32(hl)),
                Vec2::new(u64_to_unit_f32(hb), u64_low_to_unit_f32(hb)),
                u64_to_unit_f32(hr),
            );
        }
        let ul = self.next_2d_patterned();
        self.skip(1);
        let ub = self.next_2d_patterned();
        (ul, ub, self.next_1d_patterned())
    }

    /// Step over `n` dimensions without drawing them: what `n` calls of
    /// [`Sampler::next_1d`] whose values are not used leave (every kind's
    /// value at a dimension depends only on the dimension, not on what was
    /// drawn before).
    #[inline(always)]
    pub fn skip(&mut self, n: u32) {
        self.dim += n;
    }

    /// How many dimensions have been drawn.
    pub fn dimension(&self) -> u32 {
        self.dim
    }
}

#[cfg(test)]
mod tests;
