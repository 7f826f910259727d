//! A hand-made table, the reference a design is judged by before anything
//! is learned: from every ZMP label it takes the action whose direction
//! points most nearly at the stage's ideal point, the larger the farther
//! the label lies from it. It is what a learner could at best find for a
//! policy that reacts to the ZMP alone, so its single-action tolerance
//! (`biped probe`) and its walk measure what the design allows.

use crate::model::label_centre;
use crate::task::Task;
use crate::{IdealRegion, QTable, GRID};
use bioloid::actions::{Direction, ACTION_COUNT};
use bioloid::{Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};

/// Distances from the ideal point, in labels, beyond which the centring
/// table takes a level-2 and a level-3 action.
pub const LEVEL_LABELS: [f64; 2] = [1.5, 3.0];

/// The action index the centring table takes at `zmp` toward `region`'s
/// ideal point: the direction nearest to it in label units (the sole's
/// length and width each 10 labels), the level by the distance.
pub fn centring_action(zmp: &Zmp, region: &IdealRegion) -> usize {
    let labels = |metres: f64, size: f64| metres / size * GRID as f64;
    let toward_toe = labels(region.center.forward - zmp.forward, FOOT_LENGTH_M);
    let toward_right = labels(region.center.right - zmp.right, FOOT_WIDTH_M);
    let score = |d: &Direction| {
        let (north, east) = d.unit();
        north * toward_toe + east * toward_right
    };
    let direction = Direction::ALL
        .iter()
        .max_by(|a, b| score(a).total_cmp(&score(b)))
        .expect("eight directions");
    let distance = toward_toe.hypot(toward_right);
    let level = LEVEL_LABELS.iter().filter(|&&l| distance > l).count();
    level * Direction::ALL.len() + *direction as usize
}

/// The centring table of `task`: in each stage, every label's
/// [`centring_action`] valued 1 and every other action 0.
pub fn centring_table<S>(task: &Task<S>) -> QTable {
    let encoder = task.encoder();
    let mut table = QTable::zeros(encoder.state_count(), ACTION_COUNT);
    for (stage, region) in task.ideal_regions().iter().enumerate() {
        for (state, row, column) in encoder.states_of(stage) {
            table.values[[state, centring_action(&label_centre(row, column), region)]] = 1.0;
        }
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centring_action_points_at_the_ideal_point_and_grows_with_distance() {
        let centre = IdealRegion::sole_center();
        let at = |forward: f64, right: f64| centring_action(&Zmp { forward, right }, &centre);
        // West of the centre by 1 label (6 mm): east, level 1.
        assert_eq!(at(0.0, -0.006), Direction::E as usize);
        // 2 labels toward the toe: south, level 2.
        assert_eq!(at(0.02, 0.0), 8 + Direction::S as usize);
        // Far toward the heel and the left: north-east, level 3.
        assert_eq!(at(-0.04, -0.024), 16 + Direction::NE as usize);
    }
}
