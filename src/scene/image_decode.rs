//! Decoded image pixels to linear texels, quickly.
//!
//! An 8-bit image has only 256 channel values, so its sRGB-to-linear
//! conversion (IEC 61966-2-1, a `powf` per channel) is a 256-entry table.
//! The table is made by the very conversion the general path runs (the image
//! crate's `to_rgb32f` / `to_luma32f` on a 256-pixel image of the same pixel
//! type and colour space, then [`srgb_to_linear`]), so the texels are
//! bit-identical to the general path's: that conversion works channel by
//! channel (alpha dropped, never composited), which
//! `tests::table_path_is_the_conversion_path` checks over every value with
//! random alpha. Other pixel types (16-bit, float) take the general path.

use glam::Vec3;
use image::{DynamicImage, GrayAlphaImage, GrayImage, RgbImage, RgbaImage};

use super::texture::srgb_to_linear;

/// Whether a decoded image is read as grey (one channel, as Mitsuba reads a
/// `Y`/`YA` bitmap): `eval` gives the grey colour.
pub fn is_grey(img: &DynamicImage) -> bool {
    matches!(
        img,
        DynamicImage::ImageLuma8(_)
            | DynamicImage::ImageLumaA8(_)
            | DynamicImage::ImageLuma16(_)
            | DynamicImage::ImageLumaA16(_)
    )
}

/// The linear texels of a decoded image, row-major from the top row: each
/// channel through [`srgb_to_linear`] unless `linear` (HDR/EXR data or
/// `raw`). Grey images give grey texels.
pub fn linear_texels(img: &DynamicImage, linear: bool) -> Vec<Vec3> {
    match channel_table(img, linear) {
        Some(t) => table_texels(img, &t),
        None => conversion_texels(img, linear),
    }
}

/// The general path: the image crate's f32 conversion, then the curve.
fn conversion_texels(img: &DynamicImage, linear: bool) -> Vec<Vec3> {
    let decode = |c: f32| if linear { c } else { srgb_to_linear(c) };
    if is_grey(img) {
        img.to_luma32f()
            .pixels()
            .map(|p| Vec3::splat(decode(p.0[0])))
            .collect()
    } else {
        img.to_rgb32f()
            .pixels()
            .map(|p| Vec3::new(decode(p.0[0]), decode(p.0[1]), decode(p.0[2])))
            .collect()
    }
}

/// For an 8-bit image, the texel value of each channel value 0..=255, made
/// by [`conversion_texels`] on a 256-pixel image of the same pixel type and
/// colour space (alpha 255). `None` for other pixel types.
fn channel_table(img: &DynamicImage, linear: bool) -> Option<[f32; 256]> {
    let v: Vec<u8> = (0..=255u8).collect();
    let ramp = |n: usize, alpha: bool| -> Vec<u8> {
        v.iter()
            .flat_map(|&x| {
                let mut p = vec![x; n];
                if alpha {
                    p.push(255);
                }
                p
            })
            .collect()
    };
    let mut probe = match img {
        DynamicImage::ImageRgb8(_) => {
            DynamicImage::ImageRgb8(RgbImage::from_raw(256, 1, ramp(3, false))?)
        }
        DynamicImage::ImageRgba8(_) => {
            DynamicImage::ImageRgba8(RgbaImage::from_raw(256, 1, ramp(3, true))?)
        }
        DynamicImage::ImageLuma8(_) => {
            DynamicImage::ImageLuma8(GrayImage::from_raw(256, 1, ramp(1, false))?)
        }
        DynamicImage::ImageLumaA8(_) => {
            DynamicImage::ImageLumaA8(GrayAlphaImage::from_raw(256, 1, ramp(1, true))?)
        }
        _ => return None,
    };
    probe.set_color_space(img.color_space()).ok()?;
    let texels = conversion_texels(&probe, linear);
    let mut table = [0.0f32; 256];
    for (t, c) in table.iter_mut().zip(&texels) {
        // The probe's pixels are grey, so every channel agrees; the red one
        // is the table's (each channel is converted alike).
        *t = c.x;
    }
    Some(table)
}

/// The texels of an 8-bit image through `table` (see [`channel_table`]).
fn table_texels(img: &DynamicImage, table: &[f32; 256]) -> Vec<Vec3> {
    let t = |c: u8| table[c as usize];
    match img {
        DynamicImage::ImageRgb8(b) => b
            .as_raw()
            .chunks_exact(3)
            .map(|p| Vec3::new(t(p[0]), t(p[1]), t(p[2])))
            .collect(),
        DynamicImage::ImageRgba8(b) => b
            .as_raw()
            .chunks_exact(4)
            .map(|p| Vec3::new(t(p[0]), t(p[1]), t(p[2])))
            .collect(),
        DynamicImage::ImageLuma8(b) => b.as_raw().iter().map(|&c| Vec3::splat(t(c))).collect(),
        DynamicImage::ImageLumaA8(b) => b
            .as_raw()
            .chunks_exact(2)
            .map(|p| Vec3::splat(t(p[0])))
            .collect(),
        _ => conversion_texels(img, false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every 8-bit value in every channel, with pseudo-random alpha, in
    /// each 8-bit pixel type: the table path equals the conversion path bit
    /// for bit (exact: the table is meant to be a pure speed-up).
    #[test]
    fn table_path_is_the_conversion_path() {
        let n = 256 * 3;
        let mut s = 12345u32;
        let mut next = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 24) as u8
        };
        let rgb: Vec<u8> = (0..n * 3).map(|i| (i % 256) as u8 ^ next()).collect();
        let rgba: Vec<u8> = (0..n * 4).map(|_| next()).collect();
        let grey: Vec<u8> = (0..n).map(|i| i as u8).collect();
        let grey_a: Vec<u8> = (0..n * 2).map(|_| next()).collect();
        let images = [
            DynamicImage::ImageRgb8(RgbImage::from_raw(n as u32, 1, rgb).unwrap()),
            DynamicImage::ImageRgba8(RgbaImage::from_raw(n as u32, 1, rgba).unwrap()),
            DynamicImage::ImageLuma8(GrayImage::from_raw(n as u32, 1, grey).unwrap()),
            DynamicImage::ImageLumaA8(GrayAlphaImage::from_raw(n as u32, 1, grey_a).unwrap()),
        ];
        for img in &images {
            for linear in [false, true] {
                let fast = linear_texels(img, linear);
                let slow = conversion_texels(img, linear);
                assert_eq!(fast.len(), slow.len());
                for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
                    assert_eq!(
                        a.to_array().map(f32::to_bits),
                        b.to_array().map(f32::to_bits),
                        "{:?} linear={linear} texel {i}",
                        img.color()
                    );
                }
            }
        }
        // Every value 0..=255 occurs in the grey image, so the table was
        // checked entry by entry; 16-bit images take the conversion path.
        let g16 = DynamicImage::ImageLuma16(
            image::ImageBuffer::from_raw(2, 1, vec![0u16, 65535]).unwrap(),
        );
        assert_eq!(linear_texels(&g16, false), conversion_texels(&g16, false));
    }
}
