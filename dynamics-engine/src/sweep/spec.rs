//! The sweep file (docs/sweeps.md): parsed, checked and expanded into its runs in one step, so that a
//! [`ValidSweep`] is a list of valid scenes, each with its parameter values and content hash, and every
//! bad input is found before anything runs.
use crate::scene::{SceneError, ValidScene};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A sweep file that cannot be used; displayed as one line naming the file, the field, the parameter
/// and, when the fault shows in a run, the run's index.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file or its scene file cannot be read.
    #[error("{}: {source}", .path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The sweep file or its scene file is not JSON of the expected shape.
    #[error("{}: {source}", .path.display())]
    Parse {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A field of the sweep file is wrong whatever the runs (`parameters[1].range.count: ...`).
    #[error("{field}: {message}")]
    Field { field: String, message: String },
    /// A parameter's pointer names no value of run `run`'s scene.
    #[error("run {run}, parameter '{parameter}': {field} '{pointer}' names no value in the scene")]
    Pointer {
        run: usize,
        parameter: String,
        field: String,
        pointer: String,
    },
    /// Run `run`'s scene is not valid; `parameters` names the parameters that wrote the faulty field
    /// (all of them when none wrote it).
    #[error("run {run}, parameter {parameters}: {source}")]
    Scene {
        run: usize,
        parameters: String,
        source: SceneError,
    },
    /// A metric names a sensor that run `run`'s scene does not record.
    #[error("run {run}, {field}: {message}")]
    Metric {
        run: usize,
        field: String,
        message: String,
    },
}

fn field(field: impl Into<String>, message: impl Into<String>) -> SweepError {
    SweepError::Field {
        field: field.into(),
        message: message.into(),
    }
}

/// How the parameters' value lists combine into runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// Every combination; the first parameter varies slowest.
    #[default]
    Product,
    /// The i-th values of all parameters together; all lists have the same length.
    Zip,
}

/// A function applied to a parameter's value before it is written at a pointer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapFn {
    /// sin of the value in degrees.
    SinDeg,
    /// cos of the value in degrees.
    CosDeg,
}

/// Where a parameter's value goes: `scale · map(value)` replaces the value at `pointer`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// RFC 6901 JSON pointer into the scene; it must name a value that exists.
    pub pointer: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapFn>,
}

/// `count` evenly spaced values from `start` to `stop`, both included.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub start: f64,
    pub stop: f64,
    pub count: usize,
}

/// A parameter as written in the sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterFile {
    pub name: String,
    /// Short form of `set: [{"pointer": ...}]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<Vec<Target>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Value>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<Range>,
}

/// The sweep file as written (docs/sweeps.md). `scene` is a path relative to the sweep file, or the
/// scene itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub scene: Value,
    pub parameters: Vec<ParameterFile>,
    #[serde(default)]
    pub combine: Combine,
    #[serde(default)]
    pub metrics: Vec<String>,
}

/// A checked parameter: its name, where it writes, and its values in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub targets: Vec<Target>,
    pub values: Vec<Value>,
}

/// Statistics of a sensor column in `summary.json` (`sensors.NAME`), and `peak`, the larger of `|min|`
/// and `|max|`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    Min,
    Max,
    Final,
    TMin,
    TMax,
    Peak,
}

impl Stat {
    const NAMES: [(&'static str, Stat); 6] = [
        ("min", Stat::Min),
        ("max", Stat::Max),
        ("final", Stat::Final),
        ("t_min", Stat::TMin),
        ("t_max", Stat::TMax),
        ("peak", Stat::Peak),
    ];
}

/// Where a metric's number is read in a run's `summary.json`.
#[derive(Debug, Clone, PartialEq)]
pub enum MetricSource {
    /// A JSON pointer into `summary.json`.
    Pointer(String),
    /// A statistic of a sensor column.
    Sensor { column: String, stat: Stat },
}

/// A metric: its column name in `sweep.csv` (as written in the sweep file) and its source.
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    pub name: String,
    pub source: MetricSource,
}

/// The most runs a sweep may have (a larger product is refused before it is expanded).
pub const MAX_RUNS: usize = 10_000;

/// The numeric top-level fields of `summary.json` a metric may name alone.
pub const SUMMARY_FIELDS: [&str; 10] = [
    "wall_time_s",
    "steps",
    "rejected_steps",
    "newton_iterations",
    "newton_failures",
    "jacobians",
    "passes",
    "dt_min",
    "dt_max",
    "max_constraint_violation",
];

impl Metric {
    fn parse(name: &str, at: &str) -> Result<Metric, SweepError> {
        let source = if name.starts_with('/') {
            MetricSource::Pointer(name.to_string())
        } else if SUMMARY_FIELDS.contains(&name) {
            MetricSource::Pointer(format!("/{name}"))
        } else if let Some((column, stat)) = name.rsplit_once('.') {
            let Some(&(_, stat)) = Stat::NAMES.iter().find(|(n, _)| *n == stat) else {
                return Err(field(
                    at,
                    format!("'{name}': unknown statistic '{stat}' (min, max, final, t_min, t_max, peak)"),
                ));
            };
            MetricSource::Sensor {
                column: column.to_string(),
                stat,
            }
        } else {
            return Err(field(
                at,
                format!(
                    "'{name}' is neither a JSON pointer into summary.json (/...), a summary field ({}) nor SENSOR.STAT (z_C.peak)",
                    SUMMARY_FIELDS.join(", ")
                ),
            ));
        };
        Ok(Metric {
            name: name.to_string(),
            source,
        })
    }

    /// This metric's value in a run's `summary.json`; `None` if the summary has no number there.
    pub fn value(&self, summary: &Value) -> Option<f64> {
        match &self.source {
            MetricSource::Pointer(p) => summary.pointer(p).and_then(Value::as_f64),
            MetricSource::Sensor { column, stat } => {
                let s = summary.get("sensors")?.get(column)?;
                let get = |k: &str| s.get(k).and_then(Value::as_f64);
                match stat {
                    Stat::Min => get("min"),
                    Stat::Max => get("max"),
                    Stat::Final => get("final"),
                    Stat::TMin => get("t_min"),
                    Stat::TMax => get("t_max"),
                    Stat::Peak => Some(get("min")?.abs().max(get("max")?.abs())),
                }
            }
        }
    }
}

/// One run of a sweep: its index, the value of each parameter, its scene and the scene's content hash.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub index: usize,
    pub values: Vec<Value>,
    pub scene: ValidScene,
    /// The expanded scene, keys sorted ([`canonical`]).
    pub scene_json: Value,
    /// SHA-256 (hex) of the canonical scene text and the engine version ([`run_hash`]).
    pub hash: String,
}

/// A sweep whose every run is a valid scene (module doc).
#[derive(Debug, Clone)]
pub struct ValidSweep {
    /// The sweep as written, with the scene given inline: what `DIR/sweep.json` holds.
    pub file: SweepFile,
    pub parameters: Vec<Parameter>,
    pub metrics: Vec<Metric>,
    pub runs: Vec<RunSpec>,
}

/// `v` with the keys of every object in sorted order.
pub fn canonical(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            Value::Object(
                keys.into_iter()
                    .map(|k| (k.clone(), canonical(&m[k])))
                    .collect(),
            )
        }
        Value::Array(a) => Value::Array(a.iter().map(canonical).collect()),
        other => other.clone(),
    }
}

/// The content hash of an expanded scene: SHA-256 of its canonical compact JSON, a newline and this
/// engine's version, in hex. A new engine version makes every run stale.
pub fn run_hash(scene: &Value) -> String {
    let mut h = Sha256::new();
    h.update(canonical(scene).to_string().as_bytes());
    h.update(b"\n");
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// `joints[2].axis[0]` for `/joints/2/axis/0` (the field path a scene error names).
fn pointer_path(pointer: &str) -> String {
    let mut out = String::new();
    for tok in pointer.split('/').skip(1) {
        let tok = tok.replace("~1", "/").replace("~0", "~");
        if !tok.is_empty() && tok.bytes().all(|b| b.is_ascii_digit()) {
            out.push_str(&format!("[{tok}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(&tok);
        }
    }
    out
}

/// `a` equals `b` or is a field path inside it (`joints[2].axis[0]` is inside `joints[2].axis`).
fn path_within(a: &str, b: &str) -> bool {
    a == b || (a.starts_with(b) && matches!(a.as_bytes()[b.len()], b'.' | b'['))
}

fn check_parameter(i: usize, p: &ParameterFile) -> Result<Parameter, SweepError> {
    let at = format!("parameters[{i}] ('{}')", p.name);
    if p.name.trim().is_empty() {
        return Err(field(format!("parameters[{i}].name"), "must not be empty"));
    }
    let targets = match (&p.pointer, &p.set) {
        (Some(ptr), None) => vec![Target {
            pointer: ptr.clone(),
            scale: None,
            map: None,
        }],
        (None, Some(set)) if !set.is_empty() => set.clone(),
        (None, Some(_)) => return Err(field(format!("{at}.set"), "is empty")),
        (Some(_), Some(_)) => {
            return Err(field(at, "give either pointer or set, not both"));
        }
        (None, None) => return Err(field(at, "needs a pointer (or a set of pointers)")),
    };
    for (k, t) in targets.iter().enumerate() {
        let f = if p.pointer.is_some() {
            format!("{at}.pointer")
        } else {
            format!("{at}.set[{k}].pointer")
        };
        if !t.pointer.starts_with('/') {
            return Err(field(
                f,
                format!("'{}' is not a JSON pointer (it starts with /)", t.pointer),
            ));
        }
        if t.scale.is_some_and(|s| !s.is_finite()) {
            return Err(field(format!("{at}.set[{k}].scale"), "must be finite"));
        }
    }
    let values = match (&p.values, &p.range) {
        (Some(v), None) if !v.is_empty() => v.clone(),
        (Some(_), None) => return Err(field(format!("{at}.values"), "is empty")),
        (None, Some(r)) => {
            if !(r.start.is_finite() && r.stop.is_finite()) {
                return Err(field(
                    format!("{at}.range"),
                    "start and stop must be finite",
                ));
            }
            if r.count == 0 {
                return Err(field(
                    format!("{at}.range.count"),
                    "is 0: the range is empty",
                ));
            }
            if r.count > MAX_RUNS {
                return Err(field(
                    format!("{at}.range.count"),
                    format!(
                        "is {}, more than the {MAX_RUNS} runs a sweep may have",
                        r.count
                    ),
                ));
            }
            (0..r.count)
                .map(|k| {
                    let x = if k + 1 == r.count && r.count > 1 {
                        r.stop
                    } else {
                        r.start + (r.stop - r.start) * k as f64 / (r.count - 1).max(1) as f64
                    };
                    Value::from(x)
                })
                .collect()
        }
        (Some(_), Some(_)) => return Err(field(at, "give either values or range, not both")),
        (None, None) => return Err(field(at, "needs values or a range")),
    };
    let numeric_only = targets.iter().any(|t| t.scale.is_some() || t.map.is_some());
    if numeric_only {
        if let Some((k, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_f64() && !v.is_i64() && !v.is_u64())
        {
            return Err(field(
                format!("{at}.values[{k}]"),
                format!("{v} is not a number, and the parameter has a scale or map"),
            ));
        }
    }
    Ok(Parameter {
        name: p.name.clone(),
        targets,
        values,
    })
}

/// The value written at a target for the parameter value `v`.
fn target_value(t: &Target, v: &Value) -> Value {
    if t.scale.is_none() && t.map.is_none() {
        return v.clone();
    }
    let x = v.as_f64().unwrap_or(f64::NAN);
    let y = match t.map {
        None => x,
        Some(MapFn::SinDeg) => x.to_radians().sin(),
        Some(MapFn::CosDeg) => x.to_radians().cos(),
    };
    Value::from(t.scale.unwrap_or(1.0) * y)
}

impl ValidSweep {
    /// Read, check and expand the sweep file at `path` (a relative `scene` is read beside it).
    pub fn from_file(path: &Path) -> Result<ValidSweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        ValidSweep::from_json(&text, path)
    }

    /// Parse, check and expand the text of the sweep file at `path` (named in a parse error; a relative
    /// `scene` is read beside it).
    pub fn from_json(text: &str, path: &Path) -> Result<ValidSweep, SweepError> {
        let file: SweepFile = serde_json::from_str(text).map_err(|source| SweepError::Parse {
            path: path.to_path_buf(),
            source,
        })?;
        ValidSweep::new(file, path.parent().unwrap_or(Path::new("")))
    }

    /// Check and expand `file`; a `scene` given as a path is read relative to `base`.
    pub fn new(mut file: SweepFile, base: &Path) -> Result<ValidSweep, SweepError> {
        if let Value::String(p) = &file.scene {
            let scene_path = base.join(p);
            let text = std::fs::read_to_string(&scene_path).map_err(|source| SweepError::Read {
                path: scene_path.clone(),
                source,
            })?;
            file.scene = serde_json::from_str(&text).map_err(|source| SweepError::Parse {
                path: scene_path,
                source,
            })?;
        }
        if !file.scene.is_object() {
            return Err(field(
                "scene",
                "must be a scene file's path or a scene object",
            ));
        }
        if file.parameters.is_empty() {
            return Err(field("parameters", "is empty: a sweep needs a parameter"));
        }
        let parameters = file
            .parameters
            .iter()
            .enumerate()
            .map(|(i, p)| check_parameter(i, p))
            .collect::<Result<Vec<_>, _>>()?;
        for (i, p) in parameters.iter().enumerate() {
            if parameters[..i].iter().any(|q| q.name == p.name) {
                return Err(field(
                    format!("parameters[{i}].name"),
                    format!("'{}' is used twice", p.name),
                ));
            }
        }
        let metrics = file
            .metrics
            .iter()
            .enumerate()
            .map(|(i, m)| Metric::parse(m, &format!("metrics[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let combos = combinations(&parameters, file.combine)?;
        let runs = combos
            .into_iter()
            .enumerate()
            .map(|(index, picks)| expand(&file.scene, &parameters, &metrics, index, picks))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ValidSweep {
            file,
            parameters,
            metrics,
            runs,
        })
    }

    /// `name=value` of every parameter of run `index`, comma separated (for log lines).
    pub fn describe(&self, index: usize) -> String {
        self.parameters
            .iter()
            .zip(&self.runs[index].values)
            .map(|(p, v)| format!("{}={}", p.name, cell(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A parameter value as a table cell: numbers in Rust's shortest round-trip form, strings as they are,
/// anything else as compact JSON.
pub fn cell(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => match (n.as_i64(), n.as_u64(), n.as_f64()) {
            (Some(i), _, _) => i.to_string(),
            (_, Some(u), _) => u.to_string(),
            (_, _, Some(x)) => x.to_string(),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// The value index of each parameter for every run, in run order.
fn combinations(params: &[Parameter], combine: Combine) -> Result<Vec<Vec<usize>>, SweepError> {
    match combine {
        Combine::Zip => {
            let n = params[0].values.len();
            if let Some((i, p)) = params.iter().enumerate().find(|(_, p)| p.values.len() != n) {
                return Err(field(
                    format!("parameters[{i}] ('{}')", p.name),
                    format!(
                        "has {} values but parameters[0] ('{}') has {n}; zip needs lists of one length",
                        p.values.len(),
                        params[0].name
                    ),
                ));
            }
            if n > MAX_RUNS {
                return Err(field(
                    "parameters[0]",
                    format!("has {n} values, more than the {MAX_RUNS} runs a sweep may have"),
                ));
            }
            Ok((0..n).map(|k| vec![k; params.len()]).collect())
        }
        Combine::Product => {
            let n = params
                .iter()
                .try_fold(1usize, |n, p| n.checked_mul(p.values.len()))
                .filter(|&n| n <= MAX_RUNS);
            if n.is_none() {
                return Err(field(
                    "parameters",
                    format!("the product of the value lists has more than the {MAX_RUNS} runs a sweep may have"),
                ));
            }
            let mut out = vec![vec![]];
            for p in params {
                out = out
                    .into_iter()
                    .flat_map(|pre| {
                        (0..p.values.len()).map(move |k| {
                            let mut v = pre.clone();
                            v.push(k);
                            v
                        })
                    })
                    .collect();
            }
            Ok(out)
        }
    }
}

fn expand(
    base: &Value,
    params: &[Parameter],
    metrics: &[Metric],
    index: usize,
    picks: Vec<usize>,
) -> Result<RunSpec, SweepError> {
    let mut scene = base.clone();
    let values: Vec<Value> = params
        .iter()
        .zip(&picks)
        .map(|(p, &k)| p.values[k].clone())
        .collect();
    for (i, (p, v)) in params.iter().zip(&values).enumerate() {
        for (k, t) in p.targets.iter().enumerate() {
            let slot = scene
                .pointer_mut(&t.pointer)
                .ok_or_else(|| SweepError::Pointer {
                    run: index,
                    parameter: p.name.clone(),
                    field: if p.targets.len() == 1 {
                        format!("parameters[{i}].pointer")
                    } else {
                        format!("parameters[{i}].set[{k}].pointer")
                    },
                    pointer: t.pointer.clone(),
                })?;
            *slot = target_value(t, v);
        }
    }
    let valid = ValidScene::from_json(&scene.to_string()).map_err(|source| {
        let named: Vec<&str> = params
            .iter()
            .filter(|p| {
                p.targets.iter().any(|t| {
                    let tp = pointer_path(&t.pointer);
                    path_within(&source.field, &tp) || path_within(&tp, &source.field)
                })
            })
            .map(|p| p.name.as_str())
            .collect();
        let names: Vec<&str> = if named.is_empty() {
            params.iter().map(|p| p.name.as_str()).collect()
        } else {
            named
        };
        SweepError::Scene {
            run: index,
            parameters: names
                .iter()
                .map(|n| format!("'{n}'"))
                .collect::<Vec<_>>()
                .join(" or "),
            source,
        }
    })?;
    let columns = valid.columns();
    for (i, m) in metrics.iter().enumerate() {
        if let MetricSource::Sensor { column, .. } = &m.source {
            if !columns.contains(column) {
                return Err(SweepError::Metric {
                    run: index,
                    field: format!("metrics[{i}]"),
                    message: format!(
                        "'{}': the scene has no sensor column '{column}' (columns: {})",
                        m.name,
                        columns.join(", ")
                    ),
                });
            }
        }
    }
    let scene_json = canonical(&scene);
    let hash = run_hash(&scene_json);
    Ok(RunSpec {
        index,
        values,
        scene: valid,
        scene_json,
        hash,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pointer_paths_read_like_scene_fields() {
        assert_eq!(pointer_path("/joints/2/axis/0"), "joints[2].axis[0]");
        assert_eq!(pointer_path("/integrator/t_end"), "integrator.t_end");
        assert!(path_within("joints[2].axis[0]", "joints[2].axis"));
        assert!(!path_within("joints[21]", "joints[2]"));
    }

    #[test]
    fn the_hash_ignores_key_order_and_sees_values() {
        let a: Value = serde_json::from_str(r#"{"a": 1, "b": {"x": 2, "y": 3}}"#).unwrap();
        let b: Value = serde_json::from_str(r#"{"b": {"y": 3, "x": 2}, "a": 1}"#).unwrap();
        let c: Value = serde_json::from_str(r#"{"b": {"y": 3, "x": 2}, "a": 1.5}"#).unwrap();
        assert_eq!(run_hash(&a), run_hash(&b));
        assert_ne!(run_hash(&a), run_hash(&c));
        assert_eq!(run_hash(&a).len(), 64);
    }
}
