//! `biped robot ping`, `read`, `torque-off` and `hold`: the servo bus.

use super::{dry_bus, fail_on, ping_each, print_packets, PortArgs};
use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use bioloid::Backend;
use bioloid::{posture, Foot, RobotConfig};
use dynamixel::{ax12, Bus, Port, RobotCalibration, CHANNEL_NAMES, JOINT_NAMES};
use hardware::servos;
use serde_json::{json, Value};

use crate::cli::print;

/// `biped robot ping`.
pub(super) fn ping(args: &PortArgs) -> Result<()> {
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
pub(super) struct ReadArgs {
    #[command(flatten)]
    ports: PortArgs,
    /// How long to read the sensor link (s).
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
}

/// Registers 24..=43 of every servo: one READ of 20 bytes each.
pub(super) fn read_each<P: Port>(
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

pub(super) fn zmp_json(forces: &[f64; 8]) -> Value {
    let zmp = |foot| {
        bioloid::foot_zmp(forces, foot)
            .map(|z| json!({ "forward_m": z.forward, "right_m": z.right }))
    };
    json!({ "right": zmp(Foot::Right), "left": zmp(Foot::Left) })
}

/// `biped robot read`.
pub(super) fn read(args: &ReadArgs) -> Result<()> {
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
pub(super) fn check_torque_off<P: Port>(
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
pub(super) fn torque_off(args: &PortArgs) -> Result<()> {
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

/// Options of `biped robot hold`.
#[derive(clap::Args)]
pub(super) struct HoldArgs {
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

pub(super) fn named_posture(name: &str) -> Result<Option<posture::Posture>> {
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
pub(super) fn hold(args: &HoldArgs) -> Result<()> {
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
