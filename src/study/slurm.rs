//! The Slurm executor: a study's unfinished tasks as `sbatch --array`
//! jobs, one CPU a task, and a last job that writes the report.
//!
//! The scratch tasks are one array, task `t * seeds + k` the k-th seed of
//! the t-th terrain. Each terrain's transfer tasks are an array of their
//! own, numbered as the transfer-from terrain's scratch tasks of the same
//! seeds, so that `--dependency=aftercorr` starts each as soon as its seed's
//! table exists (a task with no counterpart in the scratch array, whose
//! table was there before, starts at once). Every submission is recorded in
//! `DIR/slurm/jobs.json`, which tells which job ran each task, where its log
//! is, and whether an earlier submission is still queued.

use super::{Start, Study, Task};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use learner::qfile::write_atomic;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// `sbatch` and the options every submission passes it.
pub(super) struct Slurm {
    sbatch: PathBuf,
    extra: Vec<String>,
}

impl Slurm {
    /// Finds `sbatch` on the PATH and splits `--slurm-args` as a shell would.
    pub(super) fn find(slurm_args: Option<&str>) -> Result<Slurm> {
        let Some(sbatch) = on_path("sbatch") else {
            bail!("--executor slurm: no `sbatch` on the PATH (install Slurm's client, `apt-get install slurm-wlm`, or run on a cluster's login node)");
        };
        let extra = match slurm_args {
            Some(text) => shlex::split(text)
                .with_context(|| format!("--slurm-args {text:?}: unbalanced quotes"))?,
            None => Vec::new(),
        };
        Ok(Slurm { sbatch, extra })
    }

    /// Submits `script` with `options`; the job's ID.
    fn submit(&self, options: &[String], script: &Path) -> Result<String> {
        let output = Command::new(&self.sbatch)
            .arg("--parsable")
            .args(options)
            .args(&self.extra)
            .arg(script)
            .output()
            .with_context(|| format!("running {}", self.sbatch.display()))?;
        if !output.status.success() {
            bail!(
                "sbatch {} failed ({}): {}",
                script.display(),
                output.status,
                String::from_utf8_lossy(&output.stderr).trim()
            );
        }
        // `--parsable` prints `ID` or `ID;CLUSTER`.
        let text = String::from_utf8_lossy(&output.stdout);
        let id = text
            .trim()
            .split(';')
            .next()
            .unwrap_or_default()
            .to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            bail!(
                "sbatch {}: expected a job ID, got {text:?}",
                script.display()
            );
        }
        Ok(id)
    }
}

/// The first `name` on the PATH.
fn on_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|dir| dir.join(name))
        .find(|path| path.is_file())
}

/// One submitted job: its ID and, for an array, the task each index ran.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Job {
    pub(super) id: String,
    /// Array index to task ID (`slope+2/scratch/seed-0001`); empty for the report's job.
    pub(super) tasks: BTreeMap<u32, String>,
}

/// `DIR/slurm/jobs.json`: every job submitted for the study, oldest first.
fn jobs_file(study: &Study) -> PathBuf {
    study.dir.join("slurm").join("jobs.json")
}

pub(super) fn recorded_jobs(study: &Study) -> Result<Vec<Job>> {
    let path = jobs_file(study);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a list of jobs", path.display()))
}

/// The log Slurm wrote for a task of an array job.
pub(super) fn log_path(study: &Study, job: &str, index: u32) -> PathBuf {
    study.dir.join("logs").join(format!("{job}_{index}.log"))
}

/// The last job that ran `task`, and its array index.
pub(super) fn last_job_of(jobs: &[Job], task_id: &str) -> Option<(String, u32)> {
    jobs.iter().rev().find_map(|job| {
        job.tasks
            .iter()
            .find(|(_, t)| t.as_str() == task_id)
            .map(|(index, _)| (job.id.clone(), *index))
    })
}

/// The study's jobs that `squeue` still lists (queued or running).
fn queued(jobs: &[Job]) -> Result<Vec<String>> {
    if jobs.is_empty() {
        return Ok(Vec::new());
    }
    let squeue = on_path("squeue").context("no `squeue` on the PATH")?;
    // `%F`: an array task's array job ID (a plain job's own ID).
    let output = Command::new(squeue)
        .args(["--noheader", "--format=%F"])
        .output()
        .context("running squeue")?;
    if !output.status.success() {
        bail!(
            "squeue failed ({}): {}",
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let listed: Vec<String> = String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| l.trim().to_string())
        .collect();
    let mut ours: Vec<String> = jobs
        .iter()
        .filter(|j| listed.contains(&j.id))
        .map(|j| j.id.clone())
        .collect();
    ours.dedup();
    Ok(ours)
}

/// "1 task", "2 tasks".
fn tasks_count(n: usize) -> String {
    format!("{n} task{}", if n == 1 { "" } else { "s" })
}

/// A string quoted for bash.
fn quoted(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// A batch script that runs, for array index `i`, the command `commands[i]`.
fn array_script(binary: &Path, commands: &BTreeMap<u32, Vec<String>>) -> String {
    let mut script = String::from("#!/bin/bash\n# Written by `biped study`: one study task per array index.\nset -e\ncase \"$SLURM_ARRAY_TASK_ID\" in\n");
    for (index, args) in commands {
        let args: Vec<String> = args.iter().map(|a| quoted(a)).collect();
        script += &format!(
            "  {index}) exec {} {} ;;\n",
            quoted(&binary.display().to_string()),
            args.join(" ")
        );
    }
    script += "  *) echo \"no study task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n";
    script
}

/// Copies this executable into the study (on the storage the nodes share),
/// so that every task runs the same build even if the project is rebuilt
/// while the jobs wait.
fn snapshot_binary(study: &Study) -> Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the biped executable")?;
    let target = study.dir.join("slurm").join("biped");
    let same = std::fs::read(&target).ok() == Some(std::fs::read(&exe)?);
    if !same {
        let temp = learner::qfile::temp_beside(&target)?;
        std::fs::copy(&exe, &temp)
            .with_context(|| format!("copying {} to {}", exe.display(), temp.display()))?;
        std::fs::rename(&temp, &target)?;
    }
    Ok(target)
}

/// Submits the study's unfinished tasks and the report's job; with `wait`,
/// waits for them and says how the study ended.
pub(super) fn run(study: &Study, slurm: &Slurm, wait: bool) -> Result<()> {
    let mut jobs = recorded_jobs(study)?;
    let still = queued(&jobs)?;
    if !still.is_empty() {
        bail!(
            "the study's jobs {} are still queued or running (squeue): wait for them, or cancel them with scancel, before running it again",
            still.join(", ")
        );
    }
    let seeds = study.spec.config.seeds as u32;
    let first = study.spec.config.first_seed;
    let index_of =
        |task: &Task, terrain: usize| terrain as u32 * seeds + (task.seed - first) as u32;
    let todo: Vec<Task> = study.tasks().into_iter().filter(|t| !t.done()).collect();
    if todo.is_empty() {
        eprintln!("study: every task is done; writing the report");
        return super::report::finish(study);
    }
    let submission = jobs.len();
    let scripts = study
        .dir
        .join("slurm")
        .join(format!("submission-{submission:03}"));
    std::fs::create_dir_all(&scripts).with_context(|| format!("creating {}", scripts.display()))?;
    let binary = snapshot_binary(study)?;
    let output = study.dir.join("logs").join("%A_%a.log");
    let base = |name: &str| -> Vec<String> {
        vec![
            format!("--job-name=biped-study-{name}"),
            "--cpus-per-task=1".into(),
            "--ntasks=1".into(),
            format!("--output={}", output.display()),
        ]
    };
    let mut submitted: Vec<String> = Vec::new();
    let mut submit_array = |name: &str,
                            tasks: Vec<(u32, &Task)>,
                            dependency: Option<String>|
     -> Result<Option<String>> {
        if tasks.is_empty() {
            return Ok(None);
        }
        let commands: BTreeMap<u32, Vec<String>> =
            tasks.iter().map(|(i, t)| (*i, t.train_args())).collect();
        let script = scripts.join(format!("{name}.sh"));
        write_atomic(&script, array_script(&binary, &commands).as_bytes())?;
        let indices: Vec<String> = commands.keys().map(u32::to_string).collect();
        let mut options = base(name);
        options.push(format!("--array={}", indices.join(",")));
        if let Some(dependency) = dependency {
            options.extend([
                format!("--dependency={dependency}"),
                "--kill-on-invalid-dep=yes".into(),
            ]);
        }
        let id = slurm.submit(&options, &script)?;
        eprintln!(
            "study: submitted {name} as job {id} ({})",
            tasks_count(tasks.len())
        );
        jobs.push(Job {
            id: id.clone(),
            tasks: tasks.iter().map(|(i, t)| (*i, t.id(study))).collect(),
        });
        submitted.push(id.clone());
        Ok(Some(id))
    };
    let scratch: Vec<(u32, &Task)> = todo
        .iter()
        .filter(|t| t.start == Start::Scratch)
        .map(|t| (index_of(t, t.terrain), t))
        .collect();
    let scratch_job = submit_array("scratch", scratch, None)?;
    if let Some(from) = study.from {
        for (terrain, described) in study.terrains.iter().enumerate() {
            let transfer: Vec<(u32, &Task)> = todo
                .iter()
                .filter(|t| t.start == Start::Transfer && t.terrain == terrain)
                .map(|t| (index_of(t, from), t))
                .collect();
            let dependency = scratch_job.as_ref().map(|id| format!("aftercorr:{id}"));
            submit_array(&format!("transfer-{}", described.dir), transfer, dependency)?;
        }
    }
    // The report, once every task has ended, however it ended.
    let report = scripts.join("report.sh");
    let out = study.dir.display().to_string();
    write_atomic(
        &report,
        format!(
            "#!/bin/bash\n# Written by `biped study`: the study's report, once its tasks have ended.\nexec {} study --out {} --report-only\n",
            quoted(&binary.display().to_string()),
            quoted(&out)
        )
        .as_bytes(),
    )?;
    let options = vec![
        "--job-name=biped-study-report".into(),
        "--cpus-per-task=1".into(),
        "--ntasks=1".into(),
        format!(
            "--output={}",
            study.dir.join("logs").join("report-%j.log").display()
        ),
        format!("--dependency=afterany:{}", submitted.join(":")),
    ];
    let report_id = slurm.submit(&options, &report)?;
    eprintln!("study: submitted the report as job {report_id}");
    jobs.push(Job {
        id: report_id.clone(),
        tasks: BTreeMap::new(),
    });
    write_atomic(
        &jobs_file(study),
        serde_json::to_string_pretty(&jobs)?.as_bytes(),
    )?;
    println!(
        "submitted {} of the study to Slurm (jobs {}, report {report_id}); its report will be {}",
        tasks_count(todo.len()),
        submitted.join(", "),
        study.dir.join("report.md").display()
    );
    if !wait {
        return Ok(());
    }
    let bar = ProgressBar::new(todo.len() as u64).with_style(
        ProgressStyle::with_template(
            "study [{elapsed_precise}] {wide_bar} {pos}/{len} tasks (Slurm)",
        )
        .expect("a valid template"),
    );
    let ours = [submitted, vec![report_id]].concat();
    loop {
        bar.set_position(todo.iter().filter(|t| t.done()).count() as u64);
        let mine: Vec<Job> = jobs
            .iter()
            .filter(|j| ours.contains(&j.id))
            .cloned()
            .collect();
        if queued(&mine)?.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_secs(2));
    }
    bar.finish_and_clear();
    super::report::check_finished(study)
}
