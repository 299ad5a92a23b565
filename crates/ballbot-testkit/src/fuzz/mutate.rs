//! Structured mutations of the shipped scenario files.
//!
//! A case starts from one shipped scenario, usually squeezed in time so
//! that it runs in a fraction of a second, then gets a few mutations: on
//! the TOML tree (numbers set to edge values, arrays grown, shrunk or
//! emptied, tables dropped, duplicated or moved, keys renamed, values of
//! the wrong type, subtrees taken from another scenario) and, less often,
//! on the text (truncations, byte flips, line edits, numbers respelled).
//! Everything is drawn from the caller's RNG, so a seed gives the same
//! cases on every machine.

use ballbot_scenario::shipped::Source;
use rand::seq::IndexedRandom;
use rand::Rng;
use toml::{Table, Value};

/// Longest simulated time a squeezed seed keeps (s).
const SQUEEZED_DURATION: f64 = 0.5;

/// Share of cases whose seed is squeezed in time.
const SQUEEZE_PROBABILITY: f64 = 0.85;

/// Numbers longer than this (characters) are written in exponent form.
const LONGEST_NUMBER: usize = 24;

/// Share of cases that also get a text-level mutation.
const TEXT_PROBABILITY: f64 = 0.15;

/// Numbers a value can be replaced with, as TOML spells them (`nan` and
/// `inf` included).
const EDGE_FLOATS: [f64; 18] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    1e308,
    -1e308,
    f64::MAX,
    5e-324,
    -5e-324,
    1e-320,
    1e-300,
    f64::MIN_POSITIVE,
    1e-9,
    1e9,
    1e15,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// Integers a value can be replaced with.
const EDGE_INTEGERS: [i64; 7] = [0, 1, -1, 2, i64::MAX, i64::MIN, 1 << 53];

/// Number spellings that only exist in the text (the TOML tree cannot hold
/// them, or holds them differently).
const NUMBER_SPELLINGS: [&str; 16] = [
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "+0.0",
    "1_0.0_1",
    "0x7fffffffffffffff",
    "0o777",
    "9223372036854775808",
    "1979-05-27T07:32:00Z",
];

/// Strings a string value can be replaced with, besides those of the seeds:
/// output paths that are empty, a directory, missing, or the scenario itself.
const EDGE_STRINGS: [&str; 8] =
    ["", ".", "somedir/", "missing/dir/log.mcap", "scenario.toml", "x.mcap", "\u{0}", "é⚙ \t\n"];

/// A step into a TOML tree.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

type TomlPath = Vec<Step>;

/// The seeds and what mutations borrow from them.
pub struct Corpus {
    /// `(file name, parsed tree)` of each shipped scenario.
    seeds: Vec<(String, Table)>,
    /// Every key used anywhere in the seeds.
    keys: Vec<String>,
    /// Every string value used anywhere in the seeds.
    strings: Vec<String>,
    /// `(key, value)` of every entry in the seeds, for grafts.
    entries: Vec<(String, Value)>,
}

/// The scenario format's documentation, whose examples hold every key.
const SCENARIO_FORMAT: &str = include_str!("../../../ballbot-scenario/scenarios/README.md");

impl Corpus {
    /// The shipped scenarios, as the scenario crate embeds them, as seeds
    /// (in the order of their file names, `NAME.toml`), and the TOML
    /// examples of the format's documentation (the documented keys the
    /// seeds do not use, their commented-out lines included) as words to
    /// borrow.
    pub fn shipped() -> Self {
        let mut texts: Vec<(String, String)> = ballbot_scenario::shipped::all()
            .into_iter()
            .filter_map(|source| match source {
                Source::Shipped { name, text } => Some((format!("{name}.toml"), text.to_owned())),
                Source::File(_) => None,
            })
            .collect();
        texts.sort();
        let mut corpus = Self::from_texts(texts);
        for block in SCENARIO_FORMAT.split("```toml").skip(1).filter_map(|b| b.split("```").next()) {
            let uncommented =
                block.lines().filter_map(|l| l.strip_prefix("# ")).filter(|l| l.contains(" = "));
            for text in std::iter::once(block).chain(uncommented) {
                // Examples with elisions (`[[...], ...]`) do not parse.
                if let Ok(table) = text.parse::<Table>() {
                    corpus.add(&table);
                }
            }
        }
        corpus
    }

    /// A corpus of `(file name, TOML text)` seeds.
    pub fn from_texts(texts: impl IntoIterator<Item = (String, String)>) -> Self {
        let seeds: Vec<(String, Table)> = texts
            .into_iter()
            .map(|(name, text)| {
                let table = text.parse::<Table>().unwrap_or_else(|e| panic!("{name}: {e}"));
                (name, table)
            })
            .collect();
        assert!(!seeds.is_empty(), "no seed scenarios");
        let mut corpus =
            Self { seeds: Vec::new(), keys: Vec::new(), strings: Vec::new(), entries: Vec::new() };
        for (_, table) in &seeds {
            corpus.add(table);
        }
        corpus.seeds = seeds;
        corpus
    }

    /// Adds the keys, strings and entries of `table` (recursively) to
    /// what mutations borrow.
    pub fn add(&mut self, table: &Table) {
        collect(table, &mut self.keys, &mut self.strings, &mut self.entries);
        self.keys.sort();
        self.keys.dedup();
        self.strings.sort();
        self.strings.dedup();
    }

    /// Names of the seeds, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.seeds.iter().map(|(n, _)| n.as_str())
    }

    /// One mutated scenario file; returns the seed's name and the bytes.
    pub fn case(&self, rng: &mut impl Rng) -> (&str, Vec<u8>) {
        let (name, seed) = self.seeds.choose(rng).expect("seeds");
        let mut tree = seed.clone();
        if rng.random_bool(SQUEEZE_PROBABILITY) {
            squeeze(&mut tree, SQUEEZED_DURATION);
        }
        let text = toml::to_string(&tree).expect("seeds serialize").into_bytes();
        (name, self.mutate(&text, rng))
    }

    /// `text` mutated: a few tree mutations when it is TOML, and less often
    /// (always when it is not TOML) one on the text.
    pub fn mutate(&self, text: &[u8], rng: &mut impl Rng) -> Vec<u8> {
        let tree = std::str::from_utf8(text).ok().and_then(|t| t.parse::<Table>().ok());
        let is_toml = tree.is_some();
        let mut out = match tree {
            Some(mut tree) => {
                let count = 1 + (0..3).take_while(|_| rng.random_bool(0.35)).count();
                for _ in 0..count {
                    self.mutate_tree(&mut tree, rng);
                }
                // A tree the serializer refuses (a table in an inline
                // array, say) leaves the text as it was.
                toml::to_string(&tree).map_or_else(|_| text.to_vec(), |t| compact_numbers(&t).into_bytes())
            }
            None => text.to_vec(),
        };
        if !is_toml || rng.random_bool(TEXT_PROBABILITY) {
            mutate_text(&mut out, rng);
        }
        out
    }

    fn mutate_tree(&self, tree: &mut Table, rng: &mut impl Rng) {
        let mut leaves = Vec::new();
        let mut containers = Vec::new();
        paths(&Value::Table(tree.clone()), &mut Vec::new(), &mut leaves, &mut containers);
        match rng.random_range(0..20) {
            // Numbers get the most attention: they are most of a scenario,
            // and a changed number often still parses, so the run is reached.
            0..=11 => {
                let numeric: Vec<&TomlPath> = leaves
                    .iter()
                    .filter(|p| matches!(get(tree, p), Some(Value::Float(_) | Value::Integer(_))))
                    .collect();
                if let Some(p) = numeric.choose(rng) {
                    if let Some(v) = get_mut(tree, p) {
                        *v = edge_number(v, rng);
                    }
                }
            }
            12 | 13 => {
                let arrays: Vec<&TomlPath> =
                    containers.iter().filter(|p| matches!(get(tree, p), Some(Value::Array(_)))).collect();
                if let Some(p) = arrays.choose(rng) {
                    if let Some(Value::Array(a)) = get_mut(tree, p) {
                        mutate_array(a, rng);
                    }
                }
            }
            14 => {
                let tables: Vec<&TomlPath> =
                    containers.iter().filter(|p| matches!(get(tree, p), Some(Value::Table(_)))).collect();
                if let Some(p) = tables.choose(rng) {
                    let p = (*p).clone();
                    self.mutate_table(tree, &p, &containers, rng);
                }
            }
            15 | 16 => {
                if let Some(p) = leaves.choose(rng) {
                    if let Some(v) = get_mut(tree, p) {
                        *v = self.wrong_value(v, rng);
                    }
                }
            }
            17 => {
                // Rename a key: to another key of the format, or a near miss.
                let keyed: Vec<&TomlPath> = leaves
                    .iter()
                    .chain(&containers)
                    .filter(|p| matches!(p.last(), Some(Step::Key(_))))
                    .collect();
                if let Some(p) = keyed.choose(rng) {
                    let new = if rng.random_bool(0.7) {
                        self.keys.choose(rng).expect("keys").clone()
                    } else {
                        let Some(Step::Key(old)) = p.last() else { unreachable!("filtered on keys") };
                        format!("{old}{}", ["_", "s", " ", "\u{e9}"].choose(rng).expect("suffixes"))
                    };
                    rename(tree, p, new);
                }
            }
            _ => {
                // Graft: put a seed's entry (maybe from another model or
                // controller) into a table of this tree.
                let (key, value) = self.entries.choose(rng).expect("entries");
                let mut value = value.clone();
                if (value.is_float() || value.is_integer()) && rng.random_bool(0.5) {
                    value = edge_number(&value, rng);
                }
                if let Some(t) = table_mut(tree, &pick_table(tree, &containers, rng)) {
                    t.insert(key.clone(), value);
                }
            }
        }
    }

    fn mutate_table(&self, tree: &mut Table, path: &TomlPath, containers: &[TomlPath], rng: &mut impl Rng) {
        let Some(Value::Table(t)) = get_mut(tree, path) else { return };
        let keys: Vec<String> = t.keys().cloned().collect();
        let Some(key) = keys.choose(rng).cloned() else { return };
        match rng.random_range(0..3) {
            0 => {
                t.remove(&key);
            }
            1 => {
                // Duplicate the table where it is an array element (a second
                // disturbance, a second schedule step), else copy one of
                // its entries under a new key.
                if let Some((Step::Index(_), parent)) = path.split_last() {
                    let copy = Value::Table(t.clone());
                    if let Some(Value::Array(a)) = get_mut(tree, parent) {
                        a.push(copy);
                    }
                } else if let Some(v) = t.get(&key).cloned() {
                    t.insert(self.keys.choose(rng).expect("keys").clone(), v);
                }
            }
            _ => {
                // Move the entry to another table.
                let Some(v) = t.remove(&key) else { return };
                if let Some(other) = table_mut(tree, &pick_table(tree, containers, rng)) {
                    other.insert(key, v);
                }
            }
        }
    }

    /// A value of another type than `v` (or an edge string for a string).
    fn wrong_value(&self, v: &Value, rng: &mut impl Rng) -> Value {
        if let Value::String(_) = v {
            if rng.random_bool(0.7) {
                let s = if rng.random_bool(0.5) {
                    EDGE_STRINGS.choose(rng).expect("edge strings").to_string()
                } else {
                    self.strings.choose(rng).expect("strings").clone()
                };
                return Value::String(s);
            }
        }
        match rng.random_range(0..7) {
            0 => Value::String(self.strings.choose(rng).expect("strings").clone()),
            1 => Value::Boolean(rng.random_bool(0.5)),
            2 => Value::Array(vec![]),
            3 => Value::Table(Table::new()),
            4 => Value::Integer(*EDGE_INTEGERS.choose(rng).expect("edge integers")),
            5 => Value::Float(*EDGE_FLOATS.choose(rng).expect("edge floats")),
            _ => Value::Datetime("1979-05-27T07:32:00Z".parse().expect("a TOML datetime")),
        }
    }
}

/// `text` with every number longer than [`LONGEST_NUMBER`] characters (the
/// serializer writes 1e300 with all its digits) in exponent form.
fn compact_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut token = String::new();
    let flush = |token: &mut String, out: &mut String| {
        match token.parse::<f64>() {
            Ok(x) if token.len() > LONGEST_NUMBER => *out += &format!("{x:e}"),
            _ => *out += token,
        }
        token.clear();
    };
    for c in text.chars() {
        if c.is_ascii_digit() || (!token.is_empty() && ".e-+".contains(c)) || (token.is_empty() && c == '-') {
            token.push(c);
        } else {
            flush(&mut token, &mut out);
            out.push(c);
        }
    }
    flush(&mut token, &mut out);
    out
}

/// Gathers keys, strings and entries of `table`, recursively.
fn collect(
    table: &Table,
    keys: &mut Vec<String>,
    strings: &mut Vec<String>,
    entries: &mut Vec<(String, Value)>,
) {
    fn walk(
        v: &Value,
        keys: &mut Vec<String>,
        strings: &mut Vec<String>,
        entries: &mut Vec<(String, Value)>,
    ) {
        match v {
            Value::String(s) => strings.push(s.clone()),
            Value::Array(a) => a.iter().for_each(|x| walk(x, keys, strings, entries)),
            Value::Table(t) => collect(t, keys, strings, entries),
            _ => {}
        }
    }
    for (k, v) in table {
        keys.push(k.clone());
        entries.push((k.clone(), v.clone()));
        walk(v, keys, strings, entries);
    }
}

/// Scales every time in the tree (keys `duration` and `t`) so that the
/// simulation lasts at most `longest` seconds.
fn squeeze(tree: &mut Table, longest: f64) {
    let duration = tree
        .get("simulation")
        .and_then(|s| s.get("duration"))
        .and_then(|d| d.as_float().or(d.as_integer().map(|i| i as f64)));
    let Some(duration) = duration.filter(|d| *d > longest) else { return };
    let factor = longest / duration;
    fn walk(v: &mut Value, factor: f64) {
        match v {
            Value::Table(t) => {
                for (k, x) in t.iter_mut() {
                    let scaled = match x {
                        Value::Float(f) if k == "duration" || k == "t" => Some(*f * factor),
                        Value::Integer(i) if k == "duration" || k == "t" => Some(*i as f64 * factor),
                        _ => None,
                    };
                    match scaled {
                        Some(s) => *x = Value::Float(s),
                        None => walk(x, factor),
                    }
                }
            }
            Value::Array(a) => a.iter_mut().for_each(|x| walk(x, factor)),
            _ => {}
        }
    }
    let mut root = Value::Table(std::mem::take(tree));
    walk(&mut root, factor);
    if let Value::Table(t) = root {
        *tree = t;
    }
}

/// Paths of the leaves and of the containers (arrays, tables) under `v`.
fn paths(v: &Value, at: &mut TomlPath, leaves: &mut Vec<TomlPath>, containers: &mut Vec<TomlPath>) {
    match v {
        Value::Table(t) => {
            if !at.is_empty() {
                containers.push(at.clone());
            }
            for (k, x) in t {
                at.push(Step::Key(k.clone()));
                paths(x, at, leaves, containers);
                at.pop();
            }
        }
        Value::Array(a) => {
            containers.push(at.clone());
            for (i, x) in a.iter().enumerate() {
                at.push(Step::Index(i));
                paths(x, at, leaves, containers);
                at.pop();
            }
        }
        _ => leaves.push(at.clone()),
    }
}

fn get<'a>(tree: &'a Table, path: &[Step]) -> Option<&'a Value> {
    let (first, rest) = path.split_first()?;
    let Step::Key(k) = first else { return None };
    rest.iter().try_fold(tree.get(k)?, |v, s| match (s, v) {
        (Step::Key(k), Value::Table(t)) => t.get(k),
        (Step::Index(i), Value::Array(a)) => a.get(*i),
        _ => None,
    })
}

fn get_mut<'a>(tree: &'a mut Table, path: &[Step]) -> Option<&'a mut Value> {
    let (first, rest) = path.split_first()?;
    let Step::Key(k) = first else { return None };
    rest.iter().try_fold(tree.get_mut(k)?, |v, s| match (s, v) {
        (Step::Key(k), Value::Table(t)) => t.get_mut(k),
        (Step::Index(i), Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

/// The table at `path`; the empty path is the whole tree.
fn table_mut<'a>(tree: &'a mut Table, path: &[Step]) -> Option<&'a mut Table> {
    if path.is_empty() {
        return Some(tree);
    }
    match get_mut(tree, path) {
        Some(Value::Table(t)) => Some(t),
        _ => None,
    }
}

/// The path of a random table of the tree, the root included.
fn pick_table(tree: &Table, containers: &[TomlPath], rng: &mut impl Rng) -> TomlPath {
    let tables: Vec<&TomlPath> =
        containers.iter().filter(|p| matches!(get(tree, p), Some(Value::Table(_)))).collect();
    match tables.choose(rng) {
        Some(p) if rng.random_bool(0.8) => (*p).clone(),
        _ => Vec::new(),
    }
}

/// Moves the entry at `path` (ending in a key) to the key `new`.
fn rename(tree: &mut Table, path: &[Step], new: String) {
    let Some((Step::Key(old), parent)) = path.split_last() else { return };
    if let Some(t) = table_mut(tree, parent) {
        if let Some(v) = t.remove(old) {
            t.insert(new, v);
        }
    }
}

/// `v` replaced by an edge value, a neighbour or a scaled copy.
fn edge_number(v: &Value, rng: &mut impl Rng) -> Value {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        _ => 0.0,
    };
    match rng.random_range(0..6) {
        0 | 1 => Value::Float(*EDGE_FLOATS.choose(rng).expect("edge floats")),
        2 => Value::Integer(*EDGE_INTEGERS.choose(rng).expect("edge integers")),
        3 => Value::Float(match rng.random_range(0..4) {
            0 => x + 1.0,
            1 => x - 1.0,
            2 => -x,
            _ => f64::from_bits(x.to_bits().wrapping_add(1)),
        }),
        4 => Value::Float(x * [10.0, 0.1, 1e3, 1e-3, 1e6, 1e-6, 1e100].choose(rng).expect("scales")),
        // The same number as the other numeric type.
        _ => match v {
            Value::Integer(i) => Value::Float(*i as f64),
            _ => Value::Integer(x as i64),
        },
    }
}

fn mutate_array(a: &mut Vec<Value>, rng: &mut impl Rng) {
    match rng.random_range(0..6) {
        0 => {
            let extra = a.choose(rng).cloned().unwrap_or(Value::Float(0.0));
            a.push(extra);
        }
        1 => {
            a.pop();
        }
        2 => a.clear(),
        3 => {
            let copy = a.clone();
            a.extend(copy);
        }
        4 => a.truncate(1),
        _ => {
            let i = rng.random_range(0..=a.len());
            a.insert(i, Value::Array(vec![Value::Float(0.0)]));
        }
    }
}

/// A text-level mutation: truncation, byte flips, line edits, or a number
/// respelled.
fn mutate_text(text: &mut Vec<u8>, rng: &mut impl Rng) {
    if text.is_empty() {
        return;
    }
    match rng.random_range(0..6) {
        0 => text.truncate(rng.random_range(0..text.len())),
        1 => {
            let i = rng.random_range(0..text.len());
            text[i] ^= 1 << rng.random_range(0..8);
        }
        2 => {
            let i = rng.random_range(0..text.len());
            text[i] = rng.random();
        }
        3 | 4 => {
            let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            let i = rng.random_range(0..lines.len());
            match rng.random_range(0..3) {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    let line = lines[i].clone();
                    lines.insert(i, line);
                }
                _ => {
                    let j = rng.random_range(0..lines.len());
                    lines.swap(i, j);
                }
            }
            *text = lines.join(&b'\n');
        }
        _ => {
            // Respell one number token.
            let starts: Vec<usize> = (0..text.len())
                .filter(|&i| text[i].is_ascii_digit() && (i == 0 || b" =[,".contains(&text[i - 1])))
                .collect();
            if let Some(&start) = starts.choose(rng) {
                let end = (start..text.len())
                    .find(|&i| !(text[i].is_ascii_alphanumeric() || b".+-_".contains(&text[i])))
                    .unwrap_or(text.len());
                let spelling = NUMBER_SPELLINGS.choose(rng).expect("spellings").as_bytes();
                text.splice(start..end, spelling.iter().copied());
            }
        }
    }
}
