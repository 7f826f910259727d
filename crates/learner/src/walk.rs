//! The walking scenario (the paper's sections 4.2 to 4.4): the gait of
//! [`bioloid::gait`], whose four single-support phases are balanced by the
//! learned actions.
//!
//! In a learned phase the agent acts, one action per control interval,
//! until the stance foot's ZMP lies in the phase's ideal region: the centre
//! of the sole once the free foot is lifted (phases 2 and 5), the front end
//! once it has swung ahead (phases 3 and 6), so that the weight is already
//! moving toward the foot about to land. With [`PhaseEnd::Unloaded`] the
//! ZMP is the robot's, the centre of pressure of both feet (the free foot
//! counted where the gait put it), and the phase ends only once the free
//! foot is unloaded as well. Then the paradigm motion carries
//! the gait to the next learned phase, through the scripted weight transfer
//! when the next phase stands on the other foot. The actions' posture
//! changes add up within a stance and are kept while the free foot swings;
//! the weight transfer returns to the key postures, so each stance starts
//! afresh.
//!
//! A fall is the robot falling, or a stumble: a learned phase ending (its
//! ideal region reached, or at once in the open-loop gait) while the free
//! foot still carries [`FREE_FOOT_LOAD_FRACTION`](crate::FREE_FOOT_LOAD_FRACTION) of the weight, so that
//! the paradigm motion would drag or swing a loaded foot. (With
//! [`PhaseEnd::Unloaded`] only the open-loop gait can stumble.) The key postures
//! lean the legs only part of the way toward the stance foot
//! ([`Gait::lean_rad`]), so on one foot the ZMP starts off the ideal region,
//! toward the free foot, and the balance actions must finish the weight
//! shift before the gait goes on.

use crate::config::Grain;
pub use crate::record::WalkRecord;
use crate::{glide_to, rest, IdealRegion, StateEncoder, ZmpMotion};
use bioloid::actions::{JointAction, ACTION_COUNT};
use bioloid::gait::{Gait, Phase};
use bioloid::{Backend, NotStanding, Simulated};
pub use measures::{
    episodes_to_stable, paper_stable_from, survived, survived_curve, WalkMetrics, STABLE_FALLS,
    STABLE_WINDOW,
};
use serde::{Deserialize, Serialize};

mod episode;
mod measures;

pub use episode::WalkEpisode;

/// The four learned (single-support) phases of the gait, in order.
pub const LEARNED_PHASES: [Phase; 4] = [
    Phase::RightLift,
    Phase::RightSwing,
    Phase::LeftLift,
    Phase::LeftSwing,
];

/// Position of `phase` among [`LEARNED_PHASES`], for a learned phase.
pub fn learned_index(phase: Phase) -> Option<usize> {
    LEARNED_PHASES.iter().position(|&p| p == phase)
}

/// What ends a learned phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhaseEnd {
    /// The stance foot's ZMP reaching the phase's ideal region; if the
    /// free foot then still carries weight, the phase ends in a stumble,
    /// a fall.
    #[default]
    Zmp,
    /// The robot standing on the stance foot alone, its ZMP (the centre of
    /// pressure of both feet, so a lean onto the free foot reads as a ZMP
    /// off the stance sole toward it) in the region. Leaning onto the free
    /// foot costs decisions rather than ending the episode.
    Unloaded,
}

/// The start state of a scenario on the real robot, which has none to copy:
/// it moves to its start before each episode instead. No value has this
/// type, so a scenario of it cannot run a simulated episode.
#[derive(Clone, Copy, Debug)]
pub enum Unplaced {}

/// Where every episode of a simulated walk starts: the robot at rest in
/// phase 2 of the first cycle, where its torso and clock stood.
#[derive(Clone)]
struct Start<S> {
    robot: S,
    x_m: f64,
    time_s: f64,
}

/// The number of learned stages: the four learned phases, and with
/// `first_step_stage` the first cycle's phase 2 apart from the later ones'.
pub fn stages(first_step_stage: bool) -> usize {
    LEARNED_PHASES.len() + usize::from(first_step_stage)
}

/// The scenario: the gait, what a decision sees and does, and on a
/// simulation `S` the robot at rest in phase 2 of the first cycle, built
/// once and copied per episode ([`Walk::place`]); on the real robot
/// ([`Walk::for_robot`]) no start to copy.
#[derive(Clone)]
pub struct Walk<S> {
    gait: Gait,
    start: Option<Start<S>>,
    /// The seesaw board's tilt at the start, at rest (degrees).
    board_rest_deg: Option<f64>,
    weight_n: f64,
    phase_end: PhaseEnd,
    encoder: StateEncoder,
    actions: [JointAction; ACTION_COUNT],
    grain: Grain,
    /// The dead band of the ZMP's motion in the state (m); 0: none.
    zmp_motion_m: f64,
    /// Whether the first cycle's phase 2 is a stage of its own.
    first_step_stage: bool,
    /// Decisions of a learned phase after which the retry reflex acts
    /// ([`crate::config::TrainConfig::retry_after`]); 0: never.
    retry_after: usize,
    /// When a decision and a rest end before their full time.
    still: Stillness,
}

/// When the robot counts as still, ending a decision's wait or a rest
/// early: its seen ZMP moved less than a bound over the last `window_s`,
/// read off the foot sensors
/// ([`crate::config::TrainConfig::decide_when_still_mm`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stillness {
    /// The bound for a decision (m); 0: it waits the control interval.
    pub decision_m: f64,
    /// The bound for a rest after a scripted motion (m); 0: in full.
    pub rest_m: f64,
    /// The window (s of the robot's time), at least one motion step.
    pub window_s: f64,
}

impl Walk<Unplaced> {
    /// The walk for a robot of `weight_n` newtons that moves to its start
    /// itself ([`Walk::move_to_start`]): the real one. The actions and
    /// ideal regions are `grain`'s, learned phases end by `phase_end`.
    pub fn for_robot(
        gait: Gait,
        grain: Grain,
        phase_end: PhaseEnd,
        weight_n: f64,
    ) -> Walk<Unplaced> {
        Walk::without_start(gait, grain, phase_end, weight_n)
    }
}

impl<S: Simulated> Walk<S> {
    /// Settles `robot` (any scene) in `gait`'s phase 1 and carries it into
    /// phase 2, with the default grain.
    ///
    /// # Errors
    /// The simulation fails, or the robot falls before the first action.
    pub fn new(robot: &S, gait: Gait) -> Result<Walk<S>, S::Error> {
        Walk::place(robot, gait, Grain::default(), PhaseEnd::default())
    }

    /// As [`Walk::new`], with the actions and ideal regions of `grain` and
    /// learned phases ended by `phase_end`.
    ///
    /// # Errors
    /// As [`Walk::new`].
    pub fn place(
        robot: &S,
        gait: Gait,
        grain: Grain,
        phase_end: PhaseEnd,
    ) -> Result<Walk<S>, S::Error> {
        let mut start = robot.clone();
        start.reset_to(&gait.start_stance(), None)?;
        start.wait(1.0)?;
        let (at_rest, rest_time_s) = (start.ground_truth(), start.time_s());
        let unplaced = Walk::without_start(gait, grain, phase_end, robot.weight_n());
        let mut episode = unplaced.episode_on(start, false);
        episode.phase = Phase::Start;
        episode.enter(Phase::RightLift)?;
        if episode.fell {
            return Err(NotStanding(
                "the gait's first key postures do not stand: the robot falls before phase 2".into(),
            )
            .into());
        }
        let robot = episode.robot;
        Ok(Walk {
            board_rest_deg: robot.ground_truth().and_then(|g| g.seesaw_tilt_deg),
            start: Some(Start {
                robot,
                x_m: at_rest.map_or(0.0, |g| g.torso_x_m),
                time_s: rest_time_s,
            }),
            ..unplaced
        })
    }

    /// A fresh episode, at rest in phase 2. With `open_loop` the actions
    /// are ignored and each learned phase ends after one control interval:
    /// the scripted gait alone.
    pub fn episode(&self, open_loop: bool) -> WalkEpisode<'_, S> {
        let start = self.start.as_ref().expect("a placed walk has a start");
        WalkEpisode {
            start_x: Some(start.x_m),
            start_time: start.time_s,
            ..self.episode_on(start.robot.clone(), open_loop)
        }
    }
}

impl<S> Walk<S> {
    /// The walk with no start yet: the real robot's, or a simulation's
    /// before its start is settled.
    fn without_start(gait: Gait, grain: Grain, phase_end: PhaseEnd, weight_n: f64) -> Walk<S> {
        Walk {
            gait,
            start: None,
            board_rest_deg: None,
            weight_n,
            phase_end,
            encoder: StateEncoder::labels(LEARNED_PHASES.len()),
            actions: grain.actions(),
            grain,
            zmp_motion_m: 0.0,
            first_step_stage: false,
            retry_after: 0,
            still: Stillness::default(),
        }
    }

    /// The scenario with the ZMP's motion since the last decision in the
    /// state ([`ZmpMotion`]), moves under `dead_band_mm` counting as none;
    /// 0 for the label alone (the paper).
    pub fn with_zmp_motion(self, dead_band_mm: f64) -> Walk<S> {
        Walk {
            encoder: StateEncoder {
                motions: ZmpMotion::classes(dead_band_mm),
                ..self.encoder
            },
            zmp_motion_m: dead_band_mm / 1000.0,
            ..self
        }
    }

    /// The scenario with the first cycle's phase 2, where the free foot
    /// stands beside the stance foot, a stage of its own when `on` (the
    /// last of [`stages`]`(true)`), else phase 2's.
    pub fn with_first_step_stage(self, on: bool) -> Walk<S> {
        Walk {
            encoder: StateEncoder {
                phases: stages(on),
                ..self.encoder
            },
            first_step_stage: on,
            ..self
        }
    }

    /// The scenario with the retry reflex after `decisions` decisions of
    /// a learned phase ([`crate::config::TrainConfig::retry_after`]); 0
    /// for none (the paper).
    pub fn with_retry_after(self, decisions: usize) -> Walk<S> {
        Walk {
            retry_after: decisions,
            ..self
        }
    }

    /// The scenario whose decisions and rests end once the robot is
    /// still by `still`'s bounds, at the latest after the control interval
    /// (the rest's full time); bounds of 0 for every one in full (the
    /// paper).
    pub fn with_stillness(self, still: Stillness) -> Walk<S> {
        Walk { still, ..self }
    }

    /// The stage of a learned phase: its index in [`LEARNED_PHASES`], or
    /// the extra stage for the first cycle's phase 2.
    fn stage(&self, phase: Phase, first_cycle: bool) -> Option<usize> {
        if self.first_step_stage && first_cycle && phase == Phase::RightLift {
            Some(LEARNED_PHASES.len())
        } else {
            learned_index(phase)
        }
    }

    /// The ideal region of each stage, in the order of the stage indices.
    pub fn ideal_regions(&self) -> Vec<IdealRegion> {
        let mut regions: Vec<IdealRegion> = LEARNED_PHASES
            .iter()
            .map(|&phase| self.ideal_region(phase))
            .collect();
        if self.first_step_stage {
            regions.push(self.ideal_region(Phase::RightLift));
        }
        regions
    }

    /// The ideal region of a learned phase: the centre of the sole, or its
    /// front end once the free foot has swung ahead.
    pub fn ideal_region(&self, phase: Phase) -> IdealRegion {
        if phase.swung() {
            self.grain.front_region()
        } else {
            self.grain.center_region()
        }
    }

    /// The gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// The state encoder: one grid per learned phase.
    pub fn encoder(&self) -> StateEncoder {
        self.encoder
    }

    /// An episode on any backend (the real robot, say), already at rest in
    /// phase 2 (see [`Walk::move_to_start`]); its distance and time count
    /// from here.
    pub fn episode_on<B: Backend>(&self, robot: B, open_loop: bool) -> WalkEpisode<'_, B, S> {
        WalkEpisode {
            start_x: robot.ground_truth().map(|g| g.torso_x_m),
            last_heading_deg: robot.ground_truth().map(|g| g.torso_heading_deg),
            start_time: robot.time_s(),
            fell: robot.fallen(),
            decisions_in_phase: 0,
            robot,
            scenario: self,
            phase: Phase::RightLift,
            offset: [0.0; 7],
            last_zmp: None,
            record: WalkRecord::default(),
            // A staggered start's first lift is like every later one.
            first_cycle: !self.gait.staggered_start,
            open_loop,
        }
    }

    /// Brings a robot standing on both feet (the real one, or the
    /// emulator's) to where every episode starts: into the gait's phase 1
    /// stance by goals interpolated per control interval over
    /// [`crate::TRANSITION_S`], a second's rest as in simulation,
    /// then the paradigm motion into phase 2. (The simulation places its
    /// start directly instead.) Whether the robot still stands shows in
    /// the episode's first observation.
    ///
    /// # Errors
    /// As [`Backend::step_control`].
    pub fn move_to_start<B: Backend>(&self, robot: &mut B) -> Result<(), B::Error> {
        glide_to(robot, &self.gait.start_stance())?;
        rest(robot, 1.0)?;
        let mut episode = self.episode_on(robot, false);
        episode.phase = Phase::Start;
        episode.enter(Phase::RightLift)
    }
}
