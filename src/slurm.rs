//! Running `biped` tasks as Slurm jobs: `biped study --executor slurm`
//! and `biped reproduce --executor slurm`.
//!
//! The tasks that can start at once are one `sbatch --array` job, one CPU
//! a task. A task that needs another's table first goes into an array of
//! its own with the others waiting for the same task, submitted with
//! `--dependency=afterok:JOB_INDEX` (and `--kill-on-invalid-dep`, so that a
//! failed prerequisite cancels them rather than leaving them queued). A
//! last job (`afterany`: however the tasks ended) writes the report. Every
//! job is recorded in `DIR/slurm/jobs.json`, which tells which job last ran
//! each task, where its log is, and whether any job of the directory is
//! still queued. The scripts run a copy of this executable kept in
//! `DIR/slurm/`, so a rebuild while jobs wait changes nothing.

use anyhow::{bail, Context, Result};
use learner::qfile::write_atomic;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Where the tasks of a study or a reproduction run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    /// This machine.
    Local,
    /// `sbatch --array` jobs.
    Slurm,
}

/// Where the tasks of a study or a reproduction run, and how Slurm takes
/// them (the flags both commands share).
#[derive(clap::Args, Clone, Debug)]
pub struct ExecutorArgs {
    /// Where the tasks run: this machine, or a Slurm cluster (job arrays,
    /// one CPU a task, the report a last job; --out must be on storage
    /// every node sees).
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    /// Slurm: more options for every `sbatch` (partition, time, account...).
    #[arg(long, allow_hyphen_values = true)]
    pub slurm_args: Option<String>,
    /// Slurm: wait for the jobs to finish, then say how they ended.
    #[arg(long)]
    pub wait: bool,
}

/// `sbatch` and the options every submission passes it.
pub struct Slurm {
    sbatch: PathBuf,
    extra: Vec<String>,
}

impl Slurm {
    /// Finds `sbatch` on the PATH and splits `--slurm-args` as a shell would.
    pub fn find(slurm_args: Option<&str>) -> Result<Slurm> {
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

/// One task: `biped ARGS`, named.
pub struct SlurmTask {
    /// How reports and `jobs.json` name it (`plain/scratch/seed-0001`).
    pub id: String,
    /// The arguments of `biped`.
    pub args: Vec<String>,
    /// The task (of this submission) that must succeed first.
    pub after: Option<String>,
}

/// One submitted job: its ID and, for an array, the task each index ran.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Job {
    id: String,
    /// Array index to task ID; empty for the last job.
    tasks: BTreeMap<u32, String>,
}

/// The Slurm jobs of a directory, as `DIR/slurm/jobs.json` records them.
pub struct Jobs {
    dir: PathBuf,
    jobs: Vec<Job>,
}

impl Jobs {
    /// The jobs recorded in `dir` (none if it has never been submitted).
    pub fn of(dir: &Path) -> Result<Jobs> {
        let path = Jobs::file(dir);
        let jobs = if path.exists() {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{}: not a list of jobs", path.display()))?
        } else {
            Vec::new()
        };
        Ok(Jobs {
            dir: dir.to_path_buf(),
            jobs,
        })
    }

    fn file(dir: &Path) -> PathBuf {
        dir.join("slurm").join("jobs.json")
    }

    /// The job (`JOB_INDEX`) that last ran `task`, and its log.
    pub fn last_run_of(&self, task: &str) -> Option<(String, PathBuf)> {
        self.jobs.iter().rev().find_map(|job| {
            let (index, _) = job.tasks.iter().find(|(_, t)| t.as_str() == task)?;
            Some((
                format!("{}_{index}", job.id),
                self.dir
                    .join("logs")
                    .join(format!("{}_{index}.log", job.id)),
            ))
        })
    }

    /// The recorded jobs that `squeue` still lists (queued or running).
    fn queued(&self) -> Result<Vec<String>> {
        if self.jobs.is_empty() {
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
        let listed = String::from_utf8_lossy(&output.stdout);
        let listed: Vec<&str> = listed.lines().map(str::trim).collect();
        Ok(self
            .jobs
            .iter()
            .filter(|j| listed.contains(&j.id.as_str()))
            .map(|j| j.id.clone())
            .collect())
    }
}

/// `biped ARGS` as a line of bash, `binary` the executable.
///
/// # Errors
/// An argument holds a NUL byte, which no shell word can.
fn command_line(binary: &Path, args: &[String]) -> Result<String> {
    let binary = binary.display().to_string();
    let words = std::iter::once(&binary)
        .chain(args)
        .map(|word| {
            shlex::try_quote(word)
                .with_context(|| format!("the argument {word:?} cannot be quoted for bash"))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(format!("exec {}", words.join(" ")))
}

/// A batch script running, for array index `i`, `commands[i]`.
fn array_script(binary: &Path, commands: &BTreeMap<u32, &[String]>) -> Result<String> {
    let mut script = String::from(
        "#!/bin/bash\n# Written by biped: one task per array index.\ncase \"$SLURM_ARRAY_TASK_ID\" in\n",
    );
    for (index, args) in commands {
        script += &format!("  {index}) {} ;;\n", command_line(binary, args)?);
    }
    script += "  *) echo \"no task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n";
    Ok(script)
}

/// Copies this executable into `DIR/slurm/biped` (storage the nodes share).
fn snapshot_binary(dir: &Path) -> Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the biped executable")?;
    let target = dir.join("slurm").join("biped");
    if std::fs::read(&target).ok() != Some(std::fs::read(&exe)?) {
        let temp = learner::qfile::temp_beside(&target)?;
        std::fs::copy(&exe, &temp)
            .with_context(|| format!("copying {} to {}", exe.display(), temp.display()))?;
        learner::qfile::persist(temp, &target)?;
    }
    Ok(target)
}

/// "1 task", "2 tasks".
fn tasks_count(n: usize) -> String {
    format!("{n} task{}", if n == 1 { "" } else { "s" })
}

/// Submits `tasks` and then `last` (`biped` arguments, run once every task
/// has ended) for the directory `dir`; refused while an earlier submission
/// of `dir` is still queued. `name` prefixes the jobs' names. The IDs of
/// every job submitted.
pub fn submit(
    slurm: &Slurm,
    dir: &Path,
    name: &str,
    tasks: &[SlurmTask],
    last: &[String],
) -> Result<Vec<String>> {
    let mut recorded = Jobs::of(dir)?;
    let still = recorded.queued()?;
    if !still.is_empty() {
        bail!(
            "jobs {} of {} are still queued or running (squeue): wait for them, or cancel them with scancel, before running it again",
            still.join(", "),
            dir.display()
        );
    }
    let slurm_dir = dir.join("slurm");
    let submission = (0..)
        .map(|n| slurm_dir.join(format!("submission-{n:03}")))
        .find(|d| !d.exists())
        .expect("a free name");
    std::fs::create_dir_all(&submission)
        .with_context(|| format!("creating {}", submission.display()))?;
    std::fs::create_dir_all(dir.join("logs"))?;
    let binary = snapshot_binary(dir)?;
    let base = |job: &str, output: &str| -> Vec<String> {
        vec![
            format!("--job-name={name}-{job}"),
            "--ntasks=1".into(),
            "--cpus-per-task=1".into(),
            format!("--output={}", dir.join("logs").join(output).display()),
        ]
    };
    // The tasks that can start at once, then one array per prerequisite.
    let ids: Vec<&str> = tasks.iter().map(|t| t.id.as_str()).collect();
    let mut groups: BTreeMap<Option<&str>, Vec<&SlurmTask>> = BTreeMap::new();
    for task in tasks {
        let after = task.after.as_deref().filter(|a| ids.contains(a));
        groups.entry(after).or_default().push(task);
    }
    let mut submitted = Vec::new();
    // Where each task went (job, index): a group goes once its
    // prerequisite has.
    let mut placed: BTreeMap<&str, (String, u32)> = BTreeMap::new();
    let mut pending: Vec<(Option<&str>, Vec<&SlurmTask>)> = groups.into_iter().collect();
    while !pending.is_empty() {
        let Some(next) = pending
            .iter()
            .position(|(after, _)| after.is_none_or(|a| placed.contains_key(a)))
        else {
            bail!("{name}: the tasks' prerequisites form a cycle");
        };
        let (after, members) = pending.remove(next);
        let group = submitted.len();
        let commands: BTreeMap<u32, &[String]> = (0..)
            .zip(members.iter().map(|t| t.args.as_slice()))
            .collect();
        let script = submission.join(format!("array-{group}.sh"));
        write_atomic(&script, array_script(&binary, &commands)?.as_bytes())?;
        let mut options = base(&format!("array-{group}"), "%A_%a.log");
        options.push(format!("--array=0-{}", members.len() - 1));
        if let Some((job, index)) = after.map(|a| &placed[a]) {
            options.push(format!("--dependency=afterok:{job}_{index}"));
            options.push("--kill-on-invalid-dep=yes".into());
        }
        let id = slurm.submit(&options, &script)?;
        eprintln!(
            "{name}: submitted {} as job {id}{}",
            tasks_count(members.len()),
            after.map_or(String::new(), |a| format!(", after {a}"))
        );
        for (index, task) in (0..).zip(&members) {
            placed.insert(task.id.as_str(), (id.clone(), index));
        }
        recorded.jobs.push(Job {
            id: id.clone(),
            tasks: (0..).zip(members.iter().map(|t| t.id.clone())).collect(),
        });
        submitted.push(id);
    }
    let script = submission.join("last.sh");
    write_atomic(
        &script,
        format!(
            "#!/bin/bash\n# Written by biped: the report, once the tasks have ended.\n{}\n",
            command_line(&binary, last)?
        )
        .as_bytes(),
    )?;
    let mut options = base("report", "report-%j.log");
    if !submitted.is_empty() {
        options.push(format!("--dependency=afterany:{}", submitted.join(":")));
    }
    let last_id = slurm.submit(&options, &script)?;
    eprintln!("{name}: submitted the report as job {last_id}");
    recorded.jobs.push(Job {
        id: last_id.clone(),
        tasks: BTreeMap::new(),
    });
    submitted.push(last_id);
    write_atomic(
        &Jobs::file(dir),
        serde_json::to_string_pretty(&recorded.jobs)?.as_bytes(),
    )?;
    Ok(submitted)
}

/// Waits until none of the jobs `ids` of `dir` is queued or running,
/// showing how many of `total` tasks `done` counts.
pub fn wait(dir: &Path, ids: &[String], total: usize, done: impl Fn() -> usize) -> Result<()> {
    let bar = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {wide_bar} {pos}/{len} tasks (Slurm)",
        )
        .expect("a valid template"),
    );
    let mut jobs = Jobs::of(dir)?;
    jobs.jobs.retain(|j| ids.contains(&j.id));
    loop {
        bar.set_position(done() as u64);
        if jobs.queued()?.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_secs(2));
    }
    bar.finish_and_clear();
    Ok(())
}

/// The last `n` lines of a log, the progress bars' carriage returns
/// resolved (empty if there is no log).
pub fn log_tail(path: &Path, n: usize) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let lines: Vec<String> = text
        .lines()
        .map(|l| l.rsplit('\r').next().unwrap_or(l).trim_end().to_string())
        .filter(|l| !l.is_empty())
        .collect();
    lines[lines.len().saturating_sub(n)..].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_line_splits_back_into_its_arguments() {
        let args: Vec<String> = ["train", "--out", "runs/it's here", "$HOME"]
            .map(String::from)
            .to_vec();
        let line = command_line(Path::new("/opt/my biped"), &args).unwrap();
        let words = shlex::split(line.strip_prefix("exec ").unwrap()).unwrap();
        assert_eq!(words[0], "/opt/my biped");
        assert_eq!(&words[1..], &args[..]);
        assert!(command_line(Path::new("biped"), &["a\0b".into()]).is_err());
    }
}
