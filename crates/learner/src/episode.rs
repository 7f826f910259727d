//! One episode: an action per control interval, learning as it goes, until
//! a fall or the step limit; and the metrics the paper's figures are read by.

use crate::{epsilon_greedy, IdealRegion, QTable, Reward};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use robot::{RobotError, Zmp};
use serde::{Deserialize, Serialize};

/// What the controller sees after each action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The state index (the encoder's fallen state after a fall).
    pub state: usize,
    /// The stance foot's ZMP, `None` after a fall.
    pub zmp: Option<Zmp>,
    /// The ideal region the reward is measured against.
    pub region: IdealRegion,
}

impl Observation {
    /// Whether the ZMP lies in the ideal region (never after a fall).
    pub fn in_region(&self) -> bool {
        self.zmp.is_some_and(|zmp| self.region.contains(&zmp))
    }
}

/// A task the agent acts in: a robot in a scenario.
pub trait Environment {
    /// What the controller sees now.
    fn observe(&self) -> Observation;

    /// Applies one action and lets one control interval pass.
    ///
    /// # Errors
    /// The simulation (or the hardware) failed.
    fn act(&mut self, action: usize) -> Result<Observation, RobotError>;
}

/// How actions are chosen, and whether the table learns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// Epsilon-greedy with learning by eq. (1).
    Learn {
        /// Probability of a random action.
        epsilon: f64,
        /// Learning rate of eq. (1).
        alpha: f64,
        /// Discount of eq. (1).
        gamma: f64,
    },
    /// The table's best action, no learning.
    Greedy,
    /// A uniformly random action: the baseline.
    Random,
}

/// What happened in one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Index of the start posture.
    pub start: usize,
    /// Actions taken.
    pub steps: usize,
    /// Whether it ended in a fall.
    pub fell: bool,
    /// Sum of the rewards.
    #[serde(rename = "return")]
    pub total_reward: f64,
    /// Actions until the ZMP first lay in the ideal region (`None`: never).
    pub steps_to_center: Option<usize>,
    /// Observations in the ideal region after the first one.
    pub steps_in_center_after: usize,
    /// The ZMP before the first action and after each (empty unless recorded).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zmp: Vec<Zmp>,
}

impl EpisodeRecord {
    /// The fraction of the steps left after first reaching the ideal region
    /// (up to the episode's limit; steps lost to a fall count as outside)
    /// spent in it; `None` when it was never reached or reached at the end.
    pub fn stay_fraction(&self, max_steps: usize) -> Option<f64> {
        let reached = self.steps_to_center?;
        let left = max_steps.checked_sub(reached).filter(|&n| n > 0)?;
        Some(self.steps_in_center_after as f64 / left as f64)
    }
}

/// Runs one episode of at most `max_steps` actions from `env`'s present
/// state; `rng` draws the random actions. With `record_zmp` the record keeps
/// every ZMP the controller saw.
///
/// # Errors
/// As [`Environment::act`].
pub fn run_episode(
    env: &mut impl Environment,
    table: &mut QTable,
    policy: Policy,
    reward: &Reward,
    max_steps: usize,
    rng: &mut ChaCha8Rng,
    record_zmp: bool,
) -> Result<EpisodeRecord, RobotError> {
    let mut now = env.observe();
    let mut record = EpisodeRecord {
        start: 0,
        steps: 0,
        fell: false,
        total_reward: 0.0,
        steps_to_center: None,
        steps_in_center_after: 0,
        zmp: Vec::new(),
    };
    if record_zmp {
        record.zmp.extend(now.zmp);
    }
    for step in 1..=max_steps {
        let action = match policy {
            Policy::Learn { epsilon, .. } => epsilon_greedy(table, rng, now.state, epsilon),
            Policy::Greedy => table.greedy(now.state),
            Policy::Random => rng.random_range(0..table.values.ncols()),
        };
        let next = env.act(action)?;
        let r = reward.of(next.zmp.as_ref(), &next.region);
        if let Policy::Learn { alpha, gamma, .. } = policy {
            let future = next.zmp.map(|_| next.state);
            table.update(now.state, action, r, future, alpha, gamma);
        }
        record.steps = step;
        record.total_reward += r;
        if next.zmp.is_none() {
            record.fell = true;
            break;
        }
        if record_zmp {
            record.zmp.extend(next.zmp);
        }
        if next.in_region() {
            match record.steps_to_center {
                None => record.steps_to_center = Some(step),
                Some(_) => record.steps_in_center_after += 1,
            }
        }
        now = next;
    }
    Ok(record)
}

/// The paper's measures over a window of episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Episodes in the window.
    pub episodes: usize,
    /// Episodes that ended in a fall.
    pub falls: usize,
    /// Mean actions until the ZMP first entered the ideal region, counting
    /// `max_steps` for an episode that never did.
    pub steps_to_center: f64,
    /// Mean [`EpisodeRecord::stay_fraction`] over the episodes that reached
    /// the region (`None` if none did).
    pub stay_fraction: Option<f64>,
    /// Mean return.
    pub mean_return: f64,
}

impl Metrics {
    /// The measures of `records`, episodes of at most `max_steps` actions.
    pub fn of(records: &[EpisodeRecord], max_steps: usize) -> Metrics {
        let n = records.len().max(1) as f64;
        let stays: Vec<f64> = records
            .iter()
            .filter_map(|r| r.stay_fraction(max_steps))
            .collect();
        Metrics {
            episodes: records.len(),
            falls: records.iter().filter(|r| r.fell).count(),
            steps_to_center: records
                .iter()
                .map(|r| r.steps_to_center.unwrap_or(max_steps) as f64)
                .sum::<f64>()
                / n,
            stay_fraction: (!stays.is_empty())
                .then(|| stays.iter().sum::<f64>() / stays.len() as f64),
            mean_return: records.iter().map(|r| r.total_reward).sum::<f64>() / n,
        }
    }
}
