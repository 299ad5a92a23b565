//! Robots as data: the `robots/NAME.toml` files (format in `robots/README.md`).
//!
//! The files in the repository's `robots/` folder are embedded at build time
//! (`build.rs` lists them, so a new file ships with no code change) and
//! listed by [`shipped`]; [`load`] takes a shipped name or the path of a
//! user's file. A loaded [`Robot`] is validated: its parameters build a
//! model, and every error names the file, the key (file:line:column) and
//! the rule.
//!
//! ```
//! use ballbot_scenario::robot;
//! let kugle = robot::load("kugle", ".".as_ref())?;
//! assert_eq!(kugle.wheels(), 3);
//! let params = kugle.params::<3>()?; // BallbotParams<f64, 3>
//! assert!(kugle.unstable_eigenvalue() > 0.0);
//! # let _ = params;
//! # Ok::<(), ballbot_scenario::robot::RobotError>(())
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::io::Read as _;
use std::ops::Range;
use std::path::Path;

use ballbot_core::control::Linearize;
use ballbot_core::display::Num;
use ballbot_core::generated::ballbot::PARAM_LEN;
use ballbot_core::models::ballbot::{ParamError, MAX_WHEELS, MIN_WHEELS, STATES};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{short_numbers, Location};

include!(concat!(env!("OUT_DIR"), "/robots.rs"));

/// The robot of a scenario that names none: the thesis's four-wheel robot
/// (`BallbotParams::default`).
pub const DEFAULT: &str = "thesis";

/// The parameter that a robot file gives as `[wheels].zenith_deg` (degrees)
/// rather than under `[params]`.
const ZENITH: &str = "contact_zenith";

/// Most QR sweeps of the eigenvalue computation ([`Robot::unstable_eigenvalue`]):
/// a 10 x 10 matrix converges in a few dozen.
const SCHUR_ITERATIONS: usize = 10_000;

/// The largest robot file read (bytes): far above any real one, and a guard
/// against reading a device or a huge file by mistake.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// A robot: its wheel set, its physical parameters and its torque limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Short name (the file stem of a shipped robot).
    pub name: String,
    /// One line about the robot.
    pub description: String,
    /// The publications its numbers come from.
    pub source: String,
    /// The scalar parameters in [`BallbotParams::to_array`] order
    /// (`contact_zenith` in rad).
    pub scalars: [f64; PARAM_LEN],
    /// Wheel azimuths (rad), from +x toward +y in the body's x-y plane.
    pub azimuths: Vec<f64>,
    /// Peak torque per wheel (N m): the default torque limit of scenarios
    /// on this robot.
    pub torque_limit: f64,
}

/// A robot file that cannot be used: unreadable, malformed, or describing
/// no physical robot.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotError {
    /// The file (`robots/NAME.toml` for a shipped robot), or the robot's
    /// name for an error found after loading.
    pub file: String,
    /// Where in the file, when the problem has a place.
    pub location: Option<Location>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some(Location { line, column }) => write!(f, "{}:{line}:{column}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for RobotError {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    name: Spanned<String>,
    description: Spanned<String>,
    source: Spanned<String>,
    wheels: RawWheels,
    params: Spanned<BTreeMap<Spanned<String>, Spanned<f64>>>,
    limits: RawLimits,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWheels {
    azimuths_deg: Spanned<Vec<Spanned<f64>>>,
    zenith_deg: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    torque: Spanned<f64>,
}

/// Every shipped robot (the files of `robots/`), sorted by name.
///
/// # Panics
///
/// If a shipped file is invalid: a defect of the build, which the crate's
/// tests catch.
pub fn shipped() -> Vec<Robot> {
    SHIPPED
        .iter()
        .map(|(stem, text)| parse(&shipped_file(stem), text, Some(stem)).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

/// The names of the shipped robots, sorted.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(stem, _)| *stem).collect()
}

fn shipped_file(stem: &str) -> String {
    format!("robots/{stem}.toml")
}

/// The shipped robot `name_or_path`, else the robot file at that path
/// (relative to `base`, for example the folder of the scenario naming it).
pub fn load(name_or_path: &str, base: &Path) -> Result<Robot, RobotError> {
    if let Some((stem, text)) = SHIPPED.iter().find(|(stem, _)| *stem == name_or_path) {
        return parse(&shipped_file(stem), text, Some(stem));
    }
    let path = base.join(name_or_path);
    let file = path.display().to_string();
    let error = |message: String| RobotError { file: file.clone(), location: None, message };
    let meta = std::fs::metadata(&path).map_err(|e| {
        let looks_like_name = !name_or_path.contains(['/', '\\', '.']);
        if looks_like_name && e.kind() == std::io::ErrorKind::NotFound {
            error(format!(
                "no robot `{name_or_path}`: expected a shipped robot ({}) or the path of a robot file",
                shipped_names().join(", ")
            ))
        } else {
            error(format!("cannot read the robot file: {e}"))
        }
    })?;
    if !meta.is_file() {
        return Err(error("cannot read the robot file: not a regular file".to_owned()));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(&path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| error(format!("cannot read the robot file: {e}")))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(error(format!("the robot file is larger than {MAX_FILE_BYTES} bytes")));
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| error("cannot read the robot file: not UTF-8 text".to_owned()))?;
    parse(&file, &text, None)
}

/// Parses and validates the robot file `text`, reported as `file`; a shipped
/// robot's name must equal its file stem `stem`.
pub fn parse(file: &str, text: &str, stem: Option<&str>) -> Result<Robot, RobotError> {
    let at = |span: Option<Range<usize>>, message: String| RobotError {
        file: file.to_owned(),
        location: span.map(|s| Location::of(text, s.start)),
        message,
    };
    let raw: RawRobot =
        toml::from_str(text).map_err(|e| at(e.span(), short_numbers(e.message().trim_end())))?;
    let name = raw.name.get_ref().trim();
    if name.is_empty() {
        return Err(at(Some(raw.name.span()), "name is empty: expected the robot's short name".to_owned()));
    }
    if let Some(stem) = stem.filter(|s| *s != name) {
        return Err(at(
            Some(raw.name.span()),
            format!("name = \"{name}\": a shipped robot's name must equal its file stem `{stem}`"),
        ));
    }
    for (what, v) in [("description", &raw.description), ("source", &raw.source)] {
        if v.get_ref().trim().is_empty() {
            return Err(at(Some(v.span()), format!("{what} is empty")));
        }
    }
    let azimuths_deg = raw.wheels.azimuths_deg.get_ref();
    if !(MIN_WHEELS..=MAX_WHEELS).contains(&azimuths_deg.len()) {
        return Err(at(
            Some(raw.wheels.azimuths_deg.span()),
            format!(
                "wheels.azimuths_deg lists {} wheels: expected {MIN_WHEELS} to {MAX_WHEELS}",
                azimuths_deg.len()
            ),
        ));
    }
    let zenith = *raw.wheels.zenith_deg.get_ref();
    if !(zenith > 0.0 && zenith < 90.0) {
        return Err(at(
            Some(raw.wheels.zenith_deg.span()),
            format!("wheels.zenith_deg = {}: expected an angle in (0, 90) degrees", Num(zenith)),
        ));
    }
    let params = raw.params.get_ref();
    let names = BallbotParams::<f64>::NAMES;
    for key in params.keys() {
        let k = key.get_ref().as_str();
        if k == ZENITH {
            return Err(at(
                Some(key.span()),
                format!("unknown key `params.{ZENITH}`: the contact zenith is `wheels.zenith_deg` (degrees)"),
            ));
        }
        if !names.contains(&k) {
            let expected: Vec<_> = names.iter().filter(|n| **n != ZENITH).copied().collect();
            return Err(at(
                Some(key.span()),
                format!("unknown key `params.{k}`: expected one of {}", expected.join(", ")),
            ));
        }
    }
    let mut scalars = [0.0; PARAM_LEN];
    for (value, name) in scalars.iter_mut().zip(names) {
        *value = if name == ZENITH {
            zenith.to_radians()
        } else {
            match params.iter().find(|(k, _)| k.get_ref() == name) {
                Some((_, v)) => *v.get_ref(),
                None => {
                    return Err(at(
                        Some(raw.params.span()),
                        format!("missing key `params.{name}`: every parameter is required (SI units)"),
                    ))
                }
            }
        };
    }
    let torque = *raw.limits.torque.get_ref();
    if !(torque.is_finite() && torque > 0.0) {
        return Err(at(
            Some(raw.limits.torque.span()),
            format!("limits.torque = {}: expected a positive torque (N m)", Num(torque)),
        ));
    }
    let robot = Robot {
        name: name.to_owned(),
        description: raw.description.get_ref().trim().to_owned(),
        source: raw.source.get_ref().trim().to_owned(),
        scalars,
        azimuths: azimuths_deg.iter().map(|d| d.get_ref().to_radians()).collect(),
        torque_limit: torque,
    };
    robot.check().map_err(|e| {
        let (span, message) = match (e.field, e.wheel) {
            ("wheel_azimuths", Some(i)) => (
                azimuths_deg.get(i - 1).map(Spanned::span),
                format!("wheels.azimuths_deg: wheel {i} at {} deg {}", Num(e.value.to_degrees()), e.reason),
            ),
            ("wheel_azimuths", None) => (
                Some(raw.wheels.azimuths_deg.span()),
                format!("wheels.azimuths_deg {} (value {})", e.reason, Num(e.value)),
            ),
            (ZENITH, _) => (
                Some(raw.wheels.zenith_deg.span()),
                format!("wheels.zenith_deg = {}: {}", Num(zenith), e.reason),
            ),
            (field, _) => (
                params.iter().find(|(k, _)| k.get_ref() == field).map(|(_, v)| v.span()),
                format!("params.{field} = {}: {}", Num(e.value), e.reason),
            ),
        };
        at(span, message)
    })?;
    Ok(robot)
}

impl Robot {
    /// The number of wheels.
    pub fn wheels(&self) -> usize {
        self.azimuths.len()
    }

    /// The robot's validated parameters for a model of `W` wheels; an error
    /// if `W` is not [`Self::wheels`] or the numbers describe no physical
    /// robot.
    pub fn params<const W: usize>(&self) -> Result<BallbotParams<f64, W>, RobotError> {
        let error = |message: String| RobotError { file: self.name.clone(), location: None, message };
        let azimuths: [f64; W] = self
            .azimuths
            .as_slice()
            .try_into()
            .map_err(|_| error(format!("robot `{}` has {} wheels, not {W}", self.name, self.wheels())))?;
        let p = BallbotParams::from_parts(&self.scalars, azimuths);
        p.validate().map_err(|e| error(e.to_string()))?;
        Ok(p)
    }

    /// Checks that the robot builds a model: valid parameters
    /// ([`BallbotParams::validate`]) whose model is finite at rest; the
    /// error names the parameter (and the wheel).
    pub fn check(&self) -> Result<(), ParamError> {
        with_wheel_count!(self.wheels(), W => {
            let azimuths: [f64; W] = core::array::from_fn(|i| self.azimuths[i]);
            Ballbot::new(BallbotParams::from_parts(&self.scalars, azimuths)).map(|_| ())
        }, else Err(ParamError {
            field: "wheel_azimuths",
            wheel: None,
            value: self.wheels() as f64,
            reason: "must list 3 to 6 wheels",
        }))
    }

    /// The largest real part of the eigenvalues of the 3-D model linearised
    /// at its rest state ([`Ballbot::trim`]: the upright for an equally
    /// spaced wheel set), rad/s: the rate at which the upright robot falls.
    /// NaN if the robot's numbers build no model (possible only after its
    /// fields were changed by hand: [`load`] validates them) or the
    /// eigenvalue iteration does not converge.
    pub fn unstable_eigenvalue(&self) -> f64 {
        with_wheel_count!(self.wheels(), W => {
            match self.params::<W>().ok().and_then(|p| Ballbot::new(p).ok()) {
                Some(model) => {
                    let (a, _) = model.jacobians(&model.trim(0.0).to_array(), &[0.0; W]);
                    let m = nalgebra::SMatrix::<f64, STATES, STATES>::from_fn(|i, j| a[i][j]);
                    // A bounded number of QR sweeps: a matrix that does not
                    // converge (hostile numbers) gives NaN, never a hang.
                    nalgebra::linalg::Schur::try_new(m, f64::EPSILON, SCHUR_ITERATIONS).map_or(f64::NAN, |schur| {
                        schur.complex_eigenvalues().iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max)
                    })
                }
                None => f64::NAN,
            }
        }, else f64::NAN)
    }

    /// The contact zenith `theta_c` (deg).
    pub fn zenith_deg(&self) -> f64 {
        let i = BallbotParams::<f64>::NAMES.iter().position(|n| *n == ZENITH);
        i.map_or(f64::NAN, |i| self.scalars[i].to_degrees())
    }

    /// The wheel azimuths in degrees, rounded to 1e-9 deg (which undoes the
    /// rounding of the conversion to radians: 120, not 119.99999999999999).
    pub fn azimuths_deg(&self) -> Vec<f64> {
        self.azimuths.iter().map(|a| (a.to_degrees() * 1e9).round() / 1e9).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ballbot_core::models::ballbot::DEFAULT_WHEELS;

    const GOOD: &str = r#"
name = "five"
description = "test robot"
source = "made up"
[wheels]
azimuths_deg = [0.0, 72.0, 144.0, 216.0, 288.0]
zenith_deg = 45.0
[params]
ball_radius = 0.12
ball_mass = 2.0
ball_inertia_factor = 0.6
body_mass = 10.0
body_com_height = 0.4
body_inertia_x = 1.0
body_inertia_y = 1.0
body_inertia_z = 0.1
wheel_radius = 0.05
wheel_mass = 0.3
wheel_spin_inertia = 0.003
wheel_transverse_inertia = 0.0005
gravity = 9.81
[limits]
torque = 2.0
"#;

    fn parse_text(text: &str) -> Result<Robot, RobotError> {
        parse("test.toml", text, None)
    }

    /// The error of `text` with `from` replaced by `to`: its location and message.
    fn error_of(from: &str, to: &str) -> RobotError {
        assert!(GOOD.contains(from), "{from:?} is not in the test file");
        parse_text(&GOOD.replacen(from, to, 1)).expect_err(&format!("{from:?} -> {to:?} must be refused"))
    }

    fn line_of(needle: &str) -> usize {
        GOOD.lines().position(|l| l.contains(needle)).unwrap() + 1
    }

    #[test]
    fn thesis_file_is_the_default_parameters() {
        let thesis = load(DEFAULT, Path::new("/nonexistent")).unwrap();
        assert_eq!(thesis.name, "thesis");
        assert_eq!(thesis.params::<DEFAULT_WHEELS>().unwrap(), BallbotParams::<f64>::default());
        assert_eq!(thesis.scalars, BallbotParams::<f64>::default().to_array());
    }

    #[test]
    fn every_shipped_robot_loads_and_is_named_for_its_file() {
        let robots = shipped();
        assert!(robots.len() >= 3, "thesis and two published robots ship");
        let names: Vec<_> = robots.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, shipped_names());
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted, "sorted by name");
        for r in &robots {
            assert_eq!(&load(&r.name, Path::new(".")).unwrap(), r);
            assert!(r.unstable_eigenvalue() > 0.0, "{}: the upright is unstable", r.name);
            assert!(r.torque_limit > 0.0);
        }
    }

    #[test]
    fn a_good_file_loads_with_its_wheel_count() {
        let r = parse_text(GOOD).unwrap();
        assert_eq!(r.wheels(), 5);
        assert_eq!(r.azimuths_deg()[1], 72.0);
        assert_eq!(
            r.scalars[BallbotParams::<f64>::NAMES.iter().position(|n| *n == ZENITH).unwrap()],
            45f64.to_radians()
        );
        assert!(r.params::<5>().is_ok());
        let wrong = r.params::<4>().unwrap_err();
        assert!(wrong.message.contains("has 5 wheels, not 4"), "{wrong}");
    }

    #[test]
    fn missing_key_is_named() {
        let e = error_of("wheel_mass = 0.3\n", "");
        assert!(e.message.contains("missing key `params.wheel_mass`"), "{e}");
        assert_eq!(e.location.unwrap().line, line_of("[params]"), "{e}");
        for (from, key) in [("[limits]\ntorque = 2.0\n", "limits"), ("source = \"made up\"\n", "source")] {
            let e = error_of(from, "");
            assert!(e.message.contains(&format!("missing field `{key}`")), "{e}");
        }
        let e = error_of("zenith_deg = 45.0\n", "");
        assert!(e.message.contains("zenith_deg"), "{e}");
    }

    #[test]
    fn unknown_key_is_named_with_its_place() {
        let e = error_of("gravity = 9.81\n", "gravity = 9.81\nfriction = 0.1\n");
        assert!(e.message.contains("unknown key `params.friction`"), "{e}");
        assert_eq!(e.location, Some(Location { line: line_of("gravity") + 1, column: 1 }), "{e}");
        let e = error_of("gravity = 9.81\n", "gravity = 9.81\ncontact_zenith = 0.7\n");
        assert!(e.message.contains("wheels.zenith_deg"), "{e}");
        let e = error_of("torque = 2.0", "torque = 2.0\ntorque_continuous = 1.0");
        assert!(e.message.contains("torque_continuous"), "{e}");
        let e = error_of("zenith_deg = 45.0", "zenith_deg = 45.0\ncount = 5");
        assert!(e.message.contains("unknown field `count`"), "{e}");
        assert_eq!(e.location.unwrap().line, line_of("zenith_deg") + 1, "{e}");
    }

    #[test]
    fn wrong_type_is_named_with_its_place() {
        let e = error_of("ball_mass = 2.0", "ball_mass = \"heavy\"");
        assert!(e.message.contains("invalid type: string"), "{e}");
        assert_eq!(e.location.unwrap().line, line_of("ball_mass"), "{e}");
        let e = error_of("zenith_deg = 45.0", "zenith_deg = [45.0]");
        assert!(e.message.contains("invalid type"), "{e}");
        let e = error_of("azimuths_deg = [0.0, 72.0,", "azimuths_deg = [0.0, \"72\",");
        assert!(e.message.contains("invalid type"), "{e}");
        // An integer is a number.
        assert!(parse_text(&GOOD.replace("body_mass = 10.0", "body_mass = 10")).is_ok());
    }

    #[test]
    fn wheel_count_outside_three_to_six_is_refused() {
        for (list, n) in
            [("[0.0, 180.0]", 2), ("[0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0]", 7), ("[]", 0)]
        {
            let e = error_of("[0.0, 72.0, 144.0, 216.0, 288.0]", list);
            assert!(e.message.contains(&format!("lists {n} wheels: expected 3 to 6")), "{e}");
            assert_eq!(e.location.unwrap().line, line_of("azimuths_deg"), "{e}");
        }
        for list in ["[0.0, 120.0, 240.0]", "[0.0, 60.0, 120.0, 180.0, 240.0, 300.0]"] {
            assert!(parse_text(&GOOD.replace("[0.0, 72.0, 144.0, 216.0, 288.0]", list)).is_ok(), "{list}");
        }
    }

    #[test]
    fn invalid_wheel_set_names_the_wheel_and_the_rule() {
        let e = error_of("[0.0, 72.0, 144.0, 216.0, 288.0]", "[0.0, 72.0, 144.0, 72.0, 288.0]");
        assert!(e.message.contains("wheel 4 at 72 deg is the azimuth of an earlier wheel"), "{e}");
        let line = line_of("azimuths_deg");
        let column = GOOD.lines().nth(line - 1).unwrap().find("216").unwrap() + 1;
        assert_eq!(e.location, Some(Location { line, column }), "{e}");
        let e = error_of("[0.0, 72.0, 144.0, 216.0, 288.0]", "[0.0, 180.0, 360.0001, 180.0001, 0.0002]");
        assert!(e.message.contains("azimuths_deg must span the plane"), "{e}");
        let e = error_of("[0.0, 72.0, 144.0, 216.0, 288.0]", "[0.0, 72.0, nan, 216.0, 288.0]");
        assert!(e.message.contains("wheel 3 at NaN deg must be finite"), "{e}");
        for z in ["0.0", "90.0", "-5.0", "nan"] {
            let e = error_of("zenith_deg = 45.0", &format!("zenith_deg = {z}"));
            assert!(e.message.contains("expected an angle in (0, 90) degrees"), "{z}: {e}");
        }
    }

    #[test]
    fn invalid_parameters_and_limits_are_named() {
        let e = error_of("ball_mass = 2.0", "ball_mass = -2.0");
        assert!(e.message.contains("params.ball_mass = -2: must be positive"), "{e}");
        assert_eq!(e.location.unwrap().line, line_of("ball_mass"), "{e}");
        let e = error_of("body_inertia_z = 0.1", "body_inertia_z = 2.5");
        assert!(e.message.contains("params.body_inertia_z"), "{e}");
        let e = error_of("gravity = 9.81", "gravity = inf");
        assert!(e.message.contains("params.gravity = inf: must be finite"), "{e}");
        for t in ["0.0", "-1.0", "inf", "nan"] {
            let e = error_of("torque = 2.0", &format!("torque = {t}"));
            assert!(e.message.contains("expected a positive torque (N m)"), "{t}: {e}");
        }
        let e = error_of("name = \"five\"", "name = \"  \"");
        assert!(e.message.contains("name is empty"), "{e}");
    }

    #[test]
    fn shipped_name_must_match_the_file_stem() {
        let e = parse("robots/six.toml", GOOD, Some("six")).unwrap_err();
        assert!(e.message.contains("must equal its file stem `six`"), "{e}");
        assert_eq!(e.to_string(), format!("robots/six.toml:2:8: {}", e.message));
    }

    #[test]
    fn load_reads_paths_relative_to_the_base_and_names_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("five.toml"), GOOD).unwrap();
        assert_eq!(load("five.toml", dir.path()).unwrap().wheels(), 5);
        let e = load("nosuchrobot", dir.path()).unwrap_err();
        assert!(e.message.contains("no robot `nosuchrobot`: expected a shipped robot (kugle"), "{e}");
        let e = load("missing.toml", dir.path()).unwrap_err();
        assert!(e.message.starts_with("cannot read the robot file"), "{e}");
        let e = load(".", dir.path()).unwrap_err();
        assert!(e.message.contains("not a regular file"), "{e}");
        std::fs::write(dir.path().join("big.toml"), vec![b'#'; MAX_FILE_BYTES as usize + 1]).unwrap();
        assert!(load("big.toml", dir.path()).unwrap_err().message.contains("larger than"));
        std::fs::write(dir.path().join("bin.toml"), [0xff, 0xfe]).unwrap();
        assert!(load("bin.toml", dir.path()).unwrap_err().message.contains("not UTF-8"));
    }
}
