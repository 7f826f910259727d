//! `biped train`'s flags and their layering over `--config` and the
//! defaults.

use anyhow::{bail, Context, Result};
use learner::config::{Learner, RewardKind, Scenario, TrainConfig};
use learner::qfile::QFile;
use std::path::PathBuf;

/// Options of `biped train`: flags override `--config`, which overrides the defaults.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct TrainArgs {
    /// Output directory (created; refused if it holds another run unless --resume).
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Continue the run in --out from its checkpoints: with no learning
    /// parameter, with the run's own (its config.toml).
    #[arg(long)]
    pub(super) resume: bool,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// Learn only this seed of the run (one of --first-seed ..
    /// --first-seed + --seeds - 1) and save its table; the summary and
    /// figures are written by a `--resume` once every seed is done. Lets
    /// the seeds of one run be learned by separate processes or jobs.
    #[arg(long)]
    pub(super) only_seed: Option<u64>,
    /// The learning parameters.
    #[command(flatten)]
    pub(super) params: ParamArgs,
    /// Where to learn: the simulation, or the real robot (or `biped
    /// emulate`) through --servo-port and --sensor-port, one seed, one
    /// episode after another (see docs/HARDWARE.md).
    #[arg(long, value_enum, default_value_t = BackendArg::Sim)]
    pub(super) backend: BackendArg,
    #[command(flatten)]
    pub(super) link: crate::hardware_cli::LinkArgs,
}

impl TrainArgs {
    /// A training in simulation in `out` with `params`, resumed if it is
    /// there, on `threads` (default: every core): what `reproduce`,
    /// `study` and `lab compare` run.
    pub(crate) fn resuming(out: PathBuf, params: ParamArgs, threads: Option<usize>) -> TrainArgs {
        TrainArgs {
            out,
            resume: true,
            threads,
            only_seed: None,
            params,
            backend: BackendArg::Sim,
            link: crate::hardware_cli::LinkArgs::default(),
        }
    }

    /// The run's configuration (see [`ParamArgs::resolve`]), and `--only-seed` checked against it.
    pub(super) fn resolve(&self) -> Result<TrainConfig> {
        let config = self.params.resolve()?;
        if let Some(seed) = self.only_seed {
            if !config.seed_list().any(|s| s == seed) {
                bail!(
                    "--only-seed {seed}: not a seed of the run (seeds {} to {})",
                    config.first_seed,
                    config.first_seed + config.seeds as u64 - 1
                );
            }
        }
        Ok(config)
    }
}

/// The learning parameters of `biped train` (and of every run of `biped
/// study`): flags override `--config`, which overrides the defaults.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct ParamArgs {
    /// TOML file with any parameters of config.toml (see README).
    #[arg(long)]
    pub(crate) config: Option<PathBuf>,
    /// Task: balance (one leg) or walk (the gait).
    #[arg(long)]
    pub(crate) scenario: Option<String>,
    /// Reward: discrete (eq. 3) or continuous (eq. 4).
    #[arg(long)]
    pub(crate) reward: Option<String>,
    /// Episodes per seed.
    #[arg(long)]
    pub(crate) episodes: Option<usize>,
    /// Actions per episode at most.
    #[arg(long)]
    pub(crate) max_steps: Option<usize>,
    /// Independent runs.
    #[arg(long)]
    pub(crate) seeds: Option<usize>,
    /// First seed.
    #[arg(long)]
    pub(crate) first_seed: Option<u64>,
    /// The learner: `default` (this project's: for walking a learning
    /// rate that averages each entry's outcomes and a quicker exploration)
    /// or `paper` (the paper's, exactly). Its parameters lie under
    /// --config's and the flags'; any changed makes it `custom`.
    #[arg(long)]
    pub(crate) learner: Option<String>,
    /// Eq. (1)'s rate: constant (alpha on every update, the paper) or
    /// visits (alpha / n^alpha_power on an entry's n-th update, at least alpha_min).
    #[arg(long)]
    pub(crate) step_size: Option<String>,
    /// Where eq. (5) starts from an --init-q table: restart (at episode 0,
    /// as a fresh table) or continue (at the table's own episodes).
    #[arg(long)]
    pub(crate) transfer_exploration: Option<String>,
    /// The least epsilon of any episode, whatever the schedule gives.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) epsilon_min: Option<f64>,
    /// The least epsilon per share of the last 100 episodes that fell, in
    /// [0, 1]: a run that keeps falling explores again.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) explore_on_falls: Option<f64>,
    /// The share of random actions the value eq. (1) looks on to allows
    /// for, in [0, 1]: 0 is the paper's max (Q-learning), 0.1 the value
    /// of acting randomly a tenth of the time (expected SARSA).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) risk: Option<f64>,
    /// Lambda of Watkins's Q(lambda), in [0, 1): how far back within a
    /// phase a fall or a reached region moves the greedy actions that led
    /// to it; 0 is the paper's one-step eq. (1).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) trace_lambda: Option<f64>,
    /// A shield on the table's own choices: in a state updated fewer than
    /// this many times in all, the centring action instead of the table's
    /// best; 0 (the paper) for none.
    #[arg(long)]
    pub(crate) shield_visits: Option<u32>,
    /// Walking: the least move of the ZMP toward the toe or the heel since
    /// the last decision (mm) that the state tells from none, so each
    /// label is three states; 0 (the paper) for the label alone.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) zmp_motion_mm: Option<f64>,
    /// Walking: the retry reflex, after this many decisions of a learned
    /// phase outside its ideal region back to the phase's key posture; 0
    /// (the paper) for never.
    #[arg(long)]
    pub(crate) retry_after: Option<usize>,
    /// Walking: a fall within this many decisions of a phase's start is
    /// also the fall of the action that ended the phase before; 0 (the
    /// paper) for none.
    #[arg(long)]
    pub(crate) handoff_decisions: Option<usize>,
    /// Walking: whether a phase's end is charged the learned chance of a
    /// fall before the episode ends, in whichever phase; false (the
    /// paper) for not.
    #[arg(long)]
    pub(crate) chain_fall_risk: Option<bool>,
    /// Learning rate, in (0, 1].
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) alpha: Option<f64>,
    /// Discount, in [0, 1).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) gamma: Option<f64>,
    /// Temperature T of eq. (5), in episodes (with `exploration = "logistic"`).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) temperature: Option<f64>,
    /// The value every Q-table entry starts from (without --init-q).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) initial_q: Option<f64>,
    /// Terrain: plain, seesaw, slope:DEG or an MJCF file.
    #[arg(long)]
    pub(crate) terrain: Option<String>,
    /// Walking: how far the hips lead the stance foot while the free foot
    /// swings (m; the gait's `shift_m`). 0.01 makes the seesaw learnable.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) shift_m: Option<f64>,
    /// Mass carried on the torso's back (kg): the paper's item is 0.2.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) payload_kg: Option<f64>,
    /// Start every seed from this Q-table (qtables/seed-NNNN.json) instead
    /// of a table filled with --initial-q; or, given a run directory of
    /// `biped train`, start each seed from that run's table of the same seed.
    #[arg(long)]
    pub(crate) init_q: Option<PathBuf>,
}

impl ParamArgs {
    /// The flags that give these parameters (`--config` first), for a
    /// `biped train` process or Slurm job, and for showing a run's command.
    pub(crate) fn to_flags(&self) -> Vec<String> {
        let mut flags = Vec::new();
        let mut flag = |name: &str, value: Option<String>| {
            if let Some(value) = value {
                flags.extend([format!("--{name}"), value]);
            }
        };
        let path = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        let text = |v: &Option<String>| v.clone();
        let number = |v: Option<f64>| v.map(|v| v.to_string());
        flag("config", path(&self.config));
        flag("scenario", text(&self.scenario));
        flag("reward", text(&self.reward));
        flag("episodes", self.episodes.map(|v| v.to_string()));
        flag("max-steps", self.max_steps.map(|v| v.to_string()));
        flag("seeds", self.seeds.map(|v| v.to_string()));
        flag("first-seed", self.first_seed.map(|v| v.to_string()));
        flag("learner", text(&self.learner));
        flag("step-size", text(&self.step_size));
        flag("transfer-exploration", text(&self.transfer_exploration));
        flag("epsilon-min", number(self.epsilon_min));
        flag("explore-on-falls", number(self.explore_on_falls));
        flag("risk", number(self.risk));
        flag("trace-lambda", number(self.trace_lambda));
        flag("shield-visits", self.shield_visits.map(|v| v.to_string()));
        flag("zmp-motion-mm", number(self.zmp_motion_mm));
        flag("retry-after", self.retry_after.map(|v| v.to_string()));
        flag(
            "handoff-decisions",
            self.handoff_decisions.map(|v| v.to_string()),
        );
        flag(
            "chain-fall-risk",
            self.chain_fall_risk.map(|v| v.to_string()),
        );
        flag("alpha", number(self.alpha));
        flag("gamma", number(self.gamma));
        flag("temperature", number(self.temperature));
        flag("initial-q", number(self.initial_q));
        flag("terrain", text(&self.terrain));
        flag("shift-m", number(self.shift_m));
        flag("payload-kg", number(self.payload_kg));
        flag("init-q", path(&self.init_q));
        flags
    }

    /// The scenario's and reward's defaults, then the file, then the
    /// flags; validated.
    pub(crate) fn resolve(&self) -> Result<TrainConfig> {
        let mut file: toml::Table = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?
            }
            None => toml::Table::new(),
        };
        learner::config::upgrade(&mut file);
        let named = |flag: &Option<String>, key: &str| -> Option<String> {
            flag.clone()
                .or_else(|| file.get(key).and_then(|v| v.as_str()).map(String::from))
        };
        let scenario = named(&self.scenario, "scenario")
            .map_or(Ok(Scenario::Balance), |s| s.parse::<Scenario>())
            .map_err(anyhow::Error::msg)?;
        let reward = named(&self.reward, "reward")
            .map_or(Ok(RewardKind::Continuous), |s| s.parse::<RewardKind>())
            .map_err(anyhow::Error::msg)?;
        // A configuration a run wrote names its learner, perhaps `custom`:
        // its every parameter is in the file, over the default's.
        let learner = match named(&self.learner, "learner").as_deref() {
            None | Some("custom") => Learner::Default,
            Some(name) => name.parse::<Learner>()?,
        };
        let mut merged =
            toml::Table::try_from(TrainConfig::defaults_for(scenario, reward, learner))
                .context("serialising the defaults")?;
        learner::config::overlay(&mut merged, file);
        let source = self
            .config
            .as_ref()
            .map_or("the defaults".to_string(), |p| p.display().to_string());
        let mut config: TrainConfig = merged
            .try_into()
            .map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        config.scenario = scenario;
        config.reward = reward;
        if let Some(step) = &self.step_size {
            config.step_size = step.parse().map_err(anyhow::Error::msg)?;
        }
        if let Some(schedule) = &self.transfer_exploration {
            config.transfer_exploration = schedule.parse().map_err(anyhow::Error::msg)?;
        }
        macro_rules! set {
            ($($flag:ident => $field:expr),+) => { $(if let Some(v) = &self.$flag { $field = v.clone(); })+ };
        }
        set!(episodes => config.episodes, max_steps => config.max_steps, seeds => config.seeds,
             first_seed => config.first_seed, alpha => config.alpha, gamma => config.gamma,
             temperature => config.temperature, initial_q => config.initial_q,
             terrain => config.terrain, payload_kg => config.robot.payload_kg,
             shift_m => config.gait.shift_m, epsilon_min => config.epsilon_min,
             explore_on_falls => config.explore_on_falls,
             risk => config.risk, trace_lambda => config.trace_lambda,
             shield_visits => config.shield_visits, zmp_motion_mm => config.zmp_motion_mm,
             retry_after => config.retry_after, handoff_decisions => config.handoff_decisions,
             chain_fall_risk => config.chain_fall_risk);
        if let Some(path) = &self.init_q {
            config.init_q = Some(path.clone());
        }
        // Drawing nothing, a limit on the draws' episodes means nothing:
        // dropped, as `config.toml` drops it, so that the run resumes.
        if config.randomize.is_off() {
            config.randomize = learner::config::Randomize::default();
        }
        config.learner = Learner::naming(learner, &config);
        config.validate()?;
        match &config.init_q {
            // Its tables may be still to come (a study's transfer waits
            // for them); each is checked when its seed starts.
            Some(dir) if dir.is_dir() && !dir.join("config.toml").exists() => {
                bail!(
                    "--init-q {}: a directory, but not a run directory of `biped train` (no config.toml)",
                    dir.display()
                );
            }
            Some(dir) if dir.is_dir() => {}
            // Refused before anything is written.
            Some(path) => {
                let file = QFile::load(path, &config.encoder()).context("--init-q")?;
                crate::train::same_actions(path, &file, &config)?;
            }
            None => {}
        }
        Ok(config)
    }
}

/// Where `biped eval` runs a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum BackendArg {
    /// The MuJoCo simulation.
    Sim,
    /// The Dynamixel servo bus and the foot-sensor link.
    Hardware,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Train {
        #[command(flatten)]
        args: TrainArgs,
    }

    #[test]
    fn every_parameter_goes_through_its_flag_and_back() {
        // Every field set (no `..Default::default()`: a new one must be
        // added here, and to `to_flags`).
        let params = ParamArgs {
            config: Some("design.toml".into()),
            scenario: Some("walk".into()),
            reward: Some("discrete".into()),
            episodes: Some(7),
            max_steps: Some(9),
            seeds: Some(3),
            first_seed: Some(100),
            learner: Some("paper".into()),
            step_size: Some("visits".into()),
            transfer_exploration: Some("continue".into()),
            epsilon_min: Some(0.05),
            explore_on_falls: Some(0.2),
            risk: Some(0.1),
            trace_lambda: Some(0.8),
            shield_visits: Some(10),
            zmp_motion_mm: Some(1.5),
            retry_after: Some(6),
            handoff_decisions: Some(3),
            chain_fall_risk: Some(true),
            alpha: Some(0.3),
            gamma: Some(0.95),
            temperature: Some(40.0),
            initial_q: Some(-2.0),
            terrain: Some("slope:-2".into()),
            shift_m: Some(-0.01),
            payload_kg: Some(0.2),
            init_q: Some("runs/plain".into()),
        };
        let run = TrainArgs::resuming("out".into(), params.clone(), Some(2));
        let argv = ["biped", "--out", "out", "--resume", "--threads", "2"]
            .map(String::from)
            .into_iter()
            .chain(params.to_flags());
        assert_eq!(Train::try_parse_from(argv).unwrap().args, run);
        let none = Train::try_parse_from(["biped", "--out", "out", "--resume"]).unwrap();
        assert_eq!(
            none.args,
            TrainArgs::resuming("out".into(), ParamArgs::default(), None)
        );
    }
}
