//! The bias²/variance split of a study's error against its reference, the
//! reference's own noise from two halves, and the fitted slopes (see the
//! module documentation of [`super`]).

use crate::film::Image;
use crate::report::RELMSE_EPSILON;

/// Error of N renders (seeds) against a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorSplit {
    /// Renders (one per seed) compared.
    pub seeds: usize,
    /// Mean over seeds of relMSE.
    pub relmse: f64,
    /// Mean over seeds of RMSE.
    pub rmse: f64,
    /// Relative squared bias (see the module documentation); `None` below
    /// two seeds.
    pub bias2: Option<f64>,
    /// Relative variance of one render; `None` below two seeds.
    pub variance: Option<f64>,
    /// Pixel channels compared (finite in every image and the reference).
    pub compared: u64,
}

fn same_size(a: &Image, b: &Image, what: &str) -> Result<(), String> {
    let n = b.width as usize * b.height as usize;
    if a.width != b.width || a.height != b.height || a.pixels.len() != n || b.pixels.len() != n {
        return Err(format!(
            "{what} is {}x{} but the reference is {}x{}; images of the same size are needed",
            a.width, a.height, b.width, b.height
        ));
    }
    Ok(())
}

/// The bias²/variance split of `images` (one per seed) against `reference`,
/// in f64 (see the module documentation).
pub fn split_error(images: &[Image], reference: &Image) -> Result<ErrorSplit, String> {
    if images.is_empty() {
        return Err("no images to compare".into());
    }
    for (k, im) in images.iter().enumerate() {
        same_size(im, reference, &format!("image {k}"))?;
    }
    let n = images.len();
    let nf = n as f64;
    let mut rel = vec![0.0f64; n];
    let mut se = vec![0.0f64; n];
    let (mut bias2, mut var) = (0.0f64, 0.0f64);
    let mut compared = 0u64;
    let mut xs = vec![0.0f64; n];
    for (p, r) in reference.pixels.iter().enumerate() {
        for (c, &rc) in r.iter().enumerate() {
            let rv = rc as f64;
            if !rv.is_finite() {
                continue;
            }
            let mut ok = true;
            for (k, im) in images.iter().enumerate() {
                xs[k] = im.pixels[p][c] as f64;
                ok &= xs[k].is_finite();
            }
            if !ok {
                continue;
            }
            compared += 1;
            let w = 1.0 / (rv * rv + RELMSE_EPSILON);
            let m = xs.iter().sum::<f64>() / nf;
            for k in 0..n {
                let d = xs[k] - rv;
                se[k] += d * d;
                rel[k] += w * d * d;
            }
            if n >= 2 {
                let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (nf - 1.0);
                let d = m - rv;
                bias2 += w * (d * d - v / nf);
                var += w * v;
            }
        }
    }
    if compared == 0 {
        return Err("no pixel is finite in both the images and the reference".into());
    }
    let c = compared as f64;
    Ok(ErrorSplit {
        seeds: n,
        relmse: rel.iter().sum::<f64>() / c / nf,
        rmse: se.iter().map(|s| (s / c).sqrt()).sum::<f64>() / nf,
        bias2: (n >= 2).then(|| bias2 / c),
        variance: (n >= 2).then(|| var / c),
        compared,
    })
}

/// The reference made from two independent halves `a` (of `na` samples per
/// pixel) and `b` (`nb`): their spp-weighted mean.
pub fn combine_halves(a: &Image, na: u32, b: &Image, nb: u32) -> Result<Image, String> {
    same_size(a, b, "the first half")?;
    let (wa, wb) = (na as f64, nb as f64);
    let t = (wa + wb).max(1.0);
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| [0, 1, 2].map(|c| ((x[c] as f64 * wa + y[c] as f64 * wb) / t) as f32))
        .collect();
    Ok(Image {
        width: a.width,
        height: a.height,
        pixels,
    })
}

/// The relMSE noise of the reference [`combine_halves`] makes from two
/// independent halves of `na` and `nb` samples per pixel, from their
/// difference: per pixel channel the per-sample variance is estimated as
/// `(a - b)² / (1/na + 1/nb)`, so the variance of the combined mean is
/// `(a - b)² na nb / (na + nb)²`; weighted by `1 / (r² + 0.01)` with `r`
/// the combined reference and averaged over pixel channels. This is the
/// expected relMSE of the reference against the exact image.
pub fn reference_noise(a: &Image, na: u32, b: &Image, nb: u32) -> Result<f64, String> {
    let r = combine_halves(a, na, b, nb)?;
    let (fa, fb) = (na as f64, nb as f64);
    let k = fa * fb / ((fa + fb) * (fa + fb)).max(1.0);
    let (mut sum, mut n) = (0.0f64, 0u64);
    for ((x, y), rr) in a.pixels.iter().zip(&b.pixels).zip(&r.pixels) {
        for c in 0..3 {
            let (x, y, rv) = (x[c] as f64, y[c] as f64, rr[c] as f64);
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            sum += (x - y) * (x - y) * k / (rv * rv + RELMSE_EPSILON);
            n += 1;
        }
    }
    if n == 0 {
        return Err("the reference halves have no finite pixel".into());
    }
    Ok(sum / n as f64)
}

/// `steps` budgets spaced by factors of 2, the largest `budget`.
pub fn budget_ladder(budget: f64, steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|k| budget / 2f64.powi((steps - 1 - k) as i32))
        .collect()
}

/// Least-squares slope of log10(y) against log10(x) over positive points
/// (`None` below two distinct x).
pub fn log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.log10(), y.log10()))
        .collect();
    let n = p.len() as f64;
    if p.len() < 2 {
        return None;
    }
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx = p.iter().map(|q| (q.0 - mx).powi(2)).sum::<f64>();
    let sxy = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum::<f64>();
    (sxx > 1e-6).then(|| sxy / sxx)
}
