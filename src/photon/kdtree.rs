//! The photon map: a left-balanced kd-tree of [`Photon`]s (the seed, slide
//! 59; Jensen, *Realistic Image Synthesis Using Photon Mapping*, 2001, §6.4
//! and appendix B), with a bucketed copy of the coordinates that makes the
//! k-nearest queries fast.
//!
//! # The tree
//!
//! [`PhotonMap::build`] balances the photons Jensen's way: at every node the
//! photons of its subtree are split at the median along the axis of largest
//! extent of their (tight) bounding box, ties to the lower axis; the median
//! photon becomes the node and its split axis goes into the photon's flags
//! ([`FLAG_AXIS_MASK`](super::photon::FLAG_AXIS_MASK); [`FLAG_LEAF`] for a
//! node without children). The "median" is the one that makes the tree
//! *left-balanced* (complete: every level full but the last, which fills from
//! the left), so the tree needs no pointers: node `i` has children `2i + 1`
//! and `2i + 2`, and [`PhotonMap::photon`] indexes that heap-ordered array.
//! Photons in the left subtree of a node are `<=` its coordinate on its axis,
//! those in the right subtree `>=`.
//!
//! The build balances into *in-order* layout first (every subtree a
//! contiguous range, its root after its left subtree), then permutes to heap
//! order by a closed-form index map (`inorder_index`). It balances 16-byte
//! keys (the coordinates as integers ordered like `f32::total_cmp`, and the
//! photon's index), not the photons themselves, and gathers the photons
//! once at the end. Subtrees of more than [`PAR_SPLIT`] photons are split at
//! their median by a parallel radix select and a stable three-way partition
//! (out of place, between two buffers), smaller ones by
//! `select_nth_unstable`, the two halves of every node in parallel with
//! `rayon::join` above [`PAR_THRESHOLD`] photons. The result depends on the
//! input only, never on the number of threads; where no median's coordinate
//! is tied it is the tree a serial median split gives, photon for photon.
//!
//! # The query structure
//!
//! The queries do not walk the heap one photon per node (a cache miss per
//! photon). The heap is cut at depth `D`, chosen so that the subtrees rooted
//! at depth `D` have [`BUCKET_LEVELS`] levels or fewer (at most 63 photons;
//! for `n` between `2^m` and `2^(m+1)`, 32 to 63): the `2^D - 1` nodes above
//! the cut are the *stem*, kept as 16-byte nodes (position and split value)
//! plus one byte of axis, in heap order; each subtree below it is a
//! *bucket*, stored as one contiguous block of 32-bit words: its `len` x,
//! then `len` y, then `len` z (structure of arrays, so the distances of a
//! bucket vectorise) and the `len` heap indices, `len` padded to a multiple
//! of [`BUCKET_LANES`] with photons at `+inf` (whole vectors, no scalar
//! remainder), and a tight bounding box per bucket, so that a query skips
//! a bucket whose box is outside its radius (`scan::box_d2`, a bound no
//! photon inside is below, so skipping changes no result). A query descends the stem
//! near side first, testing each stem photon on the way and pushing the far
//! child with the squared distance to its split plane on a fixed stack (the
//! stem is at most 32 deep), scans a whole bucket at the bottom (distances
//! first, then the candidates), and pops far children whose plane distance
//! is still below the current radius.
//!
//! Results go to a [`Nearest`]: a max-heap on squared distance filled
//! unordered until it holds `k`, heapified once, then updated by replacing
//! the root (Jensen's algorithm), the radius shrinking to the root's
//! distance. The heap is 4-ary (half the depth of a binary one, the four
//! children in one cache line, the largest picked without branches) and
//! padded with `-inf` sentinels so that missing children need no test.
//!
//! # Memory
//!
//! [`PhotonMap::bytes`] counts everything: 20 bytes per photon in the heap,
//! 16 per bucket photon (coordinates and index, padding included), and per
//! stem node 17 bytes plus 4 of bucket offset and 24 of bucket box. For 1M
//! photons (16,383 stem nodes, buckets of 60 photons padded to 64) that is
//! about 37.5 bytes per photon in all (36.1 before the padding and boxes).
//!
//! # Degenerate input
//!
//! Photons whose position is not finite (NaN or infinite coordinates) are
//! dropped by [`PhotonMap::build`]: they are in no query's result, and
//! [`PhotonMap::len`] counts only the photons kept. Coincident, collinear and
//! planar photons build a tree of the same shape as any other (the depth is
//! fixed by the count, `floor(log2(n)) + 1`), so nothing recurses deeper than
//! 32 levels. A query at a non-finite point, with `k == 0`, or with a
//! negative or NaN radius returns no photon. More than `u32::MAX - 1`
//! photons (80 GB of them) are truncated to that count.

use glam::Vec3;
use rayon::prelude::*;

use super::photon::{Photon, FLAG_LEAF};
use crate::geometry::Aabb;
use scan::{box_d2, bucket_d2};

/// Levels of a bucket (a subtree below the stem): at most `2^6 - 1 = 63`
/// photons per bucket. (Measured on 1M photons: 5 levels, 16-31 photons,
/// was as fast at k = 50 and 10% slower at k = 500; 4 levels 20% slower.)
pub const BUCKET_LEVELS: u32 = 6;

/// Most photons in a bucket.
const BUCKET_MAX: usize = (1 << BUCKET_LEVELS) - 1;

/// A bucket's arrays are padded to a multiple of this many photons, so
/// that its distances are whole vectors (8 lanes of AVX2, half of AVX-512's).
const BUCKET_LANES: usize = 8;

/// Most entries of a padded bucket.
const BUCKET_CAP: usize = BUCKET_MAX.next_multiple_of(BUCKET_LANES);

/// Subtrees of more photons than this are balanced with `rayon::join`.
pub const PAR_THRESHOLD: usize = 8192;

/// Subtrees of more photons than this take their extent with
/// [`par_key_extent`] in [`balance`] (the root, and the next level or two,
/// of a map of a few 100k photons).
const PAR_EXTENT: usize = 1 << 17;

/// Entries of the traversal stack: one per stem level at most (< 32).
const STACK: usize = 64;

/// A node of the stem: the position of its photon and its split value.
#[derive(Clone, Copy, Debug, Default)]
struct StemNode {
    pos: [f32; 3],
    split: f32,
}

/// A left-balanced kd-tree of photons (see the module docs).
#[derive(Clone)]
pub struct PhotonMap {
    /// The photons in heap order (children of `i` at `2i + 1`, `2i + 2`),
    /// split axes in the flags.
    photons: Vec<Photon>,
    /// The bucket photons, bucket after bucket in tree order, as 32-bit
    /// words: bucket `b` of `len` photons at `4 start[b] ..` holds its `len`
    /// x (f32 bits), then its `len` y, its `len` z, and the `len` heap
    /// indices: one contiguous block per bucket.
    buckets: Vec<u32>,
    /// The `2^D - 1` nodes above the buckets, in heap order.
    stem: Vec<StemNode>,
    /// Split axis (0, 1, 2) of each stem node.
    stem_axis: Vec<u8>,
    /// Start of each bucket, in photons (a quarter of its offset in
    /// `buckets`), and the number of bucket photons after the last; a
    /// bucket is padded to a multiple of [`BUCKET_LANES`] with photons at
    /// `+inf` (index `u32::MAX`), which no query finds.
    bucket_start: Vec<u32>,
    /// Tight bounding box of each bucket's photons: min x, y, z, max x, y, z.
    bucket_box: Vec<[f32; 6]>,
    bounds: Aabb,
}

/// `floor(log2(n))` for `n >= 1`.
#[inline]
fn log2_floor(n: usize) -> u32 {
    usize::BITS - 1 - n.leading_zeros()
}

/// Size of the left subtree of a left-balanced (complete) tree of `n` nodes.
fn left_size(n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let h = log2_floor(n); // depth of the last level
    let last = n - ((1usize << h) - 1); // nodes on the last level
    let half = 1usize << (h - 1); // last-level slots under the left child
    (half - 1) + last.min(half)
}

/// In-order position of heap node `i` in a left-balanced tree of `n` nodes.
///
/// In the perfect tree of depth `h` (the last level's), node `p` of level
/// `d` has in-order position `x = (2p + 1) 2^(h-d) - 1`, and the last-level
/// slots before it are the `ceil(x / 2)` even positions below `x`; of those,
/// the ones past the `last` nodes actually present are missing.
#[inline]
fn inorder_index(i: usize, n: usize) -> usize {
    let h = log2_floor(n);
    let last = n - ((1usize << h) - 1);
    let d = log2_floor(i + 1);
    let p = i + 1 - (1usize << d);
    let x = ((2 * p + 1) << (h - d)) - 1;
    let before = x.div_ceil(2);
    x - before.saturating_sub(last)
}

/// Heap index of the node at in-order position `j` of a left-balanced tree
/// of `n` nodes: the inverse of [`inorder_index`].
///
/// Before the first missing last-level slot (`j < 2 last`) in-order
/// positions are those of the perfect tree; past it only internal nodes
/// (odd perfect positions) remain, `x = 2 (j - last) + 1`. In the perfect
/// tree, `x + 1 = (2p + 1) 2^(h-d)`.
#[inline]
fn heap_index(j: usize, n: usize) -> usize {
    let h = log2_floor(n);
    let last = n - ((1usize << h) - 1);
    let x = if j < 2 * last { j } else { 2 * (j - last) + 1 };
    let tz = (x + 1).trailing_zeros();
    let p = ((x + 1) >> tz) / 2;
    let d = h - tz;
    (1usize << d) - 1 + p
}

fn bounds_of(s: &[Photon]) -> Aabb {
    let mut b = Aabb::EMPTY;
    for p in s {
        b.grow(p.position());
    }
    b
}

/// Split axis of a node whose photons have extent `e`: the largest, ties to
/// the lower axis.
fn widest_axis(e: Vec3) -> usize {
    if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    }
}

/// A photon during the balance: the [`order_key`]s of its coordinates and
/// its index in the input. 16 bytes, compared as integers: the balance
/// moves and compares these instead of the 20-byte photons.
#[derive(Clone, Copy, Debug, Default)]
struct Key {
    k: [u32; 3],
    i: u32,
}

/// The `f32` of an [`order_key`].
#[inline]
fn from_order_key(k: u32) -> f32 {
    if k & 0x8000_0000 != 0 {
        f32::from_bits(k & 0x7fff_ffff)
    } else {
        f32::from_bits(!k)
    }
}

/// Extent of the bounding box of `s`: the same floats as
/// `bounds_of(photons).extent()` (min and max of the keys are those of the
/// coordinates; only the sign of a zero bound can differ, which changes no
/// difference).
fn key_extent(s: &[Key]) -> Vec3 {
    let mut lo = [u32::MAX; 3];
    let mut hi = [0u32; 3];
    for p in s {
        for a in 0..3 {
            lo[a] = lo[a].min(p.k[a]);
            hi[a] = hi[a].max(p.k[a]);
        }
    }
    let e = |a: usize| from_order_key(hi[a]) - from_order_key(lo[a]);
    Vec3::new(e(0), e(1), e(2))
}

/// [`key_extent`] over chunks in parallel.
fn par_key_extent(s: &[Key]) -> Vec3 {
    let (lo, hi) = s
        .par_chunks(SPLIT_CHUNK)
        .map(|c| {
            let mut lo = [u32::MAX; 3];
            let mut hi = [0u32; 3];
            for p in c {
                for a in 0..3 {
                    lo[a] = lo[a].min(p.k[a]);
                    hi[a] = hi[a].max(p.k[a]);
                }
            }
            (lo, hi)
        })
        .reduce(
            || ([u32::MAX; 3], [0u32; 3]),
            |a, b| {
                (
                    [0, 1, 2].map(|i| a.0[i].min(b.0[i])),
                    [0, 1, 2].map(|i| a.1[i].max(b.1[i])),
                )
            },
        );
    let e = |a: usize| from_order_key(hi[a]) - from_order_key(lo[a]);
    Vec3::new(e(0), e(1), e(2))
}

/// Balances `s` in place into the in-order layout of a left-balanced kd-tree
/// and writes each node's split axis (or [`FLAG_LEAF`]) into `axes`, at the
/// same position.
fn balance(s: &mut [Key], axes: &mut [u8]) {
    let n = s.len();
    if n == 0 {
        return;
    }
    if n == 1 {
        axes[0] = FLAG_LEAF as u8;
        return;
    }
    // The top levels' extent in parallel: the root's is serial work on
    // every photon otherwise (half of what the root costs). Min and max are
    // exact, so the axis, and the tree, are the same.
    let extent = if n > PAR_EXTENT {
        par_key_extent(s)
    } else {
        key_extent(s)
    };
    let axis = widest_axis(extent);
    let m = left_size(n);
    match axis {
        0 => s.select_nth_unstable_by_key(m, |p| p.k[0]),
        1 => s.select_nth_unstable_by_key(m, |p| p.k[1]),
        _ => s.select_nth_unstable_by_key(m, |p| p.k[2]),
    };
    axes[m] = axis as u8;
    let (left, rest) = s.split_at_mut(m);
    let right = &mut rest[1..];
    let (al, ar) = axes.split_at_mut(m);
    let ar = &mut ar[1..];
    if n > PAR_THRESHOLD {
        rayon::join(|| balance(left, al), || balance(right, ar));
    } else {
        balance(left, al);
        balance(right, ar);
    }
}

/// Subtrees of more photons than this are split at their median by
/// [`par_split`] (parallel, out of place) instead of one serial
/// `select_nth_unstable`: the top levels of the tree, which [`balance`]
/// would run on one thread while the others wait. The parallel split does
/// about 3x the work of the serial one (radix passes, a count, the
/// scatter; cachegrind: ~150 M instructions more on the 423k-photon
/// Cornell map when it ran above 2^16), so on 2 threads it is slower than
/// the one serial level it replaces (that level is ~26 M instructions,
/// 3% of the build) and can pay only on more cores. It is kept for
/// subtrees over 2^20 photons (not measured on more than 2 cores); the
/// tree depends on this constant and the input, never on the threads.
pub const PAR_SPLIT: usize = 1 << 20;

/// Photons per task of [`par_split`]'s passes: fixed, so the split does not
/// depend on the number of threads.
const SPLIT_CHUNK: usize = 1 << 13;

/// A `u32` whose unsigned order is `f32::total_cmp`'s order.
#[inline]
fn order_key(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// The key on `axis` of rank `m` (0-based, ascending) of `s`, by three
/// parallel radix-histogram passes (12, 12 and 8 bits, each counting only
/// the keys that share the digits found so far).
fn par_select_key(s: &[Key], axis: usize, m: usize) -> u32 {
    let mut prefix = 0u32;
    let mut known = 0u32; // high bits of the answer known so far
    let mut rank = m;
    for bits in [12u32, 12, 8] {
        let shift = 32 - known - bits;
        let bins = 1usize << bits;
        let mask = (bins - 1) as u32;
        let count = |c: &[Key]| {
            let mut h = vec![0u32; bins];
            for p in c {
                let k = p.k[axis];
                // `checked_shr` is `None` for a shift by 32 (nothing known).
                if k.checked_shr(32 - known).unwrap_or(0) == prefix {
                    h[((k >> shift) & mask) as usize] += 1;
                }
            }
            h
        };
        let hist = s.par_chunks(SPLIT_CHUNK).map(count).reduce(
            || vec![0u32; bins],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
        let mut bin = bins - 1;
        for (i, &c) in hist.iter().enumerate() {
            if rank < c as usize {
                bin = i;
                break;
            }
            rank -= c as usize;
        }
        prefix = (prefix << bits) | bin as u32;
        known += bits;
    }
    prefix
}

/// Splits `src` into `dst` at its median along `axis`: `dst[..m]` gets the
/// photons whose coordinate is below the one of rank `m`, `dst[m]` the
/// photon of rank `m`, `dst[m + 1..]` the rest, each part in the photons'
/// order in `src`; of photons tied with the median's coordinate, the first
/// ones (in `src` order) fill the left part, the next is the median. The
/// sets are those of a `select_nth_unstable` at `m` whenever the median's
/// coordinate is not tied (which photons of a tie go left differs).
fn par_split(src: &[Key], dst: &mut [Key], axis: usize, m: usize) {
    let v = par_select_key(src, axis, m);
    // Per chunk: photons below v and tied with it.
    let counts: Vec<(usize, usize)> = src
        .par_chunks(SPLIT_CHUNK)
        .map(|c| {
            c.iter().fold((0, 0), |(lt, eq), p| {
                let k = p.k[axis];
                (lt + (k < v) as usize, eq + (k == v) as usize)
            })
        })
        .collect();
    let below: usize = counts.iter().map(|c| c.0).sum();
    // Ties that go left, before the median.
    let ties_left = m - below;
    // Each chunk's slices of the left and right parts, in chunk order.
    let (mut left, rest) = dst.split_at_mut(m);
    let (median, mut right) = rest.split_at_mut(1);
    let mut median = Some(&mut median[0]);
    let mut jobs = Vec::with_capacity(counts.len());
    let mut ties_seen = 0usize;
    for (c, &(lt, eq)) in counts.iter().enumerate() {
        // Of this chunk's ties: how many go left, whether one is the median.
        let tl = ties_left.saturating_sub(ties_seen).min(eq);
        let has_median = ties_seen + tl == ties_left && tl < eq && median.is_some();
        let n_left = lt + tl;
        let len = src[c * SPLIT_CHUNK..].len().min(SPLIT_CHUNK);
        let n_right = len - n_left - has_median as usize;
        let (l, lr) = std::mem::take(&mut left).split_at_mut(n_left);
        let (r, rr) = std::mem::take(&mut right).split_at_mut(n_right);
        left = lr;
        right = rr;
        let med = if has_median { median.take() } else { None };
        jobs.push((c, tl, l, med, r));
        ties_seen += eq;
    }
    jobs.into_par_iter().for_each(|(c, tl, l, mut med, r)| {
        let lo = c * SPLIT_CHUNK;
        let hi = (lo + SPLIT_CHUNK).min(src.len());
        let (mut il, mut ir, mut ties) = (0, 0, 0);
        for p in &src[lo..hi] {
            let k = p.k[axis];
            if k < v || (k == v && ties < tl) {
                ties += (k == v) as usize;
                l[il] = *p;
                il += 1;
            } else if k == v && med.is_some() {
                ties += 1;
                if let Some(slot) = med.take() {
                    *slot = *p;
                }
            } else {
                r[ir] = *p;
                ir += 1;
            }
        }
    });
}

/// Balances the photons held in `home` (`in_home`) or in `spare` into the
/// in-order layout of a left-balanced kd-tree in `home` (same length), the
/// split axes into `axes`, with [`par_split`] above `par_split_above`
/// photons and [`balance`] below. The parts ping-pong between the two
/// buffers; a part small enough for [`balance`] is copied home first if it
/// is in `spare`.
fn balance_par(
    home: &mut [Key],
    spare: &mut [Key],
    axes: &mut [u8],
    in_home: bool,
    par_split_above: usize,
) {
    let n = home.len();
    if n <= par_split_above.max(1) {
        if !in_home {
            home.copy_from_slice(spare);
        }
        balance(home, axes);
        return;
    }
    let m = left_size(n);
    let now_home = {
        let (src, dst) = if in_home {
            (&*home, &mut *spare)
        } else {
            (&*spare, &mut *home)
        };
        let axis = widest_axis(par_key_extent(src));
        par_split(src, dst, axis, m);
        axes[m] = axis as u8;
        !in_home
    };
    if !now_home {
        home[m] = spare[m];
    }
    let (hl, hr) = home.split_at_mut(m);
    let (sl, sr) = spare.split_at_mut(m);
    let (al, ar) = axes.split_at_mut(m);
    rayon::join(
        || balance_par(hl, sl, al, now_home, par_split_above),
        || {
            balance_par(
                &mut hr[1..],
                &mut sr[1..],
                &mut ar[1..],
                now_home,
                par_split_above,
            )
        },
    );
}

impl Default for PhotonMap {
    /// The empty map.
    fn default() -> Self {
        PhotonMap::build(Vec::new())
    }
}

impl std::fmt::Debug for PhotonMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhotonMap")
            .field("len", &self.len())
            .field("bytes", &self.bytes())
            .field("stem", &self.stem.len())
            .field("buckets", &(self.bucket_start.len() - 1))
            .field("bounds", &self.bounds)
            .finish()
    }
}

impl PhotonMap {
    /// Builds the photon map (see the module docs): drops photons with a
    /// non-finite position, balances the rest into a left-balanced kd-tree in
    /// heap order (in parallel, deterministically), and builds the bucketed
    /// query structure. Bits 0-1 of each photon's flags are overwritten with
    /// its split axis; the other bits are kept.
    pub fn build(photons: Vec<Photon>) -> PhotonMap {
        PhotonMap::build_splitting_above(photons, PAR_SPLIT)
    }

    /// Packs a photon pass's stored photons into 20-byte [`Photon`]s and
    /// builds their map, all in parallel: the map of
    /// `PhotonMap::build(raw.iter().map(|p| Photon::new(..)).collect())`.
    pub fn build_from_raw(raw: &[super::trace::RawPhoton]) -> PhotonMap {
        let photons: Vec<Photon> = raw
            .par_iter()
            .map(|p| Photon::new(p.position, p.power, p.direction))
            .collect();
        PhotonMap::build(photons)
    }

    /// [`PhotonMap::build`] with the parallel median split
    /// ([`par_split`]) above `par_split_above` photons (the tests use small
    /// values to put small maps through it).
    fn build_splitting_above(mut photons: Vec<Photon>, par_split_above: usize) -> PhotonMap {
        if !photons.par_iter().all(|p| p.position().is_finite()) {
            photons.retain(|p| p.position().is_finite());
        }
        photons.truncate(u32::MAX as usize - 1);
        let n = photons.len();
        let bounds = photons
            .par_chunks(1 << 16)
            .map(bounds_of)
            .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));

        let mut keys: Vec<Key> = photons
            .par_iter()
            .enumerate()
            .map(|(i, p)| Key {
                k: p.position.map(order_key),
                i: i as u32,
            })
            .collect();
        let mut axes = vec![0u8; n];
        if n > par_split_above {
            let mut spare: Vec<Key> = keys.par_iter().copied().collect();
            balance_par(&mut keys, &mut spare, &mut axes, true, par_split_above);
        } else {
            balance(&mut keys, &mut axes);
        }
        let inorder: Vec<Photon> = keys
            .par_iter()
            .zip(axes.par_iter())
            .map(|(k, &a)| {
                let mut p = photons[k.i as usize];
                p.set_axis_bits(a as u16);
                p
            })
            .collect();
        drop((keys, axes, photons));
        let heap: Vec<Photon> = (0..n)
            .into_par_iter()
            .map(|i| inorder[inorder_index(i, n)])
            .collect();
        PhotonMap::from_heap_and_inorder(heap, inorder, bounds)
    }

    /// The map of photons already in heap order (as [`PhotonMap::build`]
    /// leaves them, split axes in the flags): builds the query structure
    /// only. Any photons make a map that answers queries without panicking;
    /// they are a kd-tree only if they came from a built map.
    fn from_heap(heap: Vec<Photon>, bounds: Aabb) -> PhotonMap {
        let n = heap.len();
        let inorder: Vec<Photon> = (0..n)
            .into_par_iter()
            .map(|j| heap[heap_index(j, n)])
            .collect();
        PhotonMap::from_heap_and_inorder(heap, inorder, bounds)
    }

    /// [`PhotonMap::from_heap`] given also the same photons in in-order
    /// (`inorder[j] == heap[heap_index(j, n)]`).
    fn from_heap_and_inorder(heap: Vec<Photon>, inorder: Vec<Photon>, bounds: Aabb) -> PhotonMap {
        let n = heap.len();
        debug_assert_eq!(inorder.len(), n);
        // Cut depth: buckets of at most BUCKET_LEVELS levels. With
        // BUCKET_LEVELS >= 2 the level of the cut is full (it is above the
        // last level), so every bucket is non-empty.
        let depth = if n == 0 { 0 } else { log2_floor(n) + 1 };
        let cut = depth.saturating_sub(BUCKET_LEVELS);
        let n_stem = (1usize << cut) - 1;
        let n_buckets = 1usize << cut;
        let mut stem = Vec::with_capacity(n_stem);
        let mut stem_axis = Vec::with_capacity(n_stem);
        for p in &heap[..n_stem] {
            let axis = p.axis_bits().min(2) as usize;
            stem.push(StemNode {
                pos: p.position,
                split: p.position[axis],
            });
            stem_axis.push(axis as u8);
        }
        // In in-order the buckets are separated by one stem photon each:
        // bucket b starts at in-order position first[b] + b.
        let mut first = Vec::with_capacity(n_buckets + 1);
        for b in 0..n_buckets {
            // The first node in in-order of a subtree is its leftmost one.
            let mut j = n_stem + b;
            while 2 * j + 1 < n {
                j = 2 * j + 1;
            }
            let s = if n == 0 { 0 } else { inorder_index(j, n) };
            first.push(s - b);
        }
        first.push(n - n_stem);
        // Each bucket padded to a multiple of BUCKET_LANES.
        let mut bucket_start = Vec::with_capacity(n_buckets + 1);
        let mut at = 0usize;
        for b in 0..n_buckets {
            bucket_start.push(at as u32);
            at += (first[b + 1] - first[b]).next_multiple_of(BUCKET_LANES);
        }
        bucket_start.push(at as u32);
        let mut buckets = vec![0u32; 4 * at];
        let mut blocks = Vec::with_capacity(n_buckets);
        let mut rest = &mut buckets[..];
        for b in 0..n_buckets {
            let len = (bucket_start[b + 1] - bucket_start[b]) as usize;
            let (block, r) = rest.split_at_mut(4 * len);
            blocks.push(block);
            rest = r;
        }
        let mut bucket_box = vec![[0f32; 6]; n_buckets];
        blocks
            .into_par_iter()
            .zip(bucket_box.par_iter_mut())
            .enumerate()
            .for_each(|(b, (block, bb))| {
                let len = block.len() / 4;
                // In-order position of the bucket's first photon.
                let start = first[b] + b;
                let real = first[b + 1] - first[b];
                let mut lo = [f32::INFINITY; 3];
                let mut hi = [f32::NEG_INFINITY; 3];
                for j in 0..len {
                    let (p, id) = if j < real {
                        let p = inorder[start + j].position;
                        for a in 0..3 {
                            lo[a] = lo[a].min(p[a]);
                            hi[a] = hi[a].max(p[a]);
                        }
                        (p, heap_index(start + j, n) as u32)
                    } else {
                        ([f32::INFINITY; 3], u32::MAX)
                    };
                    block[j] = p[0].to_bits();
                    block[len + j] = p[1].to_bits();
                    block[2 * len + j] = p[2].to_bits();
                    block[3 * len + j] = id;
                }
                *bb = [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]];
            });
        drop(inorder);

        PhotonMap {
            photons: heap,
            buckets,
            stem,
            stem_axis,
            bucket_start,
            bucket_box,
            bounds,
        }
    }

    /// Append the map to `w` (for saved preprocessing): the photons in heap
    /// order, 20 bytes each ([`Photon::to_bytes`]); the query structure is
    /// rebuilt from them on reading. A new per-photon field goes after the
    /// photons, with a bump of [`crate::parts::preprocess::VERSION`].
    pub fn write(&self, w: &mut crate::codec::Writer) {
        w.u64(self.photons.len() as u64);
        for p in &self.photons {
            w.bytes.extend_from_slice(&p.to_bytes());
        }
    }

    /// Read what [`PhotonMap::write`] wrote: the same map, photon for photon.
    pub fn read(r: &mut crate::codec::Reader) -> Result<PhotonMap, String> {
        let n = r.count(20)?;
        if n >= u32::MAX as usize {
            return Err("photon map: too many photons".into());
        }
        let mut heap = Vec::with_capacity(n);
        for _ in 0..n {
            let b: [u8; 20] = r.take(20)?.try_into().expect("20 bytes");
            let p = Photon::from_bytes(b);
            if !p.position().is_finite() {
                return Err("photon map: damaged: a photon position is not finite".into());
            }
            heap.push(p);
        }
        let bounds = bounds_of(&heap);
        Ok(PhotonMap::from_heap(heap, bounds))
    }

    /// Number of photons kept (those with a finite position).
    pub fn len(&self) -> usize {
        self.photons.len()
    }

    /// Whether the map holds no photon.
    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    /// Bytes of all the stored photon data: the 20-byte photons and the query
    /// structure (coordinates, indices, stem, bucket offsets).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.photons.len() * size_of::<Photon>()
            + self.buckets.len() * size_of::<u32>()
            + self.stem.len() * size_of::<StemNode>()
            + self.stem_axis.len()
            + self.bucket_start.len() * size_of::<u32>()
            + self.bucket_box.len() * size_of::<[f32; 6]>()
    }

    /// Bounding box of the photons kept ([`Aabb::EMPTY`] if none).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The photon of index `i`, in heap order: as returned by the queries.
    ///
    /// # Panics
    /// If `i >= len()`, like slice indexing; query results are always in
    /// range.
    pub fn photon(&self, i: usize) -> &Photon {
        &self.photons[i]
    }

    /// The photons in heap order (children of `i` at `2i + 1`, `2i + 2`).
    pub fn photons(&self) -> &[Photon] {
        &self.photons
    }

    /// Bucket `b`'s x, y, z (f32 bits) and heap indices, padded (see
    /// `bucket_start`).
    #[inline(always)]
    fn bucket(&self, b: usize) -> (&[u32], &[u32], &[u32], &[u32]) {
        let lo = self.bucket_start[b] as usize;
        let hi = self.bucket_start[b + 1] as usize;
        let len = hi - lo;
        let block = &self.buckets[4 * lo..4 * hi];
        let (xs, rest) = block.split_at(len);
        let (ys, rest) = rest.split_at(len);
        let (zs, ids) = rest.split_at(len);
        (xs, ys, zs, ids)
    }

    /// The `k` nearest photons to `p` with squared distance `<= max_dist2`,
    /// into `out` (cleared first), in no particular order. Afterwards
    /// [`Nearest::max_dist2`] is the squared radius of the estimate: the
    /// squared distance of the farthest photon kept if `k` were found, else
    /// `max_dist2` itself (all photons within the search radius were found,
    /// so the radius searched is the one to divide by). Of photons at equal
    /// distance on the boundary, which ones are kept is unspecified.
    pub fn k_nearest(&self, p: Vec3, k: usize, max_dist2: f32, out: &mut Nearest) {
        self.search::<false>(p, k, max_dist2, &|_: &Photon| true, out);
    }

    /// As [`PhotonMap::k_nearest`], but only photons for which `accept` holds
    /// count: rejected photons are neither kept nor shrink the radius.
    /// `accept` is called only for photons closer than the current radius.
    pub fn k_nearest_filtered(
        &self,
        p: Vec3,
        k: usize,
        max_dist2: f32,
        accept: impl Fn(&Photon) -> bool,
        out: &mut Nearest,
    ) {
        self.search::<true>(p, k, max_dist2, &accept, out);
    }

    #[inline(always)]
    fn search<const FILTER: bool>(
        &self,
        p: Vec3,
        k: usize,
        max_dist2: f32,
        accept: &impl Fn(&Photon) -> bool,
        out: &mut Nearest,
    ) {
        // No more than the map's photons can be found: the buffer needs no
        // more room (so a huge `k` allocates nothing), but "k found" keeps
        // meaning the `k` asked for.
        let cap = k.min(self.photons.len());
        out.clear(cap, max_dist2);
        if cap == 0 || !(max_dist2 >= 0.0) || !p.is_finite() {
            return;
        }
        // `d2 <= max_dist2` is `d2 < next_up(max_dist2)`: one strict test
        // serves the fill phase and the replacement phase alike.
        let r2_init = if max_dist2 < f32::INFINITY {
            f32::from_bits(max_dist2.to_bits() + 1)
        } else {
            f32::INFINITY
        };
        let mut heap = Heap::new(out, cap, k, r2_init);
        let mut d2s = [0u32; BUCKET_CAP];
        let q = [p.x, p.y, p.z];
        let n_stem = self.stem.len();
        let mut stack = [(0u32, 0f32); STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            // Descend the stem to a bucket, near side first.
            while node < n_stem {
                let s = self.stem[node];
                let axis = self.stem_axis[node] as usize;
                let delta = q[axis.min(2)] - s.split;
                let dx = q[0] - s.pos[0];
                let dy = q[1] - s.pos[1];
                let dz = q[2] - s.pos[2];
                let d2 = dx * dx + dy * dy + dz * dz;
                // The stem is the front of the heap: node `node` is photon
                // `node`.
                if d2 < heap.r2 && (!FILTER || accept(&self.photons[node])) {
                    heap.insert(d2, node as u32);
                }
                let left = 2 * node + 1;
                let (near, far) = if delta < 0.0 {
                    (left, left + 1)
                } else {
                    (left + 1, left)
                };
                let dd = delta * delta;
                if dd < heap.r2 && sp < STACK {
                    stack[sp] = (far as u32, dd);
                    sp += 1;
                }
                node = near;
            }
            // Scan the bucket unless its box is outside the radius (then
            // none of its photons is inside: `box_d2`): distances first
            // (vectorised), then the candidates, unless none is inside.
            let b = node - n_stem;
            let bb = &self.bucket_box[b];
            if box_d2(q, bb) < heap.r2 {
                let (xs, ys, zs, ids) = self.bucket(b);
                let least = bucket_d2(q, xs, ys, zs, &mut d2s);
                if f32::from_bits(least) < heap.r2 {
                    for (&d2, &id) in d2s.iter().zip(ids) {
                        let d2 = f32::from_bits(d2);
                        if d2 < heap.r2 && (!FILTER || accept(&self.photons[id as usize])) {
                            heap.insert(d2, id);
                        }
                    }
                }
            }
            // Pop the latest (deepest) far side still within the radius.
            loop {
                if sp == 0 {
                    heap.finish();
                    return;
                }
                sp -= 1;
                let (nd, dd) = stack[sp];
                if dd < heap.r2 {
                    node = nd as usize;
                    break;
                }
            }
        }
    }
}

/// Reusable result buffer of the k-nearest queries: a max-heap on squared
/// distance (Jensen's: filled unordered, heapified when `k` are in, then the
/// root replaced by each closer photon). No allocation per query once its
/// capacity reaches the largest `k` used.
#[derive(Clone, Debug, Default)]
pub struct Nearest {
    /// `(squared distance, photon index)`: the photons found in `..len`,
    /// then up to `k`, and three `-inf` sentinels after `k` (the 4-ary heap's
    /// missing children).
    buf: Vec<(f32, u32)>,
    len: usize,
    /// Squared radius of the estimate (see [`Nearest::max_dist2`]).
    radius2: f32,
    /// The query found its `k` photons: the heap is complete and its root,
    /// `buf[0]`, is the farthest (the one on the estimate's boundary).
    k_found: bool,
}

impl Nearest {
    /// A buffer for queries of up to `k_capacity` photons (larger `k` grow
    /// it once).
    pub fn new(k_capacity: usize) -> Nearest {
        Nearest {
            buf: Vec::with_capacity(k_capacity.saturating_add(3)),
            len: 0,
            radius2: 0.0,
            k_found: false,
        }
    }

    /// Number of photons found.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no photon was found.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Squared radius of the estimate: if the query found its `k` photons,
    /// the squared distance of the farthest one kept; otherwise (fewer than
    /// `k` within the search radius, or none) the query's `max_dist2`, which
    /// may be infinite (see [`Nearest::farthest_dist2`] for the farthest
    /// photon found).
    pub fn max_dist2(&self) -> f32 {
        self.radius2
    }

    /// Squared distance of the farthest photon found (0 if none).
    pub fn farthest_dist2(&self) -> f32 {
        self.buf[..self.len].iter().fold(0.0f32, |a, b| a.max(b.0))
    }

    /// `(photon index, squared distance)` of the photons found, in no
    /// particular order; indices are for [`PhotonMap::photon`].
    pub fn iter(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        self.buf[..self.len].iter().map(|&(d, i)| (i as usize, d))
    }

    /// As [`Nearest::iter`], but without the photon on the estimate's
    /// boundary when the query found its `k >= 2` photons: the `k`-th
    /// nearest sets the radius `r_k` and is left out, so that the sum over
    /// the `k - 1` photons strictly inside, divided by the disc's area
    /// `pi r_k^2` (or the ball's volume), is unbiased for a uniform density
    /// `lambda`: `lambda pi r_k^2 ~ Gamma(k)` and `E[(k - 1) / (pi r_k^2)] =
    /// lambda`, where summing all `k` gives `lambda k / (k - 1)`. Given
    /// `r_k` the `k - 1` inner photons are uniform in the disc, so a filter
    /// normalised by its mean over the disc stays exact. With fewer than `k`
    /// found the radius is the search limit (a fixed-radius estimate,
    /// already unbiased) and every photon is kept; so is the single photon
    /// of `k = 1` (whose `1 / (pi r_1^2)` has no finite mean either way).
    pub fn iter_inside(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        let skip = (self.k_found && self.len >= 2) as usize;
        self.buf[skip..self.len]
            .iter()
            .map(|&(d, i)| (i as usize, d))
    }

    /// Empties the buffer for a query of `k`: room for `k` and the three
    /// `-inf` sentinels of the 4-ary heap after them.
    fn clear(&mut self, k: usize, max_dist2: f32) {
        const SENTINEL: (f32, u32) = (f32::NEG_INFINITY, 0);
        self.len = 0;
        self.radius2 = max_dist2;
        self.k_found = false;
        self.buf.resize(k.saturating_add(3), SENTINEL);
        self.buf[k..].fill(SENTINEL);
    }
}

/// The max-heap of a query in flight, over the buffer of a [`Nearest`].
struct Heap<'a> {
    out: &'a mut Nearest,
    len: usize,
    /// Capacity: `min(k, photons in the map)`.
    k: usize,
    /// The `k` asked for.
    k_asked: usize,
    /// Current squared search radius: strict bound for new photons.
    r2: f32,
}

impl<'a> Heap<'a> {
    #[inline(always)]
    fn new(out: &'a mut Nearest, k: usize, k_asked: usize, r2: f32) -> Heap<'a> {
        debug_assert_eq!(out.buf.len(), k + 3);
        Heap {
            out,
            len: 0,
            k,
            k_asked,
            r2,
        }
    }

    /// Adds a photon with `d2 < self.r2`.
    #[inline(always)]
    fn insert(&mut self, d2: f32, id: u32) {
        if self.len < self.k {
            self.out.buf[self.len] = (d2, id);
            self.len += 1;
            if self.len == self.k {
                self.heapify();
                self.r2 = self.out.buf[0].0;
            }
        } else {
            sift_down(&mut self.out.buf, 0, d2, id);
            self.r2 = self.out.buf[0].0;
        }
    }

    #[cold]
    #[inline(never)]
    fn heapify(&mut self) {
        let buf = &mut self.out.buf[..];
        for i in (0..self.k.div_ceil(4)).rev() {
            let (d, id) = buf[i];
            sift_down(buf, i, d, id);
        }
    }

    fn finish(self) {
        self.out.len = self.len;
        if self.len == self.k_asked && self.len > 0 {
            self.out.radius2 = self.out.buf[0].0;
            self.out.k_found = true;
        }
    }
}

/// Puts `(d2, id)` at `i` of the 4-ary max-heap `buf[..n]`,
/// `n = buf.len() - 3`, and sifts it down to its place; `buf[n..]` are `-inf`
/// sentinels so that missing children are never chosen.
#[inline(always)]
fn sift_down(buf: &mut [(f32, u32)], mut i: usize, d2: f32, id: u32) {
    let n = buf.len() - 3;
    loop {
        let c0 = 4 * i + 1;
        if c0 >= n {
            break;
        }
        let ch = &buf[c0..c0 + 4];
        let (a, b) = (ch[0].0, ch[1].0);
        let (c, d) = (ch[2].0, ch[3].0);
        let ab = (b > a) as usize;
        let mab = if b > a { b } else { a };
        let cd = 2 + (d > c) as usize;
        let mcd = if d > c { d } else { c };
        let best = if mcd > mab { cd } else { ab };
        let dm = if mcd > mab { mcd } else { mab };
        if dm <= d2 {
            break;
        }
        buf[i] = buf[c0 + best];
        i = c0 + best;
    }
    buf[i] = (d2, id);
}

mod nearest;
mod scan;

#[cfg(test)]
mod tests;
