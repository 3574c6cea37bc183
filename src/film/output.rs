//! Image files: OpenEXR (32-bit float linear RGB) and PNG (8-bit sRGB with an
//! exposure in stops). Every write goes to a temporary file in the target's
//! directory and is renamed over the target, so a crash never leaves a
//! half-written image.

use std::path::{Path, PathBuf};

use super::Image;

/// Image input moved to [`super::input`]; kept here for existing callers.
pub use super::input::read_image;

/// Output format, chosen by the file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Exr,
    Png,
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Result<ImageFormat, String> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("exr") => Ok(ImageFormat::Exr),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(format!(
                "{}: unknown image format; the output name must end in .exr or .png",
                path.display()
            )),
        }
    }
}

/// sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse of [`linear_to_srgb`].
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Write `img` to `path` (format by extension) atomically; `exposure` in
/// stops scales PNG output only (EXR keeps the linear values).
pub fn write_image(img: &Image, path: &Path, exposure: f32) -> Result<(), String> {
    let format = ImageFormat::from_path(path)?;
    let tmp = temp_path(path);
    let result = match format {
        ImageFormat::Exr => write_exr(img, &tmp),
        ImageFormat::Png => write_png(img, &tmp, exposure),
    };
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: could not write image: {e}", path.display()));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!(
            "{}: could not move the finished image into place: {e}",
            path.display()
        )
    })
}

fn write_exr(img: &Image, path: &Path) -> Result<(), String> {
    let w = img.width as usize;
    exr::prelude::write_rgb_file(path, w, img.height as usize, |x, y| {
        let p = img.pixels[y * w + x];
        (p[0], p[1], p[2])
    })
    .map_err(|e| e.to_string())
}

fn write_png(img: &Image, path: &Path, exposure: f32) -> Result<(), String> {
    let scale = 2f32.powf(exposure);
    let mut buf = image::RgbImage::new(img.width, img.height);
    for (i, px) in buf.pixels_mut().enumerate() {
        let p = img.pixels[i];
        for c in 0..3 {
            let v = p[c] * scale;
            let v = if v.is_finite() {
                v.clamp(0.0, 1.0)
            } else {
                0.0
            };
            px[c] = (linear_to_srgb(v) * 255.0 + 0.5) as u8;
        }
    }
    buf.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| e.to_string())
}

/// Write `bytes` to `path` through a temporary file in the same directory
/// renamed into place, so no reader ever sees a partial file.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = temp_path(path);
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: could not write: {e}", path.display()));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!(
            "{}: could not move the finished file into place: {e}",
            path.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_is_exact() {
        let mut img = Image::new(5, 3);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            *p = [i as f32 * 0.37, 1e-6 * i as f32, 1e5 + i as f32];
        }
        let dir = std::env::temp_dir().join(format!("caustica-film-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.exr");
        write_image(&img, &path, 0.0).unwrap();
        let back = read_image(&path).unwrap();
        // 32-bit float channels: bit-exact.
        assert_eq!(back, img);
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn srgb_round_trip() {
        for i in 0..=255 {
            let v = i as f32 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5);
        }
    }

    #[test]
    fn unknown_extension_is_an_error() {
        assert!(write_image(&Image::new(1, 1), Path::new("x.jpg"), 0.0).is_err());
    }
}
