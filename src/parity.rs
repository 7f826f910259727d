//! `biped lab parity`: a walking table in simulation and through the
//! hardware path against an emulated robot (`biped emulate`'s, started
//! here, a fresh one per run), at several emulator speeds. A run keeps
//! parity when it does not fall where the simulation does not and its gait
//! estimate of the distance is within a tolerance of the simulation's.

use crate::cli::{model_files, print, write_text};
use crate::plots::{png, register_font};
use crate::train::scenario_for;
use anyhow::{bail, Context, Result};
use bioloid::{RobotConfig, Terrain};
use dynamixel::{ax12, RobotCalibration};
use emulator::{EmulatorConfig, EmulatorHandle};
use hardware::{HardwareConfig, HardwareRobot};
use learner::config::{Scenario, TrainConfig};
use learner::episode::{EpisodeRecord, Policy};
use learner::qfile::QFile;
use learner::task::Task;
use learner::QTable;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Options of `biped lab parity`.
#[derive(clap::Args)]
pub struct ParityArgs {
    /// Walking Q-table files written by `biped train`, comma-separated or repeated.
    #[arg(long, value_delimiter = ',', required = true)]
    q: Vec<PathBuf>,
    /// Directory of `parity.json`, `parity.md` and `parity.png` (created).
    #[arg(long)]
    out: PathBuf,
    /// Emulator speeds (simulated seconds per wall-clock second), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 4.0])]
    speeds: Vec<f64>,
    /// Runs per table and speed, each on a fresh emulator.
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Actions per walk.
    #[arg(long, default_value_t = 40)]
    steps: usize,
    /// How far a run's gait estimate may differ from the simulation's, as
    /// a share of it.
    #[arg(long, default_value_t = 0.1)]
    tolerance: f64,
    /// How long the servo bus waits for an answer (ms): a loaded machine
    /// delays the emulator's.
    #[arg(long, default_value_t = 100)]
    bus_timeout_ms: u64,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
    /// The emulated robot unlike its model (the simulation walks the model).
    #[command(flatten)]
    perturb: crate::cli::PerturbArgs,
}

/// One walk: what it did and how far it went.
#[derive(Clone, Debug, Serialize)]
pub struct Walked {
    /// Actions taken.
    pub steps: usize,
    /// Whether it fell.
    pub fell: bool,
    /// The gait's estimate, two steps a cycle: all the robot can tell (m).
    pub gait_distance_m: f64,
    /// How far the torso went, which only a simulation knows (m).
    pub distance_m: f64,
    /// The ZMP the controller read before the first action and after
    /// each: where a run through the hardware path parts from the
    /// simulation's.
    pub zmp: Vec<bioloid::Zmp>,
    /// The actions (from 1) that began a new learned phase: where a run's
    /// phases come sooner or later than the simulation's.
    pub phase_starts: Vec<usize>,
}

impl Walked {
    /// How many actions later than `simulation` this walk began the last
    /// learned phase both began (negative: sooner); `None` if either never
    /// left its first phase.
    pub fn actions_behind(&self, simulation: &Walked) -> Option<i64> {
        let both = self.phase_starts.len().min(simulation.phase_starts.len());
        let last = both.checked_sub(1)?;
        Some(self.phase_starts[last] as i64 - simulation.phase_starts[last] as i64)
    }
}

/// The actions (from 1) whose stage differs from the action's before.
fn phase_starts(stages: &[usize]) -> Vec<usize> {
    (1..stages.len())
        .filter(|&k| stages[k] != stages[k - 1])
        .map(|k| k + 1)
        .collect()
}

/// One walk through the hardware path.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    /// The emulator's speed.
    pub speed: f64,
    /// The run's number at that speed, from 1.
    pub run: usize,
    /// The walk, `distance_m` measured in the emulator's simulation.
    pub walked: Walked,
    /// No fall where the simulation has none, and the gait estimate
    /// within the tolerance of the simulation's.
    pub parity: bool,
    /// [`Walked::actions_behind`] the simulation.
    pub actions_behind: Option<i64>,
}

/// One table's walks.
#[derive(Clone, Debug, Serialize)]
pub struct TableParity {
    /// The table file.
    pub q: PathBuf,
    /// Its walk in simulation.
    pub simulation: Walked,
    /// Its walks through the hardware path.
    pub runs: Vec<Run>,
    /// How many of them keep parity.
    pub runs_at_parity: usize,
}

/// What `biped lab parity` writes.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Actions per walk.
    pub steps: usize,
    /// The emulator's speeds.
    pub speeds: Vec<f64>,
    /// Runs per table and speed.
    pub runs_per_speed: usize,
    /// The tolerance on the gait estimate.
    pub tolerance: f64,
    /// How the emulated robot differs from the model, if it does.
    #[serde(skip_serializing_if = "bioloid::Perturbation::is_nominal")]
    pub perturb: bioloid::Perturbation,
    /// Each table's walks.
    pub tables: Vec<TableParity>,
    /// Runs keeping parity, over every table.
    pub runs_at_parity: usize,
    /// Runs over every table.
    pub runs: usize,
}

/// `biped lab parity`.
pub fn parity(args: &ParityArgs) -> Result<()> {
    if args.runs == 0 {
        bail!("--runs 0: expected at least one run per speed");
    }
    if args.steps == 0 {
        bail!("--steps 0: expected at least one action");
    }
    if !(args.tolerance >= 0.0 && args.tolerance.is_finite()) {
        bail!(
            "--tolerance {}: expected a share of the distance, 0 or more",
            args.tolerance
        );
    }
    if args.bus_timeout_ms == 0 {
        bail!("--bus-timeout-ms 0: expected a positive time");
    }
    if let Some(speed) = args
        .speeds
        .iter()
        .find(|&&s| !(s > 0.0 && s <= emulator::MAX_SPEED))
    {
        bail!(
            "--speeds {speed}: expected a factor in (0, {}]",
            emulator::MAX_SPEED
        );
    }
    let perturb = args.perturb.apply(Default::default())?;
    // Every table read and checked before any walks.
    let tables: Vec<(TrainConfig, QTable)> = args
        .q
        .iter()
        .map(|q| {
            let file = QFile::load_any(q)?;
            let mut config = file.config.clone();
            if config.scenario != Scenario::Walk {
                bail!(
                    "{}: a {} table; parity is measured on walking tables",
                    q.display(),
                    config.scenario
                );
            }
            config.max_steps = args.steps;
            config.validate()?;
            emulated_robot(&config, perturb)
                .validate()
                .map_err(|e| anyhow::anyhow!("--perturb: {e}"))?;
            Ok((config, file.table()))
        })
        .collect::<Result<_>>()?;
    std::fs::create_dir_all(&args.out).with_context(|| args.out.display().to_string())?;
    let total = tables.len() * args.speeds.len() * args.runs;
    let bar = indicatif::ProgressBar::new(total as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("parity {bar:40} {pos}/{len} walks ({eta})")
    {
        bar.set_style(style);
    }
    let mut report = Report {
        steps: args.steps,
        speeds: args.speeds.clone(),
        runs_per_speed: args.runs,
        tolerance: args.tolerance,
        perturb,
        tables: Vec::new(),
        runs_at_parity: 0,
        runs: 0,
    };
    for (q, (config, table)) in args.q.iter().zip(&tables) {
        let simulation = walked(
            &scenario_for(config)?.run(
                &mut table.clone(),
                Policy::Greedy,
                config,
                0,
                0,
                true,
                false,
            )?,
            config,
            None,
        );
        let mut runs = Vec::new();
        for &speed in &args.speeds {
            for run in 1..=args.runs {
                let walked = through_emulator(args, config, table, speed, perturb)
                    .with_context(|| format!("{} at speed {speed}, run {run}", q.display()))?;
                runs.push(Run {
                    speed,
                    run,
                    parity: keeps_parity(&simulation, &walked, args.tolerance),
                    actions_behind: walked.actions_behind(&simulation),
                    walked,
                });
                bar.inc(1);
            }
        }
        report.tables.push(TableParity {
            q: q.clone(),
            runs_at_parity: runs.iter().filter(|r| r.parity).count(),
            simulation,
            runs,
        });
        report.runs_at_parity = report.tables.iter().map(|t| t.runs_at_parity).sum();
        report.runs = report.tables.iter().map(|t| t.runs.len()).sum();
        // Each table's walks are kept as soon as they are done.
        write_text(
            &args.out.join("parity.json"),
            &serde_json::to_string_pretty(&report)?,
        )?;
    }
    bar.finish_and_clear();
    let markdown = report.markdown();
    write_text(&args.out.join("parity.md"), &markdown)?;
    figure(&args.out.join("parity.png"), &report)?;
    print(args.json, &serde_json::to_value(&report)?, || markdown);
    Ok(())
}

/// Whether a walk through the hardware path keeps parity with the
/// simulation's: no fall where the simulation has none, and the gait
/// estimate within `tolerance` of the simulation's.
fn keeps_parity(simulation: &Walked, run: &Walked, tolerance: f64) -> bool {
    let fell_alone = run.fell && !simulation.fell;
    let off = (run.gait_distance_m - simulation.gait_distance_m).abs();
    !fell_alone && off <= tolerance * simulation.gait_distance_m + 1e-9
}

/// The measures of a walk `record` of a table with `config`; its ground
/// truth `distance_m` unless the record's own is the gait's.
fn walked(record: &EpisodeRecord, config: &TrainConfig, distance_m: Option<f64>) -> Walked {
    let walk = record.walk.unwrap_or_default();
    Walked {
        steps: record.steps,
        fell: record.fell,
        gait_distance_m: walk.gait_distance_m(config.gait.step_m),
        distance_m: distance_m.unwrap_or(walk.distance_m),
        zmp: record.zmp.clone(),
        phase_starts: phase_starts(&record.stages),
    }
}

/// The robot an emulator serves for a table with `config`: the table's
/// payload, `perturb`, and servos at their fastest, which the emulated bus
/// then drives at the calibration's speed.
fn emulated_robot(config: &TrainConfig, perturb: bioloid::Perturbation) -> RobotConfig {
    RobotConfig {
        payload_kg: config.robot.payload_kg,
        perturb,
        ..RobotConfig::default()
    }
}

/// The table walked greedily through the hardware path on a fresh
/// emulated robot at `speed`, its servos moving at the simulation's speed.
fn through_emulator(
    args: &ParityArgs,
    config: &TrainConfig,
    table: &QTable,
    speed: f64,
    perturb: bioloid::Perturbation,
) -> Result<Walked> {
    let terrain: Terrain = config.terrain.parse().map_err(anyhow::Error::msg)?;
    let robot = sim::Robot::load(&model_files(), &terrain, emulated_robot(config, perturb))?;
    let rpm = config.robot.moving_speed_rad_s * 60.0 / std::f64::consts::TAU;
    let calibration = RobotCalibration {
        moving_speed: ax12::rpm_to_moving_speed(rpm),
        ..RobotCalibration::default()
    };
    let emulator: EmulatorHandle = emulator::serve(
        robot,
        EmulatorConfig {
            calibration: calibration.clone(),
            speed,
            ..EmulatorConfig::default()
        },
    )?;
    let start_x = emulator.status().torso_position_m[0];
    let mut hardware = HardwareRobot::connect(
        emulator.servo_port(),
        emulator.sensor_port(),
        HardwareConfig {
            calibration,
            control_interval_s: config.robot.control_interval_s,
            time_scale: speed,
            bus: dynamixel::BusConfig {
                timeout: Duration::from_millis(args.bus_timeout_ms),
                ..dynamixel::BusConfig::default()
            },
            ..HardwareConfig::default()
        },
    )?;
    let task = Task::on_robot(config, &mut hardware, config.robot.nominal_weight_n())?;
    let record = task.run_on(
        &mut hardware,
        &mut table.clone(),
        Policy::Greedy,
        config,
        (0, 0),
        true,
    )?;
    drop(hardware);
    let distance = emulator.status().torso_position_m[0] - start_x;
    emulator.stop()?;
    Ok(walked(&record, config, Some(distance)))
}

impl Report {
    /// A row per table: the simulation's walk, each run's, and the count at parity.
    fn markdown(&self) -> String {
        let unlike = match self.perturb.is_nominal() {
            true => String::new(),
            false => format!(
                " The emulated robot is unlike the model: {}.",
                serde_json::to_string(&self.perturb).unwrap_or_default()
            ),
        };
        let mut text = format!(
            "# Parity: {} actions in simulation and through the hardware path on an emulated robot\n\n\
             A run keeps parity when it does not fall where the simulation does not and its gait estimate (two steps a cycle) is within {:.0}% of the simulation's.{unlike} \
             Actions behind: how many actions after the simulation's each run began the last learned phase both began, a speed's runs apart from the next's by a slash; where the simulation ends a cycle near the last action, a run an action behind or ahead ends it after or before.\n\n\
             | table | simulation: gait estimate (ground truth) | {} | actions behind | runs at parity |\n|---|---|{}---|---|\n",
            self.steps,
            100.0 * self.tolerance,
            self.speeds
                .iter()
                .map(|s| format!("speed {s} (m)"))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|".repeat(self.speeds.len()),
        );
        for table in &self.tables {
            let sim = &table.simulation;
            let mut row = format!(
                "| {} | {:.2} ({:.3}){} |",
                table.q.display(),
                sim.gait_distance_m,
                sim.distance_m,
                if sim.fell { ", fell" } else { "" }
            );
            for &speed in &self.speeds {
                let runs: Vec<String> = table
                    .runs
                    .iter()
                    .filter(|r| r.speed == speed)
                    .map(|r| match r.walked.fell {
                        true => format!("fell at {:.2}", r.walked.gait_distance_m),
                        false => format!("{:.2}", r.walked.gait_distance_m),
                    })
                    .collect();
                row += &format!(" {} |", runs.join(", "));
            }
            let behind: Vec<String> = self
                .speeds
                .iter()
                .map(|&speed| {
                    let runs = table.runs.iter().filter(|r| r.speed == speed);
                    let each: Vec<String> = runs
                        .map(|r| r.actions_behind.map_or("-".into(), |n| format!("{n:+}")))
                        .collect();
                    each.join(" ")
                })
                .collect();
            row += &format!(
                " {} | {} of {} |\n",
                behind.join(" / "),
                table.runs_at_parity,
                table.runs.len()
            );
            text += &row;
        }
        text + &format!(
            "\n{} of {} runs at parity.\n",
            self.runs_at_parity, self.runs
        )
    }
}

/// Each table's gait estimates: the simulation's as a bar with the
/// tolerance band around it, each run as a dot (red if it fell), a column
/// per speed.
fn figure(path: &Path, report: &Report) -> Result<()> {
    let most = report
        .tables
        .iter()
        .flat_map(|t| {
            std::iter::once(t.simulation.gait_distance_m)
                .chain(t.runs.iter().map(|r| r.walked.gait_distance_m))
        })
        .fold(0.0f64, f64::max)
        * (1.0 + report.tolerance)
        + 0.02;
    let rows = report.tables.len();
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (900, (140 + 50 * rows) as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} of {} runs at parity ({} actions; band: the simulation's estimate +-{:.0}%)",
                    report.runs_at_parity,
                    report.runs,
                    report.steps,
                    100.0 * report.tolerance
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..most, -0.5..(rows as f64 - 0.5))?;
        chart
            .configure_mesh()
            .x_desc("gait estimate of the distance (m)")
            .y_labels(rows)
            .y_label_formatter(&|y| match crate::plots::category_at(*y) {
                Some(k) if k < rows => format!("table {}", k + 1),
                _ => String::new(),
            })
            .draw()?;
        for (k, table) in report.tables.iter().enumerate() {
            let (y, d) = (k as f64, table.simulation.gait_distance_m);
            chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (d * (1.0 - report.tolerance), y - 0.3),
                    (d * (1.0 + report.tolerance), y + 0.3),
                ],
                RGBColor(160, 200, 240).filled(),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(d, y - 0.35), (d, y + 0.35)],
                BLUE.stroke_width(3),
            )))?;
        }
        // A colour per speed; a fall is a cross.
        for (k, &speed) in report.speeds.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            let mut dots = Vec::new();
            for (row, table) in report.tables.iter().enumerate() {
                for (i, run) in table.runs.iter().enumerate() {
                    if run.speed != speed {
                        continue;
                    }
                    // The runs spread across the row so that equal estimates show apart.
                    let spread = (i as f64 + 0.5) / table.runs.len() as f64 - 0.5;
                    dots.push((
                        (run.walked.gait_distance_m, row as f64 + 0.5 * spread),
                        run.walked.fell,
                    ));
                }
            }
            chart
                .draw_series(dots.into_iter().map(|(at, fell)| -> DynElement<_, _> {
                    match fell {
                        true => Cross::new(at, 6, colour.stroke_width(2)).into_dyn(),
                        false => Circle::new(at, 4, colour.filled()).into_dyn(),
                    }
                }))?
                .label(format!("speed {speed}"))
                .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        root.present()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(fell: bool, gait_distance_m: f64) -> Walked {
        Walked {
            steps: 40,
            fell,
            gait_distance_m,
            distance_m: gait_distance_m,
            zmp: Vec::new(),
            phase_starts: Vec::new(),
        }
    }

    #[test]
    fn a_walks_phases_begin_where_its_stage_changes_and_are_compared_at_the_last_both_began() {
        // Stages of 9 actions: phase 0 for 3, phase 1 for 2, phase 2 for 4.
        assert_eq!(phase_starts(&[0, 0, 0, 1, 1, 2, 2, 2, 2]), vec![4, 6]);
        assert_eq!(phase_starts(&[0, 0]), Vec::<usize>::new());
        let with = |phase_starts: Vec<usize>| Walked {
            phase_starts,
            ..walk(false, 0.24)
        };
        let sim = with(vec![4, 6, 11]);
        assert_eq!(with(vec![5, 8]).actions_behind(&sim), Some(2));
        assert_eq!(with(vec![4, 6, 10, 13]).actions_behind(&sim), Some(-1));
        assert_eq!(with(Vec::new()).actions_behind(&sim), None);
    }

    #[test]
    fn a_run_keeps_parity_only_without_a_fall_of_its_own_and_near_the_simulations_estimate() {
        let sim = walk(false, 0.24);
        assert!(keeps_parity(&sim, &walk(false, 0.24), 0.1));
        assert!(keeps_parity(&sim, &walk(false, 0.264), 0.1));
        // A cycle fewer is a third of three cycles.
        assert!(!keeps_parity(&sim, &walk(false, 0.16), 0.1));
        assert!(!keeps_parity(&sim, &walk(true, 0.24), 0.1));
        // Where the simulation falls too, only the distance counts.
        assert!(keeps_parity(&walk(true, 0.08), &walk(true, 0.08), 0.1));
    }
}
