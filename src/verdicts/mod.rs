//! The verdicts of `biped reproduce`: pure functions from typed
//! measurements to whether a claim of the paper holds here, each stating
//! its criterion. A claim reads "reproduced" only when learning made it so:
//! each criterion is one an untrained table fails (tested below, and by a
//! reproduction too short to learn anything).

use crate::plots::seeds;
use crate::summary::{RunSummary, SeedSummary};
use learner::episode::EpisodeRecord;
use learner::walk::WalkRecord;
use serde::{Deserialize, Serialize};

/// The paper's window: "the last 100 episodes".
pub const PAPER_WINDOW: usize = 100;

/// The distance the paper's Qp walks on the plain (m, "1 m in about 300 steps").
pub const QP_DISTANCE_M: f64 = 1.0;

/// Steps within which the paper's Qp falls on the seesaw ("after about 30").
pub const QP_SEESAW_FALL_STEPS: usize = 100;

/// The pace the paper's walk approaches (m/min).
pub const PAPER_SPEED_M_PER_MIN: f64 = 0.9;

/// The swing of the seesaw board (degrees) that shows a walk tipped it:
/// from the stop it rests on toward the other, half its range (±2.5).
pub const BOARD_SWING_DEG: f64 = 2.5;

/// Seeds each run needs for the rank test of an "earlier" claim.
pub const MIN_SEEDS_FOR_TEST: usize = 5;

/// Significance of the rank test.
pub const SIGNIFICANCE: f64 = 0.05;

/// Falls a stable table may have under exploration (%): training's rule
/// ([`learner::walk::STABLE_FALLS`] in a window) as a share.
pub const STABLE_FALLS_PERCENT: f64 =
    learner::walk::STABLE_FALLS as f64 / learner::walk::STABLE_WINDOW as f64 * 100.0;

/// Whether a criterion holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// It holds.
    Holds,
    /// It does not.
    Fails,
    /// Too few seeds to test it.
    TooFewSeeds,
}

/// A criterion applied to our measurements.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// Whether it holds.
    pub outcome: Outcome,
    /// What we measured, in words and numbers.
    pub ours: String,
    /// What it takes to hold.
    pub criterion: String,
    /// The one-sided p-value, for a claim decided by a rank test.
    pub p_value: Option<f64>,
    /// For a claim of stable walking: when the seeds became stable, by
    /// our rule and by the paper's measure.
    pub stability: Option<Stability>,
}

/// When a run's walking became stable, both ways.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// The seeds stable and walking, by our rule.
    pub seeds_stable: usize,
    /// The run's seeds.
    pub seeds: usize,
    /// Their mean episode of stable walking (`None`: no seed is).
    pub mean_episode: Option<f64>,
    /// The paper's measure: the first episode from which the 100-episode
    /// mean of the actions survived, over the seeds, stays at 99 or more.
    pub papers_episode: Option<usize>,
}

impl Verdict {
    fn new(holds: bool, ours: String, criterion: impl Into<String>) -> Verdict {
        Verdict {
            outcome: if holds {
                Outcome::Holds
            } else {
                Outcome::Fails
            },
            ours,
            criterion: criterion.into(),
            p_value: None,
            stability: None,
        }
    }

    /// Whether it holds.
    pub fn holds(&self) -> bool {
        self.outcome == Outcome::Holds
    }
}

/// A greedy (or exploring) walk of a table, as `biped eval` ran it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Walked {
    /// Actions taken.
    pub steps: usize,
    /// Whether it fell.
    pub fell: bool,
    /// What it achieved.
    pub walk: WalkRecord,
    /// The gait's step (m), by which [`WalkRecord::walks`] judges it.
    pub step_m: f64,
}

impl Walked {
    /// The walk of `record`, a walking episode (`None` otherwise).
    pub fn of(record: &EpisodeRecord, step_m: f64) -> Option<Walked> {
        Some(Walked {
            steps: record.steps,
            fell: record.fell,
            walk: record.walk?,
            step_m,
        })
    }

    /// Walked `metres` without a fall.
    fn covers(&self, metres: f64) -> bool {
        !self.fell && self.walk.distance_m >= metres
    }

    fn describe(&self) -> String {
        format!(
            "{} steps, {:.2} m, {}",
            self.steps,
            self.walk.distance_m,
            if self.fell {
                "fell"
            } else if self.walk.finished {
                "to the finish line"
            } else {
                "no fall"
            }
        )
    }
}

/// One exploration rate of the exploration floor: a table's walks with
/// random actions mixed in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FloorWalk {
    /// The probability of a random action.
    pub epsilon: f64,
    /// Where the paper uses it.
    pub label: String,
    /// Walks that fell.
    pub falls: usize,
    /// The same, in percent of the walks.
    pub falls_percent: f64,
    /// Mean distance per walk (m).
    pub distance_m: f64,
}

/// Mean and population standard deviation.
fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// One-leg balance (Figs. 15 to 18): the ZMP kept in the central area.
pub fn balance(run: &RunSummary) -> Verdict {
    let stays: Vec<f64> = run
        .per_seed
        .iter()
        .map(|s| s.last.stay_fraction_last_100)
        .collect();
    let (stay, sd) = mean_sd(&stays);
    let max_falls = run.mean.falls_last_100_max;
    let window = run.window_episodes;
    let ours = format!(
        "stay {stay:.3} ± {sd:.3} over the last {window} episodes (an episode never reaching the centre counts 0; {} over those that reach it); at most {max_falls} falls in a seed's last {window}; {:.1} actions to the centre against the random policy's {:.1}",
        run.mean
            .last
            .stay_fraction_reached_last_100
            .map_or("-".into(), |s| format!("{s:.3}")),
        run.mean.last.steps_to_center_last_100,
        run.random_policy.last.steps_to_center_last_100,
    );
    Verdict::new(
        window >= PAPER_WINDOW && max_falls <= 1 && stay >= 0.95,
        ours,
        "reproduced when every seed's last 100 episodes have at most 1 fall and the mean stay over all of them is at least 0.95",
    )
}

/// Stable walking by the paper's episode (`paper_episodes`, scaled by
/// `scale` in a short reproduction): every seed stable and walking.
pub fn stable_walking(run: &RunSummary, paper_episodes: f64, scale: f64) -> Verdict {
    let limit = paper_episodes * scale;
    let seeds = run.per_seed.len();
    let stable: Vec<f64> = run
        .per_seed
        .iter()
        .filter_map(SeedSummary::stable_walking_from)
        .map(|e| e as f64)
        .collect();
    let only_stable = run
        .per_seed
        .iter()
        .filter(|s| {
            s.episodes_to_stable.is_some()
                && s.stable_walking_from().is_none()
                && s.greedy_last_walked != Some(false)
        })
        .count();
    let table_falls = run
        .per_seed
        .iter()
        .filter(|s| s.episodes_to_stable.is_some() && s.greedy_last_walked == Some(false))
        .count();
    let (mean, sd) = mean_sd(&stable);
    let exploring = if stable.is_empty() {
        format!(
            "no seed stable and walking in {} episodes (last {}: {:.0} falls)",
            run.episodes, run.window_episodes, run.mean.last.falls_last_100
        )
    } else {
        format!(
            "{mean:.0} ± {sd:.0} episodes ({} of {seeds} stable and walking)",
            stable.len()
        )
    };
    let standing = if only_stable > 0 {
        format!("; {only_stable} more stable but standing or walking in place")
    } else {
        String::new()
    };
    let fixed = if table_falls > 0 {
        format!(
            "; {table_falls} more stable while learning, but the final table alone does not walk"
        )
    } else {
        String::new()
    };
    let greedy = match (run.mean.greedy_stable_from, run.mean.seeds_greedy_stable) {
        (Some(from), Some(n)) => format!("; greedy policy walks from {from:.0} ({n} of {seeds})"),
        _ => "; no seed's greedy policy walks every later check".into(),
    };
    // Shown beside ours, never in its place.
    let papers = match run.mean.paper_stable_from {
        Some(from) => format!("; the paper's measure (Figure 21: the 100-episode mean of the actions survived, over the seeds, at least 99) from episode {from}"),
        None => "; the paper's measure (Figure 21: the 100-episode mean of the actions survived, over the seeds, at least 99): never".into(),
    };
    Verdict {
        stability: Some(Stability {
            seeds_stable: stable.len(),
            seeds,
            mean_episode: (!stable.is_empty()).then_some(mean),
            papers_episode: run.mean.paper_stable_from,
        }),
        ..Verdict::new(
            seeds > 0 && stable.len() == seeds && mean <= limit,
            format!("{exploring}{standing}{fixed}{greedy}{papers}"),
            format!(
                "reproduced when every seed walks stably (at most 2 falls in every later 100 episodes, exploration included, its last 100 walk on, not in place, and its final table walks greedily) on average by episode {limit:.0}"
            ),
        )
    }
}

/// "`earlier` becomes stable sooner than `later`": the episodes of stable
/// walking of each run's seeds, a seed that never got there ranked after
/// every seed that did, in both runs alike; decided by a one-sided
/// Mann-Whitney U test.
pub fn earlier(earlier: &RunSummary, later: &RunSummary) -> Verdict {
    let episodes = |run: &RunSummary| -> Vec<f64> {
        run.per_seed
            .iter()
            .map(|s| s.stable_walking_from().map_or(f64::INFINITY, |e| e as f64))
            .collect()
    };
    let (a, b) = (episodes(earlier), episodes(later));
    let describe = |v: &[f64]| {
        let stable = v.iter().filter(|e| e.is_finite()).count();
        let median = match bioloid::stats::median(v) {
            Some(m) if m.is_finite() => format!("median {m:.0}"),
            _ => "median never".into(),
        };
        format!("{median} ({stable} of {} stable and walking)", v.len())
    };
    let criterion = format!(
        "reproduced when a one-sided Mann-Whitney U test over the seeds finds the first run's episodes of stable walking smaller (p < {SIGNIFICANCE}; a seed never stable ranks last in either run; at least {MIN_SEEDS_FOR_TEST} seeds a run)"
    );
    let mut ours = format!("{} against {} episodes", describe(&a), describe(&b));
    if a.len() < MIN_SEEDS_FOR_TEST || b.len() < MIN_SEEDS_FOR_TEST {
        ours += &format!(
            "; too few seeds for the test ({} and {})",
            seeds(a.len()),
            seeds(b.len())
        );
        return Verdict {
            outcome: Outcome::TooFewSeeds,
            ..Verdict::new(false, ours, criterion)
        };
    }
    let p = mann_whitney_less(&a, &b);
    ours += &format!("; p = {p:.3}");
    Verdict {
        p_value: Some(p),
        ..Verdict::new(p < SIGNIFICANCE, ours, criterion)
    }
}

/// Walking speed after learning, from the run's own walks: the last
/// window's episodes that ended without a fall and walked.
pub fn walking_speed(run: &RunSummary) -> Verdict {
    let speeds: Vec<f64> = run
        .per_seed
        .iter()
        .filter_map(|s| s.walk.walking_speed_m_per_min)
        .collect();
    let seeds = run.per_seed.len();
    let (mean, sd) = mean_sd(&speeds);
    let ours = if speeds.is_empty() {
        format!(
            "no episode of the last {} walks without a fall",
            run.window_episodes
        )
    } else {
        format!(
            "{mean:.2} ± {sd:.2} m/min over the last {} episodes' walks without a fall ({} of {seeds} seeds have some)",
            run.window_episodes,
            speeds.len()
        )
    };
    Verdict::new(
        seeds > 0 && speeds.len() == seeds && mean >= PAPER_SPEED_M_PER_MIN,
        ours,
        format!("reproduced when every seed's last 100 episodes hold walks without a fall and their mean pace is at least {PAPER_SPEED_M_PER_MIN} m/min"),
    )
}

/// Control: the scripted gait alone falls, so walking needs the balance
/// actions.
pub fn open_loop_falls(run: &RunSummary) -> Verdict {
    let Some(open) = &run.open_loop else {
        return Verdict::new(
            false,
            "not a walking run".into(),
            "a walking run's open-loop episodes",
        );
    };
    let window = run.window_episodes as f64;
    Verdict::new(
        open.last.falls_last_100 >= 0.8 * window,
        format!(
            "{:.0} falls in {window:.0} episodes",
            open.last.falls_last_100
        ),
        "holds when the open-loop gait falls in at least 80% of its episodes",
    )
}

/// Control: a random policy does not balance on one leg, so balance needs
/// learning.
pub fn random_balance_falls(run: &RunSummary) -> Verdict {
    let window = run.window_episodes as f64;
    let random = &run.random_policy.last;
    Verdict::new(
        random.falls_last_100 >= 0.5 * window,
        format!(
            "{:.0} falls in {window:.0} episodes, stay {:.3}",
            random.falls_last_100, random.stay_fraction_last_100
        ),
        "holds when a uniformly random policy falls in at least half its episodes from the same starts",
    )
}

/// The seesaw tilts under the walking robot: a table's walk carries the
/// robot past the pivot and the board swings from the stop it rested on.
pub fn seesaw_tilt(walk: &Walked) -> Verdict {
    let w = &walk.walk;
    Verdict::new(
        w.crossed_pivot && w.board_swing_deg >= BOARD_SWING_DEG,
        format!(
            "the board swung {:.1} degrees ({:.1} at most from level); the walk {} the pivot ({})",
            w.board_swing_deg,
            w.max_board_tilt_deg,
            if w.crossed_pivot {
                "crossed"
            } else {
                "did not cross"
            },
            walk.describe()
        ),
        format!("reproduced when the seesaw's own table walks the robot past the pivot and the board swings at least {BOARD_SWING_DEG} degrees from where it rested"),
    )
}

/// Qp (Fig. 24): walks the plain, 1 m without a fall, and falls on the
/// seesaw within 100 steps.
pub fn qp_transfer(plain: &Walked, seesaw: &Walked) -> Verdict {
    Verdict::new(
        plain.covers(QP_DISTANCE_M) && seesaw.fell && seesaw.steps <= QP_SEESAW_FALL_STEPS,
        format!(
            "plain: {}; seesaw: {}",
            plain.describe(),
            seesaw.describe()
        ),
        format!("reproduced when the plain's table walks {QP_DISTANCE_M} m on the plain without a fall and falls on the seesaw within {QP_SEESAW_FALL_STEPS} steps"),
    )
}

/// Qp' (Fig. 27): after learning the seesaw it still walks the plain.
pub fn qp_prime_walks(plain: &Walked) -> Verdict {
    let walks_on = plain.walk.walks(plain.steps, plain.step_m);
    Verdict::new(
        !plain.fell && walks_on && (plain.steps >= 300 || plain.walk.distance_m >= QP_DISTANCE_M),
        format!("plain: {}", plain.describe()),
        format!("reproduced when it walks the plain without a fall for 300 steps or {QP_DISTANCE_M} m, walking on, not standing or in place"),
    )
}

/// This project's check of the stable rows: a table that walks the plain
/// greedily, walked under the paper's exploration rates, falls in at most
/// 2% of its walks. A table that does not walk says nothing.
pub fn exploration_floor(table: &Walked, floor: &[FloorWalk], rates: &[&str]) -> Verdict {
    let at: Vec<&FloorWalk> = rates
        .iter()
        .filter_map(|label| floor.iter().find(|w| w.label == *label))
        .collect();
    let falls = at
        .iter()
        .map(|w| {
            format!(
                "{:.0}% at epsilon {:.4} ({})",
                w.falls_percent, w.epsilon, w.label
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let walks = table.covers(QP_DISTANCE_M);
    let ours = if walks {
        format!(
            "the table (greedily: {}) falls in {falls}",
            table.describe()
        )
    } else {
        format!(
            "the table does not walk greedily ({}), so its floor says nothing; {falls}",
            table.describe()
        )
    };
    Verdict::new(
        walks && at.len() == rates.len() && at.iter().all(|w| w.falls_percent <= STABLE_FALLS_PERCENT),
        ours,
        "reproduced when a table that walks the plain greedily falls in at most 2% of its walks at the paper's exploration rates; Q-learning learns the greedy walk, not one that tolerates random actions, so where this fails the paper's stable rows cannot be met",
    )
}

/// This project's check of what exploration costs: of single actions in
/// place of a walking table's own (`biped probe`), at most 2% lead to a
/// fall. A table that does not walk says nothing.
pub fn single_action_tolerance(table: &Walked, fatal_percent: f64, trials: usize) -> Verdict {
    let walks = table.covers(QP_DISTANCE_M);
    let ours = if walks {
        format!(
            "{fatal_percent:.1}% of {trials} single actions led to a fall (greedily: {})",
            table.describe()
        )
    } else {
        format!(
            "the table does not walk greedily ({}), so its tolerance says nothing; {fatal_percent:.1}% of {trials}",
            table.describe()
        )
    };
    Verdict::new(
        walks && trials > 0 && fatal_percent <= STABLE_FALLS_PERCENT,
        ours,
        "reproduced when a table that walks the plain greedily falls after at most 2% of single actions in place of its own, each followed by 20 greedy decisions",
    )
}

/// The exact one-sided p-value of the Mann-Whitney U test that `a` tends
/// to be smaller than `b`: the probability, under the permutations of the
/// pooled values between the groups, of a rank sum of `a` as small as the
/// one seen. Ties (the never-stable seeds, `f64::INFINITY`) take their
/// mean rank, and the distribution is that of those mid-ranks, so the
/// test stays exact with ties.
pub fn mann_whitney_less(a: &[f64], b: &[f64]) -> f64 {
    let mut pooled: Vec<(f64, bool)> = a
        .iter()
        .map(|&v| (v, true))
        .chain(b.iter().map(|&v| (v, false)))
        .collect();
    pooled.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Twice the mid-ranks (1-based), integers.
    let mut ranks = vec![0usize; pooled.len()];
    let mut i = 0;
    while i < pooled.len() {
        let j = (i..pooled.len())
            .find(|&j| pooled[j].0 != pooled[i].0)
            .unwrap_or(pooled.len());
        for r in &mut ranks[i..j] {
            *r = i + 1 + j;
        }
        i = j;
    }
    let observed: usize = pooled
        .iter()
        .zip(&ranks)
        .filter(|((_, in_a), _)| *in_a)
        .map(|(_, r)| r)
        .sum();
    // ways[k][s]: subsets of k of the values seen so far with rank sum s.
    let (n, k) = (pooled.len(), a.len());
    let top = ranks.iter().sum::<usize>();
    let mut ways = vec![vec![0.0f64; top + 1]; k + 1];
    ways[0][0] = 1.0;
    for &r in &ranks {
        for size in (1..=k).rev() {
            for s in (r..=top).rev() {
                ways[size][s] += ways[size - 1][s - r];
            }
        }
    }
    let total: f64 = ways[k].iter().sum();
    let at_most: f64 = ways[k][..=observed.min(top)].iter().sum();
    debug_assert!(n >= k);
    at_most / total
}

#[cfg(test)]
mod tests;
