//! `biped emulate`: the simulated robot on two pseudo-terminals.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use bioloid::{RobotConfig, Terrain};
use dynamixel::{Fault, FootCalibration, RobotCalibration, StatusErrors, CHANNEL_COUNT};
use emulator::{EmulatorConfig, EmulatorHandle, SensorMode};
use serde_json::{json, Value};
use sim::Robot;

use crate::cli::model_files;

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
    #[command(flatten)]
    perturb: crate::cli::PerturbArgs,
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
        perturb: args.perturb.apply(Default::default())?,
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
