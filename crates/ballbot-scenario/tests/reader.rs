//! The typed log reader gives back what the run had, exactly: every logged
//! state and every applied torque to the bit, checked against the run's
//! own final state and against the state-feedback law recomputed from the
//! logged states; and the robot and scenario the log names.

use ballbot_scenario::reader::read_log;
use ballbot_scenario::spec::ControllerSpec;
use ballbot_scenario::{run, shipped, RunOptions};

#[test]
fn a_log_read_back_gives_the_runs_states_and_every_applied_torque_exactly() {
    // The kugle LQR case, every control sample logged, its torque limit
    // low enough that the first samples saturate.
    let mut spec = shipped::find("robot-kugle-lqr".as_ref()).unwrap().spec().unwrap();
    spec.set("output.state_rate", 1000.0).unwrap().set("controller.torque_limit", 1.0).unwrap();
    spec.set("simulation.duration", 2.0).unwrap();
    let plan = spec.resolve().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("kugle.mcap");
    let summary = run(&plan, RunOptions { log: Some(&path), ..Default::default() }).unwrap();
    let log = read_log(&std::fs::read(&path).unwrap()).unwrap();

    assert_eq!(
        (log.name.as_str(), log.model.as_str(), log.robot.as_str()),
        ("robot-kugle-lqr", "ballbot", "kugle")
    );
    assert_eq!(log.scenario, plan.text);
    assert!(log.overrides.contains("controller.torque_limit = 1.0"), "{}", log.overrides);
    for (name, value) in plan.model.parameters() {
        assert_eq!(log.parameters[name].to_bits(), value.to_bits(), "{name}");
    }
    assert_eq!(log.wheel_azimuths_deg, [0.0, 120.0, 240.0]);
    assert_eq!(log.state_names[2], "psi_x");
    assert_eq!(log.state_names.len(), plan.x0.len());

    // Every sample's state and the final one; the final is the run's own.
    assert_eq!(log.states.len(), summary.samples + 1);
    assert_eq!(log.states[0], plan.x0);
    let last = log.states.last().unwrap();
    assert_eq!(
        last.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        summary.final_state.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(*log.times.last().unwrap(), summary.t_end);

    // Every control sample: the command is -K (x - x_ref) of the logged
    // state, in the order the core sums it, and the applied torque that
    // command clipped to the limit; bit for bit.
    let ControllerSpec::Lqr { gain, target } = &plan.controller else { panic!("an LQR") };
    assert_eq!(log.applied.len(), summary.samples);
    let mut saturated = 0;
    for (k, (command, applied)) in log.commands.iter().zip(&log.applied).enumerate() {
        assert_eq!(log.control_times[k], log.times[k]);
        for (i, row) in gain.iter().enumerate() {
            let mut u = 0.0;
            for ((kij, xj), rj) in row.iter().zip(&log.states[k]).zip(target) {
                u -= kij * (xj - rj);
            }
            assert_eq!(command[i].to_bits(), u.to_bits(), "sample {k}, wheel {i}");
            let clipped = u.max(-plan.torque_limit).min(plan.torque_limit);
            assert_eq!(applied[i].to_bits(), clipped.to_bits(), "sample {k}, wheel {i}");
            saturated += usize::from(u.abs() > plan.torque_limit);
        }
    }
    assert!(saturated > 0, "the case saturates, so applied differs from the command");
}

#[test]
fn every_applied_torque_is_logged_whatever_the_state_rate() {
    let spec = shipped::find("lqr".as_ref()).unwrap().spec().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let read = |spec: &ballbot_scenario::Spec, name: &str| {
        let path = dir.path().join(name);
        let summary =
            run(&spec.resolve().unwrap(), RunOptions { log: Some(&path), ..Default::default() }).unwrap();
        (summary, read_log(&std::fs::read(&path).unwrap()).unwrap())
    };
    // The shipped 100 Hz state rate: a tenth of the samples' states, but
    // every sample's torques.
    let mut short = spec.clone();
    short.set("simulation.duration", 1.0).unwrap();
    let (summary, thinned) = read(&short, "thinned.mcap");
    assert_eq!(thinned.schema_version, ballbot_scenario::record::channels::SCHEMA_VERSION);
    assert_eq!(thinned.applied.len(), summary.samples);
    assert_eq!(thinned.states.len(), summary.samples / 10 + 1);
    // "every": every sample's state too, as a rate of the control rate gives.
    let mut every = short.clone();
    every.set("output.state_rate", "every").unwrap();
    let mut at_rate = short.clone();
    at_rate.set("output.state_rate", 1000.0).unwrap();
    let (_, a) = read(&every, "every.mcap");
    let (_, b) = read(&at_rate, "rate.mcap");
    assert_eq!(a.states.len(), summary.samples + 1);
    assert_eq!((a.states, a.applied), (b.states, b.applied));
    // Anything else is refused naming both forms.
    let mut bad = short.clone();
    bad.set("output.state_rate", "often").unwrap();
    let e = bad.resolve().unwrap_err().to_string();
    assert!(e.contains("output.state_rate") && e.contains("\"every\" for every control sample"), "{e}");
}

#[test]
fn what_is_no_log_is_named() {
    assert!(read_log(b"not a log").unwrap_err().contains("not an MCAP log"));
    let mut truncated = Vec::from(mcap::MAGIC);
    truncated.extend_from_slice(&[0x01, 0xff]);
    let e = read_log(&truncated).unwrap_err();
    assert!(e.contains("MCAP log") || e.contains("metadata"), "{e}");
}

#[test]
fn a_cart_log_has_its_own_channels_and_reads_back() {
    let mut spec = shipped::find("cart-arc".as_ref()).unwrap().spec().unwrap();
    spec.set("simulation.duration", 1.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cart.mcap");
    let summary =
        run(&spec.resolve().unwrap(), RunOptions { log: Some(&path), ..Default::default() }).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let topics: std::collections::BTreeSet<String> =
        ballbot_scenario::log::Messages::new(&bytes).map(|m| m.unwrap().channel.topic.clone()).collect();
    assert_eq!(
        topics.into_iter().collect::<Vec<_>>(),
        ["/cart/control", "/cart/events", "/cart/state", "/scene", "/tf"],
        "no /ballbot channel in a cart's log"
    );
    let log = read_log(&bytes).unwrap();
    assert_eq!(log.model, "cart");
    assert_eq!(log.applied.len(), summary.samples);
    assert_eq!(log.states.last().unwrap(), &summary.final_state);
}

/// A log of `control` messages on `/ballbot/control` with the metadata
/// `ballbot run` writes, made by hand.
fn crafted(control: &[serde_json::Value]) -> Vec<u8> {
    use std::collections::BTreeMap;
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::Writer::new(&mut out).unwrap();
        let meta = BTreeMap::from([
            ("name".to_owned(), "crafted".to_owned()),
            ("model".to_owned(), "ballbot".to_owned()),
            ("parameters".to_owned(), "{}".to_owned()),
            ("wheel_azimuths_deg".to_owned(), "[0.0, 120.0, 240.0]".to_owned()),
        ]);
        w.write_metadata(&mcap::records::Metadata { name: "scenario".to_owned(), metadata: meta }).unwrap();
        let schema = w.add_schema("ballbot.Control", "jsonschema", b"{}").unwrap();
        let channel = w.add_channel(schema, "/ballbot/control", "json", &BTreeMap::new()).unwrap();
        for (k, v) in control.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: k as u32,
                log_time: k as u64,
                publish_time: k as u64,
            };
            w.write_to_known_channel(&header, v.to_string().as_bytes()).unwrap();
        }
        w.finish().unwrap();
    }
    out.into_inner()
}

#[test]
fn control_messages_with_a_changing_torque_count_are_a_corrupt_log() {
    let row = |n: usize| serde_json::json!({ "t": 0.0, "command": vec![1.0; n], "applied": vec![1.0; n] });
    let log = read_log(&crafted(&[row(3), row(3)])).unwrap();
    assert_eq!(log.applied, vec![vec![1.0; 3]; 2]);
    for bad in [
        vec![row(3), row(2)],
        vec![row(0)],
        vec![row(3), serde_json::json!({ "t": 0.0, "command": [1.0, 1.0, 1.0], "applied": [1.0] })],
    ] {
        let e = read_log(&crafted(&bad)).unwrap_err();
        assert!(e.contains("corrupt log: a /ballbot/control message has") && e.contains("expected"), "{e}");
    }
}
