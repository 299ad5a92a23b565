//! The robots of the core's tests: every shipped robot file
//! (`robots/*.toml`, the one table of their numbers, which the scenario
//! crate embeds), read here with `toml` so the core's tests need no loader,
//! and the synthetic wheel sets every wheel-count test runs on.

use std::path::Path;

use ballbot_core::generated::ballbot::PARAM_LEN;
use ballbot_core::with_wheel_count;
use ballbot_core::BallbotParams;

/// A shipped robot file's numbers.
pub struct Shipped {
    /// File stem.
    pub name: String,
    /// The scalar parameters in `BallbotParams::to_array` order (SI, rad).
    pub scalars: [f64; PARAM_LEN],
    /// Wheel azimuths (deg).
    pub azimuths_deg: Vec<f64>,
    /// Peak torque per wheel (N m).
    pub torque: f64,
}

impl Shipped {
    /// The robot's numbers on another wheel set (deg).
    pub fn on_wheels<const W: usize>(&self, azimuths_deg: [f64; W]) -> BallbotParams<f64, W> {
        BallbotParams::from_parts(&self.scalars, azimuths_deg.map(f64::to_radians))
    }

    /// Calls `c` with the robot's parameters on its own wheel set, `W` its
    /// wheel count.
    pub fn visit(&self, name: &str, c: &impl RobotCheck) {
        let n = self.azimuths_deg.len();
        with_wheel_count!(n, W => {
            c.check(name, &self.on_wheels::<W>(core::array::from_fn(|i| self.azimuths_deg[i])))
        }, else panic!("{}: {n} wheels", self.name))
    }
}

fn number(table: &toml::Table, key: &str, file: &str) -> f64 {
    match table.get(key) {
        Some(toml::Value::Float(v)) => *v,
        Some(toml::Value::Integer(v)) => *v as f64,
        other => panic!("{file}: `{key}` is {other:?}, expected a number"),
    }
}

/// Every `robots/*.toml`, sorted by name.
pub fn shipped() -> Vec<Shipped> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no robot files in {}", dir.display());
    files
        .iter()
        .map(|path| {
            let file = path.display().to_string();
            let doc: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
            let section = |name: &str| doc[name].as_table().unwrap_or_else(|| panic!("{file}: [{name}]"));
            let (wheels, params) = (section("wheels"), section("params"));
            let scalars = BallbotParams::<f64>::NAMES.map(|key| match key {
                "contact_zenith" => number(wheels, "zenith_deg", &file).to_radians(),
                _ => number(params, key, &file),
            });
            let azimuths_deg = wheels["azimuths_deg"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap())
                .collect();
            Shipped {
                name: path.file_stem().unwrap().to_string_lossy().into_owned(),
                scalars,
                azimuths_deg,
                torque: number(section("limits"), "torque", &file),
            }
        })
        .collect()
}

/// `W` equally spaced wheels, the first at `first` (deg).
pub fn equally_spaced_deg<const W: usize>(first: f64) -> [f64; W] {
    core::array::from_fn(|i| first + i as f64 * 360.0 / W as f64)
}

/// Three wheels whose centroid is off the body axis.
pub const IRREGULAR_THREE_DEG: [f64; 3] = [80.0, 200.0, 325.0];
/// Five wheels whose centroid is off the body axis.
pub const IRREGULAR_FIVE_DEG: [f64; 5] = [10.0, 75.0, 160.0, 220.0, 290.0];

/// A visitor of robots of any wheel count: [`each_robot`] calls it on every
/// robot of the physics tests.
pub trait RobotCheck {
    /// Checks the robot `name` with parameters `p` (panics on failure,
    /// naming it).
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>);
}

/// Turns a visitor's wheel set by a fixed angle before checking.
struct Turned<'a, C>(&'a C, f64);

impl<C: RobotCheck> RobotCheck for Turned<'_, C> {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        self.0.check(name, &p.with_wheel_azimuths(p.wheel_azimuths.map(|b| b + self.1.to_radians())))
    }
}

/// Runs `c` on: every shipped robot, each with its wheel set also turned
/// by an arbitrary angle; the default robot with three and with five
/// equally spaced wheels; and (with the `irregular-wheels` feature) every
/// shipped robot's numbers on irregular sets of three and five wheels.
pub fn each_robot(c: &impl RobotCheck) {
    let robots = shipped();
    for r in &robots {
        r.visit(&r.name, c);
        r.visit(&format!("{} turned 37.9 deg", r.name), &Turned(c, 37.9));
    }
    let default = BallbotParams::<f64>::default();
    c.check("default, 3 equal wheels", &default.with_wheel_azimuths_deg(equally_spaced_deg::<3>(90.0)));
    c.check(
        "default, 5 equal wheels turned",
        &default.with_wheel_azimuths_deg(equally_spaced_deg::<5>(-7.0)),
    );
    #[cfg(feature = "irregular-wheels")]
    for r in &robots {
        c.check(&format!("{}, 3 irregular wheels", r.name), &r.on_wheels(IRREGULAR_THREE_DEG));
        c.check(&format!("{}, 5 irregular wheels", r.name), &r.on_wheels(IRREGULAR_FIVE_DEG));
    }
}
