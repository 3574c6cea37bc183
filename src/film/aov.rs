//! Arbitrary output variables: debug images of the first camera-ray hit
//! (albedo, shading normal, distance) and of the samples taken per pixel,
//! averaged over each pixel's samples with the same box filter as the film.

use glam::DVec3;

use super::Image;

/// The AOVs `--aov` accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Aov {
    /// BSDF albedo at the first hit (`scene::bsdf::albedo`), 0 on a miss.
    Albedo,
    /// World-space shading normal at the first hit, as is (components in
    /// [-1, 1], averaged and not renormalised), 0 on a miss.
    Normal,
    /// Distance along the camera ray to the first hit, 0 on a miss.
    Depth,
    /// Samples taken in the pixel (all three channels).
    Spp,
}

impl Aov {
    /// Every AOV, in sort order.
    pub const ALL: [Aov; 4] = [Aov::Albedo, Aov::Normal, Aov::Depth, Aov::Spp];

    /// The name `--aov` takes and output files carry.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Spp => "spp",
        }
    }

    /// Parse a list such as `albedo,depth` (names may repeat across calls;
    /// the result is sorted and without duplicates).
    pub fn parse_list<S: AsRef<str>>(items: &[S]) -> Result<Vec<Aov>, String> {
        let mut out = Vec::new();
        for item in items {
            for name in item.as_ref().split(',') {
                let name = name.trim();
                if name.is_empty() {
                    continue;
                }
                let a = Aov::ALL
                    .into_iter()
                    .find(|a| a.name() == name)
                    .ok_or_else(|| {
                        format!(
                            "unknown AOV '{name}'; the AOVs are: albedo, normal, depth, spp (repeat --aov or separate names by commas)"
                        )
                    })?;
                out.push(a);
            }
        }
        out.sort();
        out.dedup();
        Ok(out)
    }

    /// Whether the AOV needs the first camera-ray hit.
    pub fn needs_hit(self) -> bool {
        !matches!(self, Aov::Spp)
    }
}

/// One pixel's sums of the hit AOVs over its samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AovSample {
    /// Sum of [`Aov::Albedo`] values.
    pub albedo: DVec3,
    /// Sum of [`Aov::Normal`] values.
    pub normal: DVec3,
    /// Sum of [`Aov::Depth`] values.
    pub depth: f64,
}

impl AovSample {
    /// Add another pixel's (or sample's) sums.
    pub fn add(&mut self, o: &AovSample) {
        self.albedo += o.albedo;
        self.normal += o.normal;
        self.depth += o.depth;
    }
}

/// Per-pixel sums of the hit AOVs, in f64.
#[derive(Clone, Debug)]
pub struct AovBuffers {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    sums: Vec<AovSample>,
}

impl AovBuffers {
    /// Zeroed sums for a `width` x `height` film.
    pub fn new(width: u32, height: u32) -> AovBuffers {
        AovBuffers {
            width,
            height,
            sums: vec![AovSample::default(); width as usize * height as usize],
        }
    }

    /// Add one sample's AOVs to pixel index `pixel` (row-major).
    pub fn add(&mut self, pixel: usize, s: &AovSample) {
        self.sums[pixel].add(s);
    }

    /// The mean of `aov` per pixel, dividing by the pixel's sample counts
    /// (zero where no sample was taken). `Spp` gives the counts themselves.
    pub fn image(&self, aov: Aov, counts: &[u32]) -> Image {
        let pixels = self
            .sums
            .iter()
            .zip(counts)
            .map(|(s, &n)| {
                if aov == Aov::Spp {
                    return [n as f32; 3];
                }
                if n == 0 {
                    return [0.0; 3];
                }
                let k = 1.0 / n as f64;
                let v = match aov {
                    Aov::Albedo => s.albedo * k,
                    Aov::Normal => s.normal * k,
                    _ => DVec3::splat(s.depth * k),
                };
                [v.x as f32, v.y as f32, v.z as f32]
            })
            .collect();
        Image {
            width: self.width,
            height: self.height,
            pixels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_lists() {
        assert_eq!(
            Aov::parse_list(&["depth,albedo", "spp", "depth"]).unwrap(),
            vec![Aov::Albedo, Aov::Depth, Aov::Spp]
        );
        let e = Aov::parse_list(&["albedo,colour"]).unwrap_err();
        assert!(
            e.contains("unknown AOV 'colour'") && e.contains("normal"),
            "{e}"
        );
        assert!(Aov::parse_list::<&str>(&[]).unwrap().is_empty());
    }

    #[test]
    fn means_per_pixel() {
        let mut b = AovBuffers::new(2, 1);
        b.add(
            0,
            &AovSample {
                albedo: DVec3::splat(1.0),
                normal: DVec3::new(0.0, 0.0, 2.0),
                depth: 6.0,
            },
        );
        let counts = [2, 0];
        assert_eq!(b.image(Aov::Albedo, &counts).pixels[0], [0.5; 3]);
        assert_eq!(b.image(Aov::Normal, &counts).pixels[0], [0.0, 0.0, 1.0]);
        assert_eq!(b.image(Aov::Depth, &counts).pixels[0], [3.0; 3]);
        assert_eq!(b.image(Aov::Depth, &counts).pixels[1], [0.0; 3]);
        assert_eq!(b.image(Aov::Spp, &counts).pixels, vec![[2.0; 3], [0.0; 3]]);
    }
}
