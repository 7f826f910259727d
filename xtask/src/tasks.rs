//! The composite tasks: `test` (what CI runs) and `train` (the README's main command).

use crate::{run, setup};
use anyhow::Result;
use std::path::Path;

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
    run_tests()?;
    native_engine_tests()
}

/// The physics and learning tests, and the thread-count determinism test,
/// again on the native engine built for this CPU (`cargo xtask engine`);
/// skipped, saying why, on a CPU without AVX2/FMA.
fn native_engine_tests() -> Result<()> {
    if let Err(why) = crate::engine::check_cpu(Path::new("/proc/cpuinfo")) {
        eprintln!("test: the native engine's tests skipped: {why:#}");
        return Ok(());
    }
    // Without the network (or the mirror) there is no source: said, not a
    // failure of the project; a source that does not build or pass is one.
    let (tarball, sha) = match crate::engine::fetch_source() {
        Ok(source) => source,
        Err(why) => {
            eprintln!("test: the native engine's tests skipped: no MuJoCo source: {why:#}");
            return Ok(());
        }
    };
    let lib = crate::engine::build_from(&tarball, &sha)?;
    let env = [("LD_LIBRARY_PATH", lib.as_os_str())];
    // The binaries `cargo test --workspace` built, run again on the other
    // library: `cargo test -p` would resolve the dependencies' features
    // anew and rebuild them.
    let biped = crate::project_root().join("target/debug/biped");
    let info = output_with(biped.to_str().unwrap_or("biped"), &["info", "--json"], &env)?;
    let info: serde_json::Value = serde_json::from_str(&info)?;
    anyhow::ensure!(
        info["engine"] == "native",
        "the tests would not run on the native engine: `biped info` says {}",
        info["engine"]
    );
    let filters: [(&str, &[&str]); 3] = [
        ("biped-sim", &[]),
        ("biped-learner", &[]),
        (
            "biped",
            &["one_thread_and_two_threads_write_identical_tables"],
        ),
    ];
    let mut ran = std::collections::BTreeSet::new();
    for test in workspace_tests()? {
        let Some((_, filter)) = filters.iter().find(|(package, filter)| {
            *package == test.package && (filter.is_empty() || test.target == "train")
        }) else {
            continue;
        };
        eprintln!(
            "$ LD_LIBRARY_PATH={} {} {}",
            lib.display(),
            test.executable.display(),
            filter.join(" ")
        );
        let status = std::process::Command::new(&test.executable)
            .args(*filter)
            .envs(env)
            .current_dir(&test.package_dir)
            .status()?;
        anyhow::ensure!(
            status.success(),
            "{} of {} on the native engine failed ({status})",
            test.target,
            test.package
        );
        ran.insert(test.package);
    }
    // A renamed package must not make this pass with nothing run.
    let missing: Vec<&str> = filters
        .iter()
        .map(|(package, _)| *package)
        .filter(|package| !ran.contains(*package))
        .collect();
    anyhow::ensure!(
        missing.is_empty(),
        "no test of {missing:?} ran on the native engine: `cargo test --workspace --no-run` listed none"
    );
    eprintln!("test: the physics and learning tests passed on the native engine too");
    Ok(())
}

/// A test executable of the workspace, as `cargo test --no-run` reports it.
struct TestExecutable {
    package: String,
    /// The test target: `lib`'s name or a `tests/` file's.
    target: String,
    executable: std::path::PathBuf,
    /// Where cargo runs it: the package's directory.
    package_dir: std::path::PathBuf,
}

/// The test executables of `cargo test --workspace` (built already, so
/// this only lists them).
fn workspace_tests() -> Result<Vec<TestExecutable>> {
    let out = output_with(
        "cargo",
        &["test", "--workspace", "--no-run", "--message-format=json"],
        &[],
    )?;
    let mut tests = Vec::new();
    for line in out.lines() {
        let Ok(message) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        let (Some(executable), Some(manifest)) = (
            message["executable"].as_str(),
            message["manifest_path"].as_str(),
        ) else {
            continue;
        };
        if message["profile"]["test"] != true {
            continue;
        }
        let package_dir = std::path::Path::new(manifest)
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        let package = message["package_id"]
            .as_str()
            .and_then(package_name)
            .unwrap_or_default();
        tests.push(TestExecutable {
            package,
            target: message["target"]["name"].as_str().unwrap_or("").to_string(),
            executable: executable.into(),
            package_dir,
        });
    }
    anyhow::ensure!(
        !tests.is_empty(),
        "`cargo test --workspace --no-run` listed no test executable"
    );
    Ok(tests)
}

/// The package name in a cargo package id: `path+file:///dir#name@0.1.0`,
/// or `path+file:///dir/name#0.1.0` when the name is the directory's.
fn package_name(id: &str) -> Option<String> {
    let (path, fragment) = id.rsplit_once('#')?;
    match fragment.split_once('@') {
        Some((name, _)) => Some(name.to_string()),
        None => path.rsplit('/').next().map(str::to_string),
    }
}

/// Runs a command in the project root with `env` added; its standard output.
fn output_with(program: &str, args: &[&str], env: &[(&str, &std::ffi::OsStr)]) -> Result<String> {
    let out = std::process::Command::new(program)
        .args(args)
        .envs(env.iter().copied())
        .current_dir(crate::project_root())
        .output()?;
    anyhow::ensure!(
        out.status.success(),
        "`{program} {}` failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// `biped bench` on Debian's engine and on the native one, in turns, 3
/// rounds each; the medians and their ratios.
pub fn bench_engines() -> Result<()> {
    setup::run()?;
    let lib = crate::engine::build()?;
    run("cargo", &["build", "--release", "--bin", "biped"])?;
    let biped = crate::project_root().join("target/release/biped");
    let biped = biped.to_str().unwrap_or("target/release/biped");
    let mut rounds: Vec<(&str, f64, f64)> = Vec::new();
    for round in 1..=3 {
        for (name, env) in [
            ("debian", vec![]),
            ("native", vec![("LD_LIBRARY_PATH", lib.as_os_str())]),
        ] {
            let out = output_with(biped, &["bench", "--json"], &env)?;
            let bench: serde_json::Value = serde_json::from_str(&out)?;
            anyhow::ensure!(
                bench["engine"] == name,
                "round {round}: the {name} bench ran on {}",
                bench["engine"]
            );
            let ours = bench["physics_steps_per_s"].as_f64().unwrap_or(f64::NAN);
            let bare = bench["bare_mj_step_steps_per_s"]
                .as_f64()
                .unwrap_or(f64::NAN);
            eprintln!(
                "round {round}, {name}: {ours:.0} physics steps/s in our loop, {bare:.0} bare"
            );
            rounds.push((name, ours, bare));
        }
    }
    let median = |name: &str, pick: fn(&(&str, f64, f64)) -> f64| {
        let mut v: Vec<f64> = rounds.iter().filter(|r| r.0 == name).map(pick).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (d_ours, d_bare) = (median("debian", |r| r.1), median("debian", |r| r.2));
    let (n_ours, n_bare) = (median("native", |r| r.1), median("native", |r| r.2));
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "debian": {"physics_steps_per_s": d_ours, "bare_mj_step_steps_per_s": d_bare, "ours_over_bare": d_ours / d_bare},
            "native": {"physics_steps_per_s": n_ours, "bare_mj_step_steps_per_s": n_bare, "ours_over_bare": n_ours / n_bare},
            "native_over_debian": n_ours / d_ours,
            "rounds": 3,
        }))?
    );
    Ok(())
}

/// `cargo test --workspace`, echoing its output, then one closing line with
/// the totals over every test binary.
fn run_tests() -> Result<()> {
    use std::io::{BufRead, BufReader};
    eprintln!("$ cargo test --workspace");
    let mut child = std::process::Command::new("cargo")
        .args(["test", "--workspace"])
        // Setup installed Slurm: its test must not skip for want of it.
        .env("BIPED_REQUIRE_SLURM", "1")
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

#[cfg(test)]
mod tests {
    use super::package_name;

    #[test]
    fn a_package_id_names_its_package_in_either_form() {
        let cases = [
            (
                "path+file:///w/crates/learner#biped-learner@0.1.0",
                "biped-learner",
            ),
            ("path+file:///w#biped@0.1.0", "biped"),
            ("path+file:///w/xtask#0.1.0", "xtask"),
        ];
        for (id, name) in cases {
            assert_eq!(package_name(id).as_deref(), Some(name), "{id}");
        }
        assert_eq!(package_name("no fragment"), None);
    }
}
