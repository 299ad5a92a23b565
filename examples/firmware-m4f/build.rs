//! Puts `memory.x` where cortex-m-rt's linker script `link.x` finds it, and
//! turns the robot the firmware is built for into constants.
//!
//! The robot: `BALLBOT_ROBOT` names a shipped robot (`robots/NAME.toml` at
//! the repository root, default `thesis`) or gives the path of a robot file
//! (ending in `.toml`). The file is read with the `toml` crate, checked as
//! the core checks parameters (`Ballbot::new` of the firmware's build: a
//! balanced wheel set, valid values) and written to `$OUT_DIR/robot.rs`:
//! its name, scalars in `BallbotParams::to_array` order, wheel azimuths
//! (rad) and torque limit. The wheel count is the azimuths' length.
//!
//! Without the `lqr` feature it also solves the LQR gain of
//! `src/design.rs` here, in f32 with the core built for the build machine
//! (whose f32 arithmetic gives the device's bits: `scripts/firmware-check`
//! compares the results), and writes it and its doubling count.

use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use ballbot_core::generated::ballbot::PARAM_LEN;
use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS, STATES};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams};
use toml::{Table, Value};

#[path = "src/design.rs"]
mod design;

/// The robot when `BALLBOT_ROBOT` is not set.
const DEFAULT_ROBOT: &str = "thesis";
/// The scalar given in `[wheels]` (in degrees) rather than `[params]`.
const ZENITH: &str = "contact_zenith";

/// A robot read from its file: what the firmware needs.
struct Robot {
    name: String,
    scalars: [f64; PARAM_LEN],
    azimuths: Vec<f64>,
    torque_limit: f64,
}

/// Ends the build with `message`.
fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1)
}

fn table<'a>(file: &str, parent: &'a Table, key: &str) -> &'a Table {
    match parent.get(key) {
        Some(Value::Table(t)) => t,
        Some(_) => fail(&format!("{file}: `{key}` must be a table")),
        None => fail(&format!("{file}: missing table [{key}]")),
    }
}

/// A finite number (TOML float or integer).
fn number(file: &str, key: &str, value: Option<&Value>) -> f64 {
    let v = match value {
        Some(Value::Float(v)) => *v,
        Some(Value::Integer(v)) => *v as f64,
        Some(_) => fail(&format!("{file}: `{key}` must be a number")),
        None => fail(&format!("{file}: missing `{key}`")),
    };
    if !v.is_finite() {
        fail(&format!("{file}: `{key}` = {v} must be finite"));
    }
    v
}

fn string(file: &str, doc: &Table, key: &str) -> String {
    match doc.get(key) {
        Some(Value::String(s)) => s.clone(),
        Some(_) => fail(&format!("{file}: `{key}` must be a string")),
        None => fail(&format!("{file}: missing `{key}`")),
    }
}

/// Refuses a key of `t` outside `known` (a misspelt key would otherwise be
/// ignored).
fn only_keys<'k>(file: &str, section: &str, t: &Table, known: impl Iterator<Item = &'k str> + Clone) {
    if let Some(k) = t.keys().find(|k| !known.clone().any(|n| n == k.as_str())) {
        let list: Vec<&str> = known.collect();
        fail(&format!("{file}: unknown key `{k}` in {section} (known: {})", list.join(", ")));
    }
}

fn read_robot(path: &Path, stem: Option<&str>) -> Robot {
    let file = path.display().to_string();
    let text = fs::read_to_string(path).unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    let doc: Table = text.parse().unwrap_or_else(|e| fail(&format!("{file}: {e}")));
    only_keys(
        &file,
        "the file",
        &doc,
        ["name", "description", "source", "wheels", "params", "limits"].into_iter(),
    );
    let name = string(&file, &doc, "name");
    // Required as in the scenario crate's loader, though the firmware uses neither.
    string(&file, &doc, "description");
    string(&file, &doc, "source");
    if let Some(stem) = stem {
        if name != stem {
            fail(&format!("{file}: `name` = \"{name}\" must equal the file's stem \"{stem}\""));
        }
    }
    let wheels = table(&file, &doc, "wheels");
    only_keys(&file, "[wheels]", wheels, ["azimuths_deg", "zenith_deg"].into_iter());
    let azimuths: Vec<f64> = match wheels.get("azimuths_deg") {
        Some(Value::Array(a)) => a
            .iter()
            .enumerate()
            .map(|(i, v)| number(&file, &format!("wheels.azimuths_deg[{i}]"), Some(v)).to_radians())
            .collect(),
        Some(_) => fail(&format!("{file}: `wheels.azimuths_deg` must be an array of numbers (deg)")),
        None => fail(&format!("{file}: missing `wheels.azimuths_deg`")),
    };
    let zenith = number(&file, "wheels.zenith_deg", wheels.get("zenith_deg")).to_radians();
    let params = table(&file, &doc, "params");
    let names = BallbotParams::<f64>::NAMES;
    only_keys(&file, "[params]", params, names.iter().copied().filter(|n| *n != ZENITH));
    let scalars =
        names
            .map(|n| if n == ZENITH { zenith } else { number(&file, &format!("params.{n}"), params.get(n)) });
    let limits = table(&file, &doc, "limits");
    only_keys(&file, "[limits]", limits, ["torque"].into_iter());
    let torque_limit = number(&file, "limits.torque", limits.get("torque"));
    if torque_limit <= 0.0 {
        fail(&format!("{file}: `limits.torque` = {torque_limit} must be positive (N m)"));
    }
    let robot = Robot { name, scalars, azimuths, torque_limit };
    check(&file, &robot);
    robot
}

/// The robot must build the firmware's model: valid parameters and a
/// balanced wheel set (the firmware's core has no other dynamics).
fn check(file: &str, robot: &Robot) {
    let n = robot.azimuths.len();
    let built = with_wheel_count!(n, W => {
        let azimuths: [f64; W] = core::array::from_fn(|i| robot.azimuths[i]);
        Ballbot::new(BallbotParams::from_parts(&robot.scalars, azimuths)).map(|_| ())
    }, else fail(&format!(
        "{file}: {n} wheels in `wheels.azimuths_deg`; the firmware is built for {MIN_WHEELS} to {MAX_WHEELS}"
    )));
    match built {
        Ok(()) => {}
        // The core's message suggests its `irregular-wheels` feature, which
        // the firmware leaves out to fit the flash.
        Err(e) if e.field == "wheel_azimuths" && e.wheel.is_none() && e.reason.contains("irregular-wheels") => {
            fail(&format!("{file}: the firmware takes equally spaced wheel sets only (its core is built without `irregular-wheels` to fit the flash): {e}"))
        }
        Err(e) => fail(&format!("{file}: {e}")),
    }
}

/// The robot file `BALLBOT_ROBOT` names (see the module docs) and, for a
/// shipped robot, the stem its `name` must equal.
fn robot_file(root: &Path) -> (PathBuf, Option<String>) {
    let choice = env::var("BALLBOT_ROBOT").unwrap_or_else(|_| DEFAULT_ROBOT.to_owned());
    if choice.ends_with(".toml") {
        return (PathBuf::from(choice), None);
    }
    let dir = root.join("robots");
    let path = dir.join(format!("{choice}.toml"));
    let plain =
        !choice.is_empty() && choice.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !plain || !path.is_file() {
        let mut shipped: Vec<String> = fs::read_dir(&dir)
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix(".toml").map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default();
        shipped.sort();
        let shipped = if shipped.is_empty() { "none".to_owned() } else { shipped.join(", ") };
        fail(&format!(
            "BALLBOT_ROBOT = \"{choice}\" is neither a shipped robot (in {}: {shipped}) nor a path ending in .toml",
            dir.display()
        ));
    }
    (path, Some(choice))
}

/// Rust source of the robot's constants. The parameters are functions of
/// `T::lit` literals, one per number, which fold to constants of `T` (a
/// `map(T::lit)` over an f64 array costs the f32 firmware 1.8 KB of flash:
/// the conversions and the parameter checks it then no longer folds).
fn constants(robot: &Robot, path: &Path) -> String {
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    let lits = |v: &[f64]| v.iter().map(|x| format!("T::lit({x:?})")).collect::<Vec<_>>().join(", ");
    let n = robot.azimuths.len();
    let mut s = String::new();
    let _ = writeln!(s, "// Generated by build.rs from {}.", path.display());
    let _ = writeln!(s, "/// Name of the robot the firmware is built for.");
    let _ = writeln!(s, "pub const NAME: &str = {:?};", robot.name);
    let _ = writeln!(s, "/// Its wheel azimuths (rad), one per wheel.");
    let _ = writeln!(s, "pub const AZIMUTHS: [f64; {n}] = [{}];", list(&robot.azimuths));
    let _ = writeln!(s, "/// Its peak wheel torque (N m).");
    let _ = writeln!(s, "pub const TORQUE_LIMIT: f64 = {:?};", robot.torque_limit);
    let _ = writeln!(s, "/// Its scalar parameters in `BallbotParams::to_array` order (SI, rad).");
    let _ =
        writeln!(s, "pub fn scalars<T: Real>() -> [T; {PARAM_LEN}] {{\n    [{}]\n}}", lits(&robot.scalars));
    let _ = writeln!(s, "/// [`AZIMUTHS`] in `T`.");
    let _ = writeln!(s, "pub fn azimuths<T: Real>() -> [T; {n}] {{\n    [{}]\n}}", lits(&robot.azimuths));
    s
}

/// Rust source of the LQR gain of `design::design_gain` for the robot in
/// f32 (each entry printed exactly as an f64 literal, which `T::lit`
/// rounds back to the same f32) and its Riccati doubling count.
fn embedded_gain(file: &str, robot: &Robot) -> String {
    let n = robot.azimuths.len();
    let solved = with_wheel_count!(n, W => {
        let scalars = robot.scalars.map(|v| v as f32);
        let azimuths: [f32; W] = core::array::from_fn(|i| robot.azimuths[i] as f32);
        let model = Ballbot::new(BallbotParams::from_parts(&scalars, azimuths))
            .unwrap_or_else(|e| fail(&format!("{file}: the f32 model: {e}")));
        design::design_gain(&model).map(|(k, doublings)| {
            let rows: Vec<Vec<f32>> = k.iter().map(|row| row.to_vec()).collect();
            (rows, doublings)
        })
    }, else unreachable!("check() accepted {n} wheels"));
    let (rows, doublings) = solved.unwrap_or_else(|e| fail(&format!("{file}: the f32 LQR design: {e}")));
    let rows: Vec<String> = rows
        .iter()
        .map(|row| {
            format!(
                "[{}]",
                row.iter().map(|k| format!("T::lit({:?})", f64::from(*k))).collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    let mut s = String::new();
    let _ = writeln!(s, "/// The LQR gain of `design_gain` (solved in f32 by build.rs).");
    let _ = writeln!(
        s,
        "pub fn gain<T: Real>() -> ballbot_core::linalg::Mat<T, {n}, {STATES}> {{\n    [{}]\n}}",
        rows.join(",\n     ")
    );
    let _ = writeln!(s, "/// Doubling iterations the Riccati solver took for [`gain`].");
    let _ = writeln!(s, "pub const RICCATI_DOUBLINGS: usize = {doublings};");
    s
}

fn main() {
    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copying memory.x into OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");

    let root = manifest.join("../..").canonicalize().expect("the repository root exists");
    println!("cargo:rerun-if-env-changed=BALLBOT_ROBOT");
    // A robot added later changes the list of shipped robots in errors.
    println!("cargo:rerun-if-changed={}", root.join("robots").display());
    let (path, stem) = robot_file(&root);
    println!("cargo:rerun-if-changed={}", path.display());
    let robot = read_robot(&path, stem.as_deref());
    let mut source = constants(&robot, &path);
    if env::var_os("CARGO_FEATURE_LQR").is_none() {
        source += &embedded_gain(&path.display().to_string(), &robot);
    }
    fs::write(out.join("robot.rs"), source).expect("writing robot.rs into OUT_DIR");
}
