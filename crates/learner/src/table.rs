//! The table and how it learns and chooses: eq. (1) with a constant or a
//! visit-count rate, Watkins's trace, the exploration schedules of eq. (5),
//! epsilon-greedy choice (with the shield) and the seeded random streams.

use crate::{centring, episode, model, StateEncoder, FALL_REWARD};
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Exploration schedules.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Exploration {
    /// The same epsilon in every episode.
    Constant {
        /// Probability of a random action.
        epsilon: f64,
    },
    /// Eq. (5): `epsilon(e) = 1 / (1 + exp(e / T))`.
    Logistic {
        /// The temperature T (the paper's 500).
        temperature: f64,
    },
}

impl Exploration {
    /// Epsilon in episode `episode` (from 0).
    pub fn epsilon(&self, episode: usize) -> f64 {
        match *self {
            Exploration::Constant { epsilon } => epsilon,
            Exploration::Logistic { temperature } => {
                1.0 / (1.0 + (episode as f64 / temperature).exp())
            }
        }
    }
}

/// How far eq. (1) moves an entry toward its target on an update.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepSize {
    /// The same `alpha` on every update: the paper's eq. (1). An entry
    /// then holds little more than its last outcome when alpha is near 1.
    Constant {
        /// The learning rate.
        alpha: f64,
    },
    /// `max(alpha / n^power, floor)` on an entry's n-th update (n from 1):
    /// the first visit moves it by `alpha`, later ones average the
    /// outcomes seen (with power 1 and alpha 1, the running mean), down
    /// to `floor`, so that an entry still follows a changing world.
    Visits {
        /// The rate of an entry's first update.
        alpha: f64,
        /// How fast the rate decays with the visits.
        power: f64,
        /// The rate it decays to at least.
        floor: f64,
    },
}

impl StepSize {
    /// The rate of an entry's `n`-th update (n from 1).
    pub fn rate(&self, n: u32) -> f64 {
        match *self {
            StepSize::Constant { alpha } => alpha,
            StepSize::Visits {
                alpha,
                power,
                floor,
            } => (alpha / f64::from(n.max(1)).powf(power)).max(floor),
        }
    }
}

/// A Q-table: one row per state, one column per action, and how often
/// each entry has been updated.
#[derive(Clone, Debug, PartialEq)]
pub struct QTable {
    /// The values.
    pub values: Array2<f64>,
    /// Updates of each entry so far (what [`StepSize::Visits`] decays by).
    pub visits: Array2<u32>,
    /// The actions' ZMP shifts seen so far, when fresh entries are valued
    /// by them ([`model`]).
    pub effects: Option<model::ActionEffects>,
    /// The shield's threshold: a state updated fewer times than this in
    /// all is acted in by the centring action ([`QTable::own_choice`]);
    /// 0 for no shield.
    pub shield_visits: u32,
    /// Each entry's chance of a fall before the episode ends, discounted
    /// by the decisions to it, learned across the gait's phases, when a
    /// phase's end is charged the next phase's risk of a fall
    /// ([`Successor::NextStage`]); `None` otherwise.
    pub fall_risk: Option<Array2<f64>>,
}

impl QTable {
    /// All zeros.
    pub fn zeros(states: usize, actions: usize) -> QTable {
        QTable::filled(states, actions, 0.0)
    }

    /// Every entry `value`.
    pub fn filled(states: usize, actions: usize, value: f64) -> QTable {
        QTable {
            values: Array2::from_elem((states, actions), value),
            visits: Array2::zeros((states, actions)),
            effects: None,
            shield_visits: 0,
            fall_risk: None,
        }
    }

    /// The table another run starts from (a transfer): each entry updated
    /// at all counts as updated once, so that the new task's outcomes
    /// soon outweigh the old ones, and entries never updated stay fresh.
    pub fn for_transfer(mut self) -> QTable {
        self.visits.mapv_inplace(|n| n.min(1));
        self
    }

    /// The best action of a state (the lowest index among ties).
    pub fn greedy(&self, state: usize) -> usize {
        let row = self.values.row(state);
        (0..row.len()).fold(0, |best, a| if row[a] > row[best] { a } else { best })
    }

    /// The controller's own action after `seen`: the table's best, or,
    /// with a shield, where the state's entries were updated fewer than
    /// `shield_visits` times in all, the centring table's action for the
    /// ZMP's label ([`centring::centring_table`]: the label's centre
    /// steered straight at the ideal point), so that a state the table
    /// knows little is not acted in by whichever barely-learned entry
    /// happens to lead.
    pub fn own_choice(&self, seen: &episode::Observation) -> usize {
        match seen.zmp {
            Some(zmp) if self.shielded(seen.state) => {
                let (row, column) = StateEncoder::label(&zmp);
                centring::centring_action(&model::label_centre(row, column), &seen.region)
            }
            _ => self.greedy(seen.state),
        }
    }

    /// Whether the shield acts in `state` ([`QTable::own_choice`]).
    pub fn shielded(&self, state: usize) -> bool {
        self.shield_visits > 0
            && self
                .visits
                .row(state)
                .iter()
                .map(|&n| u64::from(n))
                .sum::<u64>()
                < u64::from(self.shield_visits)
    }

    /// The value eq. (1) looks on to from `state`: its best entry, less
    /// `risk` of what a uniformly random action there would lose against
    /// it (`risk = 0`: the paper's max; `risk = epsilon`: the value of
    /// acting epsilon-greedily, as expected SARSA takes it).
    pub fn state_value(&self, state: usize, risk: f64) -> f64 {
        let row = self.values.row(state);
        let best = row[self.greedy(state)];
        if risk == 0.0 {
            best
        } else {
            best + risk * (row.mean().unwrap_or(best) - best)
        }
    }

    /// The chance of a fall that [`QTable::learn_fall_risk`] looks on to
    /// from `state`: its greedy action's, plus `risk` of what a uniformly
    /// random action there would add; 0 without a fall-risk table.
    pub fn fall_risk_of(&self, state: usize, risk: f64) -> f64 {
        let Some(falls) = &self.fall_risk else {
            return 0.0;
        };
        let row = falls.row(state);
        let greedy = row[self.greedy(state)];
        greedy + risk * (row.mean().unwrap_or(greedy) - greedy)
    }

    /// Moves the fall risk of `(state, action)` toward its target: 1 after
    /// a fall (`next` is `None`), else `gamma` times the risk of `next`'s
    /// state, whatever its stage ([`QTable::fall_risk_of`]), at the rate of
    /// the entry's visits so far. Nothing without a fall-risk table.
    pub fn learn_fall_risk(
        &mut self,
        state: usize,
        action: usize,
        next: Option<(usize, f64)>,
        step: &StepSize,
        gamma: f64,
    ) {
        if self.fall_risk.is_none() {
            return;
        }
        let target = match next {
            None => 1.0,
            Some((next, risk)) => gamma * self.fall_risk_of(next, risk),
        };
        let alpha = step.rate(self.visits[[state, action]]);
        if let Some(falls) = &mut self.fall_risk {
            let p = &mut falls[[state, action]];
            *p += alpha * (target - *p);
        }
    }

    /// Eq. (1): `Q(s,a) += alpha (r + gamma V(s') - Q(s,a))`, alpha by
    /// `step` for this entry's visit, `V` as [`Successor`] says. Returns
    /// the temporal difference, `r + gamma V(s') - Q(s,a)` before the
    /// update, which an eligibility trace passes back.
    pub fn update(
        &mut self,
        state: usize,
        action: usize,
        reward: f64,
        next: Successor,
        step: &StepSize,
        gamma: f64,
    ) -> f64 {
        let future = match next {
            Successor::Terminal => 0.0,
            Successor::Within { state, risk } => self.state_value(state, risk),
            // Written as the difference of the two values (not `risk x
            // loss`, which rounds otherwise) so tables stay bit for bit
            // those measured in docs/MEASUREMENTS.md.
            Successor::NextStage { state, risk } => {
                self.state_value(state, risk) - self.state_value(state, 0.0)
                    + FALL_REWARD * self.fall_risk_of(state, risk)
            }
        };
        let n = &mut self.visits[[state, action]];
        *n = n.saturating_add(1);
        let alpha = step.rate(*n);
        let q = &mut self.values[[state, action]];
        let difference = reward + gamma * future - *q;
        *q += alpha * difference;
        difference
    }

    /// Passes a temporal difference back along `trace`: each earlier
    /// entry moves by its own rate (by its visits so far, not counting
    /// this as a visit) times `difference` times its eligibility.
    pub fn credit(&mut self, trace: &Trace, difference: f64, step: &StepSize) {
        for &(state, action, eligibility) in &trace.entries {
            let alpha = step.rate(self.visits[[state, action]]);
            self.values[[state, action]] += alpha * eligibility * difference;
        }
    }
}

/// The eligibility trace of Watkins's Q(lambda): the entries acted on
/// since the last exploratory action or the start of the stage, each
/// with the weight `(gamma lambda)^k` a later temporal difference k
/// decisions on passes to it. One revisited is weighted afresh
/// (replacing traces).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    entries: Vec<(usize, usize, f64)>,
}

impl Trace {
    /// Weights below this are dropped: 20 decisions back at
    /// `gamma lambda` = 0.72.
    const LEAST: f64 = 1e-3;

    /// After the update of `(state, action)`: every weight decays by
    /// `decay` (`gamma lambda`) and the entry joins with `decay`, the
    /// weight the next decision's difference passes to it.
    pub fn push(&mut self, state: usize, action: usize, decay: f64) {
        self.entries.retain_mut(|(s, a, weight)| {
            *weight *= decay;
            (*s, *a) != (state, action) && *weight >= Trace::LEAST
        });
        if decay >= Trace::LEAST {
            self.entries.push((state, action, decay));
        }
    }

    /// Forgets every entry: after an exploratory action, or at a stage's
    /// end.
    pub fn clear(&mut self) {
        self.entries.clear();
    }
}

/// What an update of eq. (1) looks on to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Successor {
    /// Nothing: a fall, or the end of an episode's task.
    Terminal,
    /// A state of the same task: its value, less `risk` of a random
    /// action's loss there ([`QTable::state_value`]).
    Within {
        /// The state reached.
        state: usize,
        /// The share of random actions the value allows for.
        risk: f64,
    },
    /// The first state of the next, separately rewarded stage (a gait
    /// phase's end, phases not chained): not its value, only the risk
    /// part, `risk` of what a random action there would lose, so that a
    /// phase ending where one stray action fells the robot is worth less
    /// than one ending where none does; and, with a fall-risk table, the
    /// fall reward times the state's chance of a fall before the episode
    /// ends ([`QTable::fall_risk_of`]), so that a phase ending where the
    /// walk is doomed phases later is worth less too.
    NextStage {
        /// The state reached.
        state: usize,
        /// The share of random actions the value allows for.
        risk: f64,
    },
}

/// Epsilon-greedy choice: a random one of `table`'s actions with
/// probability `epsilon`, else `own`, the controller's own
/// ([`QTable::own_choice`]).
pub fn epsilon_greedy(table: &QTable, rng: &mut ChaCha8Rng, own: usize, epsilon: f64) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..table.values.ncols())
    } else {
        own
    }
}

/// What a random stream is for: each gets its own, so that the start
/// postures are the same whichever policy runs.
#[derive(Clone, Copy, Debug)]
pub enum Stream {
    /// The start posture of an episode.
    Start,
    /// The random actions of an episode.
    Actions,
    /// The world a learning episode's simulation draws (`[randomize]`).
    World,
}

/// The generator of one seed's episode and purpose. Every episode has its
/// own stream, so a run resumed at any episode draws what an uninterrupted
/// one would, whatever ran before it on the thread.
pub fn episode_rng(seed: u64, episode: usize, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let episode = episode as u64;
    rng.set_stream(match stream {
        Stream::Start => 2 * episode,
        Stream::Actions => 2 * episode + 1,
        // Counted down from the top, clear of the two streams above, which
        // every earlier run's tables were drawn with.
        Stream::World => u64::MAX - episode,
    });
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::IdealRegion;
    use bioloid::Zmp;

    #[test]
    fn a_filled_table_starts_every_entry_at_its_value() {
        let table = QTable::filled(401, 24, -2.0);
        assert_eq!(table.values.dim(), (401, 24));
        assert!(table.values.iter().all(|&q| q == -2.0));
    }

    #[test]
    fn a_visit_count_rate_averages_the_outcomes() {
        // alpha 1 / n: the entry is the mean of the rewards seen.
        let step = StepSize::Visits {
            alpha: 1.0,
            power: 1.0,
            floor: 0.0,
        };
        let mut table = QTable::filled(2, 1, -10.0);
        for reward in [-1.0, -3.0, -2.0, -6.0] {
            table.update(0, 0, reward, Successor::Terminal, &step, 0.9);
        }
        assert!((table.values[[0, 0]] + 3.0).abs() < 1e-12);
        // The paper's constant 0.9 keeps little more than the last one.
        let mut paper = QTable::filled(2, 1, -10.0);
        for reward in [-1.0, -3.0, -2.0, -6.0] {
            paper.update(
                0,
                0,
                reward,
                Successor::Terminal,
                &StepSize::Constant { alpha: 0.9 },
                0.9,
            );
        }
        assert!((paper.values[[0, 0]] + 5.6).abs() < 0.1);
        let floored = StepSize::Visits {
            alpha: 0.9,
            power: 1.0,
            floor: 0.05,
        };
        assert_eq!(floored.rate(1), 0.9);
        assert!((floored.rate(3) - 0.3).abs() < 1e-12);
        assert_eq!(floored.rate(100), 0.05);
    }

    #[test]
    fn a_risk_share_charges_what_a_random_action_would_lose() {
        // A state whose best action keeps 0 and whose other three fall (-10).
        let mut table = QTable::filled(2, 4, -10.0);
        table.values[[1, 2]] = 0.0;
        let constant = StepSize::Constant { alpha: 1.0 };
        let looked_on = |table: &mut QTable, next| {
            table.update(0, 0, -1.0, next, &constant, 0.9);
            table.values[[0, 0]]
        };
        // The paper's max looks on to 0; a tenth of random actions lose
        // 7.5 on average, 0.75; a phase's end is charged that part alone.
        let charged = -1.0 + 0.9 * -0.75;
        let within = |risk| Successor::Within { state: 1, risk };
        let next_stage = |risk| Successor::NextStage { state: 1, risk };
        for (next, expected) in [
            (within(0.0), -1.0),
            (within(0.1), charged),
            (next_stage(0.1), charged),
            (next_stage(0.0), -1.0),
        ] {
            let q = looked_on(&mut table, next);
            assert!((q - expected).abs() < 1e-12, "{next:?}: {q}");
        }
        // A state where every action is as good risks nothing.
        table.values.row_mut(1).fill(-3.0);
        let q = looked_on(&mut table, next_stage(0.1));
        assert!((q + 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_phases_end_is_charged_a_fall_phases_later_only_with_a_fall_risk_table() {
        // Three phases' states 0, 1 and 2: action 0 in state 2 falls, and
        // state 1's greedy action 0 leads to state 2.
        let constant = StepSize::Constant { alpha: 1.0 };
        let ended_phase = |fall_risk: bool| {
            let mut table = QTable::filled(3, 2, -1.0);
            table.values[[2, 0]] = 0.0;
            table.values[[1, 0]] = 0.0;
            if fall_risk {
                table.fall_risk = Some(Array2::zeros((3, 2)));
            }
            table.learn_fall_risk(2, 0, None, &constant, 0.9);
            table.learn_fall_risk(1, 0, Some((2, 0.0)), &constant, 0.9);
            let next = Successor::NextStage {
                state: 1,
                risk: 0.0,
            };
            table.update(0, 0, 0.0, next, &constant, 0.9);
            (table.values[[0, 0]], table.fall_risk_of(1, 0.0))
        };
        // The fall two phases on is 0.9 likely, discounted, from state 1,
        // and the end of phase 0 that reaches it is worth 0.9 x 10 x 0.9 less.
        let (q, risk) = ended_phase(true);
        assert!((risk - 0.9).abs() < 1e-12, "{risk}");
        assert!((q + 8.1).abs() < 1e-12, "{q}");
        assert_eq!(ended_phase(false), (0.0, 0.0));
    }

    #[test]
    fn a_trace_passes_a_fall_back_to_the_greedy_actions_before_it() {
        let mut table = QTable::zeros(4, 2);
        let half = StepSize::Constant { alpha: 0.5 };
        let (gamma, lambda) = (0.9, 0.5);
        let within = |state| Successor::Within { state, risk: 0.0 };
        let mut trace = Trace::default();
        // Two uneventful decisions, then a fall.
        for (state, next) in [(0, 1), (1, 2)] {
            let difference = table.update(state, 0, 0.0, within(next), &half, gamma);
            assert_eq!(difference, 0.0);
            table.credit(&trace, difference, &half);
            trace.push(state, 0, gamma * lambda);
        }
        let difference = table.update(2, 0, -10.0, Successor::Terminal, &half, gamma);
        assert_eq!(difference, -10.0);
        table.credit(&trace, difference, &half);
        // The falling entry by its rate, the one before by 0.45 of that,
        // the first by 0.45 squared.
        assert_eq!(table.values[[2, 0]], -5.0);
        assert!((table.values[[1, 0]] - 0.5 * 0.45 * -10.0).abs() < 1e-12);
        assert!((table.values[[0, 0]] - 0.5 * 0.45 * 0.45 * -10.0).abs() < 1e-12);
        // A revisited entry is weighted afresh, not twice.
        trace.push(1, 0, 0.45);
        trace.push(1, 0, 0.45);
        assert_eq!(
            trace
                .entries
                .iter()
                .filter(|e| (e.0, e.1) == (1, 0))
                .count(),
            1
        );
        trace.clear();
        assert!(trace.entries.is_empty());
    }

    #[test]
    fn the_shield_steers_where_the_table_knows_little_and_not_elsewhere() {
        use bioloid::actions::Direction;
        let mut table = QTable::filled(2, 24, -2.0);
        // The table's best in state 0 is action 5, updated 4 times.
        table.values[[0, 5]] = -1.0;
        table.visits[[0, 5]] = 4;
        // In the label 2 rows toward the toe of the sole's centre (its
        // centre 25 mm from the sole's): the centring action is south,
        // level 2.
        let seen = episode::Observation {
            state: 0,
            zmp: Some(Zmp {
                forward: 0.022,
                right: 0.001,
            }),
            region: IdealRegion::sole_center(),
            stage: 0,
            free_foot_loaded: false,
        };
        let south = 8 + Direction::S as usize;
        assert_eq!(table.own_choice(&seen), 5, "no shield");
        table.shield_visits = 5;
        assert!(table.shielded(0));
        assert_eq!(table.own_choice(&seen), south);
        table.visits[[0, 7]] = 1;
        assert!(!table.shielded(0));
        assert_eq!(table.own_choice(&seen), 5, "5 updates in the state");
        // After a fall there is nothing to steer: the table's best.
        table.visits[[0, 7]] = 0;
        let fallen = episode::Observation { zmp: None, ..seen };
        assert_eq!(table.own_choice(&fallen), 5);
    }

    #[test]
    fn eq_5_decays_from_one_half() {
        let schedule = Exploration::Logistic { temperature: 500.0 };
        assert_eq!(schedule.epsilon(0), 0.5);
        assert!((schedule.epsilon(1000) - 0.1192).abs() < 1e-4);
    }

    #[test]
    fn the_update_moves_toward_the_target_and_a_seed_fixes_the_choices() {
        let mut table = QTable::zeros(3, 2);
        table.values[[1, 1]] = 2.0;
        table.update(
            0,
            0,
            -1.0,
            Successor::Within {
                state: 1,
                risk: 0.0,
            },
            &StepSize::Constant { alpha: 0.9 },
            0.9,
        );
        assert!((table.values[[0, 0]] - 0.9 * (-1.0 + 0.9 * 2.0)).abs() < 1e-12);
        assert_eq!(table.visits[[0, 0]], 1);
        let picks = |seed, episode| {
            let mut rng = episode_rng(seed, episode, Stream::Actions);
            let table = QTable::zeros(3, 24);
            (0..50)
                .map(|_| epsilon_greedy(&table, &mut rng, 0, 0.5))
                .collect::<Vec<_>>()
        };
        assert_eq!(picks(7, 3), picks(7, 3));
        assert_ne!(picks(7, 3), picks(8, 3));
        assert_ne!(picks(7, 3), picks(7, 4));
    }
}
