//! The one-leg balance scenario (the paper's section 4.1): the robot stands
//! on its right foot, starts from one of 8 postures that put the ZMP off the
//! sole's centre in 8 directions, and must bring it to the centre and keep
//! it there.

use crate::episode::{Environment, Observation};
use crate::{IdealRegion, StateEncoder};
use robot::actions::{self, Direction, JointAction, ACTION_COUNT};
use robot::posture::{one_leg_stance, Posture};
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

    /// What the controller sees of `robot`: the stance foot's ZMP label, or
    /// the fallen state once the one-leg stance is lost (a fall, or the
    /// free foot carrying [`FREE_FOOT_LOAD_FRACTION`] of the weight).
    pub fn observe(&self, robot: &Robot) -> Observation {
        let free_load: f64 = robot.foot_forces(STANCE.other()).iter().sum();
        let lost = robot.fallen() || free_load > FREE_FOOT_LOAD_FRACTION * robot.weight();
        let zmp = if lost { None } else { robot.zmp(STANCE) };
        Observation {
            state: zmp.map_or(self.encoder.fallen(), |z| self.encoder.encode(0, &z)),
            zmp,
            region: self.region,
        }
    }

    /// Sets `robot`'s goal for `action`. Actions are relative: each adds
    /// to the posture the servos hold, clamped to the joints' ranges.
    pub fn command(&self, robot: &mut Robot, action: usize) {
        let angles = actions::angles_for(&self.actions[action], STANCE);
        let goal = actions::apply(robot.goal(), &angles);
        robot.set_goal(&goal);
    }
}

/// One episode of [`Balance`]: a robot of its own.
pub struct BalanceEpisode<'a> {
    /// The robot.
    pub robot: Robot,
    scenario: &'a Balance,
}

impl Environment for BalanceEpisode<'_> {
    fn observe(&self) -> Observation {
        self.scenario.observe(&self.robot)
    }

    fn act(&mut self, action: usize) -> Result<Observation, RobotError> {
        self.scenario.command(&mut self.robot, action);
        self.robot.step_control()?;
        Ok(self.observe())
    }
}
