//! A bucket's squared distances to the query: the inner loop of every
//! photon-map query, compiled for the baseline, AVX2 and AVX-512 and chosen
//! at run time (`multiversion`), as the wavefront kernel is.
//!
//! Every version computes the same bits: `dx * dx + dy * dy + dz * dz` per
//! photon, the same operations in the same order on wider registers (no
//! FMA: it is not enabled, and Rust never contracts a product and a sum),
//! so a query finds the same photons on every machine
//! (test `versions_agree`).

use super::BUCKET_MAX;

/// Squared distances from `q` to the bucket photons `(xs, ys, zs)` (f32
/// bits) into `d2[..xs.len()]`, as bits, and the least of them (`u32::MAX`
/// for an empty bucket).
///
/// The bits of a squared distance order as the distances do: it is a sum of
/// squares of finite differences (the query and the photons are finite),
/// so `+0`, positive or `+inf`, never negative or NaN.
#[inline]
pub(super) fn bucket_d2(
    q: [f32; 3],
    xs: &[u32],
    ys: &[u32],
    zs: &[u32],
    d2: &mut [u32; BUCKET_MAX],
) -> u32 {
    bucket_d2_dispatched(q, xs, ys, zs, d2)
}

/// [`bucket_d2_body`] for AVX-512 (F, BW, DQ, VL), AVX2 (x86-64-v3 without
/// FMA) and the baseline.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512dq+avx512vl+avx2+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx2+bmi1+bmi2+lzcnt+popcnt"
))]
fn bucket_d2_dispatched(
    q: [f32; 3],
    xs: &[u32],
    ys: &[u32],
    zs: &[u32],
    d2: &mut [u32; BUCKET_MAX],
) -> u32 {
    bucket_d2_body(q, xs, ys, zs, d2)
}

#[inline(always)]
fn bucket_d2_body(
    q: [f32; 3],
    xs: &[u32],
    ys: &[u32],
    zs: &[u32],
    d2: &mut [u32; BUCKET_MAX],
) -> u32 {
    let mut least = u32::MAX;
    for (((d, &x), &y), &z) in d2.iter_mut().zip(xs).zip(ys).zip(zs) {
        let dx = q[0] - f32::from_bits(x);
        let dy = q[1] - f32::from_bits(y);
        let dz = q[2] - f32::from_bits(z);
        let bits = (dx * dx + dy * dy + dz * dz).to_bits();
        *d = bits;
        least = least.min(bits);
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Sampler;

    /// The dispatched version (AVX-512 or AVX2 where the CPU has them)
    /// against the baseline on random buckets of every length: the same
    /// bits, distance for distance, and the least one the true minimum.
    #[test]
    fn versions_agree() {
        let mut dispatched = [0u32; BUCKET_MAX];
        let mut baseline = [0u32; BUCKET_MAX];
        for len in 0..=BUCKET_MAX {
            let mut s = Sampler::new(9, len as u64, 0);
            let mut coord = || ((s.next_1d() - 0.5) * 7.3).to_bits();
            let xs: Vec<u32> = (0..len).map(|_| coord()).collect();
            let ys: Vec<u32> = (0..len).map(|_| coord()).collect();
            let zs: Vec<u32> = (0..len).map(|_| coord()).collect();
            let q = [0.31, -1.7, 2.9];
            let a = bucket_d2(q, &xs, &ys, &zs, &mut dispatched);
            let b = bucket_d2_body(q, &xs, &ys, &zs, &mut baseline);
            assert_eq!(a, b, "len {len}");
            assert_eq!(dispatched[..len], baseline[..len], "len {len}");
            let least = baseline[..len]
                .iter()
                .map(|&d| f32::from_bits(d))
                .fold(f32::INFINITY, f32::min);
            if len > 0 {
                assert_eq!(f32::from_bits(a), least, "len {len}");
            } else {
                assert_eq!(a, u32::MAX);
            }
        }
    }
}
