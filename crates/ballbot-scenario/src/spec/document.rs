//! A scenario as read, before it is resolved: its text, kept with every
//! span, and the overrides set on it by path (`model.params.body_mass`,
//! `initial.q[2]`, `disturbance[0].t`). Each override's value is put into
//! the parsed document in place of the file's, so the one checker that
//! reads files validates it too; an error about it names its path, where an
//! error about the file's own values names their line and column.

use std::borrow::Cow;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ballbot_robot::input::{read_text, short_numbers};
use serde::Deserialize as _;
use toml::de::{DeArray, DeTable, DeValue};
use toml::Spanned;

use super::raw::RawScenario;
use super::Scenario;
use crate::error::{ScenarioError, Source};

/// One step of an override path: a table's key or an array's index.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Step {
    Key(String),
    Index(usize),
}

/// The steps of `path` (`a.b[2].c`), or why it is no path.
fn steps(path: &str) -> Result<Vec<Step>, String> {
    let bad = |why: &str| {
        format!(
            "`{path}` is no scenario path ({why}): expected keys joined by dots, each \
                                   with an optional [index], as in model.params.body_mass or initial.q[2]"
        )
    };
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(bad("a key is empty or has a character other than letters, digits, _ and -"));
        }
        out.push(Step::Key(key.to_owned()));
        while let Some(inner) = rest.strip_prefix('[') {
            let close = inner.find(']').ok_or_else(|| bad("an unclosed ["))?;
            let index = inner[..close].parse().map_err(|_| bad("an index that is no whole number"))?;
            out.push(Step::Index(index));
            rest = &inner[close + 1..];
        }
        if !rest.is_empty() {
            return Err(bad("text after an index"));
        }
    }
    Ok(out)
}

/// `value` as TOML value text, exactly (floats in their shortest form that
/// reads back to the same bits).
fn toml_text(value: &toml::Value) -> Result<String, String> {
    Ok(match value {
        toml::Value::Float(x) => ballbot_robot::toml_text::float(*x),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::String(s) => ballbot_robot::toml_text::string(s),
        toml::Value::Array(items) => {
            let items = items.iter().map(toml_text).collect::<Result<Vec<_>, _>>()?;
            format!("[{}]", items.join(", "))
        }
        toml::Value::Table(t) => {
            let entries = t
                .iter()
                .map(|(k, v)| Ok(format!("{} = {}", ballbot_robot::toml_text::string(k), toml_text(v)?)))
                .collect::<Result<Vec<_>, String>>()?;
            format!("{{ {} }}", entries.join(", "))
        }
        toml::Value::Datetime(_) => return Err("a date is no scenario value".to_owned()),
    })
}

/// `value` with every span in it (its own, its items', its keys') set to `span`.
fn respan<'i>(value: DeValue<'i>, span: &Range<usize>) -> Spanned<DeValue<'i>> {
    let inner = match value {
        DeValue::Array(items) => {
            let mut array = DeArray::new();
            for item in items.iter() {
                array.push(respan(item.get_ref().clone(), span));
            }
            DeValue::Array(array)
        }
        DeValue::Table(table) => {
            let mut out = DeTable::new();
            for (k, v) in table {
                out.insert(Spanned::new(span.clone(), k.into_inner()), respan(v.into_inner(), span));
            }
            DeValue::Table(out)
        }
        other => other,
    };
    Spanned::new(span.clone(), inner)
}

/// Sets `value` at `steps` (`shown` is the path for messages) in `table`,
/// making the tables on the way that the file does not have.
fn put<'i>(
    table: &mut DeTable<'i>,
    steps: &[Step],
    value: Spanned<DeValue<'i>>,
    span: &Range<usize>,
    shown: &str,
) -> Result<(), String> {
    let Some((Step::Key(key), rest)) = steps.split_first() else {
        return Err(format!("{shown}: expected a key first"));
    };
    if rest.is_empty() {
        table.insert(Spanned::new(span.clone(), Cow::Owned(key.clone())), value);
        return Ok(());
    }
    if !table.contains_key(key.as_str()) {
        if let Step::Index(_) = rest[0] {
            return Err(format!(
                "{shown}: the scenario has no `{key}` to set an entry of: set the whole `{key}` instead"
            ));
        }
        table.insert(
            Spanned::new(span.clone(), Cow::Owned(key.clone())),
            Spanned::new(span.clone(), DeValue::Table(DeTable::new())),
        );
    }
    let Some(slot) = table.get_mut(key.as_str()) else {
        return Err(format!("{shown}: `{key}` could not be made"));
    };
    if let Step::Index(_) = rest[0] {
        // An array with an entry overridden: what is wrong with the array as
        // a whole (its size, the design its weights give) names the override.
        let items = std::mem::replace(slot.get_mut(), DeValue::Boolean(false));
        *slot = Spanned::new(span.clone(), items);
    }
    descend(slot.get_mut(), key, rest, value, span, shown)
}

/// [`put`] below the value `at` of key `key`.
fn descend<'i>(
    at: &mut DeValue<'i>,
    key: &str,
    rest: &[Step],
    value: Spanned<DeValue<'i>>,
    span: &Range<usize>,
    shown: &str,
) -> Result<(), String> {
    match (at, &rest[0]) {
        (DeValue::Table(t), Step::Key(_)) => put(t, rest, value, span, shown),
        (DeValue::Array(items), Step::Index(i)) => {
            let len = items.len();
            let Some(item) = items.get_mut(*i) else {
                return Err(format!("{shown}: index {i} is out of range: `{key}` has {len} entries"));
            };
            if rest.len() == 1 {
                *item = value;
                Ok(())
            } else {
                descend(item.get_mut(), key, &rest[1..], value, span, shown)
            }
        }
        (other, Step::Key(next)) => {
            Err(format!("{shown}: `{key}` is {} with no key `{next}`", other.type_str()))
        }
        (other, Step::Index(i)) => {
            Err(format!("{shown}: `{key}` is {}, not an array to index with [{i}]", other.type_str()))
        }
    }
}

/// The value below `value` at `steps`.
fn walk(value: toml::Value, steps: &[Step]) -> Option<toml::Value> {
    let Some((first, rest)) = steps.split_first() else { return Some(value) };
    let inner = match (value, first) {
        (toml::Value::Table(mut t), Step::Key(k)) => t.remove(k)?,
        (toml::Value::Array(mut a), Step::Index(i)) if *i < a.len() => a.swap_remove(*i),
        _ => return None,
    };
    walk(inner, rest)
}

/// One override: a path and the TOML text of its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The path (`model.params.body_mass`).
    pub path: String,
    /// The value as TOML text (`12.0`, `"kugle"`, `[0.0, 0.1]`).
    pub value: String,
}

/// A scenario read but not yet resolved: its text, with every span, and the
/// overrides set on it. [`Spec::resolve`] turns it into a validated
/// [`Scenario`], the run's plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The file name in messages (`scenarios/lqr.toml` for a shipped one).
    pub file: String,
    /// Short name (the file stem).
    pub name: String,
    /// The file's text.
    pub text: String,
    /// The file it was read from, if any: robot paths are relative to its
    /// folder, and a log must not replace it.
    pub origin: Option<PathBuf>,
    overrides: Vec<Override>,
}

impl Spec {
    /// A spec of the scenario `text`, reported as `file` and named `name`;
    /// an error if it is no TOML document.
    pub fn parse(file: &str, name: &str, text: &str) -> Result<Self, ScenarioError> {
        let spec = Self {
            file: file.to_owned(),
            name: name.to_owned(),
            text: text.to_owned(),
            origin: None,
            overrides: vec![],
        };
        spec.document()?;
        Ok(spec)
    }

    /// A spec of the scenario given as a table of values (a Python dict),
    /// named `name`: the same document as a file with those keys.
    pub fn from_table(name: &str, table: &toml::Table) -> Result<Self, ScenarioError> {
        let file = format!("scenario `{name}` (a table)");
        let mut text = String::new();
        for (key, value) in table {
            let value = toml_text(value).map_err(|why| ScenarioError {
                file: file.clone(),
                location: None,
                message: format!("{key}: {why}"),
            })?;
            text.push_str(&format!("{} = {value}\n", ballbot_robot::toml_text::string(key)));
        }
        Self::parse(&file, name, &text)
    }

    /// A spec of the scenario file at `path`; anything but a regular file
    /// (a folder, a FIFO, a device) is refused before it is read.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = read_text(path).map_err(|why| ScenarioError {
            file: file.clone(),
            location: None,
            message: format!("cannot read the scenario: {why}"),
        })?;
        let stem =
            path.file_stem().map_or_else(|| "scenario".to_owned(), |s| s.to_string_lossy().into_owned());
        let mut spec = Self::parse(&file, &stem, &text)?;
        spec.origin = Some(path.to_owned());
        Ok(spec)
    }

    /// Sets the value at `path` (`model.params.body_mass`, `initial.q[2]`,
    /// `controller.q[3]`), replacing the file's or adding it; a later
    /// override of the same path wins. An error if `path` is no path, or
    /// goes through a value that is no table or array or an index out of
    /// range. Whether the value is right for its place is checked when the
    /// spec is resolved, where an error names the path and the rule.
    pub fn set(&mut self, path: &str, value: impl Into<toml::Value>) -> Result<&mut Self, ScenarioError> {
        let text = toml_text(&value.into()).map_err(|why| self.error(format!("{path}: {why}")))?;
        self.set_toml(path, &text)
    }

    /// [`Self::set`] with the value as TOML text (`12`, `"kugle"`, `[0, 0.1]`),
    /// as `--set PATH=VALUE` gives it. Text that is no TOML value is taken
    /// as a string (`--set model.robot=kugle`).
    pub fn set_toml(&mut self, path: &str, value: &str) -> Result<&mut Self, ScenarioError> {
        steps(path).map_err(|why| self.error(why))?;
        let value = match DeValue::parse(value) {
            Ok(_) => value.to_owned(),
            Err(_) => ballbot_robot::toml_text::string(value),
        };
        self.overrides.push(Override { path: path.to_owned(), value });
        if let Err(e) = self.document() {
            self.overrides.pop();
            return Err(e);
        }
        Ok(self)
    }

    /// The spec with every `(path, value)` of `overrides` set, in order.
    pub fn with_overrides<V: Into<toml::Value>>(
        mut self,
        overrides: impl IntoIterator<Item = (impl AsRef<str>, V)>,
    ) -> Result<Self, ScenarioError> {
        for (path, value) in overrides {
            self.set(path.as_ref(), value)?;
        }
        Ok(self)
    }

    /// The value at `path` as the file and its overrides give it (a later
    /// override wins); `None` where neither says (a default applies) or
    /// `path` is no path.
    pub fn value(&self, path: &str) -> Option<toml::Value> {
        let want = steps(path).ok()?;
        for o in self.overrides.iter().rev() {
            let Ok(set) = steps(&o.path) else { continue };
            if want.starts_with(&set) {
                let mut one: toml::Table = toml::from_str(&format!("v = {}", o.value)).ok()?;
                return walk(one.remove("v")?, &want[set.len()..]);
            }
        }
        let table: toml::Table = toml::from_str(&self.text).ok()?;
        walk(toml::Value::Table(table), &want)
    }

    /// The overrides set so far, in order.
    pub fn overrides(&self) -> &[Override] {
        &self.overrides
    }

    /// The paths of the overrides, in order.
    pub(crate) fn override_paths(&self) -> Vec<String> {
        self.overrides.iter().map(|o| o.path.clone()).collect()
    }

    fn error(&self, message: String) -> ScenarioError {
        ScenarioError { file: self.file.clone(), location: None, message }
    }

    /// The scenario as serde reads it: the file's document with the
    /// overrides' values in place, each carrying its override's span.
    pub(super) fn raw(&self, paths: &[String]) -> Result<RawScenario, ScenarioError> {
        let src = Source { name: &self.file, text: &self.text, overrides: paths };
        let doc = self.document_in(&src)?;
        RawScenario::deserialize(toml::de::Deserializer::from(doc))
            .map_err(|e| ScenarioError::at(&src, e.span(), short_numbers(e.message().trim_end())))
    }

    fn document(&self) -> Result<(), ScenarioError> {
        let paths = self.override_paths();
        let src = Source { name: &self.file, text: &self.text, overrides: &paths };
        self.document_in(&src).map(|_| ())
    }

    fn document_in<'s>(&'s self, src: &Source<'_>) -> Result<Spanned<DeTable<'s>>, ScenarioError> {
        // The TOML error's own text repeats the location with a snippet;
        // keep its message and report the location ours.
        let mut doc = DeTable::parse(&self.text).map_err(|e| {
            let mut message = short_numbers(e.message().trim_end());
            // The parser's words name no key: add the one written twice.
            let key = e
                .span()
                .and_then(|s| self.text.get(s))
                .map(|k| k.trim_matches(|c: char| c == '[' || c == ']' || c.is_whitespace()));
            if let (true, Some(key)) = (message == "duplicate key", key) {
                message = format!("duplicate key `{key}`: a table or key may appear once (merge the two)");
            }
            ScenarioError::at(src, e.span(), message)
        })?;
        for (k, o) in self.overrides.iter().enumerate() {
            let span = src.override_span(k);
            let shown = format!("{} = {}", o.path, o.value);
            let value = DeValue::parse(&o.value)
                .map_err(|e| self.error(format!("{shown}: {}", short_numbers(e.message().trim_end()))))?;
            let steps = steps(&o.path).map_err(|why| self.error(why))?;
            put(doc.get_mut(), &steps, respan(value.into_inner(), &span), &span, &o.path)
                .map_err(|why| self.error(why))?;
        }
        Ok(doc)
    }

    /// Resolves the spec: validates it, with its overrides, into the
    /// scenario a run takes.
    pub fn resolve(&self) -> Result<Scenario, ScenarioError> {
        super::check::scenario(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_keys_and_indices() {
        assert_eq!(
            steps("disturbance[0].impulse[2]").unwrap(),
            [Step::Key("disturbance".into()), Step::Index(0), Step::Key("impulse".into()), Step::Index(2)]
        );
        for bad in ["", "a..b", "a[", "a[x]", "a[1]b", ".a", "a b", "a[-1]"] {
            assert!(steps(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn values_become_exact_toml() {
        assert_eq!(toml_text(&toml::Value::from(0.1)).unwrap(), "0.1");
        assert_eq!(toml_text(&toml::Value::from(vec![1.0, 2.5])).unwrap(), "[1.0, 2.5]");
        assert_eq!(toml_text(&toml::Value::from("k\"ugle")).unwrap(), "\"k\\\"ugle\"");
        let x: f64 = 0.1 + 0.2;
        let doc: toml::Table =
            toml::from_str(&format!("v = {}", toml_text(&toml::Value::from(x)).unwrap())).unwrap();
        assert_eq!(doc["v"].as_float().unwrap().to_bits(), x.to_bits());
    }
}
