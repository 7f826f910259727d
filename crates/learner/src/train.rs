//! Runs of many episodes for one seed: learning, the random baseline and
//! greedy evaluation, all drawing start postures from the same streams.

use crate::balance::Balance;
use crate::config::TrainConfig;
use crate::episode::{run_episode, EpisodeRecord, Policy};
use crate::{episode_rng, QTable, Stream};
use rand::RngExt;
use robot::RobotError;
use std::ops::Range;

/// The start posture of a seed's episode, the same for every policy.
pub fn start_of(seed: u64, episode: usize, starts: usize) -> usize {
    episode_rng(seed, episode, Stream::Start).random_range(0..starts)
}

/// One seed's learning so far.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedRun {
    /// The seed.
    pub seed: u64,
    /// The table learned so far.
    pub table: QTable,
    /// Every finished episode, in order.
    pub records: Vec<EpisodeRecord>,
}

impl SeedRun {
    /// A run that has not started: a table of zeros.
    pub fn new(seed: u64, scenario: &Balance) -> SeedRun {
        let states = scenario.encoder().state_count();
        SeedRun {
            seed,
            table: QTable::zeros(states, robot::actions::ACTION_COUNT),
            records: Vec::new(),
        }
    }
}

/// Learns from episode `run.records.len()` to `config.episodes`, calling
/// `after_episode` after each (for progress and checkpoints). With
/// `record_zmp` every episode keeps its ZMP samples.
///
/// # Errors
/// The simulation fails, or `after_episode` does.
pub fn train_seed<E: From<RobotError>>(
    scenario: &Balance,
    config: &TrainConfig,
    run: &mut SeedRun,
    record_zmp: bool,
    mut after_episode: impl FnMut(&SeedRun) -> Result<(), E>,
) -> Result<(), E> {
    let schedule = config.schedule();
    for episode in run.records.len()..config.episodes {
        let policy = Policy::Learn {
            epsilon: schedule.epsilon(episode),
            alpha: config.alpha,
            gamma: config.gamma,
        };
        let record = one_episode(
            scenario,
            &mut run.table,
            policy,
            config,
            run.seed,
            episode,
            record_zmp,
        )?;
        run.records.push(record);
        after_episode(run)?;
    }
    Ok(())
}

/// Runs `policy` (not learning, whatever it is) for the seed's `episodes`.
///
/// # Errors
/// The simulation fails.
pub fn run_policy(
    scenario: &Balance,
    table: &QTable,
    policy: Policy,
    config: &TrainConfig,
    seed: u64,
    episodes: Range<usize>,
) -> Result<Vec<EpisodeRecord>, RobotError> {
    let mut table = table.clone();
    let policy = match policy {
        Policy::Learn { .. } => Policy::Greedy,
        other => other,
    };
    episodes
        .map(|episode| one_episode(scenario, &mut table, policy, config, seed, episode, false))
        .collect()
}

fn one_episode(
    scenario: &Balance,
    table: &mut QTable,
    policy: Policy,
    config: &TrainConfig,
    seed: u64,
    episode: usize,
    record_zmp: bool,
) -> Result<EpisodeRecord, RobotError> {
    let start = start_of(seed, episode, scenario.start_count());
    let mut env = scenario.episode(start);
    let mut rng = episode_rng(seed, episode, Stream::Actions);
    let mut record = run_episode(
        &mut env,
        table,
        policy,
        &config.reward_fn(),
        config.max_steps,
        &mut rng,
        record_zmp,
    )?;
    record.start = start;
    Ok(record)
}
