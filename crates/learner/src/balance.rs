//! The one-leg balance scenario (the paper's section 4.1): the robot stands
//! on its right foot, starts from one of 8 postures that put the ZMP off the
//! sole's centre in 8 directions, and must bring it to the centre and keep
//! it there.

use crate::episode::{Environment, Observation};
use crate::{IdealRegion, StateEncoder};
use hardware::{Backend, BackendError};
use robot::actions::{self, Direction, JointAction, ACTION_COUNT};
use robot::posture::{one_leg_stance, weight_over, Posture};
use robot::{Foot, Robot, RobotError};

/// The foot the robot balances on.
pub const STANCE: Foot = Foot::Right;

/// The 8 start postures: the one-leg stance with the largest action of
/// each direction applied this many times over, so that the settled ZMP
/// lies off the centre region in that direction and short of the sole's
/// edge (the sole is longer than it is wide, hence the larger multiples
/// along it).
pub const START_POSTURES: [(Direction, f64); 8] = [
    (Direction::N, 2.0),
    (Direction::NE, 1.4),
    (Direction::E, 1.4),
    (Direction::SE, 1.4),
    (Direction::S, 2.4),
    (Direction::SW, 1.2),
    (Direction::W, 1.2),
    (Direction::NW, 1.2),
];

/// Seconds a start posture is held before the episode begins, for the sway
/// of reaching it to die out.
pub const START_SETTLE_S: f64 = 1.5;

/// Share of the robot's weight on the free foot that means it has touched
/// down: the one-leg stance is lost, which ends the episode as a fall.
pub const FREE_FOOT_LOAD_FRACTION: f64 = 0.1;

/// The posture of start `index` (see [`START_POSTURES`]).
pub fn start_posture(index: usize) -> Posture {
    let (direction, times) = START_POSTURES[index];
    let largest = &actions::table()[16 + direction as usize];
    let angles = actions::angles_for(largest, STANCE).map(|a| a * times);
    actions::apply(&one_leg_stance(STANCE), &angles)
}

/// The scenario: its settled start states, built once and cloned per episode.
pub struct Balance {
    starts: Vec<Robot>,
    weight_n: f64,
    encoder: StateEncoder,
    region: IdealRegion,
    actions: [JointAction; ACTION_COUNT],
}

impl Balance {
    /// Settles each start posture of `robot` (any scene) for [`START_SETTLE_S`].
    ///
    /// # Errors
    /// The simulation fails, or a start posture does not stand: the robot
    /// falls, or the stance foot does not carry it.
    pub fn new(robot: &Robot) -> Result<Balance, RobotError> {
        let mut scenario = Balance {
            starts: Vec::new(),
            weight_n: robot.weight(),
            encoder: StateEncoder { phases: 1 },
            region: IdealRegion::sole_center(),
            actions: actions::table(),
        };
        for (index, (direction, _)) in START_POSTURES.iter().enumerate() {
            let mut start = robot.clone();
            start.reset_to(&start_posture(index), Some(STANCE))?;
            start.wait(START_SETTLE_S)?;
            if scenario.observe(&start).zmp.is_none() {
                return Err(RobotError::Scene(format!(
                    "start posture {index} ({direction:?}) does not stand on the {STANCE:?} foot"
                )));
            }
            scenario.starts.push(start);
        }
        Ok(scenario)
    }

    /// Number of start postures.
    pub fn start_count(&self) -> usize {
        self.starts.len()
    }

    /// The state encoder (one phase).
    pub fn encoder(&self) -> StateEncoder {
        self.encoder
    }

    /// The ideal region: the centre of the sole.
    pub fn region(&self) -> IdealRegion {
        self.region
    }

    /// The robot at rest in start `index`, ready for its first action.
    pub fn start(&self, index: usize) -> Robot {
        self.starts[index].clone()
    }

    /// A fresh episode from start `index`.
    pub fn episode(&self, index: usize) -> BalanceEpisode<'_> {
        BalanceEpisode {
            robot: self.start(index),
            scenario: self,
        }
    }

    /// An episode on any backend (the real robot, say), already in its
    /// start posture (see [`Balance::move_to_start`]).
    pub fn episode_on<B: Backend>(&self, robot: B) -> BalanceEpisode<'_, B> {
        BalanceEpisode {
            robot,
            scenario: self,
        }
    }

    /// What the controller sees of `robot`: the stance foot's ZMP label, or
    /// the fallen state once the one-leg stance is lost (a fall, or the
    /// free foot carrying [`FREE_FOOT_LOAD_FRACTION`] of the weight).
    pub fn observe(&self, robot: &impl Backend) -> Observation {
        let forces = robot.forces();
        let free = STANCE.other().sensor_offset();
        let free_load: f64 = forces[free..free + 4].iter().sum();
        let lost = robot.fallen() || free_load > FREE_FOOT_LOAD_FRACTION * self.weight_n;
        let zmp = if lost { None } else { robot.zmp(STANCE) };
        Observation {
            state: zmp.map_or(self.encoder.fallen(), |z| self.encoder.encode(0, &z)),
            zmp,
            region: self.region,
        }
    }

    /// Sets `robot`'s goal for `action`. Actions are relative: each adds
    /// to the posture the servos hold, clamped to the joints' ranges.
    pub fn command(&self, robot: &mut impl Backend, action: usize) {
        let angles = actions::angles_for(&self.actions[action], STANCE);
        let goal = actions::apply(robot.goal(), &angles);
        robot.set_goal(&goal);
    }

    /// Brings a robot standing on both feet (the real one, or the emulator's)
    /// into start posture `index`: weight over the stance foot in
    /// [`TRANSITION_S`], the other foot lifted in as long again, the start
    /// posture in as long again, each by goals interpolated per control
    /// interval; then [`START_SETTLE_S`] of rest. (The simulation places its
    /// starts directly instead.)
    ///
    /// # Errors
    /// As [`Backend::step_control`].
    pub fn move_to_start(
        &self,
        robot: &mut impl Backend,
        index: usize,
    ) -> Result<(), BackendError> {
        let steps = (TRANSITION_S / robot.control_interval_s()).ceil().max(1.0) as usize;
        let waypoints = [
            weight_over(STANCE),
            one_leg_stance(STANCE),
            start_posture(index),
        ];
        for target in waypoints {
            let from = *robot.goal();
            for k in 1..=steps {
                let t = k as f64 / steps as f64;
                let goal: Posture = std::array::from_fn(|j| from[j] + t * (target[j] - from[j]));
                robot.set_goal(&goal);
                robot.step_control()?;
            }
        }
        let rest = (START_SETTLE_S / robot.control_interval_s()).ceil() as usize;
        for _ in 0..rest {
            robot.step_control()?;
        }
        Ok(())
    }
}

/// Seconds of each stage of [`Balance::move_to_start`].
pub const TRANSITION_S: f64 = 1.5;

/// One episode of [`Balance`]: a robot of its own (by default the
/// simulated one).
pub struct BalanceEpisode<'a, B = Robot> {
    /// The robot.
    pub robot: B,
    scenario: &'a Balance,
}

impl<B: Backend> Environment for BalanceEpisode<'_, B> {
    fn observe(&self) -> Observation {
        self.scenario.observe(&self.robot)
    }

    fn act(&mut self, action: usize) -> Result<Observation, RobotError> {
        self.scenario.command(&mut self.robot, action);
        self.robot.step_control().map_err(|e| match e {
            BackendError::Sim(error) => error,
            other => RobotError::Scene(other.to_string()),
        })?;
        Ok(self.observe())
    }
}
