//! `biped reproduce`: every simulation experiment of the reference paper,
//! each a `biped train` or `biped eval` run under one directory, and a
//! report that sets our numbers beside the paper's.
//!
//! Runs already finished in the directory are reused and interrupted ones
//! resumed (each training runs with `--resume`), so the command can be
//! stopped and started again at any point.

use crate::commands::model_files;
use crate::{plots, render, train};
use anyhow::{bail, Context, Result};
use clap::Parser;
use learner::qfile::write_atomic;
use robot::{Robot, RobotConfig, Terrain};
use serde_json::{json, Value};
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
    let mut summaries = serde_json::Map::new();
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
        let summary: Value = read_json(&dir.join("summary.json"))?;
        summaries.insert(training.name.into(), summary);
    }
    let walks = [
        ("qp-plain", args.qp(), "plain"),
        ("qp-seesaw", args.qp(), "seesaw"),
        ("qp-prime-plain", args.qp_prime(), "plain"),
        ("qp-fast-plain", args.qp_fast(), "plain"),
        ("qp-fast-seesaw", args.qp_fast(), "seesaw"),
        ("qp-prime-fast-plain", args.qp_prime_fast(), "plain"),
    ];
    let mut evals = serde_json::Map::new();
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
        let (value, _) = train::evaluate(&cli.args)?;
        evals.insert(name.into(), value);
    }
    let (floor, floor_figure) = exploration_floor(args)?;
    evals.insert("exploration-floor".into(), floor);
    figures.extend(training_figures(&summaries));
    figures.push(floor_figure);
    let clips = clips(args)?;
    let elapsed = started.elapsed().as_secs_f64();
    let rows = comparison(&summaries, &evals, args);
    // Each training's own time, summed over its seeds and over every
    // invocation that worked on it (a reused run takes none now).
    let training_s: f64 = summaries
        .values()
        .filter_map(|s| s["seed_seconds_total"].as_f64())
        .sum();
    let report = report_text(args, &figures, &clips, &rows, elapsed, training_s);
    write_atomic(&args.out.join("report.md"), report.as_bytes())?;
    let summary = json!({
        "seeds": args.seeds,
        "episodes_scale": args.episodes_scale,
        "elapsed_s": elapsed,
        "training_seed_seconds": training_s,
        "machine": machine(),
        "comparison": rows.iter().map(Row::to_json).collect::<Vec<_>>(),
        "runs": summaries,
        "walks": evals,
    });
    write_atomic(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!(
        "reproduced in {:.0} s: {}",
        elapsed,
        args.out.join("report.md").display()
    );
    Ok(())
}

/// The labels of the exploration floor's two rates the verdicts read (as
/// [`paper_exploration_rates`] names them).
const DISCRETE_RATE: &str = "discrete reward";
const LATE_RATE: &str = "eq. 5, episode 2200";

/// The percentage of falls and the epsilon of the exploration floor's walk
/// at the rate labelled `label` (NaN when missing).
fn floor_walk(floor: &Value, label: &str) -> (f64, f64) {
    floor["walks"]
        .as_array()
        .and_then(|walks| walks.iter().find(|w| w["label"] == label))
        .map_or((f64::NAN, f64::NAN), |w| {
            (
                w["falls_percent"].as_f64().unwrap_or(f64::NAN),
                w["epsilon"].as_f64().unwrap_or(f64::NAN),
            )
        })
}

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

/// The exploration floor: Qp of the fast trainings (a table that walks the
/// plain stably) walked with the paper's exploration rates mixed in. A
/// training cannot fall less often than its own greedy walk does under the
/// random actions it takes, so this is the lowest fall rate the paper's
/// schedules allow. Kept in `exploration-floor.json` and reused.
fn exploration_floor(args: &ReproduceArgs) -> Result<(Value, Figure)> {
    let file = args.out.join("exploration-floor.json");
    let episodes = args.episodes(100);
    let table = args.qp_fast();
    let kept = file
        .exists()
        .then(|| read_json(&file))
        .transpose()?
        .filter(|v| v["episodes"] == json!(episodes));
    let value = match kept {
        Some(value) => value,
        None => {
            eprintln!("reproduce: the exploration floor ({episodes} walks per rate)");
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(args.threads.unwrap_or(0))
                .build()?;
            let rates = paper_exploration_rates();
            let walks: Vec<Value> = pool.install(|| {
                use rayon::prelude::*;
                rates
                    .par_iter()
                    .map(|(epsilon, label)| -> Result<Value> {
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
                        let (walk, _) = train::evaluate(&cli.args)?;
                        let falls = walk["falls"].as_u64().unwrap_or(0);
                        Ok(json!({
                            "epsilon": epsilon,
                            "label": label,
                            "falls": falls,
                            "falls_percent": 100.0 * falls as f64 / episodes as f64,
                            "distance_m": walk["distance_m"],
                        }))
                    })
                    .collect::<Result<_>>()
            })?;
            let value = json!({"table": table, "episodes": episodes, "walks": walks});
            write_atomic(&file, serde_json::to_string_pretty(&value)?.as_bytes())?;
            value
        }
    };
    let points: Vec<plots::FloorPoint> = value["walks"]
        .as_array()
        .context("exploration-floor.json: expected a list \"walks\"")?
        .iter()
        .map(|w| plots::FloorPoint {
            epsilon: w["epsilon"].as_f64().unwrap_or(f64::NAN),
            falls_percent: w["falls_percent"].as_f64().unwrap_or(f64::NAN),
            label: w["label"].as_str().unwrap_or("").into(),
        })
        .collect();
    plots::exploration_floor(
        &args.out.join("exploration-floor.png"),
        &format!("Qp (fast exploration) on the plain, epsilon-greedy: {episodes} walks per rate"),
        &points,
    )?;
    let figure = Figure {
        number: "- (exploration floor)",
        file: "exploration-floor.png".into(),
        reading: {
            let ((discrete, _), (late, _)) = (
                floor_walk(&value, DISCRETE_RATE),
                floor_walk(&value, LATE_RATE),
            );
            let verdict = if discrete.max(late) > 2.0 {
                "above the 2% a stable run may fall, so exploration alone keeps those runs unstable"
            } else {
                "within the 2% a stable run may fall"
            };
            format!(
                "a table that walks the plain stably falls in {discrete:.0}% of its episodes with the discrete reward's epsilon and {late:.0}% with eq. 5's at episode 2200: {verdict}"
            )
        },
    };
    Ok((value, figure))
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

fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))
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
fn training_figures(summaries: &serde_json::Map<String, Value>) -> Vec<Figure> {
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
    entries
        .iter()
        .map(|&(number, run, file)| {
            let mean = &summaries[run]["mean"];
            let reading = if run.starts_with("balance") {
                format!(
                    "last 100 episodes: {:.1} falls, {:.2} of the steps in the centre",
                    mean["falls_last_100"].as_f64().unwrap_or(f64::NAN),
                    mean["stay_fraction_last_100"].as_f64().unwrap_or(f64::NAN)
                )
            } else if file.starts_with("greedy") {
                format!(
                    "the greedy policy of each seed every {} episodes: {} of the seeds walk every later check (from episode {} on average); last check {:.0} actions, {:.2} m",
                    summaries[run]["greedy_check_every"],
                    mean["seeds_greedy_stable"],
                    episodes_or_never(mean["greedy_stable_from"].as_f64().unwrap_or(f64::NAN)),
                    mean["greedy_last_steps"].as_f64().unwrap_or(f64::NAN),
                    mean["greedy_last_distance_m"].as_f64().unwrap_or(f64::NAN)
                )
            } else {
                format!(
                    "last 100 episodes (exploring): {:.1} falls, {:.2} m per episode; {} of the seeds stable",
                    mean["falls_last_100"].as_f64().unwrap_or(f64::NAN),
                    mean["distance_last_100_m"].as_f64().unwrap_or(f64::NAN),
                    mean["seeds_stable"]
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

/// A line of the comparison table.
struct Row {
    claim: &'static str,
    paper: String,
    ours: String,
    reproduced: bool,
    why: String,
}

impl Row {
    fn to_json(&self) -> Value {
        json!({"claim": self.claim, "paper": self.paper, "ours": self.ours, "reproduced": self.reproduced, "why": self.why})
    }
}

/// Mean and standard deviation over seeds of a per-seed field (nulls skipped),
/// with how many seeds had a value.
fn spread(summary: &Value, key: &str) -> (f64, f64, usize) {
    let values: Vec<f64> = summary["per_seed"]
        .as_array()
        .map(|rows| rows.iter().filter_map(|r| r[key].as_f64()).collect())
        .unwrap_or_default();
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    (mean, var.sqrt(), n)
}

fn comparison(
    runs: &serde_json::Map<String, Value>,
    walks: &serde_json::Map<String, Value>,
    args: &ReproduceArgs,
) -> Vec<Row> {
    let scale = args.episodes_scale;
    let seeds = args.seeds;
    let balance_row = |claim, run: &str| {
        let (stay, stay_sd, _) = spread(&runs[run], "stay_fraction_last_100");
        let max_falls = runs[run]["mean"]["falls_last_100_max"]
            .as_f64()
            .unwrap_or(f64::NAN);
        Row {
            claim,
            paper: "the ZMP kept in the central area after 1000 episodes".into(),
            ours: format!("stay {stay:.3} ± {stay_sd:.3}; at most {max_falls} falls in a seed's last 100"),
            reproduced: stay >= 0.95 && max_falls <= 1.0,
            why: "reproduced when the mean stay is at least 0.95 and no seed falls more than once in its last 100 episodes".into(),
        }
    };
    let stable = |run: &str| spread(&runs[run], "episodes_to_stable");
    // The mean episode of stability with a seed never stable counted as
    // stable at the run's last episode: the most favourable value it could
    // have, so a run that beats it beats the run however late those seeds
    // would have got there.
    let stable_at_best = |run: &str| {
        let episodes = runs[run]["episodes"].as_f64().unwrap_or(f64::NAN);
        let values: Vec<f64> = runs[run]["per_seed"]
            .as_array()
            .map(|rows| {
                let at = |r: &Value| r["episodes_to_stable"].as_f64().unwrap_or(episodes);
                rows.iter().map(at).collect()
            })
            .unwrap_or_default();
        let (_, _, n) = stable(run);
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        (mean, format!("{mean:.0} ({n} of {} stable)", values.len()))
    };
    let earlier_row = |claim, paper: &str, earlier: &str, later: &str| {
        let ((a, a_text), (b, b_text)) = (stable_at_best(earlier), stable_at_best(later));
        Row {
            claim,
            paper: paper.into(),
            ours: format!("{a_text} against {b_text} episodes"),
            reproduced: a < b,
            why: "reproduced when the first run's mean episode of stability is the smaller, a seed never stable counted at the run's last episode".into(),
        }
    };
    let stable_row = |claim, run: &str, paper: f64| {
        let (mean, sd, n) = stable(run);
        let (greedy, greedy_sd, greedy_n) = spread(&runs[run], "greedy_stable_from");
        let falls = runs[run]["mean"]["falls_last_100"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let limit = paper * scale;
        let episodes = runs[run]["episodes"].as_u64().unwrap_or(0);
        let exploring = if n == 0 {
            format!("no seed stable in {episodes} episodes (last 100: {falls:.0} falls)")
        } else {
            let walking = &runs[run]["mean"]["seeds_stable_walking"];
            format!("{mean:.0} ± {sd:.0} episodes ({n} of {seeds} seeds stable, {walking} of them walking)")
        };
        let greedy = if greedy_n == 0 {
            "no seed's greedy policy walks every later check".to_string()
        } else {
            format!("greedy policy walks from {greedy:.0} ± {greedy_sd:.0} ({greedy_n} of {seeds} seeds)")
        };
        Row {
            claim,
            paper: format!("about {paper:.0} episodes"),
            ours: format!("{exploring}; {greedy}"),
            reproduced: n == seeds && mean <= limit,
            why: format!(
                "reproduced when every seed becomes stable (at most 2 falls in every later 100 episodes, exploration included), on average by episode {limit:.0}"
            ),
        }
    };
    let walk = |name: &str, key: &str| walks[name][key].clone();
    let (speed, speed_sd, _) = spread(&runs["plain-continuous"], "speed_m_per_min");
    let (fast_speed, fast_speed_sd, _) = spread(&runs["plain-continuous-fast"], "speed_m_per_min");
    let open_falls = runs["plain-continuous"]["open_loop"]["falls_last_100"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let window = runs["plain-continuous"]["window_episodes"]
        .as_f64()
        .unwrap_or(100.0);
    let tilt = runs["seesaw-continuous"]["mean"]["max_board_tilt_deg"]
        .as_f64()
        .unwrap_or(0.0);
    let qp_on_seesaw_row = |claim, qp_plain: &str, qp_seesaw: &str| {
        let fell = walk(qp_seesaw, "fell").as_bool().unwrap_or(false);
        let steps = walk(qp_seesaw, "steps").as_u64().unwrap_or(u64::MAX);
        Row {
            claim,
            paper: "falls after about 30 steps; walks 1 m in about 300 steps on the plain".into(),
            ours: format!(
                "seesaw: {steps} steps, fell {fell}; plain: {} steps, {:.2} m, fell {}",
                walk(qp_plain, "steps"),
                walk(qp_plain, "distance_m").as_f64().unwrap_or(f64::NAN),
                walk(qp_plain, "fell")
            ),
            reproduced: fell && steps <= 100,
            why: "reproduced when the plain's table falls on the seesaw within 100 steps".into(),
        }
    };
    let qp_prime_row = |claim, qp_prime_plain: &str| {
        let fell = walk(qp_prime_plain, "fell").as_bool().unwrap_or(true);
        Row {
            claim,
            paper: "nothing forgotten".into(),
            ours: format!(
                "{} steps, {:.2} m, fell {fell}",
                walk(qp_prime_plain, "steps"),
                walk(qp_prime_plain, "distance_m")
                    .as_f64()
                    .unwrap_or(f64::NAN),
            ),
            reproduced: !fell,
            why: "reproduced when it walks 300 steps without a fall".into(),
        }
    };
    let floor = &walks["exploration-floor"];
    let ((discrete_falls, discrete_epsilon), (late_falls, late_epsilon)) = (
        floor_walk(floor, DISCRETE_RATE),
        floor_walk(floor, LATE_RATE),
    );
    let floor_row = Row {
        claim: "A stable table under the paper's exploration (this project's check of the stable rows)",
        paper: "at most 2% falls while exploring, from episode 2200 (continuous) and 2600 (discrete)".into(),
        ours: format!(
            "Qp of the fast exploration, walking the plain (greedily {} steps, fell {}): {late_falls:.0}% of its episodes fall at epsilon {late_epsilon:.4} (eq. 5 at episode 2200), {discrete_falls:.0}% at {discrete_epsilon} (discrete)",
            walk("qp-fast-plain", "steps"),
            walk("qp-fast-plain", "fell"),
        ),
        reproduced: late_falls <= 2.0 && discrete_falls <= 2.0,
        why: "Q-learning learns the greedy walk, not one that tolerates random actions: a run cannot fall less often than a stable table does under the same exploration, so where this exceeds 2% the paper's stability rows cannot be met".into(),
    };
    vec![
        balance_row("One-leg balance (Figs. 15, 16)", "balance"),
        balance_row("One-leg balance carrying 200 g (Figs. 17, 18)", "balance-payload"),
        stable_row("Plain, continuous reward: stable walking (Figs. 19-21)", "plain-continuous", 2200.0),
        stable_row("Plain, discrete reward: stable walking (Figs. 19-21)", "plain-discrete", 2600.0),
        stable_row(
            "Plain, continuous reward, not the paper's parameters: exploration all but gone by episode 300 (T = 40), alpha 0.3, tables starting at -2",
            "plain-continuous-fast",
            2200.0,
        ),
        floor_row,
        earlier_row(
            "Continuous reward learns faster than discrete",
            "2200 against 2600 episodes",
            "plain-continuous",
            "plain-discrete",
        ),
        Row {
            claim: "Walking speed after learning on the plain",
            paper: "approaching 0.9 m/min".into(),
            ours: format!(
                "{speed:.2} ± {speed_sd:.2} m/min over the last 100 episodes; Qp greedily {:.2} m/min; with the fast exploration {fast_speed:.2} ± {fast_speed_sd:.2} m/min",
                walk("qp-plain", "speed_m_per_min").as_f64().unwrap_or(f64::NAN)
            ),
            reproduced: speed.max(fast_speed) >= 0.9,
            why: "the gait's pace is set by its key postures and the paradigm motion's speed (see the README)".into(),
        },
        Row {
            claim: "The scripted gait alone falls (this project's check)",
            paper: "-".into(),
            ours: format!("{open_falls:.0} falls in {window:.0} episodes"),
            reproduced: open_falls >= 0.8 * window,
            why: "reproduced when the open-loop gait falls in at least 80% of its episodes".into(),
        },
        Row {
            claim: "The seesaw tilts under the walking robot",
            paper: "about 2.5 degrees".into(),
            ours: format!("{tilt:.1} degrees at most"),
            reproduced: tilt >= 2.0,
            why: "reproduced at 2 degrees or more".into(),
        },
        stable_row("Seesaw from scratch: stable walking (Figs. 22, 23)", "seesaw-continuous", 2800.0),
        stable_row(
            "Seesaw from scratch, the fast exploration: stable walking",
            "seesaw-continuous-fast",
            2800.0,
        ),
        qp_on_seesaw_row("Qp on the seesaw falls within 100 steps (Fig. 24)", "qp-plain", "qp-seesaw"),
        qp_on_seesaw_row(
            "Qp of the fast exploration on the seesaw falls within 100 steps",
            "qp-fast-plain",
            "qp-fast-seesaw",
        ),
        earlier_row(
            "The seesaw learned from Qp is stable earlier than from scratch (Figs. 25, 26)",
            "faster from Qp",
            "seesaw-from-qp",
            "seesaw-continuous",
        ),
        earlier_row(
            "The same with the fast exploration",
            "faster from Qp",
            "seesaw-from-qp-fast",
            "seesaw-continuous-fast",
        ),
        qp_prime_row("Qp' still walks the plain (Fig. 27)", "qp-prime-plain"),
        qp_prime_row("Qp' of the fast exploration still walks the plain", "qp-prime-fast-plain"),
    ]
}

/// A mean episode count, or "never" when no seed got there.
fn episodes_or_never(mean: f64) -> String {
    if mean.is_nan() {
        "never".into()
    } else {
        format!("{mean:.0}")
    }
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
         {} seeds per training, episodes scaled by {} (1: the paper's 1000 and 3000), on {}. \
         The trainings took {:.0} s of one core per seed, summed over seeds and over every \
         invocation that worked on them (about {:.1} h of wall time on {} threads); this \
         invocation ran {:.0} s.\n\n## The paper's numbers beside ours\n\n\
         | claim | paper | ours (mean ± spread over seeds) | verdict |\n|---|---|---|---|\n",
        args.seeds,
        args.episodes_scale,
        machine(),
        training_s,
        training_s / threads as f64 / 3600.0,
        threads,
        elapsed
    );
    for row in rows {
        text += &format!(
            "| {} | {} | {} | {} |\n",
            row.claim,
            row.paper,
            row.ours,
            if row.reproduced {
                "reproduced".to_string()
            } else {
                format!("not reproduced: {}", row.why)
            }
        );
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
