//! `biped reproduce`: every simulation experiment of the reference paper,
//! each a `biped train` or `biped eval` run under one directory, and a
//! report that sets our numbers beside the paper's.
//!
//! Runs already finished in the directory are reused and interrupted ones
//! resumed (each training runs with `--resume`), so the command can be
//! stopped and started again at any point.

use crate::commands::model_files;
use crate::summary::{self, RunSummary};
use crate::verdicts::{self, FloorWalk, Outcome, Verdict, Walked};
use crate::{plots, render, train};
use anyhow::{bail, Context, Result};
use clap::Parser;
use learner::qfile::write_atomic;
use robot::{Robot, RobotConfig, Terrain};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `biped reproduce`.
#[derive(clap::Args)]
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
}

#[derive(Parser)]
struct TrainCli {
    #[command(flatten)]
    args: train::TrainArgs,
}

#[derive(Parser)]
struct EvalCli {
    #[command(flatten)]
    args: train::EvalArgs,
}

/// Episodes, learning rate, eq. (5)'s temperature and the tables' initial
/// value of the trainings that depart from the paper's parameters (the
/// `-fast` ones).
const FAST_EPISODES: usize = 600;
const FAST_ALPHA: &str = "0.3";
const FAST_TEMPERATURE: &str = "40";
const FAST_INITIAL_Q: &str = "-2";

/// The seesaw's gait: the hips lead the stance foot by 1 cm while the free
/// foot swings. On the board's uphill half the robot stands tilted back
/// with it, its ZMP about 9 mm further back than on the plain, and with the
/// plain's gait (no lead) no seed learned the board (see the README).
const SEESAW_SHIFT_M: &str = "0.01";

/// The gait's hip lead each terrain is walked with, whichever table walks it.
fn shift_for(terrain: &str) -> &'static str {
    if terrain == "seesaw" {
        SEESAW_SHIFT_M
    } else {
        "0"
    }
}

/// One training of the reproduction: its directory name and flags.
struct Training {
    name: &'static str,
    flags: Vec<String>,
}

/// A figure of the report: the paper's number, the file, what it shows.
struct Figure {
    number: &'static str,
    file: String,
    reading: String,
}

impl ReproduceArgs {
    fn episodes(&self, paper: usize) -> usize {
        ((paper as f64 * self.episodes_scale).round() as usize).max(1)
    }

    fn trainings(&self) -> Vec<Training> {
        let (balance, walk) = (self.episodes(1000), self.episodes(3000));
        let common = |episodes: usize, extra: &[&str]| -> Vec<String> {
            let mut flags: Vec<String> = [
                "--episodes",
                &episodes.to_string(),
                "--seeds",
                &self.seeds.to_string(),
            ]
            .iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect();
            if let Some(threads) = self.threads {
                flags.extend(["--threads".into(), threads.to_string()]);
            }
            flags
        };
        let qp = self.qp().display().to_string();
        let balancing = |extra: &[&str]| {
            let flags = [
                &["--scenario", "balance", "--reward", "continuous"][..],
                extra,
            ]
            .concat();
            common(balance, &flags)
        };
        // Each terrain with its own gait.
        let walking_for = |episodes: usize, reward: &str, terrain: &str, extra: &[&str]| {
            let flags = [
                &[
                    "--scenario",
                    "walk",
                    "--reward",
                    reward,
                    "--terrain",
                    terrain,
                    "--shift-m",
                    shift_for(terrain),
                ][..],
                extra,
            ]
            .concat();
            common(episodes, &flags)
        };
        let walking =
            |reward: &str, terrain: &str, extra: &[&str]| walking_for(walk, reward, terrain, extra);
        // Not the paper's: exploration all but gone by episode 300, a
        // gentler learning rate, and untried actions valued below the ones
        // seen to walk, which make the plain stable.
        let fast = |terrain: &str, extra: &[&str]| {
            let schedule = [
                "--alpha",
                FAST_ALPHA,
                "--temperature",
                FAST_TEMPERATURE,
                "--initial-q",
                FAST_INITIAL_Q,
            ];
            let flags = [&schedule[..], extra].concat();
            walking_for(self.episodes(FAST_EPISODES), "continuous", terrain, &flags)
        };
        let qp_fast = self.qp_fast().display().to_string();
        let training = |name, flags| Training { name, flags };
        vec![
            training("balance", balancing(&[])),
            training("balance-payload", balancing(&["--payload-kg", "0.2"])),
            training("plain-discrete", walking("discrete", "plain", &[])),
            training("plain-continuous", walking("continuous", "plain", &[])),
            training("seesaw-discrete", walking("discrete", "seesaw", &[])),
            training("seesaw-continuous", walking("continuous", "seesaw", &[])),
            training(
                "seesaw-from-qp",
                walking("continuous", "seesaw", &["--init-q", &qp]),
            ),
            training("plain-continuous-fast", fast("plain", &[])),
            training("seesaw-continuous-fast", fast("seesaw", &[])),
            training(
                "seesaw-from-qp-fast",
                fast("seesaw", &["--init-q", &qp_fast]),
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

    /// Qs of the fast trainings.
    fn qs_fast(&self) -> PathBuf {
        self.out
            .join("seesaw-continuous-fast/qtables/seed-0000.json")
    }

    /// Qp of the fast trainings.
    fn qp_fast(&self) -> PathBuf {
        self.out
            .join("plain-continuous-fast/qtables/seed-0000.json")
    }

    /// Qp' of the fast trainings.
    fn qp_prime_fast(&self) -> PathBuf {
        self.out.join("seesaw-from-qp-fast/qtables/seed-0000.json")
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
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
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
            training.flags.join(" ")
        );
        let argv = [
            "train",
            "--resume",
            "--out",
            dir.to_str().context("a UTF-8 --out")?,
        ]
        .into_iter()
        .map(String::from)
        .chain(training.flags);
        let cli = TrainCli::try_parse_from(argv).map_err(|e| anyhow::anyhow!("{e}"))?;
        train::train(&cli.args)?;
        runs.insert(training.name, RunSummary::read(&dir.join("summary.json"))?);
    }
    let walks = [
        ("qp-plain", args.qp(), "plain"),
        ("qp-seesaw", args.qp(), "seesaw"),
        ("qp-prime-plain", args.qp_prime(), "plain"),
        ("qs-seesaw", args.qs(), "seesaw"),
        ("qp-fast-plain", args.qp_fast(), "plain"),
        ("qp-fast-seesaw", args.qp_fast(), "seesaw"),
        ("qp-prime-fast-plain", args.qp_prime_fast(), "plain"),
        ("qs-fast-seesaw", args.qs_fast(), "seesaw"),
    ];
    let mut evals = Walks::new();
    for (name, table, terrain) in walks {
        let argv = [
            "eval",
            "--q",
            table.to_str().context("a UTF-8 path")?,
            "--terrain",
            terrain,
            "--shift-m",
            shift_for(terrain),
            "--steps",
            "300",
            "--json",
        ];
        let cli = EvalCli::try_parse_from(argv).map_err(|e| anyhow::anyhow!("{e}"))?;
        evals.insert(name, train::evaluate(&cli.args)?);
    }
    let (floor, floor_figure) = exploration_floor(args)?;
    figures.extend(training_figures(&runs));
    figures.push(floor_figure);
    let clips = clips(args)?;
    let elapsed = started.elapsed().as_secs_f64();
    let rows = comparison(&runs, &evals, &floor, args)?;
    // Each training's own time, summed over its seeds and over every
    // invocation that worked on it (a reused run takes none now).
    let training_s: f64 = runs.values().map(|s| s.seed_seconds_total).sum();
    let report = report_text(args, &figures, &clips, &rows, elapsed, training_s);
    write_atomic(&args.out.join("report.md"), report.as_bytes())?;
    let mut walks_json: serde_json::Map<String, Value> = evals
        .iter()
        .map(|(name, e)| (name.to_string(), e.json.clone()))
        .collect();
    walks_json.insert("exploration-floor".into(), serde_json::to_value(&floor)?);
    let summary = json!({
        "seeds": args.seeds,
        "episodes_scale": args.episodes_scale,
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

/// The labels of the exploration floor's two rates the verdicts read (as
/// [`paper_exploration_rates`] names them).
const DISCRETE_RATE: &str = "discrete reward";
const LATE_RATE: &str = "eq. 5, episode 2200";

/// The exploration rates the paper's walking runs learn under: the
/// discrete reward's constant epsilon, and eq. (5)'s late in a continuous
/// run, when the paper's runs are stable; then one below them all.
fn paper_exploration_rates() -> Vec<(f64, String)> {
    use learner::config::{RewardKind, Scenario, TrainConfig};
    let schedule = |reward| TrainConfig::defaults_for(Scenario::Walk, reward).schedule();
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
struct ExplorationFloor {
    /// The table walked.
    table: PathBuf,
    /// Walks per rate.
    episodes: usize,
    /// One entry per rate.
    walks: Vec<FloorWalk>,
}

/// The exploration floor: Qp of the fast trainings (a table that walks the
/// plain stably) walked with the paper's exploration rates mixed in. A
/// training cannot fall less often than its own greedy walk does under the
/// random actions it takes, so this is the lowest fall rate the paper's
/// schedules allow. Kept in `exploration-floor.json` and reused.
fn exploration_floor(args: &ReproduceArgs) -> Result<(ExplorationFloor, Figure)> {
    let file = args.out.join("exploration-floor.json");
    let episodes = args.episodes(100);
    let table = args.qp_fast();
    let kept = if file.exists() {
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("reading {}", file.display()))?;
        let floor: ExplorationFloor = serde_json::from_str(&text)
            .with_context(|| format!("{}: not an exploration floor", file.display()))?;
        Some(floor).filter(|f| f.episodes == episodes)
    } else {
        None
    };
    let floor = match kept {
        Some(floor) => floor,
        None => {
            eprintln!("reproduce: the exploration floor ({episodes} walks per rate)");
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads.unwrap_or(0))
                .build()?;
            let rates = paper_exploration_rates();
            let walks: Vec<FloorWalk> = pool.install(|| {
                use rayon::prelude::*;
                rates
                    .par_iter()
                    .map(|(epsilon, label)| -> Result<FloorWalk> {
                        let argv = [
                            "eval",
                            "--q",
                            table.to_str().context("a UTF-8 path")?,
                            "--terrain",
                            "plain",
                            "--shift-m",
                            shift_for("plain"),
                            "--episodes",
                            &episodes.to_string(),
                            "--epsilon",
                            &epsilon.to_string(),
                            "--json",
                        ];
                        let cli =
                            EvalCli::try_parse_from(argv).map_err(|e| anyhow::anyhow!("{e}"))?;
                        let walks = train::evaluate(&cli.args)?.episodes;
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
        &format!("Qp (fast exploration) on the plain, epsilon-greedy: {episodes} walks per rate"),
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
            "the fast Qp walked on the plain with random actions mixed in falls in {reading}; the comparison's row says whether that table walks greedily at all"
        ),
    };
    Ok((floor, figure))
}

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
        file.config.gait.shift_m = shift_for(terrain).parse()?;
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
    let shifts = robot::actions::calibrate(&robot)?;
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

/// The figures of the training runs, named by the paper's numbers.
fn training_figures(runs: &Runs) -> Vec<Figure> {
    let entries: [(&str, &str, &str); 21] = [
        ("15", "balance", "zmp_all_episodes.png"),
        ("16", "balance", "zmp_last_5_episodes.png"),
        ("17", "balance-payload", "zmp_all_episodes.png"),
        ("18", "balance-payload", "zmp_last_5_episodes.png"),
        ("19", "plain-discrete", "learning_curve.png"),
        ("20, 21", "plain-continuous", "learning_curve.png"),
        ("22", "seesaw-discrete", "learning_curve.png"),
        ("23", "seesaw-continuous", "learning_curve.png"),
        ("25, 26", "seesaw-from-qp", "learning_curve.png"),
        ("19 (greedy)", "plain-discrete", "greedy_checks.png"),
        ("20, 21 (greedy)", "plain-continuous", "greedy_checks.png"),
        ("22 (greedy)", "seesaw-discrete", "greedy_checks.png"),
        ("23 (greedy)", "seesaw-continuous", "greedy_checks.png"),
        ("25, 26 (greedy)", "seesaw-from-qp", "greedy_checks.png"),
        (
            "20, 21 (fast exploration)",
            "plain-continuous-fast",
            "learning_curve.png",
        ),
        (
            "20, 21 (fast exploration, greedy)",
            "plain-continuous-fast",
            "greedy_checks.png",
        ),
        (
            "23 (fast exploration)",
            "seesaw-continuous-fast",
            "learning_curve.png",
        ),
        (
            "23 (fast exploration, greedy)",
            "seesaw-continuous-fast",
            "greedy_checks.png",
        ),
        (
            "25, 26 (fast exploration)",
            "seesaw-from-qp-fast",
            "learning_curve.png",
        ),
        (
            "25, 26 (fast exploration, greedy)",
            "seesaw-from-qp-fast",
            "greedy_checks.png",
        ),
        ("15-18 (curve)", "balance", "learning_curve.png"),
    ];
    let or_dash = |v: Option<f64>, digits: usize| v.map_or("-".into(), |v| format!("{v:.digits$}"));
    entries
        .iter()
        .map(|&(number, run, file)| {
            let summary = &runs[run];
            let mean = &summary.mean;
            let reading = if run.starts_with("balance") {
                format!(
                    "last 100 episodes: {:.1} falls, {:.2} of the steps after reaching the centre spent in it (an episode never reaching it counting 0)",
                    mean.last.falls_last_100, mean.last.stay_fraction_last_100
                )
            } else if file.starts_with("greedy") {
                format!(
                    "the greedy policy of each seed every {} episodes: {} of the seeds walk every later check (from episode {} on average); last check {} actions, {} m",
                    summary.greedy_check_every.unwrap_or(0),
                    mean.seeds_greedy_stable.unwrap_or(0),
                    or_dash(mean.greedy_stable_from, 0),
                    or_dash(mean.greedy_last_steps, 0),
                    or_dash(mean.greedy_last_distance_m, 2)
                )
            } else {
                format!(
                    "last 100 episodes (exploring): {:.1} falls, {} m per episode; {} of the seeds stable and walking",
                    mean.last.falls_last_100,
                    or_dash(mean.walk.distance_last_100_m, 2),
                    mean.seeds_stable_walking.unwrap_or(0)
                )
            };
            Figure {
                number,
                file: format!("{run}/{file}"),
                reading,
            }
        })
        .collect()
}

/// A line of the comparison: a claim of the paper (or this project's
/// check of one) or a control, and its verdict.
struct Row {
    claim: &'static str,
    paper: String,
    verdict: Verdict,
    /// Whether only learning can make it hold (a claim); a control holds
    /// without it, and shows the claims are not free.
    needs_learning: bool,
    /// Whether the runs behind it use the paper's own parameters.
    paper_parameters: bool,
}

impl Row {
    fn to_json(&self) -> Value {
        json!({
            "claim": self.claim,
            "paper": self.paper,
            "ours": self.verdict.ours,
            "reproduced": self.verdict.holds(),
            "outcome": self.verdict.outcome,
            "why": self.verdict.criterion,
            "p_value": self.verdict.p_value,
            "needs_learning": self.needs_learning,
            "paper_parameters": self.paper_parameters,
        })
    }
}

/// The report's first line: how many claims and controls hold.
fn headline(rows: &[Row]) -> String {
    let count = |keep: &dyn Fn(&Row) -> bool| {
        let of: Vec<&Row> = rows.iter().filter(|r| keep(r)).collect();
        (of.iter().filter(|r| r.verdict.holds()).count(), of.len())
    };
    let (k, n) = count(&|r| r.needs_learning && r.paper_parameters);
    let (m, j) = count(&|r| !r.needs_learning);
    let (f, g) = count(&|r| r.needs_learning && !r.paper_parameters);
    format!(
        "{k} of {n} claims reproduced with the paper's parameters; {m} of {j} controls hold; {f} of {g} claims reproduced with the fast schedule (not the paper's parameters)"
    )
}

fn comparison(
    runs: &Runs,
    evals: &Walks,
    floor: &ExplorationFloor,
    args: &ReproduceArgs,
) -> Result<Vec<Row>> {
    let scale = args.episodes_scale;
    let walk = |name: &str| -> Result<Walked> {
        let evaluation = &evals[name];
        evaluation
            .episodes
            .first()
            .and_then(|record| Walked::of(record, evaluation.config.gait.step_m))
            .with_context(|| format!("the walk `{name}` has no walking episode"))
    };
    let claim = |claim, paper: &str, verdict, paper_parameters| Row {
        claim,
        paper: paper.into(),
        verdict,
        needs_learning: true,
        paper_parameters,
    };
    let control = |claim, verdict| Row {
        claim,
        paper: "-".into(),
        verdict,
        needs_learning: false,
        paper_parameters: true,
    };
    Ok(vec![
        claim(
            "One-leg balance (Figs. 15, 16)",
            "the ZMP kept in the central area after 1000 episodes",
            verdicts::balance(&runs["balance"]),
            true,
        ),
        claim(
            "One-leg balance carrying 200 g (Figs. 17, 18)",
            "the ZMP kept in the central area after 1000 episodes",
            verdicts::balance(&runs["balance-payload"]),
            true,
        ),
        claim(
            "Plain, continuous reward: stable walking (Figs. 19-21)",
            "about 2200 episodes",
            verdicts::stable_walking(&runs["plain-continuous"], 2200.0, scale),
            true,
        ),
        claim(
            "Plain, discrete reward: stable walking (Figs. 19-21)",
            "about 2600 episodes",
            verdicts::stable_walking(&runs["plain-discrete"], 2600.0, scale),
            true,
        ),
        claim(
            "Continuous reward learns faster than discrete",
            "2200 against 2600 episodes",
            verdicts::earlier(&runs["plain-continuous"], &runs["plain-discrete"]),
            true,
        ),
        claim(
            "Walking speed after learning on the plain",
            "approaching 0.9 m/min",
            verdicts::walking_speed(&runs["plain-continuous"]),
            true,
        ),
        claim(
            "The seesaw tilts under the walking robot (its own table, seed 0)",
            "about 2.5 degrees",
            verdicts::seesaw_tilt(&walk("qs-seesaw")?),
            true,
        ),
        claim(
            "Seesaw from scratch: stable walking (Figs. 22, 23)",
            "about 2800 episodes",
            verdicts::stable_walking(&runs["seesaw-continuous"], 2800.0, scale),
            true,
        ),
        claim(
            "Qp walks the plain and falls on the seesaw (Fig. 24)",
            "1 m in about 300 steps on the plain; falls after about 30 on the seesaw",
            verdicts::qp_transfer(&walk("qp-plain")?, &walk("qp-seesaw")?),
            true,
        ),
        claim(
            "The seesaw learned from Qp is stable earlier than from scratch (Figs. 25, 26)",
            "faster from Qp",
            verdicts::earlier(&runs["seesaw-from-qp"], &runs["seesaw-continuous"]),
            true,
        ),
        claim(
            "Qp' still walks the plain (Fig. 27)",
            "nothing forgotten",
            verdicts::qp_prime_walks(&walk("qp-prime-plain")?),
            true,
        ),
        claim(
            "Plain, fast schedule: stable walking",
            "about 2200 episodes",
            verdicts::stable_walking(&runs["plain-continuous-fast"], 2200.0, scale),
            false,
        ),
        claim(
            "A stable table under the paper's exploration (this project's check of the stable rows; the fast Qp)",
            "at most 2% falls while exploring, from episode 2200 (continuous) and 2600 (discrete)",
            verdicts::exploration_floor(&walk("qp-fast-plain")?, &floor.walks, &[LATE_RATE, DISCRETE_RATE]),
            false,
        ),
        claim(
            "Walking speed, fast schedule",
            "approaching 0.9 m/min",
            verdicts::walking_speed(&runs["plain-continuous-fast"]),
            false,
        ),
        claim(
            "The seesaw tilts under the walking robot, fast schedule",
            "about 2.5 degrees",
            verdicts::seesaw_tilt(&walk("qs-fast-seesaw")?),
            false,
        ),
        claim(
            "Seesaw from scratch, fast schedule: stable walking",
            "about 2800 episodes",
            verdicts::stable_walking(&runs["seesaw-continuous-fast"], 2800.0, scale),
            false,
        ),
        claim(
            "Qp walks the plain and falls on the seesaw, fast schedule",
            "1 m in about 300 steps on the plain; falls after about 30 on the seesaw",
            verdicts::qp_transfer(&walk("qp-fast-plain")?, &walk("qp-fast-seesaw")?),
            false,
        ),
        claim(
            "The seesaw from Qp is stable earlier than from scratch, fast schedule",
            "faster from Qp",
            verdicts::earlier(&runs["seesaw-from-qp-fast"], &runs["seesaw-continuous-fast"]),
            false,
        ),
        claim(
            "Qp' still walks the plain, fast schedule",
            "nothing forgotten",
            verdicts::qp_prime_walks(&walk("qp-prime-fast-plain")?),
            false,
        ),
        control(
            "The scripted gait alone falls",
            verdicts::open_loop_falls(&runs["plain-continuous"]),
        ),
        control(
            "A random policy does not balance on one leg",
            verdicts::random_balance_falls(&runs["balance"]),
        ),
    ])
}

/// The CPU and core count of this machine.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores")
}

fn report_text(
    args: &ReproduceArgs,
    figures: &[Figure],
    clips: &[String],
    rows: &[Row],
    elapsed: f64,
    training_s: f64,
) -> String {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut text = format!(
        "# Reproduction of Hwang, Lin, Li (2015), simulation section\n\n\
         **{}.**\n\n\
         {} per training, episodes scaled by {} (1: the paper's 1000 and 3000), on {}. \
         The trainings took {:.0} s of one core per seed, summed over seeds and over every \
         invocation that worked on them (about {:.1} h of wall time on {} threads); this \
         invocation ran {:.0} s.\n\n\
         A claim needs learning: an untrained table fails it. A control holds without \
         learning and shows what the claims are measured against.\n",
        headline(rows),
        plots::seeds(args.seeds),
        args.episodes_scale,
        machine(),
        training_s,
        training_s / threads as f64 / 3600.0,
        threads,
        elapsed
    );
    let sections = [
        ("Claims, with the paper's parameters", true, true),
        (
            "Claims, with the fast schedule (not the paper's: exploration all but gone by episode 300 with T = 40, alpha 0.3, tables starting at -2)",
            true,
            false,
        ),
        ("Controls", false, true),
    ];
    for (title, needs_learning, paper_parameters) in sections {
        let keep =
            |r: &&Row| r.needs_learning == needs_learning && r.paper_parameters == paper_parameters;
        text += &format!(
            "\n## {title}\n\n| claim | paper | ours (mean ± spread over seeds) | verdict |\n|---|---|---|---|\n"
        );
        for row in rows.iter().filter(keep) {
            let (yes, no) = if row.needs_learning {
                ("reproduced", "not reproduced")
            } else {
                ("holds", "does not hold")
            };
            let verdict = match row.verdict.outcome {
                Outcome::Holds => yes.to_string(),
                Outcome::Fails => format!("{no}: {}", row.verdict.criterion),
                Outcome::TooFewSeeds => format!("too few seeds: {}", row.verdict.criterion),
            };
            text += &format!(
                "| {} | {} | {} | {verdict} |\n",
                row.claim, row.paper, row.verdict.ours
            );
        }
    }
    if !clips.is_empty() {
        text += &format!(
            "\n## Clips\n\nQp (the plain's table, seed 0) walking greedily for {} actions: {}.\n",
            args.clip_actions,
            clips
                .iter()
                .map(|c| format!("[{c}]({c})"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    text += "\n## Figures\n\n";
    for figure in figures {
        text += &format!(
            "### Figure {}\n\n![Figure {}]({})\n\n{}\n\n",
            figure.number, figure.number, figure.file, figure.reading
        );
    }
    text
}
