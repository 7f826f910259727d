//! The local executor: a study's tasks as `biped train` subprocesses, a
//! few at a time, each logging to `DIR/logs/local/`.

use super::{SeedJob, Study};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// The log of a task run by this executor.
pub(super) fn log_path(study: &Study, task: &SeedJob) -> PathBuf {
    study
        .dir
        .join("logs")
        .join("local")
        .join(format!("{}.log", task.id(study).replace('/', "_")))
}

/// Runs every unfinished task, `jobs` at a time, a transfer task once its
/// seed's table on the transfer-from terrain exists. A task that fails is
/// left unfinished (its log says why) and the others go on; the report
/// names it.
pub(super) fn run(study: &Study, jobs: usize) -> Result<()> {
    let exe = std::env::current_exe().context("finding the biped executable")?;
    std::fs::create_dir_all(study.dir.join("logs").join("local"))?;
    let mut waiting: Vec<SeedJob> = study.tasks().into_iter().filter(|t| !t.done()).collect();
    let bar = ProgressBar::new(waiting.len() as u64).with_style(
        ProgressStyle::with_template(
            "study [{elapsed_precise}] {wide_bar} {pos}/{len} tasks {msg}",
        )
        .expect("a valid template"),
    );
    let mut running: Vec<(SeedJob, Child)> = Vec::new();
    let mut failed: Vec<SeedJob> = Vec::new();
    loop {
        // A task whose prerequisite failed cannot start: it stays unfinished.
        let blocked = |task: &SeedJob| {
            study.prerequisite(task).is_some_and(|p| {
                failed
                    .iter()
                    .any(|f| f.terrain == p.terrain && f.seed == p.seed && f.start == p.start)
            })
        };
        let (dropped, kept): (Vec<SeedJob>, Vec<SeedJob>) =
            waiting.drain(..).partition(|t| blocked(t));
        waiting = kept;
        for task in dropped {
            bar.inc(1);
            failed.push(task);
        }
        while running.len() < jobs {
            let ready = waiting
                .iter()
                .position(|t| study.prerequisite(t).is_none_or(|p| p.done()));
            let Some(index) = ready else { break };
            let task = waiting.remove(index);
            let log = log_path(study, &task);
            let file = std::fs::File::create(&log)
                .with_context(|| format!("creating {}", log.display()))?;
            let child = Command::new(&exe)
                .args(task.train_args())
                .stdin(Stdio::null())
                .stdout(file.try_clone()?)
                .stderr(file)
                .spawn()
                .with_context(|| format!("starting {}", exe.display()))?;
            running.push((task, child));
        }
        if running.is_empty() {
            break;
        }
        bar.set_message(
            running
                .iter()
                .map(|(t, _)| t.id(study))
                .collect::<Vec<_>>()
                .join(", "),
        );
        std::thread::sleep(Duration::from_millis(200));
        let mut still = Vec::new();
        for (task, mut child) in running {
            match child.try_wait()? {
                Some(status) => {
                    bar.inc(1);
                    if !(status.success() && task.done()) {
                        bar.println(format!(
                            "study: {} failed ({status}); its log: {}",
                            task.id(study),
                            log_path(study, &task).display()
                        ));
                        failed.push(task);
                    }
                }
                None => still.push((task, child)),
            }
        }
        running = still;
    }
    bar.finish_and_clear();
    Ok(())
}
