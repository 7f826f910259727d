//! What every subcommand shares: the model files embedded in the binary,
//! the scene options, the common argument checks and printing a result as
//! JSON or text. Nothing here depends on another subcommand's module.

use crate::embedded;
use anyhow::{bail, Result};
use bioloid::{RobotConfig, Terrain};
use sim::{ModelFiles, Robot};

/// The model files embedded in the binary.
pub fn model_files() -> ModelFiles {
    ModelFiles::new(
        embedded::MODEL_FILES
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string())),
    )
}

/// Options that choose the scene.
#[derive(clap::Args)]
pub struct SceneArgs {
    /// plain, seesaw, slope:DEG, or the path of an MJCF scene that includes bioloid.xml.
    #[arg(long, default_value = "plain")]
    pub terrain: String,
    /// Extra mass carried on the torso's back (kg); the paper's item is 0.2.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub payload_kg: f64,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    pub json: bool,
}

impl SceneArgs {
    /// The robot of `--terrain` and `--payload-kg`.
    pub fn robot(&self) -> Result<Robot> {
        self.robot_with(RobotConfig::default())
    }

    /// The robot of `--terrain` and `--payload-kg`, with `config`'s other settings.
    pub fn robot_with(&self, config: RobotConfig) -> Result<Robot> {
        if !(self.payload_kg >= 0.0 && self.payload_kg <= 2.0) {
            bail!(
                "--payload-kg {}: expected a mass in [0, 2] kg",
                self.payload_kg
            );
        }
        let terrain: Terrain = self.terrain.parse().map_err(anyhow::Error::msg)?;
        let config = RobotConfig {
            payload_kg: self.payload_kg,
            ..config
        };
        Ok(Robot::load(&model_files(), &terrain, config)?)
    }
}

/// The `--perturb NAME=VALUE` options of a command that builds a robot.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct PerturbArgs {
    /// The simulated robot unlike its model: `NAME=VALUE` pairs,
    /// comma-separated or repeated, NAME a `[robot.perturb]` field
    /// (mass_scale, link_mass_jitter, friction_scale, fsr_gain_jitter,
    /// fsr_offset_n, fsr_noise_n, servo_backlash_deg, sensor_latency_ms,
    /// tilt_deg, weight_scale, back_load_kg; docs/LAB.md).
    #[arg(long, value_delimiter = ',', value_name = "NAME=VALUE")]
    pub perturb: Vec<String>,
    /// Seed of the perturbation's random parts.
    #[arg(long, default_value_t = 0)]
    pub perturb_seed: u64,
}

impl PerturbArgs {
    /// `base` with the pairs set, in order, and the seed.
    ///
    /// # Errors
    /// A pair that is not `NAME=VALUE`, an unknown name or a value out of
    /// its range, named.
    pub fn apply(&self, base: bioloid::Perturbation) -> Result<bioloid::Perturbation> {
        let mut perturb = base;
        for pair in &self.perturb {
            let parsed = pair
                .split_once('=')
                .and_then(|(name, value)| Some((name.trim(), value.trim().parse::<f64>().ok()?)));
            let Some((name, value)) = parsed else {
                bail!("--perturb {pair}: expected NAME=VALUE, VALUE a number");
            };
            perturb
                .set(name, value)
                .map_err(|e| anyhow::anyhow!("--perturb {pair}: {e}"))?;
        }
        if !self.perturb.is_empty() {
            perturb.seed = self.perturb_seed;
        }
        Ok(perturb)
    }
}

/// Refuses an `--epsilon` outside [0, 1], naming the value.
///
/// # Errors
/// `epsilon` is not a probability.
pub fn check_epsilon(epsilon: f64) -> anyhow::Result<()> {
    if !(0.0..=1.0).contains(&epsilon) {
        anyhow::bail!("--epsilon {epsilon}: expected a probability in [0, 1]");
    }
    Ok(())
}

/// Prints a command's result: `value` as JSON, or `text()` for a person.
/// A closed pipe (`biped ... | head`) ends the output quietly.
pub fn print(json: bool, value: &serde_json::Value, text: impl FnOnce() -> String) {
    use std::io::Write;
    let out = if json {
        serde_json::to_string_pretty(value).unwrap_or_default()
    } else {
        text()
    };
    if let Err(error) = writeln!(std::io::stdout().lock(), "{out}") {
        if error.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: writing the output: {error}");
            std::process::exit(1);
        }
    }
}

/// Writes `text` to `path` atomically (a temporary file, then a rename),
/// naming the path on failure.
pub fn write_text(path: &std::path::Path, text: &str) -> Result<()> {
    use anyhow::Context;
    learner::qfile::write_atomic(path, text.as_bytes()).with_context(|| path.display().to_string())
}
