//! `biped reproduce --executor slurm`: each seed of each training a Slurm
//! task (`biped train --resume --only-seed K`), the trainings that start
//! from Qp after Qp's task, and a last job that runs `biped reproduce
//! --report-only` once every task has ended.

use super::ReproduceArgs;
use crate::slurm::{log_tail, Jobs, Slurm, SlurmTask};
use crate::train;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// `training/seed-NNNN`: how logs, jobs and errors name a task.
fn task_id(training: &str, seed: u64) -> String {
    format!("{training}/seed-{seed:04}")
}

fn table(out: &Path, training: &str, seed: u64) -> PathBuf {
    out.join(training)
        .join("qtables")
        .join(format!("seed-{seed:04}.json"))
}

/// Every seed of every training whose table is missing: (id, table).
fn unfinished(args: &ReproduceArgs) -> Vec<(String, PathBuf)> {
    args.trainings()
        .iter()
        .flat_map(|t| (0..args.seeds as u64).map(move |seed| (t.name, seed)))
        .map(|(name, seed)| (task_id(name, seed), table(&args.out, name, seed)))
        .filter(|(_, table)| !table.exists())
        .collect()
}

/// Submits the unfinished seeds and the report's job; with `--wait`,
/// waits and prints the headline.
pub(super) fn submit(args: &ReproduceArgs) -> Result<()> {
    let slurm = Slurm::find(args.run.slurm_args.as_deref())?;
    // The tasks run elsewhere: every path absolute.
    let mut args = args.clone();
    args.out =
        std::path::absolute(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    let out = args.out.display().to_string();
    let mut tasks = Vec::new();
    for training in args.trainings() {
        let dir = args.out.join(training.name).display().to_string();
        // A training from a table not learned yet: each of its seeds after
        // that table's task.
        let after = training
            .params
            .init_q
            .as_ref()
            .filter(|table| !table.exists())
            .map(|table| {
                let training = table
                    .parent()
                    .and_then(Path::parent)
                    .and_then(Path::file_name)
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                format!(
                    "{training}/{}",
                    table
                        .file_stem()
                        .map(|s| s.to_string_lossy())
                        .unwrap_or_default()
                )
            });
        // A task has one CPU: no `--threads` but 1.
        let base: Vec<String> = ["--resume", "--out", &dir]
            .map(String::from)
            .into_iter()
            .chain(training.params.to_flags())
            .collect();
        if after.is_none() {
            // Written once here, not by each seed's task at once.
            let config = training
                .params
                .resolve()
                .with_context(|| format!("preparing {dir}"))?;
            train::prepare_run(Path::new(&dir), &config)
                .with_context(|| format!("preparing {dir}"))?;
        }
        for seed in 0..args.seeds as u64 {
            if table(&args.out, training.name, seed).exists() {
                continue;
            }
            let mut task_args: Vec<String> = vec!["train".into()];
            task_args.extend(base.iter().cloned());
            task_args.extend([
                "--only-seed".into(),
                seed.to_string(),
                "--threads".into(),
                "1".into(),
            ]);
            tasks.push(SlurmTask {
                id: task_id(training.name, seed),
                args: task_args,
                after: after.clone(),
            });
        }
    }
    let mut last: Vec<String> = [
        "reproduce",
        "--out",
        &out,
        "--seeds",
        &args.seeds.to_string(),
        "--episodes-scale",
        &args.episodes_scale.to_string(),
        "--clip-actions",
        &args.clip_actions.to_string(),
        "--report-only",
    ]
    .map(String::from)
    .to_vec();
    if let Some(design) = &args.walk_config {
        last.extend(["--walk-config".into(), design.display().to_string()]);
    }
    let count = tasks.len();
    let ids = crate::slurm::submit(&slurm, &args.out, "biped-reproduce", &tasks, &last)?;
    println!(
        "submitted {count} training tasks of the reproduction to Slurm (jobs {}); its report will be {}",
        ids.join(", "),
        args.out.join("report.md").display()
    );
    if !args.run.wait {
        return Ok(());
    }
    let total = count;
    crate::slurm::wait(&args.out, &ids, total, || total - unfinished(&args).len())?;
    check_trained(&args)?;
    let summary = args.out.join("summary.json");
    let text = std::fs::read_to_string(&summary).with_context(|| {
        format!(
            "the report's job wrote no {} (its log: {})",
            summary.display(),
            args.out.join("logs").display()
        )
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| summary.display().to_string())?;
    println!(
        "reproduced: {}\n  {}",
        args.out.join("report.md").display(),
        value["headline"].as_str().unwrap_or_default()
    );
    Ok(())
}

/// Fails naming every seed of every training whose table is missing, with
/// the Slurm job that last ran it and its log's last line.
pub(super) fn check_trained(args: &ReproduceArgs) -> Result<()> {
    let missing = unfinished(args);
    if missing.is_empty() {
        return Ok(());
    }
    let jobs = Jobs::of(&args.out)?;
    let named: Vec<String> = missing
        .iter()
        .map(|(id, _)| match jobs.last_run_of(id) {
            Some((job, log)) => match log_tail(&log, 1).pop() {
                Some(line) => format!("{id} (Slurm job {job}, {}: {line})", log.display()),
                None => format!("{id} (Slurm job {job}, no log)"),
            },
            None => format!("{id} (never run)"),
        })
        .collect();
    bail!(
        "{} training tasks are not finished: {}; run `biped reproduce` again with the same arguments to run them",
        missing.len(),
        named.join("; ")
    )
}
