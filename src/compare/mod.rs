//! `biped compare`: walking learners side by side on the same seeds, gait
//! and terrain. Each learner is a `biped train --resume` run under one
//! directory; then every final table is probed (`biped probe`'s
//! single-action test) and walked at epsilon 0.05, and one table
//! (`compare.md`, `compare.json`) and one figure (`learning_curves.png`:
//! the actions survived per episode, median and quartiles over the seeds)
//! set the learners beside each other. Started again, it reuses what is
//! done.

mod figure;

use crate::cli::print;
use crate::plots::{png, register_font};
use crate::summary::RunSummary;
use crate::train::{self, scenario_for};
use anyhow::{bail, Context, Result};
use figure::learning_curves;
use learner::config::{Learner, TrainConfig};
use learner::episode::{EpisodeRecord, Policy};
use learner::presets::LEARNER_KEYS;
use learner::probe::{fatal_fraction, single_actions};
use learner::qfile::{write_atomic, QFile};
use learner::task::Task;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The exploration rate the tables are walked at (the tolerance
/// test: a learner's table should survive a random action now and then).
pub const WALK_EPSILON: f64 = 0.05;

/// Greedy decisions after a probed action within which a fall counts.
const PROBE_AFTER: usize = 20;

/// Options of `biped compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Directory of the runs and the report (created, or resumed).
    #[arg(long)]
    out: PathBuf,
    /// The learners, comma-separated: preset names (`paper`, `default`)
    /// or TOML files of learning parameters (the keys of a preset, as
    /// `biped train --config` reads them), each named by its file stem.
    #[arg(long, value_delimiter = ',', default_value = "paper,default")]
    learners: Vec<String>,
    /// A TOML design every learner walks with (gait, grain, control
    /// interval, as `biped train --config` reads them; no learning
    /// parameters). Default: the default design.
    #[arg(long)]
    design: Option<PathBuf>,
    /// Seeds per learner.
    #[arg(long, default_value_t = 20)]
    seeds: usize,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    first_seed: u64,
    /// Terrain of every training.
    #[arg(long, default_value = "plain")]
    terrain: String,
    /// Scale of every learner's own episode count (1: each preset's).
    #[arg(long, default_value_t = 1.0)]
    episodes_scale: f64,
    /// Decisions of each final table's greedy walk probed, each with
    /// every other action (`biped probe --decisions`).
    #[arg(long, default_value_t = 100)]
    probe_decisions: usize,
    /// Walks of each final table at epsilon 0.05, the table fixed.
    #[arg(long, default_value_t = 100)]
    walks: usize,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
}

/// One learner of the comparison: its label, its training's parameters.
struct Contender {
    label: String,
    params: train::ParamArgs,
}

/// What the tests of one final table found.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct TableTests {
    seed: u64,
    /// Single actions in place of the greedy one that led to a fall (%).
    probe_fatal_percent: f64,
    /// Trials of the probe.
    probe_trials: usize,
    /// Falls of [`CompareArgs::walks`] walks at [`WALK_EPSILON`].
    walk_falls: usize,
    /// Those walks.
    walks: usize,
    /// Time the probe and the walks took on one thread (s); none in a
    /// cache written before it was kept.
    #[serde(default)]
    seconds: Option<f64>,
}

/// One learner's row.
#[derive(Clone, Debug, Serialize)]
struct LearnerRow {
    label: String,
    /// The learner as its run names it (`custom` for a file's).
    learner: Learner,
    seeds: usize,
    episodes: usize,
    seeds_stable_walking: usize,
    /// Mean over the stable and walking seeds of the first episode of
    /// stability (ours: at most 2 falls in every later 100).
    mean_episode_to_stable: Option<f64>,
    /// The paper's measure: the 100-episode mean of the actions survived,
    /// over the seeds, at least 99 from this episode on.
    paper_stable_from: Option<usize>,
    falls_in_training: usize,
    probe_fatal_percent_mean: f64,
    probe_fatal_percent_max: f64,
    walk_falls_mean: f64,
    walk_falls_max: usize,
    /// Actions per metre of the final tables' greedy walks (mean over the
    /// seeds whose walk moved on).
    actions_per_metre: Option<f64>,
    /// Pace of the last 100 episodes that walked without a fall (m/min).
    walking_pace_m_per_min: Option<f64>,
    /// Physics steps per decision over the last 100 episodes.
    physics_steps_per_decision: Option<f64>,
    /// Time of the training, summed over the seeds and the invocations
    /// that worked on it (s).
    seed_seconds: f64,
    /// Time of the final tables' tests, summed over the tables that
    /// kept it (s).
    test_seconds: f64,
    /// The tables whose tests' time is known.
    tests_timed: usize,
    per_seed: Vec<TableTests>,
}

impl CompareArgs {
    fn contenders(&self) -> Result<Vec<Contender>> {
        let mut out: Vec<Contender> = Vec::new();
        for spec in &self.learners {
            let (label, learner_file) = match spec.parse::<Learner>() {
                Ok(_) => (spec.clone(), None),
                Err(_) => {
                    let path = Path::new(spec);
                    if !path.is_file() {
                        bail!("--learners {spec}: neither a learner's name (paper, default) nor a TOML file");
                    }
                    let stem = path.file_stem().context("a file name")?;
                    (stem.to_string_lossy().into_owned(), Some(path))
                }
            };
            if out.iter().any(|c| c.label == label) {
                bail!("--learners: `{label}` twice");
            }
            let config = self.out.join("learners").join(format!("{label}.toml"));
            let mut table = match &self.design {
                Some(design) => {
                    let table = read_table(design)?;
                    if let Some(key) = table.keys().find(|k| LEARNER_KEYS.contains(&k.as_str())) {
                        bail!("--design {}: sets `{key}`, a learning parameter; the learners set those", design.display());
                    }
                    table
                }
                None => toml::Table::new(),
            };
            let mut learner = None;
            match learner_file {
                Some(path) => {
                    let own = read_table(path)?;
                    if let Some(key) = own
                        .keys()
                        .find(|k| !LEARNER_KEYS.contains(&k.as_str()) && *k != "episodes")
                    {
                        bail!("--learners {}: sets `{key}`, not a learning parameter (give the gait with --design)", path.display());
                    }
                    table.extend(own);
                }
                None => learner = Some(label.clone()),
            }
            table.insert("scenario".into(), "walk".into());
            std::fs::create_dir_all(config.parent().context("a directory")?)?;
            write_atomic(&config, toml::to_string(&table)?.as_bytes())
                .with_context(|| config.display().to_string())?;
            let params = train::ParamArgs {
                config: Some(config.clone()),
                learner,
                terrain: Some(self.terrain.clone()),
                ..train::ParamArgs::default()
            };
            let episodes = {
                let resolved = params
                    .resolve()
                    .with_context(|| format!("--learners {spec}"))?;
                ((resolved.episodes as f64 * self.episodes_scale).round() as usize).max(1)
            };
            let params = train::ParamArgs {
                seeds: Some(self.seeds),
                first_seed: Some(self.first_seed),
                episodes: Some(episodes),
                ..params
            };
            out.push(Contender { label, params });
        }
        Ok(out)
    }
}

fn read_table(path: &Path) -> Result<toml::Table> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut table: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    learner::config::upgrade(&mut table);
    Ok(table)
}

/// `biped compare`.
pub fn compare(args: &CompareArgs) -> Result<()> {
    if args.learners.is_empty() {
        bail!("--learners: expected at least one learner");
    }
    if args.seeds == 0 {
        bail!("--seeds 0: expected at least one seed");
    }
    if !(args.episodes_scale > 0.0 && args.episodes_scale <= 1.0) {
        bail!(
            "--episodes-scale {}: expected a factor in (0, 1]",
            args.episodes_scale
        );
    }
    if args.probe_decisions == 0 || args.walks == 0 {
        bail!("--probe-decisions and --walks: expected at least 1");
    }
    let contenders = args.contenders()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    for contender in &contenders {
        let dir = args.out.join(&contender.label);
        eprintln!(
            "compare: {} ({})",
            contender.label,
            contender.params.to_flags().join(" ")
        );
        train::train_in_process(&train::TrainArgs::resuming(
            dir.clone(),
            contender.params.clone(),
            args.threads,
        ))?;
        let summary = RunSummary::read(&dir.join("summary.json"))?;
        let seeds: Vec<u64> = (0..args.seeds as u64)
            .map(|k| args.first_seed + k)
            .collect();
        let tests: Vec<TableTests> = pool.install(|| {
            seeds
                .par_iter()
                .map(|&seed| table_tests(args, &dir, seed))
                .collect::<Result<_>>()
        })?;
        let records = seed_records(&dir, &seeds)?;
        rows.push(row(&contender.label, &dir, &summary, tests, &records)?);
        curves.push((contender.label.clone(), summary.max_steps, records));
    }
    let figure = args.out.join("learning_curves.png");
    learning_curves(&figure, &curves, args)?;
    let value = serde_json::json!({
        "terrain": args.terrain,
        "seeds": args.seeds,
        "first_seed": args.first_seed,
        "design": args.design,
        "walk_epsilon": WALK_EPSILON,
        "walks": args.walks,
        "probe_decisions": args.probe_decisions,
        "machine": crate::reproduce::machine(),
        "learners": rows,
    });
    write_atomic(
        &args.out.join("compare.json"),
        serde_json::to_string_pretty(&value)?.as_bytes(),
    )?;
    let text = report(&rows, args);
    write_atomic(&args.out.join("compare.md"), text.as_bytes())?;
    print(args.json, &value, || text);
    Ok(())
}

/// Every seed's episodes, from its checkpoint.
fn seed_records(dir: &Path, seeds: &[u64]) -> Result<Vec<Vec<EpisodeRecord>>> {
    seeds
        .iter()
        .map(|seed| {
            let path = dir.join("checkpoints").join(format!("seed-{seed:04}.json"));
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            let mut value: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a checkpoint", path.display()))?;
            serde_json::from_value(value["records"].take())
                .with_context(|| format!("{}: its episodes are unreadable", path.display()))
        })
        .collect()
}

/// The probe and the walks at epsilon 0.05 of one seed's final table,
/// cached in `DIR/tests/seed-NNNN.json`.
fn table_tests(args: &CompareArgs, dir: &Path, seed: u64) -> Result<TableTests> {
    let cache = dir.join("tests").join(format!("seed-{seed:04}.json"));
    if let Ok(text) = std::fs::read_to_string(&cache) {
        if let Ok(done) = serde_json::from_str::<TableTests>(&text) {
            if done.walks == args.walks {
                return Ok(done);
            }
        }
    }
    let started = Instant::now();
    let path = dir.join("qtables").join(format!("seed-{seed:04}.json"));
    let file = QFile::load_any(&path)?;
    let config: TrainConfig = file.config.clone();
    let table = file.table();
    let task = scenario_for(&config)?;
    let Task::Walk(walk) = &task else {
        bail!("{}: not a walking table", path.display());
    };
    let trials = single_actions(
        walk.episode(false),
        &table,
        args.probe_decisions,
        PROBE_AFTER,
    )?;
    let probed = trials.iter().filter(|t| !t.greedy).count();
    let walks = learner::train::run_policy(
        &task,
        &table,
        Policy::Explore {
            epsilon: WALK_EPSILON,
        },
        &config,
        seed,
        0..args.walks,
        false,
    )?;
    let done = TableTests {
        seed,
        probe_fatal_percent: 100.0 * fatal_fraction(&trials).unwrap_or(0.0),
        probe_trials: probed,
        walk_falls: walks.iter().filter(|r| r.fell).count(),
        walks: args.walks,
        seconds: Some(started.elapsed().as_secs_f64()),
    };
    std::fs::create_dir_all(cache.parent().context("a directory")?)?;
    write_atomic(&cache, serde_json::to_string(&done)?.as_bytes())?;
    Ok(done)
}

fn row(
    label: &str,
    dir: &Path,
    summary: &RunSummary,
    per_seed: Vec<TableTests>,
    records: &[Vec<EpisodeRecord>],
) -> Result<LearnerRow> {
    let config = read_table(&dir.join("config.toml"))?;
    let timestep = {
        let config: TrainConfig = config.try_into().context("config.toml")?;
        let terrain: bioloid::Terrain = config.terrain.parse().map_err(anyhow::Error::msg)?;
        sim::Robot::load(&crate::cli::model_files(), &terrain, config.robot)?.timestep()
    };
    let mean = |values: Vec<f64>| crate::summary::mean(values);
    let greedy_grain: Vec<f64> = summary
        .per_seed
        .iter()
        .filter_map(|s| match (s.greedy_last_steps, s.greedy_last_distance_m) {
            (Some(steps), Some(d)) if d > 0.01 => Some(steps as f64 / d),
            _ => None,
        })
        .collect();
    let last: Vec<&EpisodeRecord> = records
        .iter()
        .flat_map(|r| &r[r.len().saturating_sub(100)..])
        .collect();
    let seconds: f64 = last.iter().filter_map(|r| r.walk).map(|w| w.seconds).sum();
    let actions: usize = last.iter().map(|r| r.steps).sum();
    let probe: Vec<f64> = per_seed.iter().map(|t| t.probe_fatal_percent).collect();
    Ok(LearnerRow {
        label: label.into(),
        learner: summary.learner,
        seeds: summary.seeds,
        episodes: summary.episodes,
        seeds_stable_walking: summary.mean.seeds_stable_walking.unwrap_or(0),
        mean_episode_to_stable: mean(
            summary
                .per_seed
                .iter()
                .filter_map(|s| s.stable_walking_from().map(|e| e as f64))
                .collect(),
        ),
        paper_stable_from: summary.mean.paper_stable_from,
        falls_in_training: records.iter().flatten().filter(|r| r.fell).count(),
        probe_fatal_percent_mean: mean(probe.clone()).unwrap_or(0.0),
        probe_fatal_percent_max: probe.iter().copied().fold(0.0, f64::max),
        walk_falls_mean: mean(per_seed.iter().map(|t| t.walk_falls as f64).collect())
            .unwrap_or(0.0),
        walk_falls_max: per_seed.iter().map(|t| t.walk_falls).max().unwrap_or(0),
        actions_per_metre: mean(greedy_grain),
        walking_pace_m_per_min: summary.mean.walk.walking_speed_m_per_min,
        physics_steps_per_decision: (actions > 0).then(|| seconds / timestep / actions as f64),
        seed_seconds: summary.seed_seconds_total,
        test_seconds: per_seed.iter().filter_map(|t| t.seconds).sum(),
        tests_timed: per_seed.iter().filter(|t| t.seconds.is_some()).count(),
        per_seed,
    })
}

/// A row's tests' time, with how many tables kept none.
fn tests_time(row: &LearnerRow) -> String {
    let untimed = row.per_seed.len() - row.tests_timed;
    match (row.tests_timed, untimed) {
        (0, _) => "-".into(),
        (_, 0) => format!("{:.0}", row.test_seconds),
        (timed, _) => format!("{:.0} ({timed} tables)", row.test_seconds),
    }
}

fn report(rows: &[LearnerRow], args: &CompareArgs) -> String {
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".into());
    let mut text = format!(
        "# Learners compared\n\n{} on `{}`, seeds {} to {}, each learner's own episode count{}; {}.\n\n",
        crate::plots::seeds(args.seeds),
        args.terrain,
        args.first_seed,
        args.first_seed + args.seeds as u64 - 1,
        match &args.design {
            Some(d) => format!(", the design {}", d.display()),
            None => ", the default design".into(),
        },
        crate::reproduce::machine(),
    );
    text += "Stable: every later 100 episodes with at most 2 falls (ours); the paper's: the 100-episode mean of the actions survived, over the seeds, at least 99 from then on (its Figure 21). Probe: single actions in place of the greedy one along its walk, each followed by 20 greedy decisions, that fall. Walks: falls of each final table walked at epsilon 0.05, the table fixed.\n\n";
    text += "| learner | episodes | seeds stable and walking | mean episode to stable | the paper's measure | falls in training | probe: fatal % mean (max) | walks at 0.05: falls mean (max) | actions per metre | pace (m/min) | physics steps per decision | training (s) | tests (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in rows {
        text += &format!(
            "| {} ({}) | {} | {} of {} | {} | {} | {} | {:.1} ({:.1}) | {:.1} ({}) | {} | {} | {} | {:.0} | {} |\n",
            r.label,
            r.learner,
            r.episodes,
            r.seeds_stable_walking,
            r.seeds,
            or_dash(r.mean_episode_to_stable.map(|e| format!("{e:.0}"))),
            or_dash(r.paper_stable_from.map(|e| e.to_string())),
            r.falls_in_training,
            r.probe_fatal_percent_mean,
            r.probe_fatal_percent_max,
            r.walk_falls_mean,
            r.walk_falls_max,
            or_dash(r.actions_per_metre.map(|a| format!("{a:.0}"))),
            or_dash(r.walking_pace_m_per_min.map(|p| format!("{p:.2}"))),
            or_dash(r.physics_steps_per_decision.map(|p| format!("{p:.1}"))),
            r.seed_seconds,
            tests_time(r),
        );
    }
    let training: f64 = rows.iter().map(|r| r.seed_seconds).sum();
    let tests: f64 = rows.iter().map(|r| r.test_seconds).sum();
    let untimed: usize = rows.iter().map(|r| r.per_seed.len() - r.tests_timed).sum();
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    text += &format!(
        "\nTime, each seed's and table's summed: training {training:.0} s, tests {tests:.0} s{}; on {threads} threads about {:.1} hours.\n",
        if untimed > 0 {
            format!(" ({untimed} tables' tests untimed, cached before their time was kept)")
        } else {
            String::new()
        },
        (training + tests) / threads as f64 / 3600.0,
    );
    text += "\n![learning curves](learning_curves.png)\n";
    text
}
