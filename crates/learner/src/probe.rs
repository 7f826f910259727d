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

use crate::episode::{Environment, Observation};
use crate::QTable;
use robot::actions;
use serde::Serialize;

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
    /// Whether it is the greedy action itself.
    pub greedy: bool,
    /// Whether the robot fell within the trial.
    pub fell: bool,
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
        let greedy = table.greedy(now.state);
        for (action, tried) in actions::table().iter().enumerate() {
            let mut copy = episode.clone();
            let mut seen = decide(&mut copy, action)?;
            for _ in 0..after {
                if seen.zmp.is_none() || copy.finished() {
                    break;
                }
                seen = decide(&mut copy, table.greedy(seen.state))?;
            }
            trials.push(Trial {
                decision,
                stage: now.stage,
                action,
                level: tried.level,
                greedy: action == greedy,
                fell: seen.zmp.is_none(),
            });
        }
        now = decide(&mut episode, greedy)?;
    }
    Ok(trials)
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
