//! The action space: 7 action angles mapped onto the servos, and the 24
//! joint actions (8 directions x 3 magnitudes) of the paper's Figure 6.
//!
//! An action's angles are relative: they are added to the posture the robot
//! holds. The angles are the paper's `{hip, leg_r, leg_l, arm_r, arm_l,
//! shoulder_r, shoulder_l}` (degrees), with these meanings and servo
//! mappings (the gains are calibrated so that the paper's one example, the
//! smallest south-east action `{-10.5, -13, 0, 20, 0, 25, 0}`, moves a right
//! stance's ZMP toward the right and rear):
//!
//! | angle | positive means | servos, gain |
//! |---|---|---|
//! | `hip` | the legs incline toward the left | both hip rolls -0.2, both ankle rolls +0.2 |
//! | `leg_r`, `leg_l` | that leg swings forward | its hip pitch, -0.6 |
//! | `arm_r`, `arm_l` | that arm swings backward | its shoulder pitch, +1 |
//! | `shoulder_r`, `shoulder_l` | that arm spreads outward (negative: draws in) | its shoulder roll, -1 (right) / +1 (left) |
//!
//! The table is written for a right-foot stance; for a left-foot stance it
//! is mirrored (sides exchanged, `hip` negated, east and west exchanged), so
//! a direction always means the same on the sole: N toward the toe, E toward
//! the robot's right.

use crate::posture::{Posture, Side};
use crate::Foot;
use serde::Serialize;

/// The 7 action angles (degrees): `[hip, leg_r, leg_l, arm_r, arm_l, shoulder_r, shoulder_l]`.
pub type ActionAngles = [f64; 7];

/// Names of the action angles, in [`ActionAngles`] order.
pub const ANGLE_NAMES: [&str; 7] = [
    "hip",
    "leg_r",
    "leg_l",
    "arm_r",
    "arm_l",
    "shoulder_r",
    "shoulder_l",
];

/// Number of joint actions.
pub const ACTION_COUNT: usize = 24;

/// A direction of ZMP shift on the sole.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Direction {
    /// Toward the toe.
    N,
    /// Toe and right.
    NE,
    /// Toward the robot's right.
    E,
    /// Heel and right.
    SE,
    /// Toward the heel.
    S,
    /// Heel and left.
    SW,
    /// Toward the robot's left.
    W,
    /// Toe and left.
    NW,
}

impl Direction {
    /// All eight, clockwise from N.
    pub const ALL: [Direction; 8] = [
        Direction::N,
        Direction::NE,
        Direction::E,
        Direction::SE,
        Direction::S,
        Direction::SW,
        Direction::W,
        Direction::NW,
    ];

    /// Unit vector `(forward, right)` of the direction.
    pub fn unit(self) -> (f64, f64) {
        let angle = (self as usize as f64) * std::f64::consts::FRAC_PI_4;
        (angle.cos(), angle.sin())
    }

    /// The mirror image (east and west exchanged).
    pub fn mirrored(self) -> Direction {
        Direction::ALL[(8 - self as usize) % 8]
    }
}

/// One of the 24 joint actions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JointAction {
    /// Index 0..24: `8 * (level - 1) + direction`.
    pub index: usize,
    /// The direction it moves the stance foot's ZMP.
    pub direction: Direction,
    /// Magnitude 1 (smallest) to 3.
    pub level: usize,
    /// The multiple of its direction's components it is.
    pub scale: f64,
    /// The relative angles for a right-foot stance (degrees).
    pub angles_deg: ActionAngles,
}

/// The components the table is built from, for a right-foot stance: each
/// direction's action is the sum of its north/south and east/west parts
/// (the paper's south-east example is exactly S + E), times the level's scale.
///
/// Each part is the exact negative of its opposite, so every action has an
/// inverse (the opposite direction at the same level) and the posture the
/// actions lead to depends only on their net sum, which the ZMP reflects.
/// Hence west draws the stance-side arm in (from the one-leg stance's
/// spread arm, `posture::ARM_SPREAD_RAD`) rather than spreading the other
/// arm: with one arm spread for east and the other for west, east then west
/// would spread both arms further each time, and a policy that kept the
/// ZMP centred would still drift the posture, unseen by its state, until
/// the robot fell. The free-side elements stay zero, as in the paper's
/// example.
const NORTH: ActionAngles = [0.0, 13.0, 0.0, -20.0, 0.0, 0.0, 0.0];
const SOUTH: ActionAngles = [0.0, -13.0, 0.0, 20.0, 0.0, 0.0, 0.0];
const EAST: ActionAngles = [-10.5, 0.0, 0.0, 0.0, 0.0, 25.0, 0.0];
const WEST: ActionAngles = [10.5, 0.0, 0.0, 0.0, 0.0, -25.0, 0.0];

/// How much each level scales its direction's components.
pub const LEVEL_SCALE: [f64; 3] = [1.0, 1.5, 2.0];

/// The 24 joint actions, for a right-foot stance, at the levels of
/// [`LEVEL_SCALE`] (Figure 6's).
pub fn table() -> [JointAction; ACTION_COUNT] {
    table_scaled(LEVEL_SCALE)
}

/// The 24 joint actions, for a right-foot stance, level L scaling its
/// direction's components by `level_scale[L - 1]`.
pub fn table_scaled(level_scale: [f64; 3]) -> [JointAction; ACTION_COUNT] {
    std::array::from_fn(|index| {
        let direction = Direction::ALL[index % 8];
        let level = index / 8 + 1;
        let scale = level_scale[level - 1];
        JointAction {
            index,
            direction,
            level,
            scale,
            angles_deg: scaled_angles(direction, scale),
        }
    })
}

/// A direction's angles for a right-foot stance: its parts, each times `scale`.
fn scaled_angles(direction: Direction, scale: f64) -> ActionAngles {
    let (north, east) = direction.unit();
    let mut angles = [0.0; 7];
    let parts = [
        (north > 0.1, NORTH),
        (north < -0.1, SOUTH),
        (east > 0.1, EAST),
        (east < -0.1, WEST),
    ];
    for (_, part) in parts.iter().filter(|(used, _)| *used) {
        for (a, p) in angles.iter_mut().zip(part) {
            *a += scale * p;
        }
    }
    angles
}

/// The angles of an action for a given stance foot: the table's for a
/// right stance, mirrored for a left one.
pub fn angles_for(action: &JointAction, stance: Foot) -> ActionAngles {
    match stance {
        Foot::Right => action.angles_deg,
        Foot::Left => {
            let mirror = scaled_angles(action.direction.mirrored(), action.scale);
            let [hip, leg_r, leg_l, arm_r, arm_l, shoulder_r, shoulder_l] = mirror;
            [-hip, leg_l, leg_r, arm_l, arm_r, shoulder_l, shoulder_r]
        }
    }
}

/// Servo radians per radian of `hip`: it tilts both legs sideways (hip and
/// ankle roll together, so torso and soles stay level).
const HIP_GAIN: f64 = 0.2;

/// Hip pitch radians per radian of `leg_r`, `leg_l` (forward swing is negative pitch).
const LEG_GAIN: f64 = 0.6;

/// Adds action angles (degrees) to a posture through the servo mapping.
pub fn apply(posture: &Posture, angles: &ActionAngles) -> Posture {
    let [hip, leg_r, leg_l, arm_r, arm_l, shoulder_r, shoulder_l] = angles.map(f64::to_radians);
    let (r, l) = (Side::of(Foot::Right), Side::of(Foot::Left));
    let mut p = *posture;
    for side in [r, l] {
        p[side.hip_roll] -= HIP_GAIN * hip;
        p[side.ankle_roll] += HIP_GAIN * hip;
    }
    p[r.hip_pitch] -= LEG_GAIN * leg_r;
    p[l.hip_pitch] -= LEG_GAIN * leg_l;
    p[r.shoulder_pitch] += arm_r;
    p[l.shoulder_pitch] += arm_l;
    p[r.shoulder_roll] -= shoulder_r;
    p[l.shoulder_roll] += shoulder_l;
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_holds_the_papers_example() {
        let se1 = table()[Direction::SE as usize];
        assert_eq!((se1.direction, se1.level), (Direction::SE, 1));
        assert_eq!(se1.angles_deg, [-10.5, -13.0, 0.0, 20.0, 0.0, 25.0, 0.0]);
    }

    #[test]
    fn a_scaled_table_scales_every_action_and_its_mirror() {
        let (full, half) = (table(), table_scaled(LEVEL_SCALE.map(|s| s / 2.0)));
        for (f, h) in full.iter().zip(&half) {
            assert_eq!((f.direction, f.level), (h.direction, h.level));
            for stance in [Foot::Right, Foot::Left] {
                let (a, b) = (angles_for(f, stance), angles_for(h, stance));
                for (x, y) in a.iter().zip(b) {
                    assert!(
                        (x / 2.0 - y).abs() < 1e-12,
                        "{:?} {stance:?}: {a:?} against {b:?}",
                        f.direction
                    );
                }
            }
        }
    }

    #[test]
    fn left_stance_mirrors_right_stance() {
        let t = table();
        let left_se = angles_for(&t[Direction::SE as usize], Foot::Left);
        // Moving a left stance's ZMP south-east mirrors a right stance's south-west.
        let right_sw = t[Direction::SW as usize].angles_deg;
        assert_eq!(
            left_se,
            [
                -right_sw[0],
                right_sw[2],
                right_sw[1],
                right_sw[4],
                right_sw[3],
                right_sw[6],
                right_sw[5]
            ]
        );
    }
}
