//! A robot unlike its model (`[robot.perturb]`): each perturbation changes
//! the simulated robot measurably, and only the way it says.

use bioloid::posture::HOME;
use bioloid::{Perturbation, RobotConfig, Terrain};
use sim::{ModelFiles, Robot};

fn files() -> ModelFiles {
    ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable")
}

fn robot_with(terrain: Terrain, perturb: Perturbation) -> Robot {
    let config = RobotConfig {
        perturb,
        ..RobotConfig::default()
    };
    Robot::load(&files(), &terrain, config).expect("the scene loads")
}

fn robot(perturb: Perturbation) -> Robot {
    robot_with(Terrain::Plain, perturb)
}

#[test]
fn scaled_and_drawn_masses_sum_as_said_and_the_controller_keeps_the_models() {
    let plain = robot(Perturbation::default());
    let heavier = robot(Perturbation {
        mass_scale: 1.1,
        ..Perturbation::default()
    });
    assert!((heavier.mass() / plain.mass() - 1.1).abs() < 1e-12);
    assert!((heavier.believed_weight() - plain.weight()).abs() < 1e-9);
    let mut standing = heavier.clone();
    standing.wait(1.0).unwrap();
    let ratio = standing.forces().iter().sum::<f64>() / standing.weight();
    assert!(
        (0.99..=1.01).contains(&ratio),
        "the feet carry {ratio} of the true weight"
    );

    let drawn = |seed| {
        robot(Perturbation {
            link_mass_jitter: 0.1,
            seed,
            ..Perturbation::default()
        })
        .mass()
    };
    let (a, b) = (drawn(1), drawn(2));
    for mass in [a, b] {
        let change = mass / plain.mass() - 1.0;
        assert!(change.abs() > 1e-4 && change.abs() < 0.1, "{change}");
    }
    assert_ne!(a, b, "two seeds draw two robots");
    assert_eq!(a, drawn(1), "a seed draws one robot");
}

#[test]
fn less_friction_lets_the_robot_slide_down_a_slope() {
    let slid = |friction_scale| {
        let mut robot = robot_with(
            Terrain::Slope(10.0),
            Perturbation {
                friction_scale,
                ..Perturbation::default()
            },
        );
        let start = robot.torso_position();
        robot.wait(1.0).unwrap();
        (robot.torso_position() - start).norm()
    };
    let (held, sliding) = (slid(1.0), slid(0.1));
    // tan 10 degrees is 0.18: friction 1 holds, 0.1 does not.
    assert!(held < 0.005, "friction 1: moved {held} m");
    assert!(sliding > 0.05, "friction 0.1: moved {sliding} m");
}

#[test]
fn sensor_offset_gain_and_noise_change_the_readings_not_the_physics() {
    let settled = |perturb| {
        let mut robot = robot(perturb);
        robot.wait(1.0).unwrap();
        (robot.forces(), robot.raw_forces())
    };
    let (nominal, physics) = settled(Perturbation::default());
    let (offset, offset_physics) = settled(Perturbation {
        fsr_offset_n: 0.5,
        ..Perturbation::default()
    });
    assert_eq!(physics, offset_physics, "the physics is the same");
    for (o, n) in offset.iter().zip(nominal) {
        assert!((o - n - 0.5).abs() < 1e-9, "{o} against {n} + 0.5");
    }
    let (gained, _) = settled(Perturbation {
        fsr_gain_jitter: 0.2,
        seed: 4,
        ..Perturbation::default()
    });
    let ratios: Vec<f64> = gained.iter().zip(nominal).map(|(g, n)| g / n).collect();
    assert!(ratios.iter().all(|r| (0.8..=1.2).contains(r)), "{ratios:?}");
    assert!(ratios.iter().any(|r| (r - 1.0).abs() > 0.01), "{ratios:?}");
    let noisy = |seed| {
        settled(Perturbation {
            fsr_noise_n: 0.5,
            seed,
            ..Perturbation::default()
        })
        .0
    };
    let (a, b) = (noisy(1), noisy(2));
    assert_ne!(a, nominal);
    assert_ne!(a, b);
    assert_eq!(a, noisy(1));
}

#[test]
fn a_sensor_latency_delays_the_readings_by_whole_physics_steps() {
    let readings = |perturb| {
        let mut robot = robot(perturb);
        let mut lifted = HOME;
        lifted[0] += 0.3;
        lifted[1] -= 0.3;
        robot.set_goal(&lifted);
        (0..60)
            .map(|_| {
                robot.step_physics().unwrap();
                robot.forces()
            })
            .collect::<Vec<_>>()
    };
    let nominal = readings(Perturbation::default());
    // 16 ms: two steps of 8 ms.
    let late = readings(Perturbation {
        sensor_latency_ms: 16.0,
        ..Perturbation::default()
    });
    assert_ne!(late, nominal, "the arms' swing changes the readings");
    assert_eq!(&late[2..], &nominal[..nominal.len() - 2]);
}

#[test]
fn servo_play_leaves_a_joint_behind_its_goal_by_half_the_play() {
    let reached = |servo_backlash_deg| {
        let mut robot = robot(Perturbation {
            servo_backlash_deg,
            ..Perturbation::default()
        });
        let mut goal = HOME;
        goal[0] += 0.3;
        robot.move_to(&goal, 1.0).unwrap();
        robot.joint_angles()[0]
    };
    let lag = (reached(0.0) - reached(2.0)).to_degrees();
    assert!((lag - 1.0).abs() < 0.2, "{lag} degrees behind");
}

#[test]
fn a_perturbation_out_of_its_range_is_refused_by_name() {
    for (field, perturb) in [
        (
            "friction_scale",
            Perturbation {
                friction_scale: 0.0,
                ..Perturbation::default()
            },
        ),
        (
            "mass_scale",
            Perturbation {
                mass_scale: -1.0,
                ..Perturbation::default()
            },
        ),
    ] {
        let config = RobotConfig {
            perturb,
            ..RobotConfig::default()
        };
        let error = Robot::load(&files(), &Terrain::Plain, config)
            .err()
            .expect("refused")
            .to_string();
        assert!(error.contains(field), "{error}");
    }
    let mut perturb = Perturbation::default();
    let error = perturb.set("mass", 1.0).unwrap_err().to_string();
    assert!(
        error.contains("mass_scale") && error.contains("`mass`"),
        "{error}"
    );
}

#[test]
fn a_weight_scale_and_a_back_load_load_the_feet_as_the_masses_would() {
    let settled = |config: RobotConfig| {
        let mut robot = Robot::load(&files(), &Terrain::Plain, config).unwrap();
        robot.wait(1.5).unwrap();
        assert!(!robot.fallen());
        let zmp = robot.zmp(bioloid::Foot::Right).unwrap();
        (robot.forces().iter().sum::<f64>(), zmp.forward)
    };
    let (nominal, nominal_zmp) = settled(RobotConfig::default());
    let (heavier, _) = settled(RobotConfig {
        perturb: Perturbation {
            weight_scale: 1.1,
            ..Perturbation::default()
        },
        ..RobotConfig::default()
    });
    assert!(
        (heavier / nominal - 1.1).abs() < 0.01,
        "{heavier} N against {nominal} N"
    );
    let (loaded, loaded_zmp) = settled(RobotConfig {
        perturb: Perturbation {
            back_load_kg: 0.2,
            ..Perturbation::default()
        },
        ..RobotConfig::default()
    });
    let (carrying, carrying_zmp) = settled(RobotConfig {
        payload_kg: 0.2,
        ..RobotConfig::default()
    });
    assert!(
        (loaded - carrying).abs() < 0.01 * carrying,
        "{loaded} N against {carrying} N"
    );
    assert!((loaded - nominal - 0.2 * 9.81).abs() < 0.05, "{loaded} N");
    // The load on the back moves the ZMP back, as the payload does.
    assert!(
        nominal_zmp - loaded_zmp > 1e-3,
        "{nominal_zmp} m to {loaded_zmp} m"
    );
    assert!(
        (loaded_zmp - carrying_zmp).abs() < 5e-4,
        "{loaded_zmp} m against {carrying_zmp} m"
    );
}

#[test]
fn a_live_friction_change_is_the_robot_loaded_with_that_friction() {
    let after_a_second = |mut robot: Robot| {
        robot.wait(1.0).unwrap();
        robot.torso_position()
    };
    let slippery = Perturbation {
        friction_scale: 0.1,
        ..Perturbation::default()
    };
    let loaded = after_a_second(robot_with(Terrain::Slope(10.0), slippery));
    let mut changed = robot_with(Terrain::Slope(10.0), Perturbation::default());
    let start = changed.torso_position();
    changed.set_live_perturbation(&slippery).unwrap();
    assert_eq!(after_a_second(changed.clone()), loaded);
    assert!((loaded - start).norm() > 0.05, "it slides");
    // And back: the model as loaded holds it.
    changed
        .set_live_perturbation(&Perturbation::default())
        .unwrap();
    let held = after_a_second(changed);
    assert!((held - start).norm() < 0.005, "{held} from {start}");
}

#[test]
fn a_live_mass_change_is_the_robot_loaded_with_those_masses() {
    let heavier = Perturbation {
        mass_scale: 1.1,
        link_mass_jitter: 0.1,
        seed: 3,
        ..Perturbation::default()
    };
    let settled = |mut robot: Robot| {
        robot.wait(1.0).unwrap();
        (robot.mass(), robot.believed_weight(), robot.forces())
    };
    let nominal = robot(Perturbation::default());
    let loaded = settled(robot(heavier));
    let mut changed = nominal.clone();
    changed.set_live_perturbation(&heavier).unwrap();
    changed.reset().unwrap();
    assert_eq!(settled(changed.clone()), loaded);
    assert!(loaded.0 > 1.05 * nominal.mass(), "{} kg", loaded.0);
    assert!(
        (loaded.1 - nominal.weight()).abs() < 1e-9,
        "the controller keeps the model's weight"
    );
    changed
        .set_live_perturbation(&Perturbation::default())
        .unwrap();
    assert_eq!(changed.mass(), nominal.mass());
}
