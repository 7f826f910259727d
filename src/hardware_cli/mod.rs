//! `biped robot ...` (the real robot's servo bus and foot sensors) and
//! `biped emulate` (the hardware-in-the-loop emulator on pseudo-terminals).
//! The procedures are described in `docs/HARDWARE.md`.

mod bus;
mod emulate;
mod sensors;

use bus::{hold, ping, read, torque_off, HoldArgs, ReadArgs};
pub use emulate::{emulate, EmulateArgs};
use sensors::{calibrate_sensors, CalibrateSensorsArgs};

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use bioloid::{RobotConfig, Terrain};
use dynamixel::protocol::to_hex;
use dynamixel::{
    ax12, Bus, BusConfig, DryRunPort, FootCalibration, Port, RobotCalibration, JOINT_NAMES,
};
use hardware::serialport;
use hardware::servos;
use hardware::{HardwareConfig, HardwareRobot, DEFAULT_SENSOR_BAUD};
use learner::qfile::write_atomic;
use serde_json::{json, Value};
use sim::Robot;

use crate::cli::{model_files, print};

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
#[derive(clap::Args, Clone, Debug, PartialEq)]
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
    #[arg(long, default_value_t = REAL_TIME)]
    emulator_speed: f64,
    /// How long the servo bus waits for a servo's answer (ms) before it
    /// resends; raise it on a loaded machine or a slow adapter.
    #[arg(long, default_value_t = DEFAULT_BUS_TIMEOUT_MS)]
    bus_timeout_ms: u64,
}

/// The robot's seconds per wall-clock second: the real robot's.
const REAL_TIME: f64 = 1.0;

/// The servo bus's answer timeout unless `--bus-timeout-ms` says otherwise (ms).
const DEFAULT_BUS_TIMEOUT_MS: u64 = 20;

impl Default for LinkArgs {
    /// No ports: the flags' defaults, for a run in simulation.
    fn default() -> Self {
        LinkArgs {
            servo_port: None,
            sensor_port: None,
            baud: None,
            sensor_baud: DEFAULT_SENSOR_BAUD,
            calibration: None,
            sensor_calibration: None,
            emulator_speed: REAL_TIME,
            bus_timeout_ms: DEFAULT_BUS_TIMEOUT_MS,
        }
    }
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
        if !(self.emulator_speed > 0.0 && self.emulator_speed <= emulator::MAX_SPEED) {
            bail!(
                "--emulator-speed {}: expected a factor in (0, {}]",
                self.emulator_speed,
                emulator::MAX_SPEED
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
