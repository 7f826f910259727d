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

mod reward;
mod state;
mod table;
pub use reward::{Reward, FALL_REWARD};
pub use state::{IdealRegion, StateEncoder, ZmpMotion, GRID};
pub use table::{
    episode_rng, epsilon_greedy, Exploration, QTable, StepSize, Stream, Successor, Trace,
};

/// Share of the robot's weight on the free foot that means it has touched
/// down: the one-leg stance is lost (balance), or a phase would carry a
/// loaded foot (walking); either ends the episode as a fall, unless the
/// gait's phases end only on an unloaded free foot
/// ([`walk::PhaseEnd::Unloaded`]).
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
    target: &bioloid::posture::Posture,
) -> Result<(), B::Error> {
    let steps = (TRANSITION_S / robot.control_interval_s()).ceil().max(1.0) as usize;
    let from = *robot.goal();
    for k in 1..=steps {
        let t = k as f64 / steps as f64;
        let goal: bioloid::posture::Posture =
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
