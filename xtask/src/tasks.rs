//! The composite tasks: `test` (what CI runs) and `train` (the README's main command).

use crate::{run, setup};
use anyhow::Result;

/// Setup, then formatting, lints, binding freshness and every test.
pub fn test() -> Result<()> {
    setup::run()?;
    run("cargo", &["fmt", "--all", "--check"])?;
    run(
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    crate::codegen::run(true)?;
    run_tests()
}

/// `cargo test --workspace`, echoing its output, then one closing line with
/// the totals over every test binary.
fn run_tests() -> Result<()> {
    use std::io::{BufRead, BufReader};
    eprintln!("$ cargo test --workspace");
    let mut child = std::process::Command::new("cargo")
        .args(["test", "--workspace"])
        .current_dir(crate::project_root())
        .stdout(std::process::Stdio::piped())
        .spawn()?;
    let (mut passed, mut failed) = (0u64, 0u64);
    let stdout = child.stdout.take().expect("stdout is piped");
    for line in BufReader::new(stdout).lines() {
        let line = line?;
        println!("{line}");
        if let Some(rest) = line.strip_prefix("test result: ") {
            let count = |word: &str| {
                rest.split(';')
                    .find_map(|part| {
                        part.trim()
                            .strip_suffix(word)?
                            .trim()
                            .rsplit(' ')
                            .next()?
                            .parse::<u64>()
                            .ok()
                    })
                    .unwrap_or(0)
            };
            passed += count(" passed");
            failed += count(" failed");
        }
    }
    let status = child.wait()?;
    println!("tests: {passed} passed, {failed} failed");
    anyhow::ensure!(
        status.success(),
        "`cargo test --workspace` failed ({status})"
    );
    Ok(())
}

/// The default training: one-leg balance with the paper's parameters, as
/// many seeds as finish in about 5 minutes on 2 cores. `--resume` makes a
/// second call finish an interrupted run, or just rewrite a finished one's
/// outputs.
const DEFAULT_TRAINING: [&str; 8] = [
    "--scenario",
    "balance",
    "--reward",
    "continuous",
    "--seeds",
    "2",
    "--out",
    "runs/balance",
];

/// Setup, build, then a training (the default one without `extra`), timed.
pub fn train(extra: &[String]) -> Result<()> {
    setup::run()?;
    let started = std::time::Instant::now();
    let mut args = vec!["run", "--release", "--bin", "biped", "--", "train"];
    if extra.is_empty() {
        args.extend(DEFAULT_TRAINING);
        args.push("--resume");
    } else {
        args.extend(extra.iter().map(String::as_str));
    }
    run("cargo", &args)?;
    if extra.is_empty() {
        // A clip of the first seed's table balancing from the south start.
        let clip = [
            "run",
            "--release",
            "--quiet",
            "--bin",
            "biped",
            "--",
            "render",
            "--q",
            "runs/balance/qtables/seed-0000.json",
            "--start",
            "4",
            "--steps",
            "50",
            "--out",
            "runs/balance/balance.mp4",
        ];
        if let Err(error) = run("cargo", &clip) {
            eprintln!("warning: no clip: {error:#}");
        }
    }
    eprintln!(
        "cargo xtask train: done in {:.0} s (build included)",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Setup, build, then `biped reproduce` into `runs/reproduce` (or with the
/// given `biped reproduce` flags), timed.
pub fn reproduce(extra: &[String]) -> Result<()> {
    setup::run()?;
    let started = std::time::Instant::now();
    let mut args = vec!["run", "--release", "--bin", "biped", "--", "reproduce"];
    if !extra.iter().any(|a| a == "--out") {
        args.extend(["--out", "runs/reproduce"]);
    }
    args.extend(extra.iter().map(String::as_str));
    run("cargo", &args)?;
    eprintln!(
        "cargo xtask reproduce: done in {:.0} s (build included)",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
