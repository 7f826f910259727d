//! The quasi-static walking gait of the paper's Figure 9: its seven phases
//! and the key postures the scripted "paradigm motion" moves through.
//!
//! Phases 2, 3, 5 and 6 stand on one foot and are where the balance actions
//! are learned; phases 4 and 7 are the scripted double-support weight
//! transfers. The sequence is 1, 2, ..., 7, then 2, ..., 7 again:
//!
//! | phase | support | key posture reached on entering it |
//! |---|---|---|
//! | 1 | both | [`Gait::stance`]: both feet under the hips, knees bent |
//! | 2 | right | leaning toward the right foot, the left raised where it was |
//! | 3 | right | the left foot lifted and swung a step ahead of the right |
//! | 4 | both | the left foot down; the hips carried forward over it, leaning left |
//! | 5 | left | the right (rear) foot raised |
//! | 6 | left | the right foot swung a step ahead of the left |
//! | 7 | both | the right foot down; the hips carried forward over it, leaning right |
//!
//! The postures come from the legs' kinematics alone ([`leg_pitch`]): feet
//! placed, soles level, the legs leaning sideways toward the supporting
//! foot by [`Gait::lean_rad`], which by default is well short of what
//! would put the weight over that foot. Entering phases 2 and 5 the free
//! foot is only unloaded ([`Gait::raise_m`], 5 mm); it is carried high
//! ([`Gait::lift_m`]) as it swings. Without balance actions that finish the
//! weight shift the robot tips toward the free foot as it swings and falls
//! in the first step; with them it walks (see the walk scenario in the
//! learner crate, and its tests).

use crate::posture::{Posture, Side, HOME};
use crate::{Foot, SettingError};

/// Thigh length, hip pitch to knee (m), as in `models/bioloid.xml`.
pub const THIGH_M: f64 = 0.076;

/// Shank length, knee to ankle (m).
pub const SHANK_M: f64 = 0.076;

/// Half the distance between the hips (m): how far sideways the hips move
/// to stand over one foot.
pub const HIP_HALF_SPACING_M: f64 = 0.037;

/// The gait's key postures, as data: where the feet go and how the legs lean.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gait {
    /// Height of the hip pitch axis above the ankle while walking (m):
    /// lower than [`HOME`]'s so that a leg reaching a step ahead keeps its
    /// knee bent.
    pub height_m: f64,
    /// How far each step carries a foot past the other (m); a gait cycle
    /// (phases 2 to 7) moves the robot twice this far.
    pub step_m: f64,
    /// How high the free foot is raised on entering single support
    /// (phases 2 and 5), before it swings (m).
    pub raise_m: f64,
    /// How high the free foot is carried while it swings ahead (phases 3
    /// and 6) (m).
    pub lift_m: f64,
    /// Sideways lean of both legs toward the supporting foot (rad of hip
    /// roll, the ankles rolling back to keep the soles level).
    pub lean_rad: f64,
    /// Speed of the paradigm motion between key postures (rad/s of the
    /// joint that moves most).
    pub speed_rad_s: f64,
    /// Rest at the end of each phase's paradigm motion (s), for the sway to
    /// die down before the ZMP is read or the weight moves on.
    pub settle_s: f64,
    /// Speed of the weight transfers (phases 4 and 7: the free foot set
    /// down, the weight carried onto it) (rad/s of the joint that moves
    /// most).
    pub transfer_speed_rad_s: f64,
    /// Rest at the end of a weight transfer (s), before the next foot lifts.
    pub transfer_settle_s: f64,
    /// How far the hips move ahead of the stance foot while the free foot
    /// is swung ahead (m), carrying the weight toward the toes before the
    /// free foot lands. 0 by default; on a 2.5-degree slope, or the
    /// seesaw, the robot stands tilted with the ground, its ZMP about 9 mm
    /// off the plain's, and only with 0.01 were they learned (issue 4; on
    /// the plain 0.01 walks at 0.48 m/min against 0.80).
    pub shift_m: f64,
    /// Whether the walk starts with the left foot a step behind the right
    /// and the weight toward the right, as every later cycle enters phase
    /// 2, instead of both feet together (the paper's phase 1): the first
    /// lift is then like every later one, not a situation of its own that
    /// shares the later lifts' labels. Off by default.
    pub staggered_start: bool,
}

impl Default for Gait {
    /// 0.13 m high, 3.5 cm steps, the free foot raised 5 mm and swung 2 cm
    /// high, a lean of 0.1 rad, 2 rad/s with a 0.25 s rest at the end of
    /// each phase, the weight transfers included. The lean moves the hips
    /// 13 mm toward the supporting foot, a third of the 37 mm that would
    /// put them over it ([`Gait::hips_over_foot_rad`]): on one foot the ZMP
    /// lies at the sole's inner edge, and the balance actions must finish
    /// the weight shift. Measured in issue 4, on the plain: the scripted
    /// gait alone tips over (torso 39 degrees from upright) in the first
    /// swing; a policy that looks one action ahead walks 100 actions, 25
    /// cycles, 1.84 m at 0.85 m/min. Transfers at 2.5 rad/s with a 0.1 s
    /// rest walk faster (0.96 m/min) but fewer seeds learn them (15 of
    /// 20 against 10 of 10; see docs/MEASUREMENTS.md); transfers at 3 rad/s topple
    /// the robot on the seesaw within 4 actions. Longer steps (4 cm and more) slip and
    /// lose headway; at 3 rad/s or with shorter rests the swing's sway
    /// makes the falls erratic; 1 rad/s with a 0.3 s rest after every key
    /// posture walked at 0.47 m/min.
    fn default() -> Gait {
        Gait {
            height_m: 0.13,
            step_m: 0.035,
            raise_m: 0.005,
            lift_m: 0.02,
            lean_rad: 0.1,
            speed_rad_s: 2.0,
            settle_s: 0.25,
            transfer_speed_rad_s: 2.0,
            transfer_settle_s: 0.25,
            shift_m: 0.0,
            staggered_start: false,
        }
    }
}

/// The hip, knee and ankle pitch angles (rad) that put the ankle
/// `forward_m` ahead of the hip pitch axis and `height_m` below it, sole
/// level; the knee bends forward. Out of reach, the leg is straightened
/// toward the point.
pub fn leg_pitch(forward_m: f64, height_m: f64) -> [f64; 3] {
    let reach = forward_m.hypot(height_m).min(THIGH_M + SHANK_M - 1e-9);
    let cos_knee =
        (reach * reach - THIGH_M * THIGH_M - SHANK_M * SHANK_M) / (2.0 * THIGH_M * SHANK_M);
    let knee = cos_knee.clamp(-1.0, 1.0).acos();
    // Positive pitch swings the leg backward: the hip-to-ankle line's angle.
    let line = (-forward_m).atan2(height_m);
    let hip = line - (SHANK_M * knee.sin()).atan2(THIGH_M + SHANK_M * knee.cos());
    [hip, knee, -(hip + knee)]
}

/// One of the gait's seven phases (numbered as in the paper).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Phase {
    /// Double support, feet together: the start.
    Start = 1,
    /// Right foot alone, the left lifted.
    RightLift = 2,
    /// Right foot alone, the left swung ahead.
    RightSwing = 3,
    /// Weight carried forward onto the left foot.
    ToLeft = 4,
    /// Left foot alone, the right lifted behind.
    LeftLift = 5,
    /// Left foot alone, the right swung ahead.
    LeftSwing = 6,
    /// Weight carried forward onto the right foot.
    ToRight = 7,
}

impl Phase {
    /// The paper's number, 1 to 7.
    pub fn number(self) -> usize {
        self as usize
    }

    /// The phase after this one (7 is followed by 2).
    pub fn next(self) -> Phase {
        match self {
            Phase::Start => Phase::RightLift,
            Phase::RightLift => Phase::RightSwing,
            Phase::RightSwing => Phase::ToLeft,
            Phase::ToLeft => Phase::LeftLift,
            Phase::LeftLift => Phase::LeftSwing,
            Phase::LeftSwing => Phase::ToRight,
            Phase::ToRight => Phase::RightLift,
        }
    }

    /// The foot the robot stands on alone, in a single-support phase.
    pub fn stance(self) -> Option<Foot> {
        match self {
            Phase::RightLift | Phase::RightSwing => Some(Foot::Right),
            Phase::LeftLift | Phase::LeftSwing => Some(Foot::Left),
            _ => None,
        }
    }

    /// Whether the free foot has been swung ahead (phases 3 and 6): the
    /// phases whose ideal ZMP is the front end of the sole.
    pub fn swung(self) -> bool {
        matches!(self, Phase::RightSwing | Phase::LeftSwing)
    }
}

impl Gait {
    /// Checks every setting against what the legs and servos can do.
    ///
    /// # Errors
    /// The first setting out of its range (a field of [`Gait`]).
    pub fn validate(&self) -> Result<(), SettingError> {
        let check = SettingError::check;
        check(
            (0.10..=0.15).contains(&self.height_m),
            "height_m",
            self.height_m,
            "a hip height in [0.10, 0.15] m (the legs are 0.152 m long)",
        )?;
        let reach = ((THIGH_M + SHANK_M).powi(2) - self.height_m.powi(2)).sqrt();
        check(
            self.step_m >= 0.0 && self.step_m < reach,
            "step_m",
            self.step_m,
            &format!("a step in [0, {reach:.3}) m, within the legs' reach"),
        )?;
        check(
            (0.0..=0.05).contains(&self.raise_m),
            "raise_m",
            self.raise_m,
            "a raise in [0, 0.05] m",
        )?;
        check(
            (0.0..=5.0).contains(&self.settle_s),
            "settle_s",
            self.settle_s,
            "a rest in [0, 5] s",
        )?;
        check(
            (0.0..=0.05).contains(&self.lift_m),
            "lift_m",
            self.lift_m,
            "a lift in [0, 0.05] m",
        )?;
        check(
            self.lean_rad.abs() <= 0.5,
            "lean_rad",
            self.lean_rad,
            "a lean in [-0.5, 0.5] rad",
        )?;
        check(
            self.speed_rad_s > 0.0 && self.speed_rad_s <= 6.2,
            "speed_rad_s",
            self.speed_rad_s,
            "a speed in (0, 6.2] rad/s (the servos' limit)",
        )?;
        check(
            self.transfer_speed_rad_s > 0.0 && self.transfer_speed_rad_s <= 6.2,
            "transfer_speed_rad_s",
            self.transfer_speed_rad_s,
            "a speed in (0, 6.2] rad/s (the servos' limit)",
        )?;
        check(
            (0.0..=5.0).contains(&self.transfer_settle_s),
            "transfer_settle_s",
            self.transfer_settle_s,
            "a rest in [0, 5] s",
        )?;
        check(
            (-0.05..=0.05).contains(&self.shift_m),
            "shift_m",
            self.shift_m,
            "a lead of the hips in [-0.05, 0.05] m",
        )
    }

    /// The lean that puts the hips right over the supporting foot.
    pub fn hips_over_foot_rad(&self) -> f64 {
        (HIP_HALF_SPACING_M / self.height_m).asin()
    }

    /// Phase 1's posture: [`HOME`]'s arms, both feet under the hips at
    /// the walking height.
    pub fn stance(&self) -> Posture {
        let mut p = HOME;
        for foot in Foot::BOTH {
            set_leg(&mut p, foot, 0.0, self.height_m, 0.0);
        }
        p
    }

    /// Where every walk starts: [`Gait::stance`], or with
    /// [`Gait::staggered_start`] the posture a weight transfer onto the
    /// right foot ends in, the left foot a step behind.
    pub fn start_stance(&self) -> Posture {
        match self.staggered_start {
            true => self.double_support(Foot::Right, 0.0, -self.step_m),
            false => self.stance(),
        }
    }

    fn lean_toward(&self, foot: Foot) -> f64 {
        // Roll toward the left is positive: leaning over the right foot
        // tilts the legs' tops to the right.
        match foot {
            Foot::Right => self.lean_rad,
            Foot::Left => -self.lean_rad,
        }
    }

    /// Both feet down, leaning toward `over`: that foot `over_forward_m`
    /// ahead of the hips, the other `other_forward_m`.
    pub fn double_support(&self, over: Foot, over_forward_m: f64, other_forward_m: f64) -> Posture {
        let mut p = self.stance();
        let lean = self.lean_toward(over);
        set_leg(&mut p, over, over_forward_m, self.height_m, lean);
        set_leg(&mut p, over.other(), other_forward_m, self.height_m, lean);
        p
    }

    /// Leaning toward `stance`, its foot under the hips, the other foot
    /// raised [`Gait::raise_m`] at `free_forward_m` ahead of the hips, that
    /// leg hanging straight down (no roll).
    pub fn single_support(&self, stance: Foot, free_forward_m: f64) -> Posture {
        self.single_support_at(stance, 0.0, free_forward_m, self.raise_m)
    }

    /// As [`Gait::single_support`], the stance foot `stance_forward_m` ahead
    /// of the hips and the free foot `lift_m` off the floor.
    fn single_support_at(
        &self,
        stance: Foot,
        stance_forward_m: f64,
        free_forward_m: f64,
        lift_m: f64,
    ) -> Posture {
        let mut p = self.stance();
        let lean = self.lean_toward(stance);
        set_leg(&mut p, stance, stance_forward_m, self.height_m, lean);
        // The hips are lower by the stance leg's lean; the free sole clears
        // the ground by the lift.
        let free_height = self.height_m * lean.cos() - lift_m;
        set_leg(&mut p, stance.other(), free_forward_m, free_height, 0.0);
        p
    }

    /// Standing on `stance` with the free foot swung a step ahead of it,
    /// the hips [`Gait::shift_m`] ahead of the stance foot.
    pub fn swung(&self, stance: Foot) -> Posture {
        self.single_support_at(
            stance,
            -self.shift_m,
            self.step_m - self.shift_m,
            self.lift_m,
        )
    }

    /// The key postures the paradigm motion passes through, in order, to
    /// enter `phase`. `first` is true for the first cycle's phase 2,
    /// whose free foot starts beside the stance foot rather than behind it.
    pub fn key_postures(&self, phase: Phase, first: bool) -> Vec<Posture> {
        let step = self.step_m;
        let behind = if first { 0.0 } else { -step };
        match phase {
            Phase::Start => vec![self.start_stance()],
            Phase::RightLift => vec![
                self.double_support(Foot::Right, 0.0, behind),
                self.single_support(Foot::Right, behind),
            ],
            Phase::RightSwing => vec![self.swung(Foot::Right)],
            Phase::ToLeft => vec![
                self.double_support(Foot::Right, -self.shift_m, step - self.shift_m),
                self.double_support(Foot::Left, 0.0, -step),
            ],
            Phase::LeftLift => vec![self.single_support(Foot::Left, -step)],
            Phase::LeftSwing => vec![self.swung(Foot::Left)],
            Phase::ToRight => vec![
                self.double_support(Foot::Left, -self.shift_m, step - self.shift_m),
                self.double_support(Foot::Right, 0.0, -step),
            ],
        }
    }
}

fn set_leg(p: &mut Posture, foot: Foot, forward_m: f64, height_m: f64, roll: f64) {
    let side = Side::of(foot);
    let [hip, knee, ankle] = leg_pitch(forward_m, height_m);
    p[side.hip_pitch] = hip;
    p[side.knee] = knee;
    p[side.ankle_pitch] = ankle;
    p[side.hip_roll] = roll;
    p[side.ankle_roll] = -roll;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where `leg_pitch`'s angles put the ankle: (forward, below).
    fn ankle(angles: [f64; 3]) -> (f64, f64) {
        let [hip, knee, _] = angles;
        let forward = -THIGH_M * hip.sin() - SHANK_M * (hip + knee).sin();
        let below = THIGH_M * hip.cos() + SHANK_M * (hip + knee).cos();
        (forward, below)
    }

    #[test]
    fn leg_pitch_reaches_the_point_with_the_sole_level() {
        for (forward, height) in [(0.0, 0.14), (0.035, 0.14), (-0.035, 0.12), (0.0, 0.147)] {
            let angles = leg_pitch(forward, height);
            let (f, b) = ankle(angles);
            assert!((f - forward).abs() < 1e-9 && (b - height).abs() < 1e-9);
            assert!(angles[1] > 0.0, "the knee bends forward");
            assert!((angles.iter().sum::<f64>()).abs() < 1e-12, "sole level");
        }
        // HOME's legs are the gait's stance at HOME's height.
        let home_height = 2.0 * THIGH_M * 0.25f64.cos();
        let gait = Gait {
            height_m: home_height,
            ..Gait::default()
        };
        for (a, b) in gait.stance().iter().zip(&HOME) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn the_phases_cycle_two_to_seven_and_mirror() {
        let mut phase = Phase::Start;
        let mut seen = vec![];
        for _ in 0..13 {
            seen.push(phase.number());
            phase = phase.next();
        }
        assert_eq!(seen, [1, 2, 3, 4, 5, 6, 7, 2, 3, 4, 5, 6, 7]);
        let gait = Gait::default();
        let mirror = crate::posture::mirror;
        assert_eq!(
            mirror(&gait.single_support(Foot::Right, gait.step_m)),
            gait.single_support(Foot::Left, gait.step_m)
        );
        assert_eq!(mirror(&gait.stance()), gait.stance());
    }
}
