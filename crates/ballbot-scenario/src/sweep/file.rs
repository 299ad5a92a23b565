//! The sweep file (`sweeps/NAME.toml`): a base scenario, the axes of a grid
//! over its numbers, the draws of a Monte Carlo study and what to record
//! of each case. Read with every span kept, so that each mistake is an
//! error at its line and column, as a scenario's are.

use std::ops::Range;
use std::path::{Path, PathBuf};

use ballbot_core::display::Num;
use ballbot_robot::input::{read_text, short_numbers};
use serde::Deserialize;
use toml::Spanned;

use super::draw::{Dist, DistKind};
use super::record::Quantity;
use crate::error::{ScenarioError, Source as TextSource};
use crate::shipped::{self, Source};
use crate::spec::{Scenario, Spec};

/// Most cases a sweep may have: a hundred million, a day of 10 s runs on
/// a large cluster; a file asking for more is a mistake.
pub const MAX_CASES: u64 = 100_000_000;

/// Most values one grid axis may have.
pub const MAX_STEPS: u64 = 1_000_000;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    #[serde(default)]
    description: Option<String>,
    base: Spanned<String>,
    /// Overrides of the base every case shares: `"path" = value`.
    #[serde(default)]
    set: Option<Spanned<toml::Table>>,
    #[serde(default)]
    seed: Option<Spanned<i64>>,
    #[serde(default)]
    record: Option<Spanned<Vec<Spanned<String>>>>,
    #[serde(default)]
    grid: Vec<Spanned<RawGrid>>,
    #[serde(default)]
    draw: Vec<Spanned<RawDraw>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    path: Spanned<String>,
    /// A list of numbers, or `{ from, to, steps }`.
    values: Spanned<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDraw {
    path: Spanned<String>,
    dist: Spanned<RawDist>,
    #[serde(default)]
    count: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDist {
    kind: Spanned<DistKind>,
    #[serde(default)]
    mean: Option<Spanned<f64>>,
    #[serde(default)]
    sd: Option<Spanned<f64>>,
    #[serde(default)]
    min: Option<Spanned<f64>>,
    #[serde(default)]
    max: Option<Spanned<f64>>,
    #[serde(default)]
    relative: bool,
}

/// One axis of the grid: a scenario path and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The override path (`initial.q[2]`).
    pub path: String,
    /// Its values, in order.
    pub values: Vec<f64>,
}

/// One drawn quantity: a scenario path and its distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// The override path (`model.params.body_mass`).
    pub path: String,
    /// What is drawn.
    pub dist: Dist,
    /// The base scenario's value at the path, for a relative draw.
    pub base: f64,
}

impl Draw {
    /// The scenario value of the draw `x`: `x` itself, or relative to the
    /// base value.
    pub fn value(&self, x: f64) -> f64 {
        match (self.dist.relative, self.dist.kind) {
            (false, _) => x,
            (true, DistKind::LogNormal) => self.base * x,
            (true, _) => self.base * (1.0 + x),
        }
    }
}

/// A sweep, read and checked: every case it names can be built.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The file name in messages.
    pub file: String,
    /// The file it was read from, if any: a results file must not replace it.
    pub origin: Option<PathBuf>,
    /// The sweep file's text (kept in the results' metadata).
    pub text: String,
    /// One-line description, if given.
    pub description: Option<String>,
    /// The base scenario as `base` names it.
    pub found: Spec,
    /// The base scenario with the sweep's `[set]` (and a filled-in initial
    /// state) on it: what every case's overrides go on.
    pub base: Spec,
    /// The seed every case's draws and noise seed derive from.
    pub seed: u64,
    /// What each case records, in order.
    pub record: Vec<Quantity>,
    /// The grid's axes; the first varies slowest.
    pub axes: Vec<Axis>,
    /// The draws of each grid point.
    pub draws: Vec<Draw>,
    /// Draws per grid point (1 without draws).
    pub count: u64,
    /// Whether each path of [`Self::paths`] takes a whole number.
    pub(crate) whole: Vec<bool>,
}

/// The quantities recorded when a sweep names none.
pub const DEFAULT_RECORD: [Quantity; 6] = [
    Quantity::Outcome,
    Quantity::FallTime,
    Quantity::SettlingTime,
    Quantity::PeakTilt,
    Quantity::PeakTorque,
    Quantity::FinalPositionError,
];

impl Sweep {
    /// The sweep `name_or_path` stands for: the file there if there is
    /// one, else the shipped sweep of that name (`NAME` or `NAME.toml`).
    pub fn load(name_or_path: &Path) -> Result<Self, ScenarioError> {
        if std::fs::symlink_metadata(name_or_path).is_ok() {
            return Self::from_path(name_or_path);
        }
        let given = name_or_path.to_string_lossy();
        let stem = given.strip_suffix(".toml").unwrap_or(&given);
        match SHIPPED_SWEEPS.iter().find(|(name, _)| *name == stem) {
            Some((name, text)) => Self::parse(&format!("sweeps/{name}.toml"), text, Path::new("")),
            None => {
                let names = shipped_names();
                let guess = ballbot_robot::input::did_you_mean(stem, names.iter().copied())
                    .map_or_else(String::new, |g| format!("did you mean `{g}`? "));
                Err(ScenarioError {
                    file: given.into_owned(),
                    location: None,
                    message: format!(
                        "no such file, and no shipped sweep of that name: {guess}expected a sweep file or one of {}",
                        names.join(", ")
                    ),
                })
            }
        }
    }

    /// The sweep file at `path`; its `base` is a shipped scenario's name or
    /// a path relative to the sweep file's folder.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = read_text(path).map_err(|why| ScenarioError {
            file: file.clone(),
            location: None,
            message: format!("cannot read the sweep: {why}"),
        })?;
        let dir = path.parent().map(Path::to_owned).unwrap_or_default();
        let mut sweep = Self::parse(&file, &text, &dir)?;
        sweep.origin = Some(path.to_owned());
        Ok(sweep)
    }

    /// The files the sweep was read from (its own and its base
    /// scenario's): what its results must not replace.
    pub fn inputs(&self) -> Vec<&Path> {
        self.origin.as_deref().into_iter().chain(self.base.origin.as_deref()).collect()
    }

    /// The sweep of `text`, reported as `file`, with a base path taken
    /// relative to `dir`.
    pub fn parse(file: &str, text: &str, dir: &Path) -> Result<Self, ScenarioError> {
        Self::parse_on(file, text, |name| base_spec(name, dir))
    }

    /// The sweep of `text` on the base scenario `found` (as `base` named
    /// it, before the sweep's own overrides): how a sweep is rebuilt where
    /// its files are not, such as on a cluster's workers.
    pub fn with_base(file: &str, text: &str, found: Spec) -> Result<Self, ScenarioError> {
        Self::parse_on(file, text, |_| Ok(found.clone()))
    }

    fn parse_on(
        file: &str,
        text: &str,
        find: impl Fn(&Spanned<String>) -> Result<Spec, String>,
    ) -> Result<Self, ScenarioError> {
        let src = TextSource { name: file, text, overrides: &[] };
        let at = |span: Option<Range<usize>>, message: String| ScenarioError::at(&src, span, message);
        let raw: RawSweep =
            toml::from_str(text).map_err(|e| at(e.span(), short_numbers(e.message().trim_end())))?;
        let found = find(&raw.base).map_err(|e| at(Some(raw.base.span()), e))?;
        let mut base = found.clone();
        if let Some(set) = &raw.set {
            for (path, value) in set.get_ref() {
                let set_error =
                    |e: ScenarioError| at(Some(set.span()), format!("set `{path}`: {}", e.message));
                base.set(path, value.clone()).map_err(set_error)?;
            }
        }
        let resolved = base.resolve().map_err(|e| {
            let span = raw.set.as_ref().map_or(raw.base.span(), Spanned::span);
            at(Some(span), format!("the base scenario: {e}"))
        })?;
        // An entry of an initial state the base leaves at rest: the whole
        // state written out first, so that the entry has an array to be in.
        let swept =
            raw.grid.iter().map(|g| &g.get_ref().path).chain(raw.draw.iter().map(|d| &d.get_ref().path));
        for path in swept {
            let half = resolved.x0.len() / 2;
            for (key, part) in [("initial.q", &resolved.x0[..half]), ("initial.q_dot", &resolved.x0[half..])]
            {
                let entry = path.get_ref().strip_prefix(key).is_some_and(|rest| rest.starts_with('['));
                if entry && base.value(key).is_none() {
                    let whole = toml::Value::Array(part.iter().map(|&v| toml::Value::Float(v)).collect());
                    base.set(key, whole).map_err(|e| at(Some(path.span()), e.message))?;
                }
            }
        }
        let seed = match raw.seed {
            None => 0,
            Some(s) => u64::try_from(*s.get_ref()).map_err(|_| {
                at(Some(s.span()), format!("seed = {}: expected a whole number from 0", s.get_ref()))
            })?,
        };
        let record = match &raw.record {
            None => DEFAULT_RECORD.to_vec(),
            Some(list) => {
                if list.get_ref().is_empty() {
                    return Err(at(
                        Some(list.span()),
                        "record is empty: expected the quantities to keep".into(),
                    ));
                }
                let mut out = Vec::new();
                for name in list.get_ref() {
                    let q = Quantity::parse(name.get_ref()).map_err(|e| at(Some(name.span()), e))?;
                    if out.contains(&q) {
                        return Err(at(Some(name.span()), format!("`{}` is recorded twice", name.get_ref())));
                    }
                    out.push(q);
                }
                out
            }
        };
        let mut paths: Vec<(String, Range<usize>)> = Vec::new();
        let mut axes = Vec::new();
        for grid in &raw.grid {
            let g = grid.get_ref();
            let values =
                grid_values(g.values.get_ref()).map_err(|(span, m)| at(span.or(Some(g.values.span())), m))?;
            axes.push(Axis { path: g.path.get_ref().clone(), values });
            paths.push((g.path.get_ref().clone(), g.path.span()));
        }
        let mut draws = Vec::new();
        let mut count: Option<(u64, Range<usize>)> = None;
        for draw in &raw.draw {
            let d = draw.get_ref();
            let dist = dist(&d.dist).map_err(|(span, m)| at(span.or(Some(d.dist.span())), m))?;
            let n = match (&d.count, &count) {
                (Some(c), _) => match u64::try_from(*c.get_ref()) {
                    Ok(n) if (1..=MAX_CASES).contains(&n) => (n, c.span()),
                    _ => {
                        let message = format!(
                            "count = {}: expected a whole number from 1 to {MAX_CASES:e}",
                            c.get_ref()
                        );
                        return Err(at(Some(c.span()), message));
                    }
                },
                (None, Some(first)) => first.clone(),
                (None, None) => {
                    return Err(at(
                        Some(draw.span()),
                        "the first [[draw]] needs its count (draws per grid point)".into(),
                    ))
                }
            };
            if let Some((first, _)) = &count {
                if *first != n.0 {
                    return Err(at(
                        Some(n.1),
                        format!("count = {}: every [[draw]] is drawn together, so their counts must agree (the first says {first})", n.0),
                    ));
                }
            }
            count = Some(n);
            let path = d.path.get_ref().clone();
            let base = if dist.relative {
                let base = base_value(&base, &resolved, &path).ok_or_else(|| {
                    at(
                        Some(d.path.span()),
                        format!("`{path}` has no number in the base scenario for a relative draw to scale: give it there, or draw it absolute"),
                    )
                })?;
                if !base.is_finite() {
                    return Err(at(
                        Some(d.path.span()),
                        format!(
                            "`{path}` is {} in the base scenario: a relative draw needs a finite number",
                            Num(base)
                        ),
                    ));
                }
                base
            } else {
                f64::NAN
            };
            draws.push(Draw { path, dist, base });
            paths.push((d.path.get_ref().clone(), d.path.span()));
        }
        if axes.is_empty() && draws.is_empty() {
            return Err(at(None, "the sweep has no [[grid]] and no [[draw]]: expected at least one".into()));
        }
        for (k, (path, span)) in paths.iter().enumerate() {
            if let Some((first, _)) = paths[..k].iter().find(|(p, _)| p == path) {
                return Err(at(
                    Some(span.clone()),
                    format!("`{first}` is swept twice: give it one [[grid]] or [[draw]]"),
                ));
            }
        }
        let count = count.map_or(1, |(n, _)| n);
        // Too many cases: an error at the axis that passes the bound.
        let mut cases: u64 = count;
        for (axis, grid) in axes.iter().zip(&raw.grid) {
            match cases.checked_mul(axis.values.len() as u64).filter(|&n| n <= MAX_CASES) {
                Some(n) => cases = n,
                None => {
                    let product: f64 =
                        axes.iter().map(|a| a.values.len() as f64).product::<f64>() * count as f64;
                    return Err(at(
                        Some(grid.get_ref().values.span()),
                        format!(
                            "the sweep has {product:e} cases (grid points x draws), at most {MAX_CASES:e}"
                        ),
                    ));
                }
            }
        }
        let mut sweep = Self {
            file: file.to_owned(),
            origin: None,
            text: text.to_owned(),
            description: raw.description,
            found,
            base,
            seed,
            record,
            axes,
            draws,
            count,
            whole: Vec::new(),
        };
        // Whole numbers go where the base has one (or the seed goes).
        sweep.whole = sweep
            .paths()
            .iter()
            .map(|p| *p == SEED_PATH || matches!(sweep.base.value(p), Some(toml::Value::Integer(_))))
            .collect();
        // Each path must name a number of the scenario: its first case's
        // value there, and each grid axis's ends, must resolve.
        for (k, (path, span)) in paths.iter().enumerate() {
            let probes: Vec<f64> =
                match sweep.axes.get(k) {
                    Some(axis) => vec![axis.values[0], *axis.values.last().unwrap_or(&axis.values[0])],
                    None => vec![sweep.draws[k - sweep.axes.len()]
                        .value(sweep.draws[k - sweep.axes.len()].dist.probe())],
                };
            for value in probes {
                let mut spec = sweep.base.clone();
                let typed = sweep.typed(k, value);
                let set = spec.set(path, typed).map(|_| ()).and_then(|()| spec.resolve().map(|_| ()));
                if let Err(e) = set {
                    return Err(at(Some(span.clone()), format!("`{path}` = {}: {}", Num(value), e.message)));
                }
            }
        }
        Ok(sweep)
    }

    /// Grid points times draws.
    pub fn cases(&self) -> u64 {
        self.axes.iter().map(|a| a.values.len() as u64).product::<u64>() * self.count
    }

    /// The swept paths, grid axes first: the results' value columns.
    pub fn paths(&self) -> Vec<&str> {
        self.axes.iter().map(|a| a.path.as_str()).chain(self.draws.iter().map(|d| d.path.as_str())).collect()
    }

    /// Whether a grid or draw sets the noise seed itself.
    pub(crate) fn sweeps_seed(&self) -> bool {
        self.paths().contains(&SEED_PATH)
    }
}

include!(concat!(env!("OUT_DIR"), "/sweeps.rs"));

/// The names of the shipped sweeps (`sweeps/*.toml`), sorted.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED_SWEEPS.iter().map(|(name, _)| *name).collect()
}

/// The text of the shipped sweep `name`, if one ships.
pub fn shipped_text(name: &str) -> Option<&'static str> {
    SHIPPED_SWEEPS.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

/// The scenario path of the noise seed, which each case sets to its own
/// seed unless the sweep sweeps it.
pub const SEED_PATH: &str = "simulation.seed";

/// The base scenario `base` names: a file relative to `dir` if one is
/// there, else a shipped scenario.
fn base_spec(base: &Spanned<String>, dir: &Path) -> Result<Spec, String> {
    let name = base.get_ref();
    let relative: PathBuf = dir.join(name);
    let source = if !name.is_empty() && std::fs::symlink_metadata(&relative).is_ok() {
        Source::File(relative)
    } else {
        shipped::find(Path::new(name)).map_err(|e| format!("base = {name:?}: {}", e.message))?
    };
    source.spec().map_err(|e| format!("the base scenario: {e}"))
}

/// The number at `path` of the base scenario: its file's, else a model
/// parameter's resolved value (for `model.params.NAME` and
/// `model.actual.NAME` alike: the actual robot's starts as the believed).
fn base_value(spec: &Spec, scenario: &Scenario, path: &str) -> Option<f64> {
    if let Some(v) = spec.value(path) {
        return match v {
            toml::Value::Float(x) => Some(x),
            toml::Value::Integer(i) => Some(i as f64),
            _ => None,
        };
    }
    let name = path.strip_prefix("model.params.").or_else(|| path.strip_prefix("model.actual."))?;
    scenario.model.parameters().into_iter().find(|(n, _)| *n == name).map(|(_, v)| v)
}

type Located = (Option<Range<usize>>, String);

/// A number of a grid's values (an integer is taken as a float).
fn finite(v: &toml::Value, name: &str) -> Result<f64, String> {
    let x = match v {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        other => return Err(format!("{name} is a {}: expected a number", other.type_str())),
    };
    if !x.is_finite() {
        return Err(format!("{name} = {}: expected a finite number", Num(x)));
    }
    Ok(x)
}

fn grid_values(values: &toml::Value) -> Result<Vec<f64>, Located> {
    let here = |m: String| (None, m);
    match values {
        toml::Value::Array(list) => {
            if list.is_empty() {
                return Err(here("values is empty: expected at least one number".into()));
            }
            if list.len() as u64 > MAX_STEPS {
                return Err(here(format!("{} values, at most {MAX_STEPS}", list.len())));
            }
            list.iter().enumerate().map(|(k, v)| finite(v, &format!("values[{k}]")).map_err(here)).collect()
        }
        toml::Value::Table(t) => {
            if let Some(key) = t.keys().find(|k| !["from", "to", "steps"].contains(&k.as_str())) {
                return Err(here(format!("unknown key `{key}` in values: expected from, to and steps")));
            }
            let get = |k: &str| t.get(k).ok_or_else(|| here(format!("values needs `{k}` (from, to, steps)")));
            let from = finite(get("from")?, "from").map_err(here)?;
            let to = finite(get("to")?, "to").map_err(here)?;
            let steps = match get("steps")? {
                toml::Value::Integer(n) => u64::try_from(*n)
                    .ok()
                    .filter(|n| (1..=MAX_STEPS).contains(n))
                    .ok_or_else(|| n.to_string()),
                other => Err(format!("a {}", other.type_str())),
            }
            .map_err(|given| {
                here(format!("steps = {given}: expected a whole number from 1 to {MAX_STEPS}"))
            })?;
            if steps == 1 && from != to {
                return Err(here(format!(
                    "steps = 1 from {} to {}: one step is one value (from = to)",
                    Num(from),
                    Num(to)
                )));
            }
            let n = steps as usize;
            Ok((0..n)
                .map(
                    |k| if k + 1 == n { to } else { from + (to - from) * (k as f64 / (n - 1).max(1) as f64) },
                )
                .collect())
        }
        other => Err(here(format!(
            "values is a {}: expected a list of numbers or {{ from, to, steps }}",
            other.type_str()
        ))),
    }
}

fn dist(raw: &Spanned<RawDist>) -> Result<Dist, Located> {
    let d = raw.get_ref();
    let number = |v: &Option<Spanned<f64>>, name: &str| -> Result<Option<f64>, Located> {
        match v {
            None => Ok(None),
            Some(x) if x.get_ref().is_finite() => Ok(Some(*x.get_ref())),
            Some(x) => {
                Err((Some(x.span()), format!("{name} = {}: expected a finite number", Num(*x.get_ref()))))
            }
        }
    };
    let kind = *d.kind.get_ref();
    let need = |v: Option<f64>, name: &str| {
        v.ok_or_else(|| (Some(d.kind.span()), format!("a {} distribution needs its {name}", kind.name())))
    };
    let (mean, sd, min, max) =
        (number(&d.mean, "mean")?, number(&d.sd, "sd")?, number(&d.min, "min")?, number(&d.max, "max")?);
    let (mean, sd) = match kind {
        DistKind::Uniform => {
            for (given, name) in [(&d.mean, "mean"), (&d.sd, "sd")] {
                if let Some(v) = given {
                    return Err((
                        Some(v.span()),
                        format!("a uniform distribution has no {name}: it is drawn from min to max"),
                    ));
                }
            }
            need(min, "min")?;
            need(max, "max")?;
            (0.0, 0.0)
        }
        DistKind::Normal | DistKind::LogNormal => {
            let sd_value = need(sd, "sd")?;
            if sd_value <= 0.0 {
                let span = d.sd.as_ref().map(Spanned::span);
                return Err((span, format!("sd = {}: expected a positive spread", Num(sd_value))));
            }
            (need(mean, "mean")?, sd_value)
        }
    };
    if let (Some(lo), Some(hi)) = (min, max) {
        if lo >= hi {
            let span = d.min.as_ref().map(Spanned::span);
            return Err((span, format!("min = {} is not below max = {}", Num(lo), Num(hi))));
        }
    }
    let dist = Dist {
        kind,
        mean,
        sd,
        min: min.unwrap_or(f64::NEG_INFINITY),
        max: max.unwrap_or(f64::INFINITY),
        relative: d.relative,
    };
    dist.check_mass().map_err(|m| (Some(raw.span()), m))?;
    Ok(dist)
}
