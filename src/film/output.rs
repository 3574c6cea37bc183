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
    /// OpenEXR, 32-bit float linear RGB (`.exr`).
    Exr,
    /// PNG, 8-bit sRGB (`.png`).
    Png,
}

impl ImageFormat {
    /// The format named by `path`'s extension (case-insensitive), or an error.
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

pub(crate) fn temp_path(path: &Path) -> PathBuf {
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
    into_place(&tmp, path, result, "could not write image", "image")
}

/// Write `img` with extra named channels (each `width * height` values,
/// row-major) to the EXR `path` atomically: channels R, G, B and the extras,
/// 32-bit float, as Mitsuba writes a film with AOVs.
pub fn write_exr_channels(
    img: &Image,
    extra: &[(String, Vec<f32>)],
    path: &Path,
) -> Result<(), String> {
    use exr::prelude::*;
    if ImageFormat::from_path(path)? != ImageFormat::Exr {
        return Err(format!(
            "{}: extra channels need an .exr output",
            path.display()
        ));
    }
    let n = img.pixels.len();
    let mut list: Vec<AnyChannel<FlatSamples>> = (0..3)
        .map(|c| {
            AnyChannel::new(
                ["R", "G", "B"][c],
                FlatSamples::F32(img.pixels.iter().map(|p| p[c]).collect()),
            )
        })
        .collect();
    for (name, data) in extra {
        if data.len() != n {
            return Err(format!(
                "channel '{name}' has {} values, not {n}",
                data.len()
            ));
        }
        if ["R", "G", "B"].contains(&name.as_str()) || name.is_empty() {
            return Err(format!("channel name '{name}' clashes with the image's"));
        }
        list.push(AnyChannel::new(
            name.as_str(),
            FlatSamples::F32(data.clone()),
        ));
    }
    let layer = Layer::new(
        (img.width as usize, img.height as usize),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(list.into()),
    );
    let tmp = temp_path(path);
    let result = Image::from_layer(layer)
        .write()
        .to_file(&tmp)
        .map_err(|e| e.to_string());
    into_place(&tmp, path, result, "could not write image", "image")
}

/// Every channel of the first layer of an EXR file, by name, as f32.
pub fn read_exr_channels(path: &Path) -> Result<Vec<(String, Vec<f32>)>, String> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| {
            (
                c.name.to_string(),
                c.sample_data.values_as_f32().collect::<Vec<f32>>(),
            )
        })
        .collect())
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
    // Encoded in memory and written with `std::fs::write`, whose errors all
    // surface: `save_with_format` writes through a `BufWriter` whose final
    // flush on drop discards its error, so a write past `ulimit -f` or onto a
    // full disk left a truncated PNG and reported success.
    let mut bytes = Vec::new();
    buf.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| e.to_string())?;
    std::fs::write(path, &bytes).map_err(|e| e.to_string())
}

/// Write `bytes` to `path` through a temporary file in the same directory
/// renamed into place, so no reader ever sees a partial file.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = temp_path(path);
    let result = std::fs::write(&tmp, bytes).map_err(|e| e.to_string());
    into_place(&tmp, path, result, "could not write", "file")
}

/// The end of every atomic write: rename the temporary file `tmp`, which
/// `written` says was written, over `path`; on either failure remove `tmp`
/// and say `PATH: {failed}: ERROR` or that the finished `{noun}` could not
/// be moved into place.
fn into_place(
    tmp: &Path,
    path: &Path,
    written: Result<(), String>,
    failed: &str,
    noun: &str,
) -> Result<(), String> {
    if let Err(e) = written {
        let _ = std::fs::remove_file(tmp);
        return Err(format!("{}: {failed}: {e}", path.display()));
    }
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        format!(
            "{}: could not move the finished {noun} into place: {e}",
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
    fn extra_channels_round_trip() {
        let mut img = Image::new(3, 2);
        img.pixels[4] = [1.0, 2.0, 3.0];
        let extra = vec![
            ("nested.X".to_string(), vec![0.5; 6]),
            (
                "m2_nested.X".to_string(),
                (0..6).map(|i| i as f32).collect(),
            ),
        ];
        let dir = std::env::temp_dir().join(format!("caustica-chan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.exr");
        write_exr_channels(&img, &extra, &path).unwrap();
        let ch = read_exr_channels(&path).unwrap();
        let get = |n: &str| ch.iter().find(|(k, _)| k == n).unwrap().1.clone();
        assert_eq!(get("G")[4], 2.0);
        assert_eq!(get("nested.X"), vec![0.5; 6]);
        assert_eq!(get("m2_nested.X")[5], 5.0);
        assert_eq!(read_image(&path).unwrap(), img);
        assert!(write_exr_channels(&img, &[("R".into(), vec![0.0; 6])], &path).is_err());
        assert!(write_exr_channels(&img, &extra, &dir.join("c.png")).is_err());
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
