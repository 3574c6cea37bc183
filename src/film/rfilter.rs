//! Reconstruction filters of Mitsuba 3's `hdrfilm` (`<rfilter>`), separable:
//! a sample at film position `p` (raster units, pixel `(i, j)` covering
//! `[i, i+1] x [j, j+1]`) adds `w = f(i + 0.5 - p.x) * f(j + 0.5 - p.y)`
//! times its value to every pixel whose centre lies within the radius, and
//! `w` to that pixel's weight; the image is the weighted sum divided by the
//! weight sum, per pixel (Mitsuba's `ImageBlock::put` with `normalize =
//! false`, then `HDRFilm::develop`).
//!
//! ```xml
//! <rfilter type="box"/>                                   <!-- radius 0.5 -->
//! <rfilter type="tent"><float name="radius" value="1"/></rfilter>
//! <rfilter type="gaussian"><float name="stddev" value="0.5"/></rfilter>  <!-- radius 4 stddev; the default -->
//! <rfilter type="mitchell"><float name="B" value="0.3333"/><float name="C" value="0.3333"/></rfilter>  <!-- radius 2 -->
//! <rfilter type="catmullrom"/>                            <!-- radius 2 -->
//! <rfilter type="lanczos"><integer name="lobes" value="3"/></rfilter>  <!-- radius = lobes -->
//! ```
//!
//! Filters: Mitchell and Netravali, "Reconstruction filters in computer
//! graphics", SIGGRAPH 1988 (the cubic family with `B`, `C`; Catmull-Rom is
//! `B = 0, C = 1/2`); the Lanczos windowed sinc; a Gaussian shifted down so
//! that it reaches zero at the radius. Mitsuba evaluates its Gaussian with a
//! degree-9 minimax polynomial (error below 7.4e-4 of the peak); here it is
//! the exact `exp(-x²/2σ²) - exp(-r²/2σ²)`. Mitsuba's scalar variants use a
//! 32-entry table of each filter, its JIT variants the exact function: here
//! it is the exact function, in f32 as Mitsuba's.
//!
//! The box filter is special, as in Mitsuba: a sample counts with weight 1
//! in the pixel it falls in, and nowhere else.

use crate::scene::{Properties, Value};

/// A reconstruction filter and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RFilter {
    /// `box`: weight 1 in the sample's own pixel only.
    Box,
    /// `tent`: `max(0, 1 - |x| / radius)`.
    Tent {
        /// Half-width of the support, in pixels.
        radius: f32,
    },
    /// `gaussian`: `exp(-x^2 / 2 stddev^2)` shifted to reach 0 at `4 stddev`.
    Gaussian {
        /// Standard deviation, in pixels.
        stddev: f32,
    },
    /// `mitchell`: Mitchell and Netravali's cubic (radius 2).
    Mitchell {
        /// The cubic's `B`.
        b: f32,
        /// The cubic's `C`.
        c: f32,
    },
    /// `catmullrom`: the Mitchell-Netravali cubic with `B = 0`, `C = 1/2`.
    CatmullRom,
    /// `lanczos`: windowed sinc over `lobes` lobes (radius `lobes`).
    Lanczos {
        /// Number of lobes of the sinc, also the radius in pixels.
        lobes: u32,
    },
}

/// The rfilter names this build knows.
pub const RFILTERS: &[&str] = &[
    "box",
    "tent",
    "gaussian",
    "mitchell",
    "catmullrom",
    "lanczos",
];

impl Default for RFilter {
    /// Mitsuba's default when a film names no filter.
    fn default() -> Self {
        RFilter::Gaussian { stddev: 0.5 }
    }
}

/// The Mitchell-Netravali cubic for `|x| < 2`.
fn mitchell(x: f32, b: f32, c: f32) -> f32 {
    let x = x.abs();
    let (x2, x3) = (x * x, x * x * x);
    let r = if x < 1.0 {
        (12.0 - 9.0 * b - 6.0 * c) * x3 + (-18.0 + 12.0 * b + 6.0 * c) * x2 + (6.0 - 2.0 * b)
    } else if x < 2.0 {
        (-b - 6.0 * c) * x3
            + (6.0 * b + 30.0 * c) * x2
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c)
    } else {
        0.0
    };
    r * (1.0 / 6.0)
}

impl RFilter {
    /// Build from `<rfilter type=kind>` and its parameters; unknown types and
    /// parameters, and out-of-range values, are errors saying what is taken.
    pub fn from_props(kind: &str, props: &Properties) -> Result<RFilter, String> {
        let known: &[&str] = match kind {
            "box" | "catmullrom" => &[],
            "tent" => &["radius"],
            "gaussian" => &["stddev"],
            "mitchell" => &["B", "C"],
            "lanczos" => &["lobes"],
            other => {
                return Err(format!(
                    "unsupported rfilter type '{other}'; supported: {}",
                    RFILTERS.join(", ")
                ))
            }
        };
        for k in props.values.keys() {
            if !known.contains(&k.as_str()) {
                return Err(format!(
                    "rfilter '{kind}' has no parameter '{k}'; it takes: {}",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ));
            }
        }
        let positive = |name: &str, default: f64, max: f64| -> Result<f32, String> {
            let v = props.float(name, default)?;
            if !(v > 0.0 && v <= max) {
                return Err(format!(
                    "rfilter '{kind}': '{name}' must lie in (0, {max}], got {v}"
                ));
            }
            Ok(v as f32)
        };
        Ok(match kind {
            "box" => RFilter::Box,
            "catmullrom" => RFilter::CatmullRom,
            "tent" => RFilter::Tent {
                radius: positive("radius", 1.0, 16.0)?,
            },
            "gaussian" => RFilter::Gaussian {
                stddev: positive("stddev", 0.5, 4.0)?,
            },
            "mitchell" => {
                let b = props.float("B", 1.0 / 3.0)? as f32;
                let c = props.float("C", 1.0 / 3.0)? as f32;
                if !(b.is_finite() && c.is_finite()) {
                    return Err("rfilter 'mitchell': B and C must be finite".into());
                }
                RFilter::Mitchell { b, c }
            }
            _ => {
                let lobes = match props.get("lobes") {
                    None => 3,
                    Some(Value::Integer(i)) => *i,
                    Some(v) => {
                        return Err(format!(
                            "rfilter 'lanczos': 'lobes' should be an integer, found {v:?}"
                        ))
                    }
                };
                if !(1..=16).contains(&lobes) {
                    return Err(format!(
                        "rfilter 'lanczos': 'lobes' must lie in 1..=16, got {lobes}"
                    ));
                }
                RFilter::Lanczos {
                    lobes: lobes as u32,
                }
            }
        })
    }

    /// The `type` name.
    pub fn name(&self) -> &'static str {
        match self {
            RFilter::Box => "box",
            RFilter::Tent { .. } => "tent",
            RFilter::Gaussian { .. } => "gaussian",
            RFilter::Mitchell { .. } => "mitchell",
            RFilter::CatmullRom => "catmullrom",
            RFilter::Lanczos { .. } => "lanczos",
        }
    }

    /// Whether this is Mitsuba's special-cased box filter.
    pub fn is_box(&self) -> bool {
        matches!(self, RFilter::Box)
    }

    /// Half-width of the support, in pixels.
    pub fn radius(&self) -> f32 {
        match *self {
            RFilter::Box => 0.5,
            RFilter::Tent { radius } => radius,
            RFilter::Gaussian { stddev } => 4.0 * stddev,
            RFilter::Mitchell { .. } | RFilter::CatmullRom => 2.0,
            RFilter::Lanczos { lobes } => lobes as f32,
        }
    }

    /// Pixels a sample can reach beyond the pixel it falls in, on each side:
    /// the centre `i + 0.5` of pixel `i` lies within the radius of a position
    /// in `[x0, x0 + 1)` only for `i >= x0 - floor(radius + 0.5)`.
    pub fn border(&self) -> u32 {
        if self.is_box() {
            0
        } else {
            (self.radius() + 0.5).floor() as u32
        }
    }

    /// The 1D filter at offset `x` (pixels).
    pub fn eval(&self, x: f32) -> f32 {
        match *self {
            RFilter::Box => {
                if (-0.5..0.5).contains(&x) {
                    1.0
                } else {
                    0.0
                }
            }
            RFilter::Tent { radius } => (1.0 - (x / radius).abs()).max(0.0),
            RFilter::Gaussian { stddev } => {
                let alpha = -1.0 / (2.0 * stddev * stddev);
                let r = 4.0 * stddev;
                ((alpha * x * x).exp() - (alpha * r * r).exp()).max(0.0)
            }
            RFilter::Mitchell { b, c } => mitchell(x, b, c),
            RFilter::CatmullRom => mitchell(x, 0.0, 0.5),
            RFilter::Lanczos { lobes } => {
                let x = x.abs();
                let r = lobes as f32;
                if x < f32::EPSILON {
                    1.0
                } else if x > r {
                    0.0
                } else {
                    let x1 = std::f32::consts::PI * x;
                    let x2 = x1 / r;
                    (x1.sin() * x2.sin()) / (x1 * x2)
                }
            }
        }
    }

    /// The pixels `lo..=hi` along one axis that a sample at raster
    /// coordinate `p` reaches, and their weights (`out` is cleared first).
    /// Mitsuba's rule: the centres `i + 0.5` with `|i + 0.5 - p| <= radius`.
    pub fn weights_1d(&self, p: f32, out: &mut Vec<f32>) -> i64 {
        out.clear();
        if self.is_box() {
            out.push(1.0);
            return p.floor() as i64;
        }
        let r = self.radius();
        let c = p - 0.5;
        let lo = (c - r).ceil() as i64;
        let hi = (c + r).floor() as i64;
        for i in lo..=hi {
            out.push(self.eval(i as f32 - c));
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props(pairs: &[(&str, Value)]) -> Properties {
        let mut p = Properties::default();
        for (k, v) in pairs {
            p.values.insert(k.to_string(), v.clone());
        }
        p
    }

    /// Values printed by Mitsuba 3.9.1 (`mi.load_dict({...}).eval(x)`,
    /// scalar_rgb) at x = 0, 0.25, 0.5, 0.75, 1, 1.5; the Gaussian's differ
    /// by Mitsuba's polynomial approximation of exp (below 7.5e-4).
    #[test]
    fn matches_mitsuba_values() {
        let xs = [0.0f32, 0.25, 0.5, 0.75, 1.0, 1.5];
        let cases: [(RFilter, [f32; 6], f32); 5] = [
            (
                RFilter::Tent { radius: 1.0 },
                [1.0, 0.75, 0.5, 0.25, 0.0, 0.0],
                1e-6,
            ),
            (
                RFilter::default(),
                [0.999247, 0.882167, 0.606423, 0.324243, 0.13496, 0.010758],
                7.5e-4,
            ),
            (
                RFilter::Mitchell {
                    b: 1.0 / 3.0,
                    c: 1.0 / 3.0,
                },
                [0.888889, 0.782118, 0.534722, 0.256076, 0.055556, -0.034722],
                1e-5,
            ),
            (
                RFilter::CatmullRom,
                [1.0, 0.867188, 0.5625, 0.226562, 0.0, -0.0625],
                1e-5,
            ),
            (
                RFilter::Lanczos { lobes: 3 },
                [1.0, 0.890067, 0.607927, 0.27019, 0.0, -0.135095],
                1e-5,
            ),
        ];
        for (f, want, tol) in cases {
            for (x, w) in xs.iter().zip(want) {
                let got = f.eval(*x);
                assert!((got - w).abs() <= tol, "{f:?}({x}) = {got}, Mitsuba {w}");
                assert_eq!(f.eval(-*x), got, "symmetric");
            }
        }
        assert_eq!(RFilter::default().radius(), 2.0);
        assert_eq!(RFilter::Lanczos { lobes: 2 }.radius(), 2.0);
        assert_eq!(RFilter::Gaussian { stddev: 0.3 }.border(), 1);
        assert_eq!(RFilter::default().border(), 2);
        assert_eq!(RFilter::Box.border(), 0);
    }

    #[test]
    fn footprints() {
        let mut w = Vec::new();
        // Box: the pixel the sample falls in.
        assert_eq!(RFilter::Box.weights_1d(3.7, &mut w), 3);
        assert_eq!(w, vec![1.0]);
        // Tent radius 1 at 3.7: centres 3.5 and 4.5 (2.5 and 5.5 are out).
        let lo = RFilter::Tent { radius: 1.0 }.weights_1d(3.7, &mut w);
        assert_eq!(lo, 3);
        assert_eq!(w.len(), 2);
        assert!((w[0] - 0.8).abs() < 1e-6 && (w[1] - 0.2).abs() < 1e-6);
        // Gaussian radius 2 at 3.5 (a centre): 1.5..=5.5, five pixels.
        let lo = RFilter::default().weights_1d(3.5, &mut w);
        assert_eq!((lo, w.len()), (1, 5));
        // Every pixel reached lies within the border of the sample's pixel.
        for f in [
            RFilter::default(),
            RFilter::Tent { radius: 1.5 },
            RFilter::Gaussian { stddev: 0.3 },
            RFilter::Lanczos { lobes: 3 },
        ] {
            for k in 0..100 {
                let p = 10.0 + k as f32 / 100.0;
                let lo = f.weights_1d(p, &mut w);
                let b = f.border() as i64;
                assert!(
                    lo >= 10 - b && lo + w.len() as i64 - 1 <= 10 + b,
                    "{f:?} {p}"
                );
            }
        }
    }

    #[test]
    fn parsing() {
        assert_eq!(
            RFilter::from_props("gaussian", &props(&[("stddev", Value::Float(0.25))])).unwrap(),
            RFilter::Gaussian { stddev: 0.25 }
        );
        assert_eq!(
            RFilter::from_props("lanczos", &Properties::default()).unwrap(),
            RFilter::Lanczos { lobes: 3 }
        );
        assert_eq!(
            RFilter::from_props("mitchell", &props(&[("B", Value::Float(0.0))])).unwrap(),
            RFilter::Mitchell {
                b: 0.0,
                c: 1.0 / 3.0
            }
        );
        let e = RFilter::from_props("box", &props(&[("radius", Value::Float(1.0))])).unwrap_err();
        assert!(e.contains("no parameter 'radius'"), "{e}");
        let e = RFilter::from_props("sinc", &Properties::default()).unwrap_err();
        assert!(e.contains("supported: box, tent"), "{e}");
        let e = RFilter::from_props("tent", &props(&[("radius", Value::Float(-1.0))])).unwrap_err();
        assert!(e.contains("(0, 16]"), "{e}");
    }
}
