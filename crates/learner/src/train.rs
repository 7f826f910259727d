//! Runs of many episodes for one seed: learning, the random baseline and
//! greedy evaluation, all drawing start postures from the same streams.

use crate::config::TrainConfig;
use crate::episode::{EpisodeRecord, Policy};
use crate::task::Task;
use crate::QTable;
use robot::RobotError;
use std::ops::Range;

pub use crate::task::start_of;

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
    pub fn new(seed: u64, scenario: &Task) -> SeedRun {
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
    scenario: &Task,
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
        let record = scenario.run(
            &mut run.table,
            policy,
            config,
            run.seed,
            episode,
            record_zmp,
            false,
        )?;
        run.records.push(record);
        after_episode(run)?;
    }
    Ok(())
}

/// Runs `policy` (not learning, whatever it is) for the seed's `episodes`;
/// with `open_loop`, the walking gait without balance actions.
///
/// # Errors
/// The simulation fails.
pub fn run_policy(
    scenario: &Task,
    table: &QTable,
    policy: Policy,
    config: &TrainConfig,
    seed: u64,
    episodes: Range<usize>,
    open_loop: bool,
) -> Result<Vec<EpisodeRecord>, RobotError> {
    let mut table = table.clone();
    let policy = match policy {
        Policy::Learn { .. } => Policy::Greedy,
        other => other,
    };
    episodes
        .map(|episode| scenario.run(&mut table, policy, config, seed, episode, false, open_loop))
        .collect()
}
