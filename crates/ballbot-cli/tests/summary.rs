//! `ballbot run`'s summary: what it prints for each model, as text and JSON.

mod common;
use common::{bin, scenarios};

fn run(scenario: &str, json: bool) -> String {
    let file = scenarios().join(scenario);
    let mut cmd = bin();
    cmd.args(["run", "--no-log"]).arg(file);
    if json {
        cmd.arg("--json");
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{scenario}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn summaries_print_what_applies_to_the_model() {
    // The cart has no body angles: no tilt, nothing to settle. Its summary
    // used to say "settling time not settled (body angles ...)" and
    // "peak tilt 0.00 deg".
    for (name, body_angles) in [
        ("cart-arc.toml", false),
        ("cart-torque-profile.toml", false),
        ("lqr.toml", true),
        ("torque-wheels-1-2.toml", true),
    ] {
        let text = run(name, false);
        assert_eq!(text.contains("settling time"), body_angles, "{name}:\n{text}");
        assert_eq!(text.contains("peak tilt"), body_angles, "{name}:\n{text}");
        assert!(text.contains("peak torque") && text.contains("final position"), "{name}:\n{text}");
        let json: serde_json::Value = serde_json::from_str(&run(name, true)).unwrap();
        assert_eq!(json["peak_tilt_deg"].is_number(), body_angles, "{name}: {json}");
        if !body_angles {
            assert!(json["settling_time"].is_null(), "{name}: {json}");
        }
    }
}
