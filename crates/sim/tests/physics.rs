//! Physical facts of the simulated robot, checked on the real MuJoCo library.

use bioloid::actions::{self, Direction};
use bioloid::posture::{one_leg_stance, HOME};
use bioloid::{Foot, RobotConfig, Terrain};
use sim::{ModelFiles, Robot};
use std::path::PathBuf;

fn files() -> ModelFiles {
    ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable")
}

fn robot(terrain: Terrain) -> Robot {
    Robot::load(&files(), &terrain, RobotConfig::default()).expect("the scene loads")
}

/// A scratch directory for scene files made by a test; the test removes
/// it once it has passed.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn standing_force_sum_equals_weight_and_sensor_zmp_equals_contact_cop() {
    for terrain in [Terrain::Plain, Terrain::Slope(3.0)] {
        let mut robot = robot(terrain.clone());
        robot.wait(2.0).unwrap();
        assert!(!robot.fallen(), "{terrain}: fell while standing");
        let sum: f64 = robot.forces().iter().sum();
        let ratio = sum / robot.weight();
        assert!(
            (0.99..=1.01).contains(&ratio),
            "{terrain}: force sum / weight = {ratio}"
        );
        for foot in Foot::BOTH {
            let zmp = robot.zmp(foot).expect("both feet carry weight");
            let cop = robot.contact_cop(foot).expect("both feet touch");
            let error_mm = zmp.distance(&cop) * 1e3;
            assert!(
                error_mm < 1.0,
                "{terrain} {foot:?}: eq. (2) is {error_mm} mm from the contact centre of pressure"
            );
        }
    }
}

#[test]
fn the_plain_scene_keyframe_is_the_state_reset_builds() {
    let robot = robot(Terrain::Plain);
    let key = robot.model().id(mujoco::ObjKind::Key, "home").unwrap();
    let (qpos, _) = robot.state();
    for (i, (ours, theirs)) in qpos.iter().zip(robot.model().key_qpos(key)).enumerate() {
        assert!(
            (ours - theirs).abs() < 2e-4,
            "qpos[{i}]: reset {ours}, keyframe {theirs}"
        );
    }
}

#[test]
fn the_seesaw_tilts_toward_the_side_the_robot_stands_on() {
    let before = {
        let mut robot = robot(Terrain::Seesaw);
        robot.wait(1.5).unwrap();
        robot.seesaw_tilt_deg().unwrap()
    };
    // The same scene with the start moved past the pivot: a user scene file.
    let dir = scratch("seesaw");
    let with_start_at = |x: &str| {
        let files = files();
        let scene = files.get("seesaw.xml").unwrap();
        let start = "<site name=\"start\" pos=\"-0.1 0 0.02\"";
        assert!(scene.contains(start), "seesaw.xml no longer has {start}");
        scene.replace(start, &format!("<site name=\"start\" pos=\"{x} 0 0.02\""))
    };
    std::fs::write(dir.join("past-pivot.xml"), with_start_at("0.25")).unwrap();
    let mut past_pivot = robot(Terrain::File(dir.join("past-pivot.xml")));
    past_pivot.wait(1.5).unwrap();
    let after = past_pivot.seesaw_tilt_deg().unwrap();
    assert!(
        before.abs() > 2.0 && after.abs() > 2.0,
        "tilts {before} and {after} degrees"
    );
    assert!(
        before * after < 0.0,
        "the board tilted the same way ({before}, {after}) with the robot on either side"
    );
    assert!(!past_pivot.fallen());
    // The finish line lies between the pivot and the board's far end.
    assert!(!past_pivot.past_finish());
    std::fs::write(dir.join("at-the-end.xml"), with_start_at("0.8")).unwrap();
    assert!(robot(Terrain::File(dir.join("at-the-end.xml"))).past_finish());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_action_moves_the_zmp_its_way_and_levels_grow() {
    let shifts = sim::calibration::calibrate(&robot(Terrain::Plain)).unwrap();
    for s in &shifts {
        assert!(
            s.direction_error_deg() < 30.0,
            "{:?}{} moved the ZMP {:?}, {} degrees off",
            s.action.direction,
            s.action.level,
            s.zmp_shift,
            s.direction_error_deg()
        );
    }
    for direction in Direction::ALL {
        let d: Vec<f64> = shifts
            .iter()
            .filter(|s| s.action.direction == direction)
            .map(|s| s.distance())
            .collect();
        assert!(
            d[0] < d[1] && d[1] < d[2],
            "{direction:?}: distances {d:?} do not grow with the level"
        );
    }
}

#[test]
fn the_same_actions_from_the_same_state_give_bit_identical_states() {
    let mut start = robot(Terrain::Plain);
    start
        .reset_to(&one_leg_stance(Foot::Right), Some(Foot::Right))
        .unwrap();
    let run = |mut robot: Robot| {
        let table = actions::table();
        let mut posture = one_leg_stance(Foot::Right);
        for index in [3, 11, 0, 6, 20, 9] {
            posture = actions::apply(&posture, &table[index].angles_deg);
            robot.set_goal(&posture);
            robot.step_control().unwrap();
        }
        (robot.state(), robot.forces())
    };
    let here = run(start.clone());
    let copy = start.clone();
    let there = std::thread::spawn(move || run(copy)).join().unwrap();
    assert_eq!(here, there);
    assert_ne!(here.0, start.state(), "the actions moved nothing");
}

#[test]
fn one_leg_stance_holds_without_actions() {
    let mut robot = robot(Terrain::Plain);
    robot
        .reset_to(&one_leg_stance(Foot::Right), Some(Foot::Right))
        .unwrap();
    robot.wait(3.0).unwrap();
    assert!(!robot.fallen());
    assert_eq!(robot.support(0.05), vec![Foot::Right]);
    let zmp = robot.zmp(Foot::Right).unwrap();
    assert!(
        zmp.forward.abs() < 0.02 && zmp.right.abs() < 0.012,
        "ZMP {zmp:?} not central"
    );
    assert_ne!(robot.goal(), &HOME);
}

#[test]
fn bad_scenes_are_refused_with_the_name_of_what_is_wrong() {
    let dir = scratch("bad");
    std::fs::write(dir.join("broken.xml"), "<mujoco><worldbody><geom type=").unwrap();
    let error = Robot::load(
        &files(),
        &Terrain::File(dir.join("broken.xml")),
        RobotConfig::default(),
    )
    .err()
    .expect("a malformed scene is refused")
    .to_string();
    assert!(error.contains("broken.xml"), "{error}");

    let renamed = files()
        .get("bioloid.xml")
        .unwrap()
        .replace("name=\"r_knee\"", "name=\"r_knee_joint\"");
    std::fs::write(dir.join("bioloid.xml"), renamed).unwrap();
    std::fs::write(dir.join("scene.xml"), files().get("plain.xml").unwrap()).unwrap();
    let error = Robot::load(
        &files(),
        &Terrain::File(dir.join("scene.xml")),
        RobotConfig::default(),
    )
    .err()
    .expect("a robot without r_knee is refused")
    .to_string();
    assert!(error.contains("r_knee"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();

    let heavy = RobotConfig {
        payload_kg: -0.2,
        ..RobotConfig::default()
    };
    let error = Robot::load(&files(), &Terrain::Plain, heavy)
        .err()
        .unwrap()
        .to_string();
    assert!(error.contains("payload_kg"), "{error}");
}

#[test]
fn the_payload_adds_its_mass() {
    let plain = robot(Terrain::Plain).mass();
    let config = RobotConfig {
        payload_kg: 0.2,
        ..RobotConfig::default()
    };
    let mut carrying = Robot::load(&files(), &Terrain::Plain, config.clone()).unwrap();
    assert!((carrying.mass() - plain - 0.2).abs() < 1e-5);
    // The real robot's controller takes its weight from the model's mass.
    assert!((plain - bioloid::MASS_KG).abs() < 5e-4, "{plain} kg");
    let nominal = config.nominal_weight_n();
    assert!((carrying.weight() - nominal).abs() < 0.01, "{nominal} N");
    carrying.wait(1.0).unwrap();
    let ratio = carrying.forces().iter().sum::<f64>() / carrying.weight();
    assert!((0.99..=1.01).contains(&ratio), "force sum / weight {ratio}");
}

#[test]
fn a_tilted_ground_loads_the_feet_as_a_slope_of_that_angle_does() {
    let settled = |terrain: Terrain, tilt_deg: f64| {
        let mut robot = robot(terrain);
        robot.set_ground_tilt_deg(tilt_deg);
        robot.reset().unwrap();
        robot.wait(2.0).unwrap();
        assert!(!robot.fallen(), "fell standing at {tilt_deg} degrees");
        Foot::BOTH.map(|foot| robot.zmp(foot).expect("both feet carry weight"))
    };
    let level = settled(Terrain::Plain, 0.0);
    for degrees in [3.0, -3.0] {
        let tilted = settled(Terrain::Plain, degrees);
        let slope = settled(Terrain::Slope(degrees), 0.0);
        for k in 0..2 {
            let (shift, error) = (
                (tilted[k].forward - level[k].forward) * 1e3,
                tilted[k].distance(&slope[k]) * 1e3,
            );
            // Uphill the weight moves back on the soles, downhill forward.
            assert!(
                shift * -degrees.signum() > 5.0,
                "{degrees} degrees moved foot {k}'s ZMP {shift} mm forward"
            );
            assert!(
                error < 0.01,
                "{degrees} degrees: {error} mm from the slope's ZMP"
            );
        }
    }
}

#[test]
fn turning_both_hips_toward_the_left_turns_the_standing_torso_right() {
    use bioloid::{posture::Side, Backend};
    let mut robot = robot(Terrain::Plain);
    robot.wait(1.0).unwrap();
    let heading = |robot: &Robot| robot.ground_truth().unwrap().torso_heading_deg;
    assert!(
        heading(&robot).abs() < 0.5,
        "standing at {} degrees",
        heading(&robot)
    );
    // Both toes 0.2 rad (11.5 degrees) to the left of the pelvis: with the
    // feet held by friction the pelvis turns right, by at most that much
    // (the feet, light, give a little of it back: about 7.7 degrees).
    let mut turned = HOME;
    for foot in Foot::BOTH {
        turned[Side::of(foot).hip_yaw] = 0.2;
    }
    robot.set_goal(&turned);
    robot.wait(1.0).unwrap();
    assert!(!robot.fallen());
    let turn = heading(&robot);
    assert!(
        (-11.5..=-5.75).contains(&turn),
        "the torso turned {turn} degrees, not 5.75 to 11.5 to the right"
    );
}
