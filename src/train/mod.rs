//! `biped train` and `biped eval`: the training pipeline over the learner
//! crate. Seeds run in parallel; each checkpoints atomically and a run
//! resumes from its checkpoints bit for bit.

mod args;
mod eval;
mod outputs;
mod run_dir;

use args::BackendArg;
pub use args::{ParamArgs, TrainArgs};
pub use eval::{eval, evaluate, EvalArgs, Evaluation};
use outputs::write_outputs;
pub(crate) use run_dir::differing_fields;
use run_dir::{Checkpoint, RunDir};

use crate::cli::model_files;
use anyhow::{bail, Context, Result};
use bioloid::Terrain;
use indicatif::{ProgressBar, ProgressStyle};
use learner::config::{Scenario, TrainConfig};
use learner::episode::{EpisodeRecord, Policy};
use learner::qfile::QFile;
use learner::task::Task;
use learner::train::{run_policy, train_seed, SeedRun};
use learner::walk::{STABLE_FALLS, STABLE_WINDOW as WINDOW};
use rayon::prelude::*;
use sim::Robot;
use std::time::Instant;

/// Builds the scenario's robot and start states.
pub(crate) fn scenario_for(config: &TrainConfig) -> Result<Task<Robot>> {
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
    scenario: &Task<Robot>,
    config: &TrainConfig,
    seed: u64,
    open_loop: bool,
) -> Result<Vec<EpisodeRecord>> {
    let unused = learner::QTable::zeros(
        scenario.encoder().state_count(),
        bioloid::actions::ACTION_COUNT,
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

fn random_baseline(
    scenario: &Task<Robot>,
    config: &TrainConfig,
    seed: u64,
) -> Result<Vec<EpisodeRecord>> {
    baseline(scenario, config, seed, false)
}

/// The open-loop gait's episodes, for walking only.
fn open_loop_baseline(
    scenario: &Task<Robot>,
    config: &TrainConfig,
    seed: u64,
) -> Result<Option<Vec<EpisodeRecord>>> {
    match scenario {
        Task::Balance(_) => Ok(None),
        Task::Walk(_) => baseline(scenario, config, seed, true).map(Some),
    }
}

/// A seed's run before its first episode: every value `initial_q`, or the `init_q` table.
fn fresh_run<S>(config: &TrainConfig, seed: u64, scenario: &Task<S>) -> Result<SeedRun> {
    let mut run = SeedRun::new(seed, scenario, config.initial_q);
    if let Some(path) = config.init_table_for(seed) {
        let file = QFile::load(&path, &scenario.encoder())
            .with_context(|| format!("--init-q: seed {seed}'s starting table"))?;
        same_actions(&path, &file, config)?;
        run.schedule_start = config.schedule_start(file.episodes);
        run.table = file.table().for_transfer();
    }
    run.table = config.prepare_table(run.table);
    Ok(run)
}

/// Refuses a starting table learned with other actions than `config`'s.
pub(crate) fn same_actions(
    path: &std::path::Path,
    file: &QFile,
    config: &TrainConfig,
) -> Result<()> {
    if file.config.grain.level_scale != config.grain.level_scale {
        bail!(
            "--init-q {}: learned with actions at grain.level_scale {:?}, this run's are {:?}",
            path.display(),
            file.config.grain.level_scale,
            config.grain.level_scale
        );
    }
    Ok(())
}

/// One seed: resume or start, learn with checkpoints, then the baseline.
fn run_seed(
    dir: &RunDir,
    config: &TrainConfig,
    scenario: Task<Robot>,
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
    if !config.randomize.is_off() {
        bail!(
            "[randomize] in the configuration: the robot's world cannot be drawn; \
             randomized training runs in simulation only"
        );
    }
    if !config.robot.perturb.is_nominal() {
        bail!(
            "[robot.perturb] in the configuration: it changes the simulated robot only; \
             give the perturbation to `biped emulate --perturb` instead"
        );
    }
    let seed = config.first_seed;
    // The robot's own scenario: no simulation (balance finds its start
    // postures on the robot).
    let mut robot = args.link.connect(config.robot.control_interval_s)?;
    let task = Task::on_robot(config, &mut robot, config.robot.nominal_weight_n())?;
    let encoder = task.encoder();
    let mut run = fresh_run(config, seed, &task)?;
    let mut earlier_s = 0.0;
    if let Some(checkpoint) = dir.load_checkpoint(seed, &task)? {
        run.table = checkpoint.qtable.table();
        run.records = checkpoint.records;
        earlier_s = checkpoint.seconds;
    }
    let started = Instant::now();
    while run.records.len() < config.episodes {
        let episode = run.records.len();
        let policy = config.learning_policy(&run.records, run.schedule_start);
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
    // No random baseline: random actions would fell the robot.
    let done = Checkpoint {
        qtable: QFile::new(&run.table, &encoder, config, seed, run.records.len()),
        records: run.records,
        random: None,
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

/// Runs `args`'s training in this process. Its report of where the
/// results are goes to stderr, so that the caller's own stdout (`--json`,
/// say) stays its own.
pub(crate) fn train_in_process(args: &TrainArgs) -> Result<()> {
    eprint!("{}", run_training(args)?);
    Ok(())
}

/// Creates a run directory for `config`, or checks the one there, as
/// `biped train --resume` does.
pub(crate) fn prepare_run(dir: &std::path::Path, config: &TrainConfig) -> Result<()> {
    RunDir(dir.to_path_buf()).prepare(config, true)
}

/// `biped train`. `--resume` without `--config` continues the run with
/// the parameters it was started with (its `config.toml`), any flags
/// given over them, so that a flag that differs is named alone.
pub fn train(args: &TrainArgs) -> Result<()> {
    let mut args = args.clone();
    let own_config = args.out.join("config.toml");
    if args.resume && args.params.config.is_none() && own_config.is_file() {
        args.params.config = Some(own_config);
    }
    print!("{}", run_training(&args)?);
    Ok(())
}

/// Learns as `biped train` does; what was written where, as text.
fn run_training(args: &TrainArgs) -> Result<String> {
    let config = args.resolve()?;
    let threads = match args.threads {
        Some(0) => bail!("--threads 0: expected at least one thread"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let dir = RunDir(args.out.clone());
    if args.backend == BackendArg::Hardware {
        dir.prepare(&config, args.resume)?;
        return train_on_hardware(args, &config, &dir).map(|()| String::new());
    }
    // One model and one set of settled starts for the run, a copy for
    // each seed (MuJoCo loads one model at a time, under a lock); built
    // before the run directory, so that a scene that does not load or
    // stand leaves nothing behind.
    let task = scenario_for(&config)?;
    dir.prepare(&config, args.resume)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
    let seed_list: Vec<u64> = match args.only_seed {
        Some(seed) => vec![seed],
        None => config.seed_list().collect(),
    };
    let per_seed = config.episodes + last_window(config.episodes).len();
    let bar = ProgressBar::new((per_seed * seed_list.len()) as u64).with_style(
        ProgressStyle::with_template(
            "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes (eta {eta})",
        )
        .expect("a valid template"),
    );
    bar.set_message(format!("{} seeds", seed_list.len()));
    let started = Instant::now();
    let seeds: Vec<(u64, Task<Robot>)> = seed_list.iter().map(|&s| (s, task.clone())).collect();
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
    if let Some(seed) = args.only_seed {
        return Ok(format!(
            "trained seed {seed} x {} episodes in {elapsed:.0} s; its table: {}\n",
            config.episodes,
            dir.qtable(seed).display()
        ));
    }
    write_outputs(
        &dir,
        &config,
        &runs,
        elapsed,
        actions as f64 / elapsed.max(1e-9),
    )?;
    // A resumed run trains only what was left: say so, and give the
    // seeds' time over every invocation, which is the run's cost.
    let seed_seconds: f64 = runs.iter().map(|r| r.seconds).sum();
    let mut report = format!(
        "trained {} seeds x {} episodes: this invocation {:.0} s ({:.0} actions/s), the seeds' time over every invocation {:.0} s; results in {}\n",
        config.seeds,
        config.episodes,
        elapsed,
        actions as f64 / elapsed.max(1e-9),
        seed_seconds,
        dir.0.display()
    );
    report += &format!("  summary: {}\n", dir.file("summary.json").display());
    for figure in figures(config.scenario) {
        report += &format!("  figure:  {}\n", dir.file(figure).display());
    }
    Ok(report)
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
