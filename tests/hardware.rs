//! The hardware path of the `biped` binary against the emulator on
//! pseudo-terminals: `biped emulate` driven over its ports and its stdin,
//! `biped robot ping|read|torque-off|hold|calibrate-sensors`, their dry runs
//! and errors, and SIGTERM turning the torque off.

mod common;
use common::*;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use bioloid::Backend;
use bioloid::{posture, Foot, RobotConfig, Terrain};
use emulator::{serve, EmulatorConfig, EmulatorHandle, SensorMode};
use hardware::dynamixel::{
    ChannelCalibration, Fault, FootCalibration, RobotCalibration, StatusErrors, CHANNEL_NAMES,
};
use hardware::{HardwareConfig, HardwareRobot};
use serde_json::Value;
use sim::{ModelFiles, Robot};

/// The servo bus's answer timeout in these tests (ms): the emulator shares
/// the cores with the other tests, and the default 20 ms was missed under load.
const BUS_TIMEOUT_MS: &str = "200";

/// `biped emulate` as a child process, with its stdin for commands.
struct Emulate {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    servo_port: String,
    sensor_port: String,
}

impl Emulate {
    fn spawn() -> Self {
        Self::spawn_with(&[])
    }

    fn spawn_with(extra: &[&str]) -> Self {
        let mut child = biped(&[])
            .args(["emulate", "--seconds", "120"])
            .args(extra)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("biped emulate starts");
        let stdin = child.stdin.take().expect("piped stdin");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut line = String::new();
        stdout.read_line(&mut line).expect("the first line");
        let ports: Value = serde_json::from_str(&line).expect("the ports as JSON");
        let port = |key: &str| ports[key].as_str().expect("a port path").to_owned();
        Self {
            servo_port: port("servo_port"),
            sensor_port: port("sensor_port"),
            child,
            stdin,
            stdout,
        }
    }

    /// The flags of a hardware command against this emulator at `speed`.
    fn link_flags<'a>(&'a self, speed: &'a str) -> [&'a str; 10] {
        [
            "--backend",
            "hardware",
            "--servo-port",
            &self.servo_port,
            "--bus-timeout-ms",
            BUS_TIMEOUT_MS,
            "--sensor-port",
            &self.sensor_port,
            "--emulator-speed",
            speed,
        ]
    }

    /// Sends one command line; returns the JSON line it answers.
    fn command(&mut self, line: &str) -> Value {
        writeln!(self.stdin, "{line}").expect("the emulator reads commands");
        let mut answer = String::new();
        self.stdout.read_line(&mut answer).expect("an answer");
        serde_json::from_str(&answer).expect("the answer is JSON")
    }
}

impl Drop for Emulate {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn emulate_serves_the_robot_commands() {
    let mut emu = Emulate::spawn();
    let (servo, sensor) = (emu.servo_port.clone(), emu.sensor_port.clone());
    let ping_args = [
        "robot",
        "ping",
        "--servo-port",
        &servo,
        "--bus-timeout-ms",
        BUS_TIMEOUT_MS,
    ];
    let ping = json(&[&ping_args[..], &["--json"]].concat());
    let servos = ping["servos"].as_array().expect("servos");
    assert_eq!(servos.len(), 18);
    for (i, s) in servos.iter().enumerate() {
        assert_eq!(s["id"].as_u64(), Some(i as u64 + 1));
        assert_eq!(s["model"].as_u64(), Some(12), "{s}");
    }
    let read = json(&[
        "robot",
        "read",
        "--servo-port",
        &servo,
        "--bus-timeout-ms",
        BUS_TIMEOUT_MS,
        "--sensor-port",
        &sensor,
        "--seconds",
        "0.5",
        "--json",
    ]);
    assert_eq!(read["servos"][12]["joint"], "r_knee");
    let knee = read["servos"][12]["angle_deg"].as_f64().unwrap_or(0.0);
    assert!(
        (knee - 0.5f64.to_degrees()).abs() < 1.0,
        "knee at {knee} deg"
    );
    let total = read["sensors"]["total_n"].as_f64().unwrap_or(0.0);
    assert!((total - 17.36).abs() < 0.5, "the feet carry {total} N");
    assert!(read["sensors"]["zmp"]["right"]["forward_m"].is_f64());

    // The controller's library against the same emulator.
    let mut hw = HardwareRobot::connect(
        &servo,
        &sensor,
        HardwareConfig {
            bus: hardware::dynamixel::BusConfig {
                timeout: Duration::from_millis(BUS_TIMEOUT_MS.parse().unwrap()),
                ..Default::default()
            },
            ..HardwareConfig::default()
        },
    )
    .expect("connects to biped emulate");
    // Shifting the weight at once would make the robot lurch (and fall)
    // under servos at full speed: go there over 3 s, then hold.
    let (from, to) = (*hw.goal(), posture::weight_over(Foot::Right));
    for k in 1..=18 {
        let t = (k as f64 / 10.0).min(1.0);
        let goal: posture::Posture = std::array::from_fn(|j| from[j] + t * (to[j] - from[j]));
        hw.set_goal(&goal);
        hw.step_control().expect("holds the posture");
    }
    let status = emu.command("status");
    assert!(status["torque_enabled"]
        .as_array()
        .is_some_and(|t| t.iter().all(|v| v == true)));
    let own = &status["zmp_right"];
    let zmp = hw.zmp(Foot::Right).expect("the right foot carries weight");
    let forward = own["forward"].as_f64().unwrap_or(1.0);
    let right = own["right"].as_f64().unwrap_or(1.0);
    assert!(
        (zmp.forward - forward).abs() < 1.5e-3 && (zmp.right - right).abs() < 1.5e-3,
        "through the link {zmp:?}, the simulation's own {own}"
    );
    drop(hw);

    let off = json(&[
        "robot",
        "torque-off",
        "--servo-port",
        &servo,
        "--bus-timeout-ms",
        BUS_TIMEOUT_MS,
        "--json",
    ]);
    assert_eq!(off["unconfirmed"].as_array().map(Vec::len), Some(0));
    let status = emu.command("status");
    assert!(status["torque_enabled"]
        .as_array()
        .is_some_and(|t| t.iter().all(|v| v == false)));

    // An unplugged servo, and one reporting an error bit.
    assert!(emu.command("fault 7 silent")["ok"].is_string());
    assert!(emu.command("fault 11 overheating")["ok"].is_string());
    fails_naming(
        biped(&ping_args),
        &[
            "2 servos failed",
            &servo,
            "servo 7",
            "r_hip_yaw",
            "no answer",
            "servo 11",
            "overheating",
        ],
    );
    assert!(emu.command("fault 40 silent")["error"].is_string());
    assert!(emu.command("nonsense")["error"].is_string());
    writeln!(emu.stdin, "quit").expect("quit is sent");
    let status = emu.child.wait().expect("the emulator ends");
    assert!(status.success());
}

#[test]
fn robot_commands_refuse_bad_ports_and_files() {
    fails_naming(
        biped(&["robot", "ping", "--servo-port", "/dev/no-such-port"]),
        &["/dev/no-such-port", "cannot open the servo bus"],
    );
    fails_naming(
        biped(&["robot", "read", "--sensor-port", "/dev/no-such-link"]),
        &["/dev/no-such-link", "sensor link"],
    );
    fails_naming(
        biped(&[
            "robot",
            "calibrate-sensors",
            "--sensor-port",
            "/dev/no-such-link",
            "--out",
            "x.toml",
        ]),
        &["/dev/no-such-link", "sensor link"],
    );
    let dir = scratch("hw");
    let made = dir.join("made.toml");
    let made_arg = made.to_string_lossy().into_owned();
    let out = run(&["robot", "init-calibration", "--out", &made_arg]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&made).expect("the file was written");
    let calibration =
        hardware::dynamixel::RobotCalibration::from_toml_str(&text).expect("it reads back");
    assert_eq!(calibration.joints[12].id, 13);
    assert!(
        calibration.joints[12].max_deg < 150.0,
        "the model's knee range"
    );
    fails_naming(
        biped(&["robot", "init-calibration", "--out", &made_arg]),
        &[&made_arg, "--force"],
    );
    let bad = dir.join("robot.toml");
    std::fs::write(&bad, "[joints.r_knee]\ndirection = 3\n").expect("writes the file");
    let bad = bad.to_string_lossy().into_owned();
    fails_naming(
        biped(&["robot", "ping", "--calibration", &bad, "--dry-run"]),
        &[&bad, "direction", "expected 1 or -1"],
    );
    fails_naming(
        biped(&["robot", "hold", "--posture", "cartwheel", "--dry-run"]),
        &["--posture cartwheel"],
    );
    fails_naming(
        biped(&[
            "robot",
            "calibrate-sensors",
            "--masses-g",
            "100",
            "--out",
            "x.toml",
            "--dry-run",
        ]),
        &["--masses-g"],
    );
}

#[test]
fn dry_runs_print_the_packets() {
    let out = run(&["robot", "ping", "--dry-run"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    // The protocol documentation's PING of ID 1, then a READ of its model number.
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), 36);
    assert_eq!(lines[0], "FF FF 01 02 01 FB");
    assert_eq!(lines[1], "FF FF 01 04 02 00 03 F5");
    let off = json(&["robot", "torque-off", "--dry-run", "--json"]);
    // Broadcast WRITE of torque enable 0, twice, then a READ per servo.
    assert_eq!(off["packets"][0], "FF FF FE 04 03 18 00 E2");
    assert_eq!(off["packets"][1], "FF FF FE 04 03 18 00 E2");
    assert_eq!(off["packets"].as_array().map(Vec::len), Some(20));
    let hold = json(&["robot", "hold", "--dry-run", "--json"]);
    let packets: Vec<&str> = hold["packets"]
        .as_array()
        .expect("packets")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    // Speed and torque limits (SYNC_WRITE to FE, instruction 83) come before
    // the torque enable (SYNC_WRITE at address 0x18).
    let position = |prefix: &str| packets.iter().position(|p| p.starts_with(prefix));
    let speed = position("FF FF FE 3A 83 20 02").expect("moving speed sync write");
    let torque_limit = position("FF FF FE 3A 83 22 02").expect("torque limit sync write");
    let enable = position("FF FF FE 28 83 18 01").expect("torque enable sync write");
    assert!(speed < enable && torque_limit < enable, "{packets:?}");
    // A goal is one SYNC_WRITE of goal position and speed for all 18 servos.
    let goals = packets
        .iter()
        .filter(|p| p.starts_with("FF FF FE 5E 83 1E 04"))
        .count();
    assert_eq!(goals, 2, "{packets:?}");
}

fn sim() -> Robot {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    Robot::load(&files, &Terrain::Plain, RobotConfig::default()).expect("the plain scene loads")
}

fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    done()
}

fn torque(emu: &EmulatorHandle, on: bool) -> bool {
    emu.status().torque_enabled.iter().all(|&t| t == on)
}

#[test]
fn sigterm_turns_the_torque_off() {
    let emu = serve(sim(), EmulatorConfig::default()).expect("the emulator starts");
    let child = biped(&[])
        .args([
            "robot",
            "hold",
            "--servo-port",
            emu.servo_port(),
            "--bus-timeout-ms",
            BUS_TIMEOUT_MS,
            "--sensor-port",
            emu.sensor_port(),
            "--seconds",
            "0",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("biped robot hold starts");
    assert!(
        wait_for(Duration::from_secs(10), || torque(&emu, true)),
        "torque on"
    );
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    assert!(
        wait_for(Duration::from_secs(2), || torque(&emu, false)),
        "torque off"
    );
    let out = child.wait_with_output_stderr();
    assert_eq!(out.0, Some(1));
    assert!(out.1.contains("SIGTERM"), "{}", out.1);
    assert!(!out.1.contains("panicked"), "{}", out.1);
}

trait WaitStderr {
    fn wait_with_output_stderr(self) -> (Option<i32>, String);
}

impl WaitStderr for Child {
    fn wait_with_output_stderr(self) -> (Option<i32>, String) {
        let out = self.wait_with_output().expect("the child ends");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }
}

#[test]
fn calibrate_sensors_recovers_the_emulated_calibration() {
    let mut truth = FootCalibration::default();
    for (i, c) in truth.channels.iter_mut().enumerate() {
        *c = ChannelCalibration {
            gain: 0.015 + 0.002 * i as f64,
            offset: -0.1 - 0.05 * i as f64,
        };
    }
    let emu = serve(
        sim(),
        EmulatorConfig {
            foot: truth,
            ..EmulatorConfig::default()
        },
    )
    .expect("the emulator starts");
    let dir = scratch("cal");
    let out = dir.join("foot.toml");
    let mut child = biped(&[])
        .args([
            "robot",
            "calibrate-sensors",
            "--sensor-port",
            emu.sensor_port(),
        ])
        .args([
            "--masses-g",
            "0,400,900",
            "--seconds",
            "0.2",
            "--json",
            "--out",
        ])
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("calibrate-sensors starts");
    let mut stdin = child.stdin.take().expect("piped stdin");
    let stderr = BufReader::new(child.stderr.take().expect("piped stderr"));
    let mut steps = 0;
    for line in stderr.lines() {
        let line = line.expect("a line of stderr");
        // "[k/n] put M g (F N) on sensor NAME alone, then press Enter"
        let Some(rest) = line.split_once("] put ").map(|(_, r)| r) else {
            continue;
        };
        let newtons: f64 = rest
            .split_once(" g (")
            .and_then(|(_, r)| r.split_once(" N)"))
            .and_then(|(n, _)| n.parse().ok())
            .expect("the load in newtons");
        let name = rest
            .split_once("on sensor ")
            .and_then(|(_, r)| r.split_whitespace().next())
            .expect("the sensor name");
        let channel = CHANNEL_NAMES
            .iter()
            .position(|n| *n == name)
            .expect("a channel name");
        let mut forces = [0.0; 8];
        forces[channel] = newtons;
        emu.set_sensor_mode(SensorMode::Fixed(forces));
        writeln!(stdin,).expect("Enter");
        steps += 1;
    }
    let output = child.wait_with_output().expect("calibrate-sensors ends");
    assert!(output.status.success(), "calibrate-sensors failed");
    assert_eq!(steps, 24);
    let fitted = FootCalibration::load(&out).expect("the file is a foot calibration");
    for (i, (fit, want)) in fitted.channels.iter().zip(truth.channels).enumerate() {
        // The prompt's load is rounded to 1 mN, the counts to 1 count.
        assert!(
            (fit.gain - want.gain).abs() < 0.01 * want.gain,
            "channel {i}: {fit:?} vs {want:?}"
        );
        assert!(
            (fit.offset - want.offset).abs() < 0.05,
            "channel {i}: {fit:?} vs {want:?}"
        );
    }
    let report: Value = serde_json::from_slice(&output.stdout).expect("JSON report");
    assert_eq!(report["channels"].as_array().map(Vec::len), Some(8));
    // Stdin closing early leaves the old file alone and says why.
    let before = std::fs::read_to_string(&out).expect("the file");
    let early = biped(&[])
        .args([
            "robot",
            "calibrate-sensors",
            "--sensor-port",
            emu.sensor_port(),
            "--out",
        ])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .expect("runs");
    assert_eq!(early.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&early.stderr).contains("stdin closed"));
    assert_eq!(std::fs::read_to_string(&out).expect("the file"), before);
}

#[test]
fn a_learned_table_balances_through_the_emulator_as_in_simulation() {
    let dir = scratch("hil-eval");
    let config = dir.join("quick.toml");
    // Figure 6's actions and regions, which 150 short episodes learn (the
    // test is of the hardware path, not of the grain).
    std::fs::write(
        &config,
        "temperature = 30.0\n[grain]\nlevel_scale = [1.0, 1.5, 2.0]\nregion_labels = 4\n",
    )
    .unwrap();
    let run_dir = dir.join("run");
    let q = train_one_seed(&run_dir, 150, 12, &["--config", config.to_str().unwrap()]);
    let q = q.to_str().unwrap();
    let sim = json(&["eval", "--q", q, "--episodes", "2", "--json"]);
    let mut emu = Emulate::spawn_with(&["--speed", "2"]);
    let eval = ["eval", "--q", q, "--episodes", "2", "--json"];
    let hw = json(&[&eval[..], &emu.link_flags("2")].concat());
    assert_eq!(hw["backend"], "hardware");
    let status = emu.command("status");
    assert!(status.is_object(), "{status}");
    let (s, h) = (&sim["greedy_episodes"], &hw["greedy_episodes"]);
    for i in 0..h.as_array().unwrap().len() {
        assert_eq!(
            s[i]["start"], h[i]["start"],
            "episode {i}: other start postures"
        );
        let reach = |e: &Value| e["steps_to_center"].as_f64().unwrap_or(12.0);
        assert!(
            (reach(&s[i]) - reach(&h[i])).abs() <= 3.0,
            "episode {i}: sim {} vs hardware {}",
            s[i],
            h[i]
        );
        assert_eq!(
            s[i]["fell"], h[i]["fell"],
            "episode {i}: sim {} vs hardware {}",
            s[i], h[i]
        );
    }
}

#[test]
fn the_robot_learns_through_the_emulator_from_a_simulated_table() {
    let dir = scratch("hil-train");
    let sim_run = dir.join("sim");
    let q = train_one_seed(&sim_run, 3, 4, &[]);
    let emu = Emulate::spawn_with(&["--speed", "4"]);
    let robot_run = dir.join("robot");
    // Random actions only, so that some leave the centre and are learned
    // from (the simulated table's choices may all land in it, reward 0).
    let explore = dir.join("explore.toml");
    std::fs::write(&explore, "exploration = \"constant\"\nepsilon = 1.0\n").unwrap();
    let mut args = learning_on_the_robot(&robot_run, &q, &explore, "2", "4");
    args.extend(emu.link_flags("4"));
    // The robot's controller loads no scene: one that does not exist is
    // never read (the ground is the robot's own).
    let missing = dir.join("no-such-scene.xml");
    args.extend(["--terrain", missing.to_str().unwrap()]);
    let out = run(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Every episode run is checkpointed, whether the run finished or a fall
    // stopped it (to be resumed once the robot stands again).
    let checkpoint: Value = serde_json::from_str(
        &std::fs::read_to_string(robot_run.join("checkpoints").join("seed-0000.json"))
            .unwrap_or_else(|e| panic!("no checkpoint ({e}): {stderr}")),
    )
    .unwrap();
    let episodes = checkpoint["records"].as_array().unwrap().len();
    if out.status.success() {
        assert_eq!(episodes, 2);
        assert!(robot_run.join("summary.json").exists());
    } else {
        assert!(stderr.contains("--resume"), "{stderr}");
        assert!(episodes >= 1);
    }
    assert_ne!(
        checkpoint["qtable"]["values"],
        serde_json::from_str::<Value>(&std::fs::read_to_string(&q).unwrap()).unwrap()["values"],
        "nothing was learned on the robot"
    );
}

/// `biped train` of one seed from `table` into `out`, with `config`,
/// `episodes` episodes of at most `max_steps` actions; the backend's and
/// the link's flags are the caller's.
fn learning_on_the_robot<'a>(
    out: &'a Path,
    table: &'a Path,
    config: &'a Path,
    episodes: &'a str,
    max_steps: &'a str,
) -> Vec<&'a str> {
    let text = |p: &'a Path| p.to_str().expect("a UTF-8 path");
    let mut args = vec!["train", "--config", text(config), "--init-q", text(table)];
    args.extend([
        "--out",
        text(out),
        "--episodes",
        episodes,
        "--max-steps",
        max_steps,
    ]);
    args.extend(["--seeds", "1"]);
    args
}

/// The coarse walk the east-west table walks (Figure 6's actions, 0.3 s
/// decisions, the lean of [`bioloid::gait::Gait::default`]), not the
/// default design, whose actions are a third to a half of those.
fn coarse_walk() -> learner::config::TrainConfig {
    use learner::config::{Grain, Learner, RewardKind, Scenario, TrainConfig};
    TrainConfig {
        gait: bioloid::gait::Gait::default(),
        grain: Grain::default(),
        robot: bioloid::RobotConfig::default(),
        chain_phases: true,
        ..TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Paper)
    }
}

/// The fixed policy "E3 on the right foot, W3 on the left" as a walking
/// table file: it walks the plain with no learning at all, and with
/// margin enough to walk the same through the emulator's quantised servo
/// positions and sensor counts (E2/W2 walks a cycle less in 24 actions
/// there).
fn east_west_table(dir: &Path) -> PathBuf {
    use bioloid::actions::{self, Direction};
    let config = coarse_walk();
    let encoder = learner::StateEncoder::labels(learner::walk::LEARNED_PHASES.len());
    let mut table = learner::QTable::zeros(encoder.state_count(), actions::ACTION_COUNT);
    let level_3 = |d: Direction| {
        actions::table()
            .iter()
            .position(|a| a.direction == d && a.level == 3)
            .unwrap()
    };
    for phase in learner::walk::LEARNED_PHASES {
        let toward_stance = match phase.stance() {
            Some(Foot::Right) => level_3(Direction::E),
            _ => level_3(Direction::W),
        };
        let first = learner::walk::learned_index(phase).unwrap() * 100;
        for state in first..first + 100 {
            table.values[[state, toward_stance]] = 1.0;
        }
    }
    let path = dir.join("east-west.json");
    learner::qfile::QFile::new(&table, &encoder, &config, 0, 0)
        .save(&path)
        .unwrap();
    path
}

/// A robot calibration whose servos move at the simulation's speed (59 rpm,
/// the AX-12A's no-load speed), as the tables learned there expect; the
/// file's default, 22 rpm, is a gentler start for a real robot.
fn calibration_at_full_speed(dir: &Path) -> (RobotCalibration, PathBuf) {
    let calibration = RobotCalibration {
        moving_speed: hardware::dynamixel::ax12::rpm_to_moving_speed(59.0),
        ..RobotCalibration::default()
    };
    let path = dir.join("calibration.toml");
    std::fs::write(&path, calibration.to_toml_string()).unwrap();
    (calibration, path)
}

/// The emulator, 4 times faster than real time, its servos at full speed.
fn walking_emulator(calibration: RobotCalibration) -> EmulatorHandle {
    serve(
        sim(),
        EmulatorConfig {
            calibration,
            speed: 4.0,
            ..EmulatorConfig::default()
        },
    )
    .expect("the emulator starts")
}

/// The flags of a hardware command against `emu` with `calibration`.
fn link_flags<'a>(emu: &'a EmulatorHandle, calibration: &'a Path) -> Vec<&'a str> {
    vec![
        "--backend",
        "hardware",
        "--servo-port",
        emu.servo_port(),
        "--sensor-port",
        emu.sensor_port(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--bus-timeout-ms",
        BUS_TIMEOUT_MS,
        "--emulator-speed",
        "4",
    ]
}

#[test]
fn a_walking_table_walks_through_the_emulator_as_in_simulation() {
    let dir = scratch("hil-walk");
    let table = east_west_table(&dir);
    let (calibration, calibration_file) = calibration_at_full_speed(&dir);
    let q = table.to_str().unwrap();
    let walk = ["eval", "--q", q, "--steps", "40", "--json"];
    let sim = json(&walk);
    let emu = walking_emulator(calibration);
    let before = emu.status().torso_position_m[0];
    let hw = json(&[&walk[..], &link_flags(&emu, &calibration_file)].concat());
    let walked = emu.status().torso_position_m[0] - before;
    assert_eq!(hw["backend"], "hardware");
    assert_eq!(
        (&hw["steps"], &hw["fell"]),
        (&sim["steps"], &sim["fell"]),
        "sim {sim} vs hardware {hw}"
    );
    let distance = sim["distance_m"].as_f64().unwrap();
    assert!(distance > 0.3, "the policy walks: {sim}");
    assert!(
        (walked - distance).abs() < 0.1 * distance,
        "the emulated robot walked {walked} m, the simulation {distance} m"
    );
    // The robot cannot tell how far it went: the report says whence its
    // distance comes.
    assert!(
        hw["distance_from"].as_str().unwrap().contains("gait"),
        "{hw}"
    );
}

/// `biped train --scenario walk` on the emulator, greedy from the walking
/// table, stopped by `stop` once the first episode is checkpointed: the run
/// must end with the torque off, a message naming `what`, and its
/// checkpoint whole.
fn walk_training_stops(stop: impl FnOnce(&EmulatorHandle, u32), what: &[&str]) {
    let dir = scratch(&format!("hil-walk-stop-{}", what[0].replace(' ', "-")));
    let table = east_west_table(&dir);
    let (calibration, calibration_file) = calibration_at_full_speed(&dir);
    let greedy = dir.join("greedy.toml");
    let greedy_walk = learner::config::TrainConfig {
        exploration: learner::config::ExplorationKind::Constant,
        epsilon: 0.0,
        ..coarse_walk()
    };
    std::fs::write(&greedy, toml::to_string(&greedy_walk).unwrap()).unwrap();
    let run = dir.join("run");
    let emu = walking_emulator(calibration);
    let mut args = learning_on_the_robot(&run, &table, &greedy, "20", "8");
    args.extend(["--scenario", "walk"]);
    args.extend(link_flags(&emu, &calibration_file));
    let child = biped(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("biped train starts");
    let checkpoint = run.join("checkpoints").join("seed-0000.json");
    assert!(
        wait_for(Duration::from_secs(90), || checkpoint.exists()),
        "no episode was checkpointed"
    );
    stop(&emu, child.id());
    let out = child.wait_with_output().expect("biped train ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    for needle in what {
        assert!(stderr.contains(needle), "`{stderr}` lacks `{needle}`");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        wait_for(Duration::from_secs(2), || torque(&emu, false)),
        "the torque is still on: {stderr}"
    );
    let saved: Value = serde_json::from_str(&read(&checkpoint)).expect("a whole checkpoint");
    let records = saved["records"].as_array().unwrap();
    assert!(
        !records.is_empty() && records.len() < 20,
        "{}",
        records.len()
    );
}

#[test]
fn a_servo_error_bit_stops_a_walk_with_the_torque_off() {
    walk_training_stops(
        |emu, _| {
            emu.set_fault(13, Fault::ErrorBits(StatusErrors::OVERHEATING));
        },
        &["overheating", "r_knee"],
    );
}

#[test]
fn a_silent_sensor_link_stops_a_walk_with_the_torque_off() {
    walk_training_stops(
        |emu, _| emu.set_sensor_mode(SensorMode::Silent),
        &["sensor link", "no valid frame"],
    );
}

#[test]
fn sigterm_stops_a_walk_with_the_torque_off() {
    walk_training_stops(
        |_, pid| {
            let killed = Command::new("kill")
                .args(["-TERM", &pid.to_string()])
                .status()
                .expect("kill runs");
            assert!(killed.success());
        },
        &["SIGTERM"],
    );
}
