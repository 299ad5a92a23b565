//! `ballbot sweep`: a case's row is what `ballbot run BASE --set PATH=VALUE`
//! of that case prints, bit for bit; bad files and outputs exit 2 with the
//! place named; an interrupted sweep exits by its signal and resumes.

mod common;

use common::{bin, stderr, stdout};

use ballbot_scenario::sweep::results::Cell;
use ballbot_scenario::sweep::Results;

const SWEEP: &str = r#"
base = "robot-rezero-pid"
seed = 3
record = ["outcome", "fall_time", "settling_time", "peak_tilt_deg", "peak_torque", "final_position_error", "t_end"]

[[grid]]
path = "simulation.duration"
values = [1.5]

[[grid]]
path = "initial.q[3]"
values = { from = -0.25, to = 0.35, steps = 3 }

[[draw]]
path = "model.params.body_mass"
dist = { kind = "lognormal", mean = 0.0, sd = 0.1, relative = true }
count = 2
"#;

#[test]
fn a_cases_row_is_its_single_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("roa.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let out = dir.path().join("results/roa.parquet");
    let run = bin().arg("sweep").arg(&file).arg("-o").arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(stdout(&run).contains("6 cases"), "{}", stdout(&run));
    let results = Results::read(&out).unwrap();
    assert_eq!(results.rows.len(), 6);
    let col = |name: &str| results.column(name).unwrap();
    for row in &results.rows {
        let mut single = bin();
        single.args(["run", "robot-rezero-pid", "--no-log", "--json"]);
        for path in ["simulation.duration", "initial.q[3]", "model.params.body_mass"] {
            let Cell::Number(v) = row[col(path)] else { panic!("{path}: {:?}", row[col(path)]) };
            single.arg("--set").arg(format!("{path}={v:?}"));
        }
        let Cell::Integer(seed) = row[col("seed")] else { panic!() };
        single.arg("--set").arg(format!("simulation.seed={seed}"));
        let alone = single.output().unwrap();
        let summary: serde_json::Value = serde_json::from_slice(&alone.stdout).unwrap();
        assert_eq!(row[col("outcome")], Cell::Text(summary["outcome"].as_str().unwrap().into()));
        for (column, key) in [
            ("settling_time", "settling_time"),
            ("peak_tilt_deg", "peak_tilt_deg"),
            ("peak_torque", "peak_torque"),
            ("final_position_error", "final_position_error"),
            ("t_end", "t_end"),
        ] {
            let want = summary[key].as_f64().map_or(Cell::Null, Cell::Number);
            assert_eq!(row[col(column)], want, "{column}: {summary}");
        }
        let fell = summary["outcome"] == "fell";
        assert_eq!(row[col("fall_time")] != Cell::Null, fell);
    }
}

#[test]
fn bad_sweeps_and_outputs_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, "base = \"lqr\"\n[[grid]]\npath = \"initial.q[2]\"\nvalues = []\n").unwrap();
    let run = bin().arg("sweep").arg(&file).arg("-o").arg(dir.path().join("r.parquet")).output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("bad.toml:4:10: values is empty"), "{}", stderr(&run));
    std::fs::write(&file, SWEEP).unwrap();
    for out in [file.clone(), dir.path().to_owned()] {
        let run = bin().arg("sweep").arg(&file).arg("-o").arg(&out).output().unwrap();
        assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
        assert!(stderr(&run).contains("refusing to write results"), "{}", stderr(&run));
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), SWEEP);
}

#[cfg(unix)]
#[test]
fn an_interrupted_sweep_exits_by_its_signal_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("long.toml");
    // Long enough to be mid-way when the signal comes.
    std::fs::write(
        &file,
        SWEEP.replace("values = [1.5]", "values = [4.0]").replace("count = 2", "count = 8"),
    )
    .unwrap();
    let out = dir.path().join("long.csv");
    let journal = dir.path().join("long.csv.partial");
    let mut child =
        bin().arg("sweep").arg(&file).arg("-o").arg(&out).arg("--chunk").arg("2").spawn().unwrap();
    // Waits for the first chunk in the journal, then stops the sweep.
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 3 {
        assert!(started.elapsed().as_secs() < 600, "no chunk journalled");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill").arg("-TERM").arg(child.id().to_string()).status().unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143));
    assert!(!out.exists() && journal.exists());
    let kept = std::fs::read_to_string(&journal).unwrap().lines().count() - 1;
    assert!((2..24).contains(&kept), "{kept} cases kept");
    let run = bin().arg("sweep").arg(&file).arg("-o").arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(stdout(&run).contains(&format!("{kept} of them from an earlier run")), "{}", stdout(&run));
    assert!(!journal.exists());
    // The same file as a sweep never interrupted.
    let whole = dir.path().join("whole.csv");
    let run = bin().arg("sweep").arg(&file).arg("-o").arg(&whole).output().unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole).unwrap());
}

/// The texts of an SVG image.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.to_owned()))
        .collect()
}

#[test]
fn results_plot_as_a_success_map_and_histograms() {
    let dir = tempfile::tempdir().unwrap();
    // A region of attraction over two axes, and a Monte Carlo study of
    // draws alone.
    let roa = SWEEP.replace("count = 2", "count = 1")
        + "\n[[grid]]\npath = \"initial.q_dot[3]\"\nvalues = [-1.0, 1.0]\n";
    let mc = "base = \"robot-kugle-lqr\"\n[set]\n\"simulation.duration\" = 1.0\n[[draw]]\npath = \"model.actual.body_mass\"\n\
              dist = { kind = \"uniform\", min = -0.2, max = 0.2, relative = true }\ncount = 6\n";
    for (name, text, map) in [("roa", roa.as_str(), true), ("mc", mc, false)] {
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let results = dir.path().join(format!("{name}.parquet"));
        let run = bin().arg("sweep").arg(&file).arg("-o").arg(&results).output().unwrap();
        assert!(run.status.success(), "{}", stderr(&run));
        let image = dir.path().join(format!("{name}.svg"));
        let plot = bin().arg("plot").arg(&results).arg("-o").arg(&image).output().unwrap();
        assert!(plot.status.success(), "{}", stderr(&plot));
        let texts = svg_texts(&std::fs::read_to_string(&image).unwrap());
        let has = |t: &str| texts.iter().any(|x| x.contains(t));
        assert_eq!(has("region of attraction"), map, "{name}: {texts:?}");
        assert_eq!(has("initial.q[3]"), map, "{name}");
        assert!(has("completed") && has("95 % interval"), "{name}: {texts:?}");
        assert!(has("peak torque (N m)"), "{name}: {texts:?}");
    }
    // A Parquet file of no sweep is bad input.
    let other = dir.path().join("other.parquet");
    std::fs::write(&other, b"PAR1 not really").unwrap();
    let plot = bin().arg("plot").arg(&other).arg("-o").arg(dir.path().join("o.svg")).output().unwrap();
    assert_eq!(plot.status.code(), Some(2), "{}", stderr(&plot));
    assert!(stderr(&plot).contains("not a Parquet file"), "{}", stderr(&plot));
}

#[test]
fn the_ray_engine_without_the_python_package_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let out = dir.path().join("s.parquet");
    let missing = dir.path().join("no-such-python");
    let run = bin()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(&out)
        .args(["--engine", "ray"])
        .env("BALLBOT_PYTHON", &missing)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    assert!(
        stderr(&run).contains("could not be started") && stderr(&run).contains("BALLBOT_PYTHON"),
        "{}",
        stderr(&run)
    );
    // An interpreter without the package (a fresh venv's has none).
    let venv = dir.path().join("venv");
    let made = std::process::Command::new("python3")
        .args(["-m", "venv", "--without-pip"])
        .arg(&venv)
        .status()
        .unwrap();
    assert!(made.success());
    let run = bin()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(&out)
        .args(["--engine", "ray"])
        .env("BALLBOT_PYTHON", venv.join("bin/python"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    assert!(
        stderr(&run).contains("cannot import (ModuleNotFoundError: No module named 'ballbot')"),
        "{}",
        stderr(&run)
    );
    assert!(stderr(&run).contains("pip install 'ballbot[ray]'"), "{}", stderr(&run));
    let run =
        bin().arg("sweep").arg(&file).arg("-o").arg(&out).args(["--address", "ray://x:1"]).output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("needs --engine ray"), "{}", stderr(&run));
    assert!(!out.exists());
}
