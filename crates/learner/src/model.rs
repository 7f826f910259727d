//! What each action does to the ZMP, learned from the robot's own
//! readings, and the fresh values it gives a table.
//!
//! A ZMP label does not decide an action's outcome, but an action's shift
//! of the ZMP is much the same from every label of a stage: one visit
//! anywhere tells what it does everywhere. [`ActionEffects`] keeps, per
//! stage and action, the mean shift seen from one decision to the next
//! (the foot sensors' ZMP only: nothing of the simulation's ground
//! truth, so it learns on the real robot too). [`value_fresh_entries`]
//! then values every entry not yet updated by its predicted one-step
//! outcome: the reward of the label's centre moved by the action's mean
//! shift, plus gamma times the fresh value. The greedy choice in a label
//! never met is then the action predicted to bring the ZMP nearest the
//! ideal point, as the centring table's is, and learning corrects it
//! where the prediction is wrong.

use crate::{IdealRegion, QTable, Reward, StateEncoder, GRID};
use bioloid::{Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};
use serde::{Deserialize, Serialize};

/// Per stage and action: how often its shift was seen, and the sums of
/// the shifts toward the toe and toward the right (m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionEffects {
    /// `sums[stage][action] = [count, forward, right]`.
    pub sums: Vec<Vec<[f64; 3]>>,
}

impl ActionEffects {
    /// No shift seen yet.
    pub fn new(stages: usize, actions: usize) -> ActionEffects {
        ActionEffects {
            sums: vec![vec![[0.0; 3]; actions]; stages],
        }
    }

    /// Counts one decision of `stage`: `action` moved the ZMP `from` `to`.
    pub fn observe(&mut self, stage: usize, action: usize, from: &Zmp, to: &Zmp) {
        if let Some(sum) = self.sums.get_mut(stage).and_then(|s| s.get_mut(action)) {
            sum[0] += 1.0;
            sum[1] += to.forward - from.forward;
            sum[2] += to.right - from.right;
        }
    }

    /// The mean shift of `action` in `stage`, `None` before it was seen.
    pub fn mean(&self, stage: usize, action: usize) -> Option<Zmp> {
        let [count, forward, right] = *self.sums.get(stage)?.get(action)?;
        (count > 0.0).then(|| Zmp {
            forward: forward / count,
            right: right / count,
        })
    }
}

/// The centre of label `(row, column)` on the sole.
pub fn label_centre(row: usize, column: usize) -> Zmp {
    let at = |index: usize, size: f64| ((index as f64 + 0.5) / GRID as f64 - 0.5) * size;
    Zmp {
        forward: at(row, FOOT_LENGTH_M),
        right: at(column, FOOT_WIDTH_M),
    }
}

/// Values every entry of `table` that no update has touched by `effects`'
/// prediction (see the module documentation): `regions[k]` is stage k's
/// ideal region; an action not yet seen keeps `fresh`.
pub fn value_fresh_entries(
    table: &mut QTable,
    encoder: &StateEncoder,
    effects: &ActionEffects,
    regions: &[IdealRegion],
    reward: &Reward,
    gamma: f64,
    fresh: f64,
) {
    let actions = table.values.ncols();
    for (stage, region) in regions.iter().enumerate() {
        for (state, row, column) in encoder.states_of(stage) {
            let centre = label_centre(row, column);
            for action in 0..actions {
                if table.visits[[state, action]] > 0 {
                    continue;
                }
                table.values[[state, action]] = match effects.mean(stage, action) {
                    Some(shift) => {
                        let next = Zmp {
                            forward: centre.forward + shift.forward,
                            right: centre.right + shift.right,
                        };
                        reward.of(Some(&next), region) + gamma * fresh
                    }
                    None => fresh,
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fresh_label_prefers_the_action_seen_to_move_toward_the_ideal_point() {
        let mut effects = ActionEffects::new(1, 3);
        let origin = Zmp::default();
        // Action 0 moves the ZMP 10 mm toward the toe, action 1 10 mm
        // toward the heel (seen twice, 8 and 12 mm); action 2 never seen.
        effects.observe(
            0,
            0,
            &origin,
            &Zmp {
                forward: 0.01,
                right: 0.0,
            },
        );
        effects.observe(
            0,
            1,
            &origin,
            &Zmp {
                forward: -0.008,
                right: 0.0,
            },
        );
        effects.observe(
            0,
            1,
            &origin,
            &Zmp {
                forward: -0.012,
                right: 0.0,
            },
        );
        assert!((effects.mean(0, 1).unwrap().forward + 0.01).abs() < 1e-15);
        assert_eq!(effects.mean(0, 2), None);
        let mut table = QTable::filled(101, 3, -2.0);
        // One entry already learned keeps its value.
        table.values[[0, 0]] = -7.0;
        table.visits[[0, 0]] = 1;
        let reward = Reward::Continuous { psi: 0.35 };
        let region = IdealRegion::centred(2);
        let encoder = StateEncoder::labels(1);
        value_fresh_entries(
            &mut table,
            &encoder,
            &effects,
            &[region],
            &reward,
            0.9,
            -2.0,
        );
        // Label row 2 (25 mm toward the heel): toward the toe is better.
        let heel = 2 * GRID + 5;
        assert!(table.values[[heel, 0]] > table.values[[heel, 1]]);
        // Row 8, toward the toe: toward the heel.
        let toe = 8 * GRID + 5;
        assert!(table.values[[toe, 1]] > table.values[[toe, 0]]);
        // Row 6 (5 mm toward the toe): the shift toward the heel lands in
        // the region, worth gamma times the fresh value only, more than
        // the unseen action's fresh value: the model's choice.
        assert_eq!(table.greedy(6 * GRID + 5), 1);
        // 35 mm toward the toe less 10, 3 mm to the right: eq. (4) there,
        // plus gamma times the fresh -2.
        let distance_cm = 2.5f64.hypot(0.3);
        assert!((table.values[[toe, 1]] - (-0.35 * distance_cm - 1.8)).abs() < 1e-9);
        assert_eq!(table.values[[toe, 2]], -2.0);
        assert_eq!(table.values[[0, 0]], -7.0);
        // The fallen state is no stage's.
        assert_eq!(table.values[[100, 0]], -2.0);
    }
}
