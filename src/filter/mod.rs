//! Noise filters for rendered images, after the filtering slides of
//! Jensen's *Biased Monte Carlo Ray Tracing* (2002): noise is high frequency,
//! so remove high frequencies — with a 3×3 low-pass or median filter, with
//! the energy-preserving filters of Rushmeier and Ward (1994, adaptive
//! width), Suykens and Willems (2000, splatting) and McCool (1999,
//! anisotropic diffusion), and with a cross-bilateral filter guided by the
//! albedo, normal and depth AOVs, which answers the slides' complaint that
//! "everything is filtered (blurred)".
//!
//! All filters work on linear RGB in f64 and return a new [`Image`]. The
//! energy-preserving ones (`adaptive`, `splat`, `diffusion`) keep each
//! channel's sum over the image: they scatter every source pixel with weights
//! that sum to one over the pixels inside the image (the border renormalises
//! the kernel instead of losing what falls outside), or move energy between
//! neighbours by equal and opposite fluxes. Only the final conversion to f32
//! rounds, by at most 2^-24 relative per pixel.

pub mod adaptive;
pub mod bilateral;
pub mod cli;
pub mod diffusion;
pub mod lowpass;
pub mod median;
pub mod splat;

pub use adaptive::{adaptive_width, AdaptiveParams};
pub use bilateral::{cross_bilateral, BilateralParams};
pub use diffusion::{diffusion, DiffusionParams};
pub use lowpass::lowpass;
pub use median::median;
pub use splat::{splat, SplatParams};

use crate::film::{Aov, Image};

/// The filters `caustica filter --method` and `caustica render --filter`
/// accept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// 3×3 box low-pass ([`lowpass`]).
    Lowpass,
    /// 3×3 median per channel ([`median`]).
    Median,
    /// Rushmeier–Ward adaptive-width splatting of outliers ([`adaptive_width`]).
    Adaptive,
    /// Suykens–Willems variance-driven splatting ([`splat`]).
    Splat,
    /// McCool's anisotropic diffusion, conservative form ([`diffusion`]).
    Diffusion,
    /// Cross-bilateral filter guided by albedo, normal and depth
    /// ([`cross_bilateral`]).
    Bilateral,
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 6] = [
        Method::Lowpass,
        Method::Median,
        Method::Adaptive,
        Method::Splat,
        Method::Diffusion,
        Method::Bilateral,
    ];

    /// The method's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Lowpass => "lowpass",
            Method::Median => "median",
            Method::Adaptive => "adaptive",
            Method::Splat => "splat",
            Method::Diffusion => "diffusion",
            Method::Bilateral => "bilateral",
        }
    }

    /// The method named `name`, or an error listing the names.
    pub fn parse(name: &str) -> Result<Method, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown filter method '{name}'; the methods are: {}",
                    Method::ALL.map(|m| m.name()).join(", ")
                )
            })
    }

    /// Whether the method keeps each channel's total over the image.
    pub fn preserves_energy(self) -> bool {
        matches!(self, Method::Adaptive | Method::Splat | Method::Diffusion)
    }

    /// Whether the method cannot run without the AOV guide.
    pub fn needs_guide(self) -> bool {
        self == Method::Bilateral
    }

    /// Whether the method uses the AOV guide when it is given (diffusion
    /// takes its conductance from it, as McCool's G-buffer).
    pub fn uses_guide(self) -> bool {
        matches!(self, Method::Bilateral | Method::Diffusion)
    }
}

/// The feature buffers of the first camera-ray hit (the `albedo`, `normal`
/// and `depth` AOVs of `caustica render --aov`), all of the image's size.
#[derive(Clone, Debug)]
pub struct Guide {
    /// The `albedo` AOV.
    pub albedo: Image,
    /// The `normal` AOV (world-space shading normal).
    pub normal: Image,
    /// The `depth` AOV (distance to the first hit).
    pub depth: Image,
}

/// The AOVs a [`Guide`] is made of.
pub const GUIDE_AOVS: [Aov; 3] = [Aov::Albedo, Aov::Normal, Aov::Depth];

/// `Err` unless `img` is `width`×`height` (with that many pixels); `what`
/// names it in the message.
pub fn check_size(what: &str, img: &Image, width: u32, height: u32) -> Result<(), String> {
    if img.width != width || img.height != height {
        return Err(format!(
            "{what} is {}x{} but the image is {width}x{height}; the AOVs must be the size of the image",
            img.width, img.height
        ));
    }
    if img.pixels.len() != width as usize * height as usize {
        return Err(format!(
            "{what}: malformed image ({} pixels for {width}x{height})",
            img.pixels.len()
        ));
    }
    Ok(())
}

impl Guide {
    /// The guide of the AOV images of a render (`RenderResult::aovs`), if
    /// albedo, normal and depth are all there.
    pub fn from_aovs(aovs: &[(Aov, Image)]) -> Option<Guide> {
        let find = |a: Aov| aovs.iter().find(|(b, _)| *b == a).map(|(_, i)| i.clone());
        Some(Guide {
            albedo: find(Aov::Albedo)?,
            normal: find(Aov::Normal)?,
            depth: find(Aov::Depth)?,
        })
    }

    /// `Err` unless every buffer is `width`×`height`.
    pub fn check(&self, width: u32, height: u32) -> Result<(), String> {
        check_size("the albedo AOV", &self.albedo, width, height)?;
        check_size("the normal AOV", &self.normal, width, height)?;
        check_size("the depth AOV", &self.depth, width, height)
    }
}

/// Apply `method` with its default parameters. `guide` is required for
/// [`Method::Bilateral`] and used by [`Method::Diffusion`] when given.
/// Images with non-finite pixels are refused (an energy-preserving filter
/// would spread a NaN over its whole footprint).
pub fn apply(method: Method, img: &Image, guide: Option<&Guide>) -> Result<Image, String> {
    check_size("the image", img, img.width, img.height)?;
    let bad = img
        .pixels
        .iter()
        .filter(|p| !p.iter().all(|c| c.is_finite()))
        .count();
    if bad > 0 {
        return Err(format!(
            "the image has {bad} non-finite pixels; the filters need finite input"
        ));
    }
    if let Some(g) = guide {
        g.check(img.width, img.height)?;
    }
    Ok(match method {
        Method::Lowpass => lowpass(img),
        Method::Median => median(img),
        Method::Adaptive => adaptive_width(img, &AdaptiveParams::default()),
        Method::Splat => splat(img, None, &SplatParams::default()),
        Method::Diffusion => diffusion(img, guide, &DiffusionParams::default()),
        Method::Bilateral => {
            let g = guide.ok_or_else(|| {
                "the bilateral filter needs the albedo, normal and depth AOVs".to_string()
            })?;
            cross_bilateral(img, g, &BilateralParams::default())?
        }
    })
}

/// Each channel's sum over the image, in f64 (the energy the
/// energy-preserving filters keep).
pub fn energy(img: &Image) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    for p in &img.pixels {
        for (acc, &c) in s.iter_mut().zip(p) {
            *acc += c as f64;
        }
    }
    s
}

/// Rec. 709 luminance of an f64 RGB triple.
#[inline]
pub(crate) fn lum(p: [f64; 3]) -> f64 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

pub(crate) fn to_f64(img: &Image) -> Vec<[f64; 3]> {
    img.pixels
        .iter()
        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
        .collect()
}

pub(crate) fn from_f64(width: u32, height: u32, px: &[[f64; 3]]) -> Image {
    Image {
        width,
        height,
        pixels: px
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect(),
    }
}

/// The pixel ranges of the window of radius `r` around `(x, y)`, clipped to
/// a `w`×`h` image.
#[inline]
pub(crate) fn window(
    w: usize,
    h: usize,
    x: usize,
    y: usize,
    r: usize,
) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
    (
        x.saturating_sub(r)..(x + r + 1).min(w),
        y.saturating_sub(r)..(y + r + 1).min(h),
    )
}

/// Scatter `value` from pixel `(x, y)` into `out` with Gaussian weights of
/// standard deviation `sigma` over the square of radius `radius`, clipped to
/// the image and normalised so the weights that land sum to one: the whole
/// value is kept, near the border too. `radius == 0` keeps it in place.
pub(crate) fn splat_gaussian(
    out: &mut [[f64; 3]],
    (w, h): (usize, usize),
    (x, y): (usize, usize),
    value: [f64; 3],
    sigma: f64,
    radius: usize,
) {
    if radius == 0 || !(sigma > 0.0) {
        let o = &mut out[y * w + x];
        for c in 0..3 {
            o[c] += value[c];
        }
        return;
    }
    let (xs, ys) = window(w, h, x, y, radius);
    let k = -0.5 / (sigma * sigma);
    let weight = |qx: usize, qy: usize| {
        let (dx, dy) = (qx as f64 - x as f64, qy as f64 - y as f64);
        (k * (dx * dx + dy * dy)).exp()
    };
    let mut total = 0.0f64;
    for qy in ys.clone() {
        for qx in xs.clone() {
            total += weight(qx, qy);
        }
    }
    for qy in ys {
        for qx in xs.clone() {
            let f = weight(qx, qy) / total;
            let o = &mut out[qy * w + qx];
            for c in 0..3 {
                o[c] += value[c] * f;
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod test_images {
    //! Deterministic test images shared by the filters' unit tests.
    use crate::film::Image;
    use crate::sampling::Sampler;

    pub fn constant(w: u32, h: u32, v: [f32; 3]) -> Image {
        Image {
            width: w,
            height: h,
            pixels: vec![v; (w * h) as usize],
        }
    }

    /// A smooth gradient with independent noise of about 30% (uniform,
    /// mean-preserving) and `fireflies` pixels 200x brighter, at
    /// reproducible places (some on the border).
    pub fn noisy_with_fireflies(w: u32, h: u32, fireflies: u32) -> Image {
        let mut img = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let mut s = Sampler::new(7, i as u64, 0);
                let base = 0.2 + 0.6 * x as f32 / w as f32;
                let p = [
                    base * (0.5 + s.next_1d()),
                    base * 0.8 * (0.5 + s.next_1d()),
                    base * 0.5 * (0.5 + s.next_1d()),
                ];
                img.pixels[i] = p;
            }
        }
        let mut s = Sampler::new(11, 0, 0);
        for k in 0..fireflies {
            let (x, y) = if k < 2 {
                (k * (w - 1), k * (h - 1)) // corners
            } else {
                (
                    (s.next_1d() * w as f32) as u32 % w,
                    (s.next_1d() * h as f32) as u32 % h,
                )
            };
            let i = (y * w + x) as usize;
            img.pixels[i] = img.pixels[i].map(|c| c * 200.0 + 5.0);
        }
        img
    }

    /// Largest relative difference of the channel sums.
    pub fn energy_error(a: &Image, b: &Image) -> f64 {
        let (ea, eb) = (super::energy(a), super::energy(b));
        (0..3)
            .map(|c| ((ea[c] - eb[c]) / ea[c].abs().max(1e-300)).abs())
            .fold(0.0, f64::max)
    }

    pub fn max_rel_diff(a: &Image, b: &Image) -> f64 {
        a.pixels
            .iter()
            .zip(&b.pixels)
            .flat_map(|(p, q)| (0..3).map(move |c| ((p[c] - q[c]) / q[c].abs().max(1e-30)).abs()))
            .fold(0.0f32, f32::max) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::test_images::*;
    use super::*;

    #[test]
    fn methods_parse_and_unknown_names_list_the_choices() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.name()), Ok(m));
        }
        let e = Method::parse("gauss").unwrap_err();
        assert!(e.contains("'gauss'") && e.contains("bilateral"), "{e}");
    }

    #[test]
    fn every_filter_leaves_a_constant_image_unchanged() {
        // Tolerance 1e-6 relative: each output is a normalised weighted mean
        // (or a flux of zero) of identical values, computed in f64 and
        // rounded once to f32 (2^-24 ~ 6e-8).
        let img = constant(23, 17, [0.3, 1.7, 0.05]);
        let guide = Guide {
            albedo: constant(23, 17, [0.5, 0.4, 0.3]),
            normal: constant(23, 17, [0.0, 0.0, 1.0]),
            depth: constant(23, 17, [2.0; 3]),
        };
        for m in Method::ALL {
            let out = apply(m, &img, Some(&guide)).unwrap();
            let d = max_rel_diff(&out, &img);
            assert!(d < 1e-6, "{}: constant image changed by {d}", m.name());
        }
        // Diffusion without a guide too.
        let out = apply(Method::Diffusion, &img, None).unwrap();
        assert!(max_rel_diff(&out, &img) < 1e-6);
    }

    #[test]
    fn energy_preserving_filters_keep_the_total() {
        // Tolerance 1e-6 relative (the specification): the scatter weights of
        // each source pixel sum to one in f64 (error ~1e-16 each), fluxes
        // cancel exactly in pairs, and the f32 output rounds each pixel by at
        // most 6e-8 relative, so the expected error is ~1e-8.
        let img = noisy_with_fireflies(61, 47, 12);
        let guide = Guide {
            albedo: constant(61, 47, [0.5; 3]),
            normal: constant(61, 47, [0.0, 1.0, 0.0]),
            depth: constant(61, 47, [3.0; 3]),
        };
        for m in Method::ALL.into_iter().filter(|m| m.preserves_energy()) {
            for g in [None, Some(&guide)] {
                let out = apply(m, &img, g).unwrap();
                let e = energy_error(&img, &out);
                assert!(e < 1e-6, "{}: energy changed by {e} relative", m.name());
                assert_ne!(out, img, "{} did nothing", m.name());
            }
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut img = constant(4, 4, [1.0; 3]);
        let small = constant(3, 4, [1.0; 3]);
        let g = Guide {
            albedo: img.clone(),
            normal: small,
            depth: img.clone(),
        };
        let e = apply(Method::Bilateral, &img, Some(&g)).unwrap_err();
        assert!(
            e.contains("normal") && e.contains("3x4") && e.contains("4x4"),
            "{e}"
        );
        let e = apply(Method::Bilateral, &img, None).unwrap_err();
        assert!(e.contains("albedo, normal and depth"), "{e}");
        img.pixels[5][1] = f32::NAN;
        let e = apply(Method::Lowpass, &img, None).unwrap_err();
        assert!(e.contains("1 non-finite"), "{e}");
    }
}
