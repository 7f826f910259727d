//! One walking episode: the paradigm motion between the learned phases,
//! what the controller sees in each, and a fall or a stumble.

use super::{learned_index, PhaseEnd, Walk, WalkRecord};
use crate::episode::{Environment, Observation};
use crate::{ZmpMotion, FREE_FOOT_LOAD_FRACTION};
use bioloid::actions::{self, ActionAngles};
use bioloid::gait::{Phase, HIP_HALF_SPACING_M};
use bioloid::posture::Posture;
use bioloid::{Backend, Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

/// How near a sole's edge (m) a ZMP counts as on it: eq. (2) puts the ZMP
/// of a foot tipped onto two sensors on the line between them.
const EDGE_M: f64 = 0.0005;

/// The turn from heading `before` to `now` (degrees, each in (-180, 180]),
/// the shorter way round: summed over a walk's control intervals, a walk
/// that turns round counts all of its turn.
fn turn_deg(before: f64, now: f64) -> f64 {
    (now - before + 180.0).rem_euclid(360.0) - 180.0
}

/// One walking episode of a [`Walk`] placed on `S`: a robot of its own (on
/// a simulation, a copy of the start).
#[derive(Clone)]
pub struct WalkEpisode<'a, B, S = B> {
    /// The robot.
    pub robot: B,
    pub(super) scenario: &'a Walk<S>,
    /// Where the torso and the clock stood at the start, for the distance
    /// and the time (no distance on hardware: it has no position sensor).
    pub(super) start_x: Option<f64>,
    /// The torso's heading when last noted (degrees), for the turn.
    pub(super) last_heading_deg: Option<f64>,
    pub(super) start_time: f64,
    pub(super) phase: Phase,
    /// Sum of the action angles taken in the present stance, as applied
    /// to the servos (degrees).
    pub(super) offset: ActionAngles,
    /// The ZMP the last decision of this phase was taken on.
    pub(super) last_zmp: Option<Zmp>,
    pub(super) record: WalkRecord,
    pub(super) first_cycle: bool,
    pub(super) open_loop: bool,
    pub(super) fell: bool,
    /// Decisions taken in the present phase.
    pub(super) decisions_in_phase: usize,
}

impl<B: Backend, S> WalkEpisode<'_, B, S> {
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
            _ => record.gait_distance_m(self.scenario.gait.step_m),
        };
        record.seconds = self.robot.time_s() - self.start_time;
        record.finished = self.finished();
        record
    }

    /// Notes what the simulation knows every control interval: how far
    /// the torso turned, and the seesaw's tilt and pivot.
    fn note_ground_truth(&mut self) {
        let Some(now) = self.robot.ground_truth() else {
            return;
        };
        if let Some(before) = self.last_heading_deg.replace(now.torso_heading_deg) {
            self.record.heading_change_deg += turn_deg(before, now.torso_heading_deg);
        }
        let (Some(tilt), Some(rest)) = (now.seesaw_tilt_deg, self.scenario.board_rest_deg) else {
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
        } else if self.scenario.phase_end == PhaseEnd::Unloaded {
            self.robot_zmp(stance)
        } else {
            self.robot.zmp(stance)
        }
    }

    /// One decision's wait, watching for a fall: a control interval, or
    /// with [`Walk::with_stillness`] until the robot is still, at most a
    /// control interval.
    fn interval(&mut self) -> Result<(), B::Error> {
        let start = self.robot.time_s();
        let bound = self.scenario.still.decision_m;
        if bound > 0.0 {
            self.hold(self.robot.motion_steps_per_control(), 0, bound)?;
        } else {
            self.robot.step_control()?;
            self.note_ground_truth();
            self.fell |= self.robot.fallen();
        }
        self.record.decision_s += self.robot.time_s() - start;
        Ok(())
    }

    /// Holds the present goal for `steps` motion steps, watching for a
    /// fall every control interval counted from `done` steps before and at
    /// the end; with a `bound` above 0 (m), every
    /// [`super::Stillness::window_s`] instead, stopping early once the
    /// seen ZMP moved less than `bound` over a window, so at the earliest
    /// after two windows.
    fn hold(&mut self, steps: usize, done: usize, bound: f64) -> Result<(), B::Error> {
        let until_still = bound > 0.0;
        let every = if until_still {
            let window_s = self.scenario.still.window_s;
            ((window_s / self.robot.motion_step_s()).round() as usize).max(1)
        } else {
            self.robot.motion_steps_per_control()
        };
        let mut window_ago: Option<Option<Zmp>> = None;
        for k in 1..=steps {
            self.robot.step_motion()?;
            let counted = if until_still { k } else { done + k };
            if counted % every != 0 && k != steps {
                continue;
            }
            self.note_ground_truth();
            if self.robot.fallen() {
                self.fell = true;
                return Ok(());
            }
            if !until_still {
                continue;
            }
            let now = self.seen_zmp();
            if let (Some(Some(before)), Some(now)) = (window_ago, now) {
                if before.distance(&now) < bound && !self.on_an_edge() {
                    return Ok(());
                }
            }
            window_ago = Some(now);
        }
        Ok(())
    }

    /// Whether the ZMP of the foot carrying the more weight lies on its
    /// sole's edge, where eq. (2) reads the same however far the robot
    /// tips: a still reading there is no sign of a still robot.
    fn on_an_edge(&self) -> bool {
        let (right, left) = (
            self.robot.foot_load_n(Foot::Right),
            self.robot.foot_load_n(Foot::Left),
        );
        let bearing = if right >= left {
            Foot::Right
        } else {
            Foot::Left
        };
        let inside = |half: f64, at: f64| at.abs() < half - EDGE_M;
        self.robot.zmp(bearing).is_some_and(|zmp| {
            !inside(FOOT_LENGTH_M / 2.0, zmp.forward) || !inside(FOOT_WIDTH_M / 2.0, zmp.right)
        })
    }

    /// Moves the goal to `target` at `speed_rad_s`, a little
    /// every physics step so the servos follow smoothly, then rests for
    /// `rest_s` (or until still, by [`super::Stillness::rest_m`]); stops
    /// early at a fall.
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
        for k in 1..=steps {
            let t = k as f64 / steps as f64;
            let goal: Posture = std::array::from_fn(|j| from[j] + t * (target[j] - from[j]));
            self.robot.set_goal(&goal);
            self.robot.step_motion()?;
            if k % per_check == 0 || (k == steps && rest == 0) {
                self.note_ground_truth();
                if self.robot.fallen() {
                    self.fell = true;
                    return Ok(());
                }
            }
        }
        let bound = self.scenario.still.rest_m;
        let start = self.robot.time_s();
        self.hold(rest, steps, bound)?;
        self.record.rest_s += self.robot.time_s() - start;
        Ok(())
    }

    /// The retry reflex ([`crate::config::TrainConfig::retry_after`]): back to
    /// the present phase's key posture, the action offset dropped, and a
    /// rest.
    fn retry(&mut self) -> Result<(), B::Error> {
        let keys = self
            .scenario
            .gait
            .key_postures(self.phase, self.first_cycle);
        let Some(key) = keys.last() else {
            return Ok(());
        };
        let gait = &self.scenario.gait;
        self.move_to(key, gait.speed_rad_s, gait.settle_s)?;
        self.offset = [0.0; 7];
        self.last_zmp = None;
        self.record.retries += 1;
        Ok(())
    }

    /// The paradigm motion into `phase`: its key postures, the stance's
    /// action offset kept while the stance foot stays the same.
    pub(super) fn enter(&mut self, phase: Phase) -> Result<(), B::Error> {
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
        self.decisions_in_phase = 0;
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

impl<B: Backend, S> Environment for WalkEpisode<'_, B, S> {
    type Error = B::Error;

    fn observe(&self) -> Observation {
        let learned = self
            .scenario
            .stage(self.phase, self.first_cycle)
            .unwrap_or(0);
        let region = self.scenario.ideal_region(self.phase);
        let unloaded_ends = self.scenario.phase_end == PhaseEnd::Unloaded;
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
            let stance = self.phase.stance().unwrap_or(bioloid::Foot::Right);
            let step = actions::angles_for(&self.scenario.actions[action], stance);
            for (sum, a) in self.offset.iter_mut().zip(step) {
                *sum += a;
            }
            let goal = actions::apply(self.robot.goal(), &step);
            self.robot.set_goal(&goal);
        }
        self.interval()?;
        self.decisions_in_phase += 1;
        let seen = self.observe();
        let retry_after = self.scenario.retry_after;
        if retry_after > 0
            && self.decisions_in_phase % retry_after == 0
            && seen.zmp.is_some()
            && !seen.in_region()
        {
            self.retry()?;
            return Ok(self.observe());
        }
        Ok(seen)
    }

    fn advance(&mut self, reached: &Observation) -> Result<Observation, B::Error> {
        if reached.zmp.is_some() && (self.open_loop || reached.in_region()) {
            if self.free_foot_loaded() {
                self.fell = true;
                return Ok(self.observe());
            }
            let mut next = self.phase.next();
            while learned_index(next).is_none() && !self.fell {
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

#[cfg(test)]
mod tests {
    use super::turn_deg;

    #[test]
    fn a_turn_across_the_back_counts_the_shorter_way() {
        assert!((turn_deg(10.0, 25.0) - 15.0).abs() < 1e-12);
        assert!((turn_deg(25.0, 10.0) + 15.0).abs() < 1e-12);
        // From 170 to -170 is 20 degrees on, not 340 back.
        assert!((turn_deg(170.0, -170.0) - 20.0).abs() < 1e-12);
        assert!((turn_deg(-170.0, 170.0) + 20.0).abs() < 1e-12);
    }
}
