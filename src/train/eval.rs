//! `biped eval`: a saved table, in simulation or on the robot.

use super::args::BackendArg;
use super::scenario_for;
use crate::cli::{check_epsilon, print};
use crate::summary::WalkWindow;
use anyhow::{bail, Result};
use learner::config::{Scenario, TrainConfig};
use learner::episode::{EpisodeRecord, Metrics, Policy};
use learner::qfile::QFile;
use learner::task::Task;
use learner::train::run_policy;
use learner::walk::WalkMetrics;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Episodes `biped eval` runs unless `--episodes` says otherwise.
const EPISODES: usize = 100;

/// The seed of `biped eval`'s start postures unless `--seed` says otherwise.
const SEED: u64 = 1_000_000;

/// Options of `biped eval`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct EvalArgs {
    /// A Q-table file written by `biped train` (qtables/seed-NNNN.json).
    #[arg(long)]
    pub(crate) q: PathBuf,
    /// Episodes to run greedily.
    #[arg(long, default_value_t = EPISODES)]
    pub(crate) episodes: usize,
    /// Seed of the start postures (and of the random baseline).
    #[arg(long, default_value_t = SEED)]
    pub(crate) seed: u64,
    /// Terrain (default: the one the table was learned on).
    #[arg(long)]
    pub(crate) terrain: Option<String>,
    /// Mass carried on the torso's back (default: the table's).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) payload_kg: Option<f64>,
    /// Actions per episode at most (default: the table's).
    #[arg(long)]
    pub(crate) steps: Option<usize>,
    /// Walking: the gait's hip lead `shift_m` (m; default: the table's).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) shift_m: Option<f64>,
    /// Probability of a random action at each decision, as a training run
    /// takes them (0: the table's best action always). Shows how far the
    /// learned behaviour tolerates exploration: the fall rate a training
    /// run with this epsilon cannot go below.
    #[arg(long, default_value_t = 0.0)]
    pub(crate) epsilon: f64,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    pub(crate) json: bool,
    /// Where the table runs: the simulation, or the real robot (or
    /// `biped emulate`) through --servo-port and --sensor-port.
    #[arg(long, value_enum, default_value_t = BackendArg::Sim)]
    pub(crate) backend: BackendArg,
    #[command(flatten)]
    pub(crate) link: crate::hardware_cli::LinkArgs,
    /// The simulated robot unlike its model (simulation only).
    #[command(flatten)]
    pub(crate) perturb: crate::cli::PerturbArgs,
}

impl EvalArgs {
    /// `biped eval --q q` with every other flag at its default.
    pub(crate) fn of_table(q: PathBuf) -> EvalArgs {
        EvalArgs {
            q,
            episodes: EPISODES,
            seed: SEED,
            terrain: None,
            payload_kg: None,
            steps: None,
            shift_m: None,
            epsilon: 0.0,
            json: false,
            backend: BackendArg::Sim,
            link: crate::hardware_cli::LinkArgs::default(),
            perturb: crate::cli::PerturbArgs::default(),
        }
    }
}

/// Runs the table with `policy` on the real robot (or the emulator), from
/// the start postures it finds itself (balance) or the gait's start, until
/// the episodes are done or the robot falls (a fallen robot must be stood
/// up by hand). No simulation is involved.
pub(super) fn eval_on_hardware(
    args: &EvalArgs,
    config: &TrainConfig,
    table: &learner::QTable,
    policy: Policy,
    episodes: usize,
) -> Result<Vec<EpisodeRecord>> {
    let mut robot = args.link.connect(config.robot.control_interval_s)?;
    let task = Task::on_robot(config, &mut robot, config.robot.nominal_weight_n())?;
    let mut records = Vec::new();
    for episode in 0..episodes {
        let record = task.run_on(
            &mut robot,
            &mut table.clone(),
            policy,
            config,
            (args.seed, episode),
            false,
        )?;
        let fell = record.fell;
        records.push(record);
        if fell {
            eprintln!(
                "the robot fell in episode {episode}: stopped after {} episodes",
                records.len()
            );
            break;
        }
    }
    Ok(records)
}

/// `biped eval`: a saved table, greedily, against the random policy on the
/// same start postures.
pub fn eval(args: &EvalArgs) -> Result<()> {
    let evaluation = evaluate(args)?;
    print(args.json, &evaluation.json, || evaluation.text);
    Ok(())
}

/// What `biped eval` found.
pub struct Evaluation {
    /// The report, as `--json` prints it.
    pub json: Value,
    /// The report as text.
    pub text: String,
    /// The table's episodes (one for a greedy walk).
    pub episodes: Vec<EpisodeRecord>,
    /// The configuration they ran with (the table's, with the flags applied).
    pub config: TrainConfig,
}

/// The measures of a window of `biped eval`'s episodes, keyed `*_all`.
pub(super) fn window_json(metrics: &Metrics) -> Value {
    json!({
        "falls_all": metrics.falls,
        "steps_to_center_all": metrics.steps_to_center,
        "stay_fraction_all": metrics.stay_fraction,
        "stay_fraction_reached_all": metrics.stay_fraction_reached,
        "mean_return_all": metrics.mean_return,
    })
}

/// What `biped eval` reports, as JSON and as text, and the episodes.
pub fn evaluate(args: &EvalArgs) -> Result<Evaluation> {
    if args.episodes == 0 {
        bail!("--episodes 0: expected at least one episode");
    }
    check_epsilon(args.epsilon)?;
    let file = QFile::load_any(&args.q)?;
    let mut config = file.config.clone();
    if let Some(t) = &args.terrain {
        config.terrain = t.clone();
    }
    if let Some(p) = args.payload_kg {
        config.robot.payload_kg = p;
    }
    if let Some(n) = args.steps {
        config.max_steps = n;
    }
    if let Some(shift) = args.shift_m {
        config.gait.shift_m = shift;
    }
    config.robot.perturb = args.perturb.apply(config.robot.perturb)?;
    if args.backend == BackendArg::Hardware && !args.perturb.perturb.is_empty() {
        bail!("--perturb changes the simulated robot; give it to `biped emulate` for the hardware path");
    }
    config.validate()?;
    // A greedy walk is the same every time: one episode tells it all.
    let episodes = match config.scenario {
        Scenario::Walk if args.epsilon == 0.0 => 1,
        _ => args.episodes,
    };
    let policy = if args.epsilon > 0.0 {
        Policy::Explore {
            epsilon: args.epsilon,
        }
    } else {
        Policy::Greedy
    };
    let scenario = scenario_for(&config)?;
    let table = file.table();
    let greedy = match args.backend {
        BackendArg::Sim => run_policy(
            &scenario,
            &table,
            policy,
            &config,
            args.seed,
            0..episodes,
            false,
        )?,
        BackendArg::Hardware => eval_on_hardware(args, &config, &table, policy, episodes)?,
    };
    // The baseline runs in simulation, on the simulation's start postures.
    let random = run_policy(
        &scenario,
        &table,
        Policy::Random,
        &config,
        args.seed,
        0..greedy.len(),
        false,
    )?;
    let (g, r) = (
        Metrics::of(&greedy, config.max_steps),
        Metrics::of(&random, config.max_steps),
    );
    let mut value = json!({
        "q": args.q,
        "scenario": config.scenario.to_string(),
        "terrain": config.terrain,
        "payload_kg": config.robot.payload_kg,
        "episodes": greedy.len(),
        "backend": format!("{:?}", args.backend).to_lowercase(),
        "epsilon": args.epsilon,
        "greedy": window_json(&g),
        "greedy_episodes": greedy,
        "random_policy": window_json(&r),
    });
    if !config.robot.perturb.is_nominal() {
        value["perturb"] = serde_json::to_value(config.robot.perturb)?;
    }
    let done = |json, text| Evaluation {
        json,
        text,
        episodes: greedy.clone(),
        config: config.clone(),
    };
    if let (Some(walked), Some(w)) = (greedy.first(), WalkMetrics::of(&greedy)) {
        value["steps"] = json!(walked.steps);
        value["fell"] = json!(walked.fell);
        let finished = walked.walk.is_some_and(|w| w.finished);
        value["finished"] = json!(finished);
        value["distance_m"] = json!(w.distance_m);
        // What the robot, which has no position sensor, reports: two steps
        // a cycle; beside the simulation's ground truth, for parity.
        value["gait_distance_m"] = json!(w.cycles * 2.0 * config.gait.step_m);
        value["speed_m_per_min"] = json!(w.speed_m_per_min);
        value["max_board_tilt_deg"] = json!(w.max_board_tilt_deg);
        let record = walked.walk.unwrap_or_default();
        if args.backend == BackendArg::Hardware {
            value["distance_from"] =
                json!("the gait: two steps a cycle (the robot has no position sensor)");
        }
        value["board_swing_deg"] = json!(record.board_swing_deg);
        value["crossed_pivot"] = json!(record.crossed_pivot);
        value["heading_change_deg"] = json!(record.heading_change_deg);
        value["retries"] = json!(greedy
            .iter()
            .filter_map(|e| e.walk)
            .map(|w| w.retries)
            .sum::<usize>());
        let random_walk = serde_json::to_value(WalkWindow::of(&random, config.gait.step_m))?;
        if let (Value::Object(to), Value::Object(from)) = (&mut value["random_policy"], random_walk)
        {
            to.extend(from);
        }
        if greedy.len() > 1 {
            value["falls"] = json!(g.falls);
            let text = format!(
                "{} walks on {} with epsilon {}: {} fell; {:.1} actions, {:.3} m at {:.2} m/min per walk\nrandom policy: {} fell, {:.3} m",
                greedy.len(),
                config.terrain,
                args.epsilon,
                g.falls,
                greedy.iter().map(|e| e.steps as f64).sum::<f64>() / greedy.len() as f64,
                w.distance_m,
                w.speed_m_per_min,
                r.falls,
                WalkMetrics::of(&random).map_or(0.0, |m| m.distance_m)
            );
            return Ok(done(value, text));
        }
        let text = format!(
                "walked greedily on {} for {} actions{}: {:.3} m at {:.2} m/min, turning {:.0} deg {}, seesaw tilt up to {:.1} deg (swung {:.1} deg, {} the pivot)\nrandom policy: {:.3} m",
                config.terrain,
                walked.steps,
                match (walked.fell, finished) {
                    (true, _) => " and fell",
                    (false, true) => " to the finish line without a fall",
                    (false, false) => " without a fall",
                },
                w.distance_m,
                w.speed_m_per_min,
                record.heading_change_deg.abs(),
                if record.heading_change_deg < 0.0 { "right" } else { "left" },
                w.max_board_tilt_deg,
                record.board_swing_deg,
                if record.crossed_pivot { "past" } else { "not past" },
                WalkMetrics::of(&random).map_or(0.0, |m| m.distance_m)
            );
        return Ok(done(value, text));
    }
    let text = {
        let stay = |m: &Metrics| format!("{:.3}", m.stay_fraction);
        format!(
            "{} episodes from {}\n          falls  steps_to_center  stay_fraction\ngreedy   {:>5}  {:>15.1}  {:>13}\nrandom   {:>5}  {:>15.1}  {:>13}",
            greedy.len(),
            args.q.display(),
            g.falls,
            g.steps_to_center,
            stay(&g),
            r.falls,
            r.steps_to_center,
            stay(&r)
        )
    };
    Ok(done(value, text))
}

#[cfg(test)]
mod tests {
    use super::EvalArgs;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Eval {
        #[command(flatten)]
        args: EvalArgs,
    }

    #[test]
    fn a_typed_eval_has_the_flags_defaults() {
        let parsed = Eval::try_parse_from(["eval", "--q", "t.json"])
            .unwrap()
            .args;
        assert_eq!(parsed, EvalArgs::of_table("t.json".into()));
    }
}
