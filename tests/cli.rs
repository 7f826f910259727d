//! The `biped` binary, end to end: output keys and values, and errors.

mod common;
use common::*;

#[test]
fn info_describes_the_papers_robot() {
    let info = json(&["info", "--json"]);
    assert_eq!(info["mujoco_version"], "2.2.2");
    // The engine is the library the loader mapped: Debian's, or one that
    // `cargo xtask engine` built (with its flags).
    let library = info["engine_library"].as_str().unwrap_or_default();
    assert!(library.contains("libmujoco.so"), "{info}");
    match info["engine"].as_str() {
        Some("debian") => assert!(library.starts_with("/usr/lib"), "{info}"),
        Some("native") => assert!(info["engine_flags"].as_str().unwrap().contains("x86-64-v3")),
        other => panic!("engine {other:?}"),
    }
    assert_eq!(info["joints"].as_array().unwrap().len(), 18);
    assert_eq!(info["joints"][0], "r_shoulder_pitch");
    assert_eq!(info["joints"][17], "l_ankle_roll");
    assert_eq!(info["force_sensors"].as_array().unwrap().len(), 8);
    let mass = info["mass_kg"].as_f64().unwrap();
    assert!((1.6..=2.0).contains(&mass), "mass {mass}");
    let height = info["height_m"].as_f64().unwrap();
    assert!((0.36..=0.44).contains(&height), "height {height}");
    assert_eq!(info["foot_length_m"].as_f64(), Some(0.10));
    assert_eq!(info["foot_width_m"].as_f64(), Some(0.06));
    assert!(info["control_interval_s"].as_f64().unwrap() > info["timestep_s"].as_f64().unwrap());
}

#[test]
fn stand_holds_on_the_plain_and_on_a_slope() {
    for terrain in ["plain", "slope:3"] {
        let stand = json(&["stand", "--seconds", "5", "--terrain", terrain, "--json"]);
        assert_eq!(stand["fell"], false, "{terrain}");
        let ratio = stand["force_sum_over_weight"].as_f64().unwrap();
        assert!((0.97..=1.03).contains(&ratio), "{terrain}: {ratio}");
        let error = stand["zmp_error_mm"]["mean"].as_f64().unwrap();
        assert!(error <= 1.0, "{terrain}: mean ZMP error {error} mm");
    }
}

#[test]
fn calibrate_reports_24_actions_and_draws_figure_6() {
    let dir = scratch("fig6");
    let plot = dir.join("figure6.png");
    let out = json(&["calibrate", "--json", "--plot", plot.to_str().unwrap()]);
    let actions = out["actions"].as_array().unwrap();
    assert_eq!(actions.len(), 24);
    assert_eq!(actions[3]["direction"], "SE");
    assert_eq!(actions[3]["level"], 1);
    let png = std::fs::read(&plot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn bench_reports_its_scene_and_rates() {
    let bench = json(&["bench", "--steps", "2000", "--json"]);
    assert!(bench["physics_steps_per_s"].as_f64().unwrap() > 0.0);
    let scene = bench["scene"].as_str().unwrap();
    assert!(std::path::Path::new(scene).exists(), "{scene}");
    // The fixed east/west policy walks the gait: 100 actions, a cycle per
    // four, each step 3.5 cm.
    let walk = &bench["walk"];
    assert_eq!(walk["fell"], false, "{walk}");
    assert_eq!(walk["actions"], 100, "{walk}");
    assert!(walk["cycles"].as_u64().unwrap() >= 20, "{walk}");
    assert!(walk["distance_m"].as_f64().unwrap() > 1.5, "{walk}");
    let shares = [
        "share_control_intervals",
        "share_paradigm_rests",
        "share_paradigm_motion",
    ]
    .map(|k| walk[k].as_f64().unwrap());
    assert!(shares.iter().all(|s| *s > 0.0), "{walk}");
    assert!((shares.iter().sum::<f64>() - 1.0).abs() < 1e-9);
}

#[test]
fn bad_input_is_named_and_exits_non_zero() {
    fails_naming(
        biped(&["stand", "--terrain", "moon"]),
        "unknown terrain `moon`",
    );
    fails_naming(biped(&["stand", "--terrain", "slope:steep"]), "slope:steep");
    fails_naming(biped(&["info", "--payload-kg", "-1"]), "--payload-kg");
    fails_naming(
        biped(&["stand", "--terrain", "/nonexistent/scene.xml"]),
        "/nonexistent/scene.xml",
    );
    let dir = scratch("broken");
    let broken = dir.join("broken.xml");
    std::fs::write(&broken, "<mujoco><worldbody><body><geom size=").unwrap();
    fails_naming(
        biped(&["info", "--terrain", broken.to_str().unwrap()]),
        broken.file_name().unwrap().to_str().unwrap(),
    );
}

#[test]
fn a_centring_table_measures_a_designs_grain_and_cost() {
    let dir = scratch("centring");
    let fine = dir.join("fine.json");
    // The fine design of the first walks at the paper's grain.
    let design = dir.join("fine-walk.toml");
    std::fs::write(
        &design,
        "scenario = \"walk\"\nphase_end = \"unloaded\"\n[robot]\ncontrol_interval_s = 0.15\n\
         [gait]\nlean_rad = 0.15\nraise_m = 0.01\nspeed_rad_s = 2.5\n\
         transfer_speed_rad_s = 2.5\nsettle_s = 0.15\ntransfer_settle_s = 0.15\n\
         [grain]\nlevel_scale = [0.3, 0.4, 0.5]\nregion_labels = 4\n",
    )
    .unwrap();
    succeeds(&[
        "lab",
        "centring-table",
        "--config",
        design.to_str().unwrap(),
        "--out",
        fine.to_str().unwrap(),
    ]);
    let cost = |extra: &[&str]| -> serde_json::Value {
        let args = [&["bench", "--steps", "200", "--json"][..], extra].concat();
        json(&args)["walk"].clone()
    };
    let (walk, default) = (cost(&["--q", fine.to_str().unwrap()]), cost(&[]));
    assert_eq!(walk["fell"], false, "{walk}");
    assert_eq!(walk["actions"], 100, "{walk}");
    // Several decisions per phase: within the 150 to 600 actions a
    // metre, against the default design's one per phase.
    let per_metre = |w: &serde_json::Value| w["actions_per_m"].as_f64().unwrap();
    assert!((150.0..=600.0).contains(&per_metre(&walk)), "{walk}");
    assert!(per_metre(&default) < 100.0, "{default}");
    let steps = |w: &serde_json::Value| w["physics_steps_per_action"].as_f64().unwrap();
    assert!(steps(&walk) < 0.4 * steps(&default), "{walk} vs {default}");
    // A balance table has no walk to time.
    let balance = dir.join("balance.json");
    succeeds(&["lab", "centring-table", "--out", balance.to_str().unwrap()]);
    fails_naming(
        biped(&["bench", "--steps", "200", "--q", balance.to_str().unwrap()]),
        "a balance table",
    );
}
