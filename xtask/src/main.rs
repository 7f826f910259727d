//! `cargo xtask`: the project's tasks, one module each.
//!
//! - `setup`: install the Debian packages the project needs (when missing).
//! - `test`: setup, then every check CI runs.
//! - `codegen [--check]`: regenerate the MuJoCo bindings, or check they are fresh.
//! - `engine`: build MuJoCo 2.2.2 for this CPU into `target/mujoco-native`.
//! - `bench-engines`: `biped bench` on Debian's engine and the native one, in turns.
//! - `train`: setup, build, run the default training and say where its outputs are.
//! - `reproduce`: setup, build, run every simulation experiment of the paper
//!   into `runs/reproduce` and write its report.
#![forbid(unsafe_code)]

mod codegen;
mod engine;
mod setup;
mod tasks;

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (task, rest) = match args.split_first() {
        Some((task, rest)) => (task.as_str(), rest),
        None => ("help", &[][..]),
    };
    match task {
        "setup" => setup::run(),
        "codegen" => codegen::run(rest.iter().any(|a| a == "--check")),
        "test" => tasks::test(),
        "engine" => engine::build().map(|lib| {
            println!("native engine: {}", lib.display());
            println!(
                "  use it with LD_LIBRARY_PATH={} biped ..., or build with MUJOCO_LIB_DIR={}",
                lib.display(),
                lib.display()
            );
        }),
        "bench-engines" => tasks::bench_engines(),
        "train" => tasks::train(rest),
        "reproduce" => tasks::reproduce(rest),
        "help" | "--help" | "-h" => {
            println!("usage: cargo xtask <setup|test|codegen [--check]|engine|bench-engines|train [biped train flags]|reproduce [biped reproduce flags]>");
            Ok(())
        }
        other => {
            bail!("unknown task `{other}`; expected one of setup, test, codegen, engine, bench-engines, train, reproduce")
        }
    }
}

/// The workspace root (the parent of `xtask/`).
fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

/// Runs a command in the project root, echoing it, and fails if it fails.
fn run(program: &str, args: &[&str]) -> Result<()> {
    eprintln!("$ {program} {}", args.join(" "));
    let status = std::process::Command::new(program)
        .args(args)
        .current_dir(project_root())
        .status()
        .map_err(|e| anyhow::anyhow!("could not start `{program}`: {e}"))?;
    if !status.success() {
        bail!("`{program} {}` failed ({status})", args.join(" "));
    }
    Ok(())
}
