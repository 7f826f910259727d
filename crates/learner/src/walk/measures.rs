//! What a window of walks measured, and from which episode walking was
//! stable: this project's rule and the paper's own reading of its
//! Figure 21.

use serde::{Deserialize, Serialize};

use super::WalkRecord;

/// The walking measures over a window of episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkMetrics {
    /// Mean forward distance per episode (m).
    pub distance_m: f64,
    /// Distance over simulated time, all episodes together (m/min).
    pub speed_m_per_min: f64,
    /// Mean gait cycles per episode.
    pub cycles: f64,
    /// Largest seesaw tilt in any episode (degrees).
    pub max_board_tilt_deg: f64,
}

impl WalkMetrics {
    /// The measures of `records` (`None` if none is a walking episode).
    pub fn of(records: &[crate::episode::EpisodeRecord]) -> Option<WalkMetrics> {
        let walks: Vec<WalkRecord> = records.iter().filter_map(|r| r.walk).collect();
        if walks.is_empty() {
            return None;
        }
        let n = walks.len() as f64;
        let distance: f64 = walks.iter().map(|w| w.distance_m).sum();
        let seconds: f64 = walks.iter().map(|w| w.seconds).sum();
        Some(WalkMetrics {
            distance_m: distance / n,
            speed_m_per_min: if seconds > 0.0 {
                distance / seconds * 60.0
            } else {
                0.0
            },
            cycles: walks.iter().map(|w| w.cycles as f64).sum::<f64>() / n,
            max_board_tilt_deg: walks
                .iter()
                .map(|w| w.max_board_tilt_deg)
                .fold(0.0, f64::max),
        })
    }
}

/// The window of episodes stability is judged over (the paper's "last
/// 100").
pub const STABLE_WINDOW: usize = 100;

/// The falls a window may have for walking to count as stable (2%): this
/// project's rule, stricter than the paper's reading of Figure 21.
pub const STABLE_FALLS: usize = 2;

/// The first episode from which every later window of `window` episodes
/// has at most `max_falls` falls (the paper's "stable walking"); `None` when
/// no complete window follows such an episode.
pub fn episodes_to_stable(
    records: &[crate::episode::EpisodeRecord],
    window: usize,
    max_falls: usize,
) -> Option<usize> {
    if window == 0 || records.len() < window {
        return None;
    }
    let mut falls_before = vec![0usize; records.len() + 1];
    for (i, r) in records.iter().enumerate() {
        falls_before[i + 1] = falls_before[i] + usize::from(r.fell);
    }
    let last_start = records.len() - window;
    let failing = (0..=last_start)
        .rev()
        .find(|&k| falls_before[k + window] - falls_before[k] > max_falls);
    match failing {
        None => Some(0),
        Some(k) if k < last_start => Some(k + 1),
        Some(_) => None,
    }
}

/// The paper's own reading of stability (its Figure 21: "the walking steps
/// could be maintained for more than 100 steps after 2200 episodes"): the
/// first episode from which every later window of `window` episodes of
/// `survived` (actions survived per episode, averaged over the seeds) has
/// a mean of at least `least`; `None` when no complete window follows
/// such an episode.
pub fn paper_stable_from(survived: &[f64], window: usize, least: f64) -> Option<usize> {
    if window == 0 || survived.len() < window {
        return None;
    }
    let mut sum_before = vec![0.0; survived.len() + 1];
    for (i, s) in survived.iter().enumerate() {
        sum_before[i + 1] = sum_before[i] + s;
    }
    let last_start = survived.len() - window;
    let failing = (0..=last_start)
        .rev()
        .find(|&k| (sum_before[k + window] - sum_before[k]) / (window as f64) < least);
    match failing {
        None => Some(0),
        Some(k) if k < last_start => Some(k + 1),
        Some(_) => None,
    }
}

/// The actions an episode survived, as the paper's Figure 21 counts them:
/// one that ends without a fall, at the step limit or the finish line,
/// survived all `max_steps`.
pub fn survived(record: &crate::episode::EpisodeRecord, max_steps: usize) -> usize {
    if record.fell {
        record.steps
    } else {
        max_steps
    }
}

/// [`survived`] per episode, averaged over the seeds (the paper's Figure
/// 21 curve).
pub fn survived_curve(seeds: &[&[crate::episode::EpisodeRecord]], max_steps: usize) -> Vec<f64> {
    let episodes = seeds.iter().map(|r| r.len()).min().unwrap_or(0);
    (0..episodes)
        .map(|e| {
            let total: usize = seeds.iter().map(|r| survived(&r[e], max_steps)).sum();
            total as f64 / seeds.len() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_stability_holds_from_the_first_window_that_stays_at_99() {
        // 300 episodes: the mean survives 50 actions until episode 150,
        // then 100. A window from k has mean 100 - 50 * (150 - k) / 100.
        let curve: Vec<f64> = (0..300)
            .map(|e| if e < 150 { 50.0 } else { 100.0 })
            .collect();
        // At least 99 needs at most 2 episodes of 50: k >= 148, and the
        // window from 147 (three of them) is at 98.5.
        assert_eq!(paper_stable_from(&curve, 100, 99.0), Some(148));
        // Episode 150 two actions short: the window from 148 falls to
        // 98.98, so it holds one episode later.
        let mut earlier = curve.clone();
        earlier[150] = 98.0;
        assert_eq!(paper_stable_from(&earlier, 100, 99.0), Some(149));
        // Two falls at once in the last window: never stable.
        let mut late = curve;
        late[298] = 0.0;
        late[299] = 0.0;
        assert_eq!(paper_stable_from(&late, 100, 99.0), None);
        assert_eq!(paper_stable_from(&[100.0; 50], 100, 99.0), None);
    }
}
