//! Error metrics of a rendered image against a reference, and error images:
//! what `caustica compare` prints, and what convergence studies call.
//!
//! All sums are in f64, over every pixel and channel where both images are
//! finite:
//!
//! - `rmse`: `sqrt(mean (x - r)^2)`;
//! - `relmse`: `mean (x - r)^2 / (r^2 + 0.01)` (the 0.01 keeps black
//!   reference pixels from dividing by zero, as in Rousselle et al. 2011 and
//!   most denoising papers);
//! - `mae`: `mean |x - r|`;
//! - `max_abs_error`: the largest `|x - r|`, with its pixel and channel;
//! - `psnr`: `10 log10(peak^2 / mse)` dB with `peak` the largest channel
//!   value of the reference (HDR images have no fixed peak; this one makes
//!   PSNR of an image and its exposure-scaled copy the same). Identical
//!   images give +infinity (JSON `null`, text `inf`); a black reference with
//!   any error gives -infinity (also `null`: `rmse` tells the two apart);
//! - `nonfinite`: pixels of the image with a NaN or infinite channel. Such
//!   pixels (and any non-finite pixel of the reference, counted apart) are
//!   left out of the other metrics, so one NaN does not hide the error of the
//!   rest; when every pixel is left out those metrics are NaN (JSON `null`).

pub mod converge;
pub mod plot;

use std::path::Path;

use crate::film::output::srgb_to_linear;
use crate::film::{write_image, Image, ImageFormat};

/// The constant in the denominator of relMSE.
pub const RELMSE_EPSILON: f64 = 0.01;

/// The metrics of [`metrics`].
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// `sqrt(mean (x - r)^2)`.
    pub rmse: f64,
    /// `mean (x - r)^2 / (r^2 + 0.01)` ([`RELMSE_EPSILON`]).
    pub relmse: f64,
    /// `mean |x - r|`.
    pub mae: f64,
    /// The largest `|x - r|`.
    pub max_abs_error: f64,
    /// Pixel (x, y) and channel (0 = r) of the largest absolute error.
    pub max_abs_error_at: (u32, u32, usize),
    /// `10 log10(peak^2 / mse)` dB (see the module documentation).
    pub psnr: f64,
    /// The peak of PSNR: the largest finite channel value of the reference.
    pub peak: f64,
    /// Pixels of the image with a non-finite channel.
    pub nonfinite: u64,
    /// Pixels of the reference with a non-finite channel.
    pub nonfinite_reference: u64,
    /// Pixels that entered the metrics (finite in both images).
    pub compared: u64,
}

fn finite(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite())
}

fn check_sizes(image: &Image, reference: &Image) -> Result<(), String> {
    if image.width != reference.width || image.height != reference.height {
        return Err(format!(
            "the image is {}x{} but the reference is {}x{}; images of the same size are needed",
            image.width, image.height, reference.width, reference.height
        ));
    }
    let n = image.width as usize * image.height as usize;
    if image.pixels.len() != n || reference.pixels.len() != n {
        return Err(format!(
            "malformed image: {} and {} pixels for {}x{}",
            image.pixels.len(),
            reference.pixels.len(),
            image.width,
            image.height
        ));
    }
    Ok(())
}

/// The error of `image` against `reference` (see the module documentation).
/// Images of different sizes are an error.
pub fn metrics(image: &Image, reference: &Image) -> Result<Metrics, String> {
    check_sizes(image, reference)?;
    let w = image.width.max(1) as usize;
    let (mut se, mut rel, mut ae) = (0.0f64, 0.0f64, 0.0f64);
    let mut max = (0.0f64, (0u32, 0u32, 0usize));
    let mut peak = 0.0f64;
    let (mut nonfinite, mut nonfinite_ref, mut compared) = (0u64, 0u64, 0u64);
    for (i, (x, r)) in image.pixels.iter().zip(&reference.pixels).enumerate() {
        let (fx, fr) = (finite(x), finite(r));
        nonfinite += !fx as u64;
        nonfinite_ref += !fr as u64;
        if !(fx && fr) {
            continue;
        }
        compared += 1;
        for c in 0..3 {
            let (a, b) = (x[c] as f64, r[c] as f64);
            let d = a - b;
            se += d * d;
            rel += d * d / (b * b + RELMSE_EPSILON);
            ae += d.abs();
            if d.abs() > max.0 {
                max = (d.abs(), ((i % w) as u32, (i / w) as u32, c));
            }
            peak = peak.max(b);
        }
    }
    let n = (compared * 3) as f64;
    let (mse, relmse, mae) = if compared == 0 {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (se / n, rel / n, ae / n)
    };
    let psnr = if compared == 0 {
        f64::NAN
    } else if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (peak * peak / mse).log10()
    };
    Ok(Metrics {
        width: image.width,
        height: image.height,
        rmse: mse.sqrt(),
        relmse,
        mae,
        max_abs_error: if compared == 0 { f64::NAN } else { max.0 },
        max_abs_error_at: max.1,
        psnr,
        peak,
        nonfinite,
        nonfinite_reference: nonfinite_ref,
        compared,
    })
}

impl Metrics {
    /// One JSON object: `rmse`, `relmse`, `mae`, `max_abs_error`, `psnr`,
    /// `nonfinite`, `width`, `height`, and the extras `max_abs_error_x`,
    /// `max_abs_error_y`, `max_abs_error_channel`, `peak`,
    /// `nonfinite_reference`, `compared`. Non-finite numbers (an infinite
    /// PSNR) are `null`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "rmse": self.rmse,
            "relmse": self.relmse,
            "mae": self.mae,
            "max_abs_error": self.max_abs_error,
            "max_abs_error_x": self.max_abs_error_at.0,
            "max_abs_error_y": self.max_abs_error_at.1,
            "max_abs_error_channel": self.max_abs_error_at.2,
            "psnr": self.psnr,
            "peak": self.peak,
            "nonfinite": self.nonfinite,
            "nonfinite_reference": self.nonfinite_reference,
            "compared": self.compared,
            "width": self.width,
            "height": self.height,
        })
    }

    /// Plain text, one metric a line.
    pub fn to_text(&self) -> String {
        let channel = ["r", "g", "b"][self.max_abs_error_at.2];
        format!(
            "size        {}x{}\n\
             rmse        {:.6e}\n\
             relmse      {:.6e}\n\
             mae         {:.6e}\n\
             max error   {:.6e} at ({}, {}) channel {channel}\n\
             psnr        {:.3} dB (peak {}, the largest value of the reference)\n\
             non-finite  {} pixels in the image, {} in the reference (left out)",
            self.width,
            self.height,
            self.rmse,
            self.relmse,
            self.mae,
            self.max_abs_error,
            self.max_abs_error_at.0,
            self.max_abs_error_at.1,
            self.psnr,
            self.peak,
            self.nonfinite,
            self.nonfinite_reference,
        )
    }
}

/// Per-pixel, per-channel relMSE `(x - r)^2 / (r^2 + 0.01)` as an image
/// (NaN where either pixel is not finite).
pub fn relmse_image(image: &Image, reference: &Image) -> Result<Image, String> {
    check_sizes(image, reference)?;
    let pixels = image
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(x, r)| {
            if !(finite(x) && finite(r)) {
                return [f32::NAN; 3];
            }
            let mut o = [0.0f32; 3];
            for c in 0..3 {
                let d = x[c] as f64 - r[c] as f64;
                let r = r[c] as f64;
                o[c] = (d * d / (r * r + RELMSE_EPSILON)) as f32;
            }
            o
        })
        .collect();
    Ok(Image {
        width: image.width,
        height: image.height,
        pixels,
    })
}

/// Viridis (matplotlib's colormap, van der Walt and Smith) at t = 0, 1/8,
/// ..., 1, in sRGB 8-bit.
const VIRIDIS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Viridis at `t` in [0, 1] (piecewise linear between the 9 samples), as
/// sRGB values in [0, 1].
pub fn viridis(t: f64) -> [f32; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 8.0;
    let i = (x as usize).min(7);
    let f = (x - i as f64) as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|c| (a[c] as f32 * (1.0 - f) + b[c] as f32 * f) / 255.0)
}

/// Decades of relative error the false-colour image spans: 1e-3 (dark
/// purple) to 1 (yellow).
pub const FALSE_COLOUR_DECADES: f64 = 3.0;

/// The false-colour error image: per pixel the relative error
/// `sqrt(mean over channels of relMSE)` on a log scale from 1e-3 (viridis
/// dark purple; exact pixels too) to 1 and above (yellow), as linear RGB
/// ready for [`write_image`] to PNG (which encodes it back to the colormap's
/// sRGB). Non-finite pixels are magenta.
pub fn false_colour_image(image: &Image, reference: &Image) -> Result<Image, String> {
    let rel = relmse_image(image, reference)?;
    let pixels = rel
        .pixels
        .iter()
        .map(|p| {
            if !finite(p) {
                return [1.0, 0.0, 1.0];
            }
            let e = ((p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0).sqrt();
            let t = if e > 0.0 {
                (e.log10() + FALSE_COLOUR_DECADES) / FALSE_COLOUR_DECADES
            } else {
                0.0
            };
            viridis(t).map(srgb_to_linear)
        })
        .collect();
    Ok(Image {
        width: rel.width,
        height: rel.height,
        pixels,
    })
}

/// Write the error image to `path`: `.exr` gets the raw per-channel relMSE
/// ([`relmse_image`]), `.png` the false-colour map ([`false_colour_image`]).
pub fn write_error_image(path: &Path, image: &Image, reference: &Image) -> Result<(), String> {
    let img = match ImageFormat::from_path(path)? {
        ImageFormat::Exr => relmse_image(image, reference)?,
        ImageFormat::Png => false_colour_image(image, reference)?,
    };
    write_image(&img, path, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, px: &[[f32; 3]]) -> Image {
        Image {
            width: w,
            height: h,
            pixels: px.to_vec(),
        }
    }

    #[test]
    fn identical_images_have_zero_error() {
        let a = img(2, 1, &[[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]]);
        let m = metrics(&a, &a).unwrap();
        assert_eq!(
            (m.rmse, m.relmse, m.mae, m.max_abs_error),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!(m.psnr, f64::INFINITY);
        assert_eq!(m.peak, 3.0);
        assert_eq!(m.nonfinite, 0);
        let j = m.to_json();
        assert!(j["psnr"].is_null(), "infinite PSNR is null in JSON: {j}");
        assert_eq!(j["rmse"], 0.0);
        for k in [
            "rmse",
            "relmse",
            "mae",
            "max_abs_error",
            "psnr",
            "nonfinite",
            "width",
            "height",
        ] {
            assert!(j.get(k).is_some(), "{k} missing");
        }
        assert!(m.to_text().contains("inf dB"));
    }

    #[test]
    fn hand_computed_values() {
        // Errors: pixel 0 channel errors (1, 0, 0), pixel 1 (0, 0, -2).
        let r = img(2, 1, &[[1.0, 0.0, 0.0], [0.0, 0.0, 4.0]]);
        let x = img(2, 1, &[[2.0, 0.0, 0.0], [0.0, 0.0, 2.0]]);
        let m = metrics(&x, &r).unwrap();
        // MSE = (1 + 4) / 6.
        assert!((m.rmse - (5.0f64 / 6.0).sqrt()).abs() < 1e-12);
        // relMSE = (1/(1+0.01) + 4/(16+0.01)) / 6.
        let rel = (1.0 / 1.01 + 4.0 / 16.01) / 6.0;
        assert!((m.relmse - rel).abs() < 1e-12, "{} vs {rel}", m.relmse);
        assert!((m.mae - 0.5).abs() < 1e-12);
        assert_eq!(m.max_abs_error, 2.0);
        assert_eq!(m.max_abs_error_at, (1, 0, 2));
        // PSNR with peak 4: 10 log10(16 / (5/6)).
        let psnr = 10.0 * (16.0f64 / (5.0 / 6.0)).log10();
        assert!((m.psnr - psnr).abs() < 1e-9);
        assert_eq!((m.width, m.height, m.compared), (2, 1, 2));
    }

    #[test]
    fn sizes_must_match() {
        let e = metrics(&Image::new(2, 2), &Image::new(2, 3)).unwrap_err();
        assert!(e.contains("2x2") && e.contains("2x3"), "{e}");
        assert!(relmse_image(&Image::new(1, 1), &Image::new(2, 1)).is_err());
        let bad = Image {
            width: 2,
            height: 2,
            pixels: vec![[0.0; 3]],
        };
        assert!(metrics(&bad, &Image::new(2, 2)).is_err());
    }

    #[test]
    fn nonfinite_pixels_are_counted_and_left_out() {
        let r = img(3, 1, &[[1.0; 3], [1.0; 3], [1.0; 3]]);
        let x = img(
            3,
            1,
            &[
                [f32::NAN, 1.0, 1.0],
                [1.0, f32::INFINITY, 1.0],
                [1.5, 1.0, 1.0],
            ],
        );
        let m = metrics(&x, &r).unwrap();
        assert_eq!(m.nonfinite, 2);
        assert_eq!(m.compared, 1);
        assert!((m.mae - 0.5 / 3.0).abs() < 1e-12);
        assert_eq!(m.max_abs_error_at, (2, 0, 0));
        let all_nan = img(1, 1, &[[f32::NAN; 3]]);
        let m = metrics(&all_nan, &img(1, 1, &[[1.0; 3]])).unwrap();
        assert!(m.rmse.is_nan() && m.psnr.is_nan());
        assert!(m.to_json()["rmse"].is_null());
        let e = relmse_image(&x, &r).unwrap();
        assert!(e.pixels[0][0].is_nan());
        assert!((e.pixels[2][0] - 0.25 / 1.01).abs() < 1e-6);
    }

    #[test]
    fn false_colour_ends() {
        assert_eq!(viridis(0.0), [68.0 / 255.0, 1.0 / 255.0, 84.0 / 255.0]);
        assert_eq!(viridis(1.0), [253.0 / 255.0, 231.0 / 255.0, 37.0 / 255.0]);
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        let r = img(3, 1, &[[1.0; 3], [1.0; 3], [1.0; 3]]);
        let x = img(3, 1, &[[1.0; 3], [100.0; 3], [f32::NAN; 3]]);
        let f = false_colour_image(&x, &r).unwrap();
        assert_eq!(f.pixels[0], viridis(0.0).map(srgb_to_linear));
        assert_eq!(f.pixels[1], viridis(1.0).map(srgb_to_linear));
        assert_eq!(f.pixels[2], [1.0, 0.0, 1.0]);
    }
}
