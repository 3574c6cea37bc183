//! A study's outputs: `converge.csv`, `converge.md` and `converge.png`.

use std::fmt::Write as _;
use std::path::Path;

use crate::film::output::write_file_atomically;
use crate::report::plot::{self, Curve, LineKind, LogLogPlot};

use super::error::log_slope;
use super::{ReferenceInfo, Row, Study};

/// Write `converge.csv`, `converge.md` and `converge.png` into `dir`.
pub fn write_outputs(study: &Study, dir: &Path) -> Result<(), String> {
    write_file_atomically(&dir.join("converge.csv"), study.csv().as_bytes())?;
    write_file_atomically(&dir.join("converge.md"), study.markdown().as_bytes())?;
    write_file_atomically(&dir.join("converge.png"), &study.plot_png()?)?;
    Ok(())
}

/// The columns of `converge.csv`.
pub const CSV_HEADER: &str =
    "method,budget_s,seconds_actual,preprocess_s,spp,seeds,relmse,rmse,bias2,variance";

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6e}")).unwrap_or_default()
}

impl Study {
    /// The rows as CSV ([`CSV_HEADER`]); bias2 and variance are empty with
    /// one seed.
    pub fn csv(&self) -> String {
        let mut s = String::from(CSV_HEADER);
        if self.swept.is_some() {
            s.push_str(",setting");
        }
        s.push('\n');
        for r in &self.rows {
            let _ = write!(
                s,
                "{},{:.4},{:.4},{:.4},{:.1},{},{:.6e},{:.6e},{},{}",
                r.method,
                r.budget,
                r.seconds,
                r.preprocess,
                r.spp,
                r.error.seeds,
                r.error.relmse,
                r.error.rmse,
                opt(r.error.bias2),
                opt(r.error.variance)
            );
            if let Some((_, t)) = &r.setting {
                s.push(',');
                s.push_str(t);
            }
            s.push('\n');
        }
        s
    }

    /// A row's x: the sweep's first value, else its actual seconds.
    fn x_of(r: &Row) -> f64 {
        r.setting.as_ref().map_or(r.seconds, |(x, _)| *x)
    }

    /// What the x axis is.
    fn x_name(&self) -> String {
        match &self.swept {
            Some(n) => n.first().cloned().unwrap_or_default(),
            None => "seconds".into(),
        }
    }

    fn rows_of<'a>(&'a self, method: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.method == method)
    }

    /// Slope of log relMSE against log seconds (a sweep: log of the first
    /// swept value) for `method`.
    pub fn slope(&self, method: &str) -> Option<f64> {
        let p: Vec<(f64, f64)> = self
            .rows_of(method)
            .map(|r| (Self::x_of(r), r.error.relmse))
            .collect();
        log_slope(&p)
    }

    /// Slope of log bias² against the same x (positive bias² only).
    pub fn bias_slope(&self, method: &str) -> Option<f64> {
        let p: Vec<(f64, f64)> = self
            .rows_of(method)
            .filter_map(|r| r.error.bias2.map(|b| (Self::x_of(r), b)))
            .collect();
        log_slope(&p)
    }

    /// The reference paragraph (also printed on stdout).
    pub fn reference_text(&self) -> String {
        match &self.reference {
            ReferenceInfo::File(p) => format!(
                "Reference: `{}` (read from file; its own noise is not known here and \
                 counts as bias²).",
                p.display()
            ),
            ReferenceInfo::Rendered {
                path,
                seconds,
                budget,
                spp,
                seeds,
                noise_relmse,
            } => format!(
                "Reference: rendered here with `path` in {seconds:.1} s (budget {budget:.1} s as two \
                 halves of seeds {:#x} and {:#x}: {} + {} spp), written to `{}`. Its own noise, \
                 estimated from the difference of the halves: relMSE {noise_relmse:.3e}; it counts \
                 as bias² in every row, so bias² below about that is not resolved.",
                seeds.0,
                seeds.1,
                spp.0,
                spp.1,
                path.display()
            ),
        }
    }

    /// The Markdown table of the rows, without the heading.
    pub fn table(&self) -> String {
        let sweep = self.swept.is_some();
        let mut s = String::from(if sweep {
            "| method | setting | budget s | actual s | preprocess s | spp | relMSE | RMSE | bias² | variance |\n\
             |---|---|---|---|---|---|---|---|---|---|\n"
        } else {
            "| method | budget s | actual s | preprocess s | spp | relMSE | RMSE | bias² | variance |\n\
             |---|---|---|---|---|---|---|---|---|\n"
        });
        let e = |v: Option<f64>| v.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "–".into());
        for r in &self.rows {
            let setting = r
                .setting
                .as_ref()
                .map(|(_, t)| format!(" {t} |"))
                .unwrap_or_default();
            let budget = if r.budget.is_finite() {
                format!("{:.3}", r.budget)
            } else {
                "–".into()
            };
            let _ = writeln!(
                s,
                "| {} |{setting} {budget} | {:.3}{} | {:.3} | {:.1} | {:.3e} | {:.3e} | {} | {} |",
                r.method,
                r.seconds,
                if r.seconds > r.budget * 1.05 {
                    " (over)"
                } else {
                    ""
                },
                r.preprocess,
                r.spp,
                r.error.relmse,
                r.error.rmse,
                e(r.error.bias2),
                e(r.error.variance)
            );
        }
        s
    }

    /// One line per method: slope of the relMSE curve, and the bias share
    /// at the largest budget (a sweep: also the slope of bias², and the
    /// share at the last setting).
    pub fn slopes_text(&self) -> String {
        let mut s = String::new();
        let x = self.x_name();
        for (m, _) in &self.methods {
            let slope = self
                .slope(m)
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "n/a (fewer than two distinct times)".into());
            if self.swept.is_some() {
                let b = self
                    .bias_slope(m)
                    .map(|v| format!("{v:.2}"))
                    .unwrap_or_else(|| "n/a".into());
                let share = self
                    .rows_of(m)
                    .last()
                    .and_then(|r| r.error.bias2.map(|b| b / r.error.relmse))
                    .map(|f| format!("; bias² is {:.0}% of relMSE at the last setting", 100.0 * f))
                    .unwrap_or_default();
                let _ = writeln!(
                    s,
                    "- `{m}`: slope of log relMSE against log {x} {slope}, of log bias² {b}{share}"
                );
                continue;
            }
            let last = self.rows_of(m).last();
            let share = last
                .and_then(|r| r.error.bias2.map(|b| b / r.error.relmse))
                .map(|f| {
                    format!(
                        "; bias² is {:.0}% of relMSE at the largest budget",
                        100.0 * f
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "- `{m}`: slope of log relMSE against log seconds {slope}{share}"
            );
        }
        s
    }

    /// The whole `converge.md`.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        match &self.swept {
            Some(names) => {
                let _ = writeln!(
                    s,
                    "# Error against {}: `{}`\n\nSwept: {} (rows of one method zipped).\n",
                    self.x_name(),
                    self.scene.display(),
                    names.join(", ")
                );
            }
            None => {
                let _ = writeln!(s, "# Error against run time: `{}`\n", self.scene.display());
            }
        }
        let defines = if self.defines.is_empty() {
            "none".to_string()
        } else {
            self.defines
                .iter()
                .map(|(k, v)| format!("`-D {k}={v}`"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(
            s,
            "{}x{} pixels, defines {defines}; {} seed(s) from {} per method and budget; {} threads, \
             {}; study took {:.1} s.\n",
            self.width,
            self.height,
            self.seeds,
            self.seed,
            self.threads,
            self.accel,
            self.total_seconds
        );
        for (m, p) in &self.methods {
            let _ = writeln!(s, "- `{m}`: {p}");
        }
        if let Some([x0, y0, x1, y1]) = self.crop {
            let _ = writeln!(
                s,
                "\nThe error is measured over pixels x {x0}..{x1}, y {y0}..{y1} only (--crop)."
            );
        }
        let _ = writeln!(s, "\n{}\n", self.reference_text());
        s += &self.table();
        let _ = writeln!(
            s,
            "\nrelMSE and RMSE are means over seeds; bias² and variance are in relMSE units \
             (per pixel channel weighted by 1/(ref² + 0.01)), bias² + variance = relMSE. \
             \"actual s\" is preprocess plus the completed passes, averaged over seeds \
             (\"over\": the preprocess or the first pass alone took longer than the budget). \
             Rows of one method with the same spp in every seed hold the same images \
             (same seeds, same sample indices).\n"
        );
        s += &self.slopes_text();
        s
    }

    /// The log–log plot: relMSE (solid) and bias² (dashed) of each method
    /// against seconds, and the reference's noise (dotted) when known.
    pub fn plot_png(&self) -> Result<Vec<u8>, String> {
        let mut curves = Vec::new();
        for (i, (m, _)) in self.methods.iter().enumerate() {
            let rows: Vec<&Row> = self.rows_of(m).collect();
            curves.push(Curve {
                label: format!("{m} relMSE"),
                points: rows
                    .iter()
                    .map(|r| (Self::x_of(r), r.error.relmse))
                    .collect(),
                colour: i,
                style: LineKind::Solid,
            });
            if self.seeds >= 2 {
                curves.push(Curve {
                    label: format!("{m} bias^2"),
                    points: rows
                        .iter()
                        .map(|r| (Self::x_of(r), r.error.bias2.unwrap_or(f64::NAN)))
                        .collect(),
                    colour: i,
                    style: LineKind::Dashed,
                });
            }
        }
        if let ReferenceInfo::Rendered { noise_relmse, .. } = &self.reference {
            let x0 = self.rows.first().map_or(1.0, Self::x_of);
            curves.push(Curve {
                label: "reference noise".into(),
                points: vec![(x0, *noise_relmse)],
                colour: 0,
                style: LineKind::Guide,
            });
        }
        let name = self
            .scene
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        plot::render_png(&LogLogPlot {
            title: match &self.swept {
                Some(_) => format!(
                    "{name}: error against {} ({} seeds)",
                    self.x_name(),
                    self.seeds
                ),
                None => format!("{name}: error against time ({} seeds)", self.seeds),
            },
            x_label: self.x_name(),
            y_label: "relMSE".into(),
            curves,
            width: 800,
            height: 560,
        })
    }
}
