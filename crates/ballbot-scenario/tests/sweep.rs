//! Sweeps: each case's row is its scenario's run alone, results do not
//! depend on how the cases are chunked, an interrupted sweep resumes to the
//! same file, and bad sweep files are errors at their line and column.

use std::path::{Path, PathBuf};

use ballbot_batch::{Never, Stop};
use ballbot_scenario::sweep::record::Value;
use ballbot_scenario::sweep::results::{keys, Cell};
use ballbot_scenario::sweep::{run_sweep, Results, Sweep, SweepError, SweepOptions};
use ballbot_scenario::{run, RunOptions};

/// A small grid and draw over Kugle's LQR, one simulated second a case.
const SMALL: &str = r#"
description = "a small region of attraction with the body's mass drawn"
base = "robot-kugle-lqr"
seed = 7
record = ["outcome", "fall_time", "settling_time", "peak_tilt", "peak_torque", "final_position_error", "t_end"]

[[grid]]
path = "simulation.duration"
values = [1.0]

[[grid]]
path = "initial.q[2]"
values = { from = -0.3, to = 0.3, steps = 4 }

[[grid]]
path = "initial.q_dot[3]"
values = [-1.0, 1.5]

[[draw]]
path = "model.params.body_mass"
dist = { kind = "normal", mean = 0.0, sd = 0.05, relative = true, min = -0.2, max = 0.2 }
count = 3

[[draw]]
path = "controller.q[2]"
dist = { kind = "uniform", min = 50.0, max = 150.0 }
"#;

fn small() -> Sweep {
    Sweep::parse("small.toml", SMALL, Path::new(".")).unwrap()
}

fn isa() -> ballbot_batch::Isa {
    ballbot_batch::simd::chosen().unwrap()
}

/// Runs `sweep` into `out` in chunks of `chunk`, polling `stop`.
fn sweep_into(sweep: &Sweep, out: &Path, chunk: u64, stop: &mut dyn Stop) -> Result<(), SweepError> {
    let mut progress = |_: u64, _: u64| {};
    let options = SweepOptions { isa: isa(), chunk, progress: &mut progress };
    run_sweep(sweep, Some(out), options, stop).map(|_| ())
}

#[test]
fn every_row_is_its_cases_scenario_run_alone() {
    let sweep = small();
    assert_eq!(sweep.cases(), 4 * 2 * 3);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("small.parquet");
    sweep_into(&sweep, &out, 5, &mut Never).unwrap();
    let results = Results::read(&out).unwrap();
    assert_eq!(results.rows.len() as u64, sweep.cases());
    let paths = sweep.paths();
    for (k, row) in results.rows.iter().enumerate() {
        let case = sweep.case(k as u64);
        assert_eq!(row[results.column("case").unwrap()], Cell::Integer(k as i64));
        assert_eq!(row[results.column("seed").unwrap()], Cell::Integer(case.seed as i64));
        // The scenario by hand: the base with every value set by its path.
        let mut spec = sweep.base.clone();
        for (path, value) in paths.iter().zip(&case.values) {
            assert_eq!(row[results.column(path).unwrap()], Cell::Number(*value), "case {k} {path}");
            spec.set(path, *value).unwrap();
        }
        spec.set("simulation.seed", case.seed as i64).unwrap();
        let summary = run(&spec.resolve().unwrap(), RunOptions::default()).unwrap();
        for q in &sweep.record {
            let cell = &row[results.column(q.name()).unwrap()];
            match q.of(&summary) {
                Value::Text(s) => assert_eq!(cell, &Cell::Text(s), "case {k} {}", q.name()),
                Value::Number(Some(x)) => assert_eq!(cell, &Cell::Number(x), "case {k} {}", q.name()),
                Value::Number(None) => assert_eq!(cell, &Cell::Null, "case {k} {}", q.name()),
            }
        }
    }
    // Draws within their bounds, and not all alike.
    let masses: Vec<f64> = (0..sweep.cases()).map(|k| sweep.case(k).values[3]).collect();
    let base = sweep.draws[0].base;
    assert!(masses.iter().all(|m| (m / base - 1.0).abs() <= 0.2), "{masses:?}");
    assert!(masses.windows(2).any(|w| w[0] != w[1]));
    // Both outcomes occur: the grid reaches past what the LQR catches.
    let outcome = results.column("outcome").unwrap();
    for want in ["completed", "fell"] {
        assert!(results.rows.iter().any(|r| r[outcome] == Cell::Text(want.into())), "no case {want}");
    }
    assert_eq!(results.metadata[keys::SWEEP], SMALL);
    assert!(results.metadata[keys::BASE].contains("[controller]"));
    assert!(results.metadata[keys::VERSION].starts_with("ballbot-scenario "));
}

#[test]
fn chunking_and_format_do_not_change_a_result() {
    let sweep = small();
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = [1, 7, 512]
        .iter()
        .map(|&chunk| {
            let out = dir.path().join(format!("chunk-{chunk}.parquet"));
            sweep_into(&sweep, &out, chunk, &mut Never).unwrap();
            out
        })
        .collect();
    let first = std::fs::read(&files[0]).unwrap();
    for f in &files[1..] {
        assert!(std::fs::read(f).unwrap() == first, "{} differs", f.display());
    }
    let csv = dir.path().join("small.csv");
    sweep_into(&sweep, &csv, 512, &mut Never).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let results = Results::read(&files[0]).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), results.columns.join(","));
    for (line, row) in lines.zip(&results.rows) {
        let cells: Vec<String> = row
            .iter()
            .map(|c| match c {
                Cell::Integer(i) => i.to_string(),
                Cell::Number(x) => x.to_string(),
                Cell::Text(s) => s.clone(),
                Cell::Null => String::new(),
            })
            .collect();
        assert_eq!(line, cells.join(","));
    }
}

/// Says stop once the flag is set.
struct Flag<'a>(&'a std::sync::atomic::AtomicBool);

impl Stop for Flag<'_> {
    fn poll(&mut self, _work: usize) -> bool {
        self.0.load(std::sync::atomic::Ordering::SeqCst)
    }

    fn check_now(&mut self) -> bool {
        self.poll(0)
    }
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_file() {
    let sweep = small();
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.parquet");
    sweep_into(&sweep, &whole, 4, &mut Never).unwrap();
    let out = dir.path().join("resumed.parquet");
    let journal = dir.path().join("resumed.parquet.partial");
    // Stopped in its third chunk: two chunks kept.
    let flag = std::sync::atomic::AtomicBool::new(false);
    let mut progress = |done: u64, _: u64| flag.store(done >= 8, std::sync::atomic::Ordering::SeqCst);
    let options = SweepOptions { isa: isa(), chunk: 4, progress: &mut progress };
    let message = run_sweep(&sweep, Some(&out), options, &mut Flag(&flag)).unwrap_err().to_string();
    assert!(
        message.contains("after 8 of 24 cases") && message.contains("the same command resumes"),
        "{message}"
    );
    assert!(!out.exists(), "no results file before the end");
    let kept = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(kept.lines().count(), 1 + 8, "the header and two chunks");
    // A torn last line, as a process killed mid-write leaves it: its case
    // runs again.
    std::fs::write(&journal, &kept[..kept.len() - 10]).unwrap();
    sweep_into(&sweep, &out, 4, &mut Never).unwrap();
    assert!(std::fs::read(&out).unwrap() == std::fs::read(&whole).unwrap());
    assert!(!journal.exists(), "the journal is removed once the file is whole");
    // A journal of another sweep is not used.
    let other = Sweep::parse("other.toml", &SMALL.replace("seed = 7", "seed = 8"), Path::new(".")).unwrap();
    std::fs::write(&journal, kept).unwrap();
    sweep_into(&other, &out, 512, &mut Never).unwrap();
    let seeds = Results::read(&out).unwrap();
    assert_eq!(seeds.rows[0][1], Cell::Integer(other.case(0).seed as i64));
    assert_ne!(other.case(0).seed, sweep.case(0).seed);
}

#[test]
fn a_whole_number_path_is_swept_in_whole_numbers() {
    // The MPC's horizon and the noise seed take whole numbers: a grid of
    // them reads (each end resolved as one) and its cases run as such.
    let text = "base = \"robot-kugle-mpc\"\n[set]\n\"simulation.duration\" = 0.1\n\
                [[grid]]\npath = \"controller.horizon\"\nvalues = [10, 20]\n\
                [[grid]]\npath = \"simulation.seed\"\nvalues = { from = 3, to = 5, steps = 3 }\n";
    let sweep = Sweep::parse("whole.toml", text, Path::new(".")).unwrap();
    let rows = sweep.run_cases(0..sweep.cases(), isa(), &mut Never).unwrap();
    assert!(rows.iter().all(|r| r.error.is_none()), "{rows:?}");
    assert_eq!(rows.iter().map(|r| r.case.seed).collect::<Vec<_>>(), [3, 4, 5, 3, 4, 5]);
    let spec = sweep.spec(&rows[4].case).unwrap();
    assert_eq!(spec.value("controller.horizon"), Some(toml::Value::Integer(20)));
    assert_eq!(spec.value("simulation.seed"), Some(toml::Value::Integer(4)));
}

/// The error of the sweep `text`.
fn error(text: &str) -> String {
    Sweep::parse("bad.toml", text, Path::new(".")).unwrap_err().to_string()
}

#[test]
fn bad_sweep_files_are_errors_at_their_line_and_column() {
    let head = "base = \"robot-kugle-lqr\"\n";
    let cases = [
        ("[[grid]]\npath = \"initial.z\"\nvalues = [0.1]\n", "bad.toml:3:8: `initial.z`", "unknown field `z`"),
        ("[[grid]]\npath = \"initial.z[2]\"\nvalues = [0.1]\n", "bad.toml:3:8: `initial.z[2]`", "has no `z`"),
        ("[[grid]]\npath = \"model.params.body_mass\"\nvalues = []\n", "bad.toml:4:10:", "values is empty"),
        (
            "[[draw]]\npath = \"model.params.body_mass\"\ndist = { kind = \"normal\", mean = 1.0 }\ncount = 3\n",
            "bad.toml:4:17:",
            "needs its sd",
        ),
        (
            "[[draw]]\npath = \"model.params.body_mass\"\ndist = { kind = \"uniform\", min = 3.0, max = 2.0 }\ncount = 3\n",
            "bad.toml:4:",
            "min = 3 is not below max = 2",
        ),
        (
            "[[grid]]\npath = \"initial.q[2]\"\nvalues = { from = 0, to = 1, steps = 1000000 }\n[[grid]]\npath = \"initial.q[3]\"\nvalues = { from = 0, to = 1, steps = 1000000 }\n",
            "bad.toml:7:10:",
            "1e12 cases",
        ),
        ("", "bad.toml:", "no [[grid]] and no [[draw]]"),
        ("[[grid]]\npath = \"initial.q[2]\"\nvalues = [1e400]\n", "bad.toml:4:", ""),
        ("[[grid]]\npath = \"initial.q[2]\"\nvalues = { from = 0, to = 1, steps = 0 }\n", "bad.toml:4:", "steps = 0"),
        ("[[grid]]\npath = \"initial.q[2]\"\nvalues = [0.1]\n[[grid]]\npath = \"initial.q[2]\"\nvalues = [0.2]\n", "bad.toml:6:8:", "swept twice"),
        ("[[draw]]\npath = \"initial.q[2]\"\ndist = { kind = \"normal\", mean = 0.0, sd = 0.1 }\n", "bad.toml:2:1:", "needs its count"),
        (
            "[[draw]]\npath = \"initial.q[2]\"\ndist = { kind = \"normal\", mean = 0.0, sd = 0.1, min = 5.0, max = 6.0 }\ncount = 2\n",
            "bad.toml:4:8:",
            "keep",
        ),
        ("record = [\"peak_tilts\"]\n[[grid]]\npath = \"initial.q[2]\"\nvalues = [0.1]\n", "bad.toml:2:11:", "did you mean `peak_tilt`?"),
        ("[[grid]]\npath = \"initial.q[2]\"\nvalues = [2.0]\n", "bad.toml:3:8:", "initial.q[2]` = 2"),
        (
            "[[draw]]\npath = \"initial.q[2]\"\ndist = { kind = \"uniform\", min = 0.0, max = 0.1 }\ncount = 1000000000000\n",
            "bad.toml:5:9:",
            "count = 1000000000000",
        ),
        ("seed = -1\n[[grid]]\npath = \"initial.q[2]\"\nvalues = [0.1]\n", "bad.toml:2:8:", "seed = -1"),
        ("[[draw]]\npath = \"model.params.no_such\"\ndist = { kind = \"normal\", mean = 0.0, sd = 0.1, relative = true }\ncount = 2\n", "bad.toml:3:8:", "no number in the base"),
    ];
    for (body, at, says) in cases {
        let text = format!("{head}{body}");
        let e = error(&text);
        assert!(e.starts_with(at) && e.contains(says), "{body}\n  gave: {e}\n  want: {at} ... {says}");
    }
    let e = error("base = \"no-such-scenario\"\n[[grid]]\npath = \"initial.q[2]\"\nvalues = [0.1]\n");
    assert!(e.starts_with("bad.toml:1:8:") && e.contains("no shipped scenario"), "{e}");
}

#[cfg(unix)]
#[test]
fn an_output_that_must_not_be_replaced_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.toml");
    std::fs::write(&file, SMALL).unwrap();
    let sweep = Sweep::from_path(&file).unwrap();
    assert_eq!(sweep.inputs(), [file.as_path()]);
    let folder = dir.path().join("folder.parquet");
    std::fs::create_dir(&folder).unwrap();
    let link = dir.path().join("link.parquet");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    let same = dir.path().join("same.parquet");
    std::fs::hard_link(&file, &same).unwrap();
    for (out, says) in [
        (&folder, "a folder"),
        (&link, "symbolic link"),
        (&same, "an input of this run"),
        (&dir.path().join("results.json"), "unknown results format"),
    ] {
        let mut progress = |_: u64, _: u64| {};
        let options = SweepOptions { isa: isa(), chunk: 512, progress: &mut progress };
        let e = run_sweep(&sweep, Some(out), options, &mut Never).unwrap_err().to_string();
        assert!(e.contains(says), "{}: {e}", out.display());
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), SMALL);
    assert!(!dir.path().join("link.parquet.partial").exists());
}
