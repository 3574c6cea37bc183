//! Image input: OpenEXR (linear), PNG (sRGB, decoded to linear), Radiance
//! HDR and PFM (linear), for `compare`, `filter`, `converge --reference` and
//! environment maps. The header is read first and its size checked, against
//! [`MAX_INPUT_PIXELS`] and against the machine's memory
//! ([`crate::memory`]), before any pixel buffer is allocated: a file that
//! claims 10^12 pixels is an error naming the size, not an allocation abort.

use std::io::Cursor;
use std::path::Path;

use super::Image;

/// Largest input image, in pixels (2^28, a 16384 x 16384 image; the largest
/// film caustica renders).
pub const MAX_INPUT_PIXELS: u64 = 1 << 28;

/// Bytes per pixel while an image is decoded: the decoder's buffer (up to
/// four f32 channels) and the [`Image`] (three f32), a bound rather than a
/// measurement.
const BYTES_PER_PIXEL: u64 = 16 + 12;

/// An input image format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputFormat {
    /// OpenEXR (`.exr`).
    Exr,
    /// PNG (`.png`), sRGB-encoded, decoded to linear.
    Png,
    /// Radiance HDR (`.hdr`).
    Hdr,
    /// Portable float map (`.pfm`): `PF` (RGB) or `Pf` (grey) f32 rows,
    /// bottom row first, as Mitsuba 3's `Bitmap::read_pfm` reads them (the
    /// environment maps of Bitterli's Mitsuba scenes are `.pfm`).
    Pfm,
}

impl InputFormat {
    /// The format named by a file's extension, or an error listing the
    /// accepted ones.
    pub fn from_path(path: &Path) -> Result<InputFormat, String> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("exr") => Ok(InputFormat::Exr),
            Some("png") => Ok(InputFormat::Png),
            Some("hdr") => Ok(InputFormat::Hdr),
            Some("pfm") => Ok(InputFormat::Pfm),
            _ => Err(format!(
                "{}: cannot read this kind of image; an input image must be .exr, .png, .hdr or .pfm",
                path.display()
            )),
        }
    }

    fn name(self) -> &'static str {
        match self {
            InputFormat::Exr => "OpenEXR",
            InputFormat::Png => "PNG",
            InputFormat::Hdr => "Radiance HDR",
            InputFormat::Pfm => "PFM",
        }
    }
}

/// Read an image file; the format follows the extension.
pub fn read_image(path: &Path) -> Result<Image, String> {
    let format = InputFormat::from_path(path)?;
    let bytes = crate::memory::read_regular_file(path)
        .map_err(|e| format!("{}: cannot read the file: {e}", path.display()))?;
    decode_image(&bytes, format).map_err(|e| format!("{}: {e}", path.display()))
}

/// Refuse an image of `w` x `h` pixels that is empty, larger than
/// [`MAX_INPUT_PIXELS`] or larger than the memory allows.
pub fn check_size(w: u64, h: u64) -> Result<(), String> {
    if w == 0 || h == 0 {
        return Err(format!("the image is {w} x {h} pixels: empty"));
    }
    let n = w.saturating_mul(h);
    if n > MAX_INPUT_PIXELS {
        return Err(format!(
            "the header says {w} x {h} pixels; at most 2^28 ({MAX_INPUT_PIXELS}) pixels are accepted"
        ));
    }
    crate::memory::Need::new()
        .add(format!("{w} x {h} pixels"), n, BYTES_PER_PIXEL)
        .check("reading the image", "use a smaller image")
}

/// Decode an image held in memory (messages without the path).
pub fn decode_image(bytes: &[u8], format: InputFormat) -> Result<Image, String> {
    match format {
        InputFormat::Exr => decode_exr(bytes),
        InputFormat::Png | InputFormat::Hdr => decode_with_image_crate(bytes, format),
        InputFormat::Pfm => decode_pfm(bytes),
    }
}

/// A portable float map, read as Mitsuba 3's `Bitmap::read_pfm` reads it: a
/// `PF` (three channels) or `Pf` (one, copied to all three) header, width
/// and height, and a scale whose sign gives the byte order (negative:
/// little-endian) and whose magnitude, if not 1, multiplies every value;
/// then f32 rows from the bottom of the image up. Errors name what is wrong
/// with the header or how many bytes are missing.
fn decode_pfm(bytes: &[u8]) -> Result<Image, String> {
    let channels = match bytes.get(..2) {
        Some(b"PF") => 3usize,
        Some(b"Pf") => 1,
        _ => return Err("not a PFM file (expected the header \"PF\" or \"Pf\")".into()),
    };
    // Three whitespace-separated tokens, each read whole up to the next
    // whitespace byte (Mitsuba's `Stream::read_token`: a field cut short
    // would leave its tail to be read as pixels), then one whitespace byte.
    // Messages quote a field's first 32 bytes.
    let mut pos = 2;
    let mut token = || -> Result<String, String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("the PFM header is truncated (expected width, height and scale)".into());
        }
        Ok(String::from_utf8_lossy(&bytes[start..pos]).into_owned())
    };
    let quote = |v: &str| -> String { v.chars().take(32).collect() };
    let (w, h, s) = (token()?, token()?, token()?);
    let parse_size = |v: &str| {
        v.parse::<u32>().map_err(|_| {
            let v = quote(v);
            format!("the PFM header has a bad size '{v}' (expected a whole number)")
        })
    };
    let (w, h) = (parse_size(&w)?, parse_size(&h)?);
    let scale: f32 = match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v != 0.0 => v,
        _ => {
            return Err(format!(
                "the PFM header has a bad scale '{}' (expected a non-zero number)",
                quote(&s)
            ))
        }
    };
    pos += 1; // the single whitespace byte after the scale
    let data = bytes.get(pos..).unwrap_or(&[]);
    // The size against the file before the memory: a truncated file is
    // named as such, whatever memory is free (up to 2^28 pixels `n`
    // cannot overflow; above, `check_size` refuses the header).
    let pixels = w as u64 * h as u64;
    let n = pixels.min(MAX_INPUT_PIXELS) as usize * channels;
    if pixels <= MAX_INPUT_PIXELS && data.len() < n * 4 {
        return Err(format!(
            "the PFM file is truncated: {w} x {h} x {channels} floats need {} bytes after the header, found {}",
            n * 4,
            data.len()
        ));
    }
    check_size(w as u64, h as u64)?;
    let little = scale < 0.0;
    let k = scale.abs();
    let value = |i: usize| {
        let b = [
            data[4 * i],
            data[4 * i + 1],
            data[4 * i + 2],
            data[4 * i + 3],
        ];
        let v = if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        if k != 1.0 {
            v * k
        } else {
            v
        }
    };
    let (wu, hu) = (w as usize, h as usize);
    let mut pixels = vec![[0.0f32; 3]; wu * hu];
    for y in 0..hu {
        // File row y is image row h - 1 - y (Mitsuba's vflip).
        let row = &mut pixels[(hu - 1 - y) * wu..(hu - y) * wu];
        for (x, p) in row.iter_mut().enumerate() {
            let i = (y * wu + x) * channels;
            *p = if channels == 3 {
                [value(i), value(i + 1), value(i + 2)]
            } else {
                [value(i); 3]
            };
        }
    }
    Ok(Image {
        width: w,
        height: h,
        pixels,
    })
}

fn exr_error(e: exr::error::Error) -> String {
    use exr::error::Error;
    match e {
        Error::NotSupported(what) => {
            format!("this OpenEXR file uses a feature caustica cannot read ({what})")
        }
        Error::Io(e) => format!("the OpenEXR file is truncated or unreadable ({e})"),
        Error::Aborted => "reading the OpenEXR file was aborted".to_string(),
        Error::Invalid(what) => format!(
            "not a valid OpenEXR file (expected a scan-line or tiled RGB(A) image; the decoder found: {what})"
        ),
    }
}

fn decode_exr(bytes: &[u8]) -> Result<Image, String> {
    use exr::prelude::{read, ReadChannels, ReadLayers};
    let meta =
        exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(exr_error)?;
    let (mut w, mut h) = (0u64, 0u64);
    for header in meta.headers.iter() {
        let s = header.layer_size;
        if s.0 as u64 * s.1 as u64 >= w * h {
            (w, h) = (s.0 as u64, s.1 as u64);
        }
    }
    check_size(w, h)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| {
                let (w, h) = (res.width(), res.height());
                Image {
                    width: w as u32,
                    height: h as u32,
                    pixels: vec![[0.0; 3]; w * h],
                }
            },
            |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width as usize;
                img.pixels[pos.y() * w + pos.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(Cursor::new(bytes))
        .map_err(exr_error)?;
    Ok(image.layer_data.channel_data.pixels)
}

fn decode_with_image_crate(bytes: &[u8], format: InputFormat) -> Result<Image, String> {
    let f = match format {
        InputFormat::Png => image::ImageFormat::Png,
        _ => image::ImageFormat::Hdr,
    };
    let bad = |e: image::ImageError| format!("not a valid {} file ({e})", format.name());
    let (w, h) = image::ImageReader::with_format(Cursor::new(bytes), f)
        .into_dimensions()
        .map_err(bad)?;
    check_size(w as u64, h as u64)?;
    // The size is checked above, against the memory; the image crate's own
    // default cap (512 MiB) would refuse large valid files.
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), f);
    reader.no_limits();
    let img = reader.decode().map_err(bad)?;
    let pixels = match format {
        InputFormat::Png => img
            .to_rgb8()
            .pixels()
            .map(|p| {
                [
                    super::output::srgb_to_linear(p[0] as f32 / 255.0),
                    super::output::srgb_to_linear(p[1] as f32 / 255.0),
                    super::output::srgb_to_linear(p[2] as f32 / 255.0),
                ]
            })
            .collect(),
        _ => img
            .to_rgb32f()
            .pixels()
            .map(|p| [p[0], p[1], p[2]])
            .collect(),
    };
    Ok(Image {
        width: img.width(),
        height: img.height(),
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valid 1 x 1 EXR from our own writer with its data window patched
    /// to claim `w` x `h` pixels.
    fn exr_claiming(w: i32, h: i32) -> Vec<u8> {
        // One directory per call: the tests run in parallel threads of one
        // process, and one call's `remove_dir_all` must not take another's file.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("caustica-input-{}-{call}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("one.exr");
        super::super::write_image(&Image::new(1, 1), &p, 0.0).unwrap();
        let mut b = std::fs::read(&p).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        for key in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
            let at = b.windows(key.len()).position(|x| x == key).unwrap() + key.len() + 4;
            b[at + 8..at + 12].copy_from_slice(&(w - 1).to_le_bytes());
            b[at + 12..at + 16].copy_from_slice(&(h - 1).to_le_bytes());
        }
        b
    }

    #[test]
    fn a_huge_exr_header_is_refused_before_allocating() {
        let e = decode_image(&exr_claiming(1_000_000, 1_000_000), InputFormat::Exr).unwrap_err();
        assert!(e.contains("1000000 x 1000000") && e.contains("2^28"), "{e}");
    }

    #[test]
    fn exr_patch_keeps_a_valid_file() {
        let img = decode_image(&exr_claiming(1, 1), InputFormat::Exr).unwrap();
        assert_eq!((img.width, img.height), (1, 1));
    }

    #[test]
    fn input_names_say_what_is_accepted() {
        let e = InputFormat::from_path(Path::new("photo.jpg")).unwrap_err();
        assert!(
            e.contains(".exr, .png, .hdr or .pfm") && !e.contains("output"),
            "{e}"
        );
    }

    #[test]
    fn garbage_is_an_error_naming_the_format() {
        for f in [
            InputFormat::Exr,
            InputFormat::Png,
            InputFormat::Hdr,
            InputFormat::Pfm,
        ] {
            let e = decode_image(b"not an image at all", f).unwrap_err();
            assert!(e.contains(f.name()), "{e}");
        }
    }
}
