//! The rewards: the discrete eq. (3) and the continuous eq. (4), and the
//! fall's.

use crate::IdealRegion;
use bioloid::Zmp;

/// The rewards of eq. (3) and eq. (4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Eq. (3): 0 in the ideal region, -1 elsewhere.
    Discrete,
    /// Eq. (4): 0 in the ideal region, `-psi x distance (cm)` to the ideal point elsewhere.
    Continuous {
        /// The paper's 0.35 per centimetre.
        psi: f64,
    },
}

/// Reward for falling, in both rewards.
pub const FALL_REWARD: f64 = -10.0;

impl Reward {
    /// The reward of reaching `next` (`None`: fallen).
    pub fn of(&self, next: Option<&Zmp>, region: &IdealRegion) -> f64 {
        match next {
            None => FALL_REWARD,
            Some(zmp) if region.contains(zmp) => 0.0,
            Some(zmp) => self.outside(zmp, region),
        }
    }

    /// The reward of a ZMP that has not reached `region`.
    pub fn outside(&self, zmp: &Zmp, region: &IdealRegion) -> f64 {
        match self {
            Reward::Discrete => -1.0,
            Reward::Continuous { psi } => -psi * zmp.distance(&region.center) * 100.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rewards_follow_eq_3_and_eq_4() {
        let region = IdealRegion::sole_center();
        let edge = Zmp {
            forward: 0.04,
            right: 0.0,
        };
        assert_eq!(Reward::Discrete.of(Some(&edge), &region), -1.0);
        assert_eq!(Reward::Discrete.of(Some(&Zmp::default()), &region), 0.0);
        let continuous = Reward::Continuous { psi: 0.35 };
        assert!((continuous.of(Some(&edge), &region) + 1.4).abs() < 1e-12);
        assert_eq!(continuous.of(None, &region), FALL_REWARD);
    }
}
