//! The subcommands of `biped`.

use crate::cli::{model_files, print, SceneArgs};
use crate::plots;
use anyhow::{bail, Context, Result};
use bioloid::{posture, Foot, RobotConfig, Terrain, FOOT_LENGTH_M, FOOT_WIDTH_M, FORCE_SENSORS};
use learner::task::Task;
use serde_json::json;
use sim::Robot;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which MuJoCo library this process runs on, as the `engine*` fields of
/// `biped info` and `biped bench`: the `libmujoco.so` its loader mapped
/// (`/proc/self/maps`), `native` when a `build-info.json` of `cargo xtask
/// engine` lies beside it (with its build flags), `debian` otherwise.
fn engine_fields() -> serde_json::Map<String, serde_json::Value> {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap_or_default();
    let library = maps
        .lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .find(|p| p.contains("libmujoco.so"));
    let built = library.and_then(|l| {
        let info = std::path::Path::new(l).with_file_name("build-info.json");
        let text = std::fs::read_to_string(info).ok()?;
        serde_json::from_str::<serde_json::Value>(&text).ok()
    });
    let mut fields = serde_json::Map::new();
    let (engine, flags) = match &built {
        Some(b) => ("native", b["flags"].clone()),
        None if library.is_some() => ("debian", json!("Debian's build")),
        None => ("unknown", serde_json::Value::Null),
    };
    fields.insert("engine".into(), json!(engine));
    fields.insert("engine_flags".into(), flags);
    fields.insert("engine_library".into(), json!(library));
    fields
}

/// `value` with the engine's fields added.
fn with_engine(mut value: serde_json::Value) -> serde_json::Value {
    if let Some(object) = value.as_object_mut() {
        object.extend(engine_fields());
    }
    value
}

/// `biped info`.
pub fn info(args: &SceneArgs) -> Result<()> {
    let robot = args.robot()?;
    let height = robot_height(&robot);
    let value = with_engine(json!({
        "mujoco_version": mujoco::library_version_string(),
        "terrain": args.terrain,
        "joints": posture::JOINTS,
        "force_sensors": FORCE_SENSORS,
        "mass_kg": robot.mass(),
        "height_m": height,
        "foot_length_m": FOOT_LENGTH_M,
        "foot_width_m": FOOT_WIDTH_M,
        "timestep_s": robot.timestep(),
        "control_interval_s": robot.config().control_interval_s,
    }));
    print(args.json, &value, || {
        format!(
            "MuJoCo {} ({} engine); Bioloid: {} joints, {} force sensors, {:.3} kg, {:.3} m tall, soles {} x {} m; timestep {} s, control interval {} s",
            mujoco::library_version_string(),
            value["engine"].as_str().unwrap_or("unknown"),
            posture::JOINTS.len(),
            FORCE_SENSORS.len(),
            robot.mass(),
            height,
            FOOT_LENGTH_M,
            FOOT_WIDTH_M,
            robot.timestep(),
            robot.config().control_interval_s
        )
    });
    Ok(())
}

/// Height of the standing robot: top of the head above the soles.
fn robot_height(robot: &Robot) -> f64 {
    // The head is a sphere of radius 0.04 m at 0.16 m above the torso origin.
    robot.torso_position()[2] + 0.16 + 0.04 - robot.sole_height()
}

/// Options of `biped stand`.
#[derive(clap::Args)]
pub struct StandArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Simulated seconds to stand.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
}

/// `biped stand`.
pub fn stand(args: &StandArgs) -> Result<()> {
    if !(args.seconds >= 1.0 && args.seconds <= 3600.0) {
        bail!(
            "--seconds {}: expected 1 to 3600 simulated seconds",
            args.seconds
        );
    }
    let mut robot = args.scene.robot()?;
    let steps = (args.seconds / robot.timestep()).round() as usize;
    let last_second = (1.0 / robot.timestep()).round() as usize;
    let (mut force_ratio, mut errors, mut fell) = (Vec::new(), Vec::new(), false);
    for step in 0..steps {
        robot.step_physics()?;
        fell |= robot.fallen();
        if step + last_second >= steps {
            force_ratio.push(robot.forces().iter().sum::<f64>() / robot.weight());
            for foot in Foot::BOTH {
                if let (Some(zmp), Some(cop)) = (robot.zmp(foot), robot.contact_cop(foot)) {
                    errors.push(zmp.distance(&cop) * 1e3);
                }
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (ratio, error_mean) = (mean(&force_ratio), mean(&errors));
    let error_max = errors.iter().copied().fold(0.0, f64::max);
    let value = json!({
        "terrain": args.scene.terrain,
        "seconds": args.seconds,
        "fell": fell,
        "force_sum_over_weight": ratio,
        "zmp_error_mm": {"mean": error_mean, "max": error_max},
    });
    print(args.scene.json, &value, || {
        format!(
            "stood {} s on {}: fell {fell}; force sum / weight {ratio:.4}; sensor ZMP vs contact centre of pressure: mean {error_mean:.3} mm, max {error_max:.3} mm",
            args.seconds, args.scene.terrain
        )
    });
    Ok(())
}

/// Options of `biped calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Also draw the shifts as a PNG like the paper's Figure 6.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// `biped calibrate`.
pub fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let robot = args.scene.robot()?;
    let shifts = sim::calibration::calibrate(&robot)?;
    if let Some(path) = &args.plot {
        plots::action_shifts(path, &shifts)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let rows: Vec<_> = shifts
        .iter()
        .map(|s| {
            json!({
                "index": s.action.index,
                "direction": s.action.direction,
                "level": s.action.level,
                "angles_deg": s.action.angles_deg,
                "zmp_shift_mm": {"forward": s.zmp_shift.forward * 1e3, "right": s.zmp_shift.right * 1e3},
                "direction_error_deg": s.direction_error_deg(),
            })
        })
        .collect();
    let value = json!({"stance": "right", "actions": rows});
    print(args.scene.json, &value, || {
        let mut text = String::from("action  level  forward_mm  right_mm  direction_error_deg\n");
        for s in &shifts {
            text += &format!(
                "{:>6?}  {:>5}  {:>10.1}  {:>8.1}  {:>19.1}\n",
                s.action.direction,
                s.action.level,
                s.zmp_shift.forward * 1e3,
                s.zmp_shift.right * 1e3,
                s.direction_error_deg()
            );
        }
        text
    });
    Ok(())
}

/// Options of `biped bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Physics steps to time in each loop.
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
    /// Time the walk of this walking table, greedily on its own design
    /// (a `biped train` table, or one from `biped centring-table`), instead
    /// of the default gait under a fixed policy.
    #[arg(long)]
    q: Option<PathBuf>,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
    /// Time a robot unlike its model: what a randomized training's episode
    /// steps costs.
    #[command(flatten)]
    perturb: crate::cli::PerturbArgs,
}

/// `biped bench`: the training loop's physics (servo model and sensor reads
/// in the loop) against bare `mj_step` calls, both holding the home posture
/// from the `home` keyframe's state on the plain; then one walking episode
/// ([`bench_walk`]).
pub fn bench(args: &BenchArgs) -> Result<()> {
    if args.steps == 0 {
        bail!("--steps 0: expected at least one step");
    }
    // Write the scene MuJoCo's own tools can load (e.g. mujoco-testspeed),
    // each file whole, so that a bench running beside this one never loads
    // a file half written.
    let dir = std::env::temp_dir().join("biped-bench");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for (name, text) in model_files().iter() {
        learner::qfile::write_atomic(&dir.join(name), text.as_bytes())
            .with_context(|| format!("writing {}", dir.join(name).display()))?;
    }
    let scene = dir.join("plain.xml");
    let files = model_files();
    let config = RobotConfig {
        perturb: args.perturb.apply(Default::default())?,
        ..RobotConfig::default()
    };
    let mut ours = Robot::load(&files, &Terrain::File(scene.clone()), config.clone())?;
    let mut bare = ours.clone();
    let time = |f: &mut dyn FnMut() -> Result<()>| -> Result<f64> {
        let start = Instant::now();
        f()?;
        Ok(start.elapsed().as_secs_f64())
    };
    // Warm up caches, then alternate the two loops to even out machine noise.
    let (mut ours_s, mut bare_s) = (0.0, 0.0);
    let rounds = 4;
    for _ in 0..rounds {
        let n = args.steps / rounds;
        ours_s += time(&mut || {
            for _ in 0..n {
                ours.step_physics()?;
                std::hint::black_box(ours.forces());
            }
            Ok(())
        })?;
        bare_s += time(&mut || {
            for _ in 0..n {
                bare.step_engine_only()?;
            }
            Ok(())
        })?;
    }
    let steps = (args.steps / rounds * rounds) as f64;
    let per_control = ours.steps_per_control() as f64;
    let value = with_engine(json!({
        "scene": scene,
        "steps": steps,
        "physics_steps_per_s": steps / ours_s,
        "control_intervals_per_s": steps / ours_s / per_control,
        "bare_mj_step_steps_per_s": steps / bare_s,
        "ours_over_bare": bare_s / ours_s,
        "timestep_s": ours.timestep(),
        "physics_steps_per_control_interval": per_control,
        "perturb": (!config.perturb.is_nominal()).then_some(config.perturb),
        "walk": match &args.q {
            None => bench_default_walk(&ours)?,
            Some(path) => bench_table_walk(path)?,
        },
    }));
    print(args.json, &value, || {
        serde_json::to_string_pretty(&value).unwrap_or_default()
    });
    Ok(())
}

/// Where a walking action's time goes: one 100-action episode of the
/// default gait on `robot`'s scene under a fixed balance policy (the
/// middle east action on the right foot, the middle west one on the left,
/// which walks it), timed as a whole.
fn bench_default_walk(robot: &Robot) -> Result<serde_json::Value> {
    use bioloid::actions::{self, Direction};
    let walk = learner::walk::Walk::new(robot, bioloid::gait::Gait::default())?;
    let table = actions::table();
    let middle = |direction| {
        table
            .iter()
            .position(|a| a.direction == direction && a.level == 2)
            .context("the action table has level-2 actions")
    };
    let (east, west) = (middle(Direction::E)?, middle(Direction::W)?);
    bench_walk(
        &walk,
        "E2 standing on the right foot, W2 on the left",
        |phase, _| match phase.stance() {
            Some(bioloid::Foot::Right) => east,
            _ => west,
        },
    )
}

/// As [`bench_default_walk`], for a saved walking table on its own design.
fn bench_table_walk(path: &Path) -> Result<serde_json::Value> {
    let file = learner::qfile::QFile::load_any(path)?;
    let Task::Walk(walk) = crate::train::scenario_for(&file.config)? else {
        bail!(
            "{}: a balance table; --q takes a walking table",
            path.display()
        );
    };
    let table = file.table();
    bench_walk(&walk, &format!("{} greedily", path.display()), |_, seen| {
        table.own_choice(seen)
    })
}

/// One 100-action episode of `walk` under `policy` (of the phase and what
/// is seen), timed as a whole: where its simulated time goes.
fn bench_walk(
    walk: &learner::walk::Walk<Robot>,
    policy_name: &str,
    policy: impl Fn(bioloid::gait::Phase, &learner::episode::Observation) -> usize,
) -> Result<serde_json::Value> {
    use learner::episode::Environment;
    let mut episode = walk.episode(false);
    let mut seen = episode.observe();
    let mut actions = 0usize;
    let start = Instant::now();
    while actions < 100 && seen.zmp.is_some() {
        let reached = episode.act(policy(episode.phase(), &seen))?;
        actions += 1;
        seen = if reached.zmp.is_some() {
            episode.advance(&reached)?
        } else {
            reached
        };
    }
    let cpu_s = start.elapsed().as_secs_f64();
    let record = episode.record();
    let (control_s, settle_s) = (record.decision_s, record.rest_s);
    let n = actions.max(1) as f64;
    Ok(json!({
        "policy": policy_name,
        "actions": actions,
        "fell": seen.zmp.is_none(),
        "cycles": record.cycles,
        "distance_m": record.distance_m,
        "actions_per_m": n / record.distance_m,
        "speed_m_per_min": record.distance_m / record.seconds * 60.0,
        "simulated_s": record.seconds,
        "simulated_s_per_action": record.seconds / n,
        "physics_steps_per_action": record.seconds / episode.robot.timestep() / n,
        "share_control_intervals": control_s / record.seconds,
        "share_paradigm_rests": settle_s / record.seconds,
        "share_paradigm_motion": 1.0 - (control_s + settle_s) / record.seconds,
        "cpu_ms_per_action": cpu_s / n * 1e3,
        "actions_per_s": n / cpu_s,
    }))
}
