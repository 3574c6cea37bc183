//! Fresnel equations and named indices of refraction, as Mitsuba 3 defines
//! them (`include/mitsuba/render/fresnel.h`, `include/mitsuba/render/ior.h`).
//!
//! All directions are in the local shading frame (z along the normal).

use glam::Vec3;

/// Unpolarised Fresnel reflectance of a smooth dielectric interface.
///
/// `cos_theta_i` is the cosine between the normal and the direction the light
/// is seen from (positive on the side the normal points to); `eta` is the
/// relative index `n_inside / n_outside` (inside = the side opposite the
/// normal). Returns `(F, cos_theta_t, eta_it, eta_ti)`:
///
/// - `F = (r_s^2 + r_p^2) / 2` with the amplitudes
///   `r_s = (cos_i - eta_it cos_t) / (cos_i + eta_it cos_t)` and
///   `r_p = (cos_t - eta_it cos_i) / (cos_t + eta_it cos_i)`
///   (Hecht, *Optics*, 4th ed., eq. 4.42-4.43; Mitsuba's `fresnel()`);
/// - `cos_theta_t`: cosine of the refracted direction, from Snell's law
///   `sin^2 t = eta_ti^2 (1 - cos_i^2)`, with the sign opposite `cos_theta_i`
///   (0 under total internal reflection, where `F = 1`);
/// - `eta_it`: the index ratio in the direction of travel (`eta` entering,
///   `1 / eta` leaving), and `eta_ti = 1 / eta_it`.
///
/// Special cases, as in Mitsuba: `eta == 1` gives `F = 0` (index matched: the
/// interface is invisible), and `cos_theta_i == 0` gives `F = 1`.
pub fn dielectric(cos_theta_i: f32, eta: f32) -> (f32, f32, f32, f32) {
    dielectric_inv(cos_theta_i, eta, 1.0 / eta)
}

/// [`dielectric`] with `inv_eta = 1 / eta` computed by the caller (once
/// per surface rather than per sample: the photon pass's sphere bounce,
/// `photon::trace`): the same result bit for bit when `inv_eta` is `1.0 /
/// eta`.
#[inline(always)]
pub fn dielectric_inv(cos_theta_i: f32, eta: f32, inv_eta: f32) -> (f32, f32, f32, f32) {
    let outside = cos_theta_i >= 0.0;
    let (eta_it, eta_ti) = if outside {
        (eta, inv_eta)
    } else {
        (inv_eta, eta)
    };
    let cos_t_sqr = 1.0 - eta_ti * eta_ti * (1.0 - cos_theta_i * cos_theta_i);
    let cos_i = cos_theta_i.abs();
    let cos_t = cos_t_sqr.max(0.0).sqrt();
    let f = if eta == 1.0 {
        0.0
    } else if cos_i == 0.0 || cos_t_sqr <= 0.0 {
        1.0
    } else {
        let a_s = (cos_i - eta_it * cos_t) / (cos_i + eta_it * cos_t);
        let a_p = (cos_t - eta_it * cos_i) / (cos_t + eta_it * cos_i);
        (0.5 * (a_s * a_s + a_p * a_p)).clamp(0.0, 1.0)
    };
    let cos_t_signed = if outside { -cos_t } else { cos_t };
    (f, cos_t_signed, eta_it, eta_ti)
}

/// Unpolarised Fresnel reflectance of a conductor with complex relative
/// index `eta + i k`, for light arriving from outside (`cos_theta_i > 0`).
///
/// With `a^2 + b^2 = sqrt((eta^2 - k^2 - sin^2)^2 + 4 eta^2 k^2)` and
/// `a = sqrt((a^2 + b^2 + eta^2 - k^2 - sin^2) / 2)`:
/// `R_s = (a^2 + b^2 + cos^2 - 2 a cos) / (a^2 + b^2 + cos^2 + 2 a cos)`,
/// `R_p = R_s ((a^2 + b^2) cos^2 + sin^4 - 2 a cos sin^2) /
///            ((a^2 + b^2) cos^2 + sin^4 + 2 a cos sin^2)`,
/// `F = (R_s + R_p) / 2` (K. D. Moeller, *Optics*, 1988, as in Mitsuba's
/// `fresnel_conductor()`). `eta = 0, k = 1` gives exactly 1 at every angle:
/// Mitsuba's `material = "none"`, the ideal mirror.
pub fn conductor(cos_theta_i: f32, eta: f32, k: f32) -> f32 {
    let c2 = cos_theta_i * cos_theta_i;
    let s2 = (1.0 - c2).max(0.0);
    let s4 = s2 * s2;
    let t1 = eta * eta - k * k - s2;
    let a2pb2 = (t1 * t1 + 4.0 * k * k * eta * eta).max(0.0).sqrt();
    let a = (0.5 * (a2pb2 + t1)).max(0.0).sqrt();
    let term1 = a2pb2 + c2;
    let term2 = 2.0 * cos_theta_i * a;
    let rs = (term1 - term2) / (term1 + term2);
    let term3 = a2pb2 * c2 + s4;
    let term4 = term2 * s2;
    let rp = rs * (term3 - term4) / (term3 + term4);
    let f = 0.5 * (rs + rp);
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// [`conductor`] per RGB channel.
pub fn conductor_rgb(cos_theta_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    Vec3::new(
        conductor(cos_theta_i, eta.x, k.x),
        conductor(cos_theta_i, eta.y, k.y),
        conductor(cos_theta_i, eta.z, k.z),
    )
}

/// Hemispherical (diffuse) Fresnel reflectance `F_dr(eta) = ∫ F(cos) 2 cos
/// dcos`, with Mitsuba's fits (`fresnel_diffuse_reflectance()`): Egan and
/// Hilgeman (1973) for `eta < 1`, d'Eon and Irving (2011) otherwise.
pub fn diffuse_reflectance(eta: f32) -> f32 {
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let i1 = 1.0 / eta;
        let i2 = i1 * i1;
        let i3 = i2 * i1;
        let i4 = i3 * i1;
        let i5 = i4 * i1;
        0.919317 - 3.4793 * i1 + 6.75335 * i2 - 7.80989 * i3 + 4.98554 * i4 - 1.36881 * i5
    }
}

/// Mirror reflection about the local normal.
#[inline]
pub fn reflect(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}

/// Mirror reflection about the unit vector `m`.
#[inline]
pub fn reflect_about(w: Vec3, m: Vec3) -> Vec3 {
    2.0 * w.dot(m) * m - w
}

/// Refraction about the local normal, with `cos_theta_t` and `eta_ti` from
/// [`dielectric`].
#[inline]
pub fn refract(w: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    Vec3::new(-eta_ti * w.x, -eta_ti * w.y, cos_theta_t)
}

/// Mitsuba 3's table of named indices of refraction (`ior.h`, from Hecht,
/// *Optics*, 4th ed., at about 589 nm and 0-20 °C).
pub const IOR_TABLE: &[(&str, f32)] = &[
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// A named index of refraction (case-insensitive, as in Mitsuba).
pub fn lookup_ior(name: &str) -> Result<f32, String> {
    let lower = name.to_lowercase();
    IOR_TABLE
        .iter()
        .find(|(n, _)| *n == lower)
        .map(|&(_, v)| v)
        .ok_or_else(|| {
            let names: Vec<&str> = IOR_TABLE.iter().map(|(n, _)| *n).collect();
            format!(
                "unknown index of refraction \"{name}\"; valid names: {}",
                names.join(", ")
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference conductor Fresnel by complex arithmetic in f64 (Born and
    /// Wolf): `r_s = (cos_i - n cos_t) / (cos_i + n cos_t)`,
    /// `r_p = (n cos_i - cos_t) / (n cos_i + cos_t)` with complex `n` and
    /// `n cos_t = sqrt(n^2 - sin^2 i)`.
    fn conductor_ref(cos_i: f64, eta: f64, k: f64) -> f64 {
        #[derive(Clone, Copy)]
        struct C(f64, f64);
        let mul = |a: C, b: C| C(a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let div = |a: C, b: C| {
            let d = b.0 * b.0 + b.1 * b.1;
            C((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
        };
        let sqrt = |a: C| {
            let r = (a.0 * a.0 + a.1 * a.1).sqrt();
            let re = ((r + a.0) / 2.0).sqrt();
            let im = ((r - a.0) / 2.0).sqrt().copysign(a.1);
            C(re, im)
        };
        let n = C(eta, k);
        let sin2 = 1.0 - cos_i * cos_i;
        let n2 = mul(n, n);
        let nct = sqrt(C(n2.0 - sin2, n2.1)); // n cos_t
        let ci = C(cos_i, 0.0);
        let rs = div(C(ci.0 - nct.0, -nct.1), C(ci.0 + nct.0, nct.1));
        let nci = mul(n2, ci); // n^2 cos_i
        let rp = div(
            C(nci.0 - nct.0, nci.1 - nct.1),
            C(nci.0 + nct.0, nci.1 + nct.1),
        );
        let a2 = |z: C| z.0 * z.0 + z.1 * z.1;
        0.5 * (a2(rs) + a2(rp))
    }

    #[test]
    fn dielectric_normal_incidence_tir_and_index_matched() {
        for n in [1.0f32, 1.333, 1.5, 2.419, 10.0] {
            let (f, ct, eit, eti) = dielectric(1.0, n);
            let expect = ((n - 1.0) / (n + 1.0)).powi(2);
            assert!((f - expect).abs() < 1e-6, "n={n}: {f} vs {expect}");
            assert!((ct + 1.0).abs() < 1e-6 && eit == n && (eti * n - 1.0).abs() < 1e-6);
            // Same from inside (reciprocity at normal incidence).
            let (fi, cti, _, _) = dielectric(-1.0, n);
            assert!((fi - expect).abs() < 1e-6 && (cti - 1.0).abs() < 1e-6);
        }
        // Index matched: invisible at every angle.
        for c in [1.0f32, 0.5, 0.01, -0.3] {
            assert_eq!(dielectric(c, 1.0).0, 0.0);
        }
        // Total internal reflection beyond the critical angle from inside.
        let n = 1.5f32;
        let crit = (1.0 / n).asin();
        for th in [crit + 0.01, crit + 0.3, 1.5] {
            let (f, ct, _, _) = dielectric(-th.cos(), n);
            assert_eq!(f, 1.0, "theta {th}");
            assert_eq!(ct, 0.0);
        }
        let (f, _, _, _) = dielectric(-(crit - 0.05).cos(), n);
        assert!(f < 1.0);
        // Grazing from outside reflects everything.
        assert_eq!(dielectric(0.0, 1.5).0, 1.0);
        // Brewster's angle: r_p = 0, so F = r_s^2 / 2.
        let b = n.atan();
        let (f, ct, _, _) = dielectric(b.cos(), n);
        let ci = b.cos();
        let rs = (ci - n * -ct) / (ci + n * -ct);
        assert!((f - 0.5 * rs * rs).abs() < 1e-6);
    }

    #[test]
    fn dielectric_snell_and_energy() {
        // sin_t = sin_i / eta, and refract() gives a unit vector.
        let n = 1.5f32;
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let (_, ct, _, eti) = dielectric(wo.z, n);
        let wt = refract(wo, ct, eti);
        assert!((wt.length() - 1.0).abs() < 1e-6);
        assert!((wt.x.abs() - 0.6 / n).abs() < 1e-6 && wt.z < 0.0);
    }

    #[test]
    fn conductor_against_complex_reference() {
        // Normal incidence: ((n-1)^2 + k^2) / ((n+1)^2 + k^2).
        let f = conductor(1.0, 0.2, 3.0);
        assert!((f - 9.64 / 10.44).abs() < 1e-6, "{f}");
        // Gold-like, copper-like and aluminium-like values at many angles.
        for (eta, k) in [
            (0.2f32, 3.0f32),
            (0.27, 2.78),
            (1.2, 7.2),
            (1.5, 0.0),
            (0.05, 4.0),
        ] {
            for c in [1.0f32, 0.9, 0.7, 0.5, 0.3, 0.1, 0.02] {
                let got = conductor(c, eta, k) as f64;
                let want = conductor_ref(c as f64, eta as f64, k as f64);
                assert!(
                    (got - want).abs() < 2e-5,
                    "eta {eta} k {k} cos {c}: {got} vs {want}"
                );
            }
            assert!((conductor(0.0, eta, k) - 1.0).abs() < 1e-5);
        }
        // k = 0 reduces to the dielectric formula.
        for c in [1.0f32, 0.6, 0.2] {
            assert!((conductor(c, 1.5, 0.0) - dielectric(c, 1.5).0).abs() < 1e-5);
        }
        // material = "none": eta 0, k 1 is an ideal mirror.
        for c in [1.0f32, 0.5, 0.1, 1e-4] {
            assert_eq!(conductor(c, 0.0, 1.0), 1.0);
        }
    }

    #[test]
    fn diffuse_reflectance_matches_integral() {
        // F_dr(eta) = ∫_0^1 F(c, eta) 2c dc, by the midpoint rule; the fits
        // are good to 0.1-0.6% in 1..2 (Mitsuba's comment), looser above.
        for (eta, tol) in [
            (1.1f32, 2e-3),
            (1.333, 2e-3),
            (1.5, 2e-3),
            (2.0, 3e-3),
            (1.0 / 1.5, 0.01),
        ] {
            let n = 20000;
            let mut s = 0.0f64;
            for i in 0..n {
                let c = (i as f64 + 0.5) / n as f64;
                s += dielectric(c as f32, eta).0 as f64 * 2.0 * c / n as f64;
            }
            let fit = diffuse_reflectance(eta) as f64;
            assert!((fit - s).abs() < tol, "eta {eta}: fit {fit} vs {s}");
        }
    }

    #[test]
    fn named_iors() {
        assert_eq!(lookup_ior("bk7"), Ok(1.5046));
        assert_eq!(lookup_ior("Acrylic Glass"), Ok(1.49));
        assert_eq!(lookup_ior("water"), Ok(1.333));
        assert_eq!(lookup_ior("air"), Ok(1.000277));
        assert_eq!(lookup_ior("diamond"), Ok(2.419));
        assert_eq!(lookup_ior("vacuum"), Ok(1.0));
        let e = lookup_ior("unobtainium").unwrap_err();
        assert!(e.contains("unobtainium") && e.contains("bk7"), "{e}");
    }
}
