//! `biped robot calibrate-sensors`: the foot sensors under known loads.

use super::PortArgs;
use std::io::BufRead;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use dynamixel::{ChannelCalibration, CHANNEL_COUNT, CHANNEL_NAMES};
use hardware::serialport;
use learner::qfile::write_atomic;
use serde_json::json;

use crate::cli::print;

/// Options of `biped robot calibrate-sensors`.
#[derive(clap::Args)]
pub(super) struct CalibrateSensorsArgs {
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
pub(super) const G: f64 = 9.80665;

/// `biped robot calibrate-sensors`.
pub(super) fn calibrate_sensors(args: &CalibrateSensorsArgs) -> Result<()> {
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
        // At least 3 frames: fewer are refused above.
        let median = bioloid::stats::median(&counts).unwrap_or(0.0);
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
