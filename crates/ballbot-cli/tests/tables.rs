//! What the CLI prints in columns: `list` aligned whatever the names'
//! lengths, `lqr` gains without signed zeros.

use std::process::Output;

mod common;
use common::{bin, scenarios};

fn stdout(out: &Output) -> String {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn list_aligns_descriptions_after_the_longest_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenarios().join("cart-arc.toml")).unwrap();
    let names = ["a", "a-scenario-name-longer-than-any-column-width"];
    for name in names {
        let described = text.replacen("description = \"", &format!("description = \"{name}: "), 1);
        std::fs::write(dir.path().join(format!("{name}.toml")), described).unwrap();
    }
    let out = stdout(&bin().arg("list").arg(dir.path()).output().unwrap());
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), names.len(), "{out}");
    let columns: Vec<usize> = lines
        .iter()
        .map(|line| {
            let name = line.split_whitespace().next().unwrap();
            assert!(names.contains(&name), "{out}");
            line.find(&format!("{name}: ")).unwrap()
        })
        .collect();
    assert!(columns.windows(2).all(|w| w[0] == w[1]), "descriptions at columns {columns:?}:\n{out}");
    assert!(columns[0] > names[1].len(), "{out}");
}

#[test]
fn lqr_gains_print_no_signed_zeros() {
    for states in ["tilt_heading", "tilt-heading", "full"] {
        let out = stdout(&bin().args(["lqr", "--states", states]).output().unwrap());
        let signed: Vec<&str> = out
            .split_whitespace()
            .filter(|w| w.strip_prefix('-').is_some_and(|r| r.chars().all(|c| c == '0' || c == '.')))
            .collect();
        assert!(signed.is_empty(), "{states}: {signed:?} in\n{out}");
        // The gains themselves are still there, signs and all.
        assert!(out.contains(" -0.5000 ") && out.contains(" 0.0000 "), "{states}:\n{out}");
    }
}
