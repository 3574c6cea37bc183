//! A bucket's squared distances to the query: the inner loop of every
//! photon-map query, compiled for the baseline, AVX2 and AVX-512 and chosen
//! at run time (`multiversion`), as the wavefront kernel is.
//!
//! Every version computes the same bits: `dx * dx + dy * dy + dz * dz` per
//! photon, the same operations in the same order on wider registers (no
//! FMA: it is not enabled, and Rust never contracts a product and a sum),
//! so a query finds the same photons on every machine
//! (test `versions_agree`).

use super::BUCKET_CAP;

/// Squared distances from `q` to the bucket photons `(xs, ys, zs)` (f32
/// bits; a whole number of [`BUCKET_LANES`]) into `d2[..xs.len()]`, as
/// bits, and the least of them (`u32::MAX` for an empty bucket).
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
    d2: &mut [u32; BUCKET_CAP],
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
    d2: &mut [u32; BUCKET_CAP],
) -> u32 {
    bucket_d2_body(q, xs, ys, zs, d2)
}

#[inline(always)]
fn bucket_d2_body(
    q: [f32; 3],
    xs: &[u32],
    ys: &[u32],
    zs: &[u32],
    d2: &mut [u32; BUCKET_CAP],
) -> u32 {
    // One plain loop: the compiler vectorises it (its main loop takes 16
    // or 32 photons a step; the padding to whole lanes leaves its vector
    // epilogue no scalar remainder). A fixed-lane form (chunks of 8 with a
    // minimum per lane) was vectorised across chunks with transposes and
    // cost twice the instructions.
    let n = xs.len().min(ys.len()).min(zs.len()).min(BUCKET_CAP);
    let mut least = u32::MAX;
    for (((d, &x), &y), &z) in d2[..n].iter_mut().zip(&xs[..n]).zip(&ys[..n]).zip(&zs[..n]) {
        let dx = q[0] - f32::from_bits(x);
        let dy = q[1] - f32::from_bits(y);
        let dz = q[2] - f32::from_bits(z);
        let bits = (dx * dx + dy * dy + dz * dz).to_bits();
        *d = bits;
        least = least.min(bits);
    }
    least
}

/// A lower bound of the squared distance from `q` to every point of the box
/// `b` (min x, y, z, max x, y, z), which no photon inside it is below *as
/// the queries compute it*: per axis the offset is `q - min` below the box,
/// `q - max` above it, 0 inside, and a photon's `q - p` (rounded) is at
/// least as large in magnitude, since rounding is monotone; squares and
/// sums in the same order keep the order. So a box with `box_d2 >= r2`
/// holds no photon with `d2 < r2`, and skipping it changes no result.
#[inline(always)]
pub(super) fn box_d2(q: [f32; 3], b: &[f32; 6]) -> f32 {
    let o = |a: usize| (q[a] - b[a]).min(0.0) + (q[a] - b[3 + a]).max(0.0);
    let (ox, oy, oz) = (o(0), o(1), o(2));
    ox * ox + oy * oy + oz * oz
}

#[cfg(test)]
mod tests {
    use super::super::BUCKET_LANES;
    use super::*;
    use crate::sampling::Sampler;

    /// The dispatched version (AVX-512 or AVX2 where the CPU has them)
    /// against the baseline on random buckets of every length: the same
    /// bits, distance for distance, and the least one the true minimum.
    #[test]
    fn versions_agree() {
        let mut dispatched = [0u32; BUCKET_CAP];
        let mut baseline = [0u32; BUCKET_CAP];
        for len in (0..=BUCKET_CAP).step_by(BUCKET_LANES) {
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

    /// `box_d2` never exceeds the distance the queries compute to a point
    /// of the box, for points on its faces and corners (where the rounding
    /// of `q - p` and `q - min` coincide or nearly) and inside, queries
    /// inside, beside and far from it, at coordinates of very different
    /// magnitudes; and it is exactly 0 inside. An exact inequality: a bound
    /// above one photon's distance by one ulp would be a bug.
    #[test]
    fn box_distance_is_a_lower_bound() {
        let mut s = Sampler::new(3, 0, 0);
        let mut checked = 0;
        for case in 0..2000u64 {
            let scale = [1e-3f32, 1.0, 1e3, 1e6][case as usize % 4];
            let mut u = || (s.next_1d() - 0.5) * scale;
            let (a, b) = ([u(), u(), u()], [u(), u(), u()]);
            let lo = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
            let hi = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
            let bx = [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]];
            let q = [u() * 3.0, u() * 3.0, u() * 3.0];
            let bound = box_d2(q, &bx);
            let inside = (0..3).all(|i| lo[i] <= q[i] && q[i] <= hi[i]);
            if inside {
                assert_eq!(bound, 0.0);
            }
            for k in 0..32 {
                // Corners, face points (one coordinate free) and interior.
                let p: [f32; 3] = std::array::from_fn(|i| {
                    let t = s.next_1d();
                    match (k + i) % 3 {
                        0 => lo[i],
                        1 => hi[i],
                        _ => lo[i] + (hi[i] - lo[i]) * t,
                    }
                    .clamp(lo[i], hi[i])
                });
                let (dx, dy, dz) = (q[0] - p[0], q[1] - p[1], q[2] - p[2]);
                let d2 = dx * dx + dy * dy + dz * dz;
                assert!(bound <= d2, "q {q:?} box {bx:?} p {p:?}: {bound} > {d2}");
                checked += 1;
            }
        }
        assert_eq!(checked, 64_000);
    }
}
