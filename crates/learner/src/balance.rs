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
use crate::walk::Unplaced;
use crate::{glide_to, rest, IdealRegion, StateEncoder, FREE_FOOT_LOAD_FRACTION};
use bioloid::actions::{self, Direction, JointAction, ACTION_COUNT};
use bioloid::posture::{one_leg_stance, weight_over, Posture};
use bioloid::{Backend, Foot, NotStanding, Simulated, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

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

/// How close to the sole's centre the centred stance ([`Balance::stance`]) brings the settled ZMP (m).
pub const CENTRING_TOLERANCE_M: f64 = 0.001;

/// `posture` moved by `times` the largest action of `direction` (for the
/// [`STANCE`] foot).
fn shifted(posture: &Posture, direction: Direction, times: f64) -> Posture {
    let largest = &actions::table()[16 + direction as usize];
    let angles = actions::angles_for(largest, STANCE).map(|a| a * times);
    actions::apply(posture, &angles)
}

/// A posture held on the [`STANCE`] foot for [`START_SETTLE_S`]: what it
/// leaves behind (a copy of the simulation, or nothing on the real robot)
/// and the ZMP it settles at.
type Settled<T> = (T, Zmp);

/// The ZMP `robot` settled at on the [`STANCE`] foot, or why it does not
/// stand there.
fn settled_zmp<B: Backend>(robot: &B, posture: &Posture) -> Result<Zmp, B::Error> {
    match robot.zmp(STANCE) {
        Some(zmp) if !robot.fallen() => Ok(zmp),
        _ => Err(NotStanding(format!(
            "a balance posture does not stand on the {STANCE:?} foot: {posture:?}"
        ))
        .into()),
    }
}

/// A copy of `robot` reset to `posture` on the [`STANCE`] foot and held
/// for [`START_SETTLE_S`].
fn settle_copy<S: Simulated>(robot: &S, posture: &Posture) -> Result<Settled<S>, S::Error> {
    let mut settled = robot.clone();
    settled.reset_to(posture, Some(STANCE))?;
    settled.wait(START_SETTLE_S)?;
    let zmp = settled_zmp(&settled, posture)?;
    Ok((settled, zmp))
}

/// `robot` moved to `posture` (from a posture on the [`STANCE`] foot) and
/// held for [`START_SETTLE_S`].
fn settle_here<B: Backend>(robot: &mut B, posture: &Posture) -> Result<Settled<()>, B::Error> {
    glide_to(robot, posture)?;
    rest(robot, START_SETTLE_S)?;
    Ok(((), settled_zmp(robot, posture)?))
}

/// The one-leg stance moved by multiples of the largest north and east
/// actions so that, held for [`START_SETTLE_S`] (by `settle`, on a scene
/// with its payload), the ZMP lies within [`CENTRING_TOLERANCE_M`] of the
/// sole's centre. Newton's method on the two multiples, its Jacobian
/// measured once by settling one unit of each.
///
/// # Errors
/// `settle`'s, or no such posture is found in a few iterations (the
/// payload or the slope is too much).
fn centred_stance<T, E: From<NotStanding>>(
    settle: &mut impl FnMut(&Posture) -> Result<Settled<T>, E>,
) -> Result<Posture, E> {
    let base = one_leg_stance(STANCE);
    let posture =
        |north: f64, east: f64| shifted(&shifted(&base, Direction::N, north), Direction::E, east);
    let mut zmp_at = |north: f64, east: f64| settle(&posture(north, east)).map(|(_, z)| z);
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
    Err(NotStanding(format!(
        "no one-leg stance centres the ZMP within {} mm on this scene and payload: \
         the nearest found is ({:.1}, {:.1}) mm from the centre",
        CENTRING_TOLERANCE_M * 1e3,
        zmp.forward * 1e3,
        zmp.right * 1e3
    ))
    .into())
}

/// How far off the centre a ZMP is, in [`START_OFFSET`]'s units.
fn offset_of(zmp: &Zmp) -> f64 {
    (zmp.forward.abs() / (FOOT_LENGTH_M / 2.0)).max(zmp.right.abs() / (FOOT_WIDTH_M / 2.0))
}

/// Start `index` found from `stance` by `settle`: what settling left, and
/// the posture. The offset grows about in proportion to the multiple of
/// the largest action, so each try scales the multiple by the ratio still
/// missing (by at most 30%).
fn find_start<T, E: From<NotStanding>>(
    settle: &mut impl FnMut(&Posture) -> Result<Settled<T>, E>,
    stance: &Posture,
    index: usize,
) -> Result<(T, Posture), E> {
    let (direction, mut times) = START_POSTURES[index];
    for _ in 0..8 {
        let posture = shifted(stance, direction, times);
        let (settled, zmp) = settle(&posture)?;
        let offset = offset_of(&zmp);
        if (offset - START_OFFSET).abs() <= START_OFFSET_TOLERANCE {
            return Ok((settled, posture));
        }
        times *= (START_OFFSET / offset.max(1e-3)).clamp(0.7, 1.3);
    }
    Err(NotStanding(format!(
        "start posture {index} ({direction:?}): no multiple of its largest action puts the ZMP \
         {START_OFFSET} of the half sole off the centre on this scene and payload"
    ))
    .into())
}

/// The centred stance and the start postures found by `settle`, and what
/// settling in each start left.
fn find_starts<T, E: From<NotStanding>>(
    mut settle: impl FnMut(&Posture) -> Result<Settled<T>, E>,
) -> Result<(Posture, Vec<T>, Vec<Posture>), E> {
    let stance = centred_stance(&mut settle)?;
    let (settled, postures) = (0..START_POSTURES.len())
        .map(|index| find_start(&mut settle, &stance, index))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    Ok((stance, settled, postures))
}

/// The scenario: its start postures and, on a simulation `S`, their
/// settled states, built once and copied per episode ([`Balance::place`]);
/// on the real robot ([`Balance::find_on`]) the postures alone.
#[derive(Clone)]
pub struct Balance<S> {
    stance: Posture,
    start_postures: Vec<Posture>,
    starts: Vec<S>,
    weight_n: f64,
    encoder: StateEncoder,
    region: IdealRegion,
    actions: [JointAction; ACTION_COUNT],
}

impl<S: Simulated> Balance<S> {
    /// Finds the centred stance on `robot` (any scene and payload), then
    /// each start posture (see [`START_OFFSET`]), settled for
    /// [`START_SETTLE_S`], with the default grain.
    ///
    /// # Errors
    /// The simulation fails, or a start posture does not stand: the robot
    /// falls, or the stance foot does not carry it.
    pub fn new(robot: &S) -> Result<Balance<S>, S::Error> {
        Balance::place(robot, Grain::default())
    }

    /// As [`Balance::new`], with the actions and centre region of `grain`
    /// (the start postures stay those of the default actions).
    ///
    /// # Errors
    /// As [`Balance::new`].
    pub fn place(robot: &S, grain: Grain) -> Result<Balance<S>, S::Error> {
        let (stance, starts, start_postures) = find_starts(|p| settle_copy(robot, p))?;
        let scenario = Balance {
            stance,
            start_postures,
            starts,
            weight_n: robot.weight_n(),
            encoder: StateEncoder::labels(1),
            region: grain.center_region(),
            actions: grain.actions(),
        };
        for (index, start) in scenario.starts.iter().enumerate() {
            if scenario.observe(start).zmp.is_none() {
                return Err(NotStanding(format!(
                    "start posture {index} ({:?}) does not stand on the {STANCE:?} foot alone",
                    START_POSTURES[index].0
                ))
                .into());
            }
        }
        Ok(scenario)
    }

    /// The robot at rest in start `index`, ready for its first action.
    pub fn start(&self, index: usize) -> S {
        self.starts[index].clone()
    }

    /// A fresh episode from start `index`.
    pub fn episode(&self, index: usize) -> BalanceEpisode<'_, S> {
        BalanceEpisode {
            robot: self.start(index),
            scenario: self,
        }
    }
}

impl Balance<Unplaced> {
    /// Finds the centred stance and the start postures on a robot of
    /// `weight_n` newtons that cannot be copied (the real one): it moves
    /// there itself, weight over the [`STANCE`] foot first, and settles in
    /// each posture tried, by its own foot sensors. It is left in the last
    /// start posture.
    ///
    /// # Errors
    /// As [`Backend::step_control`], or a posture does not stand.
    pub fn find_on<B: Backend>(
        robot: &mut B,
        grain: Grain,
        weight_n: f64,
    ) -> Result<Balance<Unplaced>, B::Error> {
        glide_to(robot, &weight_over(STANCE))?;
        let (stance, _, start_postures) = find_starts(|p| settle_here(robot, p))?;
        Ok(Balance {
            stance,
            start_postures,
            starts: Vec::new(),
            weight_n,
            encoder: StateEncoder::labels(1),
            region: grain.center_region(),
            actions: grain.actions(),
        })
    }
}

impl<S> Balance<S> {
    /// The centred stance the starts are offsets from: the one-leg stance
    /// moved along the north and east actions until its settled ZMP lies
    /// within [`CENTRING_TOLERANCE_M`] of the sole's centre.
    pub fn stance(&self) -> &Posture {
        &self.stance
    }

    /// The posture of start `index`.
    pub fn start_posture(&self, index: usize) -> Posture {
        self.start_postures[index]
    }

    /// Number of start postures.
    pub fn start_count(&self) -> usize {
        self.start_postures.len()
    }

    /// The state encoder (one phase).
    pub fn encoder(&self) -> StateEncoder {
        self.encoder
    }

    /// The ideal region: the centre of the sole.
    pub fn region(&self) -> IdealRegion {
        self.region
    }

    /// An episode on any backend (the real robot, say), already in its
    /// start posture (see [`Balance::move_to_start`]).
    pub fn episode_on<B: Backend>(&self, robot: B) -> BalanceEpisode<'_, B, S> {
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

/// One episode of a [`Balance`] placed on `S`: a robot of its own (on a
/// simulation, a copy of a start).
#[derive(Clone)]
pub struct BalanceEpisode<'a, B, S = B> {
    /// The robot.
    pub robot: B,
    scenario: &'a Balance<S>,
}

impl<B: Backend, S> Environment for BalanceEpisode<'_, B, S> {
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
