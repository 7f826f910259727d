//! What an episode produced, whatever ran it: the record of each episode
//! (with the walking measures of a walk), and the paper's measures over a
//! window of them. The runner ([`crate::episode`]) writes them and every
//! scenario reads them; this module imports neither.

use bioloid::Zmp;
use serde::{Deserialize, Serialize};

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
    /// The stage each action was taken in (walking: the learned phase;
    /// empty unless the ZMP is recorded).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<usize>,
    /// The walking measures, in a walking task.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walk: Option<WalkRecord>,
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

/// What a walking episode achieved, beside the balance measures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WalkRecord {
    /// Forward displacement of the torso (m).
    pub distance_m: f64,
    /// Gait cycles completed (weight transfers onto the right foot, phase 7).
    pub cycles: usize,
    /// Simulated time the episode took (s).
    pub seconds: f64,
    /// Largest tilt of the seesaw board (degrees; 0 without one).
    pub max_board_tilt_deg: f64,
    /// Whether the walk reached the scene's finish line (the seesaw
    /// board's far end), which ends an episode without a fall.
    #[serde(default)]
    pub finished: bool,
    /// How far the seesaw board swung from where it rested at the
    /// episode's start (degrees, the largest change; 0 without one). The
    /// board starts on its stop under a robot standing before the pivot,
    /// so only a walk that carries the robot past the pivot swings it.
    #[serde(default)]
    pub board_swing_deg: f64,
    /// Whether the torso passed over the seesaw's pivot along x (never
    /// without a seesaw).
    #[serde(default)]
    pub crossed_pivot: bool,
    /// How often the retry reflex acted ([`crate::config::TrainConfig::retry_after`]).
    #[serde(default)]
    pub retries: usize,
    /// Time spent waiting on the decisions' outcomes (s).
    #[serde(default)]
    pub decision_s: f64,
    /// Time spent resting after the scripted motions and the retries (s).
    #[serde(default)]
    pub rest_s: f64,
    /// How far the torso turned about the vertical over the walk
    /// (degrees, counter-clockwise seen from above; 0 without a position
    /// sensor). Neither the gait nor the actions move the hips' yaw, so a
    /// turn is the feet slipping.
    #[serde(default)]
    pub heading_change_deg: f64,
}

/// The most actions a walk may take per metre: the coarsest the paper's
/// grain allows (its learned walk takes about 300). Fewer metres per
/// action is standing in a phase, not walking.
pub const MOST_ACTIONS_PER_METRE: f64 = 600.0;

impl WalkRecord {
    /// Whether the `steps` actions this record took walked: at least a
    /// metre per [`MOST_ACTIONS_PER_METRE`] actions, so that standing in a
    /// phase does not count whatever the grain, over at least one gait
    /// cycle, each cycle advancing half a step of `step_m` at least (a
    /// cycle is two steps, so walking in place, the feet stepping without
    /// moving on, does not count either).
    pub fn walks(&self, steps: usize, step_m: f64) -> bool {
        self.cycles >= 1
            && self.distance_m * MOST_ACTIONS_PER_METRE >= steps as f64
            && self.distance_m >= self.cycles as f64 * step_m / 2.0
    }

    /// The distance the gait tells, two steps of `step_m` a completed
    /// cycle: all a robot without a position sensor knows (m).
    pub fn gait_distance_m(&self, step_m: f64) -> f64 {
        self.cycles as f64 * 2.0 * step_m
    }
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
    /// Mean over every episode of the window of the share of the steps
    /// left after first reaching the ideal region that were spent in it
    /// ([`EpisodeRecord::stay_fraction`]): an episode that never reached
    /// it counts 0, one that reached it with its last action 1.
    pub stay_fraction: f64,
    /// Mean [`EpisodeRecord::stay_fraction`] over only the episodes that
    /// reached the region with actions to spare (`None` if none did).
    pub stay_fraction_reached: Option<f64>,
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
        let stay_or_zero = |r: &EpisodeRecord| match (r.steps_to_center, r.stay_fraction(max_steps))
        {
            (None, _) => 0.0,
            (Some(_), Some(stay)) => stay,
            (Some(_), None) => 1.0,
        };
        Metrics {
            episodes: records.len(),
            falls: records.iter().filter(|r| r.fell).count(),
            steps_to_center: records
                .iter()
                .map(|r| r.steps_to_center.unwrap_or(max_steps) as f64)
                .sum::<f64>()
                / n,
            stay_fraction: records.iter().map(stay_or_zero).sum::<f64>() / n,
            stay_fraction_reached: (!stays.is_empty())
                .then(|| stays.iter().sum::<f64>() / stays.len() as f64),
            mean_return: records.iter().map(|r| r.total_reward).sum::<f64>() / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gait's step (m).
    const STEP_M: f64 = 0.035;

    fn walk(cycles: usize, distance_m: f64) -> WalkRecord {
        WalkRecord {
            cycles,
            distance_m,
            ..WalkRecord::default()
        }
    }

    #[test]
    fn a_walk_at_any_grain_counts_and_standing_or_stepping_in_place_does_not() {
        // Coarse, one decision a phase: 1.8 m in 100 actions, 25 cycles.
        assert!(walk(25, 1.8).walks(100, STEP_M));
        // The paper's grain: 0.42 m in 100 actions (238 a metre), 6 cycles.
        assert!(walk(6, 0.42).walks(100, STEP_M));
        // Hovering in a phase: 2 cycles, 0.12 m in 100 actions (833 a metre).
        assert!(!walk(2, 0.12).walks(100, STEP_M));
        // Stepping in place: 12 cycles that moved 0.2 m, under half a step each.
        assert!(!walk(12, 0.2).walks(100, STEP_M));
        // Leaning forward without ending a cycle.
        assert!(!walk(0, 0.05).walks(10, STEP_M));
    }
}
