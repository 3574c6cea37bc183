//! Saving, loading and describing [`PhotonMapper`]'s maps: the
//! preprocess file's map section (`--save-preprocess`/`--load-preprocess`,
//! see `crate::parts::preprocess`), the log lines that say which maps were
//! built and why, and the `maps` object of the JSON report.

use std::sync::atomic::Ordering::Relaxed;

use serde_json::json;

use super::{gather_choice, plan_maps, plan_volume, volume, BuiltMap, MapPlan, PhotonMapper};
use crate::integrators::Context;
use crate::photon::kdtree::PhotonMap;
use crate::photon::precomputed::RadianceMap;

impl PhotonMapper {
    /// Append both maps (and what their report says) to `w`, for saved
    /// preprocessing; [`Self::read_maps`] is the inverse.
    pub(crate) fn write_maps(&self, w: &mut crate::codec::Writer) {
        for m in [&self.global, &self.caustic] {
            w.bool(m.map.is_some());
            w.u64(m.emitted);
            w.bool(m.capped);
            w.f64(m.millis);
            if let Some(map) = &m.map {
                map.write(w);
            }
        }
        w.f32(self.radius);
        w.f32(self.caustic_r);
        w.str(&self.radius_source.0);
        w.str(&self.radius_source.1);
        w.bool(self.radiance.is_some());
        if let Some(rm) = &self.radiance {
            rm.write(w);
        }
        w.bool(self.volume.map.is_some());
        w.u64(self.volume.emitted);
        w.bool(self.volume.capped);
        w.f64(self.volume.millis);
        if let Some(map) = &self.volume.map {
            map.write(w);
        }
    }

    /// Restore what [`Self::write_maps`] wrote, in place of pass 1.
    pub(crate) fn read_maps(
        &mut self,
        ctx: &Context,
        r: &mut crate::codec::Reader,
        log: &mut Vec<String>,
    ) -> Result<(), String> {
        let (gp, cp) = plan_maps(ctx.scene, self.global_photons, self.caustic_photons);
        let mut maps = Vec::new();
        for _ in 0..2 {
            let present = r.bool()?;
            let emitted = r.u64()?;
            let capped = r.bool()?;
            let millis = r.f64()?;
            let map = if present {
                Some(PhotonMap::read(r)?)
            } else {
                None
            };
            maps.push(BuiltMap {
                map,
                emitted,
                capped,
                millis,
            });
        }
        self.caustic = maps.pop().expect("two maps");
        self.global = maps.pop().expect("two maps");
        if self.global.map.is_some() != gp.build || self.caustic.map.is_some() != cp.build {
            return Err("the saved maps do not match what this scene and integrator build".into());
        }
        self.radius = r.f32()?;
        self.caustic_r = r.f32()?;
        if !(self.radius > 0.0 && self.caustic_r > 0.0) {
            return Err("photon maps: damaged: a radius is not positive".into());
        }
        self.radius_source = (r.str()?, r.str()?);
        self.radiance = if r.bool()? {
            Some(RadianceMap::read(r)?)
        } else {
            None
        };
        let vp = plan_volume(ctx.scene, self.volume_photons);
        let present = r.bool()?;
        self.volume = volume::VolumeState {
            emitted: r.u64()?,
            capped: r.bool()?,
            millis: r.f64()?,
            ..Default::default()
        };
        if present {
            self.volume.map = Some(PhotonMap::read(r)?);
        }
        if present != vp.build {
            return Err("the saved volume map does not match what this scene builds".into());
        }
        self.finish_volume(ctx, vp, log);
        self.log_maps(&gp, &cp, log);
        self.plans = Some((gp, cp));
        Ok(())
    }

    pub(super) fn log_maps(&self, gp: &MapPlan, cp: &MapPlan, log: &mut Vec<String>) {
        for (name, plan, m) in [("global", gp, &self.global), ("caustic", cp, &self.caustic)] {
            match &m.map {
                Some(map) => log.push(format!(
                    "{name} photon map: {} photons from {} emitted, {:.1} MiB, {:.0} ms{} ({})",
                    map.len(),
                    m.emitted,
                    map.bytes() as f64 / (1 << 20) as f64,
                    m.millis,
                    if m.capped {
                        "; stopped at the emission cap"
                    } else {
                        ""
                    },
                    plan.reason
                )),
                None => log.push(format!("{name} photon map: not built: {}", plan.reason)),
            }
        }
        log.push(format!(
            "photonmapper: global k={} r<={:.4} ({}), caustic k={} r<={:.4} ({}), {} gather rays, filter {:?}{}{}",
            self.global_lookup,
            self.radius,
            self.radius_source.0,
            self.caustic_lookup,
            self.caustic_r,
            self.radius_source.1,
            self.gather_rays,
            self.filter,
            if self.fast_estimate { ", fast estimate" } else { "" },
            if self.corner_guard > 0.0 {
                format!(", corner guard below {} global radii", self.corner_guard)
            } else {
                String::new()
            }
        ));
        for c in &self.choices {
            log.push(format!("photonmapper budget: {c}"));
        }
    }

    pub(super) fn report_json(&self) -> serde_json::Value {
        let (gp, cp) = self.plans.clone().unwrap_or((
            MapPlan {
                build: false,
                reason: "preprocess not run".into(),
            },
            MapPlan {
                build: false,
                reason: "preprocess not run".into(),
            },
        ));
        let one = |plan: &MapPlan, m: &BuiltMap| {
            json!({
                "built": m.map.is_some(),
                "photons": m.map.as_ref().map_or(0, |m| m.len()),
                "bytes": m.map.as_ref().map_or(0, |m| m.bytes()),
                "emitted": m.emitted,
                "capped": m.capped,
                "millis": m.millis,
                "reason": plan.reason,
            })
        };
        let guarded = self.guarded_hits.load(Relaxed);
        let gathers = self.gathers.load(Relaxed);
        json!({
            "integrator": "photonmapper",
            "maps": {
                "global": one(&gp, &self.global),
                "caustic": one(&cp, &self.caustic),
                "volume": json!({
                    "built": self.volume.map.is_some(),
                    "photons": self.volume.map.as_ref().map_or(0, |m| m.len()),
                    "bytes": self.volume.map.as_ref().map_or(0, |m| m.bytes()),
                    "emitted": self.volume.emitted,
                    "capped": self.volume.capped,
                    "millis": self.volume.millis,
                    "reason": self.volume.plan.as_ref().map_or("preprocess not run", |p| p.reason.as_str()),
                    "radius": self.volume.radius,
                    "radius_source": self.volume.radius_source,
                    "step": self.volume.step,
                    "lookup": self.volume_lookup,
                }),
            },
            "global_radius": self.radius,
            "caustic_radius": self.caustic_r,
            "radius_source": [self.radius_source.0, self.radius_source.1],
            "precomputed": self.radiance.as_ref().map(|r| json!({
                "photons": r.len(),
                "bytes": r.bytes(),
                "fraction": r.fraction,
                "millis": r.millis,
                "fallback_lookups": self.fallbacks.load(Relaxed),
            })),
            "corner_guard": self.corner_guard,
            "budget_choices": self.choices,
            // The gather-ray pilot's evidence (null unless it ran): the rule
            // and its inputs, photonmapper/gather_choice.rs.
            "gather_choice": self.gather_model.as_ref().map(|m| json!({
                "rule": "argmin over integer g in [1, max] of (V0 + V1/g)(c0 + c1 g)",
                "chosen": self.gather_rays,
                "max": gather_choice::MAX_CHOSEN_RAYS,
                "pilot_rays": gather_choice::PILOT_RAYS,
                "pilot_samples": m.samples,
                "fixed_us": m.fixed * 1e6,
                "per_ray_us": m.per_ray * 1e6,
                "v_camera": m.v_camera,
                "v_ray": m.v_ray,
                "v_pilot": m.v_pilot,
                "v_camera_unclamped": m.v_camera_raw,
                "continuous_optimum": m.continuous_optimum(),
                "predicted_gain_vs_1": m.cost(1.0) / m.cost(self.gather_rays as f64),
                "predicted_gain_vs_4": m.cost(4.0) / m.cost(self.gather_rays as f64),
            })),
            "corner_guarded_hits": guarded,
            "gathers": gathers,
            // Share of the final-gather rays whose first hit lay closer than
            // corner_guard global radii and so continued one bounce (null
            // before any gather; the media path's gathers count too).
            "corner_guarded_share": (gathers > 0).then(|| guarded as f64 / gathers as f64),
            "global_lookup": self.global_lookup,
            "caustic_lookup": self.caustic_lookup,
            "gather_rays": self.gather_rays,
            "fast_estimate": self.fast_estimate,
        })
    }
}
