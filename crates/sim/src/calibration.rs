//! How each of the 24 joint actions moves the ZMP of a one-leg stance in
//! the simulation (the paper's Figure 6); the action table itself is
//! `bioloid::actions`.

use crate::actions::{angles_for, apply, table, JointAction};
use crate::{Foot, Robot, RobotError, Zmp};
use serde::Serialize;

/// One action's measured effect (see [`calibrate`]).
#[derive(Clone, Debug, Serialize)]
pub struct MeasuredShift {
    /// The action.
    #[serde(flatten)]
    pub action: JointAction,
    /// How far the stance foot's ZMP moved (m).
    pub zmp_shift: Zmp,
}

impl MeasuredShift {
    /// Angle between the measured shift and the action's direction (degrees).
    pub fn direction_error_deg(&self) -> f64 {
        let (north, east) = self.action.direction.unit();
        let measured = self.zmp_shift.right.atan2(self.zmp_shift.forward);
        let wanted = east.atan2(north);
        let diff = (measured - wanted).to_degrees().rem_euclid(360.0);
        diff.min(360.0 - diff)
    }

    /// Length of the measured shift (m).
    pub fn distance(&self) -> f64 {
        self.zmp_shift.forward.hypot(self.zmp_shift.right)
    }
}

/// Seconds the robot rests in the one-leg stance before measuring, and
/// after each action before reading the ZMP: long enough for the sway to die.
pub const CALIBRATION_SETTLE_S: f64 = 1.5;

/// Measures each of the 24 actions from a settled one-leg stance on the
/// right foot: the ZMP shift once the robot has settled again. `robot` is
/// left as it was.
///
/// # Errors
/// The simulation fails, or the stance foot loses contact.
pub fn calibrate(robot: &Robot) -> Result<Vec<MeasuredShift>, RobotError> {
    let stance = Foot::Right;
    let base = crate::posture::one_leg_stance(stance);
    let mut ready = robot.clone();
    ready.reset_to(&base, Some(stance))?;
    ready.wait(CALIBRATION_SETTLE_S)?;
    let lost = |what: &str| {
        RobotError::from(bioloid::NotStanding(format!(
            "the stance foot lost contact during calibration ({what})"
        )))
    };
    let before = ready.zmp(stance).ok_or_else(|| lost("one-leg stance"))?;
    table()
        .iter()
        .map(|action| {
            let mut trial = ready.clone();
            trial.set_goal(&apply(&base, &angles_for(action, stance)));
            trial.wait(CALIBRATION_SETTLE_S)?;
            let after = trial
                .zmp(stance)
                .ok_or_else(|| lost(&format!("action {:?}{}", action.direction, action.level)))?;
            Ok(MeasuredShift {
                action: *action,
                zmp_shift: Zmp {
                    forward: after.forward - before.forward,
                    right: after.right - before.right,
                },
            })
        })
        .collect()
}
