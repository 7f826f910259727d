//! The one-leg balance scenario (the paper's section 4.1): the robot stands
//! on its right foot, starts from one of 8 postures that put the ZMP off the
//! sole's centre in 8 directions, and must bring it to the centre and keep
//! it there.
//!
//! The starts are offsets from a *centred* stance: the one-leg stance moved
//! along the north and east actions until its ZMP settles on the sole's
//! centre on the scene and payload at hand. A payload (or a slope) then
//! changes what the robot carries, not how far off the centre it starts.

use crate::config::Grain;
use crate::episode::{Environment, Observation};
use crate::{glide_to, rest, IdealRegion, StateEncoder, FREE_FOOT_LOAD_FRACTION};
use bioloid::Backend;
use robot::actions::{self, Direction, JointAction, ACTION_COUNT};
use robot::posture::{one_leg_stance, weight_over, Posture};
use robot::{Foot, Robot, RobotError, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

/// The foot the robot balances on.
pub const STANCE: Foot = Foot::Right;

/// The directions of the 8 start postures, each with a first guess of how
/// many times its largest action the start is away from the centred stance
/// (see [`START_OFFSET`] for how far the start really is).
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

/// How far off the centre each start puts the settled ZMP: this fraction
/// of the half sole along the axis it is farther along (half of 50 mm
/// forward or back, of 30 mm sideways). The centre region reaches 0.4 of
/// the half sole, the sole's edge 1.
pub const START_OFFSET: f64 = 0.5;

/// How closely [`START_OFFSET`] is met, in the same units.
const START_OFFSET_TOLERANCE: f64 = 0.02;

/// Seconds a start posture is held before the episode begins, for the sway
/// of reaching it to die out.
pub const START_SETTLE_S: f64 = 1.5;

/// How close to the sole's centre [`centred_stance`] brings the settled ZMP (m).
pub const CENTRING_TOLERANCE_M: f64 = 0.001;

/// `posture` moved by `times` the largest action of `direction` (for the
/// [`STANCE`] foot).
fn shifted(posture: &Posture, direction: Direction, times: f64) -> Posture {
    let largest = &actions::table()[16 + direction as usize];
    let angles = actions::angles_for(largest, STANCE).map(|a| a * times);
    actions::apply(posture, &angles)
}

/// `robot` reset to `posture` on the [`STANCE`] foot and held for
/// [`START_SETTLE_S`], and the ZMP it settles at.
fn settle(robot: &Robot, posture: &Posture) -> Result<(Robot, Zmp), RobotError> {
    let mut settled = robot.clone();
    settled.reset_to(posture, Some(STANCE))?;
    settled.wait(START_SETTLE_S)?;
    match settled.zmp(STANCE) {
        Some(zmp) if !settled.fallen() => Ok((settled, zmp)),
        _ => Err(RobotError::Scene(format!(
            "a balance posture does not stand on the {STANCE:?} foot: {posture:?}"
        ))),
    }
}

/// The one-leg stance moved by multiples of the largest north and east
/// actions so that, held for [`START_SETTLE_S`] on `robot`'s scene with its
/// payload, the ZMP lies within [`CENTRING_TOLERANCE_M`] of the sole's
/// centre. Newton's method on the two multiples, its Jacobian measured once
/// by settling one unit of each.
///
/// # Errors
/// The simulation fails, the stance does not stand, or no such posture is
/// found in a few iterations (the payload or the slope is too much).
pub fn centred_stance(robot: &Robot) -> Result<Posture, RobotError> {
    let base = one_leg_stance(STANCE);
    let posture =
        |north: f64, east: f64| shifted(&shifted(&base, Direction::N, north), Direction::E, east);
    let zmp_at = |north: f64, east: f64| settle(robot, &posture(north, east)).map(|(_, z)| z);
    let origin = zmp_at(0.0, 0.0)?;
    let by_north = zmp_at(1.0, 0.0)?;
    let by_east = zmp_at(0.0, 1.0)?;
    // Columns: the ZMP's change per unit of north and of east.
    let (a, b) = (
        by_north.forward - origin.forward,
        by_east.forward - origin.forward,
    );
    let (c, d) = (by_north.right - origin.right, by_east.right - origin.right);
    let det = a * d - b * c;
    let (mut north, mut east, mut zmp) = (0.0, 0.0, origin);
    for _ in 0..6 {
        if zmp.forward.hypot(zmp.right) <= CENTRING_TOLERANCE_M {
            return Ok(posture(north, east));
        }
        north -= (d * zmp.forward - b * zmp.right) / det;
        east -= (a * zmp.right - c * zmp.forward) / det;
        zmp = zmp_at(north, east)?;
    }
    Err(RobotError::Scene(format!(
        "no one-leg stance centres the ZMP within {} mm on this scene and payload: \
         the nearest found is ({:.1}, {:.1}) mm from the centre",
        CENTRING_TOLERANCE_M * 1e3,
        zmp.forward * 1e3,
        zmp.right * 1e3
    )))
}

/// How far off the centre a ZMP is, in [`START_OFFSET`]'s units.
fn offset_of(zmp: &Zmp) -> f64 {
    (zmp.forward.abs() / (FOOT_LENGTH_M / 2.0)).max(zmp.right.abs() / (FOOT_WIDTH_M / 2.0))
}

/// Start `index` found from `stance`, settled: the robot at rest, and its
/// posture. The offset grows about in proportion to the multiple of the
/// largest action, so each try scales the multiple by the ratio still
/// missing (by at most 30%).
fn find_start(
    robot: &Robot,
    stance: &Posture,
    index: usize,
) -> Result<(Robot, Posture), RobotError> {
    let (direction, mut times) = START_POSTURES[index];
    for _ in 0..8 {
        let posture = shifted(stance, direction, times);
        let (settled, zmp) = settle(robot, &posture)?;
        let offset = offset_of(&zmp);
        if (offset - START_OFFSET).abs() <= START_OFFSET_TOLERANCE {
            return Ok((settled, posture));
        }
        times *= (START_OFFSET / offset.max(1e-3)).clamp(0.7, 1.3);
    }
    Err(RobotError::Scene(format!(
        "start posture {index} ({direction:?}): no multiple of its largest action puts the ZMP \
         {START_OFFSET} of the half sole off the centre on this scene and payload"
    )))
}

/// The scenario: its settled start states, built once and cloned per episode.
#[derive(Clone)]
pub struct Balance {
    stance: Posture,
    start_postures: Vec<Posture>,
    starts: Vec<Robot>,
    weight_n: f64,
    encoder: StateEncoder,
    region: IdealRegion,
    actions: [JointAction; ACTION_COUNT],
}

impl Balance {
    /// Finds the centred stance on `robot` (any scene and payload), then
    /// each start posture (see [`START_OFFSET`]), settled for [`START_SETTLE_S`].
    ///
    /// # Errors
    /// The simulation fails, or a start posture does not stand: the robot
    /// falls, or the stance foot does not carry it.
    pub fn new(robot: &Robot) -> Result<Balance, RobotError> {
        Balance::with_grain(robot, Grain::default())
    }

    /// As [`Balance::new`], with the actions and centre region of `grain`
    /// (the start postures stay those of the default actions).
    ///
    /// # Errors
    /// As [`Balance::new`].
    pub fn with_grain(robot: &Robot, grain: Grain) -> Result<Balance, RobotError> {
        let stance = centred_stance(robot)?;
        let (starts, start_postures) = (0..START_POSTURES.len())
            .map(|index| find_start(robot, &stance, index))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .unzip();
        let scenario = Balance {
            stance,
            start_postures,
            starts,
            weight_n: robot.weight(),
            encoder: StateEncoder::labels(1),
            region: grain.center_region(),
            actions: grain.actions(),
        };
        for (index, start) in scenario.starts.iter().enumerate() {
            if scenario.observe(start).zmp.is_none() {
                return Err(RobotError::Scene(format!(
                    "start posture {index} ({:?}) does not stand on the {STANCE:?} foot alone",
                    START_POSTURES[index].0
                )));
            }
        }
        Ok(scenario)
    }

    /// The centred stance the starts are offsets from (see [`centred_stance`]).
    pub fn stance(&self) -> &Posture {
        &self.stance
    }

    /// The posture of start `index`.
    pub fn start_posture(&self, index: usize) -> Posture {
        self.start_postures[index]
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
        let free_load = robot.foot_load_n(STANCE.other());
        let lost = robot.fallen() || free_load > FREE_FOOT_LOAD_FRACTION * self.weight_n;
        let zmp = if lost { None } else { robot.zmp(STANCE) };
        Observation {
            state: zmp.map_or(self.encoder.fallen(), |z| self.encoder.encode(0, &z)),
            zmp,
            region: self.region,
            stage: 0,
            free_foot_loaded: false,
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
    /// [`crate::TRANSITION_S`], the other foot lifted in as long again, the start
    /// posture in as long again, each by goals interpolated per control
    /// interval; then [`START_SETTLE_S`] of rest. (The simulation places its
    /// starts directly instead.)
    ///
    /// # Errors
    /// As [`Backend::step_control`].
    pub fn move_to_start<B: Backend>(&self, robot: &mut B, index: usize) -> Result<(), B::Error> {
        for target in [weight_over(STANCE), self.stance, self.start_posture(index)] {
            glide_to(robot, &target)?;
        }
        rest(robot, START_SETTLE_S)
    }
}

/// One episode of [`Balance`]: a robot of its own (by default the
/// simulated one).
#[derive(Clone)]
pub struct BalanceEpisode<'a, B = Robot> {
    /// The robot.
    pub robot: B,
    scenario: &'a Balance,
}

impl<B: Backend> Environment for BalanceEpisode<'_, B> {
    type Error = B::Error;

    fn observe(&self) -> Observation {
        self.scenario.observe(&self.robot)
    }

    fn act(&mut self, action: usize) -> Result<Observation, B::Error> {
        self.scenario.command(&mut self.robot, action);
        self.robot.step_control()?;
        Ok(self.observe())
    }
}
