//! Every parameter of a training run, as read from TOML and the command
//! line, and its validation.

mod validate;

pub use crate::presets::Learner;
use crate::walk::PhaseEnd;
use crate::{Exploration, Reward, StepSize};
use bioloid::gait::Gait;
use bioloid::RobotConfig;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
pub use validate::ConfigError;

/// Which task is learned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Balance on one leg (the paper's section 4.1).
    Balance,
    /// Walk the gait, balancing its single-support phases (sections 4.2 to 4.4).
    Walk,
}

/// Which reward of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// Eq. (3).
    Discrete,
    /// Eq. (4).
    Continuous,
}

/// Which exploration schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExplorationKind {
    /// `epsilon` in every episode.
    Constant,
    /// Eq. (5) with `temperature`.
    Logistic,
}

/// Where the exploration schedule starts for a run from a learned table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransferExploration {
    /// At episode 0, as for a fresh table.
    Restart,
    /// At the episodes the starting table was learned for.
    Continue,
}

/// How eq. (1)'s learning rate follows an entry's visits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepSizeKind {
    /// `alpha` on every update (the paper).
    Constant,
    /// `max(alpha / n^alpha_power, alpha_min)` on an entry's n-th update.
    Visits,
}

macro_rules! named_enum {
    ($ty:ty, $what:literal, $($name:literal => $value:expr),+) => {
        impl FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($name => Ok($value),)+
                    _ => Err(format!(
                        concat!("unknown ", $what, " `{}`: expected one of {}"),
                        s,
                        [$($name),+].join(", ")
                    )),
                }
            }
        }
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                $(if *self == $value { return f.write_str($name); })+
                unreachable!()
            }
        }
    };
}

named_enum!(Scenario, "scenario", "balance" => Scenario::Balance, "walk" => Scenario::Walk);
named_enum!(RewardKind, "reward", "discrete" => RewardKind::Discrete, "continuous" => RewardKind::Continuous);
named_enum!(StepSizeKind, "step size", "constant" => StepSizeKind::Constant, "visits" => StepSizeKind::Visits);
named_enum!(ExplorationKind, "exploration", "constant" => ExplorationKind::Constant, "logistic" => ExplorationKind::Logistic);
named_enum!(TransferExploration, "transfer exploration", "restart" => TransferExploration::Restart, "continue" => TransferExploration::Continue);

/// The episodes over which [`TrainConfig::explore_on_falls`] counts the
/// falls: the window of the paper's measures.
pub const FALL_WINDOW: usize = 100;

/// A training run's parameters. Defaults are the paper's Table 1 where it
/// gives them (alpha, gamma, episodes, steps); the rest are ours, documented
/// per field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// The named learner whose parameters these are ([`Learner::Custom`]
    /// when some were changed from its preset).
    pub learner: Learner,
    /// The task.
    pub scenario: Scenario,
    /// The reward.
    pub reward: RewardKind,
    /// Eq. (4)'s penalty per centimetre of distance from the ideal point.
    pub psi_per_cm: f64,
    /// Learning rate of eq. (1), in (0, 1].
    pub alpha: f64,
    /// Whether eq. (1) takes `alpha` on every update (`constant`, the
    /// paper) or a rate that decays with the entry's visits (`visits`).
    pub step_size: StepSizeKind,
    /// With `step_size = "visits"`: the rate of an entry's n-th update is
    /// `alpha / n^alpha_power`, in (0, 2].
    pub alpha_power: f64,
    /// With `step_size = "visits"`: the rate it decays to at least, in
    /// [0, alpha].
    pub alpha_min: f64,
    /// Whether entries not yet updated are valued by a model of each
    /// action's ZMP shift learned from the robot's own readings (its
    /// predicted one-step outcome, [`crate::model`]) instead of
    /// `initial_q` alone. Off in the paper.
    pub model_prior: bool,
    /// Discount of eq. (1), in [0, 1).
    pub gamma: f64,
    /// Walking: whether eq. (1)'s update of the action that reaches a
    /// phase's ideal region bootstraps from the next learned phase's value
    /// (`true`, one Q-learning task over the whole gait) or takes reaching
    /// the region as that phase's goal (`false`, each learned phase its
    /// own balance task, as one-leg balance is). No effect on balance.
    pub chain_phases: bool,
    /// Walking: what ends a learned phase, the stance foot's ZMP in the
    /// phase's region (`zmp`, the paper) or the robot standing on the
    /// stance foot alone with its ZMP there (`unloaded`). No effect on
    /// balance.
    #[serde(default)]
    pub phase_end: PhaseEnd,
    /// Walking: a decision is taken once the robot is still, its seen ZMP
    /// having moved less than this (mm) over the last `still_window_s`, at
    /// the latest after the control interval, so that a quick settle is
    /// decided on quickly and a swaying robot (or board) is waited for.
    /// By the foot sensors and the clock alone. 0 (the paper): every
    /// decision waits the control interval in full.
    pub decide_when_still_mm: f64,
    /// Walking: the rest after each scripted motion (`[gait] settle_s`,
    /// `transfer_settle_s`) ends once the seen ZMP moved less than this
    /// (mm) over the last `still_window_s`; 0 (the paper): every rest in
    /// full.
    pub rest_when_still_mm: f64,
    /// Walking: the window over which `decide_when_still_mm` and
    /// `rest_when_still_mm` measure the ZMP's move (s of the robot's time),
    /// in (0, 1]; a decision or rest ends two windows in at the earliest.
    pub still_window_s: f64,
    /// The value every Q-table entry starts from when no `init_q` is
    /// given (the paper: "initial Q(s,a) arbitrarily"). 0, the best any
    /// reward gives, makes every untried action look best, so a table
    /// keeps trying the untried actions of the states it falls from; -2
    /// puts them below the actions seen to walk and above those seen to
    /// fall; the fall reward, -10, makes standing still look best. The
    /// defaults: each learner's preset (`crates/learner/presets/`).
    pub initial_q: f64,
    /// Episodes per seed.
    pub episodes: usize,
    /// Actions per episode at most.
    pub max_steps: usize,
    /// The exploration schedule. The paper gives none for one-leg balance;
    /// eq. (5) with a temperature of 100 explores early (0.5, 0.12 at
    /// episode 200) and is all but greedy in the last 100 of 1000 episodes.
    pub exploration: ExplorationKind,
    /// Where eq. (5) starts in a run from a learned table (`init_q`):
    /// `restart` at episode 0, exploring half the time as a fresh table
    /// does; `continue` at the episodes the table was learned for (its
    /// file's `episodes`), so a table that walks goes on exploring as
    /// little as it did when it stopped and what it learned is not spent
    /// on random actions. No effect without `init_q` or with the constant
    /// schedule.
    pub transfer_exploration: TransferExploration,
    /// Epsilon of the constant schedule.
    pub epsilon: f64,
    /// The least epsilon of any episode, whatever the schedule gives: a
    /// floor of exploration that keeps the table learning to recover
    /// from stray actions. 0 (the paper) for none.
    pub epsilon_min: f64,
    /// The least epsilon of an episode per share of the run's last
    /// [`FALL_WINDOW`] episodes that fell, in [0, 1]: a run that keeps
    /// falling after its schedule has all but stopped exploring explores
    /// again, in proportion, and one that walks does not. 0 (the paper)
    /// for none.
    pub explore_on_falls: f64,
    /// The share of random actions the value eq. (1) looks on to allows
    /// for, in [0, 1]: 0 (the paper) looks on to the best entry, as
    /// Q-learning does; a share above 0 values a state by what acting
    /// that randomly there would give (expected SARSA), so the greedy
    /// path keeps clear of states where one stray action fells the
    /// robot. With phases not chained, a phase's end is charged only that
    /// risk part of the next phase's first state.
    pub risk: f64,
    /// Lambda of Watkins's Q(lambda), in [0, 1): a fall or a reached
    /// region also moves the greedy actions that led to it, `(gamma
    /// lambda)^k` of the difference k decisions back within the task (a
    /// phase, with phases not chained); 0 (the paper) for the one-step
    /// eq. (1).
    pub trace_lambda: f64,
    /// A shield on the table's own choices: in a state whose entries were
    /// updated fewer than this many times in all, the controller takes
    /// the centring action (the ZMP straight at the ideal point, by the
    /// foot sensors) instead of the table's best, so that the drift a
    /// stray action starts is met by a steering controller where the
    /// table knows little ([`crate::QTable::own_choice`]). Exploratory
    /// actions are not shielded. 0 (the paper) for none.
    pub shield_visits: u32,
    /// Walking: the least move of the ZMP toward the toe or the heel since
    /// the last decision (mm) that the state tells apart from standing
    /// still ([`crate::ZmpMotion`]), so that each label is three states; 0
    /// (the paper) for the label alone.
    pub zmp_motion_mm: f64,
    /// Walking: whether the first cycle's phase 2, where the free foot
    /// stands beside the stance foot rather than a step behind, is a
    /// stage of its own (its own 100 labels), so that a label there and
    /// the same label in a later step are learned apart; off (the paper)
    /// for four learned phases.
    pub first_step_stage: bool,
    /// Walking: the retry reflex. After this many decisions of a learned
    /// phase, and every as many after, a ZMP still outside the phase's
    /// ideal region makes the robot glide back to the phase's key
    /// posture, its action offset dropped, and rest, so that the drift a
    /// stray action starts ends in a posture the table knows. By the
    /// decision count and the foot sensors alone. 0 (the paper): never.
    pub retry_after: usize,
    /// Walking, phases not chained: a fall within this many decisions of
    /// a phase's start is also the fall of the action that ended the
    /// phase before, whose entry is updated as a fall's too. A phase's
    /// end otherwise looks on to nothing of the next phase's value, so a
    /// phase can learn to end where every action of the next one soon
    /// falls, and nothing unlearns it. 0 (the paper): the fall is the
    /// next phase's alone.
    pub handoff_decisions: usize,
    /// Walking, phases not chained: whether a phase's end is charged the
    /// fall reward times the chance, learned in a second value of every
    /// entry, that the robot falls before the episode ends, in whichever
    /// phase ([`crate::QTable::fall_risk`]). The phase's own goal stays
    /// its own (no later phase's reward is looked on to, so hovering
    /// never pays), but a phase that ends where the walk is doomed phases
    /// later learns so. By the foot sensors and falls alone. Off (the
    /// paper): a phase's end looks on to nothing of the next phase's
    /// falls.
    pub chain_fall_risk: bool,
    /// Temperature T of eq. (5), in episodes.
    pub temperature: f64,
    /// Independent runs, seeded `first_seed`, `first_seed + 1`, ...
    pub seeds: usize,
    /// The first seed.
    pub first_seed: u64,
    /// The terrain: `plain`, `seesaw`, `slope:DEG`, or an MJCF file.
    pub terrain: String,
    /// Episodes between two checkpoints of a seed (resume granularity).
    pub checkpoint_every: usize,
    /// A Q-table file every seed starts from instead of one filled with
    /// `initial_q` (the paper's transfer: a table learned in simulation, or
    /// on another terrain); or a run directory of `biped train`, whose seed
    /// k's table starts seed k (transfer compared seed for seed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init_q: Option<std::path::PathBuf>,
    /// The simulated robot.
    pub robot: RobotConfig,
    /// The walking gait's key postures (the walk scenario).
    pub gait: Gait,
    /// How far an action moves the ZMP and how large a region it must
    /// reach: the grain of a decision. A configuration without it (a run
    /// from before it existed) has [`Grain::default`].
    #[serde(default)]
    pub grain: Grain,
    /// Per-episode draws of the simulated world while learning; off
    /// unless set (and then left out of `config.toml`).
    #[serde(skip_serializing_if = "Randomize::is_off")]
    pub randomize: Randomize,
}

/// Domain randomization: each learning episode in simulation draws the
/// world it walks in from the seed and the episode alone, so a seed's
/// tables are the same at any thread count and across `--resume`. Greedy
/// checks, evaluations and the random baseline see the scene as it is.
/// Each draw adds to the robot's own `[robot.perturb]` value, or for a
/// scale multiplies it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomize {
    /// The ground's tilt about the lateral axis, uniform in [-tilt_deg,
    /// tilt_deg] degrees (uphill positive).
    pub tilt_deg: f64,
    /// Each force sensor's gain drawn in 1 +- this, anew every episode.
    #[serde(skip_serializing_if = "is_zero")]
    pub fsr_gain_jitter: f64,
    /// An offset on every force sample, uniform in +- this (N).
    #[serde(skip_serializing_if = "is_zero")]
    pub fsr_offset_n: f64,
    /// The force samples' noise, its standard deviation uniform in [0,
    /// this] (N).
    #[serde(skip_serializing_if = "is_zero")]
    pub fsr_noise_n: f64,
    /// The servos' play, uniform in [0, this] degrees.
    #[serde(skip_serializing_if = "is_zero")]
    pub servo_backlash_deg: f64,
    /// The force readings' age, uniform in [0, this] ms (whole physics
    /// steps).
    #[serde(skip_serializing_if = "is_zero")]
    pub sensor_latency_ms: f64,
    /// The robot's weight times a draw in 1 +- this (as forces; the
    /// inertia the model's).
    #[serde(skip_serializing_if = "is_zero")]
    pub weight_jitter: f64,
    /// A load on the torso's back, uniform in [0, this] kg (as a force).
    #[serde(skip_serializing_if = "is_zero")]
    pub back_load_kg: f64,
    /// The friction times a draw in 1 +- this.
    #[serde(skip_serializing_if = "is_zero")]
    pub friction_jitter: f64,
    /// Every robot body's mass and inertia times a draw in 1 +- this.
    #[serde(skip_serializing_if = "is_zero")]
    pub mass_jitter: f64,
    /// Each robot body's mass and inertia also times its own draw in 1 +-
    /// this, drawn anew every episode.
    #[serde(skip_serializing_if = "is_zero")]
    pub link_mass_jitter: f64,
    /// The share of learning episodes run through the hardware path's
    /// channel ([`bioloid::Channel::HARDWARE`]: goals every 24 ms, force
    /// frames at 100 Hz), drawn each episode; the others run through
    /// `[robot.channel]`.
    #[serde(skip_serializing_if = "is_zero")]
    pub hardware_channel: f64,
    /// Draws in the first this many learning episodes only, the rest
    /// learning on the scene as it is; 0 draws in every episode. A
    /// transfer that continues its table's schedule counts them from the
    /// table's first episode ([`Randomize::continued_from`]).
    #[serde(skip_serializing_if = "is_no_limit")]
    pub episodes: usize,
}

/// For `skip_serializing_if`: [`Randomize::episodes`] unlimited.
fn is_no_limit(episodes: &usize) -> bool {
    *episodes == 0
}

/// For `skip_serializing_if`: a range that draws nothing, left out of
/// `config.toml` so that a run's file names only what it draws.
fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

impl Randomize {
    /// No draw at all: every episode in the scene as it is.
    pub fn is_off(&self) -> bool {
        Randomize {
            episodes: 0,
            ..*self
        } == Randomize::default()
    }

    /// Whether learning episode `episode` (from 0) draws a world.
    pub fn draws_in(&self, episode: usize) -> bool {
        !self.is_off() && (self.episodes == 0 || episode < self.episodes)
    }

    /// These draws for a run whose exploration schedule starts at episode
    /// `schedule_start` (a transfer that continues its table's schedule,
    /// [`TrainConfig::schedule_start`]): a limit counts from the table's
    /// first episode, so draws that ended while the table learned stay
    /// ended.
    pub fn continued_from(&self, schedule_start: usize) -> Randomize {
        if self.episodes == 0 {
            return *self;
        }
        match self.episodes.saturating_sub(schedule_start) {
            0 => Randomize::default(),
            left => Randomize {
                episodes: left,
                ..*self
            },
        }
    }

    /// The robot of one episode: `base` with this table's draws from `rng`
    /// (the tilt first, then each other key that draws, in the order of
    /// the fields, then the seed of the random parts).
    pub fn draw(
        &self,
        base: &bioloid::Perturbation,
        rng: &mut impl rand::Rng,
    ) -> bioloid::Perturbation {
        use rand::RngExt;
        let mut world = *base;
        // Uniform in [low x most, most]; none for a key that draws nothing.
        let mut draw =
            |most: f64, low: f64| (most > 0.0).then(|| rng.random_range(low * most..=most));
        let (either_way, upward) = (-1.0, 0.0);
        if let Some(d) = draw(self.tilt_deg, either_way) {
            world.tilt_deg += d;
        }
        world.fsr_gain_jitter = world.fsr_gain_jitter.max(self.fsr_gain_jitter);
        if let Some(d) = draw(self.fsr_offset_n, either_way) {
            world.fsr_offset_n += d;
        }
        if let Some(d) = draw(self.fsr_noise_n, upward) {
            world.fsr_noise_n += d;
        }
        if let Some(d) = draw(self.servo_backlash_deg, upward) {
            world.servo_backlash_deg += d;
        }
        if let Some(d) = draw(self.sensor_latency_ms, upward) {
            world.sensor_latency_ms += d;
        }
        if let Some(d) = draw(self.weight_jitter, either_way) {
            world.weight_scale *= 1.0 + d;
        }
        if let Some(d) = draw(self.back_load_kg, upward) {
            world.back_load_kg += d;
        }
        if let Some(d) = draw(self.friction_jitter, either_way) {
            world.friction_scale *= 1.0 + d;
        }
        if let Some(d) = draw(self.mass_jitter, either_way) {
            world.mass_scale *= 1.0 + d;
        }
        world.link_mass_jitter = world.link_mass_jitter.max(self.link_mass_jitter);
        if self.fsr_gain_jitter > 0.0 || self.fsr_noise_n > 0.0 || self.link_mass_jitter > 0.0 {
            world.seed = rng.random();
        }
        world
    }

    /// The channel of one episode: the hardware path's with the chance
    /// [`Randomize::hardware_channel`], else `base`; drawn from `rng` (after
    /// [`Randomize::draw`]) only when that chance is above 0, so that
    /// earlier configurations draw what they did.
    pub fn draw_channel(
        &self,
        base: &bioloid::Channel,
        rng: &mut impl rand::Rng,
    ) -> bioloid::Channel {
        use rand::RngExt;
        if self.hardware_channel > 0.0 && rng.random::<f64>() < self.hardware_channel {
            bioloid::Channel::HARDWARE
        } else {
            *base
        }
    }

    /// The two extremes of [`Randomize::draw`] from `base`.
    pub fn extremes(&self, base: &bioloid::Perturbation) -> [bioloid::Perturbation; 2] {
        [-1.0, 1.0].map(|sign: f64| {
            let mut world = *base;
            let up = sign.max(0.0);
            world.tilt_deg += sign * self.tilt_deg;
            world.fsr_gain_jitter = world.fsr_gain_jitter.max(self.fsr_gain_jitter);
            world.fsr_offset_n += sign * self.fsr_offset_n;
            world.fsr_noise_n += up * self.fsr_noise_n;
            world.servo_backlash_deg += up * self.servo_backlash_deg;
            world.sensor_latency_ms += up * self.sensor_latency_ms;
            world.weight_scale *= 1.0 + sign * self.weight_jitter;
            world.back_load_kg += up * self.back_load_kg;
            world.friction_scale *= 1.0 + sign * self.friction_jitter;
            world.mass_scale *= 1.0 + sign * self.mass_jitter;
            world.link_mass_jitter = world.link_mass_jitter.max(self.link_mass_jitter);
            world
        })
    }
}

/// What sets the grain of a decision: the actions' magnitudes and the ideal
/// regions' size. The defaults are the actions of Figure 6 (6 to 19 mm of
/// ZMP shift from a one-leg stance) and regions of the central 4 x 4 of the
/// sole's 10 x 10 labels (+-20 x +-12 mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Grain {
    /// Each level's multiple of its direction's joint angles, levels 1 to 3.
    pub level_scale: [f64; 3],
    /// The side of every ideal region, in ZMP labels of the 10 along and
    /// the 10 across the sole.
    pub region_labels: usize,
}

impl Default for Grain {
    fn default() -> Self {
        Grain {
            level_scale: bioloid::actions::LEVEL_SCALE,
            region_labels: 4,
        }
    }
}

impl Grain {
    /// One-leg balance's: the actions at 0.4, 0.6 and 0.8 of Figure 6's
    /// angles (2 to 8 mm of ZMP shift) and regions of the central 2 x 2
    /// labels (+-10 x +-6 mm). The starts lie 25 mm along or 15 mm across
    /// from the centre, so no single action reaches the region and a
    /// balance takes several decisions, as in the paper's Figures 15 and
    /// 16; with [`Grain::default`]'s every start is one action from it.
    pub fn balance() -> Grain {
        Grain {
            level_scale: [0.4, 0.6, 0.8],
            region_labels: 2,
        }
    }

    /// The 24 joint actions at these levels.
    pub fn actions(&self) -> [bioloid::actions::JointAction; bioloid::actions::ACTION_COUNT] {
        bioloid::actions::table_scaled(self.level_scale)
    }

    /// The ideal region at the sole's centre.
    pub fn center_region(&self) -> crate::IdealRegion {
        crate::IdealRegion::centred(self.region_labels)
    }

    /// The ideal region halfway from the centre to the toe.
    pub fn front_region(&self) -> crate::IdealRegion {
        crate::IdealRegion::front(self.region_labels)
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            learner: Learner::Paper,
            scenario: Scenario::Balance,
            reward: RewardKind::Continuous,
            psi_per_cm: 0.35,
            alpha: 0.9,
            step_size: StepSizeKind::Constant,
            alpha_power: 1.0,
            alpha_min: 0.05,
            model_prior: false,
            gamma: 0.9,
            chain_phases: true,
            phase_end: PhaseEnd::Zmp,
            decide_when_still_mm: 0.0,
            rest_when_still_mm: 0.0,
            still_window_s: 0.04,
            initial_q: 0.0,
            episodes: 1000,
            max_steps: 100,
            exploration: ExplorationKind::Logistic,
            transfer_exploration: TransferExploration::Restart,
            epsilon: 0.05,
            epsilon_min: 0.0,
            explore_on_falls: 0.0,
            risk: 0.0,
            trace_lambda: 0.0,
            shield_visits: 0,
            zmp_motion_mm: 0.0,
            first_step_stage: false,
            retry_after: 0,
            handoff_decisions: 0,
            chain_fall_risk: false,
            temperature: 100.0,
            seeds: 20,
            first_seed: 0,
            terrain: "plain".into(),
            checkpoint_every: 50,
            init_q: None,
            robot: RobotConfig::default(),
            gait: Gait::default(),
            grain: Grain::default(),
            randomize: Randomize::default(),
        }
    }
}

/// The default walking design (`crates/learner/designs/walk.toml`): the
/// gait, grain and control interval `biped train --scenario walk` learns.
pub const WALK_DESIGN: &str = include_str!("../designs/walk.toml");

/// Brings a configuration table written by an earlier version to today's
/// keys: `phase_end` was the gait's (`[gait] phase_end`) and is now the
/// walk's, at the top level; a run written before `transfer_exploration`
/// (its `config.toml`, which lists every key, `learner` and
/// `checkpoint_every` among them) restarted eq. (5) from an `init_q`
/// table, and resumes so.
pub fn upgrade(table: &mut toml::Table) {
    if table.contains_key("learner") && table.contains_key("checkpoint_every") {
        table
            .entry("transfer_exploration")
            .or_insert_with(|| "restart".into());
    }
    let moved = table
        .get_mut("gait")
        .and_then(toml::Value::as_table_mut)
        .and_then(|gait| gait.remove("phase_end"));
    if let Some(phase_end) = moved {
        table.entry("phase_end").or_insert(phase_end);
    }
}

/// Puts `over`'s keys into `base`, table into table.
pub fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(more)) => overlay(inner, more),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl TrainConfig {
    /// The defaults for a scenario and reward with `learner`'s parameters
    /// (its preset file, [`crate::presets`]) over the scenario's design:
    /// balance's finer grain, walking's [`WALK_DESIGN`]. [`Learner::Paper`] gives the
    /// paper's Tables 1 and 2.
    pub fn defaults_for(scenario: Scenario, reward: RewardKind, learner: Learner) -> TrainConfig {
        let design = TrainConfig {
            scenario,
            reward,
            grain: match scenario {
                Scenario::Balance => Grain::balance(),
                Scenario::Walk => Grain::default(),
            },
            ..TrainConfig::default()
        };
        let mut table = toml::Table::try_from(&design).expect("a configuration serialises");
        if scenario == Scenario::Walk {
            let walk: toml::Table = WALK_DESIGN.parse().expect("the embedded design parses");
            overlay(&mut table, walk);
        }
        overlay(&mut table, learner.parameters(scenario, reward));
        let mut config: TrainConfig = table
            .try_into()
            .expect("an embedded preset makes a configuration (tested)");
        config.learner = learner;
        config
    }
}

impl TrainConfig {
    /// The reward function.
    pub fn reward_fn(&self) -> Reward {
        match self.reward {
            RewardKind::Discrete => Reward::Discrete,
            RewardKind::Continuous => Reward::Continuous {
                psi: self.psi_per_cm,
            },
        }
    }

    /// The exploration schedule.
    pub fn schedule(&self) -> Exploration {
        match self.exploration {
            ExplorationKind::Constant => Exploration::Constant {
                epsilon: self.epsilon,
            },
            ExplorationKind::Logistic => Exploration::Logistic {
                temperature: self.temperature,
            },
        }
    }

    /// `table` made ready for this run's learning: this run's shield, an
    /// action model when fresh entries are valued by one, and a fall-risk
    /// table when a phase's end is charged by one (a transferred table's
    /// own, or an empty one), none otherwise.
    pub fn prepare_table(&self, mut table: crate::QTable) -> crate::QTable {
        table.shield_visits = self.shield_visits;
        let shape = table.values.dim();
        table.fall_risk = self.chain_fall_risk.then(|| {
            table
                .fall_risk
                .take()
                .unwrap_or_else(|| ndarray::Array2::zeros(shape))
        });
        table.effects = self.model_prior.then(|| {
            table.effects.take().unwrap_or_else(|| {
                crate::model::ActionEffects::new(self.encoder().phases, table.values.ncols())
            })
        });
        table
    }

    /// The exploration schedule's episode at the first of a run that
    /// starts from a table learned for `table_episodes` episodes.
    pub fn schedule_start(&self, table_episodes: usize) -> usize {
        match self.transfer_exploration {
            TransferExploration::Restart => 0,
            TransferExploration::Continue => table_episodes,
        }
    }

    /// Eq. (1)'s learning rate.
    pub fn step(&self) -> StepSize {
        match self.step_size {
            StepSizeKind::Constant => StepSize::Constant { alpha: self.alpha },
            StepSizeKind::Visits => StepSize::Visits {
                alpha: self.alpha,
                power: self.alpha_power,
                floor: self.alpha_min,
            },
        }
    }

    /// How the next episode of a training run that has learned the
    /// episodes `earlier` acts and learns: eq. (1) with this
    /// configuration's rates, exploring by its schedule at episode
    /// `schedule_start + earlier.len()`, at least
    /// `epsilon_min` and at least `explore_on_falls` times the share of
    /// the last [`FALL_WINDOW`] episodes that fell.
    pub fn learning_policy(
        &self,
        earlier: &[crate::record::EpisodeRecord],
        schedule_start: usize,
    ) -> crate::episode::Policy {
        let recent = &earlier[earlier.len().saturating_sub(FALL_WINDOW)..];
        let fell = recent.iter().filter(|record| record.fell).count();
        let fall_share = fell as f64 / recent.len().max(1) as f64;
        crate::episode::Policy::Learn {
            epsilon: self
                .schedule()
                .epsilon(schedule_start + earlier.len())
                .max(self.epsilon_min)
                .max(self.explore_on_falls * fall_share),
            step: self.step(),
            gamma: self.gamma,
            chain_stages: self.chain_phases,
            risk: self.risk,
            lambda: self.trace_lambda,
            handoff_decisions: self.handoff_decisions,
        }
    }

    /// The state encoder of the scenario: one grid for balance, one per
    /// learned gait phase for walking.
    pub fn encoder(&self) -> crate::StateEncoder {
        crate::StateEncoder {
            phases: match self.scenario {
                Scenario::Balance => 1,
                Scenario::Walk => crate::walk::stages(self.first_step_stage),
            },
            motions: crate::ZmpMotion::classes(self.zmp_motion_mm),
        }
    }

    /// The table seed `seed` starts from, if not one filled with
    /// `initial_q`: the `init_q` file, or seed `seed`'s table in the
    /// `init_q` run directory.
    pub fn init_table_for(&self, seed: u64) -> Option<std::path::PathBuf> {
        let path = self.init_q.as_ref()?;
        Some(if path.is_dir() {
            path.join("qtables").join(format!("seed-{seed:04}.json"))
        } else {
            path.clone()
        })
    }

    /// The seeds of the runs.
    pub fn seed_list(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.seeds as u64).map(|k| self.first_seed + k)
    }
}

#[cfg(test)]
mod tests;
