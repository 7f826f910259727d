//! The hardware path's channel in simulation (`[robot.channel]`): goals at
//! the bus's period, force frames at the sensor board's rate, and what
//! that, the median filter and a latency do to a reading.

use bioloid::{Backend, Channel, Foot, Perturbation, RobotConfig, Terrain};
use sim::{ModelFiles, Robot};

fn robot(channel: Channel, sensor_latency_ms: f64) -> Robot {
    let config = RobotConfig {
        channel,
        perturb: Perturbation {
            sensor_latency_ms,
            ..Perturbation::default()
        },
        ..RobotConfig::default()
    };
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    Robot::load(&files, &Terrain::Plain, config).expect("the scene loads")
}

#[test]
fn a_motion_step_is_the_buss_period() {
    let mut direct = robot(Channel::default(), 0.0);
    let mut bus = robot(Channel::HARDWARE, 0.0);
    assert_eq!(direct.motion_step_s(), direct.timestep());
    assert!((bus.motion_step_s() - 0.024).abs() < 1e-12);
    // 0.3 s decisions: 12.5 bus periods, rounded.
    assert_eq!(bus.motion_steps_per_control(), 13);
    let (t0, t1) = (direct.time(), bus.time());
    direct.step_motion().unwrap();
    bus.step_motion().unwrap();
    assert!((direct.time() - t0 - 0.008).abs() < 1e-12);
    assert!((bus.time() - t1 - 0.024).abs() < 1e-12);
}

/// When the filtered ZMP of the right foot first passes half of a step
/// change of load (the ground tilted 3 degrees at once), less when the
/// physics' own ZMP first passes it (s).
fn delay_s(channel: Channel, latency_ms: f64) -> f64 {
    let mut robot = robot(channel, latency_ms);
    robot.wait(1.0).unwrap();
    let before = robot.zmp(Foot::Right).unwrap().forward;
    let raw_zmp = |robot: &Robot| {
        let f = robot.raw_forces();
        bioloid::zmp_from_forces([f[0], f[1], f[2], f[3]], bioloid::MIN_FOOT_FORCE_N)
            .unwrap()
            .forward
    };
    let mut settled = robot.clone();
    settled.set_ground_tilt_deg(3.0);
    settled.wait(1.0).unwrap();
    let half = (before + settled.zmp(Foot::Right).unwrap().forward) / 2.0;
    let passed = |value: f64| (value - half).signum() != (before - half).signum();
    robot.set_ground_tilt_deg(3.0);
    let start = robot.time();
    let (mut raw_at, mut read_at) = (None, None);
    while read_at.is_none() && robot.time() - start < 1.0 {
        robot.step_physics().unwrap();
        if raw_at.is_none() && passed(raw_zmp(&robot)) {
            raw_at = Some(robot.time());
        }
        if read_at.is_none() && passed(robot.zmp(Foot::Right).unwrap().forward) {
            read_at = Some(robot.time());
        }
    }
    read_at.expect("the reading follows") - raw_at.expect("the load changes")
}

#[test]
fn a_step_of_load_reaches_the_reading_after_the_filter_and_the_latency() {
    let direct = delay_s(Channel::default(), 0.0);
    let frames = delay_s(Channel::HARDWARE, 0.0);
    let late = delay_s(Channel::HARDWARE, 20.0);
    // The median of 8 passes half once about 4 new samples are in: 8 ms
    // apart directly, 10 ms as frames (measured 24 and 32 ms); the latency
    // is two frames, seen at the physics steps (measured 16 ms).
    assert!((0.016..=0.048).contains(&direct), "direct: {direct} s");
    assert!((0.024..=0.060).contains(&frames), "frames: {frames} s");
    assert!(frames > direct, "frames {frames} s, direct {direct} s");
    let added = late - frames;
    assert!(
        (added - 0.020).abs() <= 0.0081,
        "latency 20 ms added {added} s"
    );
}

#[test]
fn a_channel_set_live_is_the_one_loaded() {
    let mut switched = robot(Channel::default(), 20.0);
    switched.set_live_channel(&Channel::HARDWARE).unwrap();
    let mut loaded = robot(Channel::HARDWARE, 20.0);
    assert_eq!(switched.motion_step_s(), loaded.motion_step_s());
    assert_eq!(switched.sample_period_s(), loaded.sample_period_s());
    // The weight carried onto the right foot, so that the load moves.
    let lean = bioloid::posture::weight_over(Foot::Right);
    for robot in [&mut switched, &mut loaded] {
        robot.set_goal(&lean);
    }
    for _ in 0..30 {
        switched.step_motion().unwrap();
        loaded.step_motion().unwrap();
        assert_eq!(switched.forces(), loaded.forces(), "at {} s", loaded.time());
    }
    let bad = Channel {
        motion_step_s: 0.5,
        ..Channel::HARDWARE
    };
    let error = switched.set_live_channel(&bad).unwrap_err().to_string();
    assert!(error.contains("channel.motion_step_s"), "{error}");
}

#[test]
fn a_motion_step_spreads_the_servos_move_over_the_buss_period() {
    let mut spread = robot(Channel::HARDWARE, 0.0);
    let mut goal = *spread.goal();
    // 0.06 rad in a 24 ms step: 2.5 rad/s, well under the servos' 6.2,
    // at which a dash gets there in 10 ms.
    goal[0] += 0.06;
    spread.set_goal(&goal);
    let mut dash = spread.clone();
    spread.step_motion().unwrap();
    for _ in 0..spread.physics_steps_per_motion() {
        dash.step_physics().unwrap();
    }
    assert!(spread.servos_arrived() && dash.servos_arrived());
    let left = |robot: &Robot| (goal[0] - robot.joint_angles()[0]).abs();
    let (spread_left, dash_left) = (left(&spread), left(&dash));
    // The spread servo is still moving as the step ends, its lead carrying
    // the joint on (measured 0.029 rad left); the dash stopped at 10 ms
    // (0.042 rad left).
    assert!(
        spread_left < dash_left - 0.005,
        "{spread_left} rad left, after a dash {dash_left}"
    );
}
