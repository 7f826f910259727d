//! The walking scenario (the paper's sections 4.2 to 4.4): the gait of
//! [`robot::gait`], whose four single-support phases are balanced by the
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
//! foot still carries [`FREE_FOOT_LOAD_FRACTION`] of the weight, so that
//! the paradigm motion would drag or swing a loaded foot. (With
//! [`PhaseEnd::Unloaded`] only the open-loop gait can stumble.) The key postures
//! lean the legs only part of the way toward the stance foot
//! ([`Gait::lean_rad`]), so on one foot the ZMP starts off the ideal region,
//! toward the free foot, and the balance actions must finish the weight
//! shift before the gait goes on.

use crate::config::Grain;
use crate::episode::{Environment, Observation};
pub use crate::record::WalkRecord;
use crate::{glide_to, rest, IdealRegion, StateEncoder, ZmpMotion, FREE_FOOT_LOAD_FRACTION};
use bioloid::Backend;
use robot::actions::{self, ActionAngles, JointAction, ACTION_COUNT};
use robot::gait::{Gait, Phase, PhaseEnd, HIP_HALF_SPACING_M};
use robot::posture::Posture;
use robot::{Foot, Robot, RobotError, Zmp};
use serde::{Deserialize, Serialize};

/// The number of learned stages: the four learned phases, and with
/// `first_step_stage` the first cycle's phase 2 apart from the later ones'.
pub fn stages(first_step_stage: bool) -> usize {
    Phase::LEARNED.len() + usize::from(first_step_stage)
}

/// The scenario: the robot at rest in phase 2 of the first cycle, built
/// once and cloned per episode.
#[derive(Clone)]
pub struct Walk {
    gait: Gait,
    start: Robot,
    start_x: f64,
    start_time: f64,
    weight_n: f64,
    encoder: StateEncoder,
    actions: [JointAction; ACTION_COUNT],
    grain: Grain,
    /// The dead band of the ZMP's motion in the state (m); 0: none.
    zmp_motion_m: f64,
    /// Whether the first cycle's phase 2 is a stage of its own.
    first_step_stage: bool,
}

impl Walk {
    /// Settles `robot` (any scene) in `gait`'s phase 1 and carries it into phase 2.
    ///
    /// # Errors
    /// The simulation fails, or the robot falls before the first action.
    pub fn new(robot: &Robot, gait: Gait) -> Result<Walk, RobotError> {
        Walk::with_grain(robot, gait, Grain::default())
    }

    /// As [`Walk::new`], with the actions and ideal regions of `grain`.
    ///
    /// # Errors
    /// As [`Walk::new`].
    pub fn with_grain(robot: &Robot, gait: Gait, grain: Grain) -> Result<Walk, RobotError> {
        let mut start = robot.clone();
        start.reset_to(&gait.stance(), None)?;
        start.wait(1.0)?;
        let start_x = start.torso_position()[0];
        let start_time = start.time();
        let scenario = Walk {
            gait,
            start: start.clone(),
            start_x,
            start_time,
            weight_n: robot.weight(),
            encoder: StateEncoder::labels(Phase::LEARNED.len()),
            actions: grain.actions(),
            grain,
            zmp_motion_m: 0.0,
            first_step_stage: false,
        };
        let mut episode = scenario.episode_on(start, false);
        episode.phase = Phase::Start;
        episode.enter(Phase::RightLift)?;
        if episode.fell {
            return Err(RobotError::Scene(
                "the gait's first key postures do not stand: the robot falls before phase 2".into(),
            ));
        }
        let start = episode.robot;
        Ok(Walk { start, ..scenario })
    }

    /// The scenario with the ZMP's motion since the last decision in the
    /// state ([`ZmpMotion`]), moves under `dead_band_mm` counting as none;
    /// 0 for the label alone (the paper).
    pub fn with_zmp_motion(self, dead_band_mm: f64) -> Walk {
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
    pub fn with_first_step_stage(self, on: bool) -> Walk {
        Walk {
            encoder: StateEncoder {
                phases: stages(on),
                ..self.encoder
            },
            first_step_stage: on,
            ..self
        }
    }

    /// The stage of a learned phase: its index in [`Phase::LEARNED`], or
    /// the extra stage for the first cycle's phase 2.
    fn stage(&self, phase: Phase, first_cycle: bool) -> Option<usize> {
        if self.first_step_stage && first_cycle && phase == Phase::RightLift {
            Some(Phase::LEARNED.len())
        } else {
            phase.learned_index()
        }
    }

    /// The ideal region of each stage, in the order of the stage indices.
    pub fn ideal_regions(&self) -> Vec<IdealRegion> {
        let mut regions: Vec<IdealRegion> = Phase::LEARNED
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

    /// A fresh episode, at rest in phase 2. With `open_loop` the actions
    /// are ignored and each learned phase ends after one control interval:
    /// the scripted gait alone.
    pub fn episode(&self, open_loop: bool) -> WalkEpisode<'_> {
        WalkEpisode {
            start_x: Some(self.start_x),
            start_time: self.start_time,
            ..self.episode_on(self.start.clone(), open_loop)
        }
    }

    /// An episode on any backend (the real robot, say), already at rest in
    /// phase 2 (see [`Walk::move_to_start`]); its distance and time count
    /// from here.
    pub fn episode_on<B: Backend>(&self, robot: B, open_loop: bool) -> WalkEpisode<'_, B> {
        WalkEpisode {
            start_x: robot.ground_truth().map(|g| g.torso_x_m),
            start_time: robot.time_s(),
            fell: robot.fallen(),
            robot,
            scenario: self,
            phase: Phase::RightLift,
            offset: [0.0; 7],
            last_zmp: None,
            record: WalkRecord::default(),
            first_cycle: true,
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
        glide_to(robot, &self.gait.stance())?;
        rest(robot, 1.0)?;
        let mut episode = self.episode_on(robot, false);
        episode.phase = Phase::Start;
        episode.enter(Phase::RightLift)
    }
}

/// One walking episode: a robot of its own (by default the simulated one).
#[derive(Clone)]
pub struct WalkEpisode<'a, B = Robot> {
    /// The robot.
    pub robot: B,
    scenario: &'a Walk,
    /// Where the torso and the clock stood at the start, for the distance
    /// and the time (no distance on hardware: it has no position sensor).
    start_x: Option<f64>,
    start_time: f64,
    phase: Phase,
    /// Sum of the action angles taken in the present stance, as applied
    /// to the servos (degrees).
    offset: ActionAngles,
    /// The ZMP the last decision of this phase was taken on.
    last_zmp: Option<Zmp>,
    record: WalkRecord,
    first_cycle: bool,
    open_loop: bool,
    fell: bool,
}

impl<B: Backend> WalkEpisode<'_, B> {
    /// The present gait phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// What the episode has achieved so far. Without a measured position
    /// (on hardware) the distance is the gait's: two steps a cycle.
    pub fn record(&self) -> WalkRecord {
        let mut record = self.record;
        record.distance_m = match (self.start_x, self.robot.ground_truth()) {
            (Some(start), Some(now)) => now.torso_x_m - start,
            _ => record.cycles as f64 * 2.0 * self.scenario.gait.step_m,
        };
        record.seconds = self.robot.time_s() - self.start_time;
        record.finished = self.finished();
        record
    }

    fn note_tilt(&mut self) {
        let Some(now) = self.robot.ground_truth() else {
            return;
        };
        let (Some(tilt), Some(rest)) = (now.seesaw_tilt_deg, self.scenario.start.seesaw_tilt_deg())
        else {
            return;
        };
        let record = &mut self.record;
        record.max_board_tilt_deg = record.max_board_tilt_deg.max(tilt.abs());
        record.board_swing_deg = record.board_swing_deg.max((tilt - rest).abs());
        record.crossed_pivot |= now
            .seesaw_pivot_x_m
            .is_some_and(|pivot| now.torso_x_m > pivot);
    }

    /// Whether the free foot of a single-support phase carries weight.
    fn free_foot_loaded(&self) -> bool {
        let Some(stance) = self.phase.stance() else {
            return false;
        };
        self.robot.foot_load_n(stance.other()) > FREE_FOOT_LOAD_FRACTION * self.scenario.weight_n
    }

    /// Where the gait put the free foot's centre in a single-support
    /// phase, in the stance sole's frame (m toward the toe, m toward the
    /// robot's right): beside the stance foot in the first cycle's phase 2,
    /// a step behind in later lifts, a step ahead once swung.
    fn free_foot_place(&self, stance: Foot) -> Zmp {
        let step = self.scenario.gait.step_m;
        let forward = if self.phase.swung() {
            step
        } else if self.first_cycle {
            0.0
        } else {
            -step
        };
        let across = 2.0 * HIP_HALF_SPACING_M;
        Zmp {
            forward,
            right: match stance {
                Foot::Right => -across,
                Foot::Left => across,
            },
        }
    }

    /// The robot's ZMP in the stance sole's frame: the stance foot's by
    /// eq. (2), drawn toward the free foot's place by the share of the
    /// weight that foot carries, as the centre of pressure of both feet
    /// is. Leaning on the free foot thus reads as a ZMP off the stance
    /// sole, not as a centred one.
    fn robot_zmp(&self, stance: Foot) -> Option<Zmp> {
        let own = self.robot.zmp(stance)?;
        let (on_stance, on_free) = (
            self.robot.foot_load_n(stance),
            self.robot.foot_load_n(stance.other()),
        );
        let share = on_free / (on_stance + on_free);
        let free = self.free_foot_place(stance);
        Some(Zmp {
            forward: own.forward + share * (free.forward - own.forward),
            right: own.right + share * (free.right - own.right),
        })
    }

    /// The ZMP the controller sees: the robot's with
    /// [`PhaseEnd::Unloaded`], else the stance foot's; none after a fall.
    fn seen_zmp(&self) -> Option<Zmp> {
        let stance = self.phase.stance().unwrap_or(Foot::Right);
        if self.fell {
            None
        } else if self.scenario.gait.phase_end == PhaseEnd::Unloaded {
            self.robot_zmp(stance)
        } else {
            self.robot.zmp(stance)
        }
    }

    /// One control interval, watching for a fall.
    fn interval(&mut self) -> Result<(), B::Error> {
        self.robot.step_control()?;
        self.note_tilt();
        self.fell |= self.robot.fallen();
        Ok(())
    }

    /// Moves the goal to `target` at `speed_rad_s`, a little
    /// every physics step so the servos follow smoothly, then rests for
    /// `rest_s`; stops early at a fall.
    fn move_to(&mut self, target: &Posture, speed_rad_s: f64, rest_s: f64) -> Result<(), B::Error> {
        let from = *self.robot.goal();
        let largest = from
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let dt = self.robot.motion_step_s();
        let steps = (largest / speed_rad_s / dt).ceil().max(1.0) as usize;
        let rest = (rest_s / dt).round() as usize;
        let per_check = self.robot.motion_steps_per_control();
        for k in 1..=steps + rest {
            if k <= steps {
                let t = k as f64 / steps as f64;
                let goal: Posture = std::array::from_fn(|j| from[j] + t * (target[j] - from[j]));
                self.robot.set_goal(&goal);
            }
            self.robot.step_motion()?;
            if k % per_check == 0 || k == steps + rest {
                self.note_tilt();
                if self.robot.fallen() {
                    self.fell = true;
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    /// The paradigm motion into `phase`: its key postures, the stance's
    /// action offset kept while the stance foot stays the same.
    fn enter(&mut self, phase: Phase) -> Result<(), B::Error> {
        let keys = self.scenario.gait.key_postures(phase, self.first_cycle);
        let stance = self.phase.stance();
        for (k, key) in keys.iter().enumerate() {
            // A transfer keeps the offset while the free foot comes down,
            // then returns to the pure key posture.
            let keep = phase.stance() == stance || (phase.stance().is_none() && k == 0);
            let target = match stance {
                Some(_) if keep => actions::apply(key, &self.offset),
                _ => *key,
            };
            // Only a phase's last key posture rests: the motion flows
            // through the others. A weight transfer moves between two
            // planted feet and may go faster.
            let gait = &self.scenario.gait;
            let (speed, settle) = match phase.stance() {
                Some(_) => (gait.speed_rad_s, gait.settle_s),
                None => (gait.transfer_speed_rad_s, gait.transfer_settle_s),
            };
            let rest = if k + 1 == keys.len() { settle } else { 0.0 };
            self.move_to(&target, speed, rest)?;
            if self.fell {
                return Ok(());
            }
        }
        if phase.stance() != stance {
            self.offset = [0.0; 7];
        }
        self.last_zmp = None;
        if phase == Phase::ToRight {
            self.record.cycles += 1;
        }
        if phase == Phase::LeftLift {
            self.first_cycle = false;
        }
        self.phase = phase;
        Ok(())
    }
}

impl<B: Backend> Environment for WalkEpisode<'_, B> {
    type Error = B::Error;

    fn observe(&self) -> Observation {
        let learned = self
            .scenario
            .stage(self.phase, self.first_cycle)
            .unwrap_or(0);
        let region = self.scenario.ideal_region(self.phase);
        let unloaded_ends = self.scenario.gait.phase_end == PhaseEnd::Unloaded;
        let zmp = self.seen_zmp();
        let motion = match (self.last_zmp, zmp) {
            (Some(from), Some(to)) => ZmpMotion::between(&from, &to, self.scenario.zmp_motion_m),
            _ => ZmpMotion::Still,
        };
        Observation {
            state: zmp.map_or(self.scenario.encoder.fallen(), |z| {
                self.scenario.encoder.encode_moving(learned, motion, &z)
            }),
            zmp,
            region,
            stage: learned,
            free_foot_loaded: unloaded_ends && !self.fell && self.free_foot_loaded(),
        }
    }

    fn act(&mut self, action: usize) -> Result<Observation, B::Error> {
        if self.scenario.zmp_motion_m > 0.0 {
            self.last_zmp = self.seen_zmp();
        }
        if !self.open_loop {
            let stance = self.phase.stance().unwrap_or(robot::Foot::Right);
            let step = actions::angles_for(&self.scenario.actions[action], stance);
            for (sum, a) in self.offset.iter_mut().zip(step) {
                *sum += a;
            }
            let goal = actions::apply(self.robot.goal(), &step);
            self.robot.set_goal(&goal);
        }
        self.interval()?;
        Ok(self.observe())
    }

    fn advance(&mut self, reached: &Observation) -> Result<Observation, B::Error> {
        if reached.zmp.is_some() && (self.open_loop || reached.in_region()) {
            if self.free_foot_loaded() {
                self.fell = true;
                return Ok(self.observe());
            }
            let mut next = self.phase.next();
            while next.learned_index().is_none() && !self.fell {
                self.enter(next)?;
                next = next.next();
            }
            if !self.fell {
                self.enter(next)?;
            }
        }
        Ok(self.observe())
    }

    fn finished(&self) -> bool {
        !self.fell && self.robot.ground_truth().is_some_and(|g| g.past_finish)
    }

    fn walk_record(&self) -> Option<WalkRecord> {
        Some(self.record())
    }
}

/// The walking measures over a window of episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkMetrics {
    /// Mean forward distance per episode (m).
    pub distance_m: f64,
    /// Distance over simulated time, all episodes together (m/min).
    pub speed_m_per_min: f64,
    /// Mean gait cycles per episode.
    pub cycles: f64,
    /// Largest seesaw tilt in any episode (degrees).
    pub max_board_tilt_deg: f64,
}

impl WalkMetrics {
    /// The measures of `records` (`None` if none is a walking episode).
    pub fn of(records: &[crate::episode::EpisodeRecord]) -> Option<WalkMetrics> {
        let walks: Vec<WalkRecord> = records.iter().filter_map(|r| r.walk).collect();
        if walks.is_empty() {
            return None;
        }
        let n = walks.len() as f64;
        let distance: f64 = walks.iter().map(|w| w.distance_m).sum();
        let seconds: f64 = walks.iter().map(|w| w.seconds).sum();
        Some(WalkMetrics {
            distance_m: distance / n,
            speed_m_per_min: if seconds > 0.0 {
                distance / seconds * 60.0
            } else {
                0.0
            },
            cycles: walks.iter().map(|w| w.cycles as f64).sum::<f64>() / n,
            max_board_tilt_deg: walks
                .iter()
                .map(|w| w.max_board_tilt_deg)
                .fold(0.0, f64::max),
        })
    }
}

/// The window of episodes stability is judged over (the paper's "last
/// 100").
pub const STABLE_WINDOW: usize = 100;

/// The falls a window may have for walking to count as stable (2%): this
/// project's rule, stricter than the paper's reading of Figure 21.
pub const STABLE_FALLS: usize = 2;

/// The first episode from which every later window of `window` episodes
/// has at most `max_falls` falls (the paper's "stable walking"); `None` when
/// no complete window follows such an episode.
pub fn episodes_to_stable(
    records: &[crate::episode::EpisodeRecord],
    window: usize,
    max_falls: usize,
) -> Option<usize> {
    if window == 0 || records.len() < window {
        return None;
    }
    let mut falls_before = vec![0usize; records.len() + 1];
    for (i, r) in records.iter().enumerate() {
        falls_before[i + 1] = falls_before[i] + usize::from(r.fell);
    }
    let last_start = records.len() - window;
    let failing = (0..=last_start)
        .rev()
        .find(|&k| falls_before[k + window] - falls_before[k] > max_falls);
    match failing {
        None => Some(0),
        Some(k) if k < last_start => Some(k + 1),
        Some(_) => None,
    }
}

/// The paper's own reading of stability (its Figure 21: "the walking steps
/// could be maintained for more than 100 steps after 2200 episodes"): the
/// first episode from which every later window of `window` episodes of
/// `survived` (actions survived per episode, averaged over the seeds) has
/// a mean of at least `least`; `None` when no complete window follows
/// such an episode.
pub fn paper_stable_from(survived: &[f64], window: usize, least: f64) -> Option<usize> {
    if window == 0 || survived.len() < window {
        return None;
    }
    let mut sum_before = vec![0.0; survived.len() + 1];
    for (i, s) in survived.iter().enumerate() {
        sum_before[i + 1] = sum_before[i] + s;
    }
    let last_start = survived.len() - window;
    let failing = (0..=last_start)
        .rev()
        .find(|&k| (sum_before[k + window] - sum_before[k]) / (window as f64) < least);
    match failing {
        None => Some(0),
        Some(k) if k < last_start => Some(k + 1),
        Some(_) => None,
    }
}

/// The actions an episode survived, as the paper's Figure 21 counts them:
/// one that ends without a fall, at the step limit or the finish line,
/// survived all `max_steps`.
pub fn survived(record: &crate::episode::EpisodeRecord, max_steps: usize) -> usize {
    if record.fell {
        record.steps
    } else {
        max_steps
    }
}

/// [`survived`] per episode, averaged over the seeds (the paper's Figure
/// 21 curve).
pub fn survived_curve(seeds: &[&[crate::episode::EpisodeRecord]], max_steps: usize) -> Vec<f64> {
    let episodes = seeds.iter().map(|r| r.len()).min().unwrap_or(0);
    (0..episodes)
        .map(|e| {
            let total: usize = seeds.iter().map(|r| survived(&r[e], max_steps)).sum();
            total as f64 / seeds.len() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_stability_holds_from_the_first_window_that_stays_at_99() {
        // 300 episodes: the mean survives 50 actions until episode 150,
        // then 100. A window from k has mean 100 - 50 * (150 - k) / 100.
        let curve: Vec<f64> = (0..300)
            .map(|e| if e < 150 { 50.0 } else { 100.0 })
            .collect();
        // At least 99 needs at most 2 episodes of 50: k >= 148, and the
        // window from 147 (three of them) is at 98.5.
        assert_eq!(paper_stable_from(&curve, 100, 99.0), Some(148));
        // Episode 150 two actions short: the window from 148 falls to
        // 98.98, so it holds one episode later.
        let mut earlier = curve.clone();
        earlier[150] = 98.0;
        assert_eq!(paper_stable_from(&earlier, 100, 99.0), Some(149));
        // Two falls at once in the last window: never stable.
        let mut late = curve;
        late[298] = 0.0;
        late[299] = 0.0;
        assert_eq!(paper_stable_from(&late, 100, 99.0), None);
        assert_eq!(paper_stable_from(&[100.0; 50], 100, 99.0), None);
    }
}
