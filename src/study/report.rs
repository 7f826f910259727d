//! A study's results: each finished run's summary, the greedy walk of
//! every table on every terrain, the transfer verdict per terrain, and
//! `study.json`, `report.md` and the figures.

mod markdown;

use super::{figures, local, SeedJob, Start, Study};
use crate::slurm::{log_tail, Jobs};
use crate::summary::RunSummary;
use crate::verdicts::{mann_whitney_less, SIGNIFICANCE};
use anyhow::{bail, Context, Result};
use learner::episode::Policy;
use learner::qfile::{write_atomic, QFile};
use learner::train::run_policy;
use markdown::markdown;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Actions of the greedy walk of each table on each terrain.
pub(super) const HEAT_MAP_ACTIONS: usize = 100;

/// Seed of the greedy walks' start posture (`biped eval`'s default).
const WALK_SEED: u64 = 1_000_000;

/// The fewest seeds a start can have for the rank test to be able to find
/// a difference: with 4 against 4 the smallest p is 1/70, below 0.05.
const MIN_SEEDS: usize = 4;

/// One seed of one run.
#[derive(Clone, Debug, Serialize)]
pub(super) struct SeedResult {
    pub(super) seed: u64,
    /// The episode from which it walked stably (`None`: never).
    pub(super) episodes_to_stable: Option<usize>,
    pub(super) walks_last_100: bool,
    pub(super) falls_last_100: usize,
    pub(super) distance_last_100_m: f64,
    /// Pace of the last window's walks without a fall (0: none).
    pub(super) walking_speed_m_per_min: f64,
}

/// Median and quartiles over seeds (`None` where a seed never got there
/// and the quantile falls among those).
#[derive(Clone, Copy, Debug, Serialize)]
pub(super) struct Spread {
    pub(super) median: Option<f64>,
    pub(super) q1: Option<f64>,
    pub(super) q3: Option<f64>,
}

impl Spread {
    /// The quantiles of `values`, `f64::INFINITY` for "never".
    pub(super) fn of(values: &[f64]) -> Spread {
        let quantile =
            |q: f64| bioloid::stats::quantile(values, q).filter(|value| value.is_finite());
        Spread {
            median: quantile(0.5),
            q1: quantile(0.25),
            q3: quantile(0.75),
        }
    }
}

/// One run of the study, finished.
#[derive(Clone, Debug, Serialize)]
pub(super) struct RunResult {
    pub(super) start: Start,
    pub(super) per_seed: Vec<SeedResult>,
    pub(super) stable_seeds: usize,
    pub(super) episodes_to_stable: Spread,
    pub(super) walking_speed_m_per_min: Spread,
}

impl RunResult {
    fn of(start: Start, summary: &RunSummary) -> RunResult {
        let per_seed: Vec<SeedResult> = summary
            .per_seed
            .iter()
            .map(|s| SeedResult {
                seed: s.seed,
                episodes_to_stable: s.stable_walking_from(),
                walks_last_100: s.walks_last_100 == Some(true),
                falls_last_100: s.last.falls_last_100,
                distance_last_100_m: s.walk.distance_last_100_m.unwrap_or(0.0),
                walking_speed_m_per_min: s.walk.walking_speed_m_per_min.unwrap_or(0.0),
            })
            .collect();
        RunResult {
            start,
            stable_seeds: per_seed
                .iter()
                .filter(|s| s.episodes_to_stable.is_some())
                .count(),
            episodes_to_stable: Spread::of(&stable_episodes(&per_seed)),
            walking_speed_m_per_min: Spread::of(
                &per_seed
                    .iter()
                    .map(|s| s.walking_speed_m_per_min)
                    .collect::<Vec<_>>(),
            ),
            per_seed,
        }
    }
}

/// Each seed's episodes to stable walking, a seed never stable `INFINITY`
/// (ranked after every stable one).
fn stable_episodes(seeds: &[SeedResult]) -> Vec<f64> {
    seeds
        .iter()
        .map(|s| s.episodes_to_stable.map_or(f64::INFINITY, |e| e as f64))
        .collect()
}

/// Whether learning a terrain from the transfer-from terrain's tables
/// becomes stable sooner than from scratch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(super) struct TransferVerdict {
    /// `earlier`, `not shown` or `too few seeds`.
    pub(super) outcome: &'static str,
    /// One-sided Mann-Whitney U test, transfer earlier than scratch.
    pub(super) p_value: Option<f64>,
    pub(super) reading: String,
}

/// The transfer verdict over the seeds of both starts: a one-sided
/// Mann-Whitney U test on the episodes to stable walking, a seed never
/// stable ranked last in both.
pub(super) fn transfer_verdict(scratch: &[SeedResult], transfer: &[SeedResult]) -> TransferVerdict {
    let (a, b) = (stable_episodes(transfer), stable_episodes(scratch));
    if a.len() < MIN_SEEDS || b.len() < MIN_SEEDS {
        return TransferVerdict {
            outcome: "too few seeds",
            p_value: None,
            reading: format!(
                "{} and {} seeds: the test needs at least {MIN_SEEDS} a start",
                a.len(),
                b.len()
            ),
        };
    }
    let p = mann_whitney_less(&a, &b);
    let earlier = p < SIGNIFICANCE;
    TransferVerdict {
        outcome: if earlier { "earlier" } else { "not shown" },
        p_value: Some(p),
        reading: format!(
            "from the transfer table {} than from scratch (one-sided Mann-Whitney U, p = {p:.3}, {} at {SIGNIFICANCE})",
            if earlier { "stable earlier" } else { "not shown stable earlier" },
            if earlier { "significant" } else { "not significant" }
        ),
    }
}

/// One terrain's results.
#[derive(Clone, Debug, Serialize)]
pub(super) struct TerrainResult {
    pub(super) terrain: String,
    pub(super) label: String,
    pub(super) angle_deg: Option<f64>,
    /// The finished runs (scratch first).
    pub(super) runs: Vec<RunResult>,
    pub(super) transfer_verdict: Option<TransferVerdict>,
}

/// The greedy walks of the tables of one run on every terrain.
#[derive(Clone, Debug, Serialize)]
pub(super) struct HeatRow {
    /// `plain/scratch`.
    pub(super) tables: String,
    /// Median over the seeds' tables of the actions survived, per terrain.
    pub(super) median_actions: Vec<Option<f64>>,
    /// The seeds of the tables.
    pub(super) seeds: Vec<u64>,
    /// Per seed (rows), per terrain (columns).
    pub(super) per_seed_actions: Vec<Vec<usize>>,
}

/// A task not finished, and what is known of why.
#[derive(Clone, Debug, Serialize)]
pub(super) struct Unfinished {
    pub(super) task: String,
    /// The Slurm job that last ran it (`JOB_INDEX`), if any.
    pub(super) slurm_job: Option<String>,
    pub(super) log: Option<PathBuf>,
    /// The log's last lines.
    pub(super) log_tail: Vec<String>,
}

/// What `study.json` holds.
#[derive(Debug, Serialize)]
struct StudyJson<'a> {
    terrains: &'a [TerrainResult],
    heat_map_terrains: Vec<String>,
    heat_map: &'a [HeatRow],
    unfinished: &'a [Unfinished],
    config: &'a learner::config::TrainConfig,
    transfer_from: &'a Option<String>,
    training_seed_seconds: f64,
    machine: String,
}

/// The unfinished tasks, each with the job and log that last ran it.
fn unfinished(study: &Study) -> Result<Vec<Unfinished>> {
    let jobs = Jobs::of(&study.dir)?;
    Ok(study
        .tasks()
        .into_iter()
        .filter(|t| !t.done())
        .map(|task| {
            let id = task.id(study);
            let (slurm_job, log) = match jobs.last_run_of(&id) {
                Some((job, log)) => (Some(job), log),
                None => (None, local::log_path(study, &task)),
            };
            let log = Some(log).filter(|l| l.exists());
            Unfinished {
                log_tail: log.as_deref().map_or(Vec::new(), |l| log_tail(l, 5)),
                task: id,
                slurm_job,
                log,
            }
        })
        .collect())
}

/// A finished run's summary: written now by `biped train --resume` (which
/// learns nothing, every seed being done) if it is not there yet.
fn summary_of(run: &Path) -> Result<RunSummary> {
    let path = run.join("summary.json");
    if !path.exists() {
        let config = run.join("config.toml");
        crate::train::train_in_process(&crate::train::TrainArgs::resuming(
            run.to_path_buf(),
            crate::train::ParamArgs {
                config: Some(config),
                ..crate::train::ParamArgs::default()
            },
            Some(1),
        ))
        .with_context(|| format!("summarising {}", run.display()))?;
    }
    RunSummary::read(&path)
}

/// Walks each seed's table of each finished run greedily on every terrain.
fn heat_map(study: &Study, finished: &[(usize, Start)]) -> Result<Vec<HeatRow>> {
    let mut config = study.spec.config.clone();
    config.max_steps = HEAT_MAP_ACTIONS;
    let terrains: Vec<(
        learner::config::TrainConfig,
        learner::task::Task<sim::Robot>,
    )> = study
        .terrains
        .iter()
        .map(|t| {
            let mut config = config.clone();
            config.terrain = t.text.clone();
            let task = crate::train::scenario_for(&config)?;
            Ok((config, task))
        })
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for &(terrain, start) in finished {
        let run = study.run_dir(terrain, start);
        let seeds: Vec<u64> = study.spec.config.seed_list().collect();
        let per_seed: Vec<Vec<usize>> = seeds
            .iter()
            .map(|&seed| -> Result<Vec<usize>> {
                let task = SeedJob {
                    terrain,
                    start,
                    seed,
                    run: run.clone(),
                };
                let (_, first) = &terrains[0];
                let table = QFile::load(&task.table(), &first.encoder())?.table();
                terrains
                    .iter()
                    .map(|(config, walk)| {
                        let records = run_policy(
                            walk,
                            &table,
                            Policy::Greedy,
                            config,
                            WALK_SEED,
                            0..1,
                            false,
                        )?;
                        let record = &records[0];
                        // A walk that reached the finish line survived.
                        Ok(if record.fell {
                            record.steps
                        } else {
                            HEAT_MAP_ACTIONS
                        })
                    })
                    .collect()
            })
            .collect::<Result<_>>()?;
        let median_actions = (0..terrains.len())
            .map(|c| {
                let column: Vec<f64> = per_seed.iter().map(|r| r[c] as f64).collect();
                bioloid::stats::median(&column)
            })
            .collect();
        rows.push(HeatRow {
            tables: format!("{}/{}", study.terrains[terrain].dir, start.name()),
            median_actions,
            seeds,
            per_seed_actions: per_seed,
        });
    }
    Ok(rows)
}

/// Writes `study.json`, `report.md` and the figures from the runs as they
/// are; the tasks not finished are listed in both.
pub(super) fn write(study: &Study) -> Result<Vec<Unfinished>> {
    let unfinished = unfinished(study)?;
    let mut results: Vec<TerrainResult> = Vec::new();
    let mut finished = Vec::new();
    let mut seconds = 0.0;
    for (index, terrain) in study.terrains.iter().enumerate() {
        let mut runs = Vec::new();
        for start in study.starts(index) {
            let run = study.run_dir(index, start);
            let done = study.spec.config.seed_list().all(|seed| {
                SeedJob {
                    terrain: index,
                    start,
                    seed,
                    run: run.clone(),
                }
                .done()
            });
            if done {
                let summary = summary_of(&run)?;
                seconds += summary.seed_seconds_total;
                runs.push(RunResult::of(start, &summary));
                finished.push((index, start));
            }
        }
        let transfer_verdict = match runs.as_slice() {
            [scratch, transfer] => Some(transfer_verdict(&scratch.per_seed, &transfer.per_seed)),
            _ => None,
        };
        results.push(TerrainResult {
            terrain: terrain.text.clone(),
            label: terrain.label(),
            angle_deg: terrain.angle_deg,
            runs,
            transfer_verdict,
        });
    }
    eprintln!("study: walking every table greedily on every terrain");
    let heat = heat_map(study, &finished)?;
    let labels: Vec<String> = study.terrains.iter().map(|t| t.label()).collect();
    figures::episodes_to_stable(
        &study.dir.join("episodes_to_stable.png"),
        &results,
        study.spec.config.episodes,
    )?;
    figures::walking_speed(&study.dir.join("walking_speed.png"), &results)?;
    figures::heat_map(&study.dir.join("greedy_walks.png"), &heat, &labels)?;
    let json = StudyJson {
        terrains: &results,
        heat_map_terrains: labels,
        heat_map: &heat,
        unfinished: &unfinished,
        config: &study.spec.config,
        transfer_from: &study.spec.transfer_from,
        training_seed_seconds: seconds,
        machine: crate::reproduce::machine(),
    };
    write_atomic(
        &study.dir.join("study.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let text = markdown(study, &results, &heat, &unfinished, seconds);
    write_atomic(&study.dir.join("report.md"), text.as_bytes())?;
    Ok(unfinished)
}

/// Writes the report, then fails naming the tasks not finished, if any.
pub(super) fn finish(study: &Study) -> Result<()> {
    let unfinished = write(study)?;
    println!("study report: {}", study.dir.join("report.md").display());
    fail_on(study, &unfinished)
}

/// After the Slurm jobs ended (the report's job wrote the report): fails
/// naming the tasks not finished, if any.
pub(super) fn check_finished(study: &Study) -> Result<()> {
    let unfinished = unfinished(study)?;
    println!("study report: {}", study.dir.join("report.md").display());
    fail_on(study, &unfinished)
}

fn fail_on(study: &Study, unfinished: &[Unfinished]) -> Result<()> {
    if unfinished.is_empty() {
        return Ok(());
    }
    let named: Vec<String> = unfinished
        .iter()
        .map(|u| match (&u.slurm_job, u.log_tail.last()) {
            (Some(job), Some(line)) => format!("{} (job {job}: {line})", u.task),
            (Some(job), None) => format!("{} (job {job})", u.task),
            (None, Some(line)) => format!("{} ({line})", u.task),
            (None, None) => u.task.clone(),
        })
        .collect();
    bail!(
        "{} of the study's tasks did not finish: {}; run `biped study` again with the same arguments to run them (the report in {} lists their logs)",
        unfinished.len(),
        named.join("; "),
        study.dir.display()
    )
}

#[cfg(test)]
mod tests;
