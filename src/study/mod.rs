//! `biped study`: walking trainings over a list of terrains, from scratch
//! and from the table each seed learned on one of them, compared seed for
//! seed; run on this machine or as Slurm job arrays.
//!
//! Every training is an ordinary `biped train` run directory under
//! `DIR/runs/<terrain>/<scratch|transfer>/`, and every task one seed of one
//! of them (`biped train --resume --only-seed K`), so the two executors run
//! the same commands and a study interrupted anywhere resumes by running
//! `biped study` again: it runs only the tasks whose tables are missing.

mod figures;
mod local;
mod report;

use crate::cli::model_files;
use crate::slurm::{Executor, ExecutorArgs, Slurm, SlurmTask};
use crate::train::{differing_fields, ParamArgs};
use anyhow::{bail, Context, Result};
use bioloid::Terrain;
use learner::config::TrainConfig;
use learner::qfile::write_atomic;
use serde::{Deserialize, Serialize};
use sim::Robot;
use std::path::{Path, PathBuf};

/// Options of `biped study`.
#[derive(clap::Args)]
pub struct StudyArgs {
    /// Directory of the study (created, or resumed with the same arguments).
    #[arg(long)]
    out: PathBuf,
    /// The terrains, comma-separated: plain, seesaw, slope:DEG or MJCF
    /// scene files (.xml).
    #[arg(long, value_delimiter = ',', required_unless_present = "report_only")]
    terrains: Vec<String>,
    /// Also learn every other terrain from the table each seed learned on
    /// this one (seed k's table starts seed k's run).
    #[arg(long)]
    transfer_from: Option<String>,
    /// Where the tasks run.
    #[command(flatten)]
    run: ExecutorArgs,
    /// Local: tasks at once (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Write study.json and report.md from the runs as they are, without
    /// running a task (the Slurm executor's last job does this).
    #[arg(long)]
    report_only: bool,
    /// The learning parameters of every run (a study's runs all walk).
    #[command(flatten)]
    params: ParamArgs,
}

/// How a run's tables start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Start {
    /// Every value `initial_q`.
    Scratch,
    /// Seed k from the table seed k learned on `transfer_from`.
    Transfer,
}

impl Start {
    fn name(self) -> &'static str {
        match self {
            Start::Scratch => "scratch",
            Start::Transfer => "transfer",
        }
    }
}

/// What a study is: stored as `study.toml` and compared when it resumes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct StudySpec {
    /// The terrains as given (MJCF files as absolute paths).
    terrains: Vec<String>,
    /// The terrain whose tables start the transfer runs.
    transfer_from: Option<String>,
    /// Every run's parameters but its terrain and starting table.
    config: TrainConfig,
}

/// One terrain of a study.
#[derive(Clone, Debug)]
struct StudyTerrain {
    /// As the runs' configurations name it.
    text: String,
    /// Its runs' directory name under `runs/`.
    dir: String,
    /// The slope in degrees (plain: 0); `None` for the seesaw and MJCF files.
    angle_deg: Option<f64>,
}

impl StudyTerrain {
    fn parse(given: &str) -> Result<StudyTerrain> {
        let terrain: Terrain = given
            .parse()
            .map_err(|e: String| anyhow::anyhow!("--terrains: {e}"))?;
        Ok(match terrain {
            Terrain::Plain => StudyTerrain::named("plain", "plain", Some(0.0)),
            Terrain::Seesaw => StudyTerrain::named("seesaw", "seesaw", None),
            Terrain::Slope(degrees) => {
                StudyTerrain::named(given, &format!("slope{degrees:+}"), Some(degrees))
            }
            Terrain::File(path) => {
                let absolute = std::fs::canonicalize(&path).with_context(|| {
                    format!(
                        "--terrains: the MJCF file {} cannot be read",
                        path.display()
                    )
                })?;
                let stem = absolute
                    .file_stem()
                    .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
                let text = absolute
                    .to_str()
                    .with_context(|| format!("--terrains: {}: not a UTF-8 path", path.display()))?;
                StudyTerrain::named(text, &format!("file-{stem}"), None)
            }
        })
    }

    fn named(text: &str, dir: &str, angle_deg: Option<f64>) -> StudyTerrain {
        StudyTerrain {
            text: text.into(),
            dir: dir.into(),
            angle_deg,
        }
    }

    /// How figures and reports name it: an MJCF file by its file name.
    fn label(&self) -> String {
        match self.angle_deg {
            Some(_) if self.text == "plain" => "plain (0°)".into(),
            Some(angle) => format!("slope {angle:+}°"),
            None => Path::new(&self.text)
                .file_name()
                .map_or(self.text.clone(), |n| n.to_string_lossy().into_owned()),
        }
    }
}

/// One seed of one run: a task of the study (a subprocess, or an element
/// of a Slurm job array).
#[derive(Clone, Debug)]
struct SeedJob {
    /// Index of the terrain in the study's list.
    terrain: usize,
    start: Start,
    seed: u64,
    /// Its run directory.
    run: PathBuf,
}

impl SeedJob {
    /// `slope+2/transfer/seed-0003`: how logs and reports name it.
    fn id(&self, study: &Study) -> String {
        format!(
            "{}/{}/seed-{:04}",
            study.terrains[self.terrain].dir,
            self.start.name(),
            self.seed
        )
    }

    /// Its table, written once its training and baselines are done.
    fn table(&self) -> PathBuf {
        self.run
            .join("qtables")
            .join(format!("seed-{:04}.json", self.seed))
    }

    fn done(&self) -> bool {
        self.table().exists()
    }

    /// The `biped train` arguments that run it.
    fn train_args(&self) -> Vec<String> {
        let run = self.run.display().to_string();
        vec![
            "train".into(),
            "--out".into(),
            run.clone(),
            "--config".into(),
            format!("{run}/config.toml"),
            "--resume".into(),
            "--only-seed".into(),
            self.seed.to_string(),
            "--threads".into(),
            "1".into(),
        ]
    }
}

/// A study's directory, terrains and tasks.
struct Study {
    dir: PathBuf,
    spec: StudySpec,
    terrains: Vec<StudyTerrain>,
    /// Index of `transfer_from` in `terrains`.
    from: Option<usize>,
}

impl Study {
    /// The study of `args`: checked whole, and against the one already in
    /// `--out`, before anything is written.
    fn of(args: &StudyArgs) -> Result<Study> {
        let dir = absolute(&args.out)?;
        let stored = dir.join("study.toml");
        if args.report_only && args.terrains.is_empty() {
            let text = std::fs::read_to_string(&stored).with_context(|| {
                format!(
                    "--report-only: {} has no study ({})",
                    dir.display(),
                    stored.display()
                )
            })?;
            let spec: StudySpec =
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", stored.display()))?;
            return Study::from_spec(dir, spec);
        }
        if args.params.terrain.is_some() {
            bail!("--terrain: a study's terrains are given by --terrains");
        }
        if args.params.init_q.is_some() {
            bail!("--init-q: a study's runs start from scratch, or with --transfer-from from its own tables");
        }
        let mut params = args.params.clone();
        match params.scenario.as_deref() {
            None | Some("walk") => params.scenario = Some("walk".into()),
            Some(other) => bail!("--scenario {other}: a study's trainings walk (--scenario walk)"),
        }
        let mut config = params.resolve()?;
        let mut terrains: Vec<StudyTerrain> = Vec::new();
        for given in &args.terrains {
            let terrain = StudyTerrain::parse(given.trim())?;
            if let Some(twin) = terrains.iter().find(|t| t.dir == terrain.dir) {
                bail!(
                    "--terrains: `{given}` is listed twice (as `{}` too)",
                    twin.text
                );
            }
            terrains.push(terrain);
        }
        let transfer_from = match &args.transfer_from {
            Some(given) => {
                let wanted = StudyTerrain::parse(given)
                    .map_err(|e| anyhow::anyhow!("--transfer-from: {e:#}"))?;
                let Some(found) = terrains.iter().find(|t| t.dir == wanted.dir) else {
                    bail!("--transfer-from {given}: not one of --terrains");
                };
                Some(found.text.clone())
            }
            None => None,
        };
        config.terrain = String::new();
        config.init_q = None;
        let spec = StudySpec {
            terrains: terrains.iter().map(|t| t.text.clone()).collect(),
            transfer_from,
            config,
        };
        if stored.exists() {
            let text = std::fs::read_to_string(&stored)
                .with_context(|| format!("reading {}", stored.display()))?;
            let before: StudySpec =
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", stored.display()))?;
            if before != spec {
                bail!(
                    "{}: the study was started with other arguments ({}); resume it with the same ones, or choose another --out",
                    stored.display(),
                    differing_fields(&before, &spec).join(", ")
                );
            }
        } else if dir.exists()
            && std::fs::read_dir(&dir)
                .with_context(|| format!("reading {}", dir.display()))?
                .next()
                .is_some()
        {
            bail!(
                "{} exists, is not empty and holds no study: choose another --out",
                dir.display()
            );
        }
        // Every terrain loads (an MJCF file that does not is named now).
        for terrain in &terrains {
            let parsed: Terrain = terrain.text.parse().map_err(anyhow::Error::msg)?;
            Robot::load(&model_files(), &parsed, spec.config.robot.clone())
                .with_context(|| format!("--terrains: {}", terrain.text))?;
        }
        Study::from_spec(dir, spec)
    }

    fn from_spec(dir: PathBuf, spec: StudySpec) -> Result<Study> {
        let terrains = spec
            .terrains
            .iter()
            .map(|t| StudyTerrain::parse(t))
            .collect::<Result<Vec<_>>>()?;
        let from = spec
            .transfer_from
            .as_ref()
            .and_then(|f| terrains.iter().position(|t| &t.text == f));
        Ok(Study {
            dir,
            spec,
            terrains,
            from,
        })
    }

    /// The run directory of a terrain's runs from `start`.
    fn run_dir(&self, terrain: usize, start: Start) -> PathBuf {
        self.dir
            .join("runs")
            .join(&self.terrains[terrain].dir)
            .join(start.name())
    }

    /// The starts each terrain is learned from.
    fn starts(&self, terrain: usize) -> Vec<Start> {
        match self.from {
            Some(from) if from != terrain => vec![Start::Scratch, Start::Transfer],
            _ => vec![Start::Scratch],
        }
    }

    /// Every (terrain, start) of the study, in order.
    fn runs(&self) -> Vec<(usize, Start)> {
        (0..self.terrains.len())
            .flat_map(|t| self.starts(t).into_iter().map(move |s| (t, s)))
            .collect()
    }

    /// The configuration of a terrain's run from `start`.
    fn run_config(&self, terrain: usize, start: Start) -> TrainConfig {
        let mut config = self.spec.config.clone();
        config.terrain = self.terrains[terrain].text.clone();
        config.init_q = match (start, self.from) {
            (Start::Transfer, Some(from)) => Some(self.run_dir(from, Start::Scratch)),
            _ => None,
        };
        config
    }

    /// Every task, the transfer-from terrain's first.
    fn tasks(&self) -> Vec<SeedJob> {
        let seeds: Vec<u64> = self.spec.config.seed_list().collect();
        self.runs()
            .into_iter()
            .flat_map(|(terrain, start)| {
                let run = self.run_dir(terrain, start);
                seeds.iter().map(move |&seed| SeedJob {
                    terrain,
                    start,
                    seed,
                    run: run.clone(),
                })
            })
            .collect()
    }

    /// The task that must be done before `task` starts: its seed on the
    /// transfer-from terrain.
    fn prerequisite(&self, task: &SeedJob) -> Option<SeedJob> {
        let from = self.from?;
        (task.start == Start::Transfer).then(|| SeedJob {
            terrain: from,
            start: Start::Scratch,
            seed: task.seed,
            run: self.run_dir(from, Start::Scratch),
        })
    }

    /// Writes `study.toml` and prepares every run directory (its
    /// `config.toml`), as `biped train` would.
    fn prepare(&self) -> Result<()> {
        std::fs::create_dir_all(self.dir.join("logs"))
            .with_context(|| format!("creating {}", self.dir.join("logs").display()))?;
        let stored = self.dir.join("study.toml");
        if !stored.exists() {
            let text = toml::to_string(&self.spec).context("serialising the study")?;
            write_atomic(&stored, text.as_bytes())
                .with_context(|| format!("writing {}", stored.display()))?;
        }
        // The transfer-from terrain's directory first: the transfer runs'
        // configurations point at it.
        let mut runs = self.runs();
        runs.sort_by_key(|&(t, s)| (Some(t) != self.from, s));
        for (terrain, start) in runs {
            crate::train::prepare_run(
                &self.run_dir(terrain, start),
                &self.run_config(terrain, start),
            )?;
        }
        Ok(())
    }
}

/// `path` made absolute (the tasks may run in another directory, or on
/// another node).
fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).with_context(|| format!("--out {}", path.display()))
}

/// `biped study`.
pub fn study(args: &StudyArgs) -> Result<()> {
    if args.jobs == Some(0) {
        bail!("--jobs 0: expected at least one task at once");
    }
    let sbatch = match args.run.executor {
        Executor::Slurm if !args.report_only => Some(Slurm::find(args.run.slurm_args.as_deref())?),
        _ => None,
    };
    let study = Study::of(args)?;
    if args.report_only {
        return report::write(&study).map(|_| ());
    }
    study.prepare()?;
    match sbatch {
        Some(slurm) => run_on_slurm(&study, &slurm, args.run.wait),
        None => {
            let jobs = args
                .jobs
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            local::run(&study, jobs)?;
            report::finish(&study)
        }
    }
}

/// Submits the unfinished tasks and the report's job; with `wait`, waits
/// for them and says how the study ended.
fn run_on_slurm(study: &Study, slurm: &Slurm, wait: bool) -> Result<()> {
    let todo: Vec<SeedJob> = study.tasks().into_iter().filter(|t| !t.done()).collect();
    if todo.is_empty() {
        eprintln!("study: every task is done; writing the report");
        return report::finish(study);
    }
    let tasks: Vec<SlurmTask> = todo
        .iter()
        .map(|task| SlurmTask {
            id: task.id(study),
            args: task.train_args(),
            after: study.prerequisite(task).map(|p| p.id(study)),
        })
        .collect();
    let last = [
        "study",
        "--out",
        &study.dir.display().to_string(),
        "--report-only",
    ]
    .map(String::from);
    let ids = crate::slurm::submit(slurm, &study.dir, "biped-study", &tasks, &last)?;
    println!(
        "submitted the study's {} unfinished tasks to Slurm (jobs {}); its report will be {}",
        todo.len(),
        ids.join(", "),
        study.dir.join("report.md").display()
    );
    if !wait {
        return Ok(());
    }
    crate::slurm::wait(&study.dir, &ids, todo.len(), || {
        todo.iter().filter(|t| t.done()).count()
    })?;
    report::check_finished(study)
}
