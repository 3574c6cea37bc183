//! The compact photon of the seed (slide 59):
//!
//! ```text
//! struct photon = { float position[3]; rgbe power; char phi, theta; short flags; }
//! ```
//!
//! 20 bytes: the position as three `f32`, the power in Ward's shared-exponent
//! RGBE (4 bytes), the direction as two quantised spherical angles (Jensen,
//! *Realistic Image Synthesis Using Photon Mapping*, 2001, §6.3), and 16 bits
//! of flags of which the kd-tree owns the two lowest (the split axis) and the
//! other 14 are free for the user (see [`FLAG_USER_MASK`]).
//!
//! # Power: RGBE
//!
//! [`rgbe_encode`] follows Ward, "Real Pixels" (*Graphics Gems II*, 1991) and
//! Radiance's `setcolr`/`colr_color`: with `v` the largest channel written as
//! `v = m 2^e`, `m` in `[0.5, 1)`, every channel is stored as the byte
//! `floor(c 2^(8-e))` and the exponent as the byte `e + 128`; decoding puts
//! each channel at the centre of its quantum, `(byte + 0.5) 2^(e-8)`.
//!
//! *Error bound.* Each channel is off by at most half a quantum, `2^(e-9)`,
//! and the largest channel is at least `2^(e-1)`, so every channel's absolute
//! error is at most `2^-8 = 1/256` of the largest channel. A channel much
//! smaller than the largest therefore keeps no relative precision: below
//! `1/256` of the largest it decodes to half a quantum (this is the price of
//! the shared exponent, and is why a zero channel next to a non-zero one
//! decodes to a small positive value, at most `1/256` of the largest).
//!
//! *Range.* Exponents `e` in `[-127, 127]` are stored. A largest channel
//! below `2^-128` (about `2.9e-39`, so every denormal below that) flushes to
//! black; one at or above `2^127` (about `1.7e38`) is scaled down, all
//! channels by the same factor so the colour's ratios are kept, to the largest
//! representable value `255.5 * 2^119` (about `1.7e38`). Inputs that are not
//! a power are made safe before encoding: NaN and negative channels (and
//! `-inf`) count as `0`, `+inf` as `f32::MAX`. No input panics, and every
//! decoded value is finite and non-negative.
//!
//! # Direction: two bytes
//!
//! [`encode_direction`] stores `theta = acos(z)` and `phi = atan2(y, x)` each
//! in 256 steps (Jensen's scheme); [`decode_direction`] reads precomputed
//! sine and cosine tables at the *centre* of each step (Jensen reads them at
//! the lower edge; the centre halves the error). `theta` steps are `pi/256`
//! wide and `phi` steps `2 pi/256`, so the decoded angles are within `pi/512`
//! and `pi/256` of the true ones, and the angle between the true and decoded
//! directions is at most `2 asin(sqrt(sin^2(pi/1024) + sin^2(pi/512)))`
//! `~= 0.01372 rad ~= 0.79 degrees` (haversine bound with
//! `sin theta sin theta' <= 1`); near the poles the `phi` error shrinks with
//! `sin theta`. At the poles themselves `phi` is meaningless and the decoded
//! direction is `pi/512` from the pole.
//!
//! The encoder finds the two steps without `acos` or `atan2`, by binary
//! searches in tables of the step edges (see [`encode_direction`]); the
//! stored bytes mean what they meant before, so saved photon maps decode
//! as they did.

use std::f32::consts::PI;
use std::sync::OnceLock;

use glam::Vec3;

/// Bits of [`Photon::flags`] that the kd-tree owns: the split axis of the
/// node (0, 1, 2 for x, y, z) or [`FLAG_LEAF`] for a node without children.
/// [`super::kdtree::PhotonMap::build`] overwrites them and leaves the others.
pub const FLAG_AXIS_MASK: u16 = 0b11;

/// Value of the axis bits of a photon that has no children in the tree.
pub const FLAG_LEAF: u16 = 0b11;

/// Bits of [`Photon::flags`] free for the user: bits 2 to 15 (14 bits), kept
/// as they are by the kd-tree build. For example `1 << 2` as a "caustic" bit.
pub const FLAG_USER_MASK: u16 = !FLAG_AXIS_MASK;

/// A photon as stored in the photon map: 20 bytes (see the module docs).
///
/// `position` is public so that a kd-tree can read it without decoding; the
/// power, direction and flags are reached through the methods.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Photon {
    /// Where the photon hit, in world space.
    pub position: [f32; 3],
    /// Shared-exponent RGBE power: mantissas r, g, b and the exponent + 128.
    power: [u8; 4],
    /// Polar angle of the travel direction from +z, in 256 steps of `pi/256`.
    theta: u8,
    /// Azimuth of the travel direction from +x toward +y, in 256 steps of
    /// `2 pi/256`.
    phi: u8,
    /// Bits 0-1: kd-tree split axis (owned by the tree); bits 2-15: user.
    flags: u16,
}

const _: () = assert!(std::mem::size_of::<Photon>() == 20);

impl Photon {
    /// A photon at `position` carrying `power` (RGB flux), which was
    /// travelling along `direction` when it hit the surface (the direction
    /// need not be normalised; a zero or NaN direction is stored as +z).
    /// The flags start at 0.
    pub fn new(position: Vec3, power: Vec3, direction: Vec3) -> Photon {
        let (theta, phi) = encode_direction(direction);
        Photon {
            position: position.to_array(),
            power: rgbe_encode(power),
            theta,
            phi,
            flags: 0,
        }
    }

    /// The `position` field as a vector.
    #[inline]
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    /// The decoded RGBE power (finite and non-negative; see the module docs
    /// for the error bound).
    #[inline]
    pub fn power(&self) -> Vec3 {
        rgbe_decode(self.power)
    }

    /// The decoded unit travel direction (within about 0.79 degrees of the
    /// one given to [`Photon::new`]). The direction the light *came from* is
    /// `-direction()`.
    #[inline]
    pub fn direction(&self) -> Vec3 {
        decode_direction(self.theta, self.phi)
    }

    /// All 16 flag bits: bits 0-1 are the kd-tree's ([`FLAG_AXIS_MASK`]),
    /// bits 2-15 the user's ([`FLAG_USER_MASK`]).
    #[inline]
    pub fn flags(&self) -> u16 {
        self.flags
    }

    /// Sets all 16 flag bits. Bits 0-1 are overwritten by the kd-tree build,
    /// so only [`FLAG_USER_MASK`] bits survive into a photon map.
    #[inline]
    pub fn set_flags(&mut self, f: u16) {
        self.flags = f;
    }

    /// The raw RGBE bytes of the power.
    #[inline]
    pub fn power_rgbe(&self) -> [u8; 4] {
        self.power
    }

    /// The raw direction bytes `(theta, phi)`.
    #[inline]
    pub fn direction_bytes(&self) -> (u8, u8) {
        (self.theta, self.phi)
    }

    /// The 20 bytes of the photon (position little-endian, then power,
    /// theta, phi, flags little-endian): a canonical form for comparing
    /// stored photon maps byte for byte.
    pub fn to_bytes(&self) -> [u8; 20] {
        let mut b = [0u8; 20];
        for (i, c) in self.position.iter().enumerate() {
            b[4 * i..4 * i + 4].copy_from_slice(&c.to_le_bytes());
        }
        b[12..16].copy_from_slice(&self.power);
        b[16] = self.theta;
        b[17] = self.phi;
        b[18..20].copy_from_slice(&self.flags.to_le_bytes());
        b
    }

    /// The photon of [`Photon::to_bytes`].
    pub fn from_bytes(b: [u8; 20]) -> Photon {
        let f = |i: usize| f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Photon {
            position: [f(0), f(4), f(8)],
            power: [b[12], b[13], b[14], b[15]],
            theta: b[16],
            phi: b[17],
            flags: u16::from_le_bytes([b[18], b[19]]),
        }
    }

    /// The kd-tree bits of the flags: split axis 0-2, or [`FLAG_LEAF`].
    #[inline]
    pub(crate) fn axis_bits(&self) -> u16 {
        self.flags & FLAG_AXIS_MASK
    }

    #[inline]
    pub(crate) fn set_axis_bits(&mut self, axis: u16) {
        self.flags = (self.flags & FLAG_USER_MASK) | (axis & FLAG_AXIS_MASK);
    }
}

/// `2^e` as f64, for `e` in the normal range of f64.
#[inline]
fn exp2i(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// Largest exponent byte's `e` (`byte - 128`).
const RGBE_E_MAX: i32 = 127;
/// Smallest non-zero exponent byte's `e`.
const RGBE_E_MIN: i32 = -127;

/// Ward's shared-exponent RGBE encoding of a non-negative colour (see the
/// module docs for the bound, the range and what non-power inputs become).
pub fn rgbe_encode(c: Vec3) -> [u8; 4] {
    // Make the input a power: NaN and negatives to 0, +inf to f32::MAX.
    let safe = |x: f32| -> f64 {
        if x > 0.0 {
            x.min(f32::MAX) as f64
        } else {
            0.0
        }
    };
    let mut rgb = [safe(c.x), safe(c.y), safe(c.z)];
    let v = rgb[0].max(rgb[1]).max(rgb[2]);
    if !(v > 0.0) {
        return [0; 4];
    }
    // frexp in f64 (exact for every f32, denormals included): v = m 2^e,
    // m in [0.5, 1).
    let mut e = ((v.to_bits() >> 52) & 0x7ff) as i32 - 1022;
    if e < RGBE_E_MIN {
        return [0; 4];
    }
    if e > RGBE_E_MAX {
        // Saturate: scale every channel by the same factor so that the
        // largest becomes just under 2^127.
        let s = (255.0 / 256.0) * exp2i(RGBE_E_MAX) / v;
        for x in rgb.iter_mut() {
            *x *= s;
        }
        e = RGBE_E_MAX;
    }
    let scale = exp2i(8 - e);
    // `x * scale` is in [0, 256) (every channel is at most the largest,
    // which is below 2^e), so truncation is the floor, and `as` saturates
    // besides: no libm `floor` call (baseline x86-64 has no rounding
    // instruction), the same bytes.
    let q = |x: f64| -> u8 { (x * scale) as u8 };
    [q(rgb[0]), q(rgb[1]), q(rgb[2]), (e + 128) as u8]
}

/// Decodes [`rgbe_encode`]'s bytes: each channel at the centre of its
/// quantum, `(byte + 0.5) 2^(e-8)`; exponent byte 0 is black. Always finite
/// and non-negative.
#[inline]
pub fn rgbe_decode(e: [u8; 4]) -> Vec3 {
    if e[3] == 0 {
        return Vec3::ZERO;
    }
    let f = exp2i(e[3] as i32 - (128 + 8));
    let d = |b: u8| ((b as f64 + 0.5) * f) as f32;
    Vec3::new(d(e[0]), d(e[1]), d(e[2]))
}

/// cos and sin of the centres of the 256 theta steps and 256 phi steps
/// (the decoder's), and the cell edges the encoder compares against.
struct DirTables {
    cos_theta: [f32; 256],
    sin_theta: [f32; 256],
    cos_phi: [f32; 256],
    sin_phi: [f32; 256],
    /// `cos(k pi/256)`, `k = 0..256`: the lower theta edges (descending).
    theta_edge: [f32; 256],
    /// `cos(j pi/128)` and `sin(j pi/128)`, `j = 0..128`: the lower phi
    /// edges of the upper half plane.
    phi_edge_cos: [f32; 128],
    phi_edge_sin: [f32; 128],
}

fn dir_tables() -> &'static DirTables {
    static TABLES: OnceLock<DirTables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut t = DirTables {
            cos_theta: [0.0; 256],
            sin_theta: [0.0; 256],
            cos_phi: [0.0; 256],
            sin_phi: [0.0; 256],
            theta_edge: [0.0; 256],
            phi_edge_cos: [0.0; 128],
            phi_edge_sin: [0.0; 128],
        };
        for i in 0..256 {
            let th = (i as f64 + 0.5) * std::f64::consts::PI / 256.0;
            let ph = (i as f64 + 0.5) * 2.0 * std::f64::consts::PI / 256.0;
            t.cos_theta[i] = th.cos() as f32;
            t.sin_theta[i] = th.sin() as f32;
            t.cos_phi[i] = ph.cos() as f32;
            t.sin_phi[i] = ph.sin() as f32;
            t.theta_edge[i] = (i as f64 * std::f64::consts::PI / 256.0).cos() as f32;
        }
        for j in 0..128 {
            let a = j as f64 * std::f64::consts::PI / 128.0;
            t.phi_edge_cos[j] = a.cos() as f32;
            t.phi_edge_sin[j] = a.sin() as f32;
        }
        t
    })
}

/// Quantises a direction to `(theta, phi)` bytes: `theta = acos(z)` in 256
/// steps over `[0, pi]`, `phi = atan2(y, x)` in 256 steps over `[0, 2 pi)`.
/// The direction is normalised first; a zero, infinite or NaN direction
/// encodes as +z's `(0, 0)`.
///
/// No trigonometry (issue 11: `acos` and `atan2` were half the cost of
/// packing a photon): theta is the last edge `cos(k pi/256) >= z`, found by
/// an 8-step binary search in a table of the edges; phi, after a half turn
/// that brings `y` to `y >= 0` (adding 128 steps), is the last edge angle
/// `a_j = j pi/128` with `sin(phi - a_j) > 0`, i.e. with
/// `y cos a_j - x sin a_j` positive (or 0 if none), a 7-step search with
/// two products per step. The cells are those of [`encode_direction_trig`]
/// (the definition) except where a direction lies within the f32 rounding
/// of the tables (~1e-7 rad) of a cell edge, where either neighbour may be
/// chosen; the decoded direction's error bound is the same (tested).
pub fn encode_direction(d: Vec3) -> (u8, u8) {
    let d = d.normalize_or_zero();
    if d == Vec3::ZERO {
        return (0, 0);
    }
    let t = dir_tables();
    let z = d.z.clamp(-1.0, 1.0);
    let mut k = 0usize;
    for step in [128, 64, 32, 16, 8, 4, 2, 1] {
        if z <= t.theta_edge[(k + step) & 255] {
            k += step;
        }
    }
    let (x, y, base) = if d.y < 0.0 {
        (-d.x, -d.y, 128usize)
    } else {
        (d.x, d.y, 0)
    };
    let mut j = 0usize;
    for step in [64, 32, 16, 8, 4, 2, 1] {
        let i = (j + step) & 127;
        if y * t.phi_edge_cos[i] - x * t.phi_edge_sin[i] > 0.0 {
            j = i;
        }
    }
    (k as u8, (base + j) as u8)
}

/// [`encode_direction`] by its definition, with `acos` and `atan2` (the
/// encoder before issue 11; kept as the reference the table search is
/// tested against).
pub fn encode_direction_trig(d: Vec3) -> (u8, u8) {
    let d = d.normalize_or_zero();
    if d == Vec3::ZERO {
        return (0, 0);
    }
    let theta = d.z.clamp(-1.0, 1.0).acos() * (256.0 / PI);
    let mut phi = d.y.atan2(d.x) * (128.0 / PI);
    if phi < 0.0 {
        phi += 256.0;
    }
    // `as` saturates (and maps NaN to 0); `& 255` wraps phi = 256 to 0.
    (
        (theta as i32).clamp(0, 255) as u8,
        ((phi as i32) & 255) as u8,
    )
}

/// The unit direction at the centre of the `(theta, phi)` cell, from the
/// precomputed tables.
#[inline]
pub fn decode_direction(theta: u8, phi: u8) -> Vec3 {
    let t = dir_tables();
    let st = t.sin_theta[theta as usize];
    Vec3::new(
        st * t.cos_phi[phi as usize],
        st * t.sin_phi[phi as usize],
        t.cos_theta[theta as usize],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampler;

    fn rand3(seed: u64, i: u64) -> Vec3 {
        let mut s = Sampler::new(seed, i, 0);
        Vec3::new(s.next_1d(), s.next_1d(), s.next_1d())
    }

    #[test]
    fn photon_is_20_bytes() {
        assert_eq!(std::mem::size_of::<Photon>(), 20);
        assert_eq!(std::mem::align_of::<Photon>(), 4);
    }

    /// Every channel within 1/256 of the largest channel: half a quantum
    /// `2^(e-9)` against a largest channel of at least `2^(e-1)`.
    fn assert_rgbe_bound(c: Vec3) {
        let d = rgbe_decode(rgbe_encode(c));
        let v = c.max_element();
        let err = (d - c).abs().max_element();
        assert!(
            err <= v / 256.0 * (1.0 + 1e-6),
            "c={c:?} decoded={d:?} err={err} bound={}",
            v / 256.0
        );
    }

    #[test]
    fn rgbe_round_trip_within_1_256_of_largest_channel() {
        for i in 0..20_000u64 {
            let u = rand3(1, i);
            // Magnitudes over 2^-60..2^60, channels independent.
            let scale = (2.0f32).powf((u.x - 0.5) * 120.0);
            let c = rand3(2, i) * scale;
            assert_rgbe_bound(c);
        }
        // The worst case for the largest channel: just under a power of 2.
        for e in -100..100 {
            let v = (2.0f32).powi(e);
            assert_rgbe_bound(Vec3::new(v * 0.999_999, v * 0.5, v * 0.25));
            assert_rgbe_bound(Vec3::splat(v));
        }
    }

    /// The truncating quantiser gives the bytes of the `floor` and clamp it
    /// replaced (issue 11), over random colours across 2^-140..2^140,
    /// powers of two and the saturating and non-power inputs.
    #[test]
    fn rgbe_bytes_are_the_floor_quantisers() {
        fn with_floor(c: Vec3) -> [u8; 4] {
            let safe = |x: f32| -> f64 {
                if x > 0.0 {
                    x.min(f32::MAX) as f64
                } else {
                    0.0
                }
            };
            let mut rgb = [safe(c.x), safe(c.y), safe(c.z)];
            let v = rgb[0].max(rgb[1]).max(rgb[2]);
            if !(v > 0.0) {
                return [0; 4];
            }
            let mut e = ((v.to_bits() >> 52) & 0x7ff) as i32 - 1022;
            if e < RGBE_E_MIN {
                return [0; 4];
            }
            if e > RGBE_E_MAX {
                let s = (255.0 / 256.0) * exp2i(RGBE_E_MAX) / v;
                for x in rgb.iter_mut() {
                    *x *= s;
                }
                e = RGBE_E_MAX;
            }
            let scale = exp2i(8 - e);
            let q = |x: f64| -> u8 { (x * scale).floor().clamp(0.0, 255.0) as u8 };
            [q(rgb[0]), q(rgb[1]), q(rgb[2]), (e + 128) as u8]
        }
        let mut cases = vec![
            Vec3::ZERO,
            Vec3::splat(f32::MAX),
            Vec3::new(f32::INFINITY, 1.0, f32::NAN),
            Vec3::new(-1.0, 2.0, -0.0),
            Vec3::splat(2.0f32.powi(-127)),
            Vec3::splat(f32::from_bits(1)),
        ];
        for e in -130..128 {
            let v = 2.0f32.powi(e);
            cases.push(Vec3::new(v, v * 0.999_999, v * 0.5));
            cases.push(Vec3::new(v * 0.999_999, v, 0.0));
        }
        for i in 0..100_000u64 {
            let u = rand3(3, i);
            cases.push(rand3(4, i) * (2.0f32).powf((u.x - 0.5) * 280.0));
        }
        for c in cases {
            assert_eq!(rgbe_encode(c), with_floor(c), "{c:?}");
        }
    }

    #[test]
    fn rgbe_zero_and_extremes() {
        assert_eq!(rgbe_encode(Vec3::ZERO), [0; 4]);
        assert_eq!(rgbe_decode([0; 4]), Vec3::ZERO);
        // Exponent byte 0 is black whatever the mantissas.
        assert_eq!(rgbe_decode([255, 17, 3, 0]), Vec3::ZERO);
        for v in [1e-30f32, 1e30, 1e-38, 3e-39, 1e38, 1.7e38] {
            assert_rgbe_bound(Vec3::new(v, v * 0.5, v * 0.01));
        }
        // Saturation at and above 2^127: ratios kept, finite, near 1.7e38.
        for v in [f32::MAX, 2.0f32.powi(127), f32::INFINITY] {
            let d = rgbe_decode(rgbe_encode(Vec3::new(v, 0.0, 0.0)));
            assert!(d.is_finite(), "{v} -> {d:?}");
            assert!(d.x > 1.69e38 && d.x < 1.71e38, "{v} -> {d:?}");
            assert!(d.y <= d.x / 256.0);
            let d = rgbe_decode(rgbe_encode(Vec3::new(f32::MAX, f32::MAX / 2.0, 0.0)));
            assert!((d.y / d.x - 0.5).abs() <= 1.0 / 256.0, "{d:?}");
        }
        // Denormals: flushed to black below 2^-128, kept (within the bound)
        // above it.
        let tiny = f32::from_bits(1); // 1.4e-45
        assert_eq!(rgbe_encode(Vec3::splat(tiny)), [0; 4]);
        assert_eq!(rgbe_encode(Vec3::splat(1e-40)), [0; 4]);
        let sub = 2.0f32.powi(-127); // a denormal, in range
        assert!(sub.is_subnormal());
        assert_rgbe_bound(Vec3::new(sub, sub * 0.5, 0.0));
        assert_ne!(rgbe_encode(Vec3::splat(sub))[3], 0);
    }

    #[test]
    fn rgbe_non_power_inputs_are_safe() {
        let cases = [
            Vec3::splat(f32::NAN),
            Vec3::new(f32::NAN, 1.0, 2.0),
            Vec3::new(-1.0, 2.0, -0.0),
            Vec3::splat(f32::NEG_INFINITY),
            Vec3::new(f32::INFINITY, 1.0, f32::NAN),
            Vec3::splat(-f32::MAX),
        ];
        for c in cases {
            let d = rgbe_decode(rgbe_encode(c));
            assert!(d.is_finite() && d.min_element() >= 0.0, "{c:?} -> {d:?}");
        }
        // NaN and negative channels count as 0.
        let d = rgbe_decode(rgbe_encode(Vec3::new(f32::NAN, 1.0, -5.0)));
        assert!(d.x <= 1.0 / 256.0 && (d.y - 1.0).abs() <= 1.0 / 256.0 && d.z <= 1.0 / 256.0);
        assert_eq!(rgbe_encode(Vec3::splat(f32::NAN)), [0; 4]);
        assert_eq!(rgbe_encode(Vec3::splat(-1.0)), [0; 4]);
        // Every byte pattern decodes to something finite and non-negative.
        for e in 0..=255u8 {
            for m in [0u8, 1, 128, 255] {
                let d = rgbe_decode([m, 255, 0, e]);
                assert!(d.is_finite() && d.min_element() >= 0.0);
            }
        }
    }

    #[test]
    fn rgbe_unequal_channels() {
        // The largest channel keeps 1/256 relative precision; a channel of
        // at least 1/8 of it keeps its ratio to within 1/32 (1/256 / (1/8));
        // a channel far below 1/256 of it decodes to at most half a quantum.
        for (i, c) in [
            Vec3::new(1.0, 1e-3, 1e-6),
            Vec3::new(1e-6, 1.0, 0.2),
            Vec3::new(3e5, 0.5e5, 7.0),
            Vec3::new(0.0, 0.0, 1.0),
        ]
        .into_iter()
        .enumerate()
        {
            assert_rgbe_bound(c);
            let d = rgbe_decode(rgbe_encode(c));
            let v = c.max_element();
            for ch in 0..3 {
                if c[ch] >= v / 8.0 {
                    let r = d[ch] / c[ch];
                    assert!(
                        (r - 1.0).abs() <= 1.0 / 32.0,
                        "case {i} ch {ch}: {c:?} -> {d:?}"
                    );
                } else if c[ch] < v / 1024.0 {
                    assert!(d[ch] <= v / 256.0, "case {i} ch {ch}: {c:?} -> {d:?}");
                }
            }
        }
        // Ordering of channels is kept up to a quantum.
        let d = rgbe_decode(rgbe_encode(Vec3::new(0.75, 0.5, 0.25)));
        assert!(d.x > d.y && d.y > d.z);
    }

    /// Angle between unit vectors in f64 via atan2 (accurate for small
    /// angles, unlike acos of the dot product).
    fn angle(a: Vec3, b: Vec3) -> f64 {
        let a = a.as_dvec3().normalize();
        let b = b.as_dvec3().normalize();
        a.cross(b).length().atan2(a.dot(b))
    }

    /// `2 asin(sqrt(sin^2(dtheta/2) + sin^2(dphi/2)))` with the half-step
    /// errors `dtheta = pi/512`, `dphi = pi/256`.
    fn direction_bound() -> f64 {
        use std::f64::consts::PI;
        let h = (PI / 1024.0).sin().powi(2) + (PI / 512.0).sin().powi(2);
        2.0 * h.sqrt().asin()
    }

    #[test]
    fn direction_round_trip_error_bound() {
        let bound = direction_bound();
        assert!((bound - 0.01372).abs() < 1e-4, "bound {bound}");
        // f32 tables and the f32 atan2/acos of the encoder add ~1e-6 rad.
        let tol = bound + 2e-6;
        let mut worst = 0.0f64;
        for i in 0..200_000u64 {
            let mut s = Sampler::new(7, i, 0);
            let z = 2.0 * s.next_1d() - 1.0;
            let ph = 2.0 * PI * s.next_1d();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let d = Vec3::new(r * ph.cos(), r * ph.sin(), z);
            let (t, p) = encode_direction(d);
            let e = decode_direction(t, p);
            assert!((e.length() - 1.0).abs() < 1e-6);
            let a = angle(d, e);
            worst = worst.max(a);
            assert!(a <= tol, "d={d:?} -> ({t},{p}) -> {e:?}: {a} > {tol}");
        }
        // The sample comes close to the bound (it is tight).
        assert!(worst > 0.9 * bound, "worst {worst}, bound {bound}");
        // Unnormalised input is normalised first.
        let (t, p) = encode_direction(Vec3::new(3.0, -4.0, 1.0));
        assert!(angle(Vec3::new(3.0, -4.0, 1.0), decode_direction(t, p)) <= tol);
    }

    /// The table search picks the cells of the `acos`/`atan2` definition
    /// except within the tables' f32 rounding of a cell edge, where it may
    /// pick the neighbour: over 10^6 random directions (and directions
    /// placed on the edges themselves) every difference is one step in
    /// theta or phi (mod 256), and the direction is within 1e-6 rad of
    /// that edge (f32 rounding of the edge tables, of `acos`/`atan2` and
    /// of the products is ~1e-7 rad; 1e-6 leaves a margin of 10).
    #[test]
    fn table_encoder_is_the_trig_definition_off_the_edges() {
        use std::f64::consts::PI as PI64;
        let check = |d: Vec3| -> u32 {
            let (a, b) = (encode_direction(d), encode_direction_trig(d));
            if a == b {
                return 0;
            }
            let d = d.as_dvec3().normalize();
            let theta = d.z.clamp(-1.0, 1.0).acos();
            let phi = d.y.atan2(d.x).rem_euclid(2.0 * PI64);
            let step = |x: u8, y: u8| x.wrapping_sub(y).min(y.wrapping_sub(x));
            // At the poles themselves phi is meaningless (either encoder
            // may say anything there; the decoded error is pi/512 anyway).
            let pole = theta.sin() < 1e-6;
            assert!(step(a.0, b.0) <= 1, "{d:?}: {a:?} vs {b:?}");
            assert!(pole || step(a.1, b.1) <= 1, "{d:?}: {a:?} vs {b:?}");
            if a.0 != b.0 {
                let edge = a.0.max(b.0) as f64 * PI64 / 256.0;
                assert!(
                    (theta - edge).abs() < 1e-6,
                    "{d:?}: theta {theta} edge {edge}"
                );
            }
            if a.1 != b.1 && !pole {
                let e = a.1.max(b.1) as f64;
                let e = if a.1.min(b.1) == 0 && a.1.max(b.1) == 255 {
                    256.0
                } else {
                    e
                };
                let edge = e * PI64 / 128.0;
                let dist = (phi - edge)
                    .abs()
                    .min((phi - edge + 2.0 * PI64).abs())
                    .min((phi - edge - 2.0 * PI64).abs());
                // Near the poles phi's rounding grows as 1/sin(theta).
                assert!(dist * theta.sin() < 1e-6, "{d:?}: phi {phi} edge {edge}");
            }
            1
        };
        let mut random = 0;
        for i in 0..1_000_000u64 {
            let mut s = Sampler::new(9, i, 0);
            let z = 2.0 * s.next_1d() - 1.0;
            let ph = 2.0 * PI * s.next_1d();
            let r = (1.0 - z * z).max(0.0).sqrt();
            random += check(Vec3::new(r * ph.cos(), r * ph.sin(), z));
        }
        // On the edges: every theta and phi edge, a few directions each.
        for k in 0..=256 {
            for j in 0..=256 {
                if j % 16 != 0 && k % 16 != 0 {
                    continue;
                }
                let (th, ph) = (k as f64 * PI64 / 256.0, j as f64 * PI64 / 128.0);
                let _ = check(Vec3::new(
                    (th.sin() * ph.cos()) as f32,
                    (th.sin() * ph.sin()) as f32,
                    th.cos() as f32,
                ));
            }
        }
        // Directions near edges are rare: the cells agree almost always.
        assert!(random < 200, "{random} of 10^6 random directions differ");
    }

    #[test]
    fn direction_poles_axes_and_degenerate_input() {
        let tol = direction_bound() + 2e-6;
        for d in [
            Vec3::Z,
            Vec3::NEG_Z,
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::new(1e-7, 0.0, 1.0),
            Vec3::new(-1e-7, -1e-7, -1.0),
            Vec3::new(-1.0, -1e-9, 0.0), // phi just below pi: wraps correctly
            Vec3::new(1.0, -1e-9, 0.0),  // phi just below 2 pi
        ] {
            let (t, p) = encode_direction(d);
            let a = angle(d, decode_direction(t, p));
            assert!(a <= tol, "{d:?} -> ({t},{p}): {a}");
        }
        // At the poles the error is the half theta step, pi/512.
        let (t, _) = encode_direction(Vec3::Z);
        assert_eq!(t, 0);
        let (t, _) = encode_direction(Vec3::NEG_Z);
        assert_eq!(t, 255);
        assert!((angle(Vec3::Z, decode_direction(0, 77)) - (PI as f64) / 512.0).abs() < 1e-6);
        // Degenerate input: no panic, stored as +z.
        for d in [
            Vec3::ZERO,
            Vec3::splat(f32::NAN),
            Vec3::new(f32::INFINITY, 0.0, 0.0),
        ] {
            assert_eq!(encode_direction(d), (0, 0));
        }
    }

    #[test]
    fn photon_accessors_and_flags() {
        let mut ph = Photon::new(
            Vec3::new(1.0, -2.0, 3.5),
            Vec3::new(0.5, 0.25, 0.125),
            Vec3::new(0.0, -1.0, 0.0),
        );
        assert_eq!(ph.position(), Vec3::new(1.0, -2.0, 3.5));
        assert!(
            (ph.power() - Vec3::new(0.5, 0.25, 0.125))
                .abs()
                .max_element()
                <= 0.5 / 256.0
        );
        assert!(angle(ph.direction(), Vec3::NEG_Y) <= direction_bound() + 2e-6);
        assert_eq!(ph.flags(), 0);
        ph.set_flags(0xffff);
        assert_eq!(ph.flags(), 0xffff);
        ph.set_axis_bits(1);
        assert_eq!(ph.flags(), FLAG_USER_MASK | 1);
        assert_eq!(ph.axis_bits(), 1);
        assert_eq!(FLAG_USER_MASK.count_ones(), 14);
        let b = ph.to_bytes();
        assert_eq!(&b[0..4], &1.0f32.to_le_bytes());
        assert_eq!(&b[18..20], &(FLAG_USER_MASK | 1).to_le_bytes());
    }
}
