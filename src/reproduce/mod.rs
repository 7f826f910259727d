//! `biped reproduce`: every simulation experiment of the reference paper,
//! each a `biped train` or `biped eval` run under one directory, and a
//! report that sets our numbers beside the paper's.
//!
//! Runs already finished in the directory are reused and interrupted ones
//! resumed (each training runs with `--resume`), so the command can be
//! stopped and started again at any point.

mod floor;
mod on_slurm;
mod report;

pub(crate) use report::machine;

use floor::{exploration_floor, tolerance};
use report::{comparison, headline, report_text, training_figures, Row};

use crate::cli::model_files;
use crate::slurm::{Executor, ExecutorArgs};
use crate::summary::RunSummary;
use crate::{plots, render, train};
use anyhow::{bail, Context, Result};
use bioloid::{RobotConfig, Terrain};
use learner::config::{Learner, TrainConfig};
use learner::qfile::write_atomic;
use serde_json::{json, Value};
use sim::Robot;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `biped reproduce`.
#[derive(clap::Args, Clone)]
pub struct ReproduceArgs {
    /// Directory of the runs and the report (created, or resumed).
    #[arg(long)]
    out: PathBuf,
    /// Seeds per training (the paper's 20 cases).
    #[arg(long, default_value_t = 20)]
    seeds: usize,
    /// Scale of every run's episode count (1: the paper's 1000 and 3000).
    #[arg(long, default_value_t = 1.0)]
    episodes_scale: f64,
    /// Worker threads (default: every core).
    #[arg(long)]
    threads: Option<usize>,
    /// Actions in each clip of Qp walking on the plain and the seesaw
    /// (MP4, 640 x 480); 0 films none.
    #[arg(long, default_value_t = 24)]
    clip_actions: usize,
    /// TOML design of every walking training (gait, grain, control
    /// interval...; for example `[grain]` with smaller actions), as `biped
    /// train --config` takes it; the reproduction's own flags (episodes,
    /// reward, terrain, hip lead, the learner) override it. Default:
    /// the default design.
    #[arg(long)]
    walk_config: Option<PathBuf>,
    /// Where the trainings run (on Slurm each seed of each training a task).
    #[command(flatten)]
    run: ExecutorArgs,
    /// Write the report from finished trainings only: an unfinished one
    /// is an error naming it (the Slurm executor's last job does this).
    #[arg(long)]
    report_only: bool,
}

/// The seesaw's gait for the paper's learner: the hips lead the stance
/// foot by 1 cm while the free foot swings. On the board's uphill half the
/// robot stands tilted back with it, its ZMP about 9 mm further back than
/// on the plain, and with the plain's gait (no lead) no seed learned the
/// board at the coarse design of the first walks (docs/MEASUREMENTS.md,
/// "The seesaw"). The default learner walks every terrain with one gait,
/// no lead.
const SEESAW_SHIFT_M: f64 = 0.01;

/// The gait's hip lead `learner`'s tables walk `terrain` with.
fn shift_for(learner: &str, terrain: &str) -> f64 {
    if terrain == "seesaw" && learner == "paper" {
        SEESAW_SHIFT_M
    } else {
        0.0
    }
}

/// One training of the reproduction: its directory name and parameters.
struct Training {
    name: &'static str,
    params: train::ParamArgs,
}

/// A figure of the report: the paper's number, the file, what it shows.
struct Figure {
    pub(super) number: &'static str,
    pub(super) file: String,
    pub(super) reading: String,
}

impl ReproduceArgs {
    fn episodes(&self, paper: usize) -> usize {
        ((paper as f64 * self.episodes_scale).round() as usize).max(1)
    }

    /// These arguments with `--walk-config` made absolute (Slurm tasks
    /// start elsewhere) and checked to make a walking configuration.
    fn with_walk_design_checked(&self) -> Result<ReproduceArgs> {
        let mut args = self.clone();
        if let Some(path) = &self.walk_config {
            let absolute = std::fs::canonicalize(path)
                .with_context(|| format!("--walk-config {}", path.display()))?;
            train::ParamArgs {
                config: Some(absolute.clone()),
                scenario: Some("walk".into()),
                ..train::ParamArgs::default()
            }
            .resolve()
            .with_context(|| format!("--walk-config {}", path.display()))?;
            args.walk_config = Some(absolute);
        }
        Ok(args)
    }

    fn trainings(&self) -> Vec<Training> {
        use train::ParamArgs;
        let (balance, walk) = (self.episodes(1000), self.episodes(3000));
        let common = |episodes: usize, scenario: &str, reward: &str| ParamArgs {
            scenario: Some(scenario.into()),
            reward: Some(reward.into()),
            episodes: Some(episodes),
            seeds: Some(self.seeds),
            ..ParamArgs::default()
        };
        let balancing = |payload_kg: Option<f64>| ParamArgs {
            payload_kg,
            ..common(balance, "balance", "continuous")
        };
        // Each terrain with its own gait, over the walking design.
        let walking_for = |episodes: usize,
                           learner: &str,
                           reward: &str,
                           terrain: &str,
                           init_q: Option<PathBuf>| {
            ParamArgs {
                config: self.walk_config.clone(),
                learner: Some(learner.into()),
                terrain: Some(terrain.into()),
                shift_m: Some(shift_for(learner, terrain)),
                init_q,
                ..common(episodes, "walk", reward)
            }
        };
        // The paper's learner, exactly.
        let walking = |reward: &str, terrain: &str, init_q: Option<PathBuf>| {
            walking_for(walk, "paper", reward, terrain, init_q)
        };
        // Not the paper's: this project's default learner, at its own
        // episode count (the `-default` trainings).
        let default_episodes = self.episodes(
            TrainConfig::defaults_for(
                learner::config::Scenario::Walk,
                learner::config::RewardKind::Continuous,
                Learner::Default,
            )
            .episodes,
        );
        let default_learner = |terrain: &str, init_q: Option<PathBuf>| {
            walking_for(default_episodes, "default", "continuous", terrain, init_q)
        };
        let training = |name, params| Training { name, params };
        vec![
            training("balance", balancing(None)),
            training("balance-payload", balancing(Some(0.2))),
            training("plain-discrete", walking("discrete", "plain", None)),
            training("plain-continuous", walking("continuous", "plain", None)),
            training("seesaw-discrete", walking("discrete", "seesaw", None)),
            training("seesaw-continuous", walking("continuous", "seesaw", None)),
            training(
                "seesaw-from-qp",
                walking("continuous", "seesaw", Some(self.qp())),
            ),
            training("plain-continuous-default", default_learner("plain", None)),
            training("seesaw-continuous-default", default_learner("seesaw", None)),
            training(
                "seesaw-from-qp-default",
                default_learner("seesaw", Some(self.qp_default())),
            ),
        ]
    }

    /// Qp: the first seed's table learned on the plain (continuous reward).
    fn qp(&self) -> PathBuf {
        self.out.join("plain-continuous/qtables/seed-0000.json")
    }

    /// Qp': Qp after learning on the seesaw.
    fn qp_prime(&self) -> PathBuf {
        self.out.join("seesaw-from-qp/qtables/seed-0000.json")
    }

    /// Qs: the first seed's table learned on the seesaw from scratch.
    fn qs(&self) -> PathBuf {
        self.out.join("seesaw-continuous/qtables/seed-0000.json")
    }

    /// Qs of the default learner's trainings.
    fn qs_default(&self) -> PathBuf {
        self.out
            .join("seesaw-continuous-default/qtables/seed-0000.json")
    }

    /// Qp of the default learner's trainings.
    fn qp_default(&self) -> PathBuf {
        self.out
            .join("plain-continuous-default/qtables/seed-0000.json")
    }

    /// Qp' of the default learner's trainings.
    fn qp_prime_default(&self) -> PathBuf {
        self.out
            .join("seesaw-from-qp-default/qtables/seed-0000.json")
    }
}

/// `biped reproduce`.
pub fn reproduce(args: &ReproduceArgs) -> Result<()> {
    if !(args.episodes_scale > 0.0 && args.episodes_scale <= 1.0) {
        bail!(
            "--episodes-scale {}: expected a factor in (0, 1]",
            args.episodes_scale
        );
    }
    if args.seeds == 0 {
        bail!("--seeds 0: expected at least one seed");
    }
    // Checked before anything is written.
    let args = &args.with_walk_design_checked()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if args.run.executor == Executor::Slurm && !args.report_only {
        return on_slurm::submit(args);
    }
    if args.report_only {
        on_slurm::check_trained(args)?;
    }
    let started = Instant::now();
    let mut figures = vec![calibration(&args.out)?];
    let mut runs = Runs::new();
    for training in args.trainings() {
        let dir = args.out.join(training.name);
        let state = if dir.join("summary.json").exists() {
            "finished: reusing it"
        } else if dir.exists() {
            "interrupted: resuming it"
        } else {
            "starting"
        };
        eprintln!(
            "reproduce: {} ({}): {state}",
            training.name,
            training.params.to_flags().join(" ")
        );
        train::train_in_process(&train::TrainArgs::resuming(
            dir.clone(),
            training.params,
            args.threads,
        ))?;
        runs.insert(training.name, RunSummary::read(&dir.join("summary.json"))?);
    }
    let walks = [
        ("qp-plain", args.qp(), "plain"),
        ("qp-seesaw", args.qp(), "seesaw"),
        ("qp-prime-plain", args.qp_prime(), "plain"),
        ("qs-seesaw", args.qs(), "seesaw"),
        ("qp-default-plain", args.qp_default(), "plain"),
        ("qp-default-seesaw", args.qp_default(), "seesaw"),
        ("qp-prime-default-plain", args.qp_prime_default(), "plain"),
        ("qs-default-seesaw", args.qs_default(), "seesaw"),
    ];
    let mut evals = Walks::new();
    for (name, table, terrain) in walks {
        let learner = if name.contains("default") {
            "default"
        } else {
            "paper"
        };
        let walk = train::EvalArgs {
            terrain: Some(terrain.into()),
            shift_m: Some(shift_for(learner, terrain)),
            steps: Some(300),
            json: true,
            ..train::EvalArgs::of_table(table)
        };
        evals.insert(name, train::evaluate(&walk)?);
    }
    let (floor, floor_figure) = exploration_floor(args)?;
    let (probe, probe_figure) = tolerance(args)?;
    figures.extend(training_figures(&runs));
    figures.extend([floor_figure, probe_figure]);
    let clips = clips(args)?;
    let elapsed = started.elapsed().as_secs_f64();
    let rows = comparison(&runs, &evals, &floor, &probe, args)?;
    // Each training's own time, summed over its seeds and over every
    // invocation that worked on it (a reused run takes none now).
    let training_s: f64 = runs.values().map(|s| s.seed_seconds_total).sum();
    let report = report_text(
        args,
        args.walk_config.as_deref(),
        &figures,
        &clips,
        &rows,
        elapsed,
        training_s,
    );
    write_atomic(&args.out.join("report.md"), report.as_bytes())?;
    let mut walks_json: serde_json::Map<String, Value> = evals
        .iter()
        .map(|(name, e)| (name.to_string(), e.json.clone()))
        .collect();
    walks_json.insert("exploration-floor".into(), serde_json::to_value(&floor)?);
    walks_json.insert("probe".into(), serde_json::to_value(&probe)?);
    let summary = json!({
        "seeds": args.seeds,
        "episodes_scale": args.episodes_scale,
        "walk_config": args.walk_config,
        "elapsed_s": elapsed,
        "training_seed_seconds": training_s,
        "machine": machine(),
        "headline": headline(&rows),
        "comparison": rows.iter().map(Row::to_json).collect::<Vec<_>>(),
        "runs": runs,
        "walks": walks_json,
    });
    write_atomic(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!(
        "reproduced in {:.0} s: {}\n  {}",
        elapsed,
        args.out.join("report.md").display(),
        headline(&rows)
    );
    Ok(())
}

/// The trainings' summaries, by run name.
type Runs = BTreeMap<&'static str, RunSummary>;

/// The tables' walks, by name.
type Walks = BTreeMap<&'static str, train::Evaluation>;

/// Clips of Qp walking greedily on the plain and the seesaw (Figure 24 as
/// video), each terrain with its own gait; a clip already in the directory
/// is kept.
fn clips(args: &ReproduceArgs) -> Result<Vec<String>> {
    if args.clip_actions == 0 {
        return Ok(Vec::new());
    }
    let qp = learner::qfile::QFile::load_any(&args.qp())?;
    let mut names = Vec::new();
    for terrain in ["plain", "seesaw"] {
        let mut file = qp.clone();
        file.config.gait.shift_m = shift_for("paper", terrain);
        let name = format!("qp-{terrain}.mp4");
        let out = args.out.join(&name);
        if !out.exists() {
            eprintln!("reproduce: filming {name}");
            let terrain: Terrain = terrain.parse().map_err(anyhow::Error::msg)?;
            let robot = Robot::load(&model_files(), &terrain, file.config.robot.clone())?;
            let options = render::RecordOptions {
                progress: false,
                ..render::RecordOptions::default()
            };
            render::replay_walk(&file, robot, args.clip_actions, &out, &options)?;
        }
        names.push(name);
    }
    Ok(names)
}

/// Figure 6: the 24 actions' ZMP shifts.
fn calibration(out: &Path) -> Result<Figure> {
    let file = "fig06_actions.png";
    let robot = Robot::load(&model_files(), &Terrain::Plain, RobotConfig::default())?;
    let shifts = sim::calibration::calibrate(&robot)?;
    plots::action_shifts(&out.join(file), &shifts)?;
    let worst = shifts
        .iter()
        .map(|s| s.direction_error_deg())
        .fold(0.0, f64::max);
    let (least, most) = shifts.iter().fold((f64::MAX, 0.0f64), |(lo, hi), s| {
        let d = s.distance() * 1e3;
        (lo.min(d), hi.max(d))
    });
    Ok(Figure {
        number: "6",
        file: file.into(),
        reading: format!(
            "every action moves the ZMP within {worst:.1} degrees of its direction, by {least:.0} to {most:.0} mm"
        ),
    })
}
