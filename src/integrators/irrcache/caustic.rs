//! The caustic term at a camera ray's first diffuse vertex: the inner photon
//! mapper's caustic map, read per camera sample by its k-nearest radiance
//! estimate, or from caustic irradiance precomputed at a fraction of the
//! caustic photons.
//!
//! ```xml
//! <integrator type="irrcache">
//!     <float name="caustic_precomputed_fraction" value="0.25"/>
//! </integrator>
//! ```
//!
//! - `caustic_precomputed_fraction` [0; under `--time` 0.25 unless given]:
//!   after the photon pass, the caustic map's k-nearest irradiance estimate
//!   is computed once at every `1/fraction`-th caustic photon (in tracing
//!   order), and a camera sample on a Lambertian surface reads the **one**
//!   nearest of these within the caustic radius whose normal agrees and
//!   whose own estimate's disc holds the query
//!   ([`RadianceMap::lookup_in_own_disc`], [`OWN_DISC_REACH`];
//!   [`RadianceMap`], Christensen 1999's precomputed irradiance applied to
//!   the caustic map instead of the global one), `L = rho/pi E`, instead
//!   of searching the k nearest caustic photons itself. Where none agrees
//!   (sparse caustic photons, a corner) the full estimate is read (counted
//!   in the report as `caustic_fallbacks`). 0 reads the full estimate at
//!   every sample.
//!
//! Why: on a caustic scene the k = 50 search at every camera sample was most
//! of a render sample's instructions (8.7k of 13.7k on the Cornell box with
//! a mirror and a glass sphere; BENCHMARKS.md, branch `irrrender`), and the
//! Russian roulette that halved it (`caustic_lookups`) tripled the caustic
//! term's noise. A precomputed value costs a nearest-one search (about 1.4k
//! instructions, branch `radlookup`), so every sample can read it. The
//! value read is the estimate at a photon within about the radiance
//! photons' spacing of the query, `r_k / sqrt(k fraction)` where the
//! estimate's own radius is `r_k`: a resampling finer than the estimate's
//! blur (measured in BENCHMARKS.md, branch `causticest`).
//!
//! Under `--time` the precomputation is charged to the budget as the global
//! map's is: a pilot of 256 estimates times the fraction asked for, lowered
//! (to at least 1/32) if that would take more than
//! [`PRECOMPUTE_SHARE`] of the time left, and the build stops at that share.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Instant;

use glam::Vec3;

use super::DiffusePoint;
use crate::integrators::photonmapper::PhotonMapper;
use crate::photon::precomputed::RadianceMap;
use crate::scene::{Bsdf, Properties};

/// `caustic_precomputed_fraction` under a budget unless given.
pub(super) const BUDGET_FRACTION: f32 = 0.25;
/// Share of the time left that the caustic precomputation may take under a
/// budget.
const PRECOMPUTE_SHARE: f64 = 0.05;
/// Least fraction a budget lowers the precomputation to.
const MIN_FRACTION: f32 = 1.0 / 32.0;
/// A precomputed value is read only where the query lies within this many
/// of its own estimate's radii ([`RadianceMap::lookup_in_own_disc`]). At
/// 1 the caustic term against a converged one (12M caustic photons, k =
/// 300) on the glass box had 2.9e-5 relMSE against the full estimate's
/// 2.0e-5 with 1.4% of the reads falling back; the plain nearest lookup
/// (any distance within the caustic radius) 2.3e-4, from the sphere's
/// contact shadow where the nearest radiance photon lay across the
/// caustic's edge; 2 radii 9.1e-5, 0.5 2.1e-5 with 16% falling back
/// (BENCHMARKS.md, branch `causticest`).
const OWN_DISC_REACH: f32 = 1.0;

/// How the caustic map is read at the first diffuse vertex.
pub(super) struct CausticRead {
    /// `caustic_precomputed_fraction` (0: the full estimate per sample).
    pub(super) fraction: f32,
    given: bool,
    /// The precomputed caustic irradiance, where built.
    map: Option<RadianceMap>,
    /// Reads of the precomputed map, and those that found no agreeing
    /// radiance photon (the full estimate read instead).
    reads: AtomicU64,
    fallbacks: AtomicU64,
}

impl CausticRead {
    /// `caustic_precomputed_fraction` from the irrcache block.
    pub(super) fn from_props(p: &Properties) -> Result<CausticRead, String> {
        let fraction = p.float("caustic_precomputed_fraction", 0.0)? as f32;
        if !(0.0..=1.0).contains(&fraction) {
            return Err(format!(
                "integrator 'irrcache': caustic_precomputed_fraction must be in [0, 1], got {fraction}"
            ));
        }
        Ok(CausticRead {
            fraction,
            given: p.get("caustic_precomputed_fraction").is_some(),
            map: None,
            reads: AtomicU64::new(0),
            fallbacks: AtomicU64::new(0),
        })
    }

    /// Whether the precomputed caustic irradiance is read.
    pub(super) fn precomputed(&self) -> bool {
        self.map.as_ref().is_some_and(|m| !m.is_empty())
    }

    /// Before the inner photon mapper's `preprocess`: under a budget the
    /// fraction is [`BUDGET_FRACTION`] unless given; where it is above 0
    /// the photon mapper keeps its caustic photons for [`Self::build`].
    pub(super) fn before_photons(&mut self, pm: &mut PhotonMapper, budget: bool) {
        if budget && !self.given {
            self.fraction = BUDGET_FRACTION;
        }
        pm.keep_caustic_photons = self.fraction > 0.0;
    }

    /// After the photon pass: precompute the caustic irradiance at the
    /// fraction's share of the caustic photons (within its share of the
    /// time to `deadline`), the choice and its cost to `choices` and `log`.
    pub(super) fn build(
        &mut self,
        pm: &mut PhotonMapper,
        deadline: Option<Instant>,
        choices: &mut Vec<String>,
        log: &mut Vec<String>,
    ) {
        self.map = None;
        let raw = std::mem::take(&mut pm.kept_caustic_photons);
        pm.keep_caustic_photons = false;
        let (Some(cmap), true) = (pm.caustic_map(), self.fraction > 0.0) else {
            return;
        };
        if raw.is_empty() {
            return;
        }
        let params = pm.estimate_params(true);
        let mut fraction = self.fraction;
        let mut until = None;
        if let Some(d) = deadline {
            let left = d.saturating_duration_since(Instant::now()).as_secs_f64();
            let per = RadianceMap::time_per_estimate(cmap, &raw, &params, 256);
            let threads = rayon::current_num_threads().max(1) as f64;
            let n = raw.len() as f64;
            let share = left * PRECOMPUTE_SHARE;
            let predicted = n * fraction as f64 * per / threads;
            if predicted > share {
                fraction = ((share * threads / (n * per.max(1e-12))) as f32)
                    .clamp(MIN_FRACTION.min(fraction), fraction);
            }
            choices.push(format!(
                "caustic_precomputed_fraction {fraction:.4} (of {:.4} asked): a pilot of 256 caustic irradiance estimates at k = {} took {:.1} us each; {n:.0} caustic photons x {:.4} on {threads} threads predicted {predicted:.2} s against the {share:.2} s share ({:.0}% of the {left:.2} s left); a camera sample then reads the nearest precomputed value instead of a k-nearest search",
                self.fraction,
                params.k,
                per * 1e6,
                self.fraction,
                PRECOMPUTE_SHARE * 100.0
            ));
            until = Some(Instant::now() + std::time::Duration::from_secs_f64(share));
        }
        let rm = RadianceMap::build_until(cmap, &raw, fraction, &params, until);
        log.push(format!(
            "precomputed caustic irradiance: {} caustic radiance photons ({} of the caustic map), {:.1} MiB, {:.0} ms",
            rm.len(),
            rm.share_text(),
            rm.bytes() as f64 / (1 << 20) as f64,
            rm.millis
        ));
        self.map = Some(rm);
    }

    /// The caustic radiance leaving `dp` toward the camera (before the
    /// chain's throughput): the nearest agreeing precomputed value's
    /// `rho E / pi` where built and the surface's Lambertian side is known,
    /// else the caustic map's k-nearest estimate.
    pub(super) fn radiance(&self, pm: &PhotonMapper, dp: &DiffusePoint, b: &Bsdf) -> Vec3 {
        if let (Some(rm), Some((n_s, n_g))) = (&self.map, dp.side) {
            let it = &dp.it;
            // `lambertian_radiance_estimate`'s sides: nothing leaves
            // toward a viewer behind the side the BSDF shows.
            if !(it.wo.dot(n_s) > 0.0 && it.wo.dot(n_g) > 0.0 && dp.rho.max_element() > 0.0) {
                return Vec3::ZERO;
            }
            // The estimate's disc: on the viewer's side of the geometric
            // normal, half-thickness `disc` caustic radii.
            let n = if it.wo.dot(it.point.n) >= 0.0 {
                it.point.n
            } else {
                -it.point.n
            };
            let p = pm.estimate_params(true);
            let half = p.disc * p.max_dist2.sqrt();
            self.reads.fetch_add(1, Relaxed);
            if let Some(e) = rm.lookup_in_own_disc(it.point.p, n, p.max_dist2, half, OWN_DISC_REACH)
            {
                return dp.rho * e * std::f32::consts::FRAC_1_PI;
            }
            self.fallbacks.fetch_add(1, Relaxed);
        }
        pm.with_nearest(|buf| match dp.side {
            Some(normals) => pm.caustic_radiance_lambertian(&dp.it, normals, dp.rho, buf),
            None => pm.caustic_radiance(&dp.it, b, buf),
        })
    }

    /// Append the precomputed map (if any) to saved preprocessing.
    pub(super) fn write(&self, w: &mut crate::codec::Writer) {
        w.bool(self.map.is_some());
        if let Some(m) = &self.map {
            m.write(w);
        }
    }

    /// Read what [`Self::write`] wrote. A fraction of 0 given to this run
    /// (`-P caustic_precomputed_fraction=0` with `--load-preprocess`; the
    /// file's key does not hold the integrator's parameters) drops the
    /// loaded values: 0 reads the full estimate at every sample. A fraction
    /// above 0 given to a run whose loaded file holds no precomputed values
    /// (saved with 0) cannot build them (the loaded caustic map keeps no
    /// surface normals): every sample reads the full estimate, and `log`
    /// says so.
    pub(super) fn read(
        &mut self,
        r: &mut crate::codec::Reader,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        self.map = if r.bool()? {
            Some(RadianceMap::read(r)?)
        } else {
            None
        };
        if self.given && self.fraction == 0.0 {
            self.map = None;
        }
        if self.given && self.fraction > 0.0 && self.map.is_none() {
            log.push(format!(
                "warning: caustic_precomputed_fraction {} given, but the loaded preprocess holds no precomputed caustic irradiance (saved with 0): every camera sample reads the caustic map's k-nearest estimate; save the preprocess with this fraction to read precomputed values",
                self.fraction
            ));
        }
        Ok(())
    }

    /// The report's entries.
    pub(super) fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "caustic_precomputed_fraction": self.map.as_ref().map_or(0.0, |m| m.fraction),
            "caustic_radiance_photons": self.map.as_ref().map_or(0, |m| m.len()),
            "caustic_precompute_millis": self.map.as_ref().map_or(0.0, |m| m.millis),
            "caustic_precomputed_reads": self.reads.load(Relaxed),
            "caustic_fallbacks": self.fallbacks.load(Relaxed),
        })
    }
}
