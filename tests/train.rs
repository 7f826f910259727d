//! `biped train` and `biped eval` end to end: determinism across thread
//! counts, kill -9 and resume, refusals of bad input, and a learned table
//! beating the random policy.

mod common;
use common::*;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// A short run's flags.
const SMALL: [&str; 6] = ["--episodes", "12", "--max-steps", "15", "--seeds", "2"];

fn train(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["train", "--out", out.to_str().unwrap()];
    args.extend(SMALL);
    args.extend(extra);
    succeeds(&args)
}

fn summary_without_timings(dir: &Path) -> Value {
    let mut summary: Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    for key in [
        "elapsed_s",
        "actions_per_s",
        "seed_seconds_total",
        "threads",
    ] {
        summary.as_object_mut().unwrap().remove(key);
    }
    summary
}

#[test]
fn one_thread_and_two_threads_write_identical_tables() {
    let (one, two) = (scratch("threads-1"), scratch("threads-2"));
    train(&one, &["--threads", "1"]);
    train(&two, &["--threads", "2"]);
    for seed in ["seed-0000.json", "seed-0001.json"] {
        let (a, b) = (
            read(&one.join("qtables").join(seed)),
            read(&two.join("qtables").join(seed)),
        );
        assert_eq!(a, b, "{seed} differs between 1 and 2 threads");
    }
    assert_eq!(
        read(&one.join("episodes.csv")),
        read(&two.join("episodes.csv"))
    );
    assert_eq!(summary_without_timings(&one), summary_without_timings(&two));
    for file in [
        "config.toml",
        "zmp.csv",
        "zmp_all_episodes.png",
        "zmp_last_5_episodes.png",
        "learning_curve.png",
    ] {
        assert!(one.join(file).exists(), "{file} missing");
    }
}

#[test]
fn seeds_learned_apart_then_summarised_equal_one_run_of_them_all() {
    let (whole, apart) = (scratch("whole"), scratch("apart"));
    train(&whole, &["--threads", "2"]);
    for seed in ["1", "0"] {
        let out = train(&apart, &["--only-seed", seed, "--resume"]);
        assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("trained seed {seed}")));
        assert!(
            !apart.join("summary.json").exists(),
            "one seed wrote the run's summary"
        );
    }
    train(&apart, &["--resume"]);
    for seed in ["seed-0000.json", "seed-0001.json"] {
        assert_eq!(
            read(&whole.join("qtables").join(seed)),
            read(&apart.join("qtables").join(seed)),
            "{seed}"
        );
    }
    assert_eq!(
        read(&whole.join("episodes.csv")),
        read(&apart.join("episodes.csv"))
    );
    assert_eq!(
        summary_without_timings(&whole),
        summary_without_timings(&apart)
    );
}

#[test]
fn a_run_killed_and_resumed_equals_an_uninterrupted_one() {
    let dir = scratch("resume");
    let config = dir.join("often.toml");
    // With the visit counts and the action model, which a resumed run
    // must read back as they were.
    std::fs::write(
        &config,
        "checkpoint_every = 2\nstep_size = \"visits\"\nmodel_prior = true\n",
    )
    .unwrap();
    let (whole, killed) = (dir.join("whole"), dir.join("killed"));
    let flags = |out: &Path| {
        let mut args: Vec<String> = [
            "train",
            "--threads",
            "2",
            "--episodes",
            "30",
            "--max-steps",
            "20",
            "--seeds",
            "2",
            "--config",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.push(config.to_str().unwrap().into());
        args.push("--out".into());
        args.push(out.to_str().unwrap().into());
        args
    };
    let whole_args = flags(&whole);
    succeeds(&whole_args.iter().map(String::as_str).collect::<Vec<_>>());

    let killed_args = flags(&killed);
    let args: Vec<&str> = killed_args.iter().map(String::as_str).collect();
    let mut child = biped(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    // Kill it (SIGKILL) as soon as the first checkpoint is on disk.
    let first = killed.join("checkpoints").join("seed-0000.json");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !first.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill");
    let status = child.wait().expect("wait");
    assert!(first.exists(), "no checkpoint was written");
    assert!(
        !status.success(),
        "the run finished before it could be killed"
    );
    assert!(!killed.join("summary.json").exists());

    // Without --resume the directory is refused; with it alone, the run
    // finishes with the parameters it was started with.
    let mut refused = biped(&args).output().unwrap();
    assert_eq!(refused.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&std::mem::take(&mut refused.stderr)).contains("--resume"));
    let out = killed.to_str().unwrap();
    succeeds(&["train", "--out", out, "--resume", "--threads", "1"]);
    for seed in ["seed-0000.json", "seed-0001.json"] {
        let table = read(&whole.join("qtables").join(seed));
        assert!(table.contains("\"visits\"") && table.contains("\"effects\""));
        assert_eq!(
            table,
            read(&killed.join("qtables").join(seed)),
            "{seed}: resumed table differs"
        );
    }
    assert_eq!(
        summary_without_timings(&whole),
        summary_without_timings(&killed)
    );

    // Resuming with other parameters is refused, naming them; a flag
    // given alone is named alone, the run's own parameters under it.
    let mut other = args.clone();
    other.extend(["--resume", "--alpha", "0.5"]);
    fails_naming(biped(&other), "alpha");
    let out = killed.to_str().unwrap();
    let longer = ["train", "--out", out, "--resume", "--episodes", "40"];
    fails_naming(
        biped(&longer),
        "other parameters (episodes: 30 then, 40 now)",
    );
}

#[test]
fn a_run_begun_under_an_earlier_preset_resumes() {
    let dir = scratch("earlier-preset");
    let out = dir.join("run");
    let out = out.to_str().unwrap();
    let walk = ["--scenario", "walk", "--episodes", "2", "--max-steps", "5"];
    succeeds(&[&["train", "--out", out, "--seeds", "1"][..], &walk[..]].concat());
    // The configuration as a version before `transfer_exploration`, with
    // the default's exploration of then, wrote it.
    let config = Path::new(out).join("config.toml");
    let text: String = read(&config)
        .lines()
        .filter(|line| !line.starts_with("transfer_exploration"))
        .map(|line| match line.starts_with("temperature") {
            true => "temperature = 40.0\n".to_string(),
            false => format!("{line}\n"),
        })
        .collect();
    assert!(text.contains("learner = \"default\""));
    std::fs::write(&config, text).unwrap();
    succeeds(&["train", "--out", out, "--resume", "--threads", "1"]);
    let summary: Value = serde_json::from_str(&read(&Path::new(out).join("summary.json"))).unwrap();
    assert_eq!(summary["learner"], "custom", "{summary}");
    fails_naming(
        biped(&["train", "--out", out, "--resume", "--alpha", "0.5"]),
        "alpha",
    );
}

#[test]
fn randomized_training_is_the_same_at_any_thread_count_and_not_the_plain_one() {
    let dir = scratch("randomize");
    let config = dir.join("tilt.toml");
    std::fs::write(
        &config,
        "[randomize]\ntilt_deg = 3.0\nfsr_gain_jitter = 0.1\nfsr_offset_n = 0.2\nfsr_noise_n = 0.3\nservo_backlash_deg = 1.0\nsensor_latency_ms = 16.0\nweight_jitter = 0.1\nback_load_kg = 0.2\nfriction_jitter = 0.2\nmass_jitter = 0.1\nlink_mass_jitter = 0.1\nhardware_channel = 0.5\n",
    )
    .unwrap();
    let config = config.to_str().unwrap();
    let (one, two, level) = (dir.join("one"), dir.join("two"), dir.join("level"));
    train(&one, &["--config", config, "--threads", "1"]);
    train(&two, &["--config", config, "--threads", "2"]);
    train(&level, &["--threads", "1"]);
    let table = |run: &Path, seed: &str| read(&run.join("qtables").join(seed));
    for seed in ["seed-0000.json", "seed-0001.json"] {
        assert_eq!(
            table(&one, seed),
            table(&two, seed),
            "{seed}: 1 and 2 threads"
        );
        assert_ne!(
            table(&one, seed),
            table(&level, seed),
            "{seed}: no tilt drawn"
        );
    }
    assert!(read(&one.join("config.toml")).contains("[randomize]\ntilt_deg = 3.0"));
    assert!(!read(&level.join("config.toml")).contains("randomize"));
    let out = dir.join("refused");
    for (text, named) in [
        (
            "[randomize]\ntilt_deg = 9.0\n",
            &["randomize.tilt_deg = 9", "0 to 5 degrees"][..],
        ),
        (
            "[randomize]\nhardware_channel = 1.5\n",
            &["randomize.hardware_channel = 1.5", "from 0 to 1"][..],
        ),
        (
            "[randomize]\nfsr_offset_n = 9.0\n",
            &["randomize.fsr_offset_n = 9", "[-5, 5]", "reaches -9"],
        ),
    ] {
        let file = dir.join("refused.toml");
        std::fs::write(&file, text).unwrap();
        fails_naming(
            biped(&[
                "train",
                "--out",
                out.to_str().unwrap(),
                "--config",
                file.to_str().unwrap(),
            ]),
            named,
        );
    }
}

#[test]
fn bad_parameters_are_refused_by_name() {
    let dir = scratch("bad");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (flag, value, named) in [
        ("--alpha", "1.5", "alpha"),
        ("--learner", "gradient", "learner"),
        ("--step-size", "adam", "step size"),
        (
            "--transfer-exploration",
            "resume",
            "transfer exploration `resume`",
        ),
        ("--epsilon-min", "2", "epsilon_min"),
        ("--explore-on-falls", "1.5", "explore_on_falls"),
        ("--risk", "-0.1", "risk"),
        ("--trace-lambda", "1", "trace_lambda"),
        ("--zmp-motion-mm", "-1", "zmp_motion_mm"),
        ("--alpha", "0", "alpha"),
        ("--gamma", "1", "gamma"),
        ("--episodes", "0", "episodes"),
        ("--initial-q", "inf", "initial_q"),
        ("--reward", "sparse", "reward `sparse`"),
        ("--scenario", "juggle", "scenario `juggle`"),
        ("--payload-kg", "-1", "payload_kg"),
        ("--shift-m", "0.2", "gait.shift_m"),
        ("--threads", "0", "--threads 0"),
        (
            "--terrain",
            "seesaw:3",
            "terrain = seesaw:3: expected plain, seesaw",
        ),
        (
            "--terrain",
            "/nonexistent/scene.xml",
            "/nonexistent/scene.xml",
        ),
    ] {
        fails_naming(biped(&["train", "--out", out, flag, value]), named);
    }
    let toml = dir.join("bad.toml");
    std::fs::write(&toml, "alpha = 0.9\nlearning_rate = 0.5\n").unwrap();
    fails_naming(
        biped(&["train", "--out", out, "--config", toml.to_str().unwrap()]),
        "learning_rate",
    );
    std::fs::write(&toml, "shield_visits = -1\n").unwrap();
    fails_naming(
        biped(&["train", "--out", out, "--config", toml.to_str().unwrap()]),
        "shield_visits",
    );
    std::fs::write(&toml, "reward = \"dense\"\n").unwrap();
    fails_naming(
        biped(&["train", "--out", out, "--config", toml.to_str().unwrap()]),
        "dense",
    );
    fails_naming(
        biped(&["train", "--out", out, "--config", "/nonexistent/x.toml"]),
        "/nonexistent/x.toml",
    );
    fails_naming(
        biped(&["train", "--out", out, "--seeds", "2", "--only-seed", "2"]),
        &["--only-seed 2", "seeds 0 to 1"],
    );
    // A directory as --init-q must be a run directory.
    let not_a_run = dir.join("empty");
    std::fs::create_dir_all(&not_a_run).unwrap();
    fails_naming(
        biped(&[
            "train",
            "--out",
            out,
            "--init-q",
            not_a_run.to_str().unwrap(),
        ]),
        &["empty", "not a run directory"],
    );
    assert!(!Path::new(out).exists(), "a refused run left files");
}

#[test]
fn bad_q_table_files_are_refused_by_name() {
    let dir = scratch("qfiles");
    let out = dir.join("run");
    succeeds(&[
        "train",
        "--out",
        out.to_str().unwrap(),
        "--episodes",
        "2",
        "--max-steps",
        "5",
        "--seeds",
        "1",
    ]);
    let good = read(&out.join("qtables").join("seed-0000.json"));
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let eval = |path: &str| vec!["eval", "--q", path.to_string().leak(), "--episodes", "1"];
    let truncated = write("truncated.json", &good[..good.len() / 2]);
    fails_naming(biped(&eval(&truncated)), "truncated.json");
    fails_naming(biped(&eval(&truncated)), "truncated or corrupt");
    // One value changed: the checksum no longer matches.
    let mut value: Value = serde_json::from_str(&good).unwrap();
    value["values"][3][4] = Value::from(1.25);
    let corrupt = write("corrupt.json", &value.to_string());
    fails_naming(biped(&eval(&corrupt)), "checksum");
    let mut other: Value = serde_json::from_str(&good).unwrap();
    other["state_space"]["grid"] = Value::from(8);
    let other = write("other.json", &other.to_string());
    fails_naming(biped(&eval(&other)), "state space");
    let mut actions: Value = serde_json::from_str(&good).unwrap();
    actions["action_space"]["actions"] = Value::from(12);
    let actions = write("actions.json", &actions.to_string());
    fails_naming(biped(&eval(&actions)), "action space");
    let mut version: Value = serde_json::from_str(&good).unwrap();
    version["version"] = Value::from(99);
    let version = write("version.json", &version.to_string());
    fails_naming(biped(&eval(&version)), "version");
    fails_naming(biped(&eval("/nonexistent/q.json")), "/nonexistent/q.json");
    // The reason once, after the file's name.
    let missing = String::from_utf8_lossy(&run(&eval("/nonexistent/q.json")).stderr).into_owned();
    assert_eq!(missing.matches("No such file").count(), 1, "{missing}");
}

#[test]
fn a_learned_table_beats_the_random_policy() {
    let dir = scratch("learned");
    let out = dir.join("run");
    // Short episodes and a quick decay of exploration: a small run that
    // still learns.
    succeeds(&[
        "train",
        "--out",
        out.to_str().unwrap(),
        "--temperature",
        "30",
        "--episodes",
        "300",
        "--max-steps",
        "20",
        "--seeds",
        "1",
    ]);
    let q = out.join("qtables").join("seed-0000.json");
    let eval = succeeds(&[
        "eval",
        "--q",
        q.to_str().unwrap(),
        "--episodes",
        "30",
        "--json",
    ]);
    let value: Value = serde_json::from_slice(&eval.stdout).expect("JSON");
    let (greedy, random) = (&value["greedy"], &value["random_policy"]);
    let falls = |m: &Value| m["falls_all"].as_u64().unwrap();
    let steps = |m: &Value| m["steps_to_center_all"].as_f64().unwrap();
    assert!(
        falls(greedy) <= falls(random),
        "greedy {greedy} vs random {random}"
    );
    assert!(
        steps(greedy) < 0.5 * steps(random),
        "greedy {greedy} vs random {random}"
    );
}

#[test]
fn the_default_learner_learns_a_walk_that_the_papers_does_not_yet() {
    let dir = scratch("learned-walk");
    let (out, paper) = (dir.join("run"), dir.join("paper"));
    // 300 episodes of the default walk on seed 0, as few as show it: the
    // default learner falls 16 times in its last 100 and walks 0.50 m an
    // episode (at 200 episodes 32 falls, its eq. (5) still exploring at
    // 0.16 to 0.30), the paper's still explores at 0.4 to 0.5.
    let flags = |dir: &Path, learner: &str| -> Vec<String> {
        [
            "train",
            "--scenario",
            "walk",
            "--learner",
            learner,
            "--episodes",
            "300",
            "--seeds",
            "1",
            "--threads",
            "1",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([dir.to_str().unwrap().to_string()])
        .collect()
    };
    let paper_flags = flags(&paper, "paper");
    let paper_run = biped(&paper_flags.iter().map(String::as_str).collect::<Vec<_>>())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let default_flags = flags(&out, "default");
    succeeds(&default_flags.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(paper_run.wait_with_output().unwrap().status.success());
    let summary: Value = serde_json::from_str(&read(&out.join("summary.json"))).expect("JSON");
    let theirs: Value = serde_json::from_str(&read(&paper.join("summary.json"))).expect("JSON");
    assert_eq!(summary["learner"], "default");
    assert_eq!(theirs["learner"], "paper");
    // The same seeds' episodes under the random policy.
    let (learned, random) = (&summary["mean"], &summary["random_policy"]);
    let of = |m: &Value, key: &str| m[key].as_f64().unwrap();
    assert!(
        of(learned, "falls_last_100") <= 20.0
            && of(&theirs["mean"], "falls_last_100") >= 30.0
            && of(learned, "falls_last_100") < 0.25 * of(random, "falls_last_100"),
        "default {learned}, paper {}, random {random}",
        theirs["mean"]
    );
    // The random policy moves about 5 cm before it falls.
    assert!(
        of(learned, "distance_last_100_m") > 0.3
            && of(learned, "distance_last_100_m") > 4.0 * of(random, "distance_last_100_m"),
        "learned {learned} vs random {random}"
    );
    // Its episodes go through the gait, not stand in one phase.
    assert_eq!(summary["per_seed"][0]["walks_last_100"], true, "{summary}");
    // The paper's preset is the paper's learner, exactly.
    let config = read(&paper.join("config.toml"));
    for line in [
        "learner = \"paper\"",
        "alpha = 0.9\n",
        "gamma = 0.9\n",
        "step_size = \"constant\"",
        "exploration = \"logistic\"",
        "temperature = 500.0",
        "epsilon_min = 0.0",
        "explore_on_falls = 0.0",
        "risk = 0.0",
        "zmp_motion_mm = 0.0",
        "model_prior = false",
        "retry_after = 0",
        "handoff_decisions = 0",
        "chain_fall_risk = false",
    ] {
        assert!(config.contains(line), "{line} not in {config}");
    }

    // The learned table with every action random instead: it walks as
    // many episodes as asked (a greedy walk is one), and no longer walks.
    let q = out.join("qtables").join("seed-0000.json");
    let q = q.to_str().unwrap();
    let exploring: Value = serde_json::from_slice(
        &succeeds(&[
            "eval",
            "--q",
            q,
            "--epsilon",
            "1",
            "--episodes",
            "5",
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    assert_eq!(exploring["episodes"], 5, "{exploring}");
    assert!(
        exploring["falls"].as_u64().unwrap() >= 2
            && exploring["distance_m"].as_f64().unwrap() < 0.1 * of(learned, "distance_last_100_m"),
        "{exploring}"
    );
    fails_naming(biped(&["eval", "--q", q, "--epsilon", "1.5"]), "--epsilon");
}

#[test]
fn init_q_starts_learning_from_a_saved_table() {
    let dir = scratch("init-q");
    let (first, second, fresh) = (dir.join("first"), dir.join("second"), dir.join("fresh"));
    let tiny = ["--episodes", "3", "--max-steps", "5", "--seeds", "1"];
    let train = |out: &Path, extra: &[&str]| {
        let mut args = vec!["train", "--out", out.to_str().unwrap()];
        args.extend(tiny);
        args.extend(extra);
        succeeds(&args)
    };
    train(&first, &[]);
    let q = first.join("qtables").join("seed-0000.json");
    train(
        &second,
        &["--init-q", q.to_str().unwrap(), "--first-seed", "5"],
    );
    train(&fresh, &["--first-seed", "5"]);
    let values = |dir: &Path| -> Value {
        let file: Value =
            serde_json::from_str(&read(&dir.join("qtables").join("seed-0005.json"))).unwrap();
        file["values"].clone()
    };
    assert_ne!(
        values(&second),
        values(&fresh),
        "the saved table changed nothing"
    );
    assert!(read(&second.join("config.toml")).contains("init_q"));
    let broken = dir.join("broken.json");
    std::fs::write(&broken, "{\"format\": \"biped-qtable\"").unwrap();
    fails_naming(
        biped(&[
            "train",
            "--out",
            dir.join("x").to_str().unwrap(),
            "--init-q",
            broken.to_str().unwrap(),
            "--episodes",
            "1",
        ]),
        "broken.json",
    );
}

#[test]
fn walking_runs_write_the_gait_measures_and_transfer_starts_from_the_given_table() {
    let dir = scratch("walk");
    let plain = dir.join("plain");
    let every = dir.join("every-6.toml");
    std::fs::write(&every, "checkpoint_every = 6\n").unwrap();
    let short = ["--scenario", "walk", "--episodes", "12", "--seeds", "1"];
    succeeds(
        &[
            &["train", "--out", plain.to_str().unwrap()][..],
            &["--config", every.to_str().unwrap()][..],
            &short[..],
        ]
        .concat(),
    );
    let summary: Value = serde_json::from_str(&read(&plain.join("summary.json"))).unwrap();
    assert_eq!(summary["scenario"], "walk");
    let seed = &summary["per_seed"][0];
    for key in [
        "episodes_to_stable",
        "distance_last_100_m",
        "speed_m_per_min",
    ] {
        assert!(seed.get(key).is_some(), "per_seed lacks {key}: {seed}");
    }
    for key in ["greedy_stable_from", "greedy_last_steps"] {
        assert!(seed.get(key).is_some(), "per_seed lacks {key}: {seed}");
    }
    // A greedy walk of the table after episodes 6 and 12.
    let checks = read(&plain.join("greedy_checks.csv"));
    let rows: Vec<&str> = checks.lines().collect();
    assert!(rows[0].starts_with("seed,episodes_learned,"), "{checks}");
    assert!(
        rows.len() == 3 && rows[1].starts_with("0,6,") && rows[2].starts_with("0,12,"),
        "{checks}"
    );
    // The scripted gait alone, on the same episodes: it falls in each, in
    // its first step.
    let open = &summary["open_loop"];
    assert_eq!(open["falls_last_100"].as_f64(), Some(12.0), "{open}");
    assert!(
        open["distance_last_100_m"].as_f64().unwrap() < 0.05,
        "{open}"
    );
    let config = read(&plain.join("config.toml"));
    assert!(config.contains("learner = \"default\""), "{config}");
    assert!(config.contains("step_size = \"visits\""), "{config}");
    assert!(config.contains("[gait]"), "{config}");

    // Resumed with another learner, the run refuses it by name.
    fails_naming(
        biped(
            &[
                &["train", "--out", plain.to_str().unwrap(), "--resume"][..],
                &["--config", every.to_str().unwrap(), "--learner", "paper"][..],
                &short[..],
            ]
            .concat(),
        ),
        &["learner: \"default\" then, \"paper\" now"],
    );

    let q = plain.join("qtables").join("seed-0000.json");
    let eval: Value = serde_json::from_slice(
        &succeeds(&[
            "eval",
            "--q",
            q.to_str().unwrap(),
            "--terrain",
            "seesaw",
            "--steps",
            "10",
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    for key in [
        "steps",
        "fell",
        "distance_m",
        "speed_m_per_min",
        "max_board_tilt_deg",
        "finished",
    ] {
        assert!(eval.get(key).is_some(), "eval lacks {key}: {eval}");
    }
    assert!(eval["steps"].as_u64().unwrap() <= 10);
    fails_naming(
        biped(&["eval", "--q", q.to_str().unwrap(), "--shift-m", "0.2"]),
        "gait.shift_m",
    );

    // The seesaw from the plain's table, and from zeros: different tables.
    let table = |run: &Path| -> Value {
        serde_json::from_str::<Value>(&read(&run.join("qtables").join("seed-0000.json"))).unwrap()
            ["values"]
            .clone()
    };
    let seesaw = ["--terrain", "seesaw", "--episodes", "2"];
    let from_plain = dir.join("from-plain");
    let from_zero = dir.join("from-zero");
    let base = ["--scenario", "walk", "--seeds", "1"];
    succeeds(
        &[
            &[
                "train",
                "--out",
                from_plain.to_str().unwrap(),
                "--init-q",
                q.to_str().unwrap(),
            ][..],
            &base[..],
            &seesaw[..],
        ]
        .concat(),
    );
    succeeds(
        &[
            &["train", "--out", from_zero.to_str().unwrap()][..],
            &base[..],
            &seesaw[..],
        ]
        .concat(),
    );
    assert_ne!(table(&from_plain), table(&from_zero));
    // A transfer goes on with eq. (5) from the plain table's 12 episodes:
    // at T = 1 all but greedy (epsilon 6e-6), so it learns what a greedy
    // run learns, where a schedule restarted explores half the time.
    let greedy = dir.join("greedy.toml");
    std::fs::write(&greedy, "exploration = \"constant\"\nepsilon = 0.0\n").unwrap();
    let transfer = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let start = [
            "train",
            "--out",
            out.to_str().unwrap(),
            "--init-q",
            q.to_str().unwrap(),
        ];
        succeeds(&[&start[..], &base[..], &seesaw[..], extra].concat());
        table(&out)
    };
    let continued = transfer("continued", &["--temperature", "1"]);
    let restart = ["--temperature", "1", "--transfer-exploration", "restart"];
    assert_eq!(
        continued,
        transfer("greedy", &["--config", greedy.to_str().unwrap()])
    );
    assert_ne!(continued, transfer("restarted", &restart));
    // A balance table is refused as a walking start, naming the file.
    let balance = dir.join("balance");
    succeeds(&[
        "train",
        "--out",
        balance.to_str().unwrap(),
        "--episodes",
        "1",
        "--max-steps",
        "2",
        "--seeds",
        "1",
    ]);
    let balance_q = balance.join("qtables").join("seed-0000.json");
    fails_naming(
        biped(
            &[
                &[
                    "train",
                    "--out",
                    dir.join("bad").to_str().unwrap(),
                    "--init-q",
                    balance_q.to_str().unwrap(),
                ][..],
                &base[..],
            ]
            .concat(),
        ),
        "seed-0000.json",
    );
}

#[test]
fn reproduce_writes_the_report_and_reuses_finished_runs() {
    let dir = scratch("reproduce");
    let out = dir.join("paper");
    let args = [
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--seeds",
        "1",
        "--episodes-scale",
        "0.002",
        "--clip-actions",
        "2",
    ];
    let first = succeeds(&args);
    assert!(String::from_utf8_lossy(&first.stderr).contains("balance"));
    let report = read(&out.join("report.md"));
    for needle in [
        "| claim | paper |",
        "Figure 6",
        "Figure 15",
        "Figure 25, 26",
        "cores",
        "(qp-seesaw.mp4)",
    ] {
        assert!(report.contains(needle), "report.md lacks `{needle}`");
    }
    for clip in ["qp-plain.mp4", "qp-seesaw.mp4"] {
        let bytes = std::fs::metadata(out.join(clip)).map_or(0, |m| m.len());
        assert!(bytes > 1000, "{clip}: {bytes} bytes");
    }
    // Nothing is learned in 2 balance and 6 walking episodes: no claim may
    // read reproduced, while the controls (which need no learning) hold.
    let summary: Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let rows = summary["comparison"].as_array().unwrap();
    let claims: Vec<&Value> = rows
        .iter()
        .filter(|r| r["needs_learning"] == true)
        .collect();
    assert!(claims.len() >= 12, "{} claims", claims.len());
    for row in &claims {
        assert_eq!(
            row["reproduced"], false,
            "reproduced without learning: {row}"
        );
        assert!(!row["ours"].as_str().unwrap().contains("NaN"), "{row}");
    }
    let controls = rows.iter().filter(|r| r["needs_learning"] == false);
    assert!(controls.clone().count() >= 2);
    for row in controls {
        assert_eq!(row["reproduced"], true, "{row}");
    }
    let headline = format!(
        "0 of {} claims reproduced with the paper's parameters",
        claims
            .iter()
            .filter(|r| r["paper_parameters"] == true)
            .count()
    );
    assert!(
        report.lines().take(3).any(|l| l.contains(&headline)),
        "{report}"
    );
    assert!(out.join("exploration-floor.png").exists() && out.join("probe.png").exists());
    let floor = rows
        .iter()
        .find(|row| {
            row["claim"]
                .as_str()
                .unwrap()
                .contains("paper's exploration")
        })
        .expect("a row for the exploration floor");
    assert!(
        floor["ours"].as_str().unwrap().contains("does not walk"),
        "{floor}"
    );
    let episodes = read(&out.join("plain-continuous").join("episodes.csv"));
    let again = succeeds(&args);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert_eq!(
        stderr.matches("finished: reusing it").count(),
        10,
        "{stderr}"
    );
    for again in ["filming", "exploration floor", "probing"] {
        assert!(!stderr.contains(again), "`{again}` ran again: {stderr}");
    }
    assert_eq!(
        read(&out.join("plain-continuous").join("episodes.csv")),
        episodes
    );
    // A bad scale is refused, naming the flag.
    fails_naming(
        biped(&[
            "reproduce",
            "--out",
            out.to_str().unwrap(),
            "--episodes-scale",
            "0",
        ]),
        "--episodes-scale",
    );
}

#[test]
fn reproduce_walks_with_a_given_design_and_refuses_a_bad_one_first() {
    let dir = scratch("reproduce-design");
    let out = dir.join("paper");
    let out_arg = out.to_str().unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[gait]\nlean_rad = \"steep\"\n").unwrap();
    let refuse = |design: &str| biped(&["reproduce", "--out", out_arg, "--walk-config", design]);
    fails_naming(
        refuse("/nonexistent/design.toml"),
        "/nonexistent/design.toml",
    );
    fails_naming(
        refuse(bad.to_str().unwrap()),
        &["bad.toml", "gait.lean_rad"],
    );
    assert!(!out.exists(), "a refused design wrote {}", out.display());
    // Smaller actions than the default design's.
    let design = dir.join("small-actions.toml");
    std::fs::write(&design, "[grain]\nlevel_scale = [0.2, 0.3, 0.4]\n").unwrap();
    let mut with_design = tiny_reproduce(out_arg);
    with_design.extend(["--walk-config", design.to_str().unwrap()]);
    succeeds(&with_design);
    // Every walking training takes the design's grain; balance keeps its own.
    for entry in std::fs::read_dir(&out).unwrap() {
        let training = entry.unwrap().path();
        let config = training.join("config.toml");
        if !config.exists() {
            continue;
        }
        let text = read(&config);
        let walking = text.contains("scenario = \"walk\"");
        assert_eq!(
            text.contains("level_scale = [0.2, 0.3, 0.4]"),
            walking,
            "{}",
            config.display()
        );
    }
    assert!(read(&out.join("report.md")).contains("small-actions.toml` (`--walk-config`)"));
    let summary: Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert!(summary["walk_config"]
        .as_str()
        .unwrap()
        .ends_with("small-actions.toml"));
}

#[test]
fn probe_tries_every_action_at_each_decision_and_refuses_bad_input() {
    let dir = scratch("probe");
    let run = dir.join("run");
    let q = train_one_seed(&run, 2, 4, &[]);
    let q = q.to_str().unwrap();
    let plot = dir.join("probe.png");
    let probe = json(&[
        "lab",
        "probe",
        "--q",
        q,
        "--decisions",
        "1",
        "--after",
        "2",
        "--plot",
        plot.to_str().unwrap(),
        "--outcome-walks",
        "8",
        "--json",
    ]);
    // One decision from each of the 8 start postures, the 23 actions other
    // than the greedy one at each.
    assert_eq!(probe["trials"], 8 * 23, "{probe}");
    assert_eq!(probe["groups"].as_array().map(Vec::len), Some(3));
    // Every fatal trial fell at once or after at most --after of the
    // table's own decisions; no trial that stood has a fall's count.
    let trials = probe["per_trial"].as_array().unwrap();
    let fatal = trials
        .iter()
        .filter(|t| t["fell"] == true && t["greedy"] == false);
    // The percentage is the fatal share of the trials in place of the
    // greedy action.
    let tried = trials.iter().filter(|t| t["greedy"] == false).count();
    let percent = probe["fatal_percent"].as_f64().unwrap();
    let expected = 100.0 * fatal.clone().count() as f64 / tried as f64;
    assert!((percent - expected).abs() < 1e-9, "{percent} vs {expected}");
    let counted = probe["fatal_at_once"].as_u64().unwrap()
        + probe["fatal_after_own_decisions"].as_u64().unwrap();
    assert_eq!(counted, fatal.clone().count() as u64, "{probe}");
    assert!(fatal
        .clone()
        .all(|t| t["own_decisions_before_fall"].as_u64() <= Some(2)));
    assert!(trials
        .iter()
        .filter(|t| t["fell"] == false)
        .all(|t| t["own_decisions_before_fall"].is_null()));
    assert!(std::fs::metadata(&plot).map_or(0, |m| m.len()) > 1000);
    // The outcome walks: one episode from each start, every pair counted
    // at most once a decision.
    let outcomes = &probe["outcomes"];
    let decisions = outcomes["decisions"].as_u64().unwrap();
    assert!(decisions >= 8, "{outcomes}");
    assert!(
        outcomes["visits"].as_u64().unwrap() <= decisions,
        "{outcomes}"
    );
    let share = outcomes["modal_share"].as_f64().expect("a modal share");
    assert!(share > 0.0 && share <= 1.0, "{outcomes}");
    fails_naming(
        biped(&["lab", "probe", "--q", q, "--decisions", "0"]),
        "--decisions 0",
    );
    fails_naming(
        biped(&[
            "lab",
            "probe",
            "--q",
            q,
            "--outcome-walks",
            "1",
            "--epsilon",
            "2",
        ]),
        "--epsilon 2",
    );
    fails_naming(
        biped(&["lab", "probe", "--q", "/nonexistent/table.json"]),
        "/nonexistent/table.json",
    );
}

#[test]
fn the_grain_of_a_table_goes_with_it_and_another_is_refused() {
    let dir = scratch("grain");
    let config = dir.join("fine.toml");
    std::fs::write(
        &config,
        "[grain]\nlevel_scale = [0.3, 0.5, 0.7]\nregion_labels = 2\n",
    )
    .unwrap();
    let fine = train_one_seed(
        &dir.join("fine"),
        2,
        5,
        &["--config", config.to_str().unwrap()],
    );
    let file: Value = serde_json::from_str(&read(&fine)).unwrap();
    // The smallest south-east action at 0.3 of the paper's example.
    let se1 = &file["action_space"]["angles_deg"][3];
    let expected = [-3.15, -3.9, 0.0, 6.0, 0.0, 7.5, 0.0];
    for (k, e) in expected.iter().enumerate() {
        assert!((se1[k].as_f64().unwrap() - e).abs() < 1e-9, "{se1}");
    }
    assert_eq!(file["config"]["grain"]["region_labels"], 2);
    // Its table evaluates with its own actions; a run at balance's grain
    // refuses to start from it.
    json(&[
        "eval",
        "--q",
        fine.to_str().unwrap(),
        "--episodes",
        "2",
        "--json",
    ]);
    let out = dir.join("default");
    fails_naming(
        biped(&[
            "train",
            "--out",
            out.to_str().unwrap(),
            "--episodes",
            "1",
            "--seeds",
            "1",
            "--init-q",
            fine.to_str().unwrap(),
        ]),
        &["grain.level_scale", "[0.3, 0.5, 0.7]"],
    );
    assert!(!out.exists(), "a refused run left files");
}

#[test]
fn compare_sets_learners_side_by_side_and_refuses_bad_ones_first() {
    let dir = scratch("compare");
    let averaged = dir.join("averaged.toml");
    std::fs::write(
        &averaged,
        "step_size = \"visits\"\nmodel_prior = true\nepisodes = 400\n",
    )
    .unwrap();
    let out = dir.join("run");
    let learners = format!("paper,default,{}", averaged.display());
    let args = [
        "lab",
        "compare",
        "--out",
        out.to_str().unwrap(),
        "--learners",
        &learners,
        "--seeds",
        "1",
        "--episodes-scale",
        "0.005",
        "--probe-decisions",
        "2",
        "--walks",
        "2",
        "--threads",
        "2",
        "--json",
    ];
    let report = json(&args);
    let rows = report["learners"].as_array().unwrap();
    let row = |label: &str| rows.iter().find(|r| r["label"] == label).unwrap().clone();
    // Each learner at its own episode count, scaled: 3000, 1200, 400.
    for (label, learner, episodes) in [
        ("paper", "paper", 15),
        ("default", "default", 6),
        ("averaged", "custom", 2),
    ] {
        let r = row(label);
        assert_eq!(
            (r["learner"].as_str(), r["episodes"].as_u64()),
            (Some(learner), Some(episodes)),
            "{r}"
        );
        let tested = &r["per_seed"][0];
        // Every other action at each of 2 decisions (or fewer, if the walk fell).
        assert!(tested["probe_trials"].as_u64().unwrap() <= 46, "{tested}");
        assert_eq!(tested["walks"], 2, "{tested}");
        assert!(tested["seconds"].as_f64().unwrap() > 0.0, "{tested}");
        assert!(
            r["physics_steps_per_decision"].as_f64().unwrap() > 10.0,
            "{r}"
        );
    }
    assert!(out.join("learning_curves.png").exists());
    let text = read(&out.join("compare.md"));
    assert!(text.contains("| averaged (custom) | 2 |"), "{text}");
    assert!(text.contains("; on 2 threads about "), "{text}");
    // The file's learning parameters are in its run's configuration.
    assert!(read(&out.join("averaged").join("config.toml")).contains("model_prior = true"));
    // Started again it reuses every run and test (bar the timings).
    let without_timings = |mut rows: Value| {
        for row in rows.as_array_mut().unwrap() {
            row.as_object_mut().unwrap().remove("seed_seconds");
        }
        rows
    };
    assert_eq!(
        without_timings(json(&args)["learners"].clone()),
        without_timings(report["learners"].clone())
    );

    let gait = dir.join("gait.toml");
    std::fs::write(&gait, "[gait]\nlean_rad = 0.1\n").unwrap();
    let tuned = dir.join("tuned.toml");
    std::fs::write(&tuned, "initial_q = -6.0\n").unwrap();
    let refused = dir.join("refused");
    for (learners, design, needle) in [
        ("gradient", None, "gradient"),
        (gait.to_str().unwrap(), None, "gait"),
        ("paper", Some(&tuned), "initial_q"),
    ] {
        let mut args = vec![
            "lab",
            "compare",
            "--out",
            refused.to_str().unwrap(),
            "--learners",
            learners,
        ];
        if let Some(design) = design {
            args.extend(["--design", design.to_str().unwrap()]);
        }
        fails_naming(biped(&args), needle);
    }
    assert!(
        !refused.join("paper").exists(),
        "a refused comparison trained"
    );
}

#[test]
fn every_learner_file_of_the_docs_trains_with_exactly_its_values() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs")
        .join("learners");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&docs)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    let dir = scratch("learner-files");
    for file in files {
        let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
        let out = dir.join(&stem);
        let config = file.to_str().unwrap();
        let args = ["--scenario", "walk", "--config", config];
        train_one_seed(&out, 2, 5, &args);
        // It resumes (as `biped lab compare` resumes it) with what it wrote.
        train_one_seed(&out, 2, 5, &[&args[..], &["--resume"]].concat());
        let wrote: toml::Table = toml::from_str(&read(&out.join("config.toml"))).unwrap();
        let own: toml::Table = toml::from_str(&read(&file)).unwrap();
        assert_eq!(wrote["learner"].as_str(), Some("custom"), "{stem}");
        for (key, value) in own {
            match (key.as_str(), value) {
                // The run's own episode count is the one given here.
                ("episodes", _) => {}
                ("randomize", toml::Value::Table(own)) => {
                    // A tilt of 0 draws nothing, and is written as none.
                    let tilt = wrote.get("randomize").and_then(|r| r.get("tilt_deg"));
                    assert_eq!(own["tilt_deg"].as_float(), Some(0.0), "{stem}");
                    assert!(
                        tilt.is_none_or(|t| t.as_float() == Some(0.0)),
                        "{stem}: {tilt:?}"
                    );
                }
                (key, value) => assert_eq!(wrote.get(key), Some(&value), "{stem}: {key}"),
            }
        }
    }
}

#[test]
fn robustness_maps_a_walking_table_and_refuses_a_bad_grid() {
    let dir = scratch("robustness");
    let q = train_one_seed(&dir.join("run"), 3, 10, &["--scenario", "walk"]);
    let grid = dir.join("grid.toml");
    std::fs::write(
        &grid,
        "[[row]]\nperturbation = \"tilt_deg\"\nvalues = [1.0]\n[[row]]\nperturbation = \"fsr_noise_n\"\nvalues = [0.5]\n",
    )
    .unwrap();
    let (out, two) = (dir.join("map"), dir.join("two"));
    let (q, grid_path) = (q.to_str().unwrap(), grid.to_str().unwrap());
    let robustness = |tables: &str, out: &Path, more: &[&str]| {
        let mut args = vec!["lab", "robustness", "--q", tables, "--grid", grid_path];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(more);
        args.iter().map(|s| s.to_string()).collect::<Vec<String>>()
    };
    let run = |args: Vec<String>| json(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let map = run(robustness(q, &out, &["--episodes", "2", "--json"]));
    let cells = map["map"].as_array().unwrap();
    let named: Vec<(&str, u64)> = cells
        .iter()
        .map(|c| {
            (
                c["perturbation"].as_str().unwrap(),
                c["episodes"].as_u64().unwrap(),
            )
        })
        .collect();
    // The noise is drawn: its cell walks every episode; the others once.
    assert_eq!(named, [("nominal", 1), ("tilt_deg", 1), ("fsr_noise_n", 2)]);
    assert_eq!(map["cells"], 2);
    let written: Value = serde_json::from_str(&read(&out.join("robustness.json"))).unwrap();
    assert_eq!(written, map);
    assert!(std::fs::metadata(out.join("robustness.png")).map_or(0, |m| m.len()) > 1000);
    // Two tables: a map each and one summary of both.
    let summary = run(robustness(
        &format!("{q},{q}"),
        &two,
        &["--episodes", "2", "--json"],
    ));
    assert_eq!(summary["cells"], 4, "{summary}");
    assert_eq!(summary["tables"][1]["worst"], map["worst"]);
    for file in [
        "table-1/robustness.png",
        "table-2/robustness.json",
        "summary.json",
    ] {
        assert!(two.join(file).is_file(), "{file}");
    }
    assert!(read(&two.join("summary.md")).contains("| all |"));
    std::fs::write(&grid, "[[row]]\nperturbation = \"mass\"\nvalues = [1.0]\n").unwrap();
    let refused = robustness(q, &out, &[]);
    fails_naming(
        biped(&refused.iter().map(String::as_str).collect::<Vec<_>>()),
        &[grid_path, "`mass`", "mass_scale"],
    );
    // The same perturbations on `biped eval`, and what it refuses.
    let eval = |perturb: &str| biped(&["eval", "--q", q, "--steps", "5", "--perturb", perturb]);
    assert!(eval("tilt_deg=1,fsr_noise_n=0.2")
        .output()
        .unwrap()
        .status
        .success());
    fails_naming(eval("frict=0.6"), &["--perturb frict=0.6", "`frict`"]);
    fails_naming(eval("friction_scale"), "expected NAME=VALUE");
    fails_naming(eval("friction_scale=0"), "friction_scale = 0");
}
