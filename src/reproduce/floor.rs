//! The exploration floor: a table that walks, walked under the paper's
//! exploration rates.

use super::{shift_for, Figure, ReproduceArgs};
use crate::summary::{self};
use crate::verdicts::FloorWalk;
use crate::{plots, train};
use anyhow::{Context, Result};
use learner::qfile::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The labels of the exploration floor's two rates the verdicts read (as
/// [`paper_exploration_rates`] names them).
pub(super) const DISCRETE_RATE: &str = "discrete reward";
pub(super) const LATE_RATE: &str = "eq. 5, episode 2200";

/// The exploration rates the paper's walking runs learn under: the
/// discrete reward's constant epsilon, and eq. (5)'s late in a continuous
/// run, when the paper's runs are stable; then one below them all.
pub(super) fn paper_exploration_rates() -> Vec<(f64, String)> {
    use learner::config::{RewardKind, Scenario, TrainConfig};
    let schedule = |reward| {
        TrainConfig::defaults_for(Scenario::Walk, reward, learner::config::Learner::Paper)
            .schedule()
    };
    let (discrete, continuous) = (
        schedule(RewardKind::Discrete),
        schedule(RewardKind::Continuous),
    );
    let mut rates = vec![(discrete.epsilon(0), DISCRETE_RATE.to_string())];
    for episode in [2200, 2600, 3000] {
        rates.push((
            continuous.epsilon(episode),
            format!("eq. 5, episode {episode}"),
        ));
    }
    rates.push((0.001, "0.001".into()));
    rates
}

/// `exploration-floor.json`: a table's walks under each exploration rate.
#[derive(Serialize, Deserialize)]
pub(super) struct ExplorationFloor {
    /// The table walked.
    pub(super) table: PathBuf,
    /// Walks per rate.
    pub(super) episodes: usize,
    /// One entry per rate.
    pub(super) walks: Vec<FloorWalk>,
}

/// `biped eval` of `table` walking the plain with the plain's gait.
fn eval_on_the_plain(table: &Path) -> train::EvalArgs {
    train::EvalArgs {
        terrain: Some("plain".into()),
        shift_m: Some(shift_for("paper", "plain")),
        ..train::EvalArgs::of_table(table.to_path_buf())
    }
}

/// What an earlier invocation kept in `file`, if it is there and `fits`
/// this one (the same number of walks or decisions); a file that is not
/// such a record is an error naming it.
fn kept<T: serde::de::DeserializeOwned>(
    file: &Path,
    fits: impl Fn(&T) -> bool,
) -> Result<Option<T>> {
    if !file.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let value: T = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a record of this version of biped", file.display()))?;
    Ok(Some(value).filter(|v| fits(v)))
}

/// The exploration floor: Qp of the default learner's trainings (a table
/// that walks the plain stably) walked with the paper's exploration rates
/// mixed in. A training cannot fall less often than its own greedy walk
/// does under the random actions it takes, so this is the lowest fall rate
/// the paper's schedules allow. Kept in `exploration-floor.json` and reused.
pub(super) fn exploration_floor(args: &ReproduceArgs) -> Result<(ExplorationFloor, Figure)> {
    let (file, episodes) = (args.out.join("exploration-floor.json"), args.episodes(100));
    let floor = match kept(&file, |f: &ExplorationFloor| f.episodes == episodes)? {
        Some(floor) => floor,
        None => {
            eprintln!("reproduce: the exploration floor ({episodes} walks per rate)");
            let table = args.qp_default();
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads.unwrap_or(0))
                .build()?;
            let rates = paper_exploration_rates();
            let walks: Vec<FloorWalk> = pool.install(|| {
                use rayon::prelude::*;
                rates
                    .par_iter()
                    .map(|(epsilon, label)| -> Result<FloorWalk> {
                        let eval = train::EvalArgs {
                            episodes,
                            epsilon: *epsilon,
                            json: true,
                            ..eval_on_the_plain(&table)
                        };
                        let walks = train::evaluate(&eval)?.episodes;
                        let falls = walks.iter().filter(|w| w.fell).count();
                        Ok(FloorWalk {
                            epsilon: *epsilon,
                            label: label.clone(),
                            falls,
                            falls_percent: 100.0 * falls as f64 / episodes as f64,
                            distance_m: summary::mean(
                                walks.iter().filter_map(|w| w.walk).map(|w| w.distance_m),
                            )
                            .unwrap_or(0.0),
                        })
                    })
                    .collect::<Result<_>>()
            })?;
            let floor = ExplorationFloor {
                table,
                episodes,
                walks,
            };
            write_atomic(&file, serde_json::to_string_pretty(&floor)?.as_bytes())?;
            floor
        }
    };
    let points: Vec<plots::FloorPoint> = floor
        .walks
        .iter()
        .map(|w| plots::FloorPoint {
            epsilon: w.epsilon,
            falls_percent: w.falls_percent,
            label: w.label.clone(),
        })
        .collect();
    plots::exploration_floor(
        &args.out.join("exploration-floor.png"),
        &format!("Qp (default learner) on the plain, epsilon-greedy: {episodes} walks per rate"),
        &points,
    )?;
    let reading = floor
        .walks
        .iter()
        .map(|w| format!("{:.0}% at {}", w.falls_percent, w.label))
        .collect::<Vec<_>>()
        .join(", ");
    let figure = Figure {
        number: "- (exploration floor)",
        file: "exploration-floor.png".into(),
        reading: format!(
            "the default learner's Qp walked on the plain with random actions mixed in falls in {reading}; the comparison's row says whether that table walks greedily at all"
        ),
    };
    Ok((floor, figure))
}

/// `probe.json`: the single-action tolerance test of the default learner's Qp.
#[derive(Serialize, Deserialize)]
pub(super) struct Tolerance {
    /// The table probed.
    pub(super) table: PathBuf,
    /// Decisions of its greedy walk probed.
    pub(super) decisions: usize,
    /// Single actions tried in place of the greedy one.
    pub(super) trials: usize,
    /// Of those, the share that led to a fall within 20 greedy decisions (%).
    pub(super) fatal_percent: f64,
}

/// The single-action tolerance of the default learner's Qp on the plain (`biped probe`
/// over the first decisions of its greedy walk, scaled like the episodes):
/// a table a run explores with must survive the random actions it takes.
/// Kept in `probe.json` with its figure `probe.png`, and reused.
pub(super) fn tolerance(args: &ReproduceArgs) -> Result<(Tolerance, Figure)> {
    let (file, decisions) = (args.out.join("probe.json"), args.episodes(24));
    let tolerance = match kept(&file, |k: &Tolerance| k.decisions == decisions)? {
        Some(kept) => kept,
        None => {
            eprintln!("reproduce: probing single actions ({decisions} decisions)");
            let table = args.qp_default();
            let plot = args.out.join("probe.png");
            let probe = crate::probe::ProbeArgs {
                terrain: Some("plain".into()),
                shift_m: Some(shift_for("paper", "plain")),
                decisions: Some(decisions),
                plot: Some(plot),
                ..crate::probe::ProbeArgs::of_table(table.clone())
            };
            let (value, _) = crate::probe::measure(&probe)?;
            let tolerance = Tolerance {
                table,
                decisions,
                trials: value["trials"].as_u64().context("the probe's trials")? as usize,
                fatal_percent: value["fatal_percent"]
                    .as_f64()
                    .context("the probe's fatal_percent")?,
            };
            write_atomic(&file, serde_json::to_string_pretty(&tolerance)?.as_bytes())?;
            tolerance
        }
    };
    let figure = Figure {
        number: "- (single-action tolerance)",
        file: "probe.png".into(),
        reading: format!(
            "of {} single actions in place of its own, on the default learner's Qp over the first {} decisions of its walk on the plain, {:.1}% led to a fall within 20 greedy decisions",
            tolerance.trials, tolerance.decisions, tolerance.fatal_percent
        ),
    };
    Ok((tolerance, figure))
}
