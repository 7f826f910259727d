//! The single-action tolerance test: how often one action other than the
//! table's own leads to a fall. Along a greedy episode, at every decision,
//! each of the 24 actions is tried once in place of the greedy one on a
//! copy of the episode, and the greedy policy then goes on for a number of
//! decisions; a trial is fatal when the robot falls in it.
//!
//! A training run that explores with probability epsilon takes such a
//! random action about once every `1 / epsilon` decisions, so a design
//! where many are fatal cannot meet the paper's stability window (see
//! `biped reproduce`'s exploration floor).
//!
//! Also here: how far a state and an action decide what is seen next
//! ([`outcome_determinism`]). Eq. (1) with the paper's alpha of 0.9 keeps
//! little more than an action's last outcome, so a table stays put under
//! learning only where the same label and action lead to the same label.

use crate::episode::{Environment, Observation};
use crate::{episode_rng, epsilon_greedy, QTable, Stream};
use bioloid::actions;
use serde::Serialize;
use std::collections::HashMap;

/// One trial: an action in place of the greedy one at one decision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Trial {
    /// The decision along the greedy episode (0 is the first).
    pub decision: usize,
    /// The episode's stage there (the learned gait phase; 0 in balance).
    pub stage: usize,
    /// The action tried.
    pub action: usize,
    /// Its level, 1 (smallest) to 3.
    pub level: usize,
    /// Whether it is the controller's own action ([`crate::QTable::own_choice`]:
    /// the greedy one, or the shield's).
    pub greedy: bool,
    /// Whether the robot fell within the trial.
    pub fell: bool,
    /// In a fatal trial, how many of the table's own decisions followed
    /// the tried action, the last of them ending in the fall: 0 when the
    /// tried action's outcome is the fall, more when the table failed to
    /// recover from it.
    pub own_decisions_before_fall: Option<usize>,
}

/// One decision: the action, then the motion its outcome sets off.
/// Whether the robot stands, and what it sees next.
fn decide<E: Environment>(env: &mut E, action: usize) -> Result<Observation, E::Error> {
    let reached = env.act(action)?;
    match reached.zmp {
        Some(_) => env.advance(&reached),
        None => Ok(reached),
    }
}

/// Probes the greedy episode of `table` that starts from `start`: at each
/// of its first `decisions` decisions (fewer if it falls or ends), all 24
/// actions, each followed by `after` greedy decisions.
///
/// # Errors
/// As [`Environment::act`].
pub fn single_actions<E: Environment + Clone>(
    start: E,
    table: &QTable,
    decisions: usize,
    after: usize,
) -> Result<Vec<Trial>, E::Error> {
    let mut episode = start;
    let mut now = episode.observe();
    let mut trials = Vec::new();
    for decision in 0..decisions {
        if now.zmp.is_none() || episode.finished() {
            break;
        }
        let greedy = table.own_choice(&now);
        for (action, tried) in actions::table().iter().enumerate() {
            let mut copy = episode.clone();
            let mut seen = decide(&mut copy, action)?;
            let mut own = 0;
            while own < after && seen.zmp.is_some() && !copy.finished() {
                seen = decide(&mut copy, table.own_choice(&seen))?;
                own += 1;
            }
            trials.push(Trial {
                decision,
                stage: now.stage,
                action,
                level: tried.level,
                greedy: action == greedy,
                fell: seen.zmp.is_none(),
                own_decisions_before_fall: seen.zmp.is_none().then_some(own),
            });
        }
        now = decide(&mut episode, greedy)?;
    }
    Ok(trials)
}

/// Visits a (state, action) pair needs to count in [`Determinism`]: a pair
/// seen once is always its own commonest outcome.
pub const MIN_VISITS: usize = 4;

/// How far the state and the action decide the next state, over the
/// decisions of some episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Determinism {
    /// Decisions taken.
    pub decisions: usize,
    /// Falls among the episodes.
    pub falls: usize,
    /// (state, action) pairs taken at least [`MIN_VISITS`] times.
    pub pairs: usize,
    /// How many times those pairs were taken.
    pub visits: usize,
    /// The share of those visits whose next state (the fallen state after
    /// a fall) is the one the pair most often led to: 1 when the label
    /// decides an action's outcome (`None` without such a pair).
    pub modal_share: Option<f64>,
}

/// Runs `episodes` epsilon-greedily with `table` held fixed, at most
/// `max_steps` decisions each, and measures how often a (state, action)
/// pair leads to its commonest next state. Episode `k` draws its random
/// actions from `seed`'s stream of episode `k` ([`episode_rng`]).
///
/// # Errors
/// As [`Environment::act`].
pub fn outcome_determinism<E: Environment>(
    episodes: impl IntoIterator<Item = E>,
    table: &QTable,
    epsilon: f64,
    max_steps: usize,
    seed: u64,
) -> Result<Determinism, E::Error> {
    let mut next_states = HashMap::<(usize, usize), HashMap<usize, usize>>::new();
    let (mut decisions, mut falls) = (0, 0);
    for (k, mut episode) in episodes.into_iter().enumerate() {
        let mut rng = episode_rng(seed, k, Stream::Actions);
        let mut now = episode.observe();
        for _ in 0..max_steps {
            if now.zmp.is_none() || episode.finished() {
                break;
            }
            let action = epsilon_greedy(table, &mut rng, table.own_choice(&now), epsilon);
            let seen = decide(&mut episode, action)?;
            *next_states
                .entry((now.state, action))
                .or_default()
                .entry(seen.state)
                .or_default() += 1;
            decisions += 1;
            now = seen;
        }
        falls += usize::from(now.zmp.is_none());
    }
    let (mut pairs, mut visits, mut modal) = (0, 0, 0);
    for outcomes in next_states.values() {
        let taken: usize = outcomes.values().sum();
        if taken >= MIN_VISITS {
            pairs += 1;
            visits += taken;
            modal += outcomes.values().max().copied().unwrap_or(0);
        }
    }
    Ok(Determinism {
        decisions,
        falls,
        pairs,
        visits,
        modal_share: (visits > 0).then(|| modal as f64 / visits as f64),
    })
}

/// The share of `trials` that fell, counting only actions other than the
/// greedy one (`None` without any).
pub fn fatal_fraction<'a>(trials: impl IntoIterator<Item = &'a Trial>) -> Option<f64> {
    let (fell, n) = trials
        .into_iter()
        .filter(|t| !t.greedy)
        .fold((0usize, 0usize), |(f, n), t| {
            (f + usize::from(t.fell), n + 1)
        });
    (n > 0).then(|| fell as f64 / n as f64)
}
