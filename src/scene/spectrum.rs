//! Spectra to RGB, as Mitsuba 3's RGB variants convert them.
//!
//! Mitsuba 3 (`src/core/xml.cpp`, `src/core/spectrum.cpp`) turns a
//! `<spectrum value="400:0.1, 500:0.3, ...">` list (or a `.spd` file) into
//! sRGB once, at load time:
//!
//! 1. every value is multiplied by `1 / ∫ȳ(λ) dλ` ([`CIE_Y_NORMALIZATION`];
//!    the same for reflectances and emitters in RGB mode), and, for
//!    everything but an emitter's radiance, by the D65 illuminant (so that a
//!    reflectance is seen under Mitsuba's white),
//! 2. the piecewise-linear spectrum is integrated against the CIE 1931 2°
//!    matching functions by a Riemann sum of 1000 points spread evenly over
//!    [360, 830] nm, times 470/1000 nm; points outside the listed wavelengths
//!    count zero,
//! 3. XYZ goes to linear sRGB (Rec. 709 primaries, D65 white),
//! 4. a reflectance (anything but an emitter's radiance and the unbounded
//!    `eta`, `k`, `int_ior`, `ext_ior`) is clamped to [0, 1]; others to ≥ 0.
//!
//! Emitters and reflectances differ in the D65 weight and in step 4. Mitsuba's RGB variants
//! refuse a `blackbody` spectrum ("not implemented for non-spectral
//! modes"); its spectral variants render one with the RGB that steps 1-3
//! give for Planck's law in W m⁻² sr⁻¹ nm⁻¹ (checked against
//! `scalar_spectral` in `tests/spectrum.rs`), so that is what
//! [`blackbody_to_srgb`] returns.
//!
//! The CIE table is the 5 nm CIE 1931 2° observer as Mitsuba evaluates it
//! (made by `tests/spectrum/mitsuba_expected.py --table`), interpolated
//! linearly between its samples, zero outside [360, 830] nm.

use glam::Vec3;

/// The matching functions' range, in nm.
pub const CIE_MIN: f64 = 360.0;
/// Upper end of [`CIE_MIN`]'s range, in nm.
pub const CIE_MAX: f64 = 830.0;
/// `1 / ∫ȳ(λ) dλ` over the table (nm⁻¹), Mitsuba's `MI_CIE_Y_NORMALIZATION`.
pub const CIE_Y_NORMALIZATION: f64 = 1.0 / 106.750_259_399_414_06;

/// x̄, ȳ, z̄ and the D65 illuminant (as Mitsuba scales it) at 360, 365,
/// ..., 830 nm.
const CIE_1931: [[f64; 4]; 95] = [
    [
        1.298999996e-04,
        3.916999958e-06,
        6.061000167e-04,
        4.711062610e-01,
    ],
    [
        2.321000065e-04,
        6.965000011e-06,
        1.086000004e-03,
        4.986362457e-01,
    ],
    [
        4.148999869e-04,
        1.238999994e-05,
        1.946000033e-03,
        5.261662602e-01,
    ],
    [
        7.416000008e-04,
        2.201999996e-05,
        3.486000001e-03,
        5.154912472e-01,
    ],
    [
        1.368000056e-03,
        3.899999865e-05,
        6.450001150e-03,
        5.048161745e-01,
    ],
    [
        2.236000029e-03,
        6.399999984e-05,
        1.054999046e-02,
        5.284157991e-01,
    ],
    [
        4.242999945e-03,
        1.199999970e-04,
        2.005000971e-02,
        5.520164371e-01,
    ],
    [
        7.650000043e-03,
        2.169999934e-04,
        3.621000051e-02,
        6.939726472e-01,
    ],
    [
        1.431000046e-02,
        3.959999885e-04,
        6.785000861e-02,
        8.359298706e-01,
    ],
    [
        2.318999916e-02,
        6.399999838e-04,
        1.102000028e-01,
        8.800269961e-01,
    ],
    [
        4.351000115e-02,
        1.210000017e-03,
        2.073999941e-01,
        9.241251349e-01,
    ],
    [
        7.762999833e-02,
        2.180000069e-03,
        3.713000119e-01,
        9.339526296e-01,
    ],
    [
        1.343799978e-01,
        4.000000190e-03,
        6.456000209e-01,
        9.437801838e-01,
    ],
    [
        2.147700042e-01,
        7.300000172e-03,
        1.039050102e+00,
        9.096903801e-01,
    ],
    [
        2.838999927e-01,
        1.159999985e-02,
        1.385599971e+00,
        8.756015897e-01,
    ],
    [
        3.285000026e-01,
        1.683999971e-02,
        1.622959971e+00,
        9.674353004e-01,
    ],
    [
        3.482800126e-01,
        2.300000004e-02,
        1.747059941e+00,
        1.059270024e+00,
    ],
    [
        3.480600119e-01,
        2.979999967e-02,
        1.782600045e+00,
        1.120594859e+00,
    ],
    [
        3.361999989e-01,
        3.799999878e-02,
        1.772109985e+00,
        1.181929827e+00,
    ],
    [
        3.186999857e-01,
        4.800000042e-02,
        1.744099975e+00,
        1.185990572e+00,
    ],
    [
        2.908000052e-01,
        5.999999866e-02,
        1.669199944e+00,
        1.190051198e+00,
    ],
    [
        2.511000037e-01,
        7.389999926e-02,
        1.528100014e+00,
        1.175141811e+00,
    ],
    [
        1.953600049e-01,
        9.098000079e-02,
        1.287639976e+00,
        1.160242438e+00,
    ],
    [
        1.421000063e-01,
        1.125999987e-01,
        1.041900039e+00,
        1.165606141e+00,
    ],
    [
        9.564000368e-02,
        1.390199959e-01,
        8.129500747e-01,
        1.170969963e+00,
    ],
    [
        5.795000866e-02,
        1.693000048e-01,
        6.161999702e-01,
        1.135049820e+00,
    ],
    [
        3.201000020e-02,
        2.080200016e-01,
        4.651800096e-01,
        1.099129677e+00,
    ],
    [
        1.470000017e-02,
        2.585999966e-01,
        3.533000052e-01,
        1.101867199e+00,
    ],
    [
        4.900000058e-03,
        3.230000138e-01,
        2.720000148e-01,
        1.104614615e+00,
    ],
    [
        2.400000114e-03,
        4.072999954e-01,
        2.123000026e-01,
        1.096776128e+00,
    ],
    [
        9.300000034e-03,
        5.030000210e-01,
        1.581999958e-01,
        1.088937521e+00,
    ],
    [
        2.910000086e-02,
        6.082000136e-01,
        1.116999984e-01,
        1.073724985e+00,
    ],
    [
        6.327000260e-02,
        7.099999785e-01,
        7.824999094e-02,
        1.058512449e+00,
    ],
    [
        1.096000001e-01,
        7.932000160e-01,
        5.725001171e-02,
        1.073149204e+00,
    ],
    [
        1.655000001e-01,
        8.619999886e-01,
        4.216000065e-02,
        1.087796092e+00,
    ],
    [
        2.257498950e-01,
        9.148501158e-01,
        2.983999997e-02,
        1.071209788e+00,
    ],
    [
        2.903999984e-01,
        9.539999962e-01,
        2.030000091e-02,
        1.054623485e+00,
    ],
    [
        3.596999943e-01,
        9.803000093e-01,
        1.339999959e-02,
        1.052805185e+00,
    ],
    [
        4.334498942e-01,
        9.949501157e-01,
        8.749999106e-03,
        1.050997138e+00,
    ],
    [
        5.120500922e-01,
        1.000000000e+00,
        5.749999080e-03,
        1.030562282e+00,
    ],
    [
        5.945000052e-01,
        9.950000048e-01,
        3.899999894e-03,
        1.010127306e+00,
    ],
    [
        6.783999801e-01,
        9.786000252e-01,
        2.749999054e-03,
        9.916127324e-01,
    ],
    [
        7.620999813e-01,
        9.520000219e-01,
        2.099999925e-03,
        9.730980992e-01,
    ],
    [
        8.424999714e-01,
        9.154000282e-01,
        1.799999969e-03,
        9.703394175e-01,
    ],
    [
        9.162999988e-01,
        8.700000048e-01,
        1.650001039e-03,
        9.675807953e-01,
    ],
    [
        9.786000252e-01,
        8.162999749e-01,
        1.399999950e-03,
        9.317091703e-01,
    ],
    [
        1.026299953e+00,
        7.570000291e-01,
        1.099999994e-03,
        8.958375454e-01,
    ],
    [
        1.056699991e+00,
        6.948999763e-01,
        1.000000047e-03,
        9.025074244e-01,
    ],
    [
        1.062199950e+00,
        6.309999824e-01,
        7.999999798e-04,
        9.091773033e-01,
    ],
    [
        1.045600057e+00,
        5.667999983e-01,
        6.000000285e-04,
        9.071205854e-01,
    ],
    [
        1.002599955e+00,
        5.030000210e-01,
        3.399999987e-04,
        9.050650001e-01,
    ],
    [
        9.383999705e-01,
        4.411999881e-01,
        2.399999939e-04,
        8.954668045e-01,
    ],
    [
        8.544499278e-01,
        3.810000122e-01,
        1.900000061e-04,
        8.858685493e-01,
    ],
    [
        7.513999939e-01,
        3.210000098e-01,
        9.999999747e-05,
        8.635942340e-01,
    ],
    [
        6.424000263e-01,
        2.649999857e-01,
        4.999999146e-05,
        8.413209319e-01,
    ],
    [
        5.418999791e-01,
        2.169999927e-01,
        2.999999924e-05,
        8.433946967e-01,
    ],
    [
        4.478999972e-01,
        1.749999970e-01,
        1.999999949e-05,
        8.454685807e-01,
    ],
    [
        3.607999980e-01,
        1.381999999e-01,
        9.999999747e-06,
        8.269205689e-01,
    ],
    [
        2.834999859e-01,
        1.070000008e-01,
        0.000000000e+00,
        8.083726168e-01,
    ],
    [
        2.187000066e-01,
        8.160000294e-02,
        0.000000000e+00,
        8.093211055e-01,
    ],
    [
        1.649000049e-01,
        6.100000069e-02,
        0.000000000e+00,
        8.102695942e-01,
    ],
    [
        1.212000027e-01,
        4.458000138e-02,
        0.000000000e+00,
        8.206900954e-01,
    ],
    [
        8.739999682e-02,
        3.200000152e-02,
        0.000000000e+00,
        8.311105967e-01,
    ],
    [
        6.360000372e-02,
        2.319999970e-02,
        0.000000000e+00,
        8.109403253e-01,
    ],
    [
        4.676999897e-02,
        1.700000092e-02,
        0.000000000e+00,
        7.907701731e-01,
    ],
    [
        3.290000185e-02,
        1.192000043e-02,
        0.000000000e+00,
        7.475215197e-01,
    ],
    [
        2.270000055e-02,
        8.209999651e-03,
        0.000000000e+00,
        7.042739391e-01,
    ],
    [
        1.583999954e-02,
        5.723000038e-03,
        0.000000000e+00,
        7.138085365e-01,
    ],
    [
        1.135915983e-02,
        4.102000035e-03,
        0.000000000e+00,
        7.233431339e-01,
    ],
    [
        8.110916242e-03,
        2.928999951e-03,
        0.000000000e+00,
        7.371808290e-01,
    ],
    [
        5.790345836e-03,
        2.091000089e-03,
        0.000000000e+00,
        7.510195971e-01,
    ],
    [
        4.109457135e-03,
        1.484000008e-03,
        0.000000000e+00,
        6.866492629e-01,
    ],
    [
        2.899327083e-03,
        1.047000056e-03,
        0.000000000e+00,
        6.222788692e-01,
    ],
    [
        2.049189992e-03,
        7.399999886e-04,
        0.000000000e+00,
        6.641061902e-01,
    ],
    [
        1.439971034e-03,
        5.200000014e-04,
        0.000000000e+00,
        7.059335709e-01,
    ],
    [
        9.999492904e-04,
        3.611000138e-04,
        0.000000000e+00,
        7.322039008e-01,
    ],
    [
        6.900785957e-04,
        2.492000058e-04,
        0.000000000e+00,
        7.584742904e-01,
    ],
    [
        4.760212905e-04,
        1.718999993e-04,
        0.000000000e+00,
        7.004202604e-01,
    ],
    [
        3.323011042e-04,
        1.199999970e-04,
        0.000000000e+00,
        6.423673034e-01,
    ],
    [
        2.348261041e-04,
        8.479999815e-05,
        0.000000000e+00,
        5.556246042e-01,
    ],
    [
        1.661504939e-04,
        5.999999848e-05,
        0.000000000e+00,
        4.688829482e-01,
    ],
    [
        1.174130011e-04,
        4.239999907e-05,
        0.000000000e+00,
        5.718513131e-01,
    ],
    [
        8.307526878e-05,
        2.999999924e-05,
        0.000000000e+00,
        6.748195887e-01,
    ],
    [
        5.870651876e-05,
        2.119999954e-05,
        0.000000000e+00,
        6.575333476e-01,
    ],
    [
        4.150993846e-05,
        1.498999973e-05,
        0.000000000e+00,
        6.402470469e-01,
    ],
    [
        2.935325938e-05,
        1.059999977e-05,
        0.000000000e+00,
        6.448996663e-01,
    ],
    [
        2.067382957e-05,
        7.465700037e-06,
        0.000000000e+00,
        6.495522857e-01,
    ],
    [
        1.455976962e-05,
        5.257799785e-06,
        0.000000000e+00,
        6.250455976e-01,
    ],
    [
        1.025397978e-05,
        3.702899903e-06,
        0.000000000e+00,
        6.005399227e-01,
    ],
    [
        7.221456144e-06,
        2.607800070e-06,
        0.000000000e+00,
        5.626955032e-01,
    ],
    [
        5.085867997e-06,
        1.836599949e-06,
        0.000000000e+00,
        5.248520970e-01,
    ],
    [
        3.581651981e-06,
        1.293400032e-06,
        0.000000000e+00,
        5.525376201e-01,
    ],
    [
        2.522524937e-06,
        9.109299981e-07,
        0.000000000e+00,
        5.802232623e-01,
    ],
    [
        1.776508952e-06,
        6.415299936e-07,
        0.000000000e+00,
        5.947276354e-01,
    ],
    [
        1.251141043e-06,
        4.518099956e-07,
        0.000000000e+00,
        6.092330813e-01,
    ],
];

/// The CIE 1931 matching functions at `lambda` nm (zero outside the table).
pub fn cie1931_xyz(lambda: f64) -> [f64; 3] {
    let v = table(lambda);
    [v[0], v[1], v[2]]
}

/// The D65 illuminant at `lambda` nm, scaled as Mitsuba's `cie_d65`.
pub fn d65(lambda: f64) -> f64 {
    table(lambda)[3]
}

fn table(lambda: f64) -> [f64; 4] {
    if !(CIE_MIN..=CIE_MAX).contains(&lambda) {
        return [0.0; 4];
    }
    let t = (lambda - CIE_MIN) / 5.0;
    let i = (t.floor() as usize).min(CIE_1931.len() - 2);
    let f = t - i as f64;
    let (a, b) = (CIE_1931[i], CIE_1931[i + 1]);
    [0, 1, 2, 3].map(|k| a[k] * (1.0 - f) + b[k] * f)
}

/// CIE XYZ to linear sRGB.
pub fn xyz_to_srgb(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    [
        3.240479 * x - 1.537150 * y - 0.498535 * z,
        -0.969256 * x + 1.875991 * y + 0.041556 * z,
        0.055648 * x - 0.204043 * y + 1.057311 * z,
    ]
}

/// Steps 2 and 3 for a spectrum given as a function of wavelength (nm),
/// zero where `f` gives `None`; then step 4.
fn integrate(f: impl Fn(f64) -> Option<f64>, bounded: bool) -> Vec3 {
    const STEPS: usize = 1000;
    let mut xyz = [0.0f64; 3];
    for i in 0..STEPS {
        let x = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        let Some(y) = f(x) else { continue };
        let c = cie1931_xyz(x);
        for k in 0..3 {
            xyz[k] += c[k] * y;
        }
    }
    let dx = (CIE_MAX - CIE_MIN) / STEPS as f64;
    let rgb = xyz_to_srgb(xyz.map(|v| v * dx));
    let hi = if bounded { 1.0 } else { f64::INFINITY };
    Vec3::from_array(rgb.map(|v| v.clamp(0.0, hi) as f32))
}

/// A spectrum given as (wavelength nm, value) pairs, wavelengths
/// increasing, to linear sRGB (steps 1-4; `bounded` for reflectances).
pub fn list_to_srgb(pairs: &[(f64, f64)], bounded: bool) -> Result<Vec3, String> {
    list_to_srgb_lit(pairs, bounded, bounded)
}

/// [`list_to_srgb`] with the choice of weighting by the D65 illuminant
/// (Mitsuba does for everything but emitters) apart from the clamping.
pub fn list_to_srgb_lit(pairs: &[(f64, f64)], bounded: bool, lit: bool) -> Result<Vec3, String> {
    if pairs.len() < 2 {
        return Err(format!(
            "a spectrum needs at least two wavelength:value pairs, got {}",
            pairs.len()
        ));
    }
    for (i, &(l, v)) in pairs.iter().enumerate() {
        if !l.is_finite() || !v.is_finite() || l < 0.0 {
            return Err(format!(
                "wavelength:value pair {} ({l}:{v}) is not finite and non-negative",
                i + 1
            ));
        }
        if i > 0 && l <= pairs[i - 1].0 {
            return Err(format!(
                "wavelengths must be increasing: {} nm follows {} nm",
                l,
                pairs[i - 1].0
            ));
        }
    }
    let (lo, hi) = (pairs[0].0, pairs[pairs.len() - 1].0);
    Ok(integrate(
        |x| {
            if x < lo || x > hi {
                return None;
            }
            // The interval [i, i + 1] holding x.
            let i = pairs
                .partition_point(|p| p.0 <= x)
                .clamp(1, pairs.len() - 1)
                - 1;
            let ((x0, y0), (x1, y1)) = (pairs[i], pairs[i + 1]);
            let y = y0 + (y1 - y0) * (x - x0) / (x1 - x0);
            let w = if lit { d65(x) } else { 1.0 };
            Some(y * w * CIE_Y_NORMALIZATION)
        },
        bounded,
    ))
}

/// Planck's law: spectral radiance of a black body at `kelvin`, in
/// W m⁻² sr⁻¹ nm⁻¹, at `lambda_nm`.
pub fn planck(lambda_nm: f64, kelvin: f64) -> f64 {
    const C: f64 = 2.99792458e8;
    const H: f64 = 6.62607004e-34;
    const K: f64 = 1.38064852e-23;
    let l = lambda_nm * 1e-9;
    1e-9 * 2.0 * H * C * C / (l.powi(5) * ((H * C / (K * l * kelvin)).exp() - 1.0))
}

/// A black body's radiance at `kelvin` as RGB (see the module comment).
pub fn blackbody_to_srgb(kelvin: f64) -> Result<Vec3, String> {
    if !(kelvin > 0.0 && kelvin.is_finite()) {
        return Err(format!(
            "blackbody temperature must be positive and finite (kelvin), got {kelvin}"
        ));
    }
    Ok(integrate(
        |x| Some(planck(x, kelvin) * CIE_Y_NORMALIZATION),
        false,
    ))
}

/// A `.spd` file's text: one "wavelength value" pair a line; empty lines
/// and lines starting with `#` are skipped (as Mitsuba reads them).
pub fn parse_spd(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let parts: Vec<&str> = t.split_whitespace().collect();
        let pair = match parts.as_slice() {
            [l, v] => l.parse::<f64>().ok().zip(v.parse::<f64>().ok()),
            _ => None,
        };
        let Some(pair) = pair else {
            let shown: String = t.chars().take(100).collect();
            return Err(format!(
                "line {}: expected \"wavelength value\", got \"{shown}\"",
                n + 1
            ));
        };
        out.push(pair);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ȳ over the 5 nm table by the trapezoid rule is 106.857 nm; the
    /// normalisation constant is the inverse of 106.750 nm, Mitsuba's value
    /// from the 1 nm CIE data. 2e-3 holds that difference of sampling (0.1%)
    /// and catches a wrong table or constant.
    #[test]
    fn y_integral_matches_the_normalisation() {
        let s: f64 = CIE_1931.windows(2).map(|w| (w[0][1] + w[1][1]) * 2.5).sum();
        assert!((s * CIE_Y_NORMALIZATION - 1.0).abs() < 2e-3, "{s}");
    }

    /// Out-of-order wavelengths, a single pair and NaNs are errors.
    #[test]
    fn bad_lists_are_errors() {
        assert!(list_to_srgb(&[(500.0, 1.0), (400.0, 1.0)], true).is_err());
        assert!(list_to_srgb(&[(500.0, 1.0)], true).is_err());
        assert!(list_to_srgb(&[(400.0, f64::NAN), (500.0, 1.0)], true).is_err());
        assert!(blackbody_to_srgb(-1.0).is_err());
        assert!(parse_spd("400 1\n500").is_err());
        assert_eq!(
            parse_spd("# c\n\n400 1\n 500  2 \n").unwrap(),
            vec![(400.0, 1.0), (500.0, 2.0)]
        );
    }
}
