//! Feet, force sensors, and the ZMP of the paper's eq. (2).

use serde::Serialize;

/// Length of a sole along the walking direction (m).
pub const FOOT_LENGTH_M: f64 = 0.10;
/// Width of a sole (m).
pub const FOOT_WIDTH_M: f64 = 0.06;

/// The 8 force sensors, in the order of every force array in this crate:
/// right foot then left foot; front-right, front-left, rear-right, rear-left
/// corner of each sole.
pub const FORCE_SENSORS: [&str; 8] = [
    "r_front_right",
    "r_front_left",
    "r_rear_right",
    "r_rear_left",
    "l_front_right",
    "l_front_left",
    "l_rear_right",
    "l_rear_left",
];

/// A foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Foot {
    /// The right foot (force sensors 0..4).
    Right,
    /// The left foot (force sensors 4..8).
    Left,
}

impl Foot {
    /// Both feet, right first.
    pub const BOTH: [Foot; 2] = [Foot::Right, Foot::Left];

    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Right => Foot::Left,
            Foot::Left => Foot::Right,
        }
    }

    /// Index of this foot's first sensor in a force array.
    pub fn sensor_offset(self) -> usize {
        match self {
            Foot::Right => 0,
            Foot::Left => 4,
        }
    }

    /// `"r"` or `"l"`, the prefix of this foot's model names.
    pub fn prefix(self) -> &'static str {
        match self {
            Foot::Right => "r",
            Foot::Left => "l",
        }
    }
}

/// A ZMP on one sole, in the sole's frame: origin at the sole's centre,
/// `forward` toward the toe, `right` toward the robot's right (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Zmp {
    /// Toward the toe (m).
    pub forward: f64,
    /// Toward the robot's right (m).
    pub right: f64,
}

impl Zmp {
    /// Distance to another point (m).
    pub fn distance(&self, other: &Zmp) -> f64 {
        (self.forward - other.forward).hypot(self.right - other.right)
    }
}

/// The paper's eq. (2): the ZMP of one foot from its four corner forces
/// `[front_right, front_left, rear_right, rear_left]` (N), with the sensors
/// at the corners of an `L x W` sole. `None` when the foot carries less than
/// `min_force` newtons (the ZMP of an unloaded foot is undefined).
pub fn zmp_from_forces(f: [f64; 4], min_force: f64) -> Option<Zmp> {
    let [front_right, front_left, rear_right, rear_left] = f;
    let sum = f.iter().sum::<f64>();
    (sum > min_force).then(|| Zmp {
        forward: FOOT_LENGTH_M / 2.0 * ((front_right + front_left) - (rear_right + rear_left))
            / sum,
        right: FOOT_WIDTH_M / 2.0 * ((front_right + rear_right) - (front_left + rear_left)) / sum,
    })
}

/// A foot carrying less than this (N) has no ZMP, in simulation and on the
/// real robot alike.
pub const MIN_FOOT_FORCE_N: f64 = 0.5;

/// The ZMP of one foot by the paper's eq. (2) from 8 forces in
/// [`FORCE_SENSORS`] order; `None` below [`MIN_FOOT_FORCE_N`].
pub fn foot_zmp(forces: &[f64; 8], foot: Foot) -> Option<Zmp> {
    let (f, o) = (forces, foot.sensor_offset());
    zmp_from_forces([f[o], f[o + 1], f[o + 2], f[o + 3]], MIN_FOOT_FORCE_N)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq2_puts_the_zmp_at_the_loaded_corner() {
        let zmp = zmp_from_forces([10.0, 0.0, 0.0, 0.0], 0.1).unwrap();
        assert_eq!(
            zmp,
            Zmp {
                forward: 0.05,
                right: 0.03
            }
        );
        let centre = zmp_from_forces([1.0; 4], 0.1).unwrap();
        assert_eq!(centre, Zmp::default());
        assert!(zmp_from_forces([0.01; 4], 0.1).is_none());
    }
}
