//! `biped study`: bad input refused before anything runs; and, on a real
//! single-node Slurm cluster started by the test, the same tables and
//! numbers as the local executor, and a task cancelled mid-run resumed.

mod common;

use common::{biped, biped_with_env, fails_naming, read, scratch, succeeds, tiny_reproduce};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A tiny walking study's arguments after `--out DIR`.
const TINY: &[&str] = &[
    "--terrains",
    "plain,slope:2",
    "--transfer-from",
    "plain",
    "--seeds",
    "2",
    "--episodes",
    "12",
    "--max-steps",
    "15",
];

fn study_args<'a>(out: &'a str, rest: &[&'a str]) -> Vec<&'a str> {
    [&["study", "--out", out][..], rest].concat()
}

#[test]
fn bad_study_input_is_refused_by_name_before_anything_runs() {
    let dir = scratch("study-bad");
    let out = dir.join("study");
    let out_text = out.to_str().expect("a UTF-8 path");
    let refused = |rest: &[&str], needles: &[&str]| {
        let args = study_args(out_text, rest);
        let out = biped(&args).output().expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{args:?}: `{stderr}` does not name `{needle}`"
            );
        }
        assert!(!Path::new(out_text).exists(), "{args:?} wrote {out_text}");
    };
    refused(&["--terrains", "plain,hills"], &["hills", "terrain"]);
    refused(
        &["--terrains", "plain,/nonexistent/mine.xml"],
        &["/nonexistent/mine.xml"],
    );
    let broken = dir.join("broken.xml");
    std::fs::write(
        &broken,
        "<mujoco><worldbody><geom type=\"nonsense\"/></worldbody></mujoco>",
    )
    .expect("written");
    let broken_list = format!("plain,{}", broken.display());
    refused(&["--terrains", &broken_list], &["broken.xml"]);
    refused(
        &["--terrains", "plain,slope:2,slope:2.0"],
        &["slope:2.0", "twice"],
    );
    refused(
        &["--terrains", "plain,slope:2", "--transfer-from", "seesaw"],
        &["--transfer-from seesaw", "not one of --terrains"],
    );
    refused(
        &["--terrains", "plain", "--scenario", "balance"],
        &["--scenario balance", "walk"],
    );
    refused(
        &["--terrains", "plain", "--terrain", "seesaw"],
        &["--terrain", "--terrains"],
    );
    refused(&["--terrains", "plain", "--alpha", "2"], &["alpha", "2"]);
    // No sbatch on the PATH.
    let args = study_args(out_text, &["--terrains", "plain", "--executor", "slurm"]);
    fails_naming(
        biped_with_env(&args, &[("PATH", "/nonexistent")]),
        &["sbatch", "PATH"],
    );
    assert!(!out.exists());
    // A study resumed with other arguments is refused, naming them.
    let mut first = TINY.to_vec();
    first[5] = "1";
    first[7] = "1";
    first[9] = "5";
    succeeds(&study_args(out_text, &first));
    let mut other = first.clone();
    other[7] = "2";
    fails_naming(
        biped(&study_args(out_text, &other)),
        &["episodes", "1 then, 2 now"],
    );
}

/// Every file under `dir`, by its path relative to `dir`.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).expect("readable") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                todo.push(path);
            } else {
                found.push(path.strip_prefix(dir).expect("under dir").to_path_buf());
            }
        }
    }
    found.sort();
    found
}

/// Every Q-table of a study, by path: each must be the same bytes in both.
fn assert_same_tables(a: &Path, b: &Path) {
    let tables: Vec<PathBuf> = files(a)
        .into_iter()
        .filter(|p| p.parent().is_some_and(|d| d.ends_with("qtables")))
        .collect();
    assert!(!tables.is_empty(), "no tables in {}", a.display());
    for table in tables {
        let (x, y) = (std::fs::read(a.join(&table)), std::fs::read(b.join(&table)));
        assert!(
            x.is_ok() && x.ok() == y.ok(),
            "{} differs between {} and {}",
            table.display(),
            a.display(),
            b.display()
        );
    }
}

/// `study.json` but what depends on the machine and the time.
fn results(dir: &Path) -> Value {
    let mut value: Value = serde_json::from_str(&read(&dir.join("study.json"))).expect("JSON");
    let object = value.as_object_mut().expect("an object");
    object.remove("training_seed_seconds");
    object.remove("machine");
    value
}

/// A Slurm cluster of one node, this machine, run by the test as root:
/// its own `slurm.conf` and ports in a temporary directory, and `munged`
/// if none runs. Dropping it stops exactly the daemons it started.
struct Cluster {
    conf: PathBuf,
    daemons: Vec<Child>,
}

impl Cluster {
    /// The cluster, or `None` (said) where Slurm is not installed or this
    /// is not root; with `BIPED_REQUIRE_SLURM` set (as `cargo xtask test`
    /// does), those fail instead.
    fn start(dir: &Path) -> Option<Cluster> {
        let missing = ["slurmctld", "slurmd", "sbatch", "munged"]
            .into_iter()
            .find(|p| {
                !Command::new("sh")
                    .args(["-c", &format!("command -v {p}")])
                    .stdout(Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success())
            });
        let root = output("id", &["-u"]).trim() == "0";
        let why = match (missing, root) {
            (Some(program), _) => {
                format!("no `{program}` (apt-get install slurm-wlm munge, or cargo xtask setup)")
            }
            (None, false) => "the test's daemons run as root".into(),
            (None, true) => return Some(Cluster::boot(dir)),
        };
        assert!(
            std::env::var_os("BIPED_REQUIRE_SLURM").is_none(),
            "a Slurm cluster is required: {why}"
        );
        eprintln!(
            "skipping the Slurm part, which passes untested: {why} (set BIPED_REQUIRE_SLURM, as cargo xtask test does, to fail instead)"
        );
        None
    }

    fn boot(dir: &Path) -> Cluster {
        let mut daemons = Vec::new();
        if !munge_works() {
            let uid: u32 = output("id", &["-u", "munge"])
                .trim()
                .parse()
                .expect("a munge user");
            let gid: u32 = output("id", &["-g", "munge"])
                .trim()
                .parse()
                .expect("a munge group");
            let status = Command::new("install")
                .args(["-d", "-o", "munge", "-g", "munge", "/run/munge"])
                .status();
            assert!(status.is_ok_and(|s| s.success()), "creating /run/munge");
            use std::os::unix::process::CommandExt;
            daemons.push(
                Command::new("munged")
                    .arg("-F")
                    .uid(uid)
                    .gid(gid)
                    .stderr(Stdio::null())
                    .spawn()
                    .expect("munged starts"),
            );
            wait_for("munge to work", munge_works);
        }
        let host = output("hostname", &["-s"]).trim().to_string();
        // What slurmd sees of this machine: more would drain the node.
        let seen = output("slurmd", &["-C"]);
        let field = |name: &str| -> String {
            seen.split_whitespace()
                .find_map(|w| w.strip_prefix(&format!("{name}=")).map(String::from))
                .unwrap_or_else(|| panic!("slurmd -C gives no {name}: {seen}"))
        };
        let (cpus, memory) = (field("CPUs"), field("RealMemory"));
        let port = || {
            std::net::TcpListener::bind("127.0.0.1:0")
                .expect("a free port")
                .local_addr()
                .expect("bound")
                .port()
        };
        let (ctld_port, d_port) = (port(), port());
        let d = dir.display();
        for sub in ["state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).expect("cluster dirs");
        }
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=bipedtest\nSlurmctldHost={host}\nSlurmctldPort={ctld_port}\nSlurmdPort={d_port}\nSlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\nSlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\nSlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\nNodeName={host} CPUs={cpus} RealMemory={memory} State=UNKNOWN\nPartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
            ),
        )
        .expect("slurm.conf");
        for daemon in ["slurmctld", "slurmd"] {
            daemons.push(
                Command::new(daemon)
                    .args(["-D", "-f"])
                    .arg(&conf)
                    .env("SLURM_CONF", &conf)
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap_or_else(|e| panic!("{daemon} starts: {e}")),
            );
        }
        let cluster = Cluster { conf, daemons };
        wait_for("the node to be idle", || {
            cluster.command("sinfo", &["-h", "-o", "%T"]).trim() == "idle"
        });
        cluster
    }

    /// Runs `biped ARGS` against this cluster, which must succeed; its stderr.
    fn succeeds(&self, args: &[&str]) -> String {
        let ran = biped_with_env(args, &self.env()).output().expect("runs");
        let stderr = String::from_utf8_lossy(&ran.stderr).into_owned();
        assert!(ran.status.success(), "biped {args:?}: {stderr}");
        stderr
    }

    fn env(&self) -> [(&str, &str); 1] {
        [("SLURM_CONF", self.conf.to_str().expect("a UTF-8 path"))]
    }

    /// A Slurm client command against this cluster; its stdout.
    fn command(&self, program: &str, args: &[&str]) -> String {
        let out = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .expect("runs");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for daemon in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill")
                .args(["-TERM", &daemon.id().to_string()])
                .status();
            let stopped = Instant::now();
            while daemon.try_wait().ok().flatten().is_none()
                && stopped.elapsed() < Duration::from_secs(10)
            {
                std::thread::sleep(Duration::from_millis(100));
            }
            let _ = daemon.kill();
            let _ = daemon.wait();
        }
    }
}

fn output(program: &str, args: &[&str]) -> String {
    let out = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn munge_works() -> bool {
    let Ok(credential) = Command::new("munge")
        .arg("-n")
        .stderr(Stdio::null())
        .output()
    else {
        return false;
    };
    let Ok(mut unmunge) = Command::new("unmunge")
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
    else {
        return false;
    };
    use std::io::Write;
    let _ = unmunge
        .stdin
        .take()
        .expect("stdin")
        .write_all(&credential.stdout);
    credential.status.success() && unmunge.wait().is_ok_and(|s| s.success())
}

/// Polls `done` until it holds, for at most five minutes.
fn wait_for(what: &str, mut done: impl FnMut() -> bool) {
    let started = Instant::now();
    while !done() {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn slurm_gives_the_local_tables_and_a_cancelled_task_resumes() {
    let dir = scratch("study-slurm");
    let Some(cluster) = Cluster::start(&dir.join("cluster")) else {
        return;
    };
    let study = dir.join("study");
    let out = study.to_str().expect("a UTF-8 path");
    // The same directory for both executors: the transfer tables name
    // their starting run by its path.
    let local = dir.join("local");
    succeeds(&study_args(out, TINY));
    std::fs::rename(&study, &local).expect("moved");
    let mut slurm = study_args(out, TINY);
    slurm.extend(["--executor", "slurm", "--wait"]);
    cluster.succeeds(&slurm);
    assert_same_tables(&local, &study);
    assert_eq!(results(&local), results(&study));
    let report = read(&study.join("report.md"));
    assert!(!report.contains("Tasks not finished"), "{report}");
    std::fs::rename(&study, dir.join("slurm")).expect("moved");

    // Long enough tasks to cancel one mid-run, checkpointing every 5 episodes.
    let config = dir.join("checkpoints.toml");
    std::fs::write(&config, "checkpoint_every = 5\n").expect("written");
    let long: Vec<&str> = vec![
        "--terrains",
        "plain",
        "--seeds",
        "2",
        "--episodes",
        "300",
        "--max-steps",
        "30",
        "--config",
        config.to_str().expect("UTF-8"),
    ];
    let reference = dir.join("uninterrupted");
    succeeds(&study_args(out, &long));
    std::fs::rename(&study, &reference).expect("moved");
    let mut submit = study_args(out, &long);
    submit.extend(["--executor", "slurm"]);
    cluster.succeeds(&submit);
    let checkpoint = study.join("runs/plain/scratch/checkpoints/seed-0001.json");
    let table = study.join("runs/plain/scratch/qtables/seed-0001.json");
    wait_for("seed 1's first checkpoint", || checkpoint.exists());
    assert!(
        !table.exists(),
        "seed 1 finished before it could be cancelled"
    );
    let jobs: Value = serde_json::from_str(&read(&study.join("slurm/jobs.json"))).expect("JSON");
    let array = jobs[0]["id"].as_str().expect("a job ID").to_string();
    let task = format!("{array}_1");
    cluster.command("scancel", &[&task]);
    wait_for("the study's jobs to end", || {
        cluster
            .command("squeue", &["-h", "-o", "%i"])
            .trim()
            .is_empty()
    });
    assert!(!table.exists(), "seed 1 finished although cancelled");
    let report = read(&study.join("report.md"));
    assert!(
        report.contains("plain/scratch/seed-0001") && report.contains(&task),
        "{report}"
    );
    // Run again: only the cancelled task is submitted, and it resumes.
    submit.push("--wait");
    let stderr = cluster.succeeds(&submit);
    assert!(stderr.contains("submitted 1 task as job"), "{stderr}");
    assert_same_tables(&reference, &study);
    assert_eq!(results(&reference), results(&study));

    // The reproduction's trainings as Slurm tasks: the same tables and
    // verdicts as on this machine.
    let paper = dir.join("paper");
    let paper_text = paper.to_str().expect("a UTF-8 path");
    let tiny = tiny_reproduce(paper_text);
    succeeds(&tiny);
    let local = dir.join("paper-local");
    std::fs::rename(&paper, &local).expect("moved");
    let mut on_slurm = tiny.to_vec();
    on_slurm.extend(["--executor", "slurm", "--wait"]);
    cluster.succeeds(&on_slurm);
    assert_same_tables(&local, &paper);
    let verdicts = |dir: &Path| -> (Value, Value) {
        let summary: Value = serde_json::from_str(&read(&dir.join("summary.json"))).expect("JSON");
        (summary["headline"].clone(), summary["comparison"].clone())
    };
    assert_eq!(verdicts(&local), verdicts(&paper));
}
