//! Tabular Q-learning on the ZMP, after the reference paper's section 3.
//!
//! - [`StateEncoder`]: the stance sole's ZMP quantised into 10 x 10 labels,
//!   per gait phase, plus one terminal fallen state.
//! - [`Reward`]: the discrete (eq. 3) and continuous (eq. 4) rewards.
//! - [`Exploration`]: constant epsilon, or the logistic schedule of eq. (5).
//! - [`QTable`] and [`epsilon_greedy`]: the table, the update of eq. (1),
//!   and epsilon-greedy choice from explicitly seeded generators (one
//!   stream per seed, episode and purpose: [`episode_rng`]), so a seed fixes
//!   a run bit for bit whatever the thread count or where it was resumed.
//! - [`episode`]: the episode runner (one action per control interval, up
//!   to a step limit, ending at a fall) and the paper's metrics.
//! - [`balance`]: the one-leg balance scenario and its 8 start postures.
//! - [`walk`]: the walking scenario: the gait's learned phases and its paradigm motion.
//! - [`model`]: each action's ZMP shift learned from the robot's
//!   readings, and the fresh values it predicts.
//! - [`centring`]: a hand-made table that steers the ZMP straight at each
//!   stage's ideal point, the reference a design is judged by.
//! - [`config`]: every parameter of a run, with validation.
//! - [`presets`]: the named learners (the paper's, and the default).
//! - [`task`]: the scenario of a run (balance or walking) behind one interface.
//! - [`train`]: learning one seed, the random baseline, greedy evaluation.
//! - [`qfile`]: the versioned, checksummed Q-table file.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod balance;
pub mod centring;
pub mod config;
pub mod episode;
pub mod model;
pub mod presets;
pub mod probe;
pub mod qfile;
pub mod record;
pub mod task;
pub mod train;
pub mod walk;

/// Share of the robot's weight on the free foot that means it has touched
/// down: the one-leg stance is lost (balance), or a phase would carry a
/// loaded foot (walking); either ends the episode as a fall, unless the
/// gait's phases end only on an unloaded free foot
/// ([`robot::gait::PhaseEnd::Unloaded`]).
pub const FREE_FOOT_LOAD_FRACTION: f64 = 0.1;

/// Seconds of each stage of a robot's move to an episode's start
/// ([`balance::Balance::move_to_start`], [`walk::Walk::move_to_start`]):
/// long enough that each control interval's step of the goal is small,
/// since the servos run each step at full speed and a large one makes the
/// robot lurch (at 1.5 s the heel-side balance start fell in the emulator).
pub const TRANSITION_S: f64 = 3.0;

/// Moves `robot`'s goal to `target` over [`TRANSITION_S`], a step of the
/// goal each control interval: a stage of a real robot's move to an
/// episode's start.
///
/// # Errors
/// As [`bioloid::Backend::step_control`].
pub fn glide_to<B: bioloid::Backend>(
    robot: &mut B,
    target: &robot::posture::Posture,
) -> Result<(), B::Error> {
    let steps = (TRANSITION_S / robot.control_interval_s()).ceil().max(1.0) as usize;
    let from = *robot.goal();
    for k in 1..=steps {
        let t = k as f64 / steps as f64;
        let goal: robot::posture::Posture =
            std::array::from_fn(|j| from[j] + t * (target[j] - from[j]));
        robot.set_goal(&goal);
        robot.step_control()?;
    }
    Ok(())
}

/// Holds `robot`'s goal for `seconds` (whole control intervals, rounded up).
///
/// # Errors
/// As [`bioloid::Backend::step_control`].
pub fn rest<B: bioloid::Backend>(robot: &mut B, seconds: f64) -> Result<(), B::Error> {
    for _ in 0..(seconds / robot.control_interval_s()).ceil() as usize {
        robot.step_control()?;
    }
    Ok(())
}

use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::{Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

/// Labels along each axis of the sole (the paper's 100 labels are 10 x 10).
pub const GRID: usize = 10;

/// Maps a ZMP on the stance sole (and a gait phase, and the ZMP's motion)
/// to a state index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateEncoder {
    /// Learned gait phases (1 for one-leg balance).
    pub phases: usize,
    /// Classes of the ZMP's motion since the last decision: 1 (the paper:
    /// the label alone) or [`ZmpMotion::COUNT`].
    pub motions: usize,
}

/// Which way the ZMP moved along the sole since the last decision, beyond
/// a dead band: what a label, which is only where the ZMP is, hides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZmpMotion {
    /// Less than the dead band either way, or the first decision of a phase.
    Still = 0,
    /// Toward the toe.
    TowardToe = 1,
    /// Toward the heel.
    TowardHeel = 2,
}

impl ZmpMotion {
    /// Number of classes.
    pub const COUNT: usize = 3;

    /// The classes each label splits into with a dead band of
    /// `dead_band_mm`: [`ZmpMotion::COUNT`], or 1 (none) at 0.
    pub fn classes(dead_band_mm: f64) -> usize {
        if dead_band_mm > 0.0 {
            ZmpMotion::COUNT
        } else {
            1
        }
    }

    /// The class of a move from `from` to `to`, `dead_band_m` the least
    /// that counts.
    pub fn between(from: &Zmp, to: &Zmp, dead_band_m: f64) -> ZmpMotion {
        let moved = to.forward - from.forward;
        if moved > dead_band_m {
            ZmpMotion::TowardToe
        } else if moved < -dead_band_m {
            ZmpMotion::TowardHeel
        } else {
            ZmpMotion::Still
        }
    }
}

impl StateEncoder {
    /// The paper's encoder: `phases` x 100 labels.
    pub fn labels(phases: usize) -> StateEncoder {
        StateEncoder { phases, motions: 1 }
    }

    /// Number of states: `phases x motions x 100` labels plus the fallen state.
    pub fn state_count(&self) -> usize {
        self.fallen() + 1
    }

    /// The terminal state of a fallen robot.
    pub fn fallen(&self) -> usize {
        self.phases * self.motions * GRID * GRID
    }

    /// The state of label (`row`, `column`) in `phase`, the ZMP moving as
    /// `motion` (class 0 without motion classes).
    pub fn state(&self, phase: usize, motion: usize, row: usize, column: usize) -> usize {
        ((phase * self.motions + motion) * GRID + row) * GRID + column
    }

    /// The states of `phase`, whatever the motion, with each one's label.
    pub fn states_of(&self, phase: usize) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (0..self.motions).flat_map(move |motion| {
            (0..GRID).flat_map(move |row| {
                (0..GRID).map(move |column| (self.state(phase, motion, row, column), row, column))
            })
        })
    }

    /// The label (row toward the toe, column toward the right) of a ZMP,
    /// clamped onto the sole.
    pub fn label(zmp: &Zmp) -> (usize, usize) {
        let cell = |value: f64, size: f64| {
            let unit = (value / size + 0.5).clamp(0.0, 1.0 - f64::EPSILON);
            (unit * GRID as f64) as usize
        };
        (
            cell(zmp.forward, FOOT_LENGTH_M),
            cell(zmp.right, FOOT_WIDTH_M),
        )
    }

    /// State index of a ZMP in a phase (`phase < phases`), not moving.
    pub fn encode(&self, phase: usize, zmp: &Zmp) -> usize {
        self.encode_moving(phase, ZmpMotion::Still, zmp)
    }

    /// State index of a ZMP in a phase, moving as `motion` (ignored
    /// without motion classes).
    pub fn encode_moving(&self, phase: usize, motion: ZmpMotion, zmp: &Zmp) -> usize {
        let (row, column) = Self::label(zmp);
        let motion = if self.motions > 1 { motion as usize } else { 0 };
        self.state(phase, motion, row, column)
    }
}

/// An ideal ZMP region on the sole: a rectangle of labels around an ideal point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IdealRegion {
    /// The ideal point (x0, y0) of eq. (4).
    pub center: Zmp,
    /// Half the region's length along the sole (m).
    pub half_length_m: f64,
    /// Half the region's width (m).
    pub half_width_m: f64,
}

impl IdealRegion {
    /// The centre of the sole: the central 4 x 4 labels.
    pub fn sole_center() -> IdealRegion {
        IdealRegion::centred(4)
    }

    /// The central `labels` x `labels` of the sole's 10 x 10 ZMP labels.
    pub fn centred(labels: usize) -> IdealRegion {
        // labels / 20 of the sole each way (4: exactly 0.2).
        let half = labels as f64 / 20.0;
        IdealRegion {
            center: Zmp::default(),
            half_length_m: half * FOOT_LENGTH_M,
            half_width_m: half * FOOT_WIDTH_M,
        }
    }

    /// The front end of the sole: a region of `labels` x `labels` labels
    /// centred halfway from the centre to the toe (the paper's "centre of
    /// the upper rectangular region of the sole").
    pub fn front(labels: usize) -> IdealRegion {
        IdealRegion {
            center: Zmp {
                forward: 0.25 * FOOT_LENGTH_M,
                right: 0.0,
            },
            ..IdealRegion::centred(labels)
        }
    }

    /// Whether a ZMP lies inside.
    pub fn contains(&self, zmp: &Zmp) -> bool {
        (zmp.forward - self.center.forward).abs() <= self.half_length_m
            && (zmp.right - self.center.right).abs() <= self.half_width_m
    }
}

/// The rewards of eq. (3) and eq. (4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Eq. (3): 0 in the ideal region, -1 elsewhere.
    Discrete,
    /// Eq. (4): 0 in the ideal region, `-psi x distance (cm)` to the ideal point elsewhere.
    Continuous {
        /// The paper's 0.35 per centimetre.
        psi: f64,
    },
}

/// Reward for falling, in both rewards.
pub const FALL_REWARD: f64 = -10.0;

impl Reward {
    /// The reward of reaching `next` (`None`: fallen).
    pub fn of(&self, next: Option<&Zmp>, region: &IdealRegion) -> f64 {
        match next {
            None => FALL_REWARD,
            Some(zmp) if region.contains(zmp) => 0.0,
            Some(zmp) => self.outside(zmp, region),
        }
    }

    /// The reward of a ZMP that has not reached `region`.
    pub fn outside(&self, zmp: &Zmp, region: &IdealRegion) -> f64 {
        match self {
            Reward::Discrete => -1.0,
            Reward::Continuous { psi } => -psi * zmp.distance(&region.center) * 100.0,
        }
    }
}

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
    /// than one ending where none does.
    NextStage {
        /// The state reached.
        state: usize,
        /// The share of random actions the value allows for.
        risk: f64,
    },
}

/// Epsilon-greedy choice: a random action with probability `epsilon`,
/// else the controller's own ([`QTable::own_choice`]).
pub fn epsilon_greedy(
    table: &QTable,
    rng: &mut ChaCha8Rng,
    seen: &episode::Observation,
    epsilon: f64,
) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..table.values.ncols())
    } else {
        table.own_choice(seen)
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
}

/// The generator of one seed's episode and purpose. Every episode has its
/// own stream, so a run resumed at any episode draws what an uninterrupted
/// one would, whatever ran before it on the thread.
pub fn episode_rng(seed: u64, episode: usize, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2 * episode as u64 + stream as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_cover_the_sole_and_clamp_outside() {
        let encoder = StateEncoder::labels(4);
        assert_eq!(encoder.state_count(), 401);
        let toe_right = Zmp {
            forward: 0.05,
            right: 0.03,
        };
        assert_eq!(StateEncoder::label(&toe_right), (9, 9));
        let heel_left = Zmp {
            forward: -0.2,
            right: -0.03,
        };
        assert_eq!(StateEncoder::label(&heel_left), (0, 0));
        assert_eq!(encoder.encode(2, &Zmp::default()), 200 + 5 * GRID + 5);
        // With the ZMP's motion: each phase has 3 grids, still first.
        let moving = StateEncoder {
            phases: 4,
            motions: ZmpMotion::COUNT,
        };
        assert_eq!(moving.state_count(), 1201);
        let toward_heel = moving.encode_moving(2, ZmpMotion::TowardHeel, &Zmp::default());
        assert_eq!(toward_heel, (2 * 3 + 2) * 100 + 55);
        assert_eq!(moving.states_of(3).count(), 300);
        assert_eq!(moving.states_of(3).last(), Some((1199, 9, 9)));
        // The paper's encoder ignores the motion.
        assert_eq!(
            encoder.encode_moving(2, ZmpMotion::TowardToe, &Zmp::default()),
            255
        );
        let from = Zmp::default();
        let to = Zmp {
            forward: 0.003,
            right: 0.01,
        };
        assert_eq!(ZmpMotion::between(&from, &to, 0.002), ZmpMotion::TowardToe);
        assert_eq!(ZmpMotion::between(&to, &from, 0.002), ZmpMotion::TowardHeel);
        assert_eq!(ZmpMotion::between(&from, &to, 0.004), ZmpMotion::Still);
    }

    #[test]
    fn rewards_follow_eq_3_and_eq_4() {
        let region = IdealRegion::sole_center();
        let edge = Zmp {
            forward: 0.04,
            right: 0.0,
        };
        assert_eq!(Reward::Discrete.of(Some(&edge), &region), -1.0);
        assert_eq!(Reward::Discrete.of(Some(&Zmp::default()), &region), 0.0);
        let continuous = Reward::Continuous { psi: 0.35 };
        assert!((continuous.of(Some(&edge), &region) + 1.4).abs() < 1e-12);
        assert_eq!(continuous.of(None, &region), FALL_REWARD);
    }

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
        use robot::actions::Direction;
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
            let seen = episode::Observation {
                state: 0,
                zmp: Some(Zmp::default()),
                region: IdealRegion::sole_center(),
                stage: 0,
                free_foot_loaded: false,
            };
            (0..50)
                .map(|_| epsilon_greedy(&table, &mut rng, &seen, 0.5))
                .collect::<Vec<_>>()
        };
        assert_eq!(picks(7, 3), picks(7, 3));
        assert_ne!(picks(7, 3), picks(8, 3));
        assert_ne!(picks(7, 3), picks(7, 4));
    }
}
