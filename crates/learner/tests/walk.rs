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
fn a_gait_that_leaves_the_weight_on_the_free_foot_stumbles_without_balance_actions() {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).unwrap();
    let robot = Robot::load(&files, &Terrain::Plain, RobotConfig::default()).unwrap();
    let leaner = Gait {
        lean_rad: 0.1,
        lift_m: 0.01,
        ..Gait::default()
    };
    let walk = Walk::new(&robot, leaner).unwrap();
    let mut open = walk.episode(true);
    assert_eq!(open.phase(), Phase::RightLift);
    let reached = open.act(0).unwrap();
    let free: f64 = open.robot.foot_forces(Foot::Left).iter().sum();
    assert!(free > 1.0, "the free foot carries only {free} N");
    let next = open.advance(&reached).unwrap();
    assert!(next.zmp.is_none(), "the scripted gait went on: {next:?}");
    // East actions carry the weight over: the free foot lifts by itself.
    let mut episode = walk.episode(false);
    let mut reached = episode.observe();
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
}

#[test]
fn the_default_gait_needs_balance_actions_and_walks_with_them() {
    let walk = walk(Terrain::Plain);
    let mut episode = walk.episode(false);
    // On one foot the key posture leaves the ZMP off the centre region,
    // toward the free foot.
    let start = episode.observe();
    let zmp = start.zmp.expect("standing");
    assert!(!start.in_region() && zmp.right < -0.012, "{zmp:?}");
    // A policy that tries every action on a copy and keeps the first that
    // reaches the ideal region without a fall walks the gait.
    let mut now = start;
    for _ in 0..16 {
        let action = (0..actions::ACTION_COUNT)
            .find(|&a| {
                let mut copy = episode.clone();
                let reached = copy.act(a).unwrap();
                reached.in_region() && copy.advance(&reached).unwrap().zmp.is_some()
            })
            .unwrap_or_else(|| {
                panic!(
                    "no action balances phase {:?} from {now:?}",
                    episode.phase()
                )
            });
        let reached = episode.act(action).unwrap();
        now = episode.advance(&reached).unwrap();
        assert!(now.zmp.is_some());
    }
    let record = episode.record();
    assert!(record.cycles >= 3, "{record:?}");
    let step = Gait::default().step_m;
    assert!(
        record.distance_m > 0.8 * 2.0 * step * record.cycles as f64,
        "the robot walked {record:?}"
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
