//! `summary.json`, the one record of a training run that `biped train`
//! writes and `biped reproduce` (or anyone) reads: typed, so the writer of
//! a key and its readers cannot drift apart. Reading refuses a summary
//! with a field missing or renamed, naming the file and the field.
//!
//! Walking-only fields are present, as `null`, in a balance run's summary:
//! a reader tells "not measured" from "missing".

use anyhow::{Context, Result};
use learner::config::{Learner, RewardKind, Scenario};
use learner::episode::{EpisodeRecord, Metrics};
use serde::{Deserialize, Deserializer, Serialize};
use std::path::Path;

/// An `Option` that must be present in the file (`null` allowed): serde
/// would otherwise read a missing field as `None`.
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    Option::deserialize(d)
}

/// A training run's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The learner (`paper`, `default`, or `custom`: a preset with some
    /// parameters changed; config.toml has every one).
    pub learner: Learner,
    /// `balance` or `walk`.
    pub scenario: Scenario,
    /// `discrete` or `continuous`.
    pub reward: RewardKind,
    /// The terrain learned on, as `--terrain` names it.
    pub terrain: String,
    /// Mass carried on the torso's back (kg).
    pub payload_kg: f64,
    /// Episodes per seed.
    pub episodes: usize,
    /// Actions per episode at most.
    pub max_steps: usize,
    /// Seeds of the run.
    pub seeds: usize,
    /// Episodes in each seed's last window (100, or fewer in a shorter run).
    pub window_episodes: usize,
    /// Wall time of the invocation that wrote this (s).
    pub elapsed_s: f64,
    /// Actions per second of that invocation.
    pub actions_per_s: f64,
    /// Wall time spent on the seeds, summed over seeds and invocations (s).
    pub seed_seconds_total: f64,
    /// Worker threads of the invocation that wrote this.
    pub threads: usize,
    /// Means over the seeds.
    pub mean: MeanSummary,
    /// A uniformly random policy on each seed's last window of start postures.
    pub random_policy: BaselineSummary,
    /// Each seed's measures.
    pub per_seed: Vec<SeedSummary>,
    /// Walking: episodes between greedy checks.
    #[serde(deserialize_with = "present")]
    pub greedy_check_every: Option<usize>,
    /// Walking: what counts as stable.
    #[serde(deserialize_with = "present")]
    pub stable_window: Option<StableWindow>,
    /// Walking: the scripted gait without balance actions, on the same episodes.
    #[serde(deserialize_with = "present")]
    pub open_loop: Option<BaselineSummary>,
}

/// The falls a window may have for walking to count as stable.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StableWindow {
    /// Episodes of the window.
    pub episodes: usize,
    /// Falls allowed in it.
    pub falls_at_most: usize,
}

/// The paper's measures over the last window: per seed (`N = usize`) or
/// their mean (`N = f64`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastWindow<N> {
    /// Falls in the last 100 episodes.
    pub falls_last_100: N,
    /// Mean actions until the ZMP first lay in the ideal region (the
    /// episode's limit for one that never did).
    pub steps_to_center_last_100: f64,
    /// [`Metrics::stay_fraction`]: over every episode, one that never
    /// reached the region counting 0.
    pub stay_fraction_last_100: f64,
    /// [`Metrics::stay_fraction_reached`]: over the episodes that reached
    /// the region only.
    #[serde(deserialize_with = "present")]
    pub stay_fraction_reached_last_100: Option<f64>,
    /// Mean return.
    pub mean_return_last_100: f64,
}

/// The same over the first 100 episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstWindow<N> {
    /// Falls in the first 100 episodes.
    pub falls_first_100: N,
    /// As [`LastWindow::steps_to_center_last_100`].
    pub steps_to_center_first_100: f64,
    /// As [`LastWindow::stay_fraction_last_100`].
    pub stay_fraction_first_100: f64,
    /// As [`LastWindow::stay_fraction_reached_last_100`].
    #[serde(deserialize_with = "present")]
    pub stay_fraction_reached_first_100: Option<f64>,
    /// Mean return.
    pub mean_return_first_100: f64,
}

/// Walking measures of the last window (`null` in balance).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WalkWindow {
    /// Mean forward distance per episode (m).
    #[serde(deserialize_with = "present")]
    pub distance_last_100_m: Option<f64>,
    /// Distance over simulated time, every episode together, falls
    /// included (m/min).
    #[serde(deserialize_with = "present")]
    pub speed_m_per_min: Option<f64>,
    /// Distance over simulated time of only the episodes that ended
    /// without a fall and walked ([`learner::walk::WalkRecord::walks`]):
    /// the pace of a walk, not of a fall (m/min); `null` when none did.
    #[serde(deserialize_with = "present")]
    pub walking_speed_m_per_min: Option<f64>,
    /// Mean gait cycles per episode.
    #[serde(deserialize_with = "present")]
    pub cycles_last_100: Option<f64>,
    /// Largest seesaw tilt in any episode (degrees).
    #[serde(deserialize_with = "present")]
    pub max_board_tilt_deg: Option<f64>,
}

/// One seed's measures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedSummary {
    /// The seed.
    pub seed: u64,
    /// Its last window.
    #[serde(flatten)]
    pub last: LastWindow<usize>,
    /// Its first window.
    #[serde(flatten)]
    pub first: FirstWindow<usize>,
    /// Walking measures of its last window.
    #[serde(flatten)]
    pub walk: WalkWindow,
    /// Walking: whether the last window, as one walk, walked (a cycle per
    /// 8 actions, each advancing half a step): standing still or walking
    /// in place does not.
    #[serde(deserialize_with = "present")]
    pub walks_last_100: Option<bool>,
    /// Walking: the first episode from which every later window of 100
    /// has at most 2 falls (`null`: never, or not walking).
    #[serde(deserialize_with = "present")]
    pub episodes_to_stable: Option<usize>,
    /// Walking: the episodes learned at the first greedy check from which
    /// every later check walked.
    #[serde(deserialize_with = "present")]
    pub greedy_stable_from: Option<usize>,
    /// Walking: actions of the last greedy check.
    #[serde(deserialize_with = "present")]
    pub greedy_last_steps: Option<usize>,
    /// Walking: distance of the last greedy check (m).
    #[serde(deserialize_with = "present")]
    pub greedy_last_distance_m: Option<f64>,
    /// Walking: whether the last greedy check, the final table's own walk
    /// with learning off, walked (`null` without checks). Learning within
    /// an episode can carry a walk that the table alone does not.
    #[serde(default)]
    pub greedy_last_walked: Option<bool>,
}

impl SeedSummary {
    /// The episode from which the seed walked stably: stable and walking in
    /// its last window, and its final table walking greedily where it was
    /// checked (`None`: never).
    pub fn stable_walking_from(&self) -> Option<usize> {
        self.episodes_to_stable
            .filter(|_| self.walks_last_100 == Some(true) && self.greedy_last_walked != Some(false))
    }
}

/// Means over the seeds (a walking field over the seeds that have it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanSummary {
    /// Mean last window.
    #[serde(flatten)]
    pub last: LastWindow<f64>,
    /// Mean first window.
    #[serde(flatten)]
    pub first: FirstWindow<f64>,
    /// Mean walking measures.
    #[serde(flatten)]
    pub walk: WalkWindow,
    /// The most falls of any seed in its last window.
    pub falls_last_100_max: usize,
    /// Walking: mean [`SeedSummary::episodes_to_stable`] over the stable seeds.
    #[serde(deserialize_with = "present")]
    pub episodes_to_stable: Option<f64>,
    /// Walking: mean [`SeedSummary::greedy_stable_from`] over the seeds that have one.
    #[serde(deserialize_with = "present")]
    pub greedy_stable_from: Option<f64>,
    /// Walking: mean actions of the last greedy checks.
    #[serde(deserialize_with = "present")]
    pub greedy_last_steps: Option<f64>,
    /// Walking: mean distance of the last greedy checks (m).
    #[serde(deserialize_with = "present")]
    pub greedy_last_distance_m: Option<f64>,
    /// Walking: seeds with an episode of stability.
    #[serde(deserialize_with = "present")]
    pub seeds_stable: Option<usize>,
    /// Walking: of those, the seeds whose last window walks.
    #[serde(deserialize_with = "present")]
    pub seeds_stable_walking: Option<usize>,
    /// Walking: seeds whose greedy policy walks every check from some check on.
    #[serde(deserialize_with = "present")]
    pub seeds_greedy_stable: Option<usize>,
    /// Walking: the paper's own measure of stability, read off its Figure
    /// 21: the first episode from which every later 100-episode moving
    /// mean of the actions survived, averaged over the seeds, is at least
    /// 99 of 100 ([`learner::walk::paper_stable_from`]); `null`: never.
    /// Shown beside ours (every seed's [`SeedSummary::episodes_to_stable`]),
    /// never in its place.
    #[serde(deserialize_with = "present")]
    pub paper_stable_from: Option<usize>,
}

/// A baseline policy over each seed's last window, and its mean.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaselineSummary {
    /// Mean over the seeds.
    #[serde(flatten)]
    pub last: LastWindow<f64>,
    /// Mean walking measures.
    #[serde(flatten)]
    pub walk: WalkWindow,
    /// Each seed's.
    pub per_seed: Vec<BaselineSeed>,
}

/// A baseline policy over one seed's last window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaselineSeed {
    /// The seed.
    pub seed: u64,
    /// The paper's measures.
    #[serde(flatten)]
    pub last: LastWindow<usize>,
    /// Walking measures.
    #[serde(flatten)]
    pub walk: WalkWindow,
}

impl RunSummary {
    /// Reads `path`, refusing a summary with a field missing, renamed or
    /// of the wrong type, and naming it.
    ///
    /// # Errors
    /// The file cannot be read, or is not such a summary.
    pub fn read(path: &Path) -> Result<RunSummary> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}: not a run summary of this version of biped ({e})",
                path.display()
            )
        })
    }
}

impl LastWindow<usize> {
    /// The measures of one seed's window.
    pub fn of(m: &Metrics) -> Self {
        LastWindow {
            falls_last_100: m.falls,
            steps_to_center_last_100: m.steps_to_center,
            stay_fraction_last_100: m.stay_fraction,
            stay_fraction_reached_last_100: m.stay_fraction_reached,
            mean_return_last_100: m.mean_return,
        }
    }
}

impl FirstWindow<usize> {
    /// The measures of one seed's window.
    pub fn of(m: &Metrics) -> Self {
        FirstWindow {
            falls_first_100: m.falls,
            steps_to_center_first_100: m.steps_to_center,
            stay_fraction_first_100: m.stay_fraction,
            stay_fraction_reached_first_100: m.stay_fraction_reached,
            mean_return_first_100: m.mean_return,
        }
    }
}

impl LastWindow<f64> {
    /// The mean over seeds.
    pub fn mean<'a>(rows: impl IntoIterator<Item = &'a LastWindow<usize>>) -> Self {
        let rows: Vec<_> = rows.into_iter().collect();
        LastWindow {
            falls_last_100: mean(rows.iter().map(|r| r.falls_last_100 as f64)).unwrap_or(0.0),
            steps_to_center_last_100: mean(rows.iter().map(|r| r.steps_to_center_last_100))
                .unwrap_or(0.0),
            stay_fraction_last_100: mean(rows.iter().map(|r| r.stay_fraction_last_100))
                .unwrap_or(0.0),
            stay_fraction_reached_last_100: mean(
                rows.iter().filter_map(|r| r.stay_fraction_reached_last_100),
            ),
            mean_return_last_100: mean(rows.iter().map(|r| r.mean_return_last_100)).unwrap_or(0.0),
        }
    }
}

impl FirstWindow<f64> {
    /// The mean over seeds.
    pub fn mean<'a>(rows: impl IntoIterator<Item = &'a FirstWindow<usize>>) -> Self {
        let rows: Vec<_> = rows.into_iter().collect();
        FirstWindow {
            falls_first_100: mean(rows.iter().map(|r| r.falls_first_100 as f64)).unwrap_or(0.0),
            steps_to_center_first_100: mean(rows.iter().map(|r| r.steps_to_center_first_100))
                .unwrap_or(0.0),
            stay_fraction_first_100: mean(rows.iter().map(|r| r.stay_fraction_first_100))
                .unwrap_or(0.0),
            stay_fraction_reached_first_100: mean(
                rows.iter()
                    .filter_map(|r| r.stay_fraction_reached_first_100),
            ),
            mean_return_first_100: mean(rows.iter().map(|r| r.mean_return_first_100))
                .unwrap_or(0.0),
        }
    }
}

impl WalkWindow {
    /// The walking measures of `records` (every field `None` when they
    /// are not walking episodes); `step_m` is the gait's step, by which
    /// [`learner::walk::WalkRecord::walks`] judges an episode.
    pub fn of(records: &[EpisodeRecord], step_m: f64) -> Self {
        let Some(w) = learner::walk::WalkMetrics::of(records) else {
            return WalkWindow::default();
        };
        let walked: Vec<_> = records
            .iter()
            .filter(|r| !r.fell)
            .filter_map(|r| r.walk.filter(|w| w.walks(r.steps, step_m)))
            .collect();
        let seconds: f64 = walked.iter().map(|w| w.seconds).sum();
        let distance: f64 = walked.iter().map(|w| w.distance_m).sum();
        WalkWindow {
            distance_last_100_m: Some(w.distance_m),
            speed_m_per_min: Some(w.speed_m_per_min),
            walking_speed_m_per_min: (seconds > 0.0).then(|| distance / seconds * 60.0),
            cycles_last_100: Some(w.cycles),
            max_board_tilt_deg: Some(w.max_board_tilt_deg),
        }
    }

    /// The mean over the rows that have each field.
    pub fn mean<'a>(rows: impl IntoIterator<Item = &'a WalkWindow>) -> Self {
        let rows: Vec<_> = rows.into_iter().collect();
        let of = |f: fn(&WalkWindow) -> Option<f64>| mean(rows.iter().filter_map(|r| f(r)));
        WalkWindow {
            distance_last_100_m: of(|r| r.distance_last_100_m),
            speed_m_per_min: of(|r| r.speed_m_per_min),
            walking_speed_m_per_min: of(|r| r.walking_speed_m_per_min),
            cycles_last_100: of(|r| r.cycles_last_100),
            max_board_tilt_deg: rows
                .iter()
                .filter_map(|r| r.max_board_tilt_deg)
                .reduce(f64::max),
        }
    }
}

impl BaselineSummary {
    /// The baseline's seeds and their mean.
    pub fn of(per_seed: Vec<BaselineSeed>) -> Self {
        BaselineSummary {
            last: LastWindow::mean(per_seed.iter().map(|s| &s.last)),
            walk: WalkWindow::mean(per_seed.iter().map(|s| &s.walk)),
            per_seed,
        }
    }
}

/// The mean of `values`, `None` when there are none.
pub fn mean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Summaries for the tests of their readers.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// A seed that balanced (or walked) perfectly in its last 100 episodes.
    pub fn good_seed(seed: u64) -> SeedSummary {
        SeedSummary {
            seed,
            last: LastWindow {
                falls_last_100: 0,
                steps_to_center_last_100: 1.0,
                stay_fraction_last_100: 1.0,
                stay_fraction_reached_last_100: Some(1.0),
                mean_return_last_100: 0.0,
            },
            first: FirstWindow {
                falls_first_100: 80,
                steps_to_center_first_100: 20.0,
                stay_fraction_first_100: 0.3,
                stay_fraction_reached_first_100: Some(0.4),
                mean_return_first_100: -9.0,
            },
            walk: WalkWindow {
                distance_last_100_m: Some(1.8),
                speed_m_per_min: Some(0.95),
                walking_speed_m_per_min: Some(0.95),
                cycles_last_100: Some(25.0),
                max_board_tilt_deg: Some(0.0),
            },
            walks_last_100: Some(true),
            episodes_to_stable: Some(250),
            greedy_stable_from: Some(250),
            greedy_last_steps: Some(100),
            greedy_last_distance_m: Some(1.8),
            greedy_last_walked: Some(true),
        }
    }

    /// A walking run of `seeds`, its means recomputed, its random policy
    /// and open-loop gait falling `random_falls` and `open_falls` times.
    pub fn run(seeds: Vec<SeedSummary>, random_falls: usize, open_falls: usize) -> RunSummary {
        let baseline = |falls| {
            BaselineSummary::of(
                seeds
                    .iter()
                    .map(|s| BaselineSeed {
                        seed: s.seed,
                        last: LastWindow {
                            falls_last_100: falls,
                            stay_fraction_last_100: 0.04,
                            ..s.last
                        },
                        walk: WalkWindow::default(),
                    })
                    .collect(),
            )
        };
        let count = |f: fn(&SeedSummary) -> bool| Some(seeds.iter().filter(|s| f(s)).count());
        RunSummary {
            learner: Learner::Paper,
            scenario: Scenario::Walk,
            reward: RewardKind::Continuous,
            terrain: "plain".into(),
            payload_kg: 0.0,
            episodes: 3000,
            max_steps: 100,
            seeds: seeds.len(),
            window_episodes: 100,
            elapsed_s: 1.0,
            actions_per_s: 1.0,
            seed_seconds_total: 1.0,
            threads: 1,
            mean: MeanSummary {
                last: LastWindow::mean(seeds.iter().map(|s| &s.last)),
                first: FirstWindow::mean(seeds.iter().map(|s| &s.first)),
                walk: WalkWindow::mean(seeds.iter().map(|s| &s.walk)),
                falls_last_100_max: seeds.iter().map(|s| s.last.falls_last_100).max().unwrap(),
                episodes_to_stable: None,
                greedy_stable_from: Some(250.0),
                greedy_last_steps: None,
                greedy_last_distance_m: None,
                seeds_stable: count(|s| s.episodes_to_stable.is_some()),
                seeds_stable_walking: count(|s| s.stable_walking_from().is_some()),
                seeds_greedy_stable: count(|s| s.greedy_stable_from.is_some()),
                paper_stable_from: None,
            },
            random_policy: baseline(random_falls),
            per_seed: seeds.clone(),
            greedy_check_every: Some(50),
            stable_window: Some(StableWindow {
                episodes: 100,
                falls_at_most: 2,
            }),
            open_loop: Some(baseline(open_falls)),
        }
    }

    /// `n` seeds that walked perfectly.
    pub fn good_run(n: u64) -> RunSummary {
        run((0..n).map(good_seed).collect(), 100, 100)
    }
}

#[cfg(test)]
mod tests;
