//! The state: the stance sole's ZMP quantised into 10 x 10 labels, per
//! learned stage and class of the ZMP's motion, plus one terminal fallen
//! state; and the ideal regions the rewards are measured against.

use bioloid::{Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

/// Labels along each axis of the sole (the paper's 100 labels are 10 x 10).
pub const GRID: usize = 10;

/// Maps a ZMP on the stance sole (and a gait phase, and the ZMP's motion)
/// to a state index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateEncoder {
    /// Learned gait phases (1 for one-leg balance).
    pub phases: usize,
    /// Classes of the ZMP's motion since the last decision: 1 (the paper:
    /// the label alone) or [`ZmpMotion::COUNT`].
    pub motions: usize,
}

/// Which way the ZMP moved along the sole since the last decision, beyond
/// a dead band: what a label, which is only where the ZMP is, hides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZmpMotion {
    /// Less than the dead band either way, or the first decision of a phase.
    Still = 0,
    /// Toward the toe.
    TowardToe = 1,
    /// Toward the heel.
    TowardHeel = 2,
}

impl ZmpMotion {
    /// Number of classes.
    pub const COUNT: usize = 3;

    /// The classes each label splits into with a dead band of
    /// `dead_band_mm`: [`ZmpMotion::COUNT`], or 1 (none) at 0.
    pub fn classes(dead_band_mm: f64) -> usize {
        if dead_band_mm > 0.0 {
            ZmpMotion::COUNT
        } else {
            1
        }
    }

    /// The class of a move from `from` to `to`, `dead_band_m` the least
    /// that counts.
    pub fn between(from: &Zmp, to: &Zmp, dead_band_m: f64) -> ZmpMotion {
        let moved = to.forward - from.forward;
        if moved > dead_band_m {
            ZmpMotion::TowardToe
        } else if moved < -dead_band_m {
            ZmpMotion::TowardHeel
        } else {
            ZmpMotion::Still
        }
    }
}

impl StateEncoder {
    /// The paper's encoder: `phases` x 100 labels.
    pub fn labels(phases: usize) -> StateEncoder {
        StateEncoder { phases, motions: 1 }
    }

    /// Number of states: `phases x motions x 100` labels plus the fallen state.
    pub fn state_count(&self) -> usize {
        self.fallen() + 1
    }

    /// The terminal state of a fallen robot.
    pub fn fallen(&self) -> usize {
        self.phases * self.motions * GRID * GRID
    }

    /// The state of label (`row`, `column`) in `phase`, the ZMP moving as
    /// `motion` (class 0 without motion classes).
    pub fn state(&self, phase: usize, motion: usize, row: usize, column: usize) -> usize {
        ((phase * self.motions + motion) * GRID + row) * GRID + column
    }

    /// The states of `phase`, whatever the motion, with each one's label.
    pub fn states_of(&self, phase: usize) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (0..self.motions).flat_map(move |motion| {
            (0..GRID).flat_map(move |row| {
                (0..GRID).map(move |column| (self.state(phase, motion, row, column), row, column))
            })
        })
    }

    /// The label (row toward the toe, column toward the right) of a ZMP,
    /// clamped onto the sole.
    pub fn label(zmp: &Zmp) -> (usize, usize) {
        let cell = |value: f64, size: f64| {
            let unit = (value / size + 0.5).clamp(0.0, 1.0 - f64::EPSILON);
            (unit * GRID as f64) as usize
        };
        (
            cell(zmp.forward, FOOT_LENGTH_M),
            cell(zmp.right, FOOT_WIDTH_M),
        )
    }

    /// State index of a ZMP in a phase (`phase < phases`), not moving.
    pub fn encode(&self, phase: usize, zmp: &Zmp) -> usize {
        self.encode_moving(phase, ZmpMotion::Still, zmp)
    }

    /// State index of a ZMP in a phase, moving as `motion` (ignored
    /// without motion classes).
    pub fn encode_moving(&self, phase: usize, motion: ZmpMotion, zmp: &Zmp) -> usize {
        let (row, column) = Self::label(zmp);
        let motion = if self.motions > 1 { motion as usize } else { 0 };
        self.state(phase, motion, row, column)
    }
}

/// An ideal ZMP region on the sole: a rectangle of labels around an ideal point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IdealRegion {
    /// The ideal point (x0, y0) of eq. (4).
    pub center: Zmp,
    /// Half the region's length along the sole (m).
    pub half_length_m: f64,
    /// Half the region's width (m).
    pub half_width_m: f64,
}

impl IdealRegion {
    /// The centre of the sole: the central 4 x 4 labels.
    pub fn sole_center() -> IdealRegion {
        IdealRegion::centred(4)
    }

    /// The central `labels` x `labels` of the sole's 10 x 10 ZMP labels.
    pub fn centred(labels: usize) -> IdealRegion {
        // labels / 20 of the sole each way (4: exactly 0.2).
        let half = labels as f64 / 20.0;
        IdealRegion {
            center: Zmp::default(),
            half_length_m: half * FOOT_LENGTH_M,
            half_width_m: half * FOOT_WIDTH_M,
        }
    }

    /// The front end of the sole: a region of `labels` x `labels` labels
    /// centred halfway from the centre to the toe (the paper's "centre of
    /// the upper rectangular region of the sole").
    pub fn front(labels: usize) -> IdealRegion {
        IdealRegion {
            center: Zmp {
                forward: 0.25 * FOOT_LENGTH_M,
                right: 0.0,
            },
            ..IdealRegion::centred(labels)
        }
    }

    /// Whether a ZMP lies inside.
    pub fn contains(&self, zmp: &Zmp) -> bool {
        (zmp.forward - self.center.forward).abs() <= self.half_length_m
            && (zmp.right - self.center.right).abs() <= self.half_width_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bioloid::Zmp;

    #[test]
    fn labels_cover_the_sole_and_clamp_outside() {
        let encoder = StateEncoder::labels(4);
        assert_eq!(encoder.state_count(), 401);
        let toe_right = Zmp {
            forward: 0.05,
            right: 0.03,
        };
        assert_eq!(StateEncoder::label(&toe_right), (9, 9));
        let heel_left = Zmp {
            forward: -0.2,
            right: -0.03,
        };
        assert_eq!(StateEncoder::label(&heel_left), (0, 0));
        assert_eq!(encoder.encode(2, &Zmp::default()), 200 + 5 * GRID + 5);
        // With the ZMP's motion: each phase has 3 grids, still first.
        let moving = StateEncoder {
            phases: 4,
            motions: ZmpMotion::COUNT,
        };
        assert_eq!(moving.state_count(), 1201);
        let toward_heel = moving.encode_moving(2, ZmpMotion::TowardHeel, &Zmp::default());
        assert_eq!(toward_heel, (2 * 3 + 2) * 100 + 55);
        assert_eq!(moving.states_of(3).count(), 300);
        assert_eq!(moving.states_of(3).last(), Some((1199, 9, 9)));
        // The paper's encoder ignores the motion.
        assert_eq!(
            encoder.encode_moving(2, ZmpMotion::TowardToe, &Zmp::default()),
            255
        );
        let from = Zmp::default();
        let to = Zmp {
            forward: 0.003,
            right: 0.01,
        };
        assert_eq!(ZmpMotion::between(&from, &to, 0.002), ZmpMotion::TowardToe);
        assert_eq!(ZmpMotion::between(&to, &from, 0.002), ZmpMotion::TowardHeel);
        assert_eq!(ZmpMotion::between(&from, &to, 0.004), ZmpMotion::Still);
    }
}
