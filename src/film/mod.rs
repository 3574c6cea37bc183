//! The film: per-pixel sums in f64 with a box reconstruction filter (each
//! sample counts for the pixel it falls in, Mitsuba's `box` rfilter), and
//! image output (EXR linear float, PNG sRGB), written atomically.

pub mod aov;
pub mod input;
pub mod output;

use glam::DVec3;

pub use aov::{Aov, AovBuffers};
pub use input::{read_image, InputFormat};
pub use output::{write_image, ImageFormat};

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
    pub n: u64,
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

/// Accumulated radiance per pixel.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    sum: Vec<DVec3>,
    count: Vec<u32>,
}

/// A linear RGB image in f32, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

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
    pub fn new(width: u32, height: u32) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: vec![DVec3::ZERO; n],
            count: vec![0; n],
        }
    }

    /// Add a pixel's samples (already summed in sample order) and their count.
    pub fn add(&mut self, pixel: usize, sum: DVec3, count: u32) {
        self.sum[pixel] += sum;
        self.count[pixel] += count;
    }

    /// Samples taken in `pixel`.
    pub fn count(&self, pixel: usize) -> u32 {
        self.count[pixel]
    }

    /// Samples taken in every pixel, in pixel order.
    pub fn counts(&self) -> &[u32] {
        &self.count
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

    /// The mean per pixel (zero where no sample was taken).
    pub fn image(&self) -> Image {
        let pixels = self
            .sum
            .iter()
            .zip(&self.count)
            .map(|(s, &n)| {
                if n == 0 {
                    [0.0; 3]
                } else {
                    let m = *s / n as f64;
                    [m.x as f32, m.y as f32, m.z as f32]
                }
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
}
