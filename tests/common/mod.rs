//! What the end-to-end tests of the `biped` binary share: running it, and
//! checking that bad input fails with a clear message.
#![allow(dead_code)] // each test file uses its own part

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `biped ARGS`, started in the system's temporary directory: the models
/// are embedded, so the binary must not need the source tree.
pub fn biped(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_biped"));
    command.args(args).current_dir(std::env::temp_dir());
    command
}

/// `biped ARGS` with these environment variables set.
pub fn biped_with_env(args: &[&str], env: &[(&str, &str)]) -> Command {
    let mut command = biped(args);
    command.envs(env.iter().copied());
    command
}

/// Runs `biped ARGS` to its end.
pub fn run(args: &[&str]) -> Output {
    biped(args).output().expect("the biped binary runs")
}

/// Runs `biped ARGS`, which must succeed.
pub fn succeeds(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "biped {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs `biped ARGS`, which must succeed and print JSON.
pub fn json(args: &[&str]) -> Value {
    serde_json::from_slice(&succeeds(args).stdout).expect("stdout is JSON")
}

/// What a failure's message must name: one string or several.
pub trait Needles {
    /// The strings.
    fn all(&self) -> Vec<&str>;
}

impl Needles for &str {
    fn all(&self) -> Vec<&str> {
        vec![self]
    }
}

impl Needles for &[&str] {
    fn all(&self) -> Vec<&str> {
        self.to_vec()
    }
}

impl<const N: usize> Needles for &[&str; N] {
    fn all(&self) -> Vec<&str> {
        self.to_vec()
    }
}

/// Runs `command`, which must fail with exit status 1 and a message on
/// stderr naming every one of `needles`, without a panic.
pub fn fails_naming(mut command: Command, needles: impl Needles) {
    let out = command.output().expect("the biped binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let args: Vec<_> = command.get_args().collect();
    assert_eq!(
        out.status.code(),
        Some(1),
        "biped {args:?} should fail: {stderr}"
    );
    for needle in needles.all() {
        assert!(
            stderr.contains(needle),
            "biped {args:?}: `{stderr}` does not name `{needle}`"
        );
    }
    assert!(
        !stderr.contains("panicked"),
        "biped {args:?} panicked: {stderr}"
    );
}

/// A fresh, empty directory under the system's temporary one, removed
/// when dropped unless the test is failing (its files are then kept to
/// look at).
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A [`Scratch`] directory named after the test and this process.
pub fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("biped-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    Scratch(dir)
}

/// `biped reproduce` into `out` at one seed and 0.002 of the paper's
/// episodes, where nothing is learned, filming nothing.
pub fn tiny_reproduce(out: &str) -> Vec<&str> {
    vec![
        "reproduce",
        "--out",
        out,
        "--seeds",
        "1",
        "--episodes-scale",
        "0.002",
        "--clip-actions",
        "0",
    ]
}

/// A file's text, or a panic naming it.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A one-seed balance training of `episodes` episodes of at most
/// `max_steps` actions into `out`, with `extra` flags; its table's path.
pub fn train_one_seed(out: &Path, episodes: u32, max_steps: u32, extra: &[&str]) -> PathBuf {
    let (episodes, max_steps) = (episodes.to_string(), max_steps.to_string());
    let out_text = out.to_str().expect("a UTF-8 path");
    let mut args = vec!["train", "--out", out_text, "--episodes", &episodes];
    args.extend(["--max-steps", &max_steps, "--seeds", "1"]);
    args.extend(extra);
    succeeds(&args);
    out.join("qtables").join("seed-0000.json")
}
