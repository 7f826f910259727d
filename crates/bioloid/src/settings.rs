//! The robot's settings (read by the simulation; the control interval and
//! the speeds are what the real robot's controller is asked for too), and
//! the error every setting out of its range gives.

/// A setting out of its range: the robot's, the gait's or the learner's.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct SettingError {
    /// The setting's name, as in the configuration file.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What is allowed.
    pub expected: String,
}

impl SettingError {
    /// `Ok` when `ok`, else the error for `field = value`.
    pub fn check(ok: bool, field: &'static str, value: f64, expected: &str) -> Result<(), Self> {
        if ok {
            Ok(())
        } else {
            Err(SettingError {
                field,
                value,
                expected: expected.into(),
            })
        }
    }
}

/// Settings of the robot (`[robot]` in a configuration file).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Time between two decisions of a controller (s). Long enough for the
    /// servos to reach an action's posture and for most of the sway to die
    /// before the ZMP is read, so that the ZMP label is (nearly) the state:
    /// at 0.1 s the reading is dominated by the motion's reaction and
    /// one-leg balance is not learned; at 0.2 s it is learned, but some
    /// seeds still fall often after 1000 episodes; 0.3 s (38 physics steps)
    /// learns reliably (measured in issue 3).
    pub control_interval_s: f64,
    /// Servo speed limit (rad/s): 59 rpm, the AX-12A's no-load speed. No
    /// commanded position moves faster.
    pub servo_max_speed_rad_s: f64,
    /// The moving speed the controller asks of the servos (rad/s, at most
    /// the limit), as the paper's controller sends a velocity with each
    /// position. The servos' damping already smooths each move, so the
    /// default is the limit.
    pub moving_speed_rad_s: f64,
    /// Samples in the median filter of each force sensor (the paper's 8).
    pub median_window: usize,
    /// Mass carried on the torso's back (kg): the paper's item is 0.2.
    pub payload_kg: f64,
    /// How the simulated robot differs from the model (`[robot.perturb]`;
    /// none unless given). The real robot ignores it.
    #[serde(skip_serializing_if = "Perturbation::is_nominal")]
    pub perturb: Perturbation,
    /// How the controller reaches the simulated robot (`[robot.channel]`;
    /// the simulation's own unless given). The real robot ignores it.
    #[serde(skip_serializing_if = "Channel::is_direct")]
    pub channel: Channel,
}

/// The controller's channel to the simulated robot: by default direct
/// (goals every physics step, a force sample every physics step); or as
/// the hardware path has it, goals at the servo bus's period (each
/// servo's speed spreading its move over the period) and force frames at
/// the foot sensor board's rate, each filtered by the same median
/// (`median_window`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Channel {
    /// Time between two servo goals of a scripted motion, and between two
    /// force readings while waiting (s); 0: every physics step. The
    /// hardware path's: 0.024.
    pub motion_step_s: f64,
    /// Force sensor frames per second; 0: one a physics step. The foot
    /// sensor board's: 100.
    pub sensor_rate_hz: f64,
}

impl Channel {
    /// The hardware path's channel (`biped train --backend hardware`,
    /// `biped emulate` at its defaults).
    pub const HARDWARE: Channel = Channel {
        motion_step_s: 0.024,
        sensor_rate_hz: 100.0,
    };

    /// True for the simulation's own channel.
    pub fn is_direct(&self) -> bool {
        *self == Channel::default()
    }

    /// Checks both settings.
    ///
    /// # Errors
    /// A setting out of its range.
    pub fn validate(&self) -> Result<(), SettingError> {
        SettingError::check(
            self.motion_step_s == 0.0 || (0.001..=0.1).contains(&self.motion_step_s),
            "channel.motion_step_s",
            self.motion_step_s,
            "0 (every physics step) or a period in [0.001, 0.1] s",
        )?;
        SettingError::check(
            self.sensor_rate_hz == 0.0 || (10.0..=1000.0).contains(&self.sensor_rate_hz),
            "channel.sensor_rate_hz",
            self.sensor_rate_hz,
            "0 (every physics step) or a rate in [10, 1000] Hz",
        )
    }
}

/// Ways a robot can differ from the model it was learned on: what a
/// robustness map varies and randomized training draws. Every field's
/// default is the model as it is; random parts (per-link masses, per-sensor
/// gains, sensor noise) are drawn from `seed`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Perturbation {
    /// Every body's mass and inertia times this.
    pub mass_scale: f64,
    /// Each body's mass and inertia also times its own draw, uniform in
    /// 1 +- this.
    pub link_mass_jitter: f64,
    /// Every geom's sliding friction times this.
    pub friction_scale: f64,
    /// Each force sensor's reading times its own draw, uniform in 1 +- this.
    pub fsr_gain_jitter: f64,
    /// Added to every force sensor's reading (N).
    pub fsr_offset_n: f64,
    /// Standard deviation of the Gaussian noise on each force sample (N).
    pub fsr_noise_n: f64,
    /// Play of each servo (degrees): a servo stops anywhere within this of
    /// its goal, on the side it came from.
    pub servo_backlash_deg: f64,
    /// Age of the force readings a controller gets (ms, rounded to physics
    /// steps).
    pub sensor_latency_ms: f64,
    /// The ground tilted about the lateral axis (degrees, uphill positive),
    /// as `Robot::set_ground_tilt_deg` does.
    pub tilt_deg: f64,
    /// Every robot body's weight times this, by a force at its centre of
    /// mass (its inertia the model's): a heavier or lighter robot that can
    /// change between episodes.
    pub weight_scale: f64,
    /// The weight of this mass on the torso's back (kg), by a force at the
    /// payload's place (no inertia): a payload that can change between
    /// episodes.
    pub back_load_kg: f64,
    /// Seed of the random parts.
    pub seed: u64,
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation {
            mass_scale: 1.0,
            link_mass_jitter: 0.0,
            friction_scale: 1.0,
            fsr_gain_jitter: 0.0,
            fsr_offset_n: 0.0,
            fsr_noise_n: 0.0,
            servo_backlash_deg: 0.0,
            sensor_latency_ms: 0.0,
            tilt_deg: 0.0,
            weight_scale: 1.0,
            back_load_kg: 0.0,
            seed: 0,
        }
    }
}

/// The fields of [`Perturbation`] that take a number, with the range each
/// takes: `(name, lowest, highest)`.
pub const PERTURBATIONS: [(&str, f64, f64); 11] = [
    ("mass_scale", 0.5, 2.0),
    ("link_mass_jitter", 0.0, 0.5),
    ("friction_scale", 0.1, 3.0),
    ("fsr_gain_jitter", 0.0, 0.5),
    ("fsr_offset_n", -5.0, 5.0),
    ("fsr_noise_n", 0.0, 5.0),
    ("servo_backlash_deg", 0.0, 5.0),
    ("sensor_latency_ms", 0.0, 100.0),
    ("tilt_deg", -5.0, 5.0),
    ("weight_scale", 0.5, 2.0),
    ("back_load_kg", 0.0, 2.0),
];

impl Perturbation {
    /// True when the robot is the model as it is (the seed aside).
    pub fn is_nominal(&self) -> bool {
        *self
            == Perturbation {
                seed: self.seed,
                ..Perturbation::default()
            }
    }

    /// The value of the field `name` of [`PERTURBATIONS`], or `None`.
    pub fn get(&self, name: &str) -> Option<f64> {
        let mut copy = *self;
        copy.slot(name).copied()
    }

    /// Sets the field `name` to `value`, checked against its range.
    ///
    /// # Errors
    /// An unknown name (the error lists the known ones), or a value out of
    /// the field's range.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), SettingError> {
        let Some(&(field, lo, hi)) = PERTURBATIONS.iter().find(|(n, ..)| *n == name) else {
            let known: Vec<&str> = PERTURBATIONS.iter().map(|(n, ..)| *n).collect();
            return Err(SettingError {
                field: "perturbation",
                value,
                expected: format!("one of {} (not `{name}`)", known.join(", ")),
            });
        };
        SettingError::check(
            (lo..=hi).contains(&value),
            field,
            value,
            &format!("a value in [{lo}, {hi}]"),
        )?;
        if let Some(slot) = self.slot(name) {
            *slot = value;
        }
        Ok(())
    }

    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "mass_scale" => &mut self.mass_scale,
            "link_mass_jitter" => &mut self.link_mass_jitter,
            "friction_scale" => &mut self.friction_scale,
            "fsr_gain_jitter" => &mut self.fsr_gain_jitter,
            "fsr_offset_n" => &mut self.fsr_offset_n,
            "fsr_noise_n" => &mut self.fsr_noise_n,
            "servo_backlash_deg" => &mut self.servo_backlash_deg,
            "sensor_latency_ms" => &mut self.sensor_latency_ms,
            "tilt_deg" => &mut self.tilt_deg,
            "weight_scale" => &mut self.weight_scale,
            "back_load_kg" => &mut self.back_load_kg,
            _ => return None,
        })
    }

    /// Checks every field against its range.
    ///
    /// # Errors
    /// The first field out of its range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let mut copy = *self;
        for (name, ..) in PERTURBATIONS {
            let value = self.get(name).unwrap_or_default();
            copy.set(name, value)?;
        }
        Ok(())
    }
}

/// The AX-12A's no-load speed, 59 rpm (rad/s).
const MAX_SPEED_RAD_S: f64 = 59.0 * std::f64::consts::TAU / 60.0;

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            control_interval_s: crate::DEFAULT_CONTROL_INTERVAL_S,
            servo_max_speed_rad_s: MAX_SPEED_RAD_S,
            moving_speed_rad_s: MAX_SPEED_RAD_S,
            median_window: 8,
            payload_kg: 0.0,
            perturb: Perturbation::default(),
            channel: Channel::default(),
        }
    }
}

impl RobotConfig {
    /// The weight of the robot with this payload, by the model's mass
    /// ([`crate::MASS_KG`]): what the real robot's controller takes it to
    /// weigh (N).
    pub fn nominal_weight_n(&self) -> f64 {
        (crate::MASS_KG + self.payload_kg) * crate::GRAVITY_M_S2
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// The first one out of its range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let check = SettingError::check;
        check(
            self.control_interval_s > 0.0 && self.control_interval_s <= 10.0,
            "control_interval_s",
            self.control_interval_s,
            "a time in (0, 10] s",
        )?;
        check(
            self.servo_max_speed_rad_s > 0.0 && self.servo_max_speed_rad_s.is_finite(),
            "servo_max_speed_rad_s",
            self.servo_max_speed_rad_s,
            "a positive speed",
        )?;
        check(
            self.moving_speed_rad_s > 0.0 && self.moving_speed_rad_s <= self.servo_max_speed_rad_s,
            "moving_speed_rad_s",
            self.moving_speed_rad_s,
            "a speed in (0, servo_max_speed_rad_s]",
        )?;
        check(
            self.median_window != 0 && self.median_window <= 1000,
            "median_window",
            self.median_window as f64,
            "1 to 1000 samples",
        )?;
        check(
            self.payload_kg >= 0.0 && self.payload_kg <= 2.0,
            "payload_kg",
            self.payload_kg,
            "a mass in [0, 2] kg",
        )?;
        self.perturb.validate()?;
        self.channel.validate()
    }
}
