//! The scenario a run learns, built from its configuration: one-leg balance
//! or walking, behind one interface for training, evaluation and baselines.

use crate::balance::Balance;
use crate::config::{Scenario, TrainConfig};
use crate::episode::{run_episode, Environment, EpisodeRecord, Policy};
use crate::walk::{Stillness, Unplaced, Walk};
use crate::{episode_rng, QTable, StateEncoder, Stream};
use bioloid::{Backend, Simulated};
use rand::RngExt;

/// A scenario: on a simulation `S` its start states settled and ready to
/// copy per episode ([`Task::new`]); on the real robot, which moves to its
/// starts itself, none ([`Task::on_robot`]).
#[derive(Clone)]
pub enum Task<S> {
    /// One-leg balance from 8 start postures.
    Balance(Box<Balance<S>>),
    /// Walking the gait.
    Walk(Box<Walk<S>>),
}

impl<S: Simulated> Task<S> {
    /// Builds `config`'s scenario on `robot` (its scene and payload).
    ///
    /// # Errors
    /// As [`Balance::place`] or [`Walk::place`].
    pub fn new(config: &TrainConfig, robot: &S) -> Result<Task<S>, S::Error> {
        Ok(match config.scenario {
            Scenario::Balance => Task::Balance(Box::new(Balance::place(robot, config.grain)?)),
            Scenario::Walk => Task::Walk(Box::new(with_states_of(
                Walk::place(robot, config.gait, config.grain, config.phase_end)?,
                config,
            ))),
        })
    }

    /// Runs episode `episode` of `seed` with `policy` from its start (the
    /// same for every policy), with `config`'s reward and step limit.
    /// `open_loop` runs the walking gait without balance actions (no
    /// effect on balance).
    ///
    /// # Errors
    /// The simulation fails.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        table: &mut QTable,
        policy: Policy,
        config: &TrainConfig,
        seed: u64,
        episode: usize,
        record_zmp: bool,
        open_loop: bool,
    ) -> Result<EpisodeRecord, S::Error> {
        let start = start_of(seed, episode, self.start_count());
        // Only learning draws a world; checks and baselines see the scene.
        let world =
            episode_world(config, seed, episode).filter(|_| matches!(policy, Policy::Learn { .. }));
        let perturb = |robot: &mut S| match &world {
            Some((perturb, channel)) => {
                robot.set_live_perturbation(perturb)?;
                robot.set_live_channel(channel)
            }
            None => Ok(()),
        };
        let mut env: Box<dyn Environment<Error = S::Error> + '_> = match self {
            Task::Balance(balance) => {
                let mut env = balance.episode(start);
                perturb(&mut env.robot)?;
                Box::new(env)
            }
            Task::Walk(walk) => {
                let mut env = walk.episode(open_loop);
                perturb(&mut env.robot)?;
                Box::new(env)
            }
        };
        self.value_fresh_entries(table, policy, config);
        run_placed(
            env.as_mut(),
            start,
            table,
            policy,
            config,
            (seed, episode),
            record_zmp,
        )
    }
}

impl Task<Unplaced> {
    /// Builds `config`'s scenario for `robot`, a robot of `weight_n`
    /// newtons that moves to its starts itself (the real one): for
    /// balance it first finds the start postures on the robot
    /// ([`Balance::find_on`]).
    ///
    /// # Errors
    /// As [`Balance::find_on`].
    pub fn on_robot<B: Backend>(
        config: &TrainConfig,
        robot: &mut B,
        weight_n: f64,
    ) -> Result<Task<Unplaced>, B::Error> {
        Ok(match config.scenario {
            Scenario::Balance => {
                Task::Balance(Box::new(Balance::find_on(robot, config.grain, weight_n)?))
            }
            Scenario::Walk => Task::Walk(Box::new(with_states_of(
                Walk::for_robot(config.gait, config.grain, config.phase_end, weight_n),
                config,
            ))),
        })
    }
}

impl<S> Task<S> {
    /// The state encoder (one phase for balance, four for walking).
    pub fn encoder(&self) -> StateEncoder {
        match self {
            Task::Balance(balance) => balance.encoder(),
            Task::Walk(walk) => walk.encoder(),
        }
    }

    /// The ideal region of each stage: balance's one, or each learned
    /// walking stage's ([`Walk::ideal_regions`]).
    pub fn ideal_regions(&self) -> Vec<crate::IdealRegion> {
        match self {
            Task::Balance(balance) => vec![balance.region()],
            Task::Walk(walk) => walk.ideal_regions(),
        }
    }

    /// Number of start states (walking always starts the same way).
    pub fn start_count(&self) -> usize {
        match self {
            Task::Balance(balance) => balance.start_count(),
            Task::Walk(_) => 1,
        }
    }

    /// The one-leg balance scenario, if that is the task.
    pub fn balance(&self) -> Option<&Balance<S>> {
        match self {
            Task::Balance(balance) => Some(balance),
            Task::Walk(_) => None,
        }
    }

    /// Before a learning episode: values the table's fresh entries by its
    /// action model, if it has one ([`crate::model`]).
    fn value_fresh_entries(&self, table: &mut QTable, policy: Policy, config: &TrainConfig) {
        if let (Policy::Learn { .. }, Some(effects)) = (policy, table.effects.clone()) {
            crate::model::value_fresh_entries(
                table,
                &self.encoder(),
                &effects,
                &self.ideal_regions(),
                &config.reward_fn(),
                config.gamma,
                config.initial_q,
            );
        }
    }

    /// Runs episode `episode` of `seed` on `robot`, any backend (the real
    /// robot, say), standing on both feet: it first moves to the episode's
    /// start (the same as in simulation), then `policy` acts until a fall,
    /// the step limit or a safety stop.
    ///
    /// # Errors
    /// The backend's: on hardware a safety stop, with the torque off.
    #[allow(clippy::too_many_arguments)]
    pub fn run_on<B: Backend>(
        &self,
        robot: &mut B,
        table: &mut QTable,
        policy: Policy,
        config: &TrainConfig,
        (seed, episode): (u64, usize),
        record_zmp: bool,
    ) -> Result<EpisodeRecord, B::Error> {
        let start = start_of(seed, episode, self.start_count());
        self.value_fresh_entries(table, policy, config);
        let mut placed = |env: &mut dyn Environment<Error = B::Error>| {
            run_placed(
                env,
                start,
                table,
                policy,
                config,
                (seed, episode),
                record_zmp,
            )
        };
        match self {
            Task::Balance(balance) => {
                balance.move_to_start(robot, start)?;
                placed(&mut balance.episode_on(robot))
            }
            Task::Walk(walk) => {
                walk.move_to_start(robot)?;
                placed(&mut walk.episode_on(robot, false))
            }
        }
    }
}

/// `walk` with the state, the reflex and the timing `config` gives it: the
/// ZMP's motion, the first step's own stage, the retry reflex, decisions
/// once still.
fn with_states_of<S>(walk: Walk<S>, config: &TrainConfig) -> Walk<S> {
    let still = Stillness {
        decision_m: config.decide_when_still_mm / 1000.0,
        rest_m: config.rest_when_still_mm / 1000.0,
        window_s: config.still_window_s,
    };
    walk.with_zmp_motion(config.zmp_motion_mm)
        .with_first_step_stage(config.first_step_stage)
        .with_retry_after(config.retry_after)
        .with_stillness(still)
}

/// Runs `policy` in `env`, set up at start posture `start` for episode
/// `episode` of `seed`, with that episode's own random actions and
/// `config`'s reward and step limit.
///
/// # Errors
/// As [`run_episode`].
fn run_placed<E: Environment + ?Sized>(
    env: &mut E,
    start: usize,
    table: &mut QTable,
    policy: Policy,
    config: &TrainConfig,
    (seed, episode): (u64, usize),
    record_zmp: bool,
) -> Result<EpisodeRecord, E::Error> {
    let mut rng = episode_rng(seed, episode, Stream::Actions);
    let mut record = run_episode(
        env,
        table,
        policy,
        &config.reward_fn(),
        config.max_steps,
        &mut rng,
        record_zmp,
    )?;
    record.start = start;
    Ok(record)
}

/// The robot and channel a learning episode draws (`[randomize]` on the
/// robot's own `[robot.perturb]` and `[robot.channel]`), or `None` when the
/// configuration draws nothing.
fn episode_world(
    config: &TrainConfig,
    seed: u64,
    episode: usize,
) -> Option<(bioloid::Perturbation, bioloid::Channel)> {
    let randomize = &config.randomize;
    randomize.draws_in(episode).then(|| {
        let mut rng = episode_rng(seed, episode, Stream::World);
        let robot = randomize.draw(&config.robot.perturb, &mut rng);
        (
            robot,
            randomize.draw_channel(&config.robot.channel, &mut rng),
        )
    })
}

/// The start of a seed's episode, the same for every policy.
pub fn start_of(seed: u64, episode: usize, starts: usize) -> usize {
    episode_rng(seed, episode, Stream::Start).random_range(0..starts)
}
