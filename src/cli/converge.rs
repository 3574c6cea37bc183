//! `caustica converge`: error against run time (or a swept parameter) for
//! several methods and seeds; the study itself is `caustica::report::converge`.

use caustica::accel::Backend;
use caustica::{cancel, report};

use crate::cli::{out, outln};
use crate::ConvergeArgs;

/// `caustica converge`.
pub fn run(a: ConvergeArgs) -> Result<(), String> {
    let cfg = report::converge::Config {
        scene: a.scene.scene.clone(),
        defines: super::parse_defines(&a.scene.defines)?,
        methods: a.methods,
        params: a.params,
        budget: a.budget,
        sweep: a.sweep,
        crop: a.crop,
        spp: a.spp.map(|n| n.min(u32::MAX as usize) as u32),
        steps: a.steps,
        seeds: a.seeds,
        seed: a.seed,
        reference: a.reference,
        reference_budget: a.reference_budget,
        out_dir: a.output.clone(),
        backend: match a.accel {
            Some(x) => Backend::parse(&x)?,
            None => Backend::default_available(),
        },
        progress: !a.quiet,
    };
    cancel::install()?;
    let study = super::thread_pool(a.scene.threads)?
        .install(|| report::converge::run(&cfg))
        .map_err(|e| {
            if cancel::cancelled() {
                format!(
                    "interrupted by {}: the study stopped; nothing more written in {}",
                    cancel::name(cancel::signal().unwrap_or(cancel::SIGINT)),
                    a.output.display()
                )
            } else {
                e
            }
        })?;
    outln!("{}\n", study.reference_text());
    out!("{}\n{}", study.table(), study.slopes_text());
    outln!(
        "study took {:.1} s; wrote converge.csv, converge.md, converge.png in {}",
        study.total_seconds,
        a.output.display()
    );
    Ok(())
}
