//! Participating media (Mitsuba 3's `homogeneous` and `heterogeneous`), their
//! phase functions ([`phase`]) and density grids ([`grid`]).
//!
//! ```xml
//! <medium type="homogeneous" id="fog">
//!     <rgb name="albedo" value="0.8, 0.8, 0.9"/>   <!-- single-scattering albedo, in [0,1]; default 0.75 -->
//!     <float name="sigma_t" value="1"/>            <!-- extinction per unit length, >= 0; default 1 -->
//!     <float name="scale" value="1"/>              <!-- multiplies sigma_t; default 1 -->
//!     <boolean name="sample_emitters" value="true"/>
//!     <phase type="hg"> <float name="g" value="0.7"/> </phase>  <!-- default isotropic -->
//!     <rgb name="Le" value="0"/>                    <!-- caustica extension (pbrt-v4's): emitted radiance; default 0 -->
//!     <float name="Lescale" value="1"/>             <!-- caustica extension: multiplies Le; default 1 -->
//! </medium>
//! <medium type="heterogeneous" id="smoke">
//!     <volume type="gridvolume" name="sigma_t"> <string name="filename" value="d.vol"/> </volume>
//!     <rgb name="albedo" value="0.9"/>              <!-- or a gridvolume -->
//!     <float name="scale" value="10"/>
//! </medium>
//! <shape type="sphere">
//!     <bsdf type="null"/>                           <!-- a boundary without a surface -->
//!     <ref name="interior" id="fog"/>               <!-- or a nested <medium name="interior"> -->
//! </shape>
//! ```
//!
//! A shape says which medium lies on each side of it ([`Boundary`]:
//! `interior` opposite its front normal, `exterior` on the side of it); a
//! ray crossing it by transmission enters [`Boundary::target`], and a shape
//! that names no medium leaves the ray in the one it was in (Mitsuba 3's
//! `is_medium_transition` / `target_medium`). The sensor may sit in a
//! medium ([`SceneMedia::camera`]). The estimators that use this are
//! `volpath`/`volpathmis` (`crate::integrators::volpath`).
//!
//! Sampling (Novák et al. 2018, *Monte Carlo methods for volumetric light
//! transport simulation*, §3-5; pbrt-v4 §14.2): a homogeneous medium draws
//! the free-flight distance exactly from `sigma_t` of one colour channel;
//! a heterogeneous one by delta tracking (Woodcock et al. 1965) against the
//! grid's global majorant `scale * max(sigma_t)`, the same in every channel,
//! each tentative collision being real with probability `mean_c(sigma_t,c)
//! / mu`, the same whichever channel samples (the history-free form of the
//! average-probability spectral tracking of Kutz et al. 2017, *Spectral and
//! decomposition tracking*, §4): null collisions then stay possible wherever
//! any channel has `sigma_t < mu`. The sampling channel's own `sigma_t / mu`
//! cannot make a null collision where that channel reaches the majorant, and
//! `volpath`'s per-channel weight `f_c / p_ch` then lost the other channels'
//! light there (mitsuba-data's `test_hetero_spectral_sigmat_no_scattering`
//! was 0.53% dark, 5 standard errors). Transmittance along a
//! shadow ray is `exp(-sigma_t d)` for a homogeneous medium and ratio
//! tracking (Novák et al. 2014) for a heterogeneous one. The free-flight
//! sample returns, per channel, the path throughput factor `f / p_ch` and
//! the ratio `p_c / p_ch` of every channel's density to the sampling
//! channel's, so that an estimator can either weight by the sampling
//! channel alone (Mitsuba 3's `volpath` in RGB) or combine the three
//! channels' strategies by the balance heuristic, `f / mean_c(p_c)`
//! (Mitsuba 3's `volpathmis`; pbrt-v4's `r_u`). A single channel's weight
//! is biased in a homogeneous medium whose extinction is 0 in one channel
//! and not in another ([`has_lone_zero`]: the zero channel never collides):
//! a caller that passes no ratio ([`Medium::sample_free_flight`], the
//! photon passes) then gets a distance drawn from the channels' mixture,
//! weight `f / mean_c(p_c)` (`mixture_free_flight`), and `volpath` passes
//! its ratio there and weights those decisions by the balance heuristic.
//!
//! **Emission** (a caustica extension: Mitsuba 3 has no emitting media; the
//! convention is pbrt-v4's `Le`/`Lescale`, §11.1.4, in RGB without pbrt's
//! photometric normalisation of the spectrum): a medium with `Le` adds
//! `sigma_a(p) Le` per unit length to the radiance, `sigma_a = sigma_t (1 -
//! albedo)` (in a heterogeneous medium `sigma_a` follows the grid and `Le`
//! is constant). So along a segment `[0, d]` the emitted radiance arriving
//! at its start is `E = int_0^d T(t) sigma_a(t) Le dt`, and in an infinite
//! homogeneous medium the radiance is `L = (1 - a) Le + a L`, i.e. `L = Le`:
//! the unscattered emission `(1 - a) Le` over `1 - a`. The free-flight
//! sample ([`Medium::sample_free_flight_emissive`]) estimates `E` beside the
//! distance, in the units of `weight` (to be multiplied by the throughput
//! before the segment): a homogeneous medium gives it exactly, per channel
//! `(1 - a) Le (1 - exp(-sigma_t d))`; a heterogeneous one collects it at
//! every tentative (real or null) collision of the delta-tracking walk, as
//! pbrt-v4 does: the tentative collisions form a Poisson process of rate
//! `mu` along the ray, and the walk reaches the one at `t` with the product
//! `w(t)` of the null-collision weights so far, whose expectation given
//! `t` is `T(t)` (ratio tracking's identity, Novák et al. 2014), so
//! `sum_k w(t_k) sigma_a(t_k) Le / mu` has expectation
//! `int_0^d mu T(t) sigma_a(t) Le / mu dt = E`.

pub mod crossing;
pub mod grid;
pub mod phase;

use std::sync::Arc;

use glam::Vec3;

pub use crossing::Crossings;
pub use grid::Grid;
pub use phase::{Phase, PhaseSample};

/// Most tentative collisions of one delta- or ratio-tracking walk; past it
/// the walk is cut (counted by the caller as a truncation). Never reached
/// unless the majorant times the length exceeds about 10^6.
pub const MAX_TRACKING_STEPS: u32 = 1 << 22;

/// A scalar or gridded coefficient (Mitsuba's `volume` textures).
#[derive(Clone, Debug, PartialEq)]
pub enum Volume {
    /// The same value everywhere (`constvolume`, or a plain value).
    Constant(Vec3),
    /// A `gridvolume`.
    Grid(Arc<Grid>),
}

impl Volume {
    /// The value at world point `p`.
    #[inline]
    pub fn eval(&self, p: Vec3) -> Vec3 {
        match self {
            Volume::Constant(c) => *c,
            Volume::Grid(g) => g.lookup(p),
        }
    }

    /// The largest value of any channel anywhere.
    pub fn max(&self) -> f32 {
        match self {
            Volume::Constant(c) => c.max_element(),
            Volume::Grid(g) => g.max,
        }
    }
}

/// How a medium's coefficients vary in space.
#[derive(Clone, Debug, PartialEq)]
pub enum Density {
    /// `homogeneous`: constant extinction (already times `scale`) and albedo.
    Homogeneous {
        /// Extinction per unit length, per channel.
        sigma_t: Vec3,
        /// Single-scattering albedo `sigma_s / sigma_t`.
        albedo: Vec3,
    },
    /// `heterogeneous`: extinction `scale * sigma_t(p)` inside the box of the
    /// `sigma_t` grid (zero outside), albedo `albedo(p)`.
    Heterogeneous {
        /// The extinction grid (its box bounds the medium).
        sigma_t: Arc<Grid>,
        /// The albedo (constant or a grid).
        albedo: Volume,
        /// Multiplies the grid's values.
        scale: f32,
        /// `scale * max(sigma_t)`: the majorant of delta and ratio tracking.
        majorant: f32,
    },
}

/// A participating medium.
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// The XML `id` (or `type@line`), for messages and reports.
    pub name: String,
    /// Coefficients.
    pub density: Density,
    /// Phase function.
    pub phase: Phase,
    /// Whether estimators sample emitters at scattering points inside it
    /// (Mitsuba's `sample_emitters`, default true).
    pub sample_emitters: bool,
    /// Emitted radiance `Le * Lescale` (zero: not emissive; a caustica
    /// extension, see the module doc): the medium emits `sigma_a Le` per
    /// unit length.
    pub emission: Vec3,
}

/// Extinction and albedo at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// Extinction per unit length.
    pub sigma_t: Vec3,
    /// Single-scattering albedo.
    pub albedo: Vec3,
}

/// The result of sampling a free-flight distance along a ray segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeFlight {
    /// Distance to the real (scattering) collision, or `None`: the ray
    /// reached the end of the segment without one.
    pub t: Option<f32>,
    /// Per channel, the segment's contribution to the path throughput over
    /// the sampling channel's density: at a collision
    /// `T(t) sigma_s(t) / p_ch`, at the end `T(d) / P_ch`.
    pub weight: Vec3,
    /// Per channel, that channel's density of the same decisions over the
    /// sampling channel's (all ones in a grey medium and in a heterogeneous
    /// one, whose decisions do not depend on the channel).
    pub ratio: Vec3,
    /// The walk was cut at [`MAX_TRACKING_STEPS`] (weight set to zero).
    pub truncated: bool,
    /// The emission estimate `E` of the segment up to the collision (or
    /// the end), in the units of `weight` (zero for a medium without
    /// emission; see the module doc).
    pub emission: Vec3,
}

/// `exp(-s d)` per channel, 1 where `s` is 0 (also for infinite `d`).
#[inline]
pub fn tr(s: Vec3, d: f32) -> Vec3 {
    let e = |s: f32| if s > 0.0 { (-s * d).exp() } else { 1.0 };
    Vec3::new(e(s.x), e(s.y), e(s.z))
}

/// Draw an exponential step of rate `mu` from `u` in [0, 1).
#[inline]
fn exp_step(mu: f32, u: f32) -> f32 {
    -(1.0 - u).ln() / mu
}

impl Medium {
    /// A homogeneous medium; `sigma_t` is already scaled.
    pub fn homogeneous(
        name: impl Into<String>,
        sigma_t: Vec3,
        albedo: Vec3,
        phase: Phase,
    ) -> Medium {
        Medium {
            name: name.into(),
            density: Density::Homogeneous { sigma_t, albedo },
            phase,
            sample_emitters: true,
            emission: Vec3::ZERO,
        }
    }

    /// Whether the medium emits light (`Le` nonzero).
    #[inline]
    pub fn is_emissive(&self) -> bool {
        self.emission != Vec3::ZERO
    }

    /// Whether this is a homogeneous medium whose extinction is zero in one
    /// channel and positive in another ([`has_lone_zero`]).
    #[inline]
    pub fn has_lone_zero_extinction(&self) -> bool {
        matches!(self.density, Density::Homogeneous { sigma_t, .. } if has_lone_zero(sigma_t))
    }

    /// Whether the coefficients are the same everywhere.
    pub fn is_homogeneous(&self) -> bool {
        matches!(self.density, Density::Homogeneous { .. })
    }

    /// Extinction and albedo at world point `p`.
    #[inline]
    pub fn coefficients(&self, p: Vec3) -> Coefficients {
        match &self.density {
            Density::Homogeneous { sigma_t, albedo } => Coefficients {
                sigma_t: *sigma_t,
                albedo: *albedo,
            },
            Density::Heterogeneous {
                sigma_t,
                albedo,
                scale,
                ..
            } => {
                let u = sigma_t.to_local.transform_point3(p);
                let inside = u.cmpge(Vec3::ZERO).all() && u.cmple(Vec3::ONE).all();
                Coefficients {
                    sigma_t: if inside {
                        (sigma_t.lookup_local(u) * *scale).max(Vec3::ZERO)
                    } else {
                        Vec3::ZERO
                    },
                    albedo: albedo.eval(p).clamp(Vec3::ZERO, Vec3::ONE),
                }
            }
        }
    }

    /// A bound on the extinction, per channel: `sigma_t` itself for a
    /// homogeneous medium, the grid's global majorant (the same in every
    /// channel) for a heterogeneous one.
    pub fn majorant(&self) -> Vec3 {
        match &self.density {
            Density::Homogeneous { sigma_t, .. } => *sigma_t,
            Density::Heterogeneous { majorant, .. } => Vec3::splat(*majorant),
        }
    }

    /// The part `[t0, t1]` of `o + t d`, `t` in `[0, tmax]`, where the
    /// extinction may be nonzero (all of it for a homogeneous medium, the
    /// grid's box for a heterogeneous one); `None` if empty.
    pub fn support(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<(f32, f32)> {
        match &self.density {
            Density::Homogeneous { .. } => Some((0.0, tmax)),
            Density::Heterogeneous { sigma_t, .. } => sigma_t.clip(o, d, tmax),
        }
    }

    /// Sample a free-flight distance along `o + t d` (`d` unit), `t` in
    /// `[0, tmax]` (`tmax` may be infinite), with the densities of colour
    /// channel `channel` (0, 1 or 2); `rng` gives uniform numbers in
    /// [0, 1). See [`FreeFlight`] for what is returned. For an estimator
    /// that weights by [`FreeFlight::weight`] alone: in a homogeneous medium
    /// whose extinction is zero in one channel and not in another
    /// ([`has_lone_zero`]) `channel` is not used and the distance comes from
    /// the three channels' mixture (`mixture_free_flight`), so that such a
    /// weight is unbiased there.
    pub fn sample_free_flight(
        &self,
        o: Vec3,
        d: Vec3,
        tmax: f32,
        channel: usize,
        rng: &mut impl FnMut() -> f32,
    ) -> FreeFlight {
        self.sample_free_flight_emissive(o, d, tmax, channel, None, rng)
    }

    /// [`Medium::sample_free_flight`], also estimating the segment's
    /// emission ([`FreeFlight::emission`]). `mis_ratio` is, for an
    /// estimator that combines the channels by the balance heuristic, the
    /// path's ratio `r` before this segment: a heterogeneous medium's
    /// emission at a tentative collision reached with ratio `r'` (the
    /// null-collision decisions so far) is then scaled by `mean(r) /
    /// mean(r r')`, so that the caller's `beta E / mean(r)` weights it by
    /// `1 / mean(r r')`, its own balance weight (pbrt-v4's `r_e`). Such an
    /// estimator (`volpathmis`) passes `Some` in every medium, emissive or
    /// not: it then always gets `channel`'s sampling and the ratios its
    /// balance heuristic needs, zero channels included; `None` is
    /// [`Medium::sample_free_flight`]'s weight-alone contract.
    pub fn sample_free_flight_emissive(
        &self,
        o: Vec3,
        d: Vec3,
        tmax: f32,
        channel: usize,
        mis_ratio: Option<Vec3>,
        rng: &mut impl FnMut() -> f32,
    ) -> FreeFlight {
        match &self.density {
            Density::Homogeneous { sigma_t, albedo } => {
                let s = *sigma_t;
                let sc = s[channel];
                let u = rng();
                let emission = if self.is_emissive() {
                    // Exact: (1 - a) Le (1 - T(d)) per channel.
                    (Vec3::ONE - *albedo) * self.emission * (Vec3::ONE - tr(s, tmax))
                } else {
                    Vec3::ZERO
                };
                if mis_ratio.is_none() && has_lone_zero(s) {
                    // The sampling channel's density would be zero where
                    // another channel's throughput is not (see
                    // `mixture_free_flight`).
                    return mixture_free_flight(s, *albedo, tmax, u, emission);
                }
                let t = if sc > 0.0 {
                    exp_step(sc, u)
                } else {
                    f32::INFINITY
                };
                if t < tmax {
                    // Density per channel s_c exp(-s_c t); over the
                    // sampling channel's, written so nothing underflows.
                    let e = |s: f32| {
                        if s > 0.0 {
                            (s / sc * ((sc - s) * t).exp()).min(f32::MAX)
                        } else {
                            0.0
                        }
                    };
                    let ratio = Vec3::new(e(s.x), e(s.y), e(s.z));
                    FreeFlight {
                        t: Some(t),
                        weight: *albedo * ratio,
                        ratio,
                        truncated: false,
                        emission,
                    }
                } else {
                    let ratio = escape_ratio(s, sc, tmax);
                    FreeFlight {
                        t: None,
                        weight: ratio,
                        ratio,
                        truncated: false,
                        emission,
                    }
                }
            }
            Density::Heterogeneous { majorant, .. } => {
                let mut out = FreeFlight {
                    t: None,
                    weight: Vec3::ONE,
                    ratio: Vec3::ONE,
                    truncated: false,
                    emission: Vec3::ZERO,
                };
                let emissive = self.is_emissive();
                let mis_mean = mis_ratio.map(|r| (r.x + r.y + r.z) / 3.0);
                let mu = *majorant;
                let Some((t0, t1)) = self.support(o, d, tmax) else {
                    return out;
                };
                if !(mu > 0.0) {
                    return out;
                }
                let mut t = t0;
                for _ in 0..MAX_TRACKING_STEPS {
                    t += exp_step(mu, rng());
                    if !(t < t1) {
                        return out;
                    }
                    let c = self.coefficients(o + d * t);
                    let st = c.sigma_t.min(Vec3::splat(mu));
                    // The real/null decision takes the mean over the
                    // channels of sigma_t / mu, not the sampling channel's:
                    // where that channel's sigma_t reaches the majorant its
                    // null probability is zero, and the null collisions the
                    // other channels need would never be drawn (a bias of
                    // volpath's f_c / p_ch; see the module doc).
                    let sc = (st.x + st.y + st.z) / 3.0;
                    if emissive {
                        // Collected at every tentative collision, real or
                        // null, before its decision (see the module doc).
                        let s = match (mis_ratio, mis_mean) {
                            (Some(r), Some(m)) => {
                                let rr = r * out.ratio;
                                let mm = (rr.x + rr.y + rr.z) / 3.0;
                                if mm > 0.0 {
                                    m / mm
                                } else {
                                    0.0
                                }
                            }
                            _ => 1.0,
                        };
                        out.emission +=
                            out.weight * st * (Vec3::ONE - c.albedo) * self.emission * (s / mu);
                    }
                    if rng() * mu < sc {
                        // Real collision: probability mean(sigma_t) / mu,
                        // the same for every channel (ratio unchanged).
                        out.weight *= c.albedo * st / sc;
                        out.t = Some(t);
                        return out;
                    }
                    // Null collision: probability mean(mu - sigma_t) / mu.
                    let sn = Vec3::splat(mu) - st;
                    let snc = mu - sc;
                    out.weight *= sn / snc;
                }
                out.weight = Vec3::ZERO;
                out.truncated = true;
                out
            }
        }
    }

    /// Transmittance along `o + t d` (`d` unit) for `t` in `[0, dist]`
    /// (`dist` may be infinite): exact for a homogeneous medium, an
    /// unbiased ratio-tracking estimate (with Russian roulette once it falls
    /// under 0.05, pbrt-v4's rule) for a heterogeneous one.
    pub fn transmittance(
        &self,
        o: Vec3,
        d: Vec3,
        dist: f32,
        rng: &mut impl FnMut() -> f32,
    ) -> Vec3 {
        match &self.density {
            Density::Homogeneous { sigma_t, .. } => tr(*sigma_t, dist),
            Density::Heterogeneous { majorant, .. } => {
                let mu = *majorant;
                let Some((t0, t1)) = self.support(o, d, dist) else {
                    return Vec3::ONE;
                };
                if !(mu > 0.0) {
                    return Vec3::ONE;
                }
                let mut tr = Vec3::ONE;
                let mut t = t0;
                for _ in 0..MAX_TRACKING_STEPS {
                    t += exp_step(mu, rng());
                    if !(t < t1) {
                        return tr;
                    }
                    let st = self.coefficients(o + d * t).sigma_t.min(Vec3::splat(mu));
                    tr *= Vec3::ONE - st / mu;
                    let m = tr.max_element();
                    if m <= 0.0 {
                        return Vec3::ZERO;
                    }
                    if m < 0.05 {
                        if rng() < 0.75 {
                            return Vec3::ZERO;
                        }
                        tr /= 0.25;
                    }
                }
                Vec3::ZERO
            }
        }
    }
}

/// Whether extinction `s` is zero in one channel and positive in another
/// (e.g. `sigma_t = (1, 0, 0.5)`): there a single channel's free-flight
/// density cannot weight the others (see `mixture_free_flight`).
#[inline]
pub fn has_lone_zero(s: Vec3) -> bool {
    s.cmpeq(Vec3::ZERO).any() && s.cmpgt(Vec3::ZERO).any()
}

/// A homogeneous free flight drawn from the mixture of the three channels'
/// densities, `q = mean_k p_k` (one-sample MIS by the balance heuristic,
/// Veach 1997, §9.2.4; per segment, the form of Miller et al. 2019's
/// spectral MIS that needs no path history), for the estimators that
/// weight by [`FreeFlight::weight`] alone (`volpath`, the photon passes)
/// in a medium with [`has_lone_zero`] extinction. Per channel the weight
/// is `f_c / q`: at a collision at `t`, `albedo_c s_c exp(-s_c t) / mean_k
/// s_k exp(-s_k t)`; at the end `d` of the segment, `T_c(d) / mean_k
/// T_k(d)`, with `T_k(inf) = 1` exactly where `s_k = 0` (a channel of zero
/// extinction passes to infinity: the ray leaves an unbounded medium only
/// by it). `q > 0` wherever any channel's `f_c > 0`, so every channel is
/// unbiased, and `f_c / q <= 3 f_c / p_c` bounds the weights. With the
/// path's channel instead (Mitsuba 3's `volpath`, which gives NaN here), a
/// channel of zero extinction never collides, so the paths that channel
/// drew lost every other channel's scattered light, and in an unbounded
/// medium the others' paths never escaped with the zero channel's light.
/// The mixture's channel is `floor(3u)` and the distance is drawn from the
/// rest, `3u - floor(3u)` (uniform given the channel), so one number is
/// used as before. The ratio is one: `q` does not depend on the path's
/// channel.
fn mixture_free_flight(s: Vec3, albedo: Vec3, tmax: f32, u: f32, emission: Vec3) -> FreeFlight {
    let x = u * 3.0;
    let k = (x as usize).min(2);
    let v = (x - k as f32).clamp(0.0, 1.0 - f32::EPSILON);
    let sk = s[k];
    let t = if sk > 0.0 {
        exp_step(sk, v)
    } else {
        f32::INFINITY
    };
    // Per channel the log of its density (collision) or probability
    // (escape), -inf where it is zero; divided by the largest term so
    // nothing overflows or underflows to 0 / 0 (the largest is 1, so the
    // mean is at least 1/3).
    let ratio_to_mean = |l: Vec3| {
        let m = l.max_element();
        let e = |x: f32| (x - m).exp();
        let p = Vec3::new(e(l.x), e(l.y), e(l.z));
        p / ((p.x + p.y + p.z) / 3.0)
    };
    if t < tmax {
        let l = |s: f32| {
            if s > 0.0 {
                s.ln() - s * t
            } else {
                f32::NEG_INFINITY
            }
        };
        FreeFlight {
            t: Some(t),
            weight: albedo * ratio_to_mean(Vec3::new(l(s.x), l(s.y), l(s.z))),
            ratio: Vec3::ONE,
            truncated: false,
            emission,
        }
    } else {
        // A zero channel's escape probability is 1, the largest term.
        let l = |s: f32| if s > 0.0 { -s * tmax } else { 0.0 };
        FreeFlight {
            t: None,
            weight: ratio_to_mean(Vec3::new(l(s.x), l(s.y), l(s.z))),
            ratio: Vec3::ONE,
            truncated: false,
            emission,
        }
    }
}

/// `exp(-s_c d) / exp(-s_ch d)` per channel without overflow or NaN.
#[inline]
fn escape_ratio(s: Vec3, sc: f32, d: f32) -> Vec3 {
    if d.is_infinite() {
        // Only reachable with sc == 0: channels with s_c > 0 carry nothing.
        return Vec3::select(s.cmpgt(Vec3::ZERO), Vec3::ZERO, Vec3::ONE);
    }
    let e = |s: f32| ((sc - s) * d).exp().min(f32::MAX);
    Vec3::new(e(s.x), e(s.y), e(s.z))
}

/// The media on the two sides of a shape (indices into
/// [`SceneMedia::media`]; `None` is vacuum).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Boundary {
    /// The medium behind the shape's front side (opposite its normal after
    /// `flip_normals`).
    pub interior: Option<usize>,
    /// The medium on its front side.
    pub exterior: Option<usize>,
}

impl Boundary {
    /// Whether crossing the shape changes the medium (Mitsuba's
    /// `is_medium_transition`: the two sides differ).
    #[inline]
    pub fn is_transition(&self) -> bool {
        self.interior != self.exterior
    }

    /// The medium a ray leaving the surface along `d` enters: `exterior`
    /// if `d` points to the front side of normal `n`, else `interior`.
    #[inline]
    pub fn target(&self, n: Vec3, d: Vec3) -> Option<usize> {
        if d.dot(n) > 0.0 {
            self.exterior
        } else {
            self.interior
        }
    }
}

/// All media of a scene and where they are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneMedia {
    /// The media, in the order the file defines them.
    pub media: Vec<Medium>,
    /// Per shape (by index in `Scene::shapes`), its boundary; shorter than
    /// the shape list (or empty) where the remaining shapes name no medium.
    pub boundaries: Vec<Boundary>,
    /// The medium the sensor sits in.
    pub camera: Option<usize>,
}

impl SceneMedia {
    /// Whether the scene has no medium at all (then no estimator needs any
    /// of this: the media-free code paths run).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.media.is_empty()
    }

    /// The boundary of shape `shape` (vacuum on both sides where it names
    /// no medium).
    #[inline]
    pub fn boundary(&self, shape: usize) -> Boundary {
        self.boundaries.get(shape).copied().unwrap_or_default()
    }

    /// The medium a ray is in after leaving shape `shape` along `d` (with
    /// front normal `n`), having been in `current`: unchanged where the
    /// shape is no medium transition.
    #[inline]
    pub fn after_crossing(
        &self,
        shape: usize,
        n: Vec3,
        d: Vec3,
        current: Option<usize>,
    ) -> Option<usize> {
        let b = self.boundary(shape);
        if b.is_transition() {
            b.target(n, d)
        } else {
            current
        }
    }

    /// Whether shape `shape` names a medium on either side.
    #[inline]
    pub fn has_media(&self, shape: usize) -> bool {
        let b = self.boundary(shape);
        b.interior.is_some() || b.exterior.is_some()
    }

    /// One line per medium for the render log.
    pub fn describe(&self) -> Vec<String> {
        self.media
            .iter()
            .map(|m| {
                let kind = match &m.density {
                    Density::Homogeneous { sigma_t, albedo } => format!(
                        "homogeneous, sigma_t ({}, {}, {}), albedo ({}, {}, {})",
                        sigma_t.x, sigma_t.y, sigma_t.z, albedo.x, albedo.y, albedo.z
                    ),
                    Density::Heterogeneous {
                        sigma_t, majorant, ..
                    } => format!(
                        "heterogeneous, {}x{}x{} grid, majorant {majorant}",
                        sigma_t.res[0], sigma_t.res[1], sigma_t.res[2]
                    ),
                };
                let phase = match m.phase {
                    Phase::Isotropic => "isotropic".to_string(),
                    Phase::HenyeyGreenstein { g } => format!("hg g={g}"),
                    Phase::Rayleigh => "rayleigh".to_string(),
                };
                let emits = if m.is_emissive() {
                    format!(
                        ", emitting Le ({}, {}, {}) (sigma_a Le per unit length)",
                        m.emission.x, m.emission.y, m.emission.z
                    )
                } else {
                    String::new()
                };
                format!("medium '{}': {kind}, phase {phase}{emits}", m.name)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32) / (1u64 << 24) as f32
        }
    }

    #[test]
    fn homogeneous_escape_probability_is_the_transmittance() {
        // Fraction of free flights passing a slab of optical depth 1.5:
        // exp(-1.5) = 0.2231; 200000 samples give a standard deviation of
        // 0.00093, so 0.004 is more than 4 sigma.
        let m = Medium::homogeneous("m", Vec3::splat(0.75), Vec3::ONE, Phase::Isotropic);
        let mut rng = lcg(1);
        let n = 200_000;
        let mut pass = 0;
        for _ in 0..n {
            let f = m.sample_free_flight(Vec3::ZERO, Vec3::X, 2.0, 0, &mut rng);
            if f.t.is_none() {
                assert_eq!(f.weight, Vec3::ONE);
                pass += 1;
            }
        }
        let p = pass as f64 / n as f64;
        assert!((p - (-1.5f64).exp()).abs() < 0.004, "{p}");
    }

    #[test]
    fn chromatic_weights_are_unbiased() {
        // E[weight] over escapes is each channel's transmittance, sampling
        // with channel 1: (exp(-0.5), exp(-1), exp(-2)) over d = 1. The
        // weights are bounded by exp(1)=2.72, so 200000 samples give a
        // standard deviation under 0.006.
        let s = Vec3::new(0.5, 1.0, 2.0);
        let m = Medium::homogeneous("m", s, Vec3::ONE, Phase::Isotropic);
        let mut rng = lcg(7);
        let n = 200_000;
        let mut sum = Vec3::ZERO;
        for _ in 0..n {
            let f = m.sample_free_flight(Vec3::ZERO, Vec3::X, 1.0, 1, &mut rng);
            if f.t.is_none() {
                sum += f.weight;
            }
        }
        let mean = sum / n as f32;
        let want = tr(s, 1.0);
        assert!((mean - want).abs().max_element() < 0.02, "{mean} vs {want}");
    }

    /// Mean and standard error of `n` free flights' weight on escapes,
    /// weight on collisions, and weight times distance on collisions.
    fn flight_moments(
        m: &Medium,
        tmax: f32,
        channel: usize,
        n: usize,
        seed: u64,
    ) -> [(Vec3, Vec3); 3] {
        let mut rng = lcg(seed);
        let mut sum = [glam::DVec3::ZERO; 3];
        let mut sq = [glam::DVec3::ZERO; 3];
        for _ in 0..n {
            let f = m.sample_free_flight(Vec3::ZERO, Vec3::X, tmax, channel, &mut rng);
            assert!(f.weight.is_finite(), "{f:?}");
            let w = f.weight.as_dvec3();
            let x = match f.t {
                None => [w, glam::DVec3::ZERO, glam::DVec3::ZERO],
                Some(t) => [glam::DVec3::ZERO, w, w * t as f64],
            };
            for i in 0..3 {
                sum[i] += x[i];
                sq[i] += x[i] * x[i];
            }
        }
        let n = n as f64;
        [0, 1, 2].map(|i| {
            let mean = sum[i] / n;
            let var = (sq[i] / n - mean * mean).max(glam::DVec3::ZERO);
            (mean.as_vec3(), (var / n).as_vec3().powf(0.5))
        })
    }

    #[test]
    fn a_zero_extinction_channel_is_unbiased_whichever_channel_samples() {
        // sigma_t = (1, 0, 0.5), albedo (0.8, 0.5, 0.6), over d = 1.5 and
        // an unbounded segment. Exact per channel: E[w; escape] = T_c(d) =
        // exp(-s_c d) (T_c(inf) = [s_c = 0]), E[w; collision] = a_c (1 -
        // T_c(d)), E[w t; collision] = a_c (1 - T_c(d) (1 + s_c d)) / s_c
        // (0 where s_c = 0). For `volpath`'s weight alone the answer must
        // not depend on the path's channel: with that channel's density
        // (the old code, Mitsuba 3's volpath) channel 1 never collides and
        // gave red and blue 0 on collisions. `volpathmis`'s contract
        // (`Some` ratio) keeps the channel's own density and weights each
        // channel's E[w / mean r] over the channels (checked in
        // tests/media.rs). 200000 flights, weights bounded by 3 (the
        // mixture): tolerance 5 of the measured standard errors plus 1e-4.
        let s = Vec3::new(1.0, 0.0, 0.5);
        let a = Vec3::new(0.8, 0.5, 0.6);
        let m = Medium::homogeneous("m", s, a, Phase::Isotropic);
        for d in [1.5f32, f32::INFINITY] {
            let t = tr(s, d);
            let tt = |c: usize| {
                if s[c] > 0.0 {
                    let sd = if d.is_finite() { s[c] * d } else { 0.0 };
                    let td = if d.is_finite() {
                        t[c] * (1.0 + sd)
                    } else {
                        0.0
                    };
                    a[c] * (1.0 - td) / s[c]
                } else {
                    0.0
                }
            };
            let coll = Vec3::select(s.cmpgt(Vec3::ZERO), a * (Vec3::ONE - t), Vec3::ZERO);
            let want = [t, coll, Vec3::new(tt(0), tt(1), tt(2))];
            for channel in 0..3 {
                let got = flight_moments(&m, d, channel, 200_000, 3 + channel as u64);
                for (i, ((mean, se), w)) in got.iter().zip(want).enumerate() {
                    let tol = *se * 5.0 + Vec3::splat(1e-4);
                    assert!(
                        (*mean - w).abs().cmple(tol).all(),
                        "d {d} channel {channel} moment {i}: {mean} vs {w} (tol {tol})"
                    );
                }
            }
        }
        // Grey or all-positive extinction keeps the channel's own density
        // (bit for bit the old sampling): channel 2 draws from s = 0.5.
        let m = Medium::homogeneous("m", Vec3::new(1.0, 2.0, 0.5), a, Phase::Isotropic);
        let mut rng = lcg(9);
        let f = m.sample_free_flight(Vec3::ZERO, Vec3::X, 1e9, 2, &mut rng);
        let mut rng = lcg(9);
        let u = rng();
        assert_eq!(f.t, Some(exp_step(0.5, u)));
        assert!(has_lone_zero(Vec3::new(0.0, 1.0, 1.0)));
        assert!(!has_lone_zero(Vec3::ZERO) && !has_lone_zero(Vec3::ONE));
    }

    #[test]
    fn boundary_targets() {
        let b = Boundary {
            interior: Some(0),
            exterior: None,
        };
        assert!(b.is_transition());
        assert_eq!(b.target(Vec3::Z, -Vec3::Z), Some(0));
        assert_eq!(b.target(Vec3::Z, Vec3::Z), None);
        let sm = SceneMedia {
            media: vec![],
            boundaries: vec![Boundary::default(), b],
            camera: None,
        };
        assert_eq!(sm.after_crossing(0, Vec3::Z, -Vec3::Z, Some(3)), Some(3));
        assert_eq!(sm.after_crossing(1, Vec3::Z, -Vec3::Z, None), Some(0));
        assert_eq!(sm.after_crossing(7, Vec3::Z, -Vec3::Z, Some(2)), Some(2));
    }
}
