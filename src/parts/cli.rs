//! The command-line side of parts: `caustica merge`, and what `render
//! --part`, `--resume` and an interrupted render read and write.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use super::{format_ranges, merge, missing, part_range, read_part, write_part, Part, PartInfo};
use crate::film::{write_image, Film, ImageFormat};
use crate::integrators::{Context, Integrator, Stats};
use crate::render::{render_range, RenderResult, RenderSettings};

/// `caustica merge PARTS... -o OUT`: check, merge, write; nothing is
/// written unless every part reads and they belong together. An `.exr`
/// output is itself a part file (viewable RGB plus the sums), so merges can
/// be merged again or resumed; a `.png` is the image at `exposure`.
pub fn run_merge(
    inputs: &[PathBuf],
    output: &Path,
    allow_missing: bool,
    exposure: f32,
) -> Result<String, String> {
    let format = ImageFormat::from_path(output)?;
    if inputs.is_empty() {
        return Err("merge: give the part files to merge".into());
    }
    let t = Instant::now();
    let mut parts = Vec::with_capacity(inputs.len());
    for p in inputs {
        parts.push((p.display().to_string(), read_part(p)?));
    }
    let m = merge(parts, allow_missing)?;
    match format {
        ImageFormat::Exr => write_part(output, &m.part)?,
        ImageFormat::Png => write_image(&m.part.film.image(), output, exposure)?,
    }
    let i = &m.part.info;
    Ok(format!(
        "{}: merged {} parts, {}x{}, samples {} of {}{} in {:.2} s",
        output.display(),
        inputs.len(),
        i.width,
        i.height,
        format_ranges(&i.ranges),
        i.spp,
        if m.missing.is_empty() {
            String::new()
        } else {
            format!(
                " (missing {}: --allow-missing, each pixel is the mean of the samples it has)",
                format_ranges(&m.missing)
            )
        },
        t.elapsed().as_secs_f64()
    ))
}

/// What a render that writes or reads part state does: the identity of its
/// samples, the ranges still to render, and the film of those already done.
pub struct Plan {
    /// The identity of the render (scene digest, integrator, sampler, seed, spp, ranges done).
    pub info: PartInfo,
    /// The sample range this run owes: `0..spp`, or the part's.
    pub target: (u32, u32),
    /// Ranges of `target` still to render, in order.
    pub todo: Vec<(u32, u32)>,
    /// The samples already done (from `--resume`), or an empty film.
    pub film: Film,
}

/// The plan of a render: `part` (`I/N`) narrows it to one range, `resume`
/// reads a part file (a part, an interrupted render, a merge) whose ranges
/// it continues. The resumed file must be of this render (scene digest,
/// integrator, sampler, seed, size, total spp) and hold no samples outside
/// the target.
pub fn plan(
    info: PartInfo,
    part: Option<(u32, u32)>,
    resume: Option<&Path>,
) -> Result<Plan, String> {
    let target = match part {
        Some((i, n)) => part_range(i, n, info.spp),
        None => (0, info.spp),
    };
    if target.0 >= target.1 {
        return Err(format!(
            "part {} of {} samples per pixel is empty: use fewer parts or more samples",
            info.part, info.spp
        ));
    }
    let (done, film) = match resume {
        None => (Vec::new(), Film::new(info.width, info.height)),
        Some(path) => {
            let p = read_part(path)?;
            if let Some(why) = p.info.mismatch(&info) {
                return Err(format!(
                    "{}: cannot resume this render from it: {why}",
                    path.display()
                ));
            }
            if let Some(r) = p
                .info
                .ranges
                .iter()
                .find(|r| r.0 < target.0 || r.1 > target.1)
            {
                return Err(format!(
                    "{}: holds samples {}-{}, outside this render's {}-{}",
                    path.display(),
                    r.0,
                    r.1,
                    target.0,
                    target.1
                ));
            }
            (p.info.ranges.clone(), p.film)
        }
    };
    // Missing ranges of the target: missing of 0..end, from target.0 on.
    let todo = missing(&done, target.1)
        .into_iter()
        .filter_map(|(a, b)| {
            let a = a.max(target.0);
            (a < b).then_some((a, b))
        })
        .collect();
    Ok(Plan {
        info: PartInfo {
            ranges: done,
            ..info
        },
        target,
        todo,
        film,
    })
}

/// Render the plan's ranges in order into its film; stops at a
/// cancellation or the end of the time budget (which spans all ranges).
/// Returns the combined result (`spp_done` = samples per pixel now in the
/// film) and the plan's info with the ranges done.
pub fn render_plan(
    ctx: &Context,
    integrator: &dyn Integrator,
    settings: &RenderSettings,
    mut plan: Plan,
    cancel: &AtomicBool,
) -> (RenderResult, PartInfo) {
    let start = Instant::now();
    let mut stats = Stats::default();
    let mut samples = 0u64;
    let mut elapsed_completed = Duration::ZERO;
    let (mut cancelled, mut timed_out) = (false, false);
    let mut done = plan.info.ranges.clone();
    for &(a, b) in &plan.todo {
        let mut s = settings.clone();
        s.spp = b;
        if let Some(t) = settings.time_limit {
            match t.checked_sub(start.elapsed()) {
                Some(left) if !left.is_zero() => s.time_limit = Some(left),
                _ => {
                    timed_out = true;
                    break;
                }
            }
        }
        let before = start.elapsed();
        let r = render_range(ctx, integrator, &s, a, cancel);
        plan.film.add_film(&r.film);
        stats.merge(&r.stats);
        samples += r.samples;
        elapsed_completed = before + r.elapsed_completed;
        if r.spp_done > a {
            done.push((a, r.spp_done));
        }
        if r.cancelled || r.timed_out {
            cancelled = r.cancelled;
            timed_out = r.timed_out;
            break;
        }
    }
    let done = super::union(&done).unwrap_or(done);
    let spp_done = super::range_len(&done) as u32;
    let info = PartInfo {
        ranges: done,
        ..plan.info
    };
    (
        RenderResult {
            film: plan.film,
            stats,
            elapsed: start.elapsed(),
            elapsed_completed,
            spp_done,
            samples,
            converged: 0,
            cancelled,
            timed_out,
            aovs: Vec::new(),
            error_estimate: None,
            allocation: None,
        },
        info,
    )
}

/// Where an interrupted render's state goes: `<stem>.partial.exr` beside
/// the output.
pub fn partial_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    output.with_file_name(format!("{stem}.partial.exr"))
}

/// Write part state (`render --part`, an interrupted render).
pub fn write_state(path: &Path, info: PartInfo, film: Film) -> Result<(), String> {
    write_part(path, &Part { info, film })
}
