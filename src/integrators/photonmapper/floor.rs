//! The error floor of `--target-error` for [`PhotonMapper`]: what a
//! pixel's camera samples share (the maps' error where they are read at the
//! first surface), estimated by a pilot after the photon pass.

use std::time::Instant;

use rayon::prelude::*;

use super::PhotonMapper;
use crate::integrators::{Context, Integrator, Stats};
use crate::photon::estimate::{radiance_estimate, EstimateParams};
use crate::photon::kdtree::PhotonMap;
use crate::sampling::Sampler;
use crate::scene::bsdf;
use crate::scene::shape::surface_interaction;

/// Camera rays of the error-floor pilot.
const FLOOR_PILOT: u64 = 512;

impl PhotonMapper {
    /// The pilot of `--target-error`: the part of a pixel's relMSE that its
    /// camera samples share, from the maps read directly at the first
    /// non-specular surface a camera ray hits (the caustic map; the global
    /// map too with `fast_estimate`). At [`FLOOR_PILOT`] camera rays, each
    /// such estimate `L_k` is repeated with k/2 photons: the blur bias of a
    /// k-nearest estimate grows about as r² ~ k, so `B(k) ~ 2 (L_k -
    /// L_{k/2})`, whose square is taken less the noise the two nested
    /// estimates differ by (`~ L_k^2 / k`); the estimate's own noise is
    /// `L_k^2 / k` (relative standard error 1/sqrt(k)). Their sum, weighted
    /// by `1/(L^2 + 0.01)` with `L` one sample of the pixel, averaged over
    /// the rays (0 for rays that read no map), is the floor. Left out: the
    /// global map's error seen through the final gather (averaged over the
    /// gather rays of every sample, and small) and rays that reach the
    /// first diffuse surface through mirrors or glass (they count 0).
    pub(super) fn estimate_floor(&mut self, ctx: &Context, target: f64) {
        let t = Instant::now();
        let mut maps: Vec<(&PhotonMap, EstimateParams)> = Vec::new();
        if let Some(m) = &self.caustic.map {
            maps.push((m, self.params(true)));
        }
        if self.fast_estimate {
            if let Some(m) = &self.global.map {
                maps.push((m, self.params(false)));
            }
        }
        let this = &*self;
        let terms: Vec<f64> = (0..FLOOR_PILOT)
            .into_par_iter()
            .map(|i| {
                let mut s = Sampler::new(0x9170_7002, i, 0);
                let u = s.next_2d();
                let ray = ctx.scene.camera.generate_ray(u.x, u.y);
                let mut st = Stats::default();
                let l = this.li(ctx, &ray, &mut s, &mut st);
                let Some(hit) = ctx.accel.intersect(&ray) else {
                    return 0.0;
                };
                let si = hit.geom_id as usize;
                let shape = &ctx.scene.shapes[si];
                let b = &ctx.scene.bsdfs[shape.bsdf];
                if !bsdf::has_smooth(b) {
                    return 0.0;
                }
                let it = surface_interaction(shape, si, &ray, &hit);
                let mut sum = 0.0f64;
                for (map, p) in &maps {
                    let mut half = *p;
                    half.k = (p.k / 2).max(2);
                    let (lk, lh) = this.with_nearest(|buf| {
                        (
                            radiance_estimate(map, &it, b, p, buf),
                            radiance_estimate(map, &it, b, &half, buf),
                        )
                    });
                    for c in 0..3 {
                        let (a, h) = (lk[c] as f64, lh[c] as f64);
                        let noise = a * a / p.k as f64;
                        let bias2 = 4.0 * ((a - h).powi(2) - noise).max(0.0);
                        let lc = l[c] as f64;
                        sum += (noise + bias2) / (lc * lc + crate::report::RELMSE_EPSILON) / 3.0;
                    }
                }
                if sum.is_finite() {
                    sum
                } else {
                    0.0
                }
            })
            .collect();
        let floor = terms.iter().sum::<f64>() / FLOOR_PILOT as f64;
        let what = if maps.is_empty() {
            "no map is read at the first surface".to_string()
        } else {
            format!(
                "{} camera rays in {:.0} ms: k-nearest noise L^2/k plus bias 2 (L_k - L_k/2) of the {} read at the first surface",
                FLOOR_PILOT,
                t.elapsed().as_secs_f64() * 1e3,
                if maps.len() == 2 { "caustic and global maps" } else { "caustic map" }
            )
        };
        self.choices.push(format!(
            "target relMSE {target:.3e}: error floor {floor:.3e} from {what}{}",
            if floor > target / 2.0 {
                format!(
                    "; the floor is above half the target: about {:.1}x the caustic photons (and k) would bring it there",
                    floor / (target / 2.0)
                )
            } else {
                String::new()
            }
        ));
        self.floor = Some((floor, format!("photon-map pilot, {what}")));
    }
}
