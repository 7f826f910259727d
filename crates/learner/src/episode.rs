//! One episode: an action per control interval, learning as it goes, until
//! a fall, the step limit or the end of the course; and the metrics the paper's figures are read by.

pub use crate::record::{EpisodeRecord, Metrics, WalkRecord};
use crate::{epsilon_greedy, IdealRegion, QTable, Reward, Successor, Trace, FALL_REWARD};
use bioloid::Zmp;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// What the controller sees after each action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The state index (the encoder's fallen state after a fall).
    pub state: usize,
    /// The stance foot's ZMP, `None` after a fall.
    pub zmp: Option<Zmp>,
    /// The ideal region the reward is measured against.
    pub region: IdealRegion,
    /// The task's stage: which learned gait phase (always 0 in balance).
    pub stage: usize,
    /// Whether the free foot still carries weight, so that the robot does
    /// not yet stand on the stance foot alone and its ideal region counts
    /// as not reached, wherever the ZMP lies (walking; a balance that
    /// loads its free foot has fallen instead).
    pub free_foot_loaded: bool,
}

impl Observation {
    /// Whether the robot stands on the stance foot alone with its ZMP in
    /// the ideal region (never after a fall).
    pub fn in_region(&self) -> bool {
        !self.free_foot_loaded && self.zmp.is_some_and(|zmp| self.region.contains(&zmp))
    }

    /// The reward of having reached this: eq. (3) or (4) of the ZMP, or
    /// the fall reward. A ZMP inside the region while the free foot is
    /// loaded earns what any ZMP outside it does.
    pub fn reward(&self, reward: &Reward) -> f64 {
        match self.zmp {
            Some(zmp) if self.free_foot_loaded => reward.outside(&zmp, &self.region),
            zmp => reward.of(zmp.as_ref(), &self.region),
        }
    }
}

/// A task the agent acts in: a robot in a scenario.
pub trait Environment {
    /// Why the robot could not go on: the simulation's failure, or the
    /// real robot's safety stop, as its backend reports it.
    type Error: std::error::Error + Send + Sync + 'static;

    /// What the controller sees now.
    fn observe(&self) -> Observation;

    /// Applies one action and lets one control interval pass; what is
    /// seen then, in the task's present stage.
    ///
    /// # Errors
    /// The simulation (or the hardware) failed.
    fn act(&mut self, action: usize) -> Result<Observation, Self::Error>;

    /// After an action whose outcome was `reached`: moves the task on if
    /// that outcome ends its present stage (the gait's paradigm motion
    /// once a phase's ideal region is reached), and returns what the next
    /// decision sees. By default nothing moves on.
    ///
    /// # Errors
    /// As [`Environment::act`].
    fn advance(&mut self, reached: &Observation) -> Result<Observation, Self::Error> {
        Ok(*reached)
    }

    /// Whether the task's course is done, so the episode ends now without a
    /// fall (a walk past the scene's finish line). By default never.
    fn finished(&self) -> bool {
        false
    }

    /// The walking measures so far, for a walking task.
    fn walk_record(&self) -> Option<WalkRecord> {
        None
    }
}

/// How actions are chosen, and whether the table learns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// Epsilon-greedy with learning by eq. (1).
    Learn {
        /// Probability of a random action.
        epsilon: f64,
        /// Learning rate of eq. (1), by an entry's visits.
        step: crate::StepSize,
        /// Discount of eq. (1).
        gamma: f64,
        /// Whether the update of an action that ends a stage (reaches a
        /// gait phase's ideal region) looks on into the next stage's value;
        /// otherwise reaching the region is that stage's goal, worth its
        /// reward alone.
        chain_stages: bool,
        /// The share of random actions the looked-on value allows for
        /// ([`crate::QTable::state_value`]); 0 in the paper.
        risk: f64,
        /// Lambda of Watkins's Q(lambda): each update's difference also
        /// moves the entries acted on greedily before it within the
        /// stage, by `(gamma lambda)^k` k decisions back ([`Trace`]); 0,
        /// the paper's one-step eq. (1), for none.
        lambda: f64,
        /// A fall within this many decisions of a stage's start also
        /// updates, as a fall, the entry that ended the stage before
        /// ([`crate::config::TrainConfig::handoff_decisions`]); 0, the
        /// paper, for none.
        handoff_decisions: usize,
    },
    /// The table's best action, no learning.
    Greedy,
    /// Epsilon-greedy without learning: how a learned table fares under
    /// the random actions a training run takes.
    Explore {
        /// Probability of a random action.
        epsilon: f64,
    },
    /// A uniformly random action: the baseline.
    Random,
}

/// Runs one episode of at most `max_steps` actions from `env`'s present
/// state; `rng` draws the random actions. With `record_zmp` the record keeps
/// every ZMP the controller saw and the stage of every action.
///
/// # Errors
/// As [`Environment::act`].
pub fn run_episode<E: Environment + ?Sized>(
    env: &mut E,
    table: &mut QTable,
    policy: Policy,
    reward: &Reward,
    max_steps: usize,
    rng: &mut ChaCha8Rng,
    record_zmp: bool,
) -> Result<EpisodeRecord, E::Error> {
    let mut now = env.observe();
    let mut record = EpisodeRecord {
        start: 0,
        steps: 0,
        fell: false,
        total_reward: 0.0,
        steps_to_center: None,
        steps_in_center_after: 0,
        zmp: Vec::new(),
        stages: Vec::new(),
        walk: None,
    };
    if record_zmp {
        record.zmp.extend(now.zmp);
    }
    let mut trace = Trace::default();
    // The entry whose update ended the last stage, and the decisions
    // taken in the stage since.
    let mut handoff: Option<(usize, usize, usize)> = None;
    for step in 1..=max_steps {
        let own = table.own_choice(&now);
        let action = match policy {
            Policy::Learn { epsilon, .. } | Policy::Explore { epsilon } => {
                epsilon_greedy(table, rng, own, epsilon)
            }
            Policy::Greedy => own,
            Policy::Random => rng.random_range(0..table.values.ncols()),
        };
        if record_zmp {
            record.stages.push(now.stage);
        }
        let reached = env.act(action)?;
        if let (Policy::Learn { .. }, Some(effects), Some(from), Some(to)) =
            (policy, table.effects.as_mut(), now.zmp, reached.zmp)
        {
            if reached.stage == now.stage {
                effects.observe(now.stage, action, &from, &to);
            }
        }
        let next = match reached.zmp {
            Some(_) => env.advance(&reached)?,
            None => reached,
        };
        // A fall in the motion the action's outcome set off is the action's.
        let r = match next.zmp {
            Some(_) => reached.reward(reward),
            None => FALL_REWARD,
        };
        if let Policy::Learn {
            step,
            gamma,
            chain_stages,
            risk,
            lambda,
            handoff_decisions,
            ..
        } = policy
        {
            let state = next.state;
            let future = if next.zmp.is_none() {
                Successor::Terminal
            } else if chain_stages || next.stage == now.stage {
                Successor::Within { state, risk }
            } else {
                Successor::NextStage { state, risk }
            };
            if lambda > 0.0 && action != own {
                // Watkins: what follows an exploratory action says
                // nothing of the greedy actions before it.
                trace.clear();
            }
            let difference = table.update(now.state, action, r, future, &step, gamma);
            let onward = next.zmp.map(|_| (state, risk));
            table.learn_fall_risk(now.state, action, onward, &step, gamma);
            if lambda > 0.0 {
                table.credit(&trace, difference, &step);
                match future {
                    Successor::Within { .. } => trace.push(now.state, action, gamma * lambda),
                    _ => trace.clear(),
                }
            }
            if let Some((state, action, decisions)) = &mut handoff {
                *decisions += 1;
                if next.zmp.is_none() && *decisions <= handoff_decisions {
                    table.update(
                        *state,
                        *action,
                        FALL_REWARD,
                        Successor::Terminal,
                        &step,
                        gamma,
                    );
                }
            }
            if handoff_decisions > 0 && matches!(future, Successor::NextStage { .. }) {
                handoff = Some((now.state, action, 0));
            }
        }
        record.steps = step;
        record.total_reward += r;
        if next.zmp.is_none() {
            record.fell = true;
            break;
        }
        if record_zmp {
            record.zmp.extend(reached.zmp);
        }
        if reached.in_region() {
            match record.steps_to_center {
                None => record.steps_to_center = Some(step),
                Some(_) => record.steps_in_center_after += 1,
            }
        }
        now = next;
        if env.finished() {
            break;
        }
    }
    record.walk = env.walk_record();
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loaded_free_foot_keeps_a_centred_zmp_out_of_the_region() {
        let centred = Observation {
            state: 0,
            zmp: Some(Zmp::default()),
            region: IdealRegion::sole_center(),
            stage: 0,
            free_foot_loaded: false,
        };
        let continuous = Reward::Continuous { psi: 0.35 };
        assert!(centred.in_region());
        assert_eq!(centred.reward(&Reward::Discrete), 0.0);
        let leaning = Observation {
            free_foot_loaded: true,
            zmp: Some(Zmp {
                forward: 0.01,
                right: 0.0,
            }),
            ..centred
        };
        assert!(!leaning.in_region());
        assert_eq!(leaning.reward(&Reward::Discrete), -1.0);
        assert!((leaning.reward(&continuous) + 0.35).abs() < 1e-12);
        let fallen = Observation {
            zmp: None,
            ..centred
        };
        assert_eq!(fallen.reward(&continuous), FALL_REWARD);
    }
}
