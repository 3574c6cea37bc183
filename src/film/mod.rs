//! The film: per-pixel filter-weighted sums in f64 with Mitsuba 3's
//! reconstruction filters ([`rfilter`]; Gaussian by default), and image
//! output (EXR linear float, PNG sRGB), written atomically.

pub mod aov;
pub mod input;
pub mod output;
pub mod rfilter;

use glam::DVec3;

pub use aov::{Aov, AovBuffers};
pub use input::{read_image, InputFormat};
pub use output::{write_image, ImageFormat};
pub use rfilter::RFilter;

/// Rec. 709 / sRGB luminance of linear RGB.
#[inline]
pub fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Running mean and variance of a pixel's samples (Welford 1962, in f64),
/// mergeable (Chan, Golub and LeVeque 1979) so a pass's statistics can be
/// added to the pixel's in pass order, which keeps the result independent
/// of the thread count.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Welford {
    /// Number of samples.
    pub n: u64,
    /// Their mean.
    pub mean: f64,
    /// Sum of squared deviations from the mean.
    pub m2: f64,
}

impl Welford {
    /// Add one sample.
    #[inline]
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Add the samples summarised by `o` (taken after this one's).
    pub fn merge(&mut self, o: &Welford) {
        if o.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *o;
            return;
        }
        let n = self.n + o.n;
        let d = o.mean - self.mean;
        self.mean += d * (o.n as f64 / n as f64);
        self.m2 += o.m2 + d * d * (self.n as f64 * o.n as f64 / n as f64);
        self.n = n;
    }

    /// The unbiased sample variance (0 below two samples).
    pub fn variance(&self) -> f64 {
        if self.n < 2 {
            0.0
        } else {
            (self.m2 / (self.n - 1) as f64).max(0.0)
        }
    }

    /// Standard error of the mean, `sqrt(variance / n)` (infinite below two
    /// samples: nothing is known yet).
    pub fn std_error(&self) -> f64 {
        if self.n < 2 {
            f64::INFINITY
        } else {
            (self.variance() / self.n as f64).sqrt()
        }
    }
}

/// The film: per pixel, the filter-weighted sums of each channel (RGB, then
/// the integrator's extra channels) and of the weights, in f64, and the
/// number of samples that fell in the pixel. The image is the weighted sum
/// over the weight sum (a pixel with weight 0 keeps its sum, 0, as in
/// Mitsuba's `develop`).
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Names of the channels after R, G, B (as the EXR writes them).
    extra: Vec<String>,
    /// `(3 + extra.len())` values per pixel, pixel-major.
    sum: Vec<f64>,
    weight: Vec<f64>,
    count: Vec<u32>,
}

/// One tile's contributions: a block of the film grown by the filter's
/// border on every side, so each sample splats into its block alone; blocks
/// are then added to the film in a fixed order ([`Film::add_block`]), which
/// keeps the image independent of the thread count.
#[derive(Clone, Debug)]
pub struct Block {
    /// Film coordinates of the block's top-left pixel (may be negative).
    pub x0: i64,
    /// See `x0`.
    pub y0: i64,
    /// Width in pixels, border included.
    pub width: u32,
    /// Height in pixels, border included.
    pub height: u32,
    channels: usize,
    sum: Vec<f64>,
    weight: Vec<f64>,
    wx: Vec<f32>,
    wy: Vec<f32>,
}

impl Block {
    /// The block for the tile `[tx0, tx1) x [ty0, ty1)` with `channels`
    /// values per sample, grown by `filter.border()`.
    pub fn new(tx0: u32, ty0: u32, tx1: u32, ty1: u32, channels: usize, filter: &RFilter) -> Block {
        let b = filter.border();
        let (width, height) = (tx1 - tx0 + 2 * b, ty1 - ty0 + 2 * b);
        let n = width as usize * height as usize;
        Block {
            x0: tx0 as i64 - b as i64,
            y0: ty0 as i64 - b as i64,
            width,
            height,
            channels,
            sum: vec![0.0; n * channels],
            weight: vec![0.0; n],
            wx: Vec::new(),
            wy: Vec::new(),
        }
    }

    /// Add a sample taken in film pixel `(px, py)` at raster position
    /// `(sx, sy)` (inside that pixel) with `values` (one per channel) to
    /// every pixel the filter reaches, weighted.
    #[inline]
    pub fn put(&mut self, filter: &RFilter, px: u32, py: u32, sx: f32, sy: f32, values: &[f32]) {
        debug_assert_eq!(values.len(), self.channels);
        if filter.is_box() {
            // Mitsuba's box: the sample's own pixel, weight 1.
            let i = (py as i64 - self.y0) as usize * self.width as usize
                + (px as i64 - self.x0) as usize;
            self.weight[i] += 1.0;
            let s = &mut self.sum[i * self.channels..(i + 1) * self.channels];
            for (a, &v) in s.iter_mut().zip(values) {
                *a += v as f64;
            }
            return;
        }
        self.put_filtered(filter, sx, sy, values);
    }

    /// [`Block::put`] of a filter wider than the box: every pixel its
    /// weights reach (out of line, so the box's few instructions inline).
    #[inline(never)]
    fn put_filtered(&mut self, filter: &RFilter, sx: f32, sy: f32, values: &[f32]) {
        let lx = filter.weights_1d(sx, &mut self.wx);
        let ly = filter.weights_1d(sy, &mut self.wy);
        for (j, &wy) in self.wy.iter().enumerate() {
            let y = ly + j as i64 - self.y0;
            if y < 0 || y >= self.height as i64 || wy == 0.0 {
                continue;
            }
            for (i, &wx) in self.wx.iter().enumerate() {
                let x = lx + i as i64 - self.x0;
                if x < 0 || x >= self.width as i64 {
                    continue;
                }
                let w = (wx * wy) as f64;
                if w == 0.0 {
                    continue;
                }
                let k = y as usize * self.width as usize + x as usize;
                self.weight[k] += w;
                let s = &mut self.sum[k * self.channels..(k + 1) * self.channels];
                for (a, &v) in s.iter_mut().zip(values) {
                    *a += w * v as f64;
                }
            }
        }
    }
}

/// A linear RGB image in f32, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB per pixel, row-major from the top-left.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// A black image of `width` x `height`.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Mean of each channel over all pixels, in f64.
    pub fn mean(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
        let n = self.pixels.len().max(1) as f64;
        [s[0] / n, s[1] / n, s[2] / n]
    }
}

impl Film {
    /// A film of RGB only.
    pub fn new(width: u32, height: u32) -> Film {
        Film::with_channels(width, height, Vec::new())
    }

    /// A film of RGB and the named extra channels.
    pub fn with_channels(width: u32, height: u32, extra: Vec<String>) -> Film {
        let n = width as usize * height as usize;
        let c = 3 + extra.len();
        Film {
            width,
            height,
            extra,
            sum: vec![0.0; n * c],
            weight: vec![0.0; n],
            count: vec![0; n],
        }
    }

    /// Values per pixel (3 + extra channels).
    pub fn channels(&self) -> usize {
        3 + self.extra.len()
    }

    /// The names of the channels after R, G, B.
    pub fn extra_names(&self) -> &[String] {
        &self.extra
    }

    /// Add a pixel's RGB samples (already summed in sample order) and their
    /// count, each with weight 1 in this pixel alone (a box filter).
    pub fn add(&mut self, pixel: usize, sum: DVec3, count: u32) {
        let c = self.channels();
        let s = &mut self.sum[pixel * c..pixel * c + 3];
        s[0] += sum.x;
        s[1] += sum.y;
        s[2] += sum.z;
        self.weight[pixel] += count as f64;
        self.count[pixel] += count;
    }

    /// Add a block's weighted sums (the parts inside the film).
    pub fn add_block(&mut self, b: &Block) {
        debug_assert_eq!(b.channels, self.channels());
        let c = self.channels();
        if b.x0 >= 0
            && b.y0 >= 0
            && b.x0 + b.width as i64 <= self.width as i64
            && b.y0 + b.height as i64 <= self.height as i64
        {
            // Inside the film (a box filter's blocks): row by row, the same
            // additions, each pixel's in the same order.
            let (bw, fw) = (b.width as usize, self.width as usize);
            for by in 0..b.height as usize {
                let p = (b.y0 as usize + by) * fw + b.x0 as usize;
                let k = by * bw;
                for (a, v) in self.weight[p..p + bw].iter_mut().zip(&b.weight[k..k + bw]) {
                    *a += *v;
                }
                for (a, v) in self.sum[p * c..(p + bw) * c]
                    .iter_mut()
                    .zip(&b.sum[k * c..(k + bw) * c])
                {
                    *a += *v;
                }
            }
            return;
        }
        for by in 0..b.height as i64 {
            let y = b.y0 + by;
            if y < 0 || y >= self.height as i64 {
                continue;
            }
            for bx in 0..b.width as i64 {
                let x = b.x0 + bx;
                if x < 0 || x >= self.width as i64 {
                    continue;
                }
                let k = (by * b.width as i64 + bx) as usize;
                let p = y as usize * self.width as usize + x as usize;
                self.weight[p] += b.weight[k];
                for (a, v) in self.sum[p * c..(p + 1) * c]
                    .iter_mut()
                    .zip(&b.sum[k * c..(k + 1) * c])
                {
                    *a += *v;
                }
            }
        }
    }

    /// Count `n` samples as taken in `pixel` (the `spp` AOV, adaptive
    /// sampling's statistics); their values go in through blocks.
    pub fn add_count(&mut self, pixel: usize, n: u32) {
        self.count[pixel] += n;
    }

    /// A film of RGB from stored per-pixel filter-weighted sums, weight sums
    /// and sample counts (a part file, an interrupted render); an error
    /// unless every vector has `width * height` entries.
    pub fn from_sums(
        width: u32,
        height: u32,
        sum: Vec<DVec3>,
        weight: &[f64],
        count: Vec<u32>,
    ) -> Result<Film, String> {
        let flat = sum.iter().flat_map(|s| [s.x, s.y, s.z]).collect();
        Film::from_parts(width, height, Vec::new(), flat, weight.to_vec(), count)
    }

    /// The per-pixel RGB sums of sample values (weighted by the
    /// reconstruction filter), in pixel order.
    pub fn sums(&self) -> Vec<DVec3> {
        let c = self.channels();
        self.sum
            .chunks_exact(c)
            .map(|s| DVec3::new(s[0], s[1], s[2]))
            .collect()
    }

    /// Add the sums, weights and counts of `o` pixel by pixel; the films
    /// have the same size and channels (for parts and resumed renders,
    /// [`crate::parts::check_splittable`] keeps to R, G, B integrators).
    pub fn add_film(&mut self, o: &Film) {
        debug_assert_eq!((o.width, o.height), (self.width, self.height));
        debug_assert_eq!(o.channels(), self.channels());
        self.sum.iter_mut().zip(&o.sum).for_each(|(a, b)| *a += b);
        self.weight
            .iter_mut()
            .zip(&o.weight)
            .for_each(|(a, b)| *a += b);
        self.count
            .iter_mut()
            .zip(&o.count)
            .for_each(|(a, b)| *a += b);
    }

    /// Samples taken in `pixel`.
    pub fn count(&self, pixel: usize) -> u32 {
        self.count[pixel]
    }

    /// Samples taken in every pixel, in pixel order.
    pub fn counts(&self) -> &[u32] {
        &self.count
    }

    /// The filter-weighted sums, `channels()` values per pixel, pixel-major
    /// (with [`Film::weights`], what a partial render must keep to be merged).
    pub fn weighted_sums(&self) -> &[f64] {
        &self.sum
    }

    /// The sum of filter weights per pixel.
    pub fn weights(&self) -> &[f64] {
        &self.weight
    }

    /// A film from its parts (as [`Film::weighted_sums`], [`Film::weights`]
    /// and [`Film::counts`] gave them); errors if the sizes disagree.
    pub fn from_parts(
        width: u32,
        height: u32,
        extra: Vec<String>,
        sum: Vec<f64>,
        weight: Vec<f64>,
        count: Vec<u32>,
    ) -> Result<Film, String> {
        let n = width as usize * height as usize;
        if weight.len() != n || count.len() != n || sum.len() != n * (3 + extra.len()) {
            return Err(format!(
                "film parts do not fit a {width}x{height} film of {} channels",
                3 + extra.len()
            ));
        }
        Ok(Film {
            width,
            height,
            extra,
            sum,
            weight,
            count,
        })
    }

    /// Add another film's parts (same size and channels) to this one.
    pub fn merge(&mut self, o: &Film) -> Result<(), String> {
        if (o.width, o.height) != (self.width, self.height) || o.extra != self.extra {
            return Err("films to merge differ in size or channels".into());
        }
        self.add_film(o);
        Ok(())
    }

    /// The per-pixel sample counts as an image (the `spp` AOV): the count in
    /// all three channels.
    pub fn count_image(&self) -> Image {
        Image {
            width: self.width,
            height: self.height,
            pixels: self.count.iter().map(|&n| [n as f32; 3]).collect(),
        }
    }

    /// Channel `k` (0..channels()) of every pixel, developed: the weighted
    /// sum over the weight sum.
    pub fn channel(&self, k: usize) -> Vec<f32> {
        let c = self.channels();
        self.weight
            .iter()
            .enumerate()
            .map(|(p, &w)| {
                let d = if w == 0.0 { 1.0 } else { w };
                (self.sum[p * c + k] / d) as f32
            })
            .collect()
    }

    /// The developed extra channels, by name (what the EXR holds after R, G,
    /// B).
    pub fn extra_channels(&self) -> Vec<(String, Vec<f32>)> {
        self.extra
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), self.channel(3 + i)))
            .collect()
    }

    /// The developed RGB image.
    pub fn image(&self) -> Image {
        let c = self.channels();
        let pixels = self
            .weight
            .iter()
            .enumerate()
            .map(|(p, &w)| {
                let d = if w == 0.0 { 1.0 } else { w };
                let s = &self.sum[p * c..p * c + 3];
                [(s[0] / d) as f32, (s[1] / d) as f32, (s[2] / d) as f32]
            })
            .collect();
        Image {
            width: self.width,
            height: self.height,
            pixels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_the_two_pass_formulas_and_merges() {
        let xs: Vec<f64> = (0..100)
            .map(|i| ((i * 37) % 17) as f64 * 0.3 + 1e6)
            .collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        let mut w = Welford::default();
        xs.iter().for_each(|&x| w.push(x));
        assert!((w.mean - mean).abs() < 1e-9);
        assert!((w.variance() - var).abs() < 1e-9 * var.max(1.0));
        let (mut a, mut b) = (Welford::default(), Welford::default());
        xs[..30].iter().for_each(|&x| a.push(x));
        xs[30..].iter().for_each(|&x| b.push(x));
        a.merge(&b);
        assert_eq!(a.n, 100);
        assert!((a.mean - mean).abs() < 1e-9);
        assert!((a.variance() - var).abs() < 1e-9 * var.max(1.0));
        assert!((a.std_error() - (var / 100.0).sqrt()).abs() < 1e-9);
        let mut e = Welford::default();
        e.merge(&Welford::default());
        assert_eq!(e.n, 0);
        assert_eq!(e.std_error(), f64::INFINITY);
    }

    #[test]
    fn film_counts_and_mean() {
        let mut f = Film::new(2, 1);
        f.add(0, DVec3::new(2.0, 4.0, 6.0), 2);
        assert_eq!(f.image().pixels, vec![[1.0, 2.0, 3.0], [0.0; 3]]);
        assert_eq!(f.counts(), &[2, 0]);
        assert_eq!(f.count_image().pixels, vec![[2.0; 3], [0.0; 3]]);
    }

    /// A sample splatted with a tent filter lands in the pixels whose
    /// centres lie within the radius, weighted, and developing divides by the
    /// weight sum per pixel; a block's border reaches outside its tile and
    /// the parts outside the film are dropped.
    #[test]
    fn blocks_splat_and_normalise_per_pixel() {
        let f = RFilter::Tent { radius: 1.0 };
        let mut film = Film::new(4, 1);
        let mut b = Block::new(0, 0, 2, 1, 3, &f);
        assert_eq!((b.x0, b.width), (-1, 4));
        // At x = 1.75: centres 1.5 (weight 0.75) and 2.5 (0.25); y = 0.5 is
        // the centre row (weight 1).
        b.put(&f, 1, 0, 1.75, 0.5, &[4.0, 0.0, 0.0]);
        // At x = 0.25: centres -0.5 (outside the film, 0.25) and 0.5 (0.75).
        b.put(&f, 0, 0, 0.25, 0.5, &[8.0, 0.0, 0.0]);
        film.add_block(&b);
        film.add_count(1, 1);
        film.add_count(0, 1);
        assert_eq!(film.weights(), &[0.75, 0.75, 0.25, 0.0]);
        let img = film.image();
        assert_eq!(img.pixels[0][0], 8.0);
        assert_eq!(img.pixels[1][0], 4.0);
        assert_eq!(img.pixels[2][0], 4.0);
        assert_eq!(img.pixels[3][0], 0.0);
        assert_eq!(film.counts(), &[1, 1, 0, 0]);
        let again = Film::from_parts(
            4,
            1,
            Vec::new(),
            film.weighted_sums().to_vec(),
            film.weights().to_vec(),
            film.counts().to_vec(),
        )
        .unwrap();
        let mut twice = film.clone();
        twice.merge(&again).unwrap();
        assert_eq!(twice.image(), film.image());
        assert!(
            Film::from_parts(4, 1, Vec::new(), vec![0.0; 3], vec![0.0; 4], vec![0; 4]).is_err()
        );
    }
}
