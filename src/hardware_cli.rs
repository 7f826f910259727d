//! `biped robot ...` (the real robot's servo bus and foot sensors) and
//! `biped emulate` (the hardware-in-the-loop emulator on pseudo-terminals).
//! The procedures are described in `docs/HARDWARE.md`.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use bioloid::Backend;
use dynamixel::protocol::to_hex;
use dynamixel::{
    ax12, Bus, BusConfig, ChannelCalibration, DryRunPort, Fault, FootCalibration, Port,
    RobotCalibration, StatusErrors, CHANNEL_COUNT, CHANNEL_NAMES, JOINT_NAMES,
};
use emulator::{EmulatorConfig, EmulatorHandle, SensorMode};
use hardware::serialport;
use hardware::servos;
use hardware::{HardwareConfig, HardwareRobot, DEFAULT_SENSOR_BAUD};
use learner::qfile::write_atomic;
use robot::{posture, Foot, Robot, RobotConfig, Terrain};
use serde_json::{json, Value};

use crate::commands::{model_files, print};

/// `biped robot`: the real robot's servo bus and foot sensors.
#[derive(clap::Args)]
pub struct RobotArgs {
    #[command(subcommand)]
    command: RobotCommand,
}

#[derive(clap::Subcommand)]
enum RobotCommand {
    /// Ping every servo of the calibration; report its model and firmware.
    Ping(PortArgs),
    /// Read every servo (torque, goal, position, speed, load, voltage,
    /// temperature) and, with --sensor-port, the foot forces and ZMP (only
    /// those when --servo-port is not given).
    Read(ReadArgs),
    /// Turn the torque off on every servo (broadcast), then check each.
    TorqueOff(PortArgs),
    /// Fit the foot sensors' counts-to-newtons calibration from known loads.
    CalibrateSensors(CalibrateSensorsArgs),
    /// Hold a posture with torque on and report the ZMP; torque off at the
    /// end, on Ctrl-C or SIGTERM, and on any safety stop.
    Hold(HoldArgs),
    /// Write a robot calibration file to edit: servo IDs 1 to 18, directions,
    /// zero offsets, and the model's joint ranges as limits.
    InitCalibration(InitCalibrationArgs),
}

/// Options of `biped robot init-calibration`.
#[derive(clap::Args)]
struct InitCalibrationArgs {
    /// Where to write the file (TOML, written atomically).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Serial port of the servo bus to record in the file.
    #[arg(long, default_value = "/dev/ttyUSB0")]
    servo_port: String,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
}

/// `biped robot init-calibration`.
fn init_calibration(args: &InitCalibrationArgs) -> Result<()> {
    if args.out.exists() && !args.force {
        bail!(
            "{} exists: pass --force to overwrite it",
            args.out.display()
        );
    }
    let robot = Robot::load(&model_files(), &Terrain::Plain, RobotConfig::default())?;
    let mut calibration = RobotCalibration {
        port: args.servo_port.clone(),
        ..RobotCalibration::default()
    };
    for (joint, [lo, hi]) in calibration.joints.iter_mut().zip(robot.joint_ranges()) {
        // Whole degrees inside the model's range, within the AX-12A's 300 degrees.
        joint.min_deg = lo.to_degrees().ceil().max(-150.0);
        joint.max_deg = hi.to_degrees().floor().min(150.0);
    }
    write_atomic(&args.out, calibration.to_toml_string().as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {}: check each joint's id, direction and zero_offset (docs/HARDWARE.md)",
        args.out.display()
    );
    Ok(())
}

/// The ports and calibration files of a real robot (or of `biped emulate`).
#[derive(clap::Args)]
pub struct LinkArgs {
    /// Serial port of the servo bus (default: the calibration file's `port`).
    #[arg(long)]
    servo_port: Option<String>,
    /// Serial port of the foot sensors (a Bluetooth serial port, a USB
    /// serial adapter...).
    #[arg(long)]
    sensor_port: Option<String>,
    /// Baud rate of the servo bus (default: the calibration file's, 1000000).
    #[arg(long)]
    baud: Option<u32>,
    /// Baud rate of the sensor link.
    #[arg(long, default_value_t = DEFAULT_SENSOR_BAUD)]
    sensor_baud: u32,
    /// Robot calibration file (TOML: servo IDs, directions, zero offsets,
    /// limits, speed, torque limit); the defaults without it.
    #[arg(long, value_name = "FILE")]
    calibration: Option<PathBuf>,
    /// Foot sensor calibration file (TOML: gain and offset per channel).
    #[arg(long, value_name = "FILE")]
    sensor_calibration: Option<PathBuf>,
    /// Against `biped emulate --speed F`: its speed, so that each control
    /// interval (wall clock) still spans the simulated time it should.
    #[arg(long, default_value_t = 1.0)]
    emulator_speed: f64,
    /// How long the servo bus waits for a servo's answer (ms) before it
    /// resends; raise it on a loaded machine or a slow adapter.
    #[arg(long, default_value_t = 20)]
    bus_timeout_ms: u64,
}

/// The ports and files every `biped robot` subcommand takes.
#[derive(clap::Args)]
struct PortArgs {
    #[command(flatten)]
    link: LinkArgs,
    /// Print the packets that would be sent (hex, one per line) and open no port.
    #[arg(long)]
    dry_run: bool,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
}

impl std::ops::Deref for PortArgs {
    type Target = LinkArgs;
    fn deref(&self) -> &LinkArgs {
        &self.link
    }
}

impl LinkArgs {
    /// The bus settings: the defaults with `--bus-timeout-ms`.
    fn bus_config(&self) -> Result<BusConfig> {
        if self.bus_timeout_ms == 0 {
            bail!("--bus-timeout-ms 0: expected a positive time");
        }
        Ok(BusConfig {
            timeout: Duration::from_millis(self.bus_timeout_ms),
            ..BusConfig::default()
        })
    }

    /// Connects to the robot with these ports and files, `control_interval_s`
    /// apart (in the robot's time).
    pub fn connect(&self, control_interval_s: f64) -> Result<HardwareRobot> {
        self.connect_with(self.hardware_config(control_interval_s)?)
    }

    /// The link's settings, `control_interval_s` apart (in the robot's
    /// time: the wall clock's, scaled by `--emulator-speed`).
    fn hardware_config(&self, control_interval_s: f64) -> Result<HardwareConfig> {
        if !(self.emulator_speed > 0.0 && self.emulator_speed <= 100.0) {
            bail!(
                "--emulator-speed {}: expected a factor in (0, 100]",
                self.emulator_speed
            );
        }
        Ok(HardwareConfig {
            calibration: self.calibration()?,
            foot: self.foot()?,
            servo_baud: self.baud,
            sensor_baud: self.sensor_baud,
            control_interval_s,
            time_scale: self.emulator_speed,
            bus: self.bus_config()?,
            ..HardwareConfig::default()
        })
    }

    /// Connects with `config` to this link's ports.
    fn connect_with(&self, config: HardwareConfig) -> Result<HardwareRobot> {
        let servo_port = self.servo_port(&config.calibration);
        Ok(HardwareRobot::connect(
            &servo_port,
            self.sensor_port()?,
            config,
        )?)
    }

    fn calibration(&self) -> Result<RobotCalibration> {
        match &self.calibration {
            Some(path) => RobotCalibration::load(path)
                .with_context(|| format!("robot calibration {}", path.display())),
            None => Ok(RobotCalibration::default()),
        }
    }

    fn foot(&self) -> Result<FootCalibration> {
        match &self.sensor_calibration {
            Some(path) => FootCalibration::load(path)
                .with_context(|| format!("sensor calibration {}", path.display())),
            None => Ok(FootCalibration::default()),
        }
    }

    fn servo_port(&self, calibration: &RobotCalibration) -> String {
        self.servo_port
            .clone()
            .unwrap_or_else(|| calibration.port.clone())
    }

    fn baud(&self, calibration: &RobotCalibration) -> Result<u32> {
        match self.baud.unwrap_or(calibration.baud) {
            0 => bail!("--baud 0: expected a positive baud rate"),
            baud => Ok(baud),
        }
    }

    fn sensor_port(&self) -> Result<&str> {
        self.sensor_port
            .as_deref()
            .ok_or_else(|| anyhow!("--sensor-port PORT is required"))
    }

    fn open_bus(&self, calibration: &RobotCalibration) -> Result<(Bus<servos::BoxedPort>, String)> {
        let path = self.servo_port(calibration);
        let baud = self.baud(calibration)?;
        let config = self.bus_config()?;
        let port = hardware::open_port(&path, baud, config.timeout, "servo bus")?;
        let bus = Bus::new(servos::BoxedPort(Box::new(port)), config);
        Ok((bus, path))
    }

    fn open_sensors(&self) -> Result<(Box<dyn serialport::SerialPort>, String)> {
        let path = self.sensor_port()?.to_owned();
        if self.sensor_baud == 0 {
            bail!("--sensor-baud 0: expected a positive baud rate");
        }
        let port = hardware::open_port(
            &path,
            self.sensor_baud,
            Duration::from_millis(10),
            "sensor link",
        )?;
        port.clear(serialport::ClearBuffer::Input)
            .with_context(|| format!("{path}: cannot flush the sensor link"))?;
        Ok((port, path))
    }
}

/// Prints a dry run's packets.
fn print_packets(json: bool, what: &str, port: &DryRunPort) {
    let packets: Vec<String> = port.packets().iter().map(|p| to_hex(p)).collect();
    print(
        json,
        &json!({ "dry_run": what, "packets": packets }),
        || {
            format!(
                "# {what}: {} packets (a dry run: answers are faked, reads give zeros)\n{}",
                packets.len(),
                port.hex().trim_end()
            )
        },
    );
}

fn dry_bus() -> Bus<DryRunPort> {
    Bus::new(DryRunPort::new(), BusConfig::default())
}

/// `biped robot`.
pub fn robot(args: &RobotArgs) -> Result<()> {
    match &args.command {
        RobotCommand::Ping(a) => ping(a),
        RobotCommand::Read(a) => read(a),
        RobotCommand::TorqueOff(a) => torque_off(a),
        RobotCommand::CalibrateSensors(a) => calibrate_sensors(a),
        RobotCommand::Hold(a) => hold(a),
        RobotCommand::InitCalibration(a) => init_calibration(a),
    }
}

/// Pings and identifies every servo; the names of those that fail.
fn ping_each<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> (Vec<Value>, Vec<String>) {
    let (mut rows, mut failures) = (Vec::new(), Vec::new());
    for (i, joint) in calibration.joints.iter().enumerate() {
        let result = bus
            .ping(joint.id)
            .and_then(|()| bus.read(joint.id, ax12::MODEL_NUMBER, 3));
        match result {
            Ok(bytes) => rows.push(json!({
                "id": joint.id,
                "joint": JOINT_NAMES[i],
                "model": u16::from_le_bytes([bytes[0], bytes[1]]),
                "firmware": bytes[2],
            })),
            Err(e) => {
                let message = servos::servo_error(port, calibration, e).to_string();
                rows.push(json!({ "id": joint.id, "joint": JOINT_NAMES[i], "error": message }));
                failures.push(message);
            }
        }
    }
    (rows, failures)
}

fn fail_on(failures: &[String]) -> Result<()> {
    match failures {
        [] => Ok(()),
        [one] => bail!("{one}"),
        many => bail!("{} servos failed:\n  {}", many.len(), many.join("\n  ")),
    }
}

/// `biped robot ping`.
fn ping(args: &PortArgs) -> Result<()> {
    let calibration = args.calibration()?;
    if args.dry_run {
        let mut bus = dry_bus();
        let port = args.servo_port(&calibration);
        ping_each(&mut bus, &calibration, &port);
        print_packets(args.json, &format!("ping on {port}"), bus.port());
        return Ok(());
    }
    let (mut bus, port) = args.open_bus(&calibration)?;
    let (rows, failures) = ping_each(&mut bus, &calibration, &port);
    let ok = rows.len() - failures.len();
    print(args.json, &json!({ "port": port, "servos": rows }), || {
        let mut text = format!("{port}: {ok} of {} servos answer", rows.len());
        for row in &rows {
            if row.get("error").is_none() {
                text += &format!(
                    "\n  servo {:>3} {:<17} model {} firmware {}",
                    row["id"].as_u64().unwrap_or(0),
                    row["joint"].as_str().unwrap_or(""),
                    row["model"],
                    row["firmware"]
                );
            }
        }
        text
    });
    fail_on(&failures)
}

/// Options of `biped robot read`.
#[derive(clap::Args)]
struct ReadArgs {
    #[command(flatten)]
    ports: PortArgs,
    /// How long to read the sensor link (s).
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
}

/// Registers 24..=43 of every servo: one READ of 20 bytes each.
fn read_each<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> (Vec<Value>, Vec<String>) {
    let (mut rows, mut failures) = (Vec::new(), Vec::new());
    let first = ax12::TORQUE_ENABLE;
    let len = ax12::PRESENT_TEMPERATURE - first + 1;
    for (i, joint) in calibration.joints.iter().enumerate() {
        match bus.read(joint.id, first, len) {
            Ok(b) => {
                let at = |addr: u8| usize::from(addr - first);
                let u16_at = |addr: u8| u16::from_le_bytes([b[at(addr)], b[at(addr) + 1]]);
                let present = u16_at(ax12::PRESENT_POSITION);
                rows.push(json!({
                    "id": joint.id,
                    "joint": JOINT_NAMES[i],
                    "torque": b[at(ax12::TORQUE_ENABLE)] != 0,
                    "goal_ticks": u16_at(ax12::GOAL_POSITION),
                    "position_ticks": present,
                    "angle_deg": joint.ticks_to_angle(present).to_degrees(),
                    "moving_speed": u16_at(ax12::MOVING_SPEED),
                    "torque_limit": u16_at(ax12::TORQUE_LIMIT),
                    "speed": ax12::signed_magnitude(u16_at(ax12::PRESENT_SPEED)),
                    "load": ax12::signed_magnitude(u16_at(ax12::PRESENT_LOAD)),
                    "voltage_v": f64::from(b[at(ax12::PRESENT_VOLTAGE)]) / 10.0,
                    "temperature_c": b[at(ax12::PRESENT_TEMPERATURE)],
                }));
            }
            Err(e) => {
                let message = servos::servo_error(port, calibration, e).to_string();
                rows.push(json!({ "id": joint.id, "joint": JOINT_NAMES[i], "error": message }));
                failures.push(message);
            }
        }
    }
    (rows, failures)
}

fn zmp_json(forces: &[f64; 8]) -> Value {
    let zmp = |foot| {
        bioloid::foot_zmp(forces, foot)
            .map(|z| json!({ "forward_m": z.forward, "right_m": z.right }))
    };
    json!({ "right": zmp(Foot::Right), "left": zmp(Foot::Left) })
}

/// `biped robot read`.
fn read(args: &ReadArgs) -> Result<()> {
    let calibration = args.ports.calibration()?;
    if !(args.seconds > 0.0 && args.seconds <= 60.0) {
        bail!("--seconds {}: expected 0 to 60 s", args.seconds);
    }
    if args.ports.dry_run {
        let mut bus = dry_bus();
        let port = args.ports.servo_port(&calibration);
        read_each(&mut bus, &calibration, &port);
        print_packets(args.ports.json, &format!("read on {port}"), bus.port());
        return Ok(());
    }
    let foot = args.ports.foot()?;
    let (servo_rows, failures, servo_port) =
        if args.ports.servo_port.is_some() || args.ports.sensor_port.is_none() {
            let (mut bus, port) = args.ports.open_bus(&calibration)?;
            let (rows, failures) = read_each(&mut bus, &calibration, &port);
            (rows, failures, Some(port))
        } else {
            (Vec::new(), Vec::new(), None)
        };
    let sensors = match &args.ports.sensor_port {
        None => Value::Null,
        Some(_) => {
            let (mut port, path) = args.ports.open_sensors()?;
            let (frames, reader) = hardware::sensor::collect_frames(
                &mut port,
                foot,
                Duration::from_secs_f64(args.seconds),
            )
            .with_context(|| format!("reading the sensor link {path}"))?;
            if frames.is_empty() {
                bail!("sensor link {path}: no valid frame in {} s", args.seconds);
            }
            let forces = reader.forces();
            json!({
                "port": path,
                "frames": frames.len(),
                "stats": reader.stats(),
                "counts": frames.last().map(|f| f.counts),
                "forces_n": forces,
                "channels": CHANNEL_NAMES,
                "total_n": forces.iter().sum::<f64>(),
                "zmp": zmp_json(&forces),
            })
        }
    };
    let value = json!({ "servo_port": servo_port, "servos": servo_rows, "sensors": sensors });
    print(args.ports.json, &value, || {
        let mut text = String::new();
        if let Some(port) = &servo_port {
            text += &format!(
                "{port}:\n  servo joint              torque angle(deg)  goal  pos speed load    V   C"
            );
            for r in servo_rows.iter().filter(|r| r.get("error").is_none()) {
                text += &format!(
                    "\n  {:>5} {:<18} {:<6} {:>10.1} {:>5} {:>4} {:>5} {:>4} {:>4.1} {:>3}",
                    r["id"].as_u64().unwrap_or(0),
                    r["joint"].as_str().unwrap_or(""),
                    if r["torque"].as_bool().unwrap_or(false) {
                        "on"
                    } else {
                        "off"
                    },
                    r["angle_deg"].as_f64().unwrap_or(0.0),
                    r["goal_ticks"].as_u64().unwrap_or(0),
                    r["position_ticks"].as_u64().unwrap_or(0),
                    r["speed"].as_i64().unwrap_or(0),
                    r["load"].as_i64().unwrap_or(0),
                    r["voltage_v"].as_f64().unwrap_or(0.0),
                    r["temperature_c"].as_u64().unwrap_or(0)
                );
            }
        }
        if !sensors.is_null() {
            text += &format!(
                "\n{}: {} frames; forces (N) {}: {:.2?}; total {:.2} N; ZMP {}",
                sensors["port"].as_str().unwrap_or(""),
                sensors["frames"],
                CHANNEL_NAMES.join(" "),
                sensors["forces_n"]
                    .as_array()
                    .map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<_>>())
                    .unwrap_or_default(),
                sensors["total_n"].as_f64().unwrap_or(0.0),
                sensors["zmp"]
            );
        }
        text.trim_start().to_owned()
    });
    fail_on(&failures)
}

/// Reads each servo's torque enable; the ones not confirmed off.
fn check_torque_off<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> Vec<String> {
    let mut failures = Vec::new();
    for (i, joint) in calibration.joints.iter().enumerate() {
        match bus.read_u8(joint.id, ax12::TORQUE_ENABLE) {
            Ok(0) => {}
            Ok(_) => failures.push(format!(
                "servo bus {port}: servo {} (joint {}) still has torque on",
                joint.id, JOINT_NAMES[i]
            )),
            Err(e) => failures.push(servos::servo_error(port, calibration, e).to_string()),
        }
    }
    failures
}

/// `biped robot torque-off`.
fn torque_off(args: &PortArgs) -> Result<()> {
    let calibration = args.calibration()?;
    if args.dry_run {
        let mut bus = dry_bus();
        let port = args.servo_port(&calibration);
        servos::torque_off(&mut bus)?;
        check_torque_off(&mut bus, &calibration, &port);
        print_packets(args.json, &format!("torque-off on {port}"), bus.port());
        return Ok(());
    }
    let (mut bus, port) = args.open_bus(&calibration)?;
    servos::torque_off(&mut bus)
        .with_context(|| format!("servo bus {port}: sending torque off"))?;
    let failures = check_torque_off(&mut bus, &calibration, &port);
    let value = json!({ "port": port, "torque_off_sent": true, "unconfirmed": failures });
    print(args.json, &value, || {
        format!(
            "{port}: torque off sent to every servo (broadcast); {} of {} confirmed off",
            calibration.joints.len() - failures.len(),
            calibration.joints.len()
        )
    });
    fail_on(&failures)
}

/// Options of `biped robot calibrate-sensors`.
#[derive(clap::Args)]
struct CalibrateSensorsArgs {
    #[command(flatten)]
    ports: PortArgs,
    /// Where to write the fitted calibration (TOML, written atomically).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// The known masses put on each sensor in turn (g), at least two different ones.
    #[arg(long, value_delimiter = ',', default_value = "0,200,500,1000")]
    masses_g: Vec<f64>,
    /// The channels to calibrate (default all 8); the others keep the
    /// values of --sensor-calibration (or the defaults).
    #[arg(long, value_delimiter = ',')]
    channels: Vec<String>,
    /// Seconds of frames averaged (by their median) per load.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
}

/// Standard gravity (m/s^2): grams to newtons.
const G: f64 = 9.80665;

/// `biped robot calibrate-sensors`.
fn calibrate_sensors(args: &CalibrateSensorsArgs) -> Result<()> {
    if args.masses_g.len() < 2 || args.masses_g.iter().any(|m| !(m.is_finite() && *m >= 0.0)) {
        bail!(
            "--masses-g {:?}: expected at least two masses >= 0 g",
            args.masses_g
        );
    }
    if !(args.seconds >= 0.1 && args.seconds <= 60.0) {
        bail!("--seconds {}: expected 0.1 to 60 s per load", args.seconds);
    }
    let channels: Vec<usize> = if args.channels.is_empty() {
        (0..CHANNEL_COUNT).collect()
    } else {
        args.channels
            .iter()
            .map(|name| {
                CHANNEL_NAMES.iter().position(|n| n == name).ok_or_else(|| {
                    anyhow!(
                        "--channels {name}: expected one of {}",
                        CHANNEL_NAMES.join(", ")
                    )
                })
            })
            .collect::<Result<_>>()?
    };
    let mut calibration = args.ports.foot()?;
    let steps: Vec<(usize, f64)> = channels
        .iter()
        .flat_map(|&c| args.masses_g.iter().map(move |&m| (c, m)))
        .collect();
    if args.ports.dry_run {
        let plan: Vec<String> = steps
            .iter()
            .map(|&(c, m)| format!("{} under {m} g ({:.3} N)", CHANNEL_NAMES[c], m / 1000.0 * G))
            .collect();
        print(
            args.ports.json,
            &json!({ "dry_run": "calibrate-sensors", "steps": plan, "out": args.out }),
            || {
                format!(
                "# calibrate-sensors sends nothing; it would read the sensor link {} at {} baud for {} s per step:\n{}\nand write {}",
                args.ports.sensor_port.as_deref().unwrap_or("(--sensor-port)"),
                args.ports.sensor_baud,
                args.seconds,
                plan.join("\n"),
                args.out.display()
            )
            },
        );
        return Ok(());
    }
    let (mut port, path) = args.ports.open_sensors()?;
    let stdin = std::io::stdin();
    let mut lines = stdin.lock().lines();
    let mut samples: Vec<Vec<(u16, f64)>> = vec![Vec::new(); CHANNEL_COUNT];
    for (k, &(channel, mass)) in steps.iter().enumerate() {
        let name = CHANNEL_NAMES[channel];
        let newtons = mass / 1000.0 * G;
        eprintln!(
            "[{}/{}] put {mass} g ({newtons:.3} N) on sensor {name} alone, then press Enter",
            k + 1,
            steps.len()
        );
        match lines.next() {
            Some(Ok(_)) => {}
            Some(Err(e)) => bail!("reading the confirmation from stdin: {e}"),
            None => bail!("stdin closed before {mass} g on {name} was confirmed; nothing written"),
        }
        port.clear(serialport::ClearBuffer::Input)
            .with_context(|| format!("{path}: cannot flush the sensor link"))?;
        // Let the load settle and stale bytes drain.
        hardware::sensor::collect_frames(&mut port, calibration, Duration::from_millis(100))
            .with_context(|| format!("reading the sensor link {path}"))?;
        let (frames, _) = hardware::sensor::collect_frames(
            &mut port,
            calibration,
            Duration::from_secs_f64(args.seconds),
        )
        .with_context(|| format!("reading the sensor link {path}"))?;
        if frames.len() < 3 {
            bail!(
                "sensor link {path}: only {} valid frames in {} s (expected a steady stream)",
                frames.len(),
                args.seconds
            );
        }
        let counts: Vec<f64> = frames
            .iter()
            .map(|f| f64::from(f.counts[channel]))
            .collect();
        let median = robot::median(&counts);
        // why: a median of u16 counts lies in 0..=65535.
        samples[channel].push((median.round() as u16, newtons));
        eprintln!("    {name}: {median} counts");
    }
    let mut rows = Vec::new();
    for &channel in &channels {
        let name = CHANNEL_NAMES[channel];
        let fit = ChannelCalibration::fit(&samples[channel])
            .map_err(|e| anyhow!("channel {name}: {e}"))?;
        if fit.gain <= 0.0 {
            bail!(
                "channel {name}: the counts fall as the load grows (gain {} N/count): check its wiring; nothing written",
                fit.gain
            );
        }
        let residual = samples[channel]
            .iter()
            .map(|&(c, n)| (fit.newtons(c) - n).abs())
            .fold(0.0, f64::max);
        calibration.channels[channel] = fit;
        rows.push(json!({
            "channel": name,
            "gain_n_per_count": fit.gain,
            "offset_n": fit.offset,
            "max_residual_n": residual,
            "samples": samples[channel],
        }));
    }
    write_atomic(&args.out, calibration.to_toml_string().as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    print(
        args.ports.json,
        &json!({ "out": args.out, "channels": rows }),
        || {
            let mut text = format!("wrote {}", args.out.display());
            for r in &rows {
                text += &format!(
                    "\n  {:<14} gain {:.5} N/count, offset {:+.3} N, worst residual {:.3} N",
                    r["channel"].as_str().unwrap_or(""),
                    r["gain_n_per_count"].as_f64().unwrap_or(0.0),
                    r["offset_n"].as_f64().unwrap_or(0.0),
                    r["max_residual_n"].as_f64().unwrap_or(0.0)
                );
            }
            text
        },
    );
    Ok(())
}

/// Options of `biped robot hold`.
#[derive(clap::Args)]
struct HoldArgs {
    #[command(flatten)]
    ports: PortArgs,
    /// The posture: present (hold where it is), home, lean-right, lean-left,
    /// one-leg-right, one-leg-left.
    #[arg(long, default_value = "home")]
    posture: String,
    /// How long to hold (s); 0 holds until Ctrl-C.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Control interval (s).
    #[arg(long, default_value_t = RobotConfig::default().control_interval_s)]
    interval_s: f64,
    /// Sensor link silence that stops the robot (ms).
    #[arg(long, default_value_t = 500)]
    sensor_timeout_ms: u64,
}

fn named_posture(name: &str) -> Result<Option<posture::Posture>> {
    Ok(Some(match name {
        "present" => return Ok(None),
        "home" => posture::HOME,
        "lean-right" => posture::weight_over(Foot::Right),
        "lean-left" => posture::weight_over(Foot::Left),
        "one-leg-right" => posture::one_leg_stance(Foot::Right),
        "one-leg-left" => posture::one_leg_stance(Foot::Left),
        other => bail!(
            "--posture {other}: expected present, home, lean-right, lean-left, one-leg-right or one-leg-left"
        ),
    }))
}

/// `biped robot hold`.
fn hold(args: &HoldArgs) -> Result<()> {
    let target = named_posture(&args.posture)?;
    if !(args.seconds >= 0.0 && args.seconds.is_finite()) {
        bail!("--seconds {}: expected a duration >= 0 s", args.seconds);
    }
    if args.ports.dry_run {
        let calibration = args.ports.calibration()?;
        let mut bus = dry_bus();
        let port = args.ports.servo_port(&calibration);
        let present = servos::prepare(&mut bus, &calibration, &port, false)?;
        servos::enable_torque(&mut bus, &calibration, &port)?;
        servos::write_goal(&mut bus, &calibration, &target.unwrap_or(present), &port)?;
        servos::torque_off(&mut bus)?;
        print_packets(
            args.ports.json,
            &format!("hold on {port}: start-up, one goal, torque off"),
            bus.port(),
        );
        return Ok(());
    }
    let mut config = args.ports.hardware_config(args.interval_s)?;
    config.safety.sensor_timeout = Duration::from_millis(args.sensor_timeout_ms);
    let mut robot = args.ports.connect_with(config)?;
    if let Some(target) = target {
        robot.set_goal(&target);
    }
    let start = Instant::now();
    let mut out = std::io::stdout().lock();
    loop {
        robot.step_control()?;
        let forces = robot.forces();
        let line = json!({
            "t_s": start.elapsed().as_secs_f64(),
            "total_n": forces.iter().sum::<f64>(),
            "zmp": zmp_json(&forces),
            "fallen": robot.fallen(),
        });
        // why: a closed pipe must not stop the robot's safety; keep holding.
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
        if robot.fallen() {
            bail!(
                "{}",
                robot.fault().unwrap_or_else(|| "the robot fell".into())
            );
        }
        if args.seconds > 0.0 && start.elapsed().as_secs_f64() >= args.seconds {
            break;
        }
    }
    drop(robot);
    eprintln!("held {} s; torque off", args.seconds);
    Ok(())
}

/// Options of `biped emulate`.
#[derive(clap::Args)]
pub struct EmulateArgs {
    /// plain, seesaw, slope:DEG, or the path of an MJCF scene that includes bioloid.xml.
    #[arg(long, default_value = "plain")]
    terrain: String,
    /// Extra mass carried on the torso's back (kg).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    payload_kg: f64,
    /// Robot calibration file: servo IDs, directions and zero offsets of the emulated servos.
    #[arg(long, value_name = "FILE")]
    calibration: Option<PathBuf>,
    /// Foot sensor calibration file: forces become counts by its inverse.
    #[arg(long, value_name = "FILE")]
    sensor_calibration: Option<PathBuf>,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Sensor frames per simulated second.
    #[arg(long, default_value_t = 100.0)]
    frame_rate_hz: f64,
    /// Stop after this many wall-clock seconds (0: run until `quit` or a signal).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
}

/// Prints one JSON line on stdout, at once.
fn emit(value: &Value) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{value}");
    let _ = out.flush();
}

/// `biped emulate`.
pub fn emulate(args: &EmulateArgs) -> Result<()> {
    let config = RobotConfig {
        payload_kg: args.payload_kg,
        ..RobotConfig::default()
    };
    config
        .validate()
        .map_err(|e| anyhow!("--payload-kg: {e}"))?;
    if !(args.seconds >= 0.0 && args.seconds.is_finite()) {
        bail!("--seconds {}: expected a duration >= 0 s", args.seconds);
    }
    let terrain: Terrain = args.terrain.parse().map_err(anyhow::Error::msg)?;
    let robot = Robot::load(&model_files(), &terrain, config)?;
    let calibration = match &args.calibration {
        Some(path) => RobotCalibration::load(path)
            .with_context(|| format!("robot calibration {}", path.display()))?,
        None => RobotCalibration::default(),
    };
    let foot = match &args.sensor_calibration {
        Some(path) => FootCalibration::load(path)
            .with_context(|| format!("sensor calibration {}", path.display()))?,
        None => FootCalibration::default(),
    };
    let ids: Vec<u8> = calibration.joints.iter().map(|j| j.id).collect();
    let emulator = emulator::serve(
        robot,
        EmulatorConfig {
            calibration,
            foot,
            speed: args.speed,
            frame_rate_hz: args.frame_rate_hz,
            ..EmulatorConfig::default()
        },
    )?;
    emit(&json!({
        "servo_port": emulator.servo_port(),
        "sensor_port": emulator.sensor_port(),
        "servo_ids": ids,
        "terrain": args.terrain,
        "speed": args.speed,
    }));
    let emulator = Arc::new(emulator);
    let quit = Arc::new(AtomicBool::new(false));
    {
        let (emulator, quit) = (Arc::clone(&emulator), Arc::clone(&quit));
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                match command(&emulator, line.trim()) {
                    Ok(Some(value)) => emit(&value),
                    Ok(None) => {
                        quit.store(true, Ordering::SeqCst);
                        break;
                    }
                    Err(e) => emit(&json!({ "error": format!("{e:#}") })),
                }
            }
        });
    }
    let start = Instant::now();
    while !quit.load(Ordering::SeqCst) && emulator.is_running() {
        if args.seconds > 0.0 && start.elapsed().as_secs_f64() >= args.seconds {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Some(error) = emulator.status().error {
        bail!("the emulator stopped: {error}");
    }
    Ok(())
}

/// The error bits `fault ID NAME` injects.
fn error_bits(name: &str) -> Option<StatusErrors> {
    StatusErrors::NAMED
        .iter()
        .find(|(_, n)| n.replace(' ', "-") == name)
        .map(|(bits, _)| *bits)
}

/// One line of `biped emulate`'s stdin: the answer to print, or `None` for `quit`.
fn command(emulator: &EmulatorHandle, line: &str) -> Result<Option<Value>> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let ok = |what: String| Ok(Some(json!({ "ok": what })));
    match words.as_slice() {
        [] => Ok(Some(json!({}))),
        ["quit"] => Ok(None),
        ["status"] => Ok(Some(serde_json::to_value(emulator.status())?)),
        ["sensors", "simulated"] => {
            emulator.set_sensor_mode(SensorMode::Simulated);
            ok(line.into())
        }
        ["sensors", "silent"] => {
            emulator.set_sensor_mode(SensorMode::Silent);
            ok(line.into())
        }
        ["sensors", "fixed", forces @ ..] if forces.len() == CHANNEL_COUNT => {
            let mut f = [0.0; CHANNEL_COUNT];
            for (slot, word) in f.iter_mut().zip(forces) {
                *slot = word
                    .parse()
                    .map_err(|_| anyhow!("sensors fixed: `{word}` is not a force in N"))?;
            }
            emulator.set_sensor_mode(SensorMode::Fixed(f));
            ok(line.into())
        }
        ["fault", id, kind @ ..] => {
            let id: u8 = id
                .parse()
                .map_err(|_| anyhow!("fault: `{id}` is not a servo ID"))?;
            let fault = match kind {
                ["clear"] => {
                    emulator.clear_fault(id);
                    return ok(line.into());
                }
                ["silent"] => Fault::Silent,
                ["corrupt"] => Fault::CorruptChecksum,
                ["bits", bits] => Fault::ErrorBits(StatusErrors::from_bits(
                    bits.parse()
                        .map_err(|_| anyhow!("fault bits: `{bits}` is not a byte"))?,
                )),
                [name] => Fault::ErrorBits(error_bits(name).ok_or_else(|| {
                    anyhow!(
                        "fault {id} {name}: expected clear, silent, corrupt, bits N or one of {}",
                        StatusErrors::NAMED.map(|(_, n)| n.replace(' ', "-")).join(", ")
                    )
                })?),
                _ => bail!("fault {id}: expected clear, silent, corrupt, bits N or an error name"),
            };
            if !emulator.set_fault(id, fault) {
                bail!("fault: no emulated servo has ID {id}");
            }
            ok(line.into())
        }
        _ => bail!(
            "unknown command `{line}`: expected status, sensors simulated|silent|fixed F0..F7, fault ID KIND, or quit"
        ),
    }
}
