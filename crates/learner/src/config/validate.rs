//! Every parameter's range, checked before a run starts.

use super::{Scenario, TrainConfig};
use bioloid::Terrain;
use std::fmt;

/// The largest `randomize.tilt_deg`: the walk's gait is meant for floors
/// within a few degrees of level.
const MAX_RANDOM_TILT_DEG: f64 = 5.0;

/// A parameter out of its range.
#[derive(Debug, thiserror::Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct ConfigError {
    /// The parameter (a `[table]`'s key as `table.key`).
    pub field: String,
    /// Its value.
    pub value: String,
    /// What is allowed.
    pub expected: String,
}

impl ConfigError {
    /// The robot's or the gait's refusal of a setting, its field named as
    /// the configuration names it (`prefix`, `gait.` say, then the field).
    fn of_setting(prefix: &str, error: bioloid::SettingError) -> ConfigError {
        ConfigError {
            field: format!("{prefix}{}", error.field),
            value: error.value.to_string(),
            expected: error.expected,
        }
    }
}

impl TrainConfig {
    /// Checks every parameter.
    ///
    /// # Errors
    /// The first bad one, named.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(
            ok: bool,
            field: &'static str,
            value: impl fmt::Display,
            expected: &str,
        ) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError {
                    field: field.into(),
                    value: value.to_string(),
                    expected: expected.into(),
                })
            }
        }
        check(
            self.alpha > 0.0 && self.alpha <= 1.0,
            "alpha",
            self.alpha,
            "a learning rate in (0, 1]",
        )?;
        check(
            self.alpha_power > 0.0 && self.alpha_power <= 2.0,
            "alpha_power",
            self.alpha_power,
            "a decay exponent in (0, 2]",
        )?;
        check(
            self.alpha_min >= 0.0 && self.alpha_min <= self.alpha,
            "alpha_min",
            self.alpha_min,
            "a least learning rate in [0, alpha]",
        )?;
        check(
            (0.0..=1.0).contains(&self.epsilon_min),
            "epsilon_min",
            self.epsilon_min,
            "a probability in [0, 1]",
        )?;
        check(
            (0.0..=1.0).contains(&self.risk),
            "risk",
            self.risk,
            "a share of random actions in [0, 1]",
        )?;
        check(
            (0.0..=1.0).contains(&self.explore_on_falls),
            "explore_on_falls",
            self.explore_on_falls,
            "an epsilon per share of falls in [0, 1]",
        )?;
        check(
            (0.0..1.0).contains(&self.trace_lambda),
            "trace_lambda",
            self.trace_lambda,
            "a trace decay in [0, 1)",
        )?;
        check(
            self.zmp_motion_mm >= 0.0
                && self.zmp_motion_mm.is_finite()
                && (self.zmp_motion_mm == 0.0 || self.scenario == Scenario::Walk),
            "zmp_motion_mm",
            self.zmp_motion_mm,
            "a dead band in mm, at least 0, and 0 for balance",
        )?;
        for (field, mm) in [
            ("decide_when_still_mm", self.decide_when_still_mm),
            ("rest_when_still_mm", self.rest_when_still_mm),
        ] {
            check(
                mm >= 0.0 && mm.is_finite() && (mm == 0.0 || self.scenario == Scenario::Walk),
                field,
                mm,
                "a ZMP move in mm, at least 0, and 0 for balance",
            )?;
        }
        check(
            self.still_window_s > 0.0 && self.still_window_s <= 1.0,
            "still_window_s",
            self.still_window_s,
            "a time in (0, 1] s",
        )?;
        check(
            !self.first_step_stage || self.scenario == Scenario::Walk,
            "first_step_stage",
            self.first_step_stage,
            "false for balance, which has no steps",
        )?;
        check(
            self.retry_after == 0 || self.scenario == Scenario::Walk,
            "retry_after",
            self.retry_after,
            "0 for balance, which has no phases",
        )?;
        check(
            self.handoff_decisions == 0 || (self.scenario == Scenario::Walk && !self.chain_phases),
            "handoff_decisions",
            self.handoff_decisions,
            "0 for balance and with chain_phases, where a phase's end looks on to the next one's value",
        )?;
        check(
            !self.chain_fall_risk || (self.scenario == Scenario::Walk && !self.chain_phases),
            "chain_fall_risk",
            self.chain_fall_risk,
            "false for balance and with chain_phases, where a phase's end looks on to the next one's value",
        )?;
        check(
            self.gamma >= 0.0 && self.gamma < 1.0,
            "gamma",
            self.gamma,
            "a discount in [0, 1)",
        )?;
        check(
            self.psi_per_cm > 0.0 && self.psi_per_cm.is_finite(),
            "psi_per_cm",
            self.psi_per_cm,
            "a positive penalty per cm",
        )?;
        check(
            self.initial_q.is_finite(),
            "initial_q",
            self.initial_q,
            "a finite value",
        )?;
        check(self.episodes > 0, "episodes", self.episodes, "at least 1")?;
        check(
            (1..=100_000).contains(&self.max_steps),
            "max_steps",
            self.max_steps,
            "1 to 100000 actions",
        )?;
        check(
            (0.0..=1.0).contains(&self.epsilon),
            "epsilon",
            self.epsilon,
            "a probability in [0, 1]",
        )?;
        check(
            self.temperature > 0.0 && self.temperature.is_finite(),
            "temperature",
            self.temperature,
            "a positive number of episodes",
        )?;
        check(
            (1..=10_000).contains(&self.seeds),
            "seeds",
            self.seeds,
            "1 to 10000 runs",
        )?;
        check(
            self.first_seed.checked_add(self.seeds as u64).is_some(),
            "first_seed",
            self.first_seed,
            "a seed that leaves room for every run",
        )?;
        check(
            self.checkpoint_every > 0,
            "checkpoint_every",
            self.checkpoint_every,
            "at least 1 episode",
        )?;
        self.gait
            .validate()
            .map_err(|error| ConfigError::of_setting("gait.", error))?;
        let [l1, l2, l3] = self.grain.level_scale;
        check(
            l1 > 0.0 && l1 < l2 && l2 < l3 && l3 <= 4.0,
            "grain.level_scale",
            format!("{:?}", self.grain.level_scale),
            "three multiples of the actions' angles, growing with the level, in (0, 4]",
        )?;
        check(
            (1..=10).contains(&self.grain.region_labels),
            "grain.region_labels",
            self.grain.region_labels,
            "a region side of 1 to 10 labels",
        )?;
        check(
            (0.0..=MAX_RANDOM_TILT_DEG).contains(&self.randomize.tilt_deg),
            "randomize.tilt_deg",
            self.randomize.tilt_deg,
            &format!("a tilt of 0 to {MAX_RANDOM_TILT_DEG} degrees"),
        )?;
        let r = &self.randomize;
        for (field, value) in [
            ("randomize.fsr_gain_jitter", r.fsr_gain_jitter),
            ("randomize.fsr_offset_n", r.fsr_offset_n),
            ("randomize.fsr_noise_n", r.fsr_noise_n),
            ("randomize.servo_backlash_deg", r.servo_backlash_deg),
            ("randomize.sensor_latency_ms", r.sensor_latency_ms),
            ("randomize.weight_jitter", r.weight_jitter),
            ("randomize.back_load_kg", r.back_load_kg),
            ("randomize.friction_jitter", r.friction_jitter),
            ("randomize.mass_jitter", r.mass_jitter),
            ("randomize.link_mass_jitter", r.link_mass_jitter),
        ] {
            check(value >= 0.0, field, value, "a range of 0 or more")?;
        }
        check(
            (0.0..=1.0).contains(&r.hardware_channel),
            "randomize.hardware_channel",
            r.hardware_channel,
            "a share of the episodes, from 0 to 1",
        )?;
        for world in r.extremes(&self.robot.perturb) {
            if let Err(e) = world.validate() {
                let drawn = match e.field {
                    "tilt_deg" => r.tilt_deg,
                    "fsr_gain_jitter" => r.fsr_gain_jitter,
                    "fsr_offset_n" => r.fsr_offset_n,
                    "fsr_noise_n" => r.fsr_noise_n,
                    "servo_backlash_deg" => r.servo_backlash_deg,
                    "weight_scale" => r.weight_jitter,
                    "back_load_kg" => r.back_load_kg,
                    "friction_scale" => r.friction_jitter,
                    "mass_scale" => r.mass_jitter,
                    "link_mass_jitter" => r.link_mass_jitter,
                    _ => r.sensor_latency_ms,
                };
                return Err(ConfigError {
                    field: format!("randomize.{}", e.field),
                    value: drawn.to_string(),
                    expected: format!(
                        "a range whose draws, with [robot.perturb], are each {} (one reaches {})",
                        e.expected, e.value
                    ),
                });
            }
        }
        if self.terrain.parse::<Terrain>().is_err() {
            return Err(ConfigError {
                field: "terrain".into(),
                value: self.terrain.clone(),
                expected: Terrain::EXPECTED.into(),
            });
        }
        self.robot
            .validate()
            .map_err(|error| ConfigError::of_setting("", error))
    }
}
