//! The emitter choice of next-event estimation: which emitter a light
//! sample is drawn from.
//!
//! # `emitter_choice` (a parameter of every integrator; `-P emitter_choice=...`)
//!
//! | Value | Meaning |
//! |---|---|
//! | `mixture` (default) | 3/8 of the samples by power, 5/8 uniform: `p_i = 3 P_i / (8 sum P) + 5 / (8 n)` |
//! | `power` | in proportion to the emitter's estimated power `P_i` ([`super::Lights`]'s `power`) |
//! | `uniform` | uniform over the `n` emitters that have power, as Mitsuba 3 (its emitters' default `sampling_weight = 1`) |
//! | a number `m` in [0, 1] | the mixture `p_i = (1 - m) P_i / sum P + m / n` (`0` = `power`, `1` = `uniform`) |
//!
//! Power is the better choice where the powerful light reaches the shading
//! points, uniform where it is mostly occluded (a sun behind a wall, a lamp in
//! a shade, a sky around an indoor scene). A mixture is Hesterberg's (1995)
//! defensive mixture: its density is at least `m` times the uniform one and
//! `1 - m` times power's, so the second moment of the light-sample estimator,
//! `int f^2 / p`, is at most `1 / m` times uniform's and `1 / (1 - m)` times
//! power's. `m = 1/2` is also the one-sample MIS of the two strategies with
//! the balance heuristic (Veach 1997, §9.2.4: choose a strategy with
//! probability 1/2, weight by the balance heuristic), which reduces to
//! sampling the mixture. The default `m = 5/8` leans to uniform: on the
//! study set (BENCHMARKS.md, "The emitter choice of next-event estimation")
//! its worst variance ratio to the better of power and uniform is 2.0
//! (1/2: 2.6, 3/4: 2.1, power alone: 42, uniform alone: 5.1); against power
//! it loses at most 1.8x (an area light beside a dim sky) and wins up to
//! 21x; against Mitsuba's uniform choice its second moment is at most 8/5
//! of Mitsuba's.
//!
//! The density used in every MIS weight ([`super::Lights::pdf_area`],
//! [`super::Lights::pdf_env`]) is the one sampled. Photon emission keeps the
//! choice by power ([`super::Lights::choose_emitter`]): photons carry the
//! flux distribution, and a uniform choice would only give them unequal powers.

use crate::sampling::Distribution1D;
use crate::scene::{IntegratorSpec, Scene, Value};

/// The integrator parameter that sets the emitter choice.
pub const PARAM: &str = "emitter_choice";

/// Which emitter next-event estimation samples: a mixture of the choice by
/// power and the uniform choice (the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmitterChoice {
    /// The uniform choice's share `m` in `[0, 1]`: `p_i = (1 - m) P_i / sum P + m / n`.
    pub uniform_share: f64,
}

impl EmitterChoice {
    /// In proportion to power.
    pub const POWER: EmitterChoice = EmitterChoice { uniform_share: 0.0 };
    /// Uniform over the emitters with power (Mitsuba 3's default).
    pub const UNIFORM: EmitterChoice = EmitterChoice { uniform_share: 1.0 };
    /// 5/8 uniform, 3/8 by power (a defensive mixture), the default.
    pub const MIXTURE: EmitterChoice = EmitterChoice {
        uniform_share: 0.625,
    };
    /// The default when the parameter is absent.
    pub const DEFAULT: EmitterChoice = EmitterChoice::MIXTURE;

    /// The parameter's value: `power`, `uniform`, `mixture` or a number in
    /// `[0, 1]`.
    pub fn parse(v: &Value) -> Result<EmitterChoice, String> {
        let m = match v {
            Value::String(s) => match s.as_str() {
                "power" => 0.0,
                "uniform" => 1.0,
                "mixture" => EmitterChoice::MIXTURE.uniform_share,
                _ => s.parse::<f64>().map_err(|_| {
                    format!("parameter '{PARAM}' is '{s}'; expected power, uniform, mixture or a number in [0, 1]")
                })?,
            },
            Value::Float(f) => *f,
            Value::Integer(i) => *i as f64,
            _ => {
                return Err(format!(
                    "parameter '{PARAM}' should be power, uniform, mixture or a number in [0, 1]"
                ))
            }
        };
        if !(0.0..=1.0).contains(&m) {
            return Err(format!(
                "parameter '{PARAM}' is {m}; the uniform share must be in [0, 1]"
            ));
        }
        Ok(EmitterChoice { uniform_share: m })
    }

    /// The choice an integrator's parameters ask for (its own, else its
    /// nested integrator's), or [`EmitterChoice::DEFAULT`].
    pub fn of_spec(spec: &IntegratorSpec) -> Result<EmitterChoice, String> {
        match spec.props.get(PARAM) {
            Some(v) => EmitterChoice::parse(v),
            None => match &spec.nested {
                Some(n) => EmitterChoice::of_spec(n),
                None => Ok(EmitterChoice::DEFAULT),
            },
        }
    }

    /// The scene's choice ([`EmitterChoice::of_spec`] of its integrator); a
    /// value that does not parse (refused when the integrator is built, with
    /// its place in the file) gives the default.
    pub fn of_scene(scene: &Scene) -> EmitterChoice {
        EmitterChoice::of_spec(&scene.integrator).unwrap_or(EmitterChoice::DEFAULT)
    }

    /// The choice's distribution over emitters of estimated powers `powers`
    /// (non-finite or non-positive: never chosen); `None` when none has power.
    pub fn distribution(&self, powers: &[f64]) -> Option<Distribution1D> {
        let by_power = Distribution1D::new(powers.iter().copied())?;
        let m = self.uniform_share;
        if m == 0.0 {
            return Some(by_power);
        }
        let lit = |i: usize| by_power.pmf(i) > 0.0 || (powers[i].is_finite() && powers[i] > 0.0);
        let n = (0..powers.len()).filter(|&i| lit(i)).count() as f64;
        Distribution1D::new((0..powers.len()).map(|i| {
            if lit(i) {
                (1.0 - m) * by_power.pmf(i) + m / n
            } else {
                0.0
            }
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_and_bad_ones_are_refused() {
        let s = |x: &str| EmitterChoice::parse(&Value::String(x.into()));
        assert_eq!(s("power"), Ok(EmitterChoice::POWER));
        assert_eq!(s("uniform"), Ok(EmitterChoice::UNIFORM));
        assert_eq!(s("mixture"), Ok(EmitterChoice::MIXTURE));
        assert_eq!(s("0.25").map(|c| c.uniform_share), Ok(0.25));
        assert_eq!(
            EmitterChoice::parse(&Value::Float(0.75)).map(|c| c.uniform_share),
            Ok(0.75)
        );
        assert!(s("sampling_weight").unwrap_err().contains("expected power"));
        assert!(EmitterChoice::parse(&Value::Float(1.5))
            .unwrap_err()
            .contains("[0, 1]"));
        assert!(EmitterChoice::parse(&Value::Boolean(true)).is_err());
    }

    #[test]
    fn the_mixture_weighs_power_and_count_and_skips_dark_emitters() {
        // Powers 1, 0, 3 (and a NaN): by power (1/4, 0, 3/4, 0); uniform over
        // the two with power (1/2, 0, 1/2, 0); m = 1/2 their mean. Exact
        // binary fractions: compared to f64 rounding.
        let p = [1.0, 0.0, 3.0, f64::NAN];
        let pmf = |m: f64| {
            let d = EmitterChoice { uniform_share: m }.distribution(&p).unwrap();
            (0..4).map(|i| d.pmf(i)).collect::<Vec<_>>()
        };
        let close = |a: Vec<f64>, b: [f64; 4]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
        assert!(close(pmf(0.0), [0.25, 0.0, 0.75, 0.0]), "{:?}", pmf(0.0));
        assert!(close(pmf(1.0), [0.5, 0.0, 0.5, 0.0]), "{:?}", pmf(1.0));
        assert!(close(pmf(0.5), [0.375, 0.0, 0.625, 0.0]), "{:?}", pmf(0.5));
        assert!(EmitterChoice::MIXTURE.distribution(&[0.0, 0.0]).is_none());
    }
}
