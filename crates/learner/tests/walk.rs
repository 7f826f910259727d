//! The walking scenario in the real MuJoCo model: what the gait does with
//! and without balance actions.

use learner::episode::Environment;
use learner::walk::{episodes_to_stable, Walk};
use robot::actions::{self, Direction};
use robot::gait::{Gait, Phase};
use robot::{Foot, ModelFiles, Robot, RobotConfig, Terrain};

fn walk(terrain: Terrain) -> Walk {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &terrain, RobotConfig::default()).expect("the scene loads");
    Walk::new(&robot, Gait::default()).expect("the gait reaches phase 2")
}

/// Index of the largest action toward `direction`.
fn largest(direction: Direction) -> usize {
    actions::table()
        .iter()
        .position(|a| a.direction == direction && a.level == 3)
        .unwrap()
}

#[test]
fn without_balance_actions_the_gait_stumbles_at_its_first_step() {
    let walk = walk(Terrain::Plain);
    let mut open = walk.episode(true);
    assert_eq!(open.phase(), Phase::RightLift);
    let reached = open.act(0).unwrap();
    let next = open.advance(&reached).unwrap();
    assert!(
        next.zmp.is_none(),
        "the scripted gait alone went on: {next:?}"
    );
    assert!(open.record().distance_m.abs() < 0.01, "{:?}", open.record());
}

#[test]
fn shifting_the_weight_over_the_stance_foot_lifts_the_free_foot_and_the_gait_goes_on() {
    let walk = walk(Terrain::Plain);
    let mut episode = walk.episode(false);
    // As phase 2 begins the robot still rests partly on its free foot: the
    // stance foot's ZMP lies at its inner edge, outside the centre.
    let start = episode.observe();
    assert!(!start.in_region(), "{start:?}");
    let mut reached = start;
    for _ in 0..4 {
        reached = episode.act(largest(Direction::E)).unwrap();
        if reached.in_region() {
            break;
        }
    }
    assert!(
        reached.in_region(),
        "east actions did not centre the ZMP: {reached:?}"
    );
    let free: f64 = episode.robot.foot_forces(Foot::Left).iter().sum();
    assert!(free < 0.5, "the free foot still carries {free} N");
    let next = episode.advance(&reached).unwrap();
    assert!(next.zmp.is_some(), "the swing fell");
    assert_eq!(episode.phase(), Phase::RightSwing);
    // The free foot swung ahead: the torso has moved forward.
    assert!(
        episode.record().distance_m > 0.005,
        "{:?}",
        episode.record()
    );
}

#[test]
fn westward_actions_tip_the_robot_onto_its_free_foot() {
    let walk = walk(Terrain::Plain);
    let mut episode = walk.episode(false);
    let mut fell = false;
    for _ in 0..6 {
        if episode.act(largest(Direction::W)).unwrap().zmp.is_none() {
            fell = true;
            break;
        }
    }
    assert!(fell, "the robot stood through six west actions");
}

#[test]
fn stability_is_the_first_episode_after_the_last_bad_window() {
    use learner::episode::EpisodeRecord;
    let record = |fell| EpisodeRecord {
        start: 0,
        steps: 1,
        fell,
        total_reward: 0.0,
        steps_to_center: None,
        steps_in_center_after: 0,
        zmp: vec![],
        walk: None,
    };
    // Falls at episodes 0..10 and one at 150: windows of 100 with at most 2 falls.
    let records: Vec<_> = (0..400).map(|e| record(e < 10 || e == 150)).collect();
    assert_eq!(episodes_to_stable(&records, 100, 2), Some(8));
    let unstable: Vec<_> = (0..400).map(|e| record(e % 10 == 0)).collect();
    assert_eq!(episodes_to_stable(&unstable, 100, 2), None);
    let clean: Vec<_> = (0..400).map(|_| record(false)).collect();
    assert_eq!(episodes_to_stable(&clean, 100, 2), Some(0));
}
