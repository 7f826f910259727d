//! `biped probe`: the single-action tolerance test of a saved table
//! ([`learner::probe`]): at every decision of its greedy episode, each of
//! the 24 actions in place of the greedy one, then the greedy policy; how
//! many of those lead to a fall, overall, by level and by learned phase.

use crate::cli::{check_epsilon, print};
use crate::plots::{self, FatalBar};
use crate::train::scenario_for;
use anyhow::{bail, Result};
use learner::probe::{
    fatal_fraction, outcome_determinism, single_actions, Determinism, Trial, MIN_VISITS,
};
use learner::qfile::QFile;
use learner::task::Task;
use learner::QTable;
use serde_json::{json, Value};
use sim::Robot;
use std::path::PathBuf;

/// Options of `biped probe`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct ProbeArgs {
    /// A Q-table file written by `biped train` (qtables/seed-NNNN.json).
    #[arg(long)]
    pub(crate) q: PathBuf,
    /// Terrain (default: the one the table was learned on).
    #[arg(long)]
    pub(crate) terrain: Option<String>,
    /// Walking: the gait's hip lead `shift_m` (m; default: the table's).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) shift_m: Option<f64>,
    /// Decisions of the greedy episode to probe (default: the table's
    /// actions per episode); balance probes this many from each start.
    #[arg(long)]
    pub(crate) decisions: Option<usize>,
    /// Greedy decisions after the action tried, within which a fall counts.
    #[arg(long, default_value_t = AFTER)]
    pub(crate) after: usize,
    /// Also measure how far a label and an action decide the next label
    /// (`outcomes` in the report): this many walks (balance: episodes,
    /// over the starts in turn) at `--epsilon`, the table held fixed; 0
    /// measures nothing.
    #[arg(long, default_value_t = 0)]
    pub(crate) outcome_walks: usize,
    /// The probability of a random action in those walks (eq. (5) at
    /// episode 2200 by default).
    #[arg(long, default_value_t = EPSILON)]
    pub(crate) epsilon: f64,
    /// Seed of those walks' random actions.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Draw the fatal shares by level and phase into this PNG.
    #[arg(long)]
    pub(crate) plot: Option<PathBuf>,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    pub(crate) json: bool,
}

/// `biped probe`.
/// Greedy decisions after the action tried within which a fall counts,
/// unless `--after` says otherwise.
const AFTER: usize = 20;

/// The outcome walks' epsilon unless `--epsilon` says otherwise: eq. (5)
/// at episode 2200.
const EPSILON: f64 = 0.012;

impl ProbeArgs {
    /// `biped lab probe --q q` with every other flag at its default.
    pub(crate) fn of_table(q: PathBuf) -> ProbeArgs {
        ProbeArgs {
            q,
            terrain: None,
            shift_m: None,
            decisions: None,
            after: AFTER,
            outcome_walks: 0,
            epsilon: EPSILON,
            seed: 0,
            plot: None,
            json: false,
        }
    }
}

pub fn probe(args: &ProbeArgs) -> Result<()> {
    let (value, text) = measure(args)?;
    print(args.json, &value, || text);
    Ok(())
}

/// The probe's report, as JSON and as text.
pub fn measure(args: &ProbeArgs) -> Result<(Value, String)> {
    let file = QFile::load_any(&args.q)?;
    let mut config = file.config.clone();
    if let Some(t) = &args.terrain {
        config.terrain = t.clone();
    }
    if let Some(shift) = args.shift_m {
        config.gait.shift_m = shift;
    }
    config.validate()?;
    let decisions = args.decisions.unwrap_or(config.max_steps);
    if decisions == 0 {
        bail!("--decisions 0: expected at least one decision");
    }
    check_epsilon(args.epsilon)?;
    let table = file.table();
    let task = scenario_for(&config)?;
    let trials: Vec<Trial> = match &task {
        Task::Walk(walk) => single_actions(walk.episode(false), &table, decisions, args.after)?,
        Task::Balance(balance) => {
            let mut all = Vec::new();
            for start in 0..balance.start_count() {
                all.extend(single_actions(
                    balance.episode(start),
                    &table,
                    decisions,
                    args.after,
                )?);
            }
            all
        }
    };
    let outcomes = (args.outcome_walks > 0)
        .then(|| outcomes(&task, &table, args, config.max_steps))
        .transpose()?;
    let walking = matches!(task, Task::Walk(_));
    let group = |label: String, keep: &dyn Fn(&Trial) -> bool| {
        let of: Vec<&Trial> = trials.iter().filter(|t| !t.greedy && keep(t)).collect();
        FatalBar {
            label,
            percent: 100.0 * fatal_fraction(of.iter().copied()).unwrap_or(0.0),
            trials: of.len(),
        }
    };
    let mut bars: Vec<FatalBar> = (1..=3)
        .map(|level| group(format!("level {level}"), &|t| t.level == level))
        .collect();
    if walking {
        bars.extend(
            learner::walk::LEARNED_PHASES
                .iter()
                .enumerate()
                .map(|(stage, phase)| {
                    group(format!("phase {}", *phase as u8), &|t| t.stage == stage)
                }),
        );
        if config.first_step_stage {
            let stage = learner::walk::LEARNED_PHASES.len();
            bars.push(group("first phase 2".into(), &|t| t.stage == stage));
        }
    }
    let overall = 100.0 * fatal_fraction(&trials).unwrap_or(0.0);
    let probed = trials.iter().filter(|t| !t.greedy).count();
    let greedy_fell = trials.iter().any(|t| t.greedy && t.fell);
    if let Some(path) = &args.plot {
        plots::fatal_actions(
            path,
            &format!(
                "Single actions in place of the greedy one, then {} greedy: {overall:.1}% of {probed} fall",
                args.after
            ),
            &bars,
        )?;
    }
    let groups: Vec<Value> = bars
        .iter()
        .map(|b| json!({"group": b.label, "trials": b.trials, "fatal_percent": b.percent}))
        .collect();
    // Whether a stray action fells the robot itself, or leaves it where
    // the table's own decisions cannot recover.
    let fatal: Vec<usize> = trials
        .iter()
        .filter(|t| !t.greedy)
        .filter_map(|t| t.own_decisions_before_fall)
        .collect();
    let fell_at_once = fatal.iter().filter(|&&own| own == 0).count();
    let median_own = {
        let mut sorted = fatal.clone();
        sorted.sort_unstable();
        sorted.get(sorted.len() / 2).copied()
    };
    let mut value = json!({
        "q": args.q,
        "scenario": config.scenario.to_string(),
        "terrain": config.terrain,
        "decisions_probed": trials.iter().map(|t| t.decision).max().map_or(0, |d| d + 1),
        "after": args.after,
        "trials": probed,
        "fatal_percent": overall,
        "greedy_fell": greedy_fell,
        "groups": groups,
        "fatal_at_once": fell_at_once,
        "fatal_after_own_decisions": fatal.len() - fell_at_once,
        "median_own_decisions_before_fall": median_own,
        "per_trial": trials,
    });
    let mut text = format!(
        "{probed} single actions in place of the greedy one, each followed by {} greedy decisions, on {}: {overall:.1}% led to a fall",
        args.after, config.terrain
    );
    for bar in &bars {
        text += &format!(
            "\n  {:<8} {:>5.1}% of {}",
            bar.label, bar.percent, bar.trials
        );
    }
    if let Some(median) = median_own {
        text += &format!(
            "\n  of the {} falls, {fell_at_once} were the tried action's own outcome and {} came after the table's own decisions (median {median})",
            fatal.len(),
            fatal.len() - fell_at_once
        );
    }
    if let Some(o) = outcomes {
        let mut measured = serde_json::to_value(o)?;
        measured["walks"] = json!(args.outcome_walks);
        measured["epsilon"] = json!(args.epsilon);
        measured["seed"] = json!(args.seed);
        measured["min_visits"] = json!(MIN_VISITS);
        value["outcomes"] = measured;
        text += &format!(
            "\n{} walks at epsilon {}, the table fixed ({} fell): {} of the {} visits of the {} (state, action) pairs taken at least {MIN_VISITS} times led to the pair's commonest next state",
            args.outcome_walks,
            args.epsilon,
            o.falls,
            o.modal_share.map_or("none".to_string(), |s| format!("{:.1}%", 100.0 * s)),
            o.visits,
            o.pairs,
        );
    }
    Ok((value, text))
}

/// [`outcome_determinism`] over `args.outcome_walks` walks (balance:
/// episodes from each start in turn).
fn outcomes(
    task: &Task<Robot>,
    table: &QTable,
    args: &ProbeArgs,
    max_steps: usize,
) -> Result<Determinism> {
    Ok(match task {
        Task::Walk(walk) => outcome_determinism(
            (0..args.outcome_walks).map(|_| walk.episode(false)),
            table,
            args.epsilon,
            max_steps,
            args.seed,
        )?,
        Task::Balance(balance) => outcome_determinism(
            (0..args.outcome_walks).map(|k| balance.episode(k % balance.start_count())),
            table,
            args.epsilon,
            max_steps,
            args.seed,
        )?,
    })
}

#[cfg(test)]
mod tests {
    use super::ProbeArgs;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Probe {
        #[command(flatten)]
        args: ProbeArgs,
    }

    #[test]
    fn a_typed_probe_has_the_flags_defaults() {
        let parsed = Probe::try_parse_from(["probe", "--q", "t.json"])
            .unwrap()
            .args;
        assert_eq!(parsed, ProbeArgs::of_table("t.json".into()));
    }
}
