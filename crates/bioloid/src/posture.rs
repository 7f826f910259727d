//! The 18 joints in Bioloid type-A servo-ID order, and the key postures.
//!
//! A [`Posture`] is 18 joint angles (radians) in servo-ID order: element
//! `i` drives servo ID `i + 1`. Sign conventions are those of
//! `models/bioloid.xml`: pitch positive swings a hanging limb backward, roll
//! positive swings it toward the robot's left, yaw positive turns the toe left.

use crate::Foot;

/// 18 joint angles in servo-ID order (radians).
pub type Posture = [f64; 18];

/// Joint (and actuator) names in servo-ID order: `JOINTS[i]` is servo ID `i + 1`.
pub const JOINTS: [&str; 18] = [
    "r_shoulder_pitch",
    "l_shoulder_pitch",
    "r_shoulder_roll",
    "l_shoulder_roll",
    "r_elbow",
    "l_elbow",
    "r_hip_yaw",
    "l_hip_yaw",
    "r_hip_roll",
    "l_hip_roll",
    "r_hip_pitch",
    "l_hip_pitch",
    "r_knee",
    "l_knee",
    "r_ankle_pitch",
    "l_ankle_pitch",
    "r_ankle_roll",
    "l_ankle_roll",
];

/// Index in a [`Posture`] of each joint, for one side: `Side::of(foot)`.
#[derive(Clone, Copy, Debug)]
pub struct Side {
    /// Shoulder pitch (arm forward/backward swing).
    pub shoulder_pitch: usize,
    /// Shoulder roll (arm outward/inward).
    pub shoulder_roll: usize,
    /// Elbow.
    pub elbow: usize,
    /// Hip yaw.
    pub hip_yaw: usize,
    /// Hip roll.
    pub hip_roll: usize,
    /// Hip pitch (leg forward/backward swing).
    pub hip_pitch: usize,
    /// Knee.
    pub knee: usize,
    /// Ankle pitch.
    pub ankle_pitch: usize,
    /// Ankle roll.
    pub ankle_roll: usize,
}

impl Side {
    /// The joints of one side of the body.
    pub const fn of(foot: Foot) -> Side {
        let s = match foot {
            Foot::Right => 0,
            Foot::Left => 1,
        };
        Side {
            shoulder_pitch: s,
            shoulder_roll: 2 + s,
            elbow: 4 + s,
            hip_yaw: 6 + s,
            hip_roll: 8 + s,
            hip_pitch: 10 + s,
            knee: 12 + s,
            ankle_pitch: 14 + s,
            ankle_roll: 16 + s,
        }
    }
}

/// Standing on both feet: knees bent 0.5 rad with hip and ankle pitch
/// -0.25 rad so the soles stay flat, arms slightly outward, elbows bent.
pub const HOME: Posture = [
    0.0, 0.0, // shoulder pitch
    -0.15, 0.15, // shoulder roll
    -0.3, -0.3, // elbow
    0.0, 0.0, // hip yaw
    0.0, 0.0, // hip roll
    -0.25, -0.25, // hip pitch
    0.5, 0.5, // knee
    -0.25, -0.25, // ankle pitch
    0.0, 0.0, // ankle roll
];

/// Lateral lean of the legs (rad) that brings the centre of mass over one
/// foot: hip rolls and ankle rolls tilt both legs, keeping torso and soles level.
pub const WEIGHT_SHIFT_RAD: f64 = 0.285;

/// How far the free leg is folded to lift its foot (rad of hip pitch; the
/// knee bends twice as much and the ankle pitch follows, keeping it level).
pub const LIFT_RAD: f64 = 0.35;

/// How far the stance-side arm is spread in the one-leg stance (rad of
/// shoulder roll): the middle of the range the east and west actions move
/// it through, so that both have room.
pub const ARM_SPREAD_RAD: f64 = 0.65;

/// Weight shifted over `stance`, both feet still down.
pub fn weight_over(stance: Foot) -> Posture {
    let mut p = HOME;
    // Tilting the legs toward the stance side: roll toward the left is
    // positive, so a right stance tilts the legs' tops to the right (-).
    let lean = match stance {
        Foot::Right => WEIGHT_SHIFT_RAD,
        Foot::Left => -WEIGHT_SHIFT_RAD,
    };
    for foot in Foot::BOTH {
        let side = Side::of(foot);
        p[side.hip_roll] = lean;
        p[side.ankle_roll] = -lean;
    }
    p
}

/// Standing on `stance` alone: weight over it and the other foot lifted,
/// its leg hanging straight below its hip (hip and ankle roll zero).
pub fn one_leg_stance(stance: Foot) -> Posture {
    let mut p = weight_over(stance);
    let own = Side::of(stance);
    // Outward is negative roll on the right, positive on the left.
    p[own.shoulder_roll] = match stance {
        Foot::Right => -ARM_SPREAD_RAD,
        Foot::Left => ARM_SPREAD_RAD,
    };
    let free = Side::of(stance.other());
    p[free.hip_roll] = 0.0;
    p[free.ankle_roll] = 0.0;
    p[free.hip_pitch] -= LIFT_RAD;
    p[free.knee] += 2.0 * LIFT_RAD;
    p[free.ankle_pitch] -= LIFT_RAD;
    p
}

/// The mirror image of a posture (left and right exchanged).
pub fn mirror(p: &Posture) -> Posture {
    let mut m = [0.0; 18];
    for i in 0..9 {
        let (r, l) = (2 * i, 2 * i + 1);
        // Roll and yaw joints change sign in the mirror; pitch joints do not.
        let sign = if matches!(i, 1 | 3 | 4 | 8) {
            -1.0
        } else {
            1.0
        };
        m[r] = sign * p[l];
        m[l] = sign * p[r];
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_is_its_own_mirror_and_stances_mirror_each_other() {
        assert_eq!(mirror(&HOME), HOME);
        let right = one_leg_stance(Foot::Right);
        assert_eq!(mirror(&right), one_leg_stance(Foot::Left));
    }
}
