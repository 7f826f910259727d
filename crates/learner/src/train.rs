//! Runs of many episodes for one seed: learning, the random baseline and
//! greedy evaluation, all drawing start postures from the same streams.

use crate::config::TrainConfig;
use crate::episode::{EpisodeRecord, Policy};
use crate::task::Task;
use crate::QTable;
use bioloid::Simulated;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// One seed's learning so far.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedRun {
    /// The seed.
    pub seed: u64,
    /// The table learned so far.
    pub table: QTable,
    /// Every finished episode, in order.
    pub records: Vec<EpisodeRecord>,
    /// The exploration schedule's episode at this run's first: 0, or the
    /// starting table's episodes when a transfer continues its schedule
    /// ([`crate::config::TransferExploration::Continue`]).
    pub schedule_start: usize,
    /// Walking only: the greedy walk of the table after every
    /// `checkpoint_every` episodes.
    pub greedy: Vec<GreedyCheck>,
}

/// One greedy episode of the table as it stood after `episodes` episodes
/// of learning: with exploration switched off, does the policy walk?
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GreedyCheck {
    /// Episodes learned before the check.
    pub episodes: usize,
    /// The greedy episode.
    pub record: EpisodeRecord,
}

/// Whether a check walked: `max_steps` actions, or to the finish line,
/// without a fall, and its record [`crate::walk::WalkRecord::walks`] with the gait's
/// `step_m`.
pub fn walked(check: &GreedyCheck, max_steps: usize, step_m: f64) -> bool {
    let walk = check.record.walk.unwrap_or_default();
    let steps = check.record.steps;
    !check.record.fell && (walk.finished || steps >= max_steps) && walk.walks(steps, step_m)
}

/// The episodes learned at the first check from which every later check
/// [`walked`]; `None` when the last did not.
pub fn greedy_stable_from(checks: &[GreedyCheck], max_steps: usize, step_m: f64) -> Option<usize> {
    let walks = |c: &GreedyCheck| walked(c, max_steps, step_m);
    let failing = checks.iter().rposition(|c| !walks(c));
    match failing {
        None => checks.first().map(|c| c.episodes),
        Some(k) => checks.get(k + 1).map(|c| c.episodes),
    }
}

impl SeedRun {
    /// A run that has not started: every value `initial_q`.
    pub fn new<S>(seed: u64, scenario: &Task<S>, initial_q: f64) -> SeedRun {
        let states = scenario.encoder().state_count();
        SeedRun {
            seed,
            table: QTable::filled(states, bioloid::actions::ACTION_COUNT, initial_q),
            records: Vec::new(),
            schedule_start: 0,
            greedy: Vec::new(),
        }
    }
}

/// Learns from episode `run.records.len()` to `config.episodes`, calling
/// `after_episode` after each (for progress and checkpoints). With
/// `record_zmp` every episode keeps its ZMP samples. Walking adds a
/// [`GreedyCheck`] every `config.checkpoint_every` episodes, before
/// `after_episode`, so that a checkpoint holds the checks up to it.
///
/// # Errors
/// The simulation fails, or `after_episode` does.
pub fn train_seed<S: Simulated, E: From<S::Error>>(
    scenario: &Task<S>,
    config: &TrainConfig,
    run: &mut SeedRun,
    record_zmp: bool,
    mut after_episode: impl FnMut(&SeedRun) -> Result<(), E>,
) -> Result<(), E> {
    let config = &TrainConfig {
        randomize: config.randomize.continued_from(run.schedule_start),
        ..config.clone()
    };
    for episode in run.records.len()..config.episodes {
        let policy = config.learning_policy(&run.records, run.schedule_start);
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
        let learned = run.records.len();
        if matches!(scenario, Task::Walk(_)) && learned % config.checkpoint_every == 0 {
            let mut table = run.table.clone();
            let record = scenario.run(
                &mut table,
                Policy::Greedy,
                config,
                run.seed,
                learned,
                false,
                false,
            )?;
            run.greedy.push(GreedyCheck {
                episodes: learned,
                record,
            });
        }
        after_episode(run)?;
    }
    Ok(())
}

/// Runs `policy` (not learning, whatever it is) for the seed's `episodes`;
/// with `open_loop`, the walking gait without balance actions.
///
/// # Errors
/// The simulation fails.
pub fn run_policy<S: Simulated>(
    scenario: &Task<S>,
    table: &QTable,
    policy: Policy,
    config: &TrainConfig,
    seed: u64,
    episodes: Range<usize>,
    open_loop: bool,
) -> Result<Vec<EpisodeRecord>, S::Error> {
    let mut table = table.clone();
    let policy = match policy {
        Policy::Learn { .. } => Policy::Greedy,
        other => other,
    };
    episodes
        .map(|episode| scenario.run(&mut table, policy, config, seed, episode, false, open_loop))
        .collect()
}
