//! `biped train` and `biped eval`: the training pipeline over the learner
//! crate. Seeds run in parallel; each checkpoints atomically and a run
//! resumes from its checkpoints bit for bit.

use crate::commands::{model_files, print};
use crate::plots;
use crate::summary::{
    self, BaselineSeed, BaselineSummary, FirstWindow, LastWindow, MeanSummary, RunSummary,
    SeedSummary, StableWindow, WalkWindow,
};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use learner::config::{RewardKind, Scenario, TrainConfig};
use learner::episode::{EpisodeRecord, Metrics, Policy};
use learner::qfile::{write_atomic, QFile};
use learner::task::Task;
use learner::train::{greedy_stable_from, run_policy, train_seed, walked, GreedyCheck, SeedRun};
use learner::walk::{episodes_to_stable, WalkMetrics, WalkRecord};
use rayon::prelude::*;
use robot::{Robot, Terrain};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

/// Episodes the summary's windows span (the paper's "last 100").
const WINDOW: usize = 100;

/// Falls a window may have for walking to count as stable: 2%.
const STABLE_FALLS: usize = 2;

/// Options of `biped train`: flags override `--config`, which overrides the defaults.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// Output directory (created; refused if it holds another run unless --resume).
    #[arg(long)]
    out: PathBuf,
    /// TOML file with any parameters of config.toml (see README).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Continue the run in --out from its checkpoints.
    #[arg(long)]
    resume: bool,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Task: balance (one leg) or walk (the gait).
    #[arg(long)]
    scenario: Option<String>,
    /// Reward: discrete (eq. 3) or continuous (eq. 4).
    #[arg(long)]
    reward: Option<String>,
    /// Episodes per seed.
    #[arg(long)]
    episodes: Option<usize>,
    /// Actions per episode at most.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Independent runs.
    #[arg(long)]
    seeds: Option<usize>,
    /// First seed.
    #[arg(long)]
    first_seed: Option<u64>,
    /// Learning rate, in (0, 1].
    #[arg(long, allow_negative_numbers = true)]
    alpha: Option<f64>,
    /// Discount, in [0, 1).
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f64>,
    /// Temperature T of eq. (5), in episodes (with `exploration = "logistic"`).
    #[arg(long, allow_negative_numbers = true)]
    temperature: Option<f64>,
    /// The value every Q-table entry starts from (without --init-q).
    #[arg(long, allow_negative_numbers = true)]
    initial_q: Option<f64>,
    /// Terrain: plain, seesaw, slope:DEG or an MJCF file.
    #[arg(long)]
    terrain: Option<String>,
    /// Walking: how far the hips lead the stance foot while the free foot
    /// swings (m; the gait's `shift_m`). 0.01 makes the seesaw learnable.
    #[arg(long, allow_negative_numbers = true)]
    shift_m: Option<f64>,
    /// Mass carried on the torso's back (kg): the paper's item is 0.2.
    #[arg(long, allow_negative_numbers = true)]
    payload_kg: Option<f64>,
    /// Start every seed from this Q-table (qtables/seed-NNNN.json) instead of a table filled with --initial-q.
    #[arg(long)]
    init_q: Option<PathBuf>,
    /// Where to learn: the simulation, or the real robot (or `biped
    /// emulate`) through --servo-port and --sensor-port, one seed, one
    /// episode after another (see docs/HARDWARE.md).
    #[arg(long, value_enum, default_value_t = BackendArg::Sim)]
    backend: BackendArg,
    #[command(flatten)]
    link: crate::hardware_cli::LinkArgs,
}

impl TrainArgs {
    /// The scenario's and reward's defaults, then the file, then the
    /// flags; validated.
    fn resolve(&self) -> Result<TrainConfig> {
        let file: toml::Table = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?
            }
            None => toml::Table::new(),
        };
        let named = |flag: &Option<String>, key: &str| -> Option<String> {
            flag.clone()
                .or_else(|| file.get(key).and_then(|v| v.as_str()).map(String::from))
        };
        let scenario = named(&self.scenario, "scenario")
            .map_or(Ok(Scenario::Balance), |s| s.parse::<Scenario>())
            .map_err(anyhow::Error::msg)?;
        let reward = named(&self.reward, "reward")
            .map_or(Ok(RewardKind::Continuous), |s| s.parse::<RewardKind>())
            .map_err(anyhow::Error::msg)?;
        let mut merged = toml::Table::try_from(TrainConfig::defaults_for(scenario, reward))
            .context("serialising the defaults")?;
        overlay(&mut merged, file);
        let source = self
            .config
            .as_ref()
            .map_or("the defaults".to_string(), |p| p.display().to_string());
        let mut config: TrainConfig = merged
            .try_into()
            .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        config.scenario = scenario;
        config.reward = reward;
        macro_rules! set {
            ($($flag:ident => $field:expr),+) => { $(if let Some(v) = &self.$flag { $field = v.clone(); })+ };
        }
        set!(episodes => config.episodes, max_steps => config.max_steps, seeds => config.seeds,
             first_seed => config.first_seed, alpha => config.alpha, gamma => config.gamma,
             temperature => config.temperature, initial_q => config.initial_q,
             terrain => config.terrain, payload_kg => config.robot.payload_kg,
             shift_m => config.gait.shift_m);
        if let Some(path) = &self.init_q {
            config.init_q = Some(path.clone());
        }
        config.validate()?;
        if let Some(path) = &config.init_q {
            // Refused before anything is written.
            QFile::load(path, &config.encoder()).context("--init-q")?;
        }
        Ok(config)
    }
}

/// Puts `over`'s keys into `base`, table into table.
fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(more)) => overlay(inner, more),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// What a seed's checkpoint file holds.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    qtable: QFile,
    records: Vec<EpisodeRecord>,
    /// The random policy on the last window's episodes, once learning is done.
    random: Option<Vec<EpisodeRecord>>,
    /// The walking gait without balance actions on the same episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    open_loop: Option<Vec<EpisodeRecord>>,
    /// Walking: the greedy checks so far.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    greedy: Vec<GreedyCheck>,
    /// Wall time spent on this seed (s), summed over every invocation
    /// that learned or ran its baselines.
    #[serde(default)]
    seconds: f64,
}

/// The files of a run directory.
struct RunDir(PathBuf);

impl RunDir {
    fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }
    fn checkpoint(&self, seed: u64) -> PathBuf {
        self.0
            .join("checkpoints")
            .join(format!("seed-{seed:04}.json"))
    }
    fn qtable(&self, seed: u64) -> PathBuf {
        self.0.join("qtables").join(format!("seed-{seed:04}.json"))
    }
    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Creates the directory for a new run, or checks that `--resume` meets
    /// the same configuration.
    fn prepare(&self, config: &TrainConfig, resume: bool) -> Result<()> {
        let stored = self.config();
        if stored.exists() {
            if !resume {
                bail!(
                    "{} holds a run already: pass --resume to continue it, or choose another --out",
                    self.0.display()
                );
            }
            let text = std::fs::read_to_string(&stored)
                .with_context(|| format!("reading {}", stored.display()))?;
            let before: TrainConfig =
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", stored.display()))?;
            if &before != config {
                let differing = differing_fields(&before, config);
                bail!(
                    "{}: the run was started with other parameters ({}); resume it with the same ones, or choose another --out",
                    stored.display(),
                    differing.join(", ")
                );
            }
        } else if !resume
            && self.0.exists()
            && std::fs::read_dir(&self.0)
                .with_context(|| format!("reading {}", self.0.display()))?
                .next()
                .is_some()
        {
            bail!(
                "{} exists and is not empty: choose another --out",
                self.0.display()
            );
        }
        for dir in ["checkpoints", "qtables"] {
            std::fs::create_dir_all(self.0.join(dir))
                .with_context(|| format!("creating {}", self.0.join(dir).display()))?;
        }
        let text = toml::to_string(config).context("serialising the configuration")?;
        write_atomic(&stored, text.as_bytes())
            .with_context(|| format!("writing {}", stored.display()))
    }

    fn load_checkpoint(&self, seed: u64, scenario: &Task) -> Result<Option<Checkpoint>> {
        let path = self.checkpoint(seed);
        if !path.exists() {
            return Ok(None);
        }
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {name}"))?;
        let mut value: Value = serde_json::from_str(&text).with_context(|| {
            format!("{name}: not a complete checkpoint (truncated or corrupt?)")
        })?;
        let table = value
            .get_mut("qtable")
            .map(Value::take)
            .with_context(|| format!("{name}: no `qtable`"))?;
        let qtable = QFile::parse(&table.to_string(), &name, &scenario.encoder())?;
        let records = serde_json::from_value(value["records"].take());
        let random = serde_json::from_value(value["random"].take());
        let open_loop = serde_json::from_value(value["open_loop"].take());
        let greedy = match value["greedy"].take() {
            Value::Null => Ok(Vec::new()),
            checks => serde_json::from_value(checks),
        };
        let seconds = value["seconds"].as_f64().unwrap_or(0.0);
        let (Ok(records), Ok(random), Ok(open_loop), Ok(greedy)) =
            (records, random, open_loop, greedy)
        else {
            bail!("{name}: not a complete checkpoint (its episodes are unreadable)");
        };
        Ok(Some(Checkpoint {
            qtable,
            records,
            random,
            open_loop,
            greedy,
            seconds,
        }))
    }

    fn save_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        let path = self.checkpoint(checkpoint.qtable.seed);
        let text = serde_json::to_string(checkpoint)?;
        write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
    }
}

fn differing_fields(a: &TrainConfig, b: &TrainConfig) -> Vec<String> {
    let (a, b) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let mut fields = Vec::new();
    fn walk(prefix: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                for (key, value) in x {
                    let name = if prefix.is_empty() {
                        key.clone()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    walk(&name, value, y.get(key).unwrap_or(&Value::Null), out);
                }
            }
            _ if a != b => out.push(format!("{prefix}: {a} then, {b} now")),
            _ => {}
        }
    }
    walk("", &a, &b, &mut fields);
    fields
}

/// Builds the scenario's robot and start states.
fn scenario_for(config: &TrainConfig) -> Result<Task> {
    let terrain: Terrain = config.terrain.parse().map_err(anyhow::Error::msg)?;
    let robot = Robot::load(&model_files(), &terrain, config.robot.clone())?;
    Ok(Task::new(config, &robot)?)
}

/// The episodes of the last window of a run of `episodes`.
fn last_window(episodes: usize) -> std::ops::Range<usize> {
    episodes.saturating_sub(WINDOW)..episodes
}

/// The random policy on the seed's last window of episodes (its start
/// postures are those the learner met there); with `open_loop`, the
/// walking gait without balance actions instead.
fn baseline(
    scenario: &Task,
    config: &TrainConfig,
    seed: u64,
    open_loop: bool,
) -> Result<Vec<EpisodeRecord>> {
    let unused = learner::QTable::zeros(
        scenario.encoder().state_count(),
        robot::actions::ACTION_COUNT,
    );
    Ok(run_policy(
        scenario,
        &unused,
        Policy::Random,
        config,
        seed,
        last_window(config.episodes),
        open_loop,
    )?)
}

fn random_baseline(scenario: &Task, config: &TrainConfig, seed: u64) -> Result<Vec<EpisodeRecord>> {
    baseline(scenario, config, seed, false)
}

/// The open-loop gait's episodes, for walking only.
fn open_loop_baseline(
    scenario: &Task,
    config: &TrainConfig,
    seed: u64,
) -> Result<Option<Vec<EpisodeRecord>>> {
    match scenario {
        Task::Balance(_) => Ok(None),
        Task::Walk(_) => baseline(scenario, config, seed, true).map(Some),
    }
}

/// A seed's run before its first episode: every value `initial_q`, or the `init_q` table.
fn fresh_run(config: &TrainConfig, seed: u64, scenario: &Task) -> Result<SeedRun> {
    let mut run = SeedRun::new(seed, scenario, config.initial_q);
    if let Some(path) = &config.init_q {
        run.table = QFile::load(path, &scenario.encoder())
            .context("--init-q")?
            .table();
    }
    Ok(run)
}

/// One seed: resume or start, learn with checkpoints, then the baseline.
fn run_seed(
    dir: &RunDir,
    config: &TrainConfig,
    scenario: Task,
    seed: u64,
    record_zmp: bool,
    bar: &ProgressBar,
) -> Result<(Checkpoint, usize)> {
    let encoder = scenario.encoder();
    let mut run = fresh_run(config, seed, &scenario)?;
    let (mut random, mut open_loop, mut earlier_s) = (None, None, 0.0);
    if let Some(checkpoint) = dir.load_checkpoint(seed, &scenario)? {
        run.table = checkpoint.qtable.table();
        run.records = checkpoint.records;
        run.greedy = checkpoint.greedy;
        random = checkpoint.random;
        open_loop = checkpoint.open_loop;
        earlier_s = checkpoint.seconds;
    }
    let started = Instant::now();
    bar.inc(run.records.len() as u64 + random.as_ref().map_or(0, |r| r.len() as u64));
    let mut actions = 0;
    let checkpoint = |run: &SeedRun, random, open_loop| Checkpoint {
        qtable: QFile::new(&run.table, &encoder, config, run.seed, run.records.len()),
        records: run.records.clone(),
        random,
        open_loop,
        greedy: run.greedy.clone(),
        seconds: earlier_s + started.elapsed().as_secs_f64(),
    };
    train_seed(
        &scenario,
        config,
        &mut run,
        record_zmp,
        |run| -> Result<()> {
            bar.inc(1);
            actions += run.records.last().map_or(0, |r| r.steps);
            if run.records.len() % config.checkpoint_every == 0 {
                dir.save_checkpoint(&checkpoint(run, None, None))?;
            }
            Ok(())
        },
    )?;
    let random = match random {
        Some(done) => done,
        None => {
            let records = random_baseline(&scenario, config, seed)?;
            bar.inc(records.len() as u64);
            actions += records.iter().map(|r| r.steps).sum::<usize>();
            records
        }
    };
    if open_loop.is_none() {
        open_loop = open_loop_baseline(&scenario, config, seed)?;
    }
    let done = checkpoint(&run, Some(random), open_loop);
    dir.save_checkpoint(&done)?;
    done.qtable.save(&dir.qtable(seed))?;
    Ok((done, actions))
}

/// `biped train --backend hardware`: one seed learning on the robot, an
/// episode at a time, each checkpointed; a fall stops the run, to be
/// resumed with `--resume` once the robot stands again.
fn train_on_hardware(args: &TrainArgs, config: &TrainConfig, dir: &RunDir) -> Result<()> {
    if config.seeds != 1 {
        bail!(
            "--seeds {}: the robot learns one seed at a time; pass --seeds 1",
            config.seeds
        );
    }
    let seed = config.first_seed;
    let task = scenario_for(config)?;
    let encoder = task.encoder();
    let mut run = fresh_run(config, seed, &task)?;
    let mut earlier_s = 0.0;
    if let Some(checkpoint) = dir.load_checkpoint(seed, &task)? {
        run.table = checkpoint.qtable.table();
        run.records = checkpoint.records;
        earlier_s = checkpoint.seconds;
    }
    let mut robot = args.link.connect(config.robot.control_interval_s)?;
    let started = Instant::now();
    while run.records.len() < config.episodes {
        let episode = run.records.len();
        let policy = config.learning_policy(episode);
        let record = task.run_on(
            &mut robot,
            &mut run.table,
            policy,
            config,
            (seed, episode),
            true,
        )?;
        let fell = record.fell;
        run.records.push(record);
        let qtable = QFile::new(&run.table, &encoder, config, seed, run.records.len());
        dir.save_checkpoint(&Checkpoint {
            qtable,
            records: run.records.clone(),
            random: None,
            open_loop: None,
            greedy: Vec::new(),
            seconds: earlier_s + started.elapsed().as_secs_f64(),
        })?;
        eprintln!(
            "episode {episode}: {} actions{}",
            run.records[episode].steps,
            if fell { ", fell" } else { "" }
        );
        if fell && run.records.len() < config.episodes {
            bail!(
                "the robot fell in episode {episode}: stand it up and continue with --resume (its table and episodes are saved in {})",
                dir.0.display()
            );
        }
    }
    // The baseline runs in simulation, on the same start postures.
    let random = random_baseline(&task, config, seed)?;
    let done = Checkpoint {
        qtable: QFile::new(&run.table, &encoder, config, seed, run.records.len()),
        records: run.records,
        random: Some(random),
        open_loop: None,
        greedy: Vec::new(),
        seconds: earlier_s + started.elapsed().as_secs_f64(),
    };
    dir.save_checkpoint(&done)?;
    done.qtable.save(&dir.qtable(seed))?;
    let actions: usize = done.records.iter().map(|r| r.steps).sum();
    let elapsed = started.elapsed().as_secs_f64();
    write_outputs(
        dir,
        config,
        &[done],
        elapsed,
        actions as f64 / elapsed.max(1e-9),
    )?;
    println!(
        "learned {} episodes on the robot; results in {}",
        config.episodes,
        dir.0.display()
    );
    Ok(())
}

/// `biped train`.
pub fn train(args: &TrainArgs) -> Result<()> {
    let config = args.resolve()?;
    if config.scenario == Scenario::Walk && config.terrain != "plain" && config.gait.shift_m == 0.0
    {
        eprintln!(
            "note: walking on `{}` with no hip lead (--shift-m 0): on tilted ground the robot stands tilted with it, and the seesaw and 2.5-degree slopes were learned only with --shift-m 0.01 (README, walking section)",
            config.terrain
        );
    }
    let dir = RunDir(args.out.clone());
    dir.prepare(&config, args.resume)?;
    if args.backend == BackendArg::Hardware {
        return train_on_hardware(args, &config, &dir);
    }
    let threads = match args.threads {
        Some(0) => bail!("--threads 0: expected at least one thread"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
    let per_seed = config.episodes + last_window(config.episodes).len();
    let bar = ProgressBar::new((per_seed * config.seeds) as u64).with_style(
        ProgressStyle::with_template(
            "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes (eta {eta})",
        )
        .expect("a valid template"),
    );
    bar.set_message(format!("{} seeds", config.seeds));
    let started = Instant::now();
    // One model and one set of settled starts for the run, a copy for
    // each seed (MuJoCo loads one model at a time, under a lock).
    let task = scenario_for(&config)?;
    let seeds: Vec<(u64, Task)> = config.seed_list().map(|s| (s, task.clone())).collect();
    let results: Vec<(Checkpoint, usize)> = pool.install(|| {
        seeds
            .into_par_iter()
            .map(|(seed, task)| {
                run_seed(&dir, &config, task, seed, seed == config.first_seed, &bar)
            })
            .collect::<Result<_>>()
    })?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let actions: usize = results.iter().map(|(_, a)| a).sum();
    let runs: Vec<Checkpoint> = results.into_iter().map(|(c, _)| c).collect();
    write_outputs(
        &dir,
        &config,
        &runs,
        elapsed,
        actions as f64 / elapsed.max(1e-9),
    )?;
    println!(
        "trained {} seeds x {} episodes in {:.0} s ({:.0} actions/s); results in {}",
        config.seeds,
        config.episodes,
        elapsed,
        actions as f64 / elapsed.max(1e-9),
        dir.0.display()
    );
    println!("  summary: {}", dir.file("summary.json").display());
    for figure in figures(config.scenario) {
        println!("  figure:  {}", dir.file(figure).display());
    }
    Ok(())
}

/// The PNG files `biped train` writes for a scenario.
fn figures(scenario: Scenario) -> &'static [&'static str] {
    match scenario {
        Scenario::Balance => &[
            "zmp_all_episodes.png",
            "zmp_last_5_episodes.png",
            "learning_curve.png",
        ],
        Scenario::Walk => &["learning_curve.png", "greedy_checks.png"],
    }
}

/// The run's summary from its seeds' checkpoints.
fn run_summary(
    config: &TrainConfig,
    runs: &[Checkpoint],
    elapsed_s: f64,
    actions_per_s: f64,
) -> RunSummary {
    let steps = config.max_steps;
    let step_m = config.gait.step_m;
    let first = 0..WINDOW.min(config.episodes);
    let last = last_window(config.episodes);
    let walking = config.scenario == Scenario::Walk;
    let walk_of = |records: &[EpisodeRecord]| WalkWindow::of(records, step_m);
    let per_seed: Vec<SeedSummary> = runs
        .iter()
        .map(|run| {
            let records = &run.records;
            let window = &records[last.clone()];
            let mut seed = SeedSummary {
                seed: run.qtable.seed,
                last: LastWindow::of(&Metrics::of(window, steps)),
                first: FirstWindow::of(&Metrics::of(&records[first.clone()], steps)),
                walk: walk_of(window),
                walks_last_100: None,
                episodes_to_stable: None,
                greedy_stable_from: None,
                greedy_last_steps: None,
                greedy_last_distance_m: None,
            };
            if walking {
                // The window as one walk, judged as a greedy check is: a
                // seed standing still or walking in place does not count.
                let together = WalkRecord {
                    cycles: window.iter().filter_map(|r| r.walk).map(|w| w.cycles).sum(),
                    distance_m: window
                        .iter()
                        .filter_map(|r| r.walk)
                        .map(|w| w.distance_m)
                        .sum(),
                    ..WalkRecord::default()
                };
                let actions: usize = window.iter().map(|r| r.steps).sum();
                let last_check = run.greedy.last().map(|c| &c.record);
                seed.walks_last_100 = Some(together.walks(actions, step_m));
                seed.episodes_to_stable = episodes_to_stable(records, WINDOW, STABLE_FALLS);
                seed.greedy_stable_from = greedy_stable_from(&run.greedy, steps, step_m);
                seed.greedy_last_steps = last_check.map(|r| r.steps);
                seed.greedy_last_distance_m = last_check.and_then(|r| r.walk).map(|w| w.distance_m);
            }
            seed
        })
        .collect();
    let baseline = |records: Option<&[EpisodeRecord]>, seed: u64| {
        let records = records.unwrap_or_default();
        BaselineSeed {
            seed,
            last: LastWindow::of(&Metrics::of(records, steps)),
            walk: walk_of(records),
        }
    };
    let random = BaselineSummary::of(
        runs.iter()
            .map(|run| baseline(run.random.as_deref(), run.qtable.seed))
            .collect(),
    );
    let open_loop = walking.then(|| {
        BaselineSummary::of(
            runs.iter()
                .map(|run| baseline(run.open_loop.as_deref(), run.qtable.seed))
                .collect(),
        )
    });
    let count = |keep: fn(&SeedSummary) -> bool| {
        walking.then(|| per_seed.iter().filter(|s| keep(s)).count())
    };
    let mean_of =
        |field: fn(&SeedSummary) -> Option<f64>| summary::mean(per_seed.iter().filter_map(field));
    let mean = MeanSummary {
        last: LastWindow::mean(per_seed.iter().map(|s| &s.last)),
        first: FirstWindow::mean(per_seed.iter().map(|s| &s.first)),
        walk: WalkWindow::mean(per_seed.iter().map(|s| &s.walk)),
        falls_last_100_max: per_seed
            .iter()
            .map(|s| s.last.falls_last_100)
            .max()
            .unwrap_or(0),
        episodes_to_stable: mean_of(|s| s.episodes_to_stable.map(|e| e as f64)),
        greedy_stable_from: mean_of(|s| s.greedy_stable_from.map(|e| e as f64)),
        greedy_last_steps: mean_of(|s| s.greedy_last_steps.map(|e| e as f64)),
        greedy_last_distance_m: mean_of(|s| s.greedy_last_distance_m),
        seeds_stable: count(|s| s.episodes_to_stable.is_some()),
        seeds_stable_walking: count(|s| s.stable_walking_from().is_some()),
        seeds_greedy_stable: count(|s| s.greedy_stable_from.is_some()),
    };
    RunSummary {
        scenario: config.scenario,
        reward: config.reward,
        terrain: config.terrain.clone(),
        payload_kg: config.robot.payload_kg,
        episodes: config.episodes,
        max_steps: config.max_steps,
        seeds: config.seeds,
        window_episodes: last.len(),
        elapsed_s,
        actions_per_s,
        seed_seconds_total: runs.iter().map(|r| r.seconds).sum(),
        threads: rayon::current_num_threads(),
        mean,
        random_policy: random,
        per_seed,
        greedy_check_every: walking.then_some(config.checkpoint_every),
        stable_window: walking.then_some(StableWindow {
            episodes: WINDOW,
            falls_at_most: STABLE_FALLS,
        }),
        open_loop,
    }
}

fn write_outputs(
    dir: &RunDir,
    config: &TrainConfig,
    runs: &[Checkpoint],
    elapsed_s: f64,
    actions_per_s: f64,
) -> Result<()> {
    let steps = config.max_steps;
    write_atomic(
        &dir.file("summary.json"),
        serde_json::to_string_pretty(&run_summary(config, runs, elapsed_s, actions_per_s))?
            .as_bytes(),
    )?;
    let mut csv = String::from(
        "seed,episode,start,steps,fell,return,steps_to_center,stay_fraction,distance_m,cycles,seconds,max_board_tilt_deg,finished\n",
    );
    for run in runs {
        for (episode, r) in run.records.iter().enumerate() {
            let walk = r.walk.map_or(",,,,".into(), |w| {
                format!(
                    "{},{},{},{},{}",
                    w.distance_m, w.cycles, w.seconds, w.max_board_tilt_deg, w.finished
                )
            });
            csv += &format!(
                "{},{episode},{},{},{},{},{},{},{walk}\n",
                run.qtable.seed,
                r.start,
                r.steps,
                r.fell,
                r.total_reward,
                r.steps_to_center.map_or(String::new(), |s| s.to_string()),
                r.stay_fraction(steps)
                    .map_or(String::new(), |s| s.to_string()),
            );
        }
    }
    write_atomic(&dir.file("episodes.csv"), csv.as_bytes())?;
    if config.scenario == Scenario::Walk {
        let mut csv =
            String::from("seed,episodes_learned,steps,fell,cycles,distance_m,seconds,walked\n");
        for run in runs {
            for check in &run.greedy {
                let walk = check.record.walk.unwrap_or_default();
                csv += &format!(
                    "{},{},{},{},{},{},{},{}\n",
                    run.qtable.seed,
                    check.episodes,
                    check.record.steps,
                    check.record.fell,
                    walk.cycles,
                    walk.distance_m,
                    walk.seconds,
                    walked(check, steps, config.gait.step_m)
                );
            }
        }
        write_atomic(&dir.file("greedy_checks.csv"), csv.as_bytes())?;
    }
    let shown = runs
        .iter()
        .find(|r| r.records.iter().any(|e| !e.zmp.is_empty()))
        .unwrap_or(&runs[0]);
    let mut zmp = String::from("seed,episode,step,forward_mm,right_mm\n");
    for (episode, r) in shown.records.iter().enumerate() {
        for (step, z) in r.zmp.iter().enumerate() {
            zmp += &format!(
                "{},{episode},{step},{:.3},{:.3}\n",
                shown.qtable.seed,
                z.forward * 1e3,
                z.right * 1e3
            );
        }
    }
    write_atomic(&dir.file("zmp.csv"), zmp.as_bytes())?;
    let payload = if config.robot.payload_kg > 0.0 {
        format!(", carrying {} kg", config.robot.payload_kg)
    } else {
        String::new()
    };
    let curves: Vec<&[EpisodeRecord]> = runs.iter().map(|r| r.records.as_slice()).collect();
    let (terrain, reward, seeds) = (&config.terrain, config.reward, plots::seeds(runs.len()));
    if config.scenario == Scenario::Walk {
        // The paper's Figures 19 and 20 (plain) or 22 and 23 (seesaw).
        let title = format!("Walking on {terrain}, {reward} reward{payload}: {seeds}");
        let panels = [plots::SURVIVED, plots::FELL, plots::DISTANCE];
        plots::learning_curve(
            &dir.file("learning_curve.png"),
            &title,
            &curves,
            steps,
            &panels,
        )?;
        let checks: Vec<&[GreedyCheck]> = runs.iter().map(|r| r.greedy.as_slice()).collect();
        let title = format!("Greedy walks during learning, {reward} on {terrain}: {seeds}");
        plots::greedy_curve(&dir.file("greedy_checks.png"), &title, &checks, steps)?;
        return Ok(());
    }
    let (all_fig, last_fig) = if config.robot.payload_kg > 0.0 {
        (17, 18)
    } else {
        (15, 16)
    };
    let episodes = &shown.records;
    plots::zmp_scatter(
        &dir.file("zmp_all_episodes.png"),
        &format!(
            "ZMP over all {} episodes, seed {}{payload} (paper Fig. {all_fig})",
            episodes.len(),
            shown.qtable.seed
        ),
        episodes,
        false,
    )?;
    let tail = &episodes[episodes.len().saturating_sub(5)..];
    plots::zmp_scatter(
        &dir.file("zmp_last_5_episodes.png"),
        &format!(
            "ZMP in the last {} episodes, seed {}{payload} (paper Fig. {last_fig})",
            tail.len(),
            shown.qtable.seed
        ),
        tail,
        true,
    )?;
    plots::learning_curve(
        &dir.file("learning_curve.png"),
        &format!(
            "One-leg balance, {} reward{payload}: {}",
            config.reward, seeds
        ),
        &curves,
        steps,
        &[plots::TO_CENTER, plots::FELL],
    )?;
    Ok(())
}

/// Options of `biped eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// A Q-table file written by `biped train` (qtables/seed-NNNN.json).
    #[arg(long)]
    q: PathBuf,
    /// Episodes to run greedily.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the start postures (and of the random baseline).
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
    /// Terrain (default: the one the table was learned on).
    #[arg(long)]
    terrain: Option<String>,
    /// Mass carried on the torso's back (default: the table's).
    #[arg(long, allow_negative_numbers = true)]
    payload_kg: Option<f64>,
    /// Actions per episode at most (default: the table's).
    #[arg(long)]
    steps: Option<usize>,
    /// Walking: the gait's hip lead `shift_m` (m; default: the table's).
    #[arg(long, allow_negative_numbers = true)]
    shift_m: Option<f64>,
    /// Probability of a random action at each decision, as a training run
    /// takes them (0: the table's best action always). Shows how far the
    /// learned behaviour tolerates exploration: the fall rate a training
    /// run with this epsilon cannot go below.
    #[arg(long, default_value_t = 0.0)]
    epsilon: f64,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
    /// Where the table runs: the simulation, or the real robot (or
    /// `biped emulate`) through --servo-port and --sensor-port.
    #[arg(long, value_enum, default_value_t = BackendArg::Sim)]
    backend: BackendArg,
    #[command(flatten)]
    link: crate::hardware_cli::LinkArgs,
}

/// Where `biped eval` runs a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum BackendArg {
    /// The MuJoCo simulation.
    Sim,
    /// The Dynamixel servo bus and the foot-sensor link.
    Hardware,
}

/// Runs the table with `policy` on the real robot (or the emulator), from the
/// same start postures as in simulation, until the episodes are done or
/// the robot falls (a fallen robot must be stood up by hand).
fn eval_on_hardware(
    args: &EvalArgs,
    config: &TrainConfig,
    task: &Task,
    table: &learner::QTable,
    policy: Policy,
    episodes: usize,
) -> Result<Vec<EpisodeRecord>> {
    let mut robot = args.link.connect(config.robot.control_interval_s)?;
    let mut records = Vec::new();
    for episode in 0..episodes {
        let record = task.run_on(
            &mut robot,
            &mut table.clone(),
            policy,
            config,
            (args.seed, episode),
            false,
        )?;
        let fell = record.fell;
        records.push(record);
        if fell {
            eprintln!(
                "the robot fell in episode {episode}: stopped after {} episodes",
                records.len()
            );
            break;
        }
    }
    Ok(records)
}

/// `biped eval`: a saved table, greedily, against the random policy on the
/// same start postures.
pub fn eval(args: &EvalArgs) -> Result<()> {
    let evaluation = evaluate(args)?;
    print(args.json, &evaluation.json, || evaluation.text);
    Ok(())
}

/// What `biped eval` found.
pub struct Evaluation {
    /// The report, as `--json` prints it.
    pub json: Value,
    /// The report as text.
    pub text: String,
    /// The table's episodes (one for a greedy walk).
    pub episodes: Vec<EpisodeRecord>,
    /// The configuration they ran with (the table's, with the flags applied).
    pub config: TrainConfig,
}

/// The measures of a window of `biped eval`'s episodes, keyed `*_all`.
fn window_json(metrics: &Metrics) -> Value {
    json!({
        "falls_all": metrics.falls,
        "steps_to_center_all": metrics.steps_to_center,
        "stay_fraction_all": metrics.stay_fraction,
        "stay_fraction_reached_all": metrics.stay_fraction_reached,
        "mean_return_all": metrics.mean_return,
    })
}

/// What `biped eval` reports, as JSON and as text, and the episodes.
pub fn evaluate(args: &EvalArgs) -> Result<Evaluation> {
    if args.episodes == 0 {
        bail!("--episodes 0: expected at least one episode");
    }
    if !(0.0..=1.0).contains(&args.epsilon) {
        bail!(
            "--epsilon {}: expected a probability in [0, 1]",
            args.epsilon
        );
    }
    let file = QFile::load_any(&args.q)?;
    let mut config = file.config.clone();
    if let Some(t) = &args.terrain {
        config.terrain = t.clone();
    }
    if let Some(p) = args.payload_kg {
        config.robot.payload_kg = p;
    }
    if let Some(n) = args.steps {
        config.max_steps = n;
    }
    if let Some(shift) = args.shift_m {
        config.gait.shift_m = shift;
    }
    config.validate()?;
    // A greedy walk is the same every time: one episode tells it all.
    let episodes = match config.scenario {
        Scenario::Walk if args.epsilon == 0.0 => 1,
        _ => args.episodes,
    };
    let policy = if args.epsilon > 0.0 {
        Policy::Explore {
            epsilon: args.epsilon,
        }
    } else {
        Policy::Greedy
    };
    let scenario = scenario_for(&config)?;
    let table = file.table();
    let greedy = match args.backend {
        BackendArg::Sim => run_policy(
            &scenario,
            &table,
            policy,
            &config,
            args.seed,
            0..episodes,
            false,
        )?,
        BackendArg::Hardware => {
            eval_on_hardware(args, &config, &scenario, &table, policy, episodes)?
        }
    };
    // The baseline runs in simulation, on the same start postures.
    let random = run_policy(
        &scenario,
        &table,
        Policy::Random,
        &config,
        args.seed,
        0..greedy.len(),
        false,
    )?;
    let (g, r) = (
        Metrics::of(&greedy, config.max_steps),
        Metrics::of(&random, config.max_steps),
    );
    let mut value = json!({
        "q": args.q,
        "scenario": config.scenario.to_string(),
        "terrain": config.terrain,
        "payload_kg": config.robot.payload_kg,
        "episodes": greedy.len(),
        "backend": format!("{:?}", args.backend).to_lowercase(),
        "epsilon": args.epsilon,
        "greedy": window_json(&g),
        "greedy_episodes": greedy,
        "random_policy": window_json(&r),
    });
    let done = |json, text| Evaluation {
        json,
        text,
        episodes: greedy.clone(),
        config: config.clone(),
    };
    if let (Some(walked), Some(w)) = (greedy.first(), WalkMetrics::of(&greedy)) {
        value["steps"] = json!(walked.steps);
        value["fell"] = json!(walked.fell);
        let finished = walked.walk.is_some_and(|w| w.finished);
        value["finished"] = json!(finished);
        value["distance_m"] = json!(w.distance_m);
        value["speed_m_per_min"] = json!(w.speed_m_per_min);
        value["max_board_tilt_deg"] = json!(w.max_board_tilt_deg);
        let record = walked.walk.unwrap_or_default();
        if args.backend == BackendArg::Hardware {
            value["distance_from"] =
                json!("the gait: two steps a cycle (the robot has no position sensor)");
        }
        value["board_swing_deg"] = json!(record.board_swing_deg);
        value["crossed_pivot"] = json!(record.crossed_pivot);
        let random_walk = serde_json::to_value(WalkWindow::of(&random, config.gait.step_m))?;
        if let (Value::Object(to), Value::Object(from)) = (&mut value["random_policy"], random_walk)
        {
            to.extend(from);
        }
        if greedy.len() > 1 {
            value["falls"] = json!(g.falls);
            let text = format!(
                "{} walks on {} with epsilon {}: {} fell; {:.1} actions, {:.3} m at {:.2} m/min per walk\nrandom policy: {} fell, {:.3} m",
                greedy.len(),
                config.terrain,
                args.epsilon,
                g.falls,
                greedy.iter().map(|e| e.steps as f64).sum::<f64>() / greedy.len() as f64,
                w.distance_m,
                w.speed_m_per_min,
                r.falls,
                WalkMetrics::of(&random).map_or(0.0, |m| m.distance_m)
            );
            return Ok(done(value, text));
        }
        let text = format!(
                "walked greedily on {} for {} actions{}: {:.3} m at {:.2} m/min, seesaw tilt up to {:.1} deg (swung {:.1} deg, {} the pivot)\nrandom policy: {:.3} m",
                config.terrain,
                walked.steps,
                match (walked.fell, finished) {
                    (true, _) => " and fell",
                    (false, true) => " to the finish line without a fall",
                    (false, false) => " without a fall",
                },
                w.distance_m,
                w.speed_m_per_min,
                w.max_board_tilt_deg,
                record.board_swing_deg,
                if record.crossed_pivot { "past" } else { "not past" },
                WalkMetrics::of(&random).map_or(0.0, |m| m.distance_m)
            );
        return Ok(done(value, text));
    }
    let text = {
        let stay = |m: &Metrics| format!("{:.3}", m.stay_fraction);
        format!(
            "{} episodes from {}\n          falls  steps_to_center  stay_fraction\ngreedy   {:>5}  {:>15.1}  {:>13}\nrandom   {:>5}  {:>15.1}  {:>13}",
            greedy.len(),
            args.q.display(),
            g.falls,
            g.steps_to_center,
            stay(&g),
            r.falls,
            r.steps_to_center,
            stay(&r)
        )
    };
    Ok(done(value, text))
}
