//! The named learners: each a TOML file of learning parameters embedded in
//! the binary (`crates/learner/presets/`), per scenario and reward, laid
//! over the scenario's design defaults by [`TrainConfig::defaults_for`].
//!
//! A file has a table per scenario (`[balance]`, `[walk]`), and within it
//! a table per reward (`[walk.discrete]`) for what differs by reward, and
//! a `[walk.randomize]` table for the draws a learner trains under. Only
//! the keys of [`LEARNER_KEYS`] and `episodes` may appear.

use crate::config::{ConfigError, RewardKind, Scenario, TrainConfig};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The parameters that make a learner: a configuration whose values of
/// these differ from its named preset's is a `custom` learner.
pub const LEARNER_KEYS: [&str; 22] = [
    "alpha",
    "step_size",
    "alpha_power",
    "alpha_min",
    "model_prior",
    "gamma",
    "exploration",
    "epsilon",
    "temperature",
    "transfer_exploration",
    "epsilon_min",
    "explore_on_falls",
    "risk",
    "trace_lambda",
    "shield_visits",
    "zmp_motion_mm",
    "first_step_stage",
    "retry_after",
    "handoff_decisions",
    "chain_fall_risk",
    "initial_q",
    "randomize",
];

/// The one table of a preset's scenario section that is a learning
/// parameter rather than a reward's table: what the learner draws anew
/// in each episode (`[randomize]`).
const RANDOMIZE: &str = "randomize";

/// Which learner a run uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Learner {
    /// The paper's, exactly (`presets/paper.toml`): a constant alpha of
    /// 0.9, eq. (5) with T = 500 or a constant 0.05.
    #[default]
    Paper,
    /// This project's default (`presets/default.toml`): for walking, a
    /// learning rate that averages an entry's outcomes, a quicker
    /// exploration and an eligibility trace; for balance, the paper's.
    Default,
    /// A named preset with some of its learning parameters changed (by a
    /// `--config` file or a flag); never chosen by name.
    Custom,
}

impl Learner {
    /// The learners a user can choose by name.
    pub const NAMED: [Learner; 2] = [Learner::Paper, Learner::Default];

    /// The preset's file.
    fn text(self) -> Option<&'static str> {
        match self {
            Learner::Paper => Some(include_str!("../presets/paper.toml")),
            Learner::Default => Some(include_str!("../presets/default.toml")),
            Learner::Custom => None,
        }
    }

    /// The preset's parameters for a scenario and reward: its scenario
    /// table, then that table's reward table over it (the default's
    /// scenario tables first lay the paper's under them).
    ///
    /// # Panics
    /// Never for the embedded presets (a test parses every one).
    pub fn parameters(self, scenario: Scenario, reward: RewardKind) -> toml::Table {
        let mut out = match self {
            Learner::Default => Learner::Paper.parameters(scenario, reward),
            _ => toml::Table::new(),
        };
        let Some(text) = self.text() else {
            return out;
        };
        let file: toml::Table = text.parse().expect("an embedded preset parses");
        let Some(toml::Value::Table(section)) = file.get(&scenario.to_string()) else {
            return out;
        };
        for (key, value) in section {
            if !value.is_table() || key == RANDOMIZE {
                out.insert(key.clone(), value.clone());
            }
        }
        if let Some(toml::Value::Table(by_reward)) = section.get(&reward.to_string()) {
            out.extend(by_reward.clone());
        }
        out
    }

    /// The learning parameters of `config` ([`LEARNER_KEYS`]).
    fn of(config: &TrainConfig) -> toml::Table {
        let all = toml::Table::try_from(config).expect("a configuration serialises");
        all.into_iter()
            .filter(|(key, _)| LEARNER_KEYS.contains(&key.as_str()))
            .collect()
    }

    /// The name today's presets give a configuration that a file names
    /// `stated` (a run's `config.toml` of any version): `custom` is the
    /// default's preset with changes.
    pub fn renaming(stated: Learner, config: &TrainConfig) -> Learner {
        let chosen = match stated {
            Learner::Custom => Learner::Default,
            named => named,
        };
        Learner::naming(chosen, config)
    }

    /// `chosen` when `config`'s learning parameters are that preset's for
    /// its scenario and reward, else [`Learner::Custom`].
    pub fn naming(chosen: Learner, config: &TrainConfig) -> Learner {
        let preset = TrainConfig::defaults_for(config.scenario, config.reward, chosen);
        if Learner::of(&preset) == Learner::of(config) {
            chosen
        } else {
            Learner::Custom
        }
    }
}

impl FromStr for Learner {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Learner::NAMED
            .into_iter()
            .find(|l| l.to_string() == s)
            .ok_or_else(|| ConfigError {
                field: "learner".into(),
                value: s.into(),
                expected: "one of paper, default".into(),
            })
    }
}

impl fmt::Display for Learner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Learner::Paper => "paper",
            Learner::Default => "default",
            Learner::Custom => "custom",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Exploration;

    #[test]
    fn every_preset_sets_only_learning_parameters_and_episodes() {
        for learner in Learner::NAMED {
            let file: toml::Table = learner.text().unwrap().parse().unwrap();
            for (scenario, section) in &file {
                assert!(
                    ["balance", "walk"].contains(&scenario.as_str()),
                    "{learner}: [{scenario}]"
                );
                for (key, value) in section.as_table().unwrap() {
                    let keys = match value.as_table() {
                        Some(_) if key == RANDOMIZE => vec![key.clone()],
                        Some(by_reward) => {
                            assert!(["discrete", "continuous"].contains(&key.as_str()));
                            by_reward.keys().cloned().collect()
                        }
                        None => vec![key.clone()],
                    };
                    for key in keys {
                        assert!(
                            LEARNER_KEYS.contains(&key.as_str()) || key == "episodes",
                            "{learner}: [{scenario}] {key} is not a learning parameter"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_paper_preset_is_the_papers_learner() {
        for reward in [RewardKind::Continuous, RewardKind::Discrete] {
            let walk = TrainConfig::defaults_for(Scenario::Walk, reward, Learner::Paper);
            assert_eq!((walk.alpha, walk.gamma, walk.episodes), (0.9, 0.9, 3000));
            assert_eq!(walk.step(), crate::StepSize::Constant { alpha: 0.9 });
            assert_eq!((walk.epsilon_min, walk.risk), (0.0, 0.0));
            assert_eq!(walk.encoder().state_count(), 4 * 100 + 1);
            assert_eq!(walk.learner, Learner::Paper);
            let expected = match reward {
                RewardKind::Continuous => Exploration::Logistic { temperature: 500.0 },
                RewardKind::Discrete => Exploration::Constant { epsilon: 0.05 },
            };
            assert_eq!(walk.schedule(), expected);
            assert_eq!(Learner::naming(Learner::Paper, &walk), Learner::Paper);
            let changed = TrainConfig { alpha: 0.3, ..walk };
            assert_eq!(Learner::naming(Learner::Paper, &changed), Learner::Custom);
        }
        // Balance's default learner is the paper's.
        let paper =
            TrainConfig::defaults_for(Scenario::Balance, RewardKind::Continuous, Learner::Paper);
        let default =
            TrainConfig::defaults_for(Scenario::Balance, RewardKind::Continuous, Learner::Default);
        assert_eq!(Learner::of(&paper), Learner::of(&default));
        assert_eq!("gradient".parse::<Learner>().unwrap_err().field, "learner");
    }
}
