//! The hardware path against the emulator on pseudo-terminals: the servo
//! protocol over a real tty, the robot holding and reading back postures,
//! every safety stop turning the torque off, and the ZMP through the sensor
//! link against the simulation's own.

use std::time::{Duration, Instant};

use bioloid::posture::{self, Posture};
use bioloid::Backend;
use bioloid::{Foot, RobotConfig, Terrain};
use dynamixel::{ax12, Bus, BusConfig, Fault, RobotCalibration, ServoError, StatusErrors};
use emulator::{serve, EmulatorConfig, EmulatorHandle, SensorMode};
use hardware::{FallCheck, HardwareConfig, HardwareError, HardwareRobot, SafetyConfig};
use sim::{ModelFiles, Robot};

fn sim() -> Robot {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    Robot::load(&files, &Terrain::Plain, RobotConfig::default()).expect("the plain scene loads")
}

fn emulator() -> EmulatorHandle {
    serve(sim(), EmulatorConfig::default()).expect("the emulator starts")
}

fn config() -> HardwareConfig {
    HardwareConfig {
        safety: SafetyConfig {
            handle_signals: false,
            ..SafetyConfig::default()
        },
        ..HardwareConfig::default()
    }
}

fn connect(emu: &EmulatorHandle, config: HardwareConfig) -> HardwareRobot {
    HardwareRobot::connect(emu.servo_port(), emu.sensor_port(), config)
        .expect("the robot connects to the emulator")
}

/// Waits until `done` holds, at most `limit`.
fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    done()
}

/// Whether every servo's torque is `on` within 0.5 s (the emulator takes
/// the bytes of an unanswered broadcast in its own time).
fn all_torque(emu: &EmulatorHandle, on: bool) -> bool {
    wait_for(Duration::from_millis(500), || {
        emu.status().torque_enabled.iter().all(|&t| t == on)
    })
}

#[test]
fn protocol_over_a_pseudo_terminal() -> Result<(), ServoError> {
    let emu = emulator();
    let port = dynamixel::open_serial(emu.servo_port(), dynamixel::DEFAULT_BAUD)?;
    let mut bus = Bus::new(port, BusConfig::default());
    for id in 1..=18 {
        bus.ping(id)?;
        assert_eq!(bus.read_u16(id, ax12::MODEL_NUMBER)?, 12);
    }
    assert!(matches!(
        bus.ping(19),
        Err(ServoError::NoAnswer {
            id: 19,
            attempts: 3
        })
    ));
    // A corrupted instruction packet gets the checksum bit back.
    let mut packet = dynamixel::InstructionPacket::ping(4)?.to_bytes();
    if let Some(last) = packet.last_mut() {
        *last ^= 0xFF;
    }
    std::io::Write::write_all(bus.port_mut(), &packet)?;
    let mut answer = [0u8; 6];
    let mut got = 0;
    let start = Instant::now();
    while got < answer.len() && start.elapsed() < Duration::from_secs(1) {
        got += std::io::Read::read(bus.port_mut(), &mut answer[got..]).unwrap_or(0);
    }
    assert_eq!(
        &answer[..5],
        &[0xFF, 0xFF, 4, 2, StatusErrors::CHECKSUM.bits()]
    );
    // Status return level 0: a WRITE gets no answer, so the bus must not wait for one.
    bus.config_mut().status_return_level = 0;
    bus.write_u8(7, ax12::STATUS_RETURN_LEVEL, 0)?;
    bus.write_u16(7, ax12::GOAL_POSITION, 600)?;
    assert!(wait_for(Duration::from_millis(500), || emu
        .with_servos(|s| s.goal_position(7))
        == Some(600)));
    assert!(matches!(
        bus.read_u8(7, ax12::ID),
        Err(ServoError::NoAnswer { id: 7, .. })
    ));
    // An error bit comes back typed.
    bus.config_mut().status_return_level = 2;
    emu.set_fault(9, Fault::ErrorBits(StatusErrors::OVERHEATING));
    assert!(matches!(
        bus.ping(9),
        Err(ServoError::Status { id: 9, errors }) if errors == StatusErrors::OVERHEATING
    ));
    Ok(())
}

#[test]
fn posture_written_is_read_back() -> Result<(), HardwareError> {
    let emu = emulator();
    let mut cfg = config();
    cfg.calibration.joints[4].min_deg = -20.0; // r_elbow
    let calibration = cfg.calibration.clone();
    let mut hw = connect(&emu, cfg);
    assert!(all_torque(&emu, true), "torque is on after connecting");
    let mut target = posture::HOME;
    target[0] = 0.4; // right shoulder pitch
    target[5] = -0.6; // left elbow
    target[4] = -1.0; // beyond the calibrated limit: clamped to -20 degrees
    hw.set_goal(&target);
    assert_eq!(hw.goal()[4], (-20f64).to_radians());
    for _ in 0..5 {
        hw.step_control()?;
    }
    let expected = calibration
        .goal_ticks(hw.goal())
        .map_err(|e| HardwareError::Config(e.to_string()))?;
    let goals: Vec<(u8, u16)> = emu.with_servos(|s| {
        expected
            .iter()
            .map(|&(id, _)| (id, s.goal_position(id).unwrap_or(0)))
            .collect()
    });
    assert_eq!(goals, expected);
    let ticks = hw.with_bus(|bus| bus.read_u16(1, ax12::GOAL_POSITION));
    assert_eq!(ticks.ok(), Some(expected[0].1));
    let speed = emu.with_servos(|s| (s.moving_speed(3), s.torque_limit(3)));
    assert_eq!(speed, (Some(200), Some(1023)));
    // The present positions read back are the simulated joints' (within
    // two ticks: quantisation, and the arm still settling).
    let (read, simulated) = (hw.joint_angles(), emu.status().joint_angles);
    for (joint, (r, s)) in read.iter().zip(simulated).enumerate() {
        assert!(
            (r - s).abs() < 0.011,
            "joint {joint}: read {r}, simulated {s}"
        );
    }
    // The arm got near where it was sent (a position servo sags under the
    // arm's weight).
    assert!(
        (read[0] - 0.4).abs() < 0.15 && (read[5] + 0.6).abs() < 0.05,
        "{read:?}"
    );
    drop(hw);
    assert!(
        all_torque(&emu, false),
        "dropping the robot turns the torque off"
    );
    Ok(())
}

#[test]
fn servo_error_bit_turns_torque_off() {
    let emu = emulator();
    let mut hw = connect(&emu, config());
    assert!(hw.step_control().is_ok());
    emu.set_fault(13, Fault::ErrorBits(StatusErrors::OVERLOAD));
    let error = hw
        .step_control()
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        error.contains("servo 13") && error.contains("overload") && error.contains("r_knee"),
        "{error}"
    );
    assert!(error.contains(emu.servo_port()), "{error}");
    assert!(all_torque(&emu, false), "torque is off on every servo");
    assert!(hw.fault().is_some_and(|f| f.contains("servo 13")));
    // It stays stopped.
    assert!(matches!(hw.step_control(), Err(HardwareError::Halted(_))));
}

#[test]
fn silent_sensor_link_turns_torque_off() {
    let emu = emulator();
    let mut hw = connect(&emu, config());
    assert!(hw.step_control().is_ok());
    emu.set_sensor_mode(SensorMode::Silent);
    let start = Instant::now();
    let result = loop {
        match hw.step_control() {
            Ok(()) if start.elapsed() < Duration::from_secs(3) => {}
            other => break other,
        }
    };
    // Half a second of silence, found within one frame period or so.
    assert!(
        start.elapsed() < Duration::from_millis(900),
        "{:?}",
        start.elapsed()
    );
    match result {
        Err(HardwareError::SensorSilent { port, silent, .. }) => {
            assert_eq!(port, emu.sensor_port());
            assert!(silent > Duration::from_millis(500));
        }
        other => panic!("expected a silent sensor link, got {other:?}"),
    }
    assert!(all_torque(&emu, false));
}

#[test]
fn unloaded_feet_are_a_fall_and_rearm_restores_torque() -> Result<(), HardwareError> {
    let emu = emulator();
    let mut hw = connect(&emu, config());
    hw.step_control()?;
    assert!(!hw.fallen());
    emu.set_sensor_mode(SensorMode::Fixed([0.0; 8]));
    // The fall is an observation: the interval ends normally, torque off.
    let mut steps = 0;
    while !hw.fallen() && steps < 10 {
        hw.step_control()?;
        steps += 1;
    }
    assert!(hw.fallen(), "the fall check fired");
    assert!(all_torque(&emu, false));
    assert!(matches!(hw.step_control(), Err(HardwareError::Fallen(_))));
    // Stood up again, the robot is rearmed.
    emu.set_sensor_mode(SensorMode::Simulated);
    hw.rearm()?;
    assert!(all_torque(&emu, true));
    hw.step_control()?;
    assert!(!hw.fallen() && hw.fault().is_none());
    Ok(())
}

#[test]
fn custom_fall_check_and_stop_handle() -> Result<(), HardwareError> {
    let emu = emulator();
    let mut cfg = config();
    // Fallen when the left foot carries more than the right: never at home.
    cfg.safety.fall = FallCheck::Custom(std::sync::Arc::new(|f: &[f64; 8]| {
        f[4..].iter().sum::<f64>() > f[..4].iter().sum::<f64>() + 10.0
    }));
    let mut hw = connect(&emu, cfg);
    hw.step_control()?;
    assert!(!hw.fallen());
    emu.set_sensor_mode(SensorMode::Fixed([0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0]));
    assert!(wait_for(Duration::from_secs(1), || hw.fallen()));
    assert!(all_torque(&emu, false));
    emu.set_sensor_mode(SensorMode::Simulated);
    hw.rearm()?;
    // The controller's own torque off stops the robot until rearmed.
    hw.torque_off()?;
    assert!(all_torque(&emu, false));
    assert!(matches!(hw.step_control(), Err(HardwareError::Halted(_))));
    hw.rearm()?;
    assert!(all_torque(&emu, true));
    hw.step_control()?;
    // What Ctrl-C does, from another thread.
    let stop = hw.stop_handle();
    std::thread::spawn(move || stop.stop("a test"));
    assert!(wait_for(Duration::from_secs(1), || all_torque(&emu, false)));
    assert!(matches!(hw.step_control(), Err(HardwareError::Interrupted(m)) if m == "a test"));
    assert!(hw.rearm().is_err(), "an interrupted robot stays stopped");
    Ok(())
}

#[test]
fn connection_errors_name_the_port_and_servo() {
    let error = |r: Result<HardwareRobot, HardwareError>| {
        r.err().map(|e| e.to_string()).unwrap_or_default()
    };
    let e = error(HardwareRobot::connect(
        "/dev/does-not-exist",
        "/dev/null",
        config(),
    ));
    assert!(
        e.contains("/dev/does-not-exist") && e.contains("servo bus"),
        "{e}"
    );
    let emu = emulator();
    let mut cfg = config();
    cfg.calibration.joints[6].id = 40;
    let e = error(HardwareRobot::connect(
        emu.servo_port(),
        emu.sensor_port(),
        cfg,
    ));
    assert!(
        e.contains("servo 40") && e.contains("r_hip_yaw") && e.contains("no answer"),
        "{e}"
    );
    assert!(e.contains(emu.servo_port()), "{e}");
    emu.set_sensor_mode(SensorMode::Silent);
    let e = error(HardwareRobot::connect(
        emu.servo_port(),
        emu.sensor_port(),
        config(),
    ));
    assert!(
        e.contains(emu.sensor_port()) && e.contains("no valid frame"),
        "{e}"
    );
    assert!(all_torque(&emu, false), "no torque without sensors");
}

fn hold<B: Backend>(backend: &mut B, posture: &Posture, intervals: usize) -> Result<(), B::Error> {
    backend.set_goal(posture);
    for _ in 0..intervals {
        backend.step_control()?;
    }
    Ok(())
}

#[test]
fn held_posture_zmp_matches_the_simulation() -> Result<(), Box<dyn std::error::Error>> {
    // The emulated servos move at the simulation's speed.
    let calibration = RobotCalibration {
        moving_speed: ax12::rpm_to_moving_speed(59.0),
        ..RobotCalibration::default()
    };
    let emu = serve(
        sim(),
        EmulatorConfig {
            calibration: calibration.clone(),
            ..EmulatorConfig::default()
        },
    )
    .map_err(|e| HardwareError::Config(e.to_string()))?;
    let mut hw = connect(
        &emu,
        HardwareConfig {
            calibration,
            ..config()
        },
    );
    let mut sim = sim();
    let lean = posture::weight_over(Foot::Right);
    hold(&mut hw, &posture::HOME, 2)?;
    hold(&mut hw, &lean, 8)?;
    hold(&mut sim, &posture::HOME, 2)?;
    hold(&mut sim, &lean, 8)?;
    let status = emu.status();
    let (hw_zmp, emu_zmp, sim_zmp) = (hw.zmp(Foot::Right), status.zmp_right, sim.zmp(Foot::Right));
    let (Some(h), Some(e), Some(s)) = (hw_zmp, emu_zmp, sim_zmp) else {
        panic!("the right foot carries weight: {hw_zmp:?} {emu_zmp:?} {sim_zmp:?}");
    };
    // Through the link (counts of 0.02 N, median of 8 frames) against the
    // emulator's own simulation, and against a simulation run alone.
    assert!(h.distance(&e) < 0.5e-3, "hardware {h:?} vs emulator {e:?}");
    assert!(
        h.distance(&s) < 3.0e-3,
        "hardware {h:?} vs simulation {s:?}"
    );
    let total: f64 = hw.forces().iter().sum();
    assert!(
        (total - sim.weight()).abs() < 0.05 * sim.weight(),
        "{total} N"
    );
    assert!(!hw.fallen() && !status.fallen);
    Ok(())
}

#[test]
fn simulated_robot_is_a_backend() -> Result<(), sim::RobotError> {
    let mut sim = sim();
    Backend::set_goal(&mut sim, &posture::weight_over(Foot::Left));
    for _ in 0..5 {
        Backend::step_control(&mut sim)?;
        for foot in Foot::BOTH {
            // The trait's eq. (2) threshold is the simulation's.
            let by_trait = bioloid::foot_zmp(&Backend::forces(&sim), foot);
            assert_eq!(by_trait, sim.zmp(foot));
        }
    }
    assert_eq!(
        Backend::control_interval_s(&sim),
        RobotConfig::default().control_interval_s
    );
    assert!(Backend::fault(&sim).is_none() && !Backend::fallen(&sim));
    Ok(())
}

#[test]
fn hardware_robot_moves_between_threads() {
    fn send<T: Send>() {}
    send::<HardwareRobot>();
    send::<EmulatorHandle>();
}
