//! `biped lab parity` on a learned table. Alone in its own test binary:
//! the hardware path runs on the wall clock, and cargo runs test binaries
//! one after the other, so no other test shares the machine with it.

mod common;
use common::*;

use serde_json::Value;
use std::path::Path;

#[test]
fn lab_parity_keeps_a_learned_walk_and_loses_it_on_sensors_that_read_a_lifted_foot_loaded() {
    let dir = scratch("parity");
    // A table of the default learner (`biped train --scenario walk
    // --first-seed 104 --seeds 1`, commit 76a1032), kept as a file: no walk
    // is learned in under a minute. In simulation its third cycle ends at
    // action 36 and its fourth at 48: 44 actions leave a run through the
    // hardware path 8 decisions to spare before it falls a cycle short, as
    // 1 or 2 runs of 30 at 40 actions do on a loaded machine.
    let table = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/default-walk-seed-104.json");
    let out = dir.join("parity");
    let parity = |speeds: &str, extra: &[&str]| {
        let flags = [
            "lab",
            "parity",
            "--q",
            table.to_str().unwrap(),
            "--speeds",
            speeds,
            "--runs",
            "1",
            "--steps",
            "44",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ];
        json(&[&flags[..], extra].concat())
    };
    let report = parity("1,4", &[]);
    let sim = &report["tables"][0]["simulation"];
    let of = |v: &Value, key: &str| v[key].as_f64().unwrap();
    assert!(
        sim["fell"] == false && of(sim, "gait_distance_m") > 0.2,
        "{report}"
    );
    assert_eq!(report["runs_at_parity"], 2, "{report}");
    let trace_length = |walk: &Value| walk["zmp"].as_array().map(Vec::len);
    assert_eq!(
        trace_length(sim),
        Some(45),
        "a reading before each of the 44 actions and after the last"
    );
    for run in report["tables"][0]["runs"].as_array().unwrap() {
        let walked = &run["walked"];
        assert_eq!(trace_length(walked), trace_length(sim), "{run}");
        // The emulated robot's own ground truth agrees, not only the gait's count.
        assert!(
            (of(walked, "distance_m") - of(sim, "distance_m")).abs() < 0.1 * of(sim, "distance_m"),
            "{report}"
        );
    }
    for file in ["parity.json", "parity.md", "parity.png"] {
        assert!(out.join(file).exists(), "{file}");
    }
    // 0.5 N more on each foot sensor is 2 N on a lifted foot, over the
    // tenth of the weight that counts as loaded: no lift ever ends.
    let offset = parity("4", &["--perturb", "fsr_offset_n=0.5"]);
    let run = &offset["tables"][0]["runs"][0]["walked"];
    assert_eq!(offset["runs_at_parity"], 0, "{offset}");
    assert!(
        of(run, "gait_distance_m") < 0.5 * of(sim, "gait_distance_m"),
        "{offset}"
    );
    fails_naming(
        biped(&[
            "lab",
            "parity",
            "--q",
            table.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--speeds",
            "0",
        ]),
        "--speeds 0",
    );
}
