//! `caustica filter IN -o OUT --method M [--albedo A --normal N --depth D]`:
//! read an image (and the AOV guide), filter it, write the result
//! atomically.

use std::path::Path;
use std::time::Instant;

use super::{apply, check_size, energy, Guide, Method};
use crate::film::{read_image, write_image, ImageFormat};

/// The guide's files as given on the command line.
#[derive(Clone, Copy, Debug, Default)]
pub struct GuidePaths<'a> {
    /// `--albedo`: the albedo AOV image.
    pub albedo: Option<&'a Path>,
    /// `--normal`: the normal AOV image.
    pub normal: Option<&'a Path>,
    /// `--depth`: the depth AOV image.
    pub depth: Option<&'a Path>,
}

/// Run `caustica filter`: every check (method, output format, input files,
/// AOV sizes) happens before anything is written; the output is written
/// through a temporary file renamed into place. Returns the summary line.
pub fn run(input: &Path, output: &Path, method: &str, guide: GuidePaths) -> Result<String, String> {
    let method = Method::parse(method)?;
    ImageFormat::from_path(output)?;
    let img = read_image(input)?;
    let paths = [guide.albedo, guide.normal, guide.depth];
    let given = paths.iter().filter(|p| p.is_some()).count();
    if given != 0 && given != 3 {
        return Err(
            "give the AOV guide as all three of --albedo, --normal and --depth (the images of \
             `caustica render --aov albedo,normal,depth`), or none"
                .into(),
        );
    }
    if given == 0 && method.needs_guide() {
        return Err(format!(
            "--method {} needs the AOVs of the render: --albedo A.exr --normal N.exr --depth D.exr \
             (written by `caustica render --aov albedo,normal,depth`)",
            method.name()
        ));
    }
    let guide = match paths {
        [Some(a), Some(n), Some(d)] => {
            let mut imgs = Vec::with_capacity(3);
            for (flag, p) in [("--albedo", a), ("--normal", n), ("--depth", d)] {
                let g = read_image(p)?;
                if (g.width, g.height) != (img.width, img.height) {
                    return Err(format!(
                        "{flag} {} is {}x{} but the image {} is {}x{}; the AOVs must be the size \
                         of the image",
                        p.display(),
                        g.width,
                        g.height,
                        input.display(),
                        img.width,
                        img.height
                    ));
                }
                check_size(
                    &format!("{flag} {}", p.display()),
                    &g,
                    img.width,
                    img.height,
                )?;
                imgs.push(g);
            }
            let depth = imgs.pop().expect("three images");
            let normal = imgs.pop().expect("three images");
            let albedo = imgs.pop().expect("three images");
            Some(Guide {
                albedo,
                normal,
                depth,
            })
        }
        _ => None,
    };
    let t = Instant::now();
    let out =
        apply(method, &img, guide.as_ref()).map_err(|e| format!("{}: {e}", input.display()))?;
    let secs = t.elapsed().as_secs_f64();
    write_image(&out, output, 0.0)?;
    let (e0, e1) = (energy(&img), energy(&out));
    let rel = (0..3)
        .map(|c| ((e1[c] - e0[c]) / e0[c].abs().max(1e-300)).abs())
        .fold(0.0, f64::max);
    Ok(format!(
        "{}: {} filtered with {}{} in {:.1} ms; energy change {:.2e} relative{}",
        output.display(),
        input.display(),
        method.name(),
        if guide.is_some() && !method.uses_guide() {
            " (the AOVs are not used by this method)"
        } else {
            ""
        },
        secs * 1e3,
        rel,
        if method.preserves_energy() {
            " (energy preserving)"
        } else {
            ""
        }
    ))
}
