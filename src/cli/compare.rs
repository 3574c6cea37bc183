//! `caustica compare`: an image against a reference (RMSE, relMSE, MAE,
//! largest error, PSNR), as text or JSON, with an optional error image.

use std::path::{Path, PathBuf};

use crate::cli::outln;
use caustica::film::read_image;
use caustica::report;

/// `caustica compare`.
pub fn run(
    image: &Path,
    reference: &Path,
    json: bool,
    output: Option<PathBuf>,
) -> Result<(), String> {
    if let Some(o) = &output {
        caustica::film::ImageFormat::from_path(o)?;
        super::check_writable(o, "-o")?;
    }
    let img = read_image(image)?;
    let reference_img = read_image(reference)?;

    let m = report::metrics(&img, &reference_img).map_err(|e| {
        format!(
            "cannot compare {} with {}: {e}",
            image.display(),
            reference.display()
        )
    })?;
    if m.compared == 0 {
        return Err(format!(
            "cannot compare {} with {}: no pixel is finite in both ({} of {} pixels of the image \
             and {} of the reference are NaN or infinite)",
            image.display(),
            reference.display(),
            m.nonfinite,
            img.pixels.len(),
            m.nonfinite_reference
        ));
    }
    if let Some(o) = &output {
        report::write_error_image(o, &img, &reference_img)?;
    }
    if json {
        outln!("{}", m.to_json());
    } else {
        outln!("image       {}", image.display());
        outln!("reference   {}", reference.display());
        outln!("{}", m.to_text());
        if let Some(o) = &output {
            outln!("error image {}", o.display());
        }
    }
    Ok(())
}
