//! Fuzzing the robot reader: mutations of the shipped robot files (the
//! harness of `fuzz_scenarios`, on `robots/*.toml`), each loaded by path
//! and checked as the build checks a file dropped into the embedded
//! `robots/` folder; when it loads, written back and read again (the same
//! robot, bit for bit) and used by a short LQR scenario that is parsed and
//! run. Every case ends in a robot and a run, or in an error naming the
//! file (and `line:column` within it); no panic, no hang. Angles at and
//! around the edges of their ranges are swept apart. A fixed seed and case
//! count; `BALLBOT_FUZZ_SEED` and `BALLBOT_FUZZ_ROBOT_CASES` change them.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS, STATES};
use ballbot_robot::{self as robot, Robot, RobotError};
use ballbot_scenario::{run, RunOptions, Scenario};
use ballbot_testkit::fuzz::check::{message_problem, quiet_panics, HANG_TIMEOUT};
use ballbot_testkit::fuzz::{case_rng, env_number, mutate::Corpus, DEFAULT_SEED};

/// Cases of the test command's run (under ten seconds in a debug build).
const DEFAULT_CASES: u64 = 1000;

/// The shipped robot files as a corpus, with the parameter names to borrow.
fn corpus() -> Corpus {
    let texts = robot::shipped_names()
        .into_iter()
        .map(|name| (format!("robots/{name}.toml"), robot::shipped_text(name).unwrap().to_owned()));
    let mut corpus = Corpus::from_texts(texts);
    let names: toml::Table = ballbot_core::BallbotParams::<f64>::NAMES
        .iter()
        .map(|n| (n.to_string(), toml::Value::Float(1.0)))
        .collect();
    corpus.add(&names);
    corpus
}

/// What a loaded robot must satisfy; `Ok(true)` if its scenario ran.
fn loaded(robot: &Robot, dir: &Path) -> Result<bool, String> {
    if !(MIN_WHEELS..=MAX_WHEELS).contains(&robot.wheels()) {
        return Err(format!("loaded with {} wheels", robot.wheels()));
    }
    robot.check().map_err(|e| format!("loaded but fails its check: {e}"))?;
    if !(robot.torque_limit.is_finite() && robot.torque_limit > 0.0) {
        return Err(format!("torque limit {}", robot.torque_limit));
    }
    let written = robot.to_toml();
    match robot::parse("written.toml", &written, None) {
        Ok(again) if again == *robot && again.to_toml() == written => {}
        Ok(again) => return Err(format!("written and read back as another robot: {again:?}\n{written}")),
        Err(e) => return Err(format!("written as a file that does not read: {e}\n{written}")),
    }
    let ones = |n: usize| vec!["1.0"; n].join(", ");
    let text = format!(
        "description = \"fuzz\"\n[model]\nkind = \"ballbot\"\nrobot = \"case.toml\"\n[initial]\nq = [0.0, 0.0, 0.05, 0.0, 0.0]\n\
         [simulation]\nduration = 0.05\nintegrator = {{ kind = \"rk4\" }}\n[controller]\nkind = \"lqr\"\nstates = \"full\"\n\
         q = [{}]\nr = [{}]\n",
        ones(STATES),
        ones(robot.wheels())
    );
    let file = dir.join("scenario.toml");
    std::fs::write(&file, text).unwrap();
    match Scenario::from_path(&file) {
        // A robot whose LQR design fails is refused by the scenario, cleanly.
        Err(e) if e.file == file.display().to_string() && e.location.is_some() => Ok(false),
        Err(e) => Err(format!("scenario error without its place: {e}")),
        Ok(s) => run(&s, RunOptions::default()).map(|_| true).map_err(|e| format!("run error: {e}")),
    }
}

/// What a refused robot file's error must satisfy.
fn refused(e: &RobotError, file: &Path, text: &[u8]) -> Result<(), String> {
    match message_problem(
        &file.display().to_string(),
        (&e.file, e.location, &e.message),
        &e.to_string(),
        text,
    ) {
        Some(why) => Err(why),
        None => Ok(()),
    }
}

/// The check the build makes of a file in the embedded `robots/` folder
/// (the file stem its name must equal): a robot exactly when loading the
/// file by path gives one of that name, else an error at a place in it.
fn embedded(bytes: &[u8], by_path: Option<&Robot>) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(bytes) else { return Ok(()) };
    let stem = by_path.map_or("case", |r| r.name.as_str());
    let file = format!("robots/{stem}.toml");
    match (robot::parse(&file, text, Some(stem)), by_path) {
        (Ok(r), Some(p)) if r == *p => Ok(()),
        (Ok(r), _) => Err(format!("the build's check reads {r:?}, loading by path {by_path:?}")),
        (Err(e), None) if e.file == file && e.location.is_some_and(|l| l.line >= 1 && l.column >= 1) => {
            Ok(())
        }
        (Err(e), _) => Err(format!("the build's check refuses it as {e}, loading by path {by_path:?}")),
    }
}

/// One case in a worker thread: `Ok(ran)`, or the broken promise.
fn check(bytes: Vec<u8>, dir: PathBuf) -> Result<bool, String> {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(|| {
            let file = dir.join("case.toml");
            std::fs::write(&file, &bytes).unwrap();
            let by_path = robot::load("case.toml", &dir);
            embedded(&bytes, by_path.as_ref().ok())?;
            match by_path {
                Ok(robot) => loaded(&robot, &dir),
                Err(e) => refused(&e, &file, &bytes).map(|()| false),
            }
        });
        let _ = send.send(outcome.unwrap_or_else(|_| Err("panic".to_owned())));
    });
    receive.recv_timeout(HANG_TIMEOUT).unwrap_or_else(|_| Err("hang".to_owned()))
}

#[test]
fn mutated_robot_files_load_or_name_the_problem() {
    let seed = env_number("BALLBOT_FUZZ_SEED", DEFAULT_SEED);
    let cases = env_number("BALLBOT_FUZZ_ROBOT_CASES", DEFAULT_CASES);
    let corpus = corpus();
    let scratch = tempfile::tempdir().unwrap();
    quiet_panics();
    let (mut ran, mut findings) = (0, Vec::new());
    for index in 0..cases {
        let (seed_file, bytes) = corpus.case(&mut case_rng(seed, index));
        let dir = scratch.path().join(index.to_string());
        std::fs::create_dir(&dir).unwrap();
        match check(bytes.clone(), dir) {
            Ok(r) => ran += u64::from(r),
            Err(why) => findings.push(format!(
                "case {index} from {seed_file}: {why}\n--- robot ---\n{}\n---",
                String::from_utf8_lossy(&bytes)
            )),
        }
    }
    drop(std::panic::take_hook());
    println!("fuzz_robots: seed {seed}, {cases} cases, {ran} ran a scenario, {} findings", findings.len());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
    // The mutations must reach the scenario, not only the loader's refusals.
    assert!(ran * 20 >= cases && ran < cases, "mutations too tame or too wild: {ran} of {cases} ran");
}

/// A robot file from the shipped thesis robot with its contact zenith
/// and wheel azimuths (deg) replaced.
fn with_angles(zenith_deg: f64, azimuths_deg: &[f64]) -> String {
    let list: Vec<String> = azimuths_deg.iter().map(|a| format!("{a:?}")).collect();
    robot::shipped_text("thesis")
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("zenith_deg") {
                format!("zenith_deg = {zenith_deg:?}")
            } else if l.starts_with("azimuths_deg") {
                format!("azimuths_deg = [{}]", list.join(", "))
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The doubles at and a few ulps either side of `x`.
fn around(x: f64) -> Vec<f64> {
    let mut out = vec![x];
    let (mut below, mut above) = (x, x);
    for _ in 0..3 {
        below = f64::from_bits(if below > 0.0 { below.to_bits() - 1 } else { below.to_bits() + 1 });
        above = f64::from_bits(if above >= 0.0 { above.to_bits() + 1 } else { above.to_bits() - 1 });
        out.extend([below, above]);
    }
    out
}

#[test]
fn angles_at_the_edges_of_their_ranges_load_or_name_the_problem() {
    let scratch = tempfile::tempdir().unwrap();
    quiet_panics();
    let equal = [0.0, 90.0, 180.0, 270.0];
    let mut cases: Vec<(f64, Vec<f64>)> = Vec::new();
    // The contact zenith about 0, the radian-looking pi/2, 90 and beyond.
    for edge in [0.0, std::f64::consts::FRAC_PI_2, 90.0, 180.0, -0.0, 1e-300, f64::MAX] {
        cases.extend(around(edge).into_iter().map(|z| (z, equal.to_vec())));
    }
    // Two wheels all but at one azimuth, wheels a turn apart, all wheels
    // within 2 pi degrees (radian-looking) and just beyond it.
    for gap in [0.0, 1e-12, 1e-6f64.to_degrees(), 1e-4, 1.0] {
        cases.push((40.0, vec![0.0, 120.0, 120.0 + gap, 240.0]));
    }
    cases.push((40.0, vec![0.0, 90.0, 540.0, 270.0]));
    for edge in around(std::f64::consts::TAU) {
        cases.push((40.0, vec![0.0, edge / 3.0, 2.0 * edge / 3.0, edge]));
        cases.push((40.0, vec![0.0, edge / 3.0, 2.0 * edge / 3.0]));
    }
    let mut findings = Vec::new();
    for (index, (zenith, azimuths)) in cases.iter().enumerate() {
        let bytes = with_angles(*zenith, azimuths).into_bytes();
        let dir = scratch.path().join(index.to_string());
        std::fs::create_dir(&dir).unwrap();
        if let Err(why) = check(bytes, dir) {
            findings.push(format!("zenith {zenith:?}, azimuths {azimuths:?}: {why}"));
        }
    }
    drop(std::panic::take_hook());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
}
