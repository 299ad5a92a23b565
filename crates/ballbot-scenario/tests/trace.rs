//! A recorder passed in: the in-memory trace holds every control sample,
//! the same numbers, bit for bit, as the log read back when it records
//! every sample, for a ballbot of any wheel count and the cart.

use ballbot_scenario::reader::read_log;
use ballbot_scenario::{run, shipped, RunOptions, Trace};

#[test]
fn the_trace_holds_what_the_log_holds_at_every_sample() {
    for name in ["robot-kugle-lqr", "push-recovery", "thesis-pid", "cart-arc"] {
        let mut spec = shipped::find(name.as_ref()).unwrap().spec().unwrap();
        spec.set("simulation.duration", 1.0).unwrap().set("output.state_rate", "every").unwrap();
        if name == "push-recovery" {
            // Its push and kick within the second.
            spec.set("disturbance[0].t", 0.2).unwrap().set("disturbance[1].t", 0.6).unwrap();
        }
        let plan = spec.resolve().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut trace = Trace::default();
        let summary =
            run(&plan, RunOptions { log: Some(&path), recorders: vec![&mut trace], ..Default::default() })
                .unwrap();
        let log = read_log(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(trace.applied.len(), summary.samples, "{name}");
        assert_eq!(
            trace.states.len(),
            summary.samples + 1,
            "{name}: every sample's state, then the final one"
        );
        assert_eq!(trace.states.last().unwrap(), &summary.final_state, "{name}");
        let bits = |rows: &[Vec<f64>]| rows.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&trace.states), bits(&log.states), "{name}: states");
        assert_eq!(bits(&trace.commands), bits(&log.commands), "{name}: commands");
        assert_eq!(bits(&trace.applied), bits(&log.applied), "{name}: applied torques");
        assert_eq!(trace.times, log.times, "{name}: times");
        // Without a log, the same trace.
        let mut unlogged = Trace::default();
        run(&plan, RunOptions { recorders: vec![&mut unlogged], ..Default::default() }).unwrap();
        assert_eq!(unlogged, trace, "{name}");
    }
}
