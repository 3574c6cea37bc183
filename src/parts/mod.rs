//! Renders split by sample range, and their exact merge: the part file
//! format shared by `render --part I/N`, interrupted renders
//! (`render --resume`) and `caustica merge`.
//!
//! Sample `i` of pixel `p` is keyed by `(seed, p, i)` alone, so the samples
//! `a..b` of a render are the same samples whichever process takes them.
//! Part `I` of `N` (I counted from 0) takes the indices
//! `floor(I spp / N) .. floor((I+1) spp / N)` of the render's `spp`; the
//! per-pixel sums of the parts add up to the sums of the whole render. They
//! are f64 sums grouped by pass, and the grouping differs (a part's passes
//! restart at its first sample), so the merged sums equal the single
//! render's to f64 rounding (relative 1e-15 per addition), and the f32
//! image to one f32 rounding: a relative difference of at most ~1.2e-7
//! per pixel, most pixels bit-identical.
//!
//! # The file
//!
//! An OpenEXR file, one layer, uncompressed-lossless (ZIP) scan lines:
//!
//! | channel | type | holds |
//! |---|---|---|
//! | `R`, `G`, `B` | f32 | the image of the part (sum / weight), for any viewer |
//! | `sum.{R,G,B}.hi`, `.lo` | u32 | the f64 per-pixel weighted sums, high and low 32 bits |
//! | `weight.hi`, `weight.lo` | u32 | the f64 per-pixel filter-weight sums |
//! | `count` | u32 | samples taken per pixel |
//!
//! The f64 sums are stored bit for bit (EXR has no f64 channel), so a merge
//! is exact whatever the reconstruction filter. Header attributes (text):
//! `caustica.format` ([`FORMAT`]), `caustica.version`, `caustica.scene`
//! (the path, for messages only), `caustica.digest` (see [`digest`]),
//! `caustica.integrator` and `caustica.sampler` (their full parameter
//! sets), `caustica.seed`, `caustica.spp` (the total the parts divide),
//! `caustica.ranges` (the sample ranges done, e.g. `0-16,32-48`),
//! `caustica.part` (`I/N`, informative).
//!
//! Every pixel of a part must hold exactly the samples of its ranges
//! (checked on reading), which is why adaptive sampling, which stops pixels
//! at different counts, is refused with parts and resume. A `--time` budget
//! per part is allowed with an explicit `--spp` (the total the ranges
//! divide): the part records the prefix of its range it reached, and the
//! merge reports the rest as missing.

pub mod cli;
pub mod digest;
pub mod preprocess;

use std::collections::HashMap;
use std::path::Path;

use exr::prelude::{
    read, AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Layer, LayerAttributes,
    ReadChannels, ReadLayers, SmallVec, Text, WritableImage,
};
use glam::DVec3;

use crate::film::output::temp_path;
use crate::film::Film;

/// The value of the `caustica.format` attribute.
pub const FORMAT: &str = "caustica-part-1";

/// Largest part file accepted, in pixels (the film's limit, 2^28).
pub const MAX_PIXELS: u64 = 1 << 28;

/// What a part file says about itself.
#[derive(Clone, Debug, PartialEq)]
pub struct PartInfo {
    /// `caustica.version`: the version of caustica that wrote the part.
    pub version: String,
    /// The scene path, for messages (not compared).
    pub scene: String,
    /// `caustica.digest`: the scene digest ([`digest::scene_digest`]).
    pub digest: String,
    /// `caustica.integrator`: the integrator and its full parameter set.
    pub integrator: String,
    /// `caustica.sampler`: the sampler and its full parameter set.
    pub sampler: String,
    /// `caustica.seed`: the render's seed.
    pub seed: u64,
    /// Film width in pixels.
    pub width: u32,
    /// Film height in pixels.
    pub height: u32,
    /// Samples per pixel of the whole render.
    pub spp: u32,
    /// Sample ranges done, sorted, disjoint.
    pub ranges: Vec<(u32, u32)>,
    /// `I/N` of `--part`, informative.
    pub part: String,
}

/// A part: what it is and its film.
pub struct Part {
    /// The header.
    pub info: PartInfo,
    /// The per-pixel f64 sums, weights and counts.
    pub film: Film,
}

/// Integrators whose sample ranges cannot be rendered apart: `sppm` is
/// progressive (pass `k`'s radii and flux depend on every pass before it),
/// so a range of its passes is not a part of the whole.
pub const NOT_SPLITTABLE: &[&str] = &["sppm"];

/// `Err` with the reason if the integrator `kind` cannot be split into
/// parts or resumed.
pub fn check_splittable(kind: &str) -> Result<(), String> {
    if NOT_SPLITTABLE.contains(&kind) {
        return Err(format!(
            "integrator '{kind}' cannot be split into parts or resumed: it is progressive (each \
             pass shrinks the radii from the photons of all passes before it), so a range of its \
             passes is not a part of the whole render"
        ));
    }
    if EXTRA_CHANNELS.contains(&kind) {
        return Err(format!(
            "integrator '{kind}' cannot be split into parts or resumed: it writes extra film \
             channels, and a part file holds the R, G, B sums only"
        ));
    }
    Ok(())
}

/// Integrators that write channels beyond R, G, B (which part files do not
/// hold).
pub const EXTRA_CHANNELS: &[&str] = &["moment", "aov"];

/// The range of part `i` of `n` of `spp` samples.
pub fn part_range(i: u32, n: u32, spp: u32) -> (u32, u32) {
    let at = |k: u32| ((k as u64 * spp as u64) / n.max(1) as u64) as u32;
    (at(i), at(i + 1))
}

/// Parse `I/N` (I from 0 to N-1).
pub fn parse_part(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--part {s}: expected I/N with 0 <= I < N, e.g. 0/4 (I counts from 0)");
    let (a, b) = s.split_once('/').ok_or_else(bad)?;
    let i: u32 = a.trim().parse().map_err(|_| bad())?;
    let n: u32 = b.trim().parse().map_err(|_| bad())?;
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// `0-16,32-48`.
pub fn format_ranges(r: &[(u32, u32)]) -> String {
    if r.is_empty() {
        return "none".into();
    }
    r.iter()
        .map(|(a, b)| format!("{a}-{b}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Inverse of [`format_ranges`]: sorted, non-empty, disjoint ranges.
pub fn parse_ranges(s: &str) -> Result<Vec<(u32, u32)>, String> {
    if s == "none" {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for t in s.split(',') {
        let (a, b) = t
            .split_once('-')
            .ok_or_else(|| format!("sample range '{t}': expected START-END"))?;
        let (a, b): (u32, u32) = (
            a.parse()
                .map_err(|_| format!("sample range '{t}': bad start"))?,
            b.parse()
                .map_err(|_| format!("sample range '{t}': bad end"))?,
        );
        if a >= b {
            return Err(format!("sample range '{t}' is empty"));
        }
        out.push((a, b));
    }
    out.sort();
    if out.windows(2).any(|w| w[0].1 > w[1].0) {
        return Err(format!("sample ranges {s} overlap"));
    }
    Ok(out)
}

/// Sorted union of ranges, with touching ranges joined; `Err` names the
/// first overlap.
pub fn union(ranges: &[(u32, u32)]) -> Result<Vec<(u32, u32)>, (u32, u32)> {
    let mut r = ranges.to_vec();
    r.sort();
    let mut out: Vec<(u32, u32)> = Vec::new();
    for (a, b) in r {
        match out.last_mut() {
            Some(last) if a < last.1 => return Err((a, b.min(last.1))),
            Some(last) if a == last.1 => last.1 = b,
            _ => out.push((a, b)),
        }
    }
    Ok(out)
}

/// The parts of `0..spp` not in `done` (sorted, disjoint).
pub fn missing(done: &[(u32, u32)], spp: u32) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    let mut at = 0;
    for &(a, b) in done {
        if a > at {
            out.push((at, a.min(spp)));
        }
        at = at.max(b);
    }
    if at < spp {
        out.push((at, spp));
    }
    out.retain(|(a, b)| a < b);
    out
}

/// Total samples in `ranges`.
pub fn range_len(ranges: &[(u32, u32)]) -> u64 {
    ranges.iter().map(|(a, b)| (b - a) as u64).sum()
}

impl PartInfo {
    /// Why `self` and `o` cannot be parts of one render, if they cannot.
    pub fn mismatch(&self, o: &PartInfo) -> Option<String> {
        let fields: [(&str, String, String); 8] = [
            ("caustica version", self.version.clone(), o.version.clone()),
            ("scene digest", self.digest.clone(), o.digest.clone()),
            ("seed", self.seed.to_string(), o.seed.to_string()),
            ("integrator", self.integrator.clone(), o.integrator.clone()),
            ("sampler", self.sampler.clone(), o.sampler.clone()),
            ("width", self.width.to_string(), o.width.to_string()),
            ("height", self.height.to_string(), o.height.to_string()),
            ("total spp", self.spp.to_string(), o.spp.to_string()),
        ];
        fields
            .into_iter()
            .find(|(_, a, b)| a != b)
            .map(|(what, a, b)| format!("different {what}: {} vs {}", short(&a), short(&b)))
    }

    fn attributes(&self) -> Vec<(&'static str, String)> {
        vec![
            ("caustica.format", FORMAT.to_string()),
            ("caustica.version", self.version.clone()),
            ("caustica.scene", self.scene.clone()),
            ("caustica.digest", self.digest.clone()),
            ("caustica.integrator", self.integrator.clone()),
            ("caustica.sampler", self.sampler.clone()),
            ("caustica.seed", self.seed.to_string()),
            ("caustica.spp", self.spp.to_string()),
            ("caustica.ranges", format_ranges(&self.ranges)),
            ("caustica.part", self.part.clone()),
        ]
    }
}

/// At most ~100 characters of `s`, for messages.
fn short(s: &str) -> String {
    if s.chars().count() <= 100 {
        s.to_string()
    } else {
        format!("{}...", s.chars().take(97).collect::<String>())
    }
}

/// EXR text attributes hold bytes 0-255: escape the rest.
fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| {
            if (' '..='~').contains(&c) {
                c.to_string()
            } else {
                format!("\\u{{{:x}}}", c as u32)
            }
        })
        .collect()
}

fn split64(v: f64) -> (u32, u32) {
    let b = v.to_bits();
    ((b >> 32) as u32, b as u32)
}

fn join64(hi: u32, lo: u32) -> f64 {
    f64::from_bits(((hi as u64) << 32) | lo as u64)
}

/// Write a part file (atomically: a temporary file renamed into place).
pub fn write_part(path: &Path, part: &Part) -> Result<(), String> {
    let f = &part.film;
    if !f.extra_names().is_empty() {
        return Err(format!(
            "{}: a part holds R, G, B only; this integrator writes the extra channels {} (render it on one machine)",
            path.display(),
            f.extra_names().join(", ")
        ));
    }
    let n = f.width as usize * f.height as usize;
    let sums = f.sums();
    let weights = f.weights();
    let counts = f.counts();
    let image = f.image();
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        channels.push(AnyChannel::new(
            *name,
            FlatSamples::F32(image.pixels.iter().map(|p| p[c]).collect()),
        ));
        let (mut hi, mut lo) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for s in &sums {
            let (h, l) = split64(s[c]);
            hi.push(h);
            lo.push(l);
        }
        channels.push(AnyChannel::new(
            format!("sum.{name}.hi").as_str(),
            FlatSamples::U32(hi),
        ));
        channels.push(AnyChannel::new(
            format!("sum.{name}.lo").as_str(),
            FlatSamples::U32(lo),
        ));
    }
    let (hi, lo): (Vec<u32>, Vec<u32>) = weights.iter().map(|&w| split64(w)).unzip();
    channels.push(AnyChannel::new("weight.hi", FlatSamples::U32(hi)));
    channels.push(AnyChannel::new("weight.lo", FlatSamples::U32(lo)));
    channels.push(AnyChannel::new("count", FlatSamples::U32(counts.to_vec())));
    let mut attrs = LayerAttributes::default();
    for (k, v) in part.info.attributes() {
        let text = Text::new_or_none(ascii(&v))
            .ok_or_else(|| format!("{}: attribute {k} cannot be stored", path.display()))?;
        attrs
            .other
            .insert(Text::from(k), AttributeValue::Text(text));
    }
    let layer = Layer::new(
        (f.width as usize, f.height as usize),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let img = exr::image::Image::from_layer(layer);
    let tmp = temp_path(path);
    if let Err(e) = img.write().to_file(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!(
            "{}: could not write the part file: {e}",
            path.display()
        ));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!(
            "{}: could not move the part file into place: {e}",
            path.display()
        )
    })
}

fn text_attr(other: &HashMap<Text, AttributeValue>, key: &str) -> Option<String> {
    match other.get(&Text::from(key)) {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    }
}

/// Read and check the header of a part file (no pixel data).
pub fn read_info(path: &Path) -> Result<PartInfo, String> {
    let p = path.display();
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| format!("{p}: not a readable OpenEXR file ({e})"))?;
    if meta.headers.len() != 1 {
        return Err(format!(
            "{p}: not a caustica part file ({} layers, a part has one)",
            meta.headers.len()
        ));
    }
    let h = &meta.headers[0];
    let other = &h.own_attributes.other;
    match text_attr(other, "caustica.format") {
        Some(f) if f == FORMAT => {}
        Some(f) => {
            return Err(format!(
                "{p}: part format '{}', this build reads '{FORMAT}'",
                short(&f)
            ))
        }
        None => {
            return Err(format!(
                "{p}: not a caustica part file (no caustica.format attribute; a plain image cannot be merged or resumed)"
            ))
        }
    }
    let get = |k: &str| text_attr(other, k).ok_or_else(|| format!("{p}: attribute {k} is missing"));
    let num = |k: &str| -> Result<u64, String> {
        let v = get(k)?;
        v.parse()
            .map_err(|_| format!("{p}: attribute {k} = '{}' is not a number", short(&v)))
    };
    let (w, hgt) = (h.layer_size.x() as u64, h.layer_size.y() as u64);
    if w == 0 || hgt == 0 || w * hgt > MAX_PIXELS || w > u32::MAX as u64 || hgt > u32::MAX as u64 {
        return Err(format!(
            "{p}: {w}x{hgt} pixels: a part holds 1 to {MAX_PIXELS} pixels"
        ));
    }
    let spp = num("caustica.spp")?;
    if spp == 0 || spp > u32::MAX as u64 {
        return Err(format!("{p}: caustica.spp = {spp} is out of range"));
    }
    let ranges = parse_ranges(&get("caustica.ranges")?).map_err(|e| format!("{p}: {e}"))?;
    if ranges.last().is_some_and(|r| r.1 as u64 > spp) {
        return Err(format!("{p}: sample ranges go past the total of {spp}"));
    }
    Ok(PartInfo {
        version: get("caustica.version")?,
        scene: get("caustica.scene")?,
        digest: get("caustica.digest")?,
        integrator: get("caustica.integrator")?,
        sampler: get("caustica.sampler")?,
        seed: num("caustica.seed")?,
        width: w as u32,
        height: hgt as u32,
        spp: spp as u32,
        ranges,
        part: get("caustica.part")?,
    })
}

/// Read a part file: the header is checked first (format, sizes), then the
/// pixels (every channel present with its type, every pixel holding exactly
/// the samples of the ranges, finite sums). Corrupt, truncated and foreign
/// files are errors that name the file and the fault.
pub fn read_part(path: &Path) -> Result<Part, String> {
    let info = read_info(path)?;
    let p = path.display();
    let img = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| format!("{p}: damaged or truncated pixel data ({e})"))?;
    let layer = img.layer_data;
    let find = |name: &str| -> Result<&Vec<u32>, String> {
        let ch = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .ok_or_else(|| format!("{p}: channel {name} is missing"))?;
        match &ch.sample_data {
            FlatSamples::U32(v) => Ok(v),
            _ => Err(format!("{p}: channel {name} is not of type u32")),
        }
    };
    let n = info.width as usize * info.height as usize;
    let mut sums = vec![DVec3::ZERO; n];
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        let hi = find(&format!("sum.{name}.hi"))?;
        let lo = find(&format!("sum.{name}.lo"))?;
        if hi.len() != n || lo.len() != n {
            return Err(format!("{p}: channel sizes differ from {n} pixels"));
        }
        for i in 0..n {
            sums[i][c] = join64(hi[i], lo[i]);
        }
    }
    let (whi, wlo) = (find("weight.hi")?, find("weight.lo")?);
    let counts = find("count")?.clone();
    if whi.len() != n || wlo.len() != n || counts.len() != n {
        return Err(format!("{p}: channel sizes differ from {n} pixels"));
    }
    let weights: Vec<f64> = (0..n).map(|i| join64(whi[i], wlo[i])).collect();
    let expect = range_len(&info.ranges);
    if let Some(i) = (0..n).find(|&i| counts[i] as u64 != expect) {
        return Err(format!(
            "{p}: pixel ({}, {}) holds {} samples, its ranges {} are {expect}",
            i % info.width as usize,
            i / info.width as usize,
            counts[i],
            format_ranges(&info.ranges)
        ));
    }
    if let Some(i) = (0..n).find(|&i| !sums[i].is_finite() || !weights[i].is_finite()) {
        return Err(format!(
            "{p}: pixel ({}, {}) has a non-finite sum",
            i % info.width as usize,
            i / info.width as usize
        ));
    }
    let film = Film::from_sums(info.width, info.height, sums, &weights, counts)
        .map_err(|e| format!("{p}: {e}"))?;
    Ok(Part { info, film })
}

/// The result of [`merge`].
pub struct Merged {
    /// The merged part: the films added, its ranges the union of the inputs'.
    pub part: Part,
    /// Sample ranges of `0..spp` no part covered.
    pub missing: Vec<(u32, u32)>,
}

/// Merge parts of one render: they must agree on everything
/// [`PartInfo::mismatch`] compares, and no sample range may be in two of
/// them. The films are added in the order of their first sample (so the
/// result does not depend on the order of the arguments). Missing ranges
/// are an error unless `allow_missing`; then the merge holds what is there
/// and every pixel is still `sum / weight` of the samples it has.
pub fn merge(parts: Vec<(String, Part)>, allow_missing: bool) -> Result<Merged, String> {
    let Some((first_name, first)) = parts.first() else {
        return Err("merge: no part files given".into());
    };
    for (name, p) in &parts[1..] {
        if let Some(why) = first.info.mismatch(&p.info) {
            return Err(format!("{name} does not belong with {first_name}: {why}"));
        }
    }
    // Duplicated ranges, named by file.
    let mut all: Vec<(u32, u32, usize)> = Vec::new();
    for (k, (_, p)) in parts.iter().enumerate() {
        all.extend(p.info.ranges.iter().map(|&(a, b)| (a, b, k)));
    }
    all.sort();
    for w in all.windows(2) {
        if w[1].0 < w[0].1 {
            return Err(format!(
                "samples {}-{} are in both {} and {}: a range may be merged once",
                w[1].0,
                w[0].1.min(w[1].1),
                parts[w[0].2].0,
                parts[w[1].2].0
            ));
        }
    }
    let done = union(&all.iter().map(|&(a, b, _)| (a, b)).collect::<Vec<_>>())
        .map_err(|(a, b)| format!("samples {a}-{b} are in two parts"))?;
    let spp = first.info.spp;
    let miss = missing(&done, spp);
    if !miss.is_empty() && !allow_missing {
        return Err(format!(
            "sample ranges {} of {spp} are in no part (have {}); render them, or merge what is there with --allow-missing",
            format_ranges(&miss),
            format_ranges(&done)
        ));
    }
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&k| parts[k].1.info.ranges.first().copied());
    let info = PartInfo {
        ranges: done,
        part: "merged".into(),
        ..first.info.clone()
    };
    let mut film = Film::new(info.width, info.height);
    for k in order {
        film.add_film(&parts[k].1.film);
    }
    Ok(Merged {
        part: Part { info, film },
        missing: miss,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_ranges_tile_the_samples() {
        for (spp, n) in [(1, 1), (7, 3), (64, 4), (100, 7), (3, 5)] {
            let r: Vec<_> = (0..n).map(|i| part_range(i, n, spp)).collect();
            assert_eq!(r[0].0, 0);
            assert_eq!(r[n as usize - 1].1, spp);
            assert!(r.windows(2).all(|w| w[0].1 == w[1].0));
        }
        assert_eq!(parse_part("3/4").unwrap(), (3, 4));
        assert!(
            parse_part("4/4").is_err() && parse_part("1/0").is_err() && parse_part("x").is_err()
        );
    }

    #[test]
    fn ranges_union_missing_and_text() {
        let r = parse_ranges("32-48,0-16").unwrap();
        assert_eq!(r, vec![(0, 16), (32, 48)]);
        assert_eq!(format_ranges(&r), "0-16,32-48");
        assert!(parse_ranges("0-16,8-20").is_err());
        assert!(parse_ranges("5-5").is_err());
        assert_eq!(union(&[(16, 32), (0, 16)]).unwrap(), vec![(0, 32)]);
        assert_eq!(union(&[(0, 16), (8, 32)]).unwrap_err(), (8, 16));
        assert_eq!(missing(&[(0, 16), (32, 48)], 64), vec![(16, 32), (48, 64)]);
        assert!(missing(&[(0, 64)], 64).is_empty());
        assert_eq!(missing(&[], 8), vec![(0, 8)]);
    }

    #[test]
    fn f64_bits_survive_the_split() {
        for v in [0.0, -0.0, 1.0 / 3.0, 1e300, f64::MIN_POSITIVE, 123456.789] {
            let (h, l) = split64(v);
            assert_eq!(join64(h, l).to_bits(), v.to_bits());
        }
    }
}
