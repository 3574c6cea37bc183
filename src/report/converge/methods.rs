//! The methods of a study as integrator specs: `-P METHOD.NAME=VALUE`
//! parameters, nested integrators, and the rungs of a `--sweep`.

use crate::integrators::{self, INTEGRATORS};
use crate::scene::{IntegratorSpec, Scene, Value};

use super::Config;

/// A command-line parameter value typed by its form, as `render -P` does:
/// `true`/`false`, an integer, a float, else a string.
pub fn parse_value(v: &str) -> Value {
    match v {
        "true" => Value::Boolean(true),
        "false" => Value::Boolean(false),
        _ => match (v.parse::<i64>(), v.parse::<f64>()) {
            (Ok(i), _) => Value::Integer(i),
            (_, Ok(f)) => Value::Float(f),
            _ => Value::String(v.to_string()),
        },
    }
}

pub(super) fn method_specs(scene: &Scene, cfg: &Config) -> Result<Vec<IntegratorSpec>, String> {
    if cfg.methods.is_empty() {
        return Err("--methods: name at least one integrator".into());
    }
    let mut specs: Vec<IntegratorSpec> = Vec::new();
    for m in &cfg.methods {
        if !INTEGRATORS.contains(&m.as_str()) {
            return Err(format!(
                "unknown method '{m}'; the methods are the integrators: {}",
                INTEGRATORS.join(", ")
            ));
        }
        if specs.iter().any(|s| &s.kind == m) {
            return Err(format!("method '{m}' is named twice in --methods"));
        }
        // The scene's parameters apply when it names the same integrator.
        specs.push(if scene.integrator.kind == *m {
            scene.integrator.clone()
        } else {
            IntegratorSpec {
                kind: m.clone(),
                ..Default::default()
            }
        });
    }
    for p in &cfg.params {
        let (i, name, value) =
            method_param("-P", p, "VALUE", "photonmapper.gather_rays=16", &specs)?;
        set_param(&mut specs[i], name, parse_value(value)).map_err(|e| format!("-P {p}: {e}"))?;
    }
    // Unknown or ill-typed parameters fail here, before any render.
    for s in &specs {
        integrators::create(s).map_err(|e| format!("method '{}': {e}", s.kind))?;
    }
    Ok(specs)
}

/// `p`, a `flag`'s `METHOD.NAME=VALUE`, as the index of METHOD in `specs`,
/// NAME and VALUE; `form` is what VALUE looks like and `example` a whole
/// `p`, for the messages.
fn method_param<'a>(
    flag: &str,
    p: &'a str,
    form: &str,
    example: &str,
    specs: &[IntegratorSpec],
) -> Result<(usize, &'a str, &'a str), String> {
    let (key, value) = p
        .split_once('=')
        .ok_or_else(|| format!("{flag} {p}: expected METHOD.NAME={form}"))?;
    let (method, name) = key
        .split_once('.')
        .filter(|(m, n)| !m.is_empty() && !n.is_empty())
        .ok_or_else(|| format!("{flag} {p}: expected METHOD.NAME={form}, e.g. {flag} {example}"))?;
    let i = specs
        .iter()
        .position(|s| s.kind == method)
        .ok_or_else(|| format!("{flag} {p}: '{method}' is not one of --methods"))?;
    Ok((i, name, value))
}

/// Set `name` on `spec`; `INNER.NAME` sets it on the nested integrator
/// (e.g. `irrcache`'s `photonmapper.global_photons`), made if absent.
pub(super) fn set_param(spec: &mut IntegratorSpec, name: &str, v: Value) -> Result<(), String> {
    match name.split_once('.') {
        None => {
            spec.props.values.insert(name.to_string(), v);
            Ok(())
        }
        Some((inner, rest)) => {
            let n = spec.nested.get_or_insert_with(|| {
                Box::new(IntegratorSpec {
                    kind: inner.to_string(),
                    ..Default::default()
                })
            });
            if n.kind != inner {
                return Err(format!("'{}' wraps '{}', not '{inner}'", spec.kind, n.kind));
            }
            set_param(n, rest, v)
        }
    }
}

pub(super) fn describe(spec: &IntegratorSpec) -> String {
    let own = if spec.props.values.is_empty() {
        "defaults".to_string()
    } else {
        spec.props
            .values
            .iter()
            .map(|(k, v)| format!("{k}={}", value_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match &spec.nested {
        Some(n) => format!("{own}; around `{}`: {}", n.kind, describe(n)),
        None => own,
    }
}

/// A sweep value that leaves the parameter unset at its rung.
pub const UNSET: &str = "default";

/// One rung of the study: a budget, or a sweep's setting.
pub(super) struct Rung {
    pub(super) budget: Option<f64>,
    /// Per method: the parameters this rung sets.
    pub(super) overrides: Vec<Vec<(String, Value)>>,
    pub(super) setting: Option<(f64, String)>,
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => s.clone(),
        other => format!("{other:?}"),
    }
}

/// The rungs of a sweep (see the module documentation), and the swept
/// names of the first method (the x axis first).
pub(super) fn sweep_rungs(
    cfg: &Config,
    specs: &[IntegratorSpec],
) -> Result<(Vec<Rung>, Vec<String>), String> {
    // Per method: (name, values).
    let mut lists: Vec<Vec<(String, Vec<Value>)>> = specs.iter().map(|_| Vec::new()).collect();
    for p in &cfg.sweep {
        let (i, name, values) = method_param(
            "--sweep",
            p,
            "V1,V2,...",
            "photonmapper.global_photons=1000,4000",
            specs,
        )?;
        let method = &specs[i].kind;
        if lists[i].iter().any(|(n, _)| n == name) {
            return Err(format!("--sweep {p}: {method}.{name} is swept twice"));
        }
        let vals: Vec<Value> = values
            .split(',')
            .filter(|v| !v.is_empty())
            .map(parse_value)
            .collect();
        if vals.is_empty() {
            return Err(format!("--sweep {p}: no values"));
        }
        lists[i].push((name.to_string(), vals));
    }
    let mut len = None;
    for (i, l) in lists.iter().enumerate() {
        if l.is_empty() {
            return Err(format!(
                "--sweep: method '{}' of --methods is not swept; with --sweep every method needs one",
                specs[i].kind
            ));
        }
        for (name, v) in l {
            match len {
                None => len = Some(v.len()),
                Some(n) if n != v.len() => {
                    return Err(format!(
                        "--sweep {}.{name}: {} values, but another sweep has {n}; the lists are zipped and need the same length",
                        specs[i].kind,
                        v.len()
                    ))
                }
                _ => {}
            }
        }
    }
    let n = len.unwrap_or(0);
    let mut rungs = Vec::new();
    for j in 0..n {
        let x = match &lists[0][0].1[j] {
            Value::Integer(i) => *i as f64,
            Value::Float(f) => *f,
            _ => (j + 1) as f64,
        };
        let text = lists
            .iter()
            .flatten()
            .map(|(k, v)| format!("{k}={}", value_text(&v[j])))
            .collect::<Vec<_>>()
            .join(" ");
        // `default`: the parameter is left unset at this rung (the
        // integrator's default; under --budget, what the budget chooses).
        let overrides: Vec<Vec<(String, Value)>> = lists
            .iter()
            .map(|l| {
                l.iter()
                    .filter(|(_, v)| v[j] != Value::String(UNSET.into()))
                    .map(|(name, v)| (name.clone(), v[j].clone()))
                    .collect()
            })
            .collect();
        rungs.push(Rung {
            budget: cfg.budget,
            overrides,
            setting: Some((x, text)),
        });
    }
    // Every setting must be valid before any render.
    for r in &rungs {
        for (s, o) in specs.iter().zip(&r.overrides) {
            let mut s = s.clone();
            for (k, v) in o {
                set_param(&mut s, k, v.clone())?;
            }
            integrators::create(&s).map_err(|e| format!("--sweep, method '{}': {e}", s.kind))?;
        }
    }
    Ok((rungs, lists[0].iter().map(|(n, _)| n.clone()).collect()))
}
