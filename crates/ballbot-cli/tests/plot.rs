//! `ballbot plot`: a plot of every shipped scenario's log, whatever its
//! model, and plain messages for what cannot be plotted.

use std::path::{Path, PathBuf};

mod common;
use common::{bin, scenarios, stderr};

/// The texts of an SVG's `<text>` elements (plotters writes each on a line
/// of its own between the tags).
fn svg_texts(svg: &str) -> Vec<&str> {
    let lines: Vec<&str> = svg.lines().collect();
    lines.windows(2).filter(|w| w[0].starts_with("<text")).map(|w| w[1]).collect()
}

/// The first message of `topic` in the log at `path`.
fn first_message(path: &Path, topic: &str) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    let message = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == topic)
        .unwrap_or_else(|| panic!("{}: no {topic}", path.display()));
    serde_json::from_slice(&message.data).unwrap()
}

/// A tick label that shows zero with a sign: `-0`, `-0.0`, `-0.00`...
fn negative_zero(label: &str) -> bool {
    label.strip_prefix('-').is_some_and(|rest| rest.chars().all(|c| c == '0' || c == '.'))
}

/// Simulated time of each shipped scenario's plotted run, at most (s).
const PLOTTED: f64 = 10.0;

#[test]
fn every_shipped_scenario_logs_a_plot_of_its_models_coordinates_and_torques() {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.iter().any(|f| f.file_stem().unwrap().to_string_lossy().starts_with("cart")));
    // Two at a time: each run is one process on one core.
    let (even, odd): (Vec<_>, Vec<_>) = files.iter().enumerate().partition(|(i, _)| i % 2 == 0);
    std::thread::scope(|scope| {
        for half in [even, odd] {
            let dir = dir.path();
            scope.spawn(move || half.into_iter().for_each(|(_, file)| plots_of(file, dir)));
        }
    });
}

/// Runs the shipped scenario `file` into `dir` and checks its plot.
fn plots_of(file: &Path, dir: &Path) {
    let stem = file.file_stem().unwrap().to_string_lossy();
    let log = dir.join(format!("{stem}.mcap"));
    // What is plotted depends on the channels, not on how long they
    // run: the longer scenarios are cut to their first seconds.
    let text: toml::Table = std::fs::read_to_string(file).unwrap().parse().unwrap();
    let duration = text["simulation"]["duration"].as_float().unwrap();
    let mut run = bin();
    run.arg("run").arg(file).arg("-o").arg(&log);
    if duration > PLOTTED {
        run.arg("--set").arg(format!("simulation.duration={PLOTTED}"));
    }
    let out = run.output().unwrap();
    assert!(matches!(out.status.code(), Some(0 | 1)), "{stem}: {}", stderr(&out));
    let image = dir.join(format!("{stem}.svg"));
    let out = bin().arg("plot").arg(&log).arg("-o").arg(&image).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{stem}: {}", stderr(&out));
    let svg = std::fs::read_to_string(&image).unwrap();
    let texts = svg_texts(&svg);
    // Every coordinate of the model's state, and one torque per wheel.
    let ns = if stem.starts_with("cart") { "/cart" } else { "/ballbot" };
    let state = first_message(&log, &format!("{ns}/state"));
    for name in state["q"].as_object().unwrap().keys() {
        assert!(texts.contains(&name.as_str()), "{stem}: no {name} in the plot");
    }
    let wheels = first_message(&log, &format!("{ns}/control"))["applied"].as_array().unwrap().len();
    for i in 1..=wheels {
        assert!(texts.contains(&format!("tau_{i}").as_str()), "{stem}: no tau_{i}");
    }
    assert!(!texts.contains(&format!("tau_{}", wheels + 1).as_str()), "{stem}: too many torques");
    // A controller that read an estimate: its tilts beside the true ones.
    let estimated = texts.contains(&"psi_x estimated") && texts.contains(&"psi_y estimated");
    let has_estimate = mcap::MessageStream::new(&std::fs::read(&log).unwrap())
        .unwrap()
        .any(|m| m.unwrap().channel.topic == "/ballbot/estimate");
    assert_eq!(estimated, has_estimate, "{stem}: the estimate's panel");
    // A controller that followed a reference: its error, and the path
    // from above over the reference's.
    let tracked =
        ["tracking error", "path from above", "reference", "x (m)"].iter().all(|t| texts.contains(t));
    let has_reference = mcap::MessageStream::new(&std::fs::read(&log).unwrap())
        .unwrap()
        .any(|m| m.unwrap().channel.topic == "/ballbot/reference");
    assert_eq!(tracked, has_reference, "{stem}: the tracking panels");
    let signed: Vec<&&str> = texts.iter().filter(|t| negative_zero(t)).collect();
    assert!(signed.is_empty(), "{stem}: tick labels {signed:?}");
}

/// A log of `scenario` in `dir`.
fn log_of(dir: &Path, scenario: &str) -> PathBuf {
    let log = dir.join("log.mcap");
    let out = bin().arg("run").arg(scenarios().join(scenario)).arg("-o").arg(&log).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    log
}

#[test]
fn a_file_that_is_no_mcap_log_is_named_so() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, "description = \"a scenario, not a log\"\n").unwrap();
    for input in [text, scenarios().join("lqr.toml")] {
        let out = bin().arg("plot").arg(&input).arg("-o").arg(dir.path().join("x.svg")).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&*input.to_string_lossy()) && err.contains("not an MCAP log"), "{err}");
        assert!(!err.contains("magic number"), "{err}");
    }
}

#[test]
fn an_image_into_a_missing_folder_creates_it_as_a_log_path_does() {
    let dir = tempfile::tempdir().unwrap();
    let log = log_of(dir.path(), "cart-arc.toml");
    for name in ["plots/arc.png", "more/plots/arc.svg"] {
        let image = dir.path().join(name);
        let out = bin().arg("plot").arg(&log).arg("-o").arg(&image).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        assert!(std::fs::metadata(&image).unwrap().len() > 0, "{name}");
    }
    // A folder that cannot be made: a plain message, no Rust debug output.
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "").unwrap();
    let out = bin().arg("plot").arg(&log).arg("-o").arg(blocker.join("arc.png")).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("cannot create the folder") && !err.contains("Os {"), "{err}");
    // What must not be replaced is refused as for a log: a folder.
    let out = bin().arg("plot").arg(&log).arg("-o").arg(dir.path().join("plots.svg/")).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    std::fs::create_dir(dir.path().join("folder.svg")).unwrap();
    let out = bin().arg("plot").arg(&log).arg("-o").arg(dir.path().join("folder.svg")).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("a folder"), "{err}");
}

#[test]
fn an_unknown_image_format_is_bad_input_listing_the_known_ones() {
    let dir = tempfile::tempdir().unwrap();
    let log = log_of(dir.path(), "lqr.toml");
    let missing = dir.path().join("missing.mcap");
    for (input, output) in [(&log, "plot.jpg"), (&log, "plot"), (&missing, "plot.pdf")] {
        let out = bin().arg("plot").arg(input).arg("-o").arg(dir.path().join(output)).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{output}: {err}");
        assert!(err.contains(".svg") && err.contains(".png"), "{output}: {err}");
        assert!(!dir.path().join(output).exists());
    }
}
