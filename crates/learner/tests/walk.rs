//! The walking scenario in the real MuJoCo model: what the gait does with
//! and without balance actions.

use bioloid::actions::{self, Direction};
use bioloid::gait::{Gait, Phase};
use bioloid::{Backend, Foot, RobotConfig, Terrain};
use learner::config::Grain;
use learner::episode::{run_episode, Environment, Policy};
use learner::train::{greedy_stable_from, walked, GreedyCheck};
use learner::walk::PhaseEnd;
use learner::walk::{episodes_to_stable, Walk, WalkRecord};
use learner::{episode_rng, QTable, Reward, Stream};
use sim::{ModelFiles, Robot};

fn walk(terrain: Terrain) -> Walk<Robot> {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &terrain, RobotConfig::default()).expect("the scene loads");
    Walk::new(&robot, Gait::default()).expect("the gait reaches phase 2")
}

/// Index of the action toward `direction` at `level` (1 to 3).
fn action(direction: Direction, level: usize) -> usize {
    actions::table()
        .iter()
        .position(|a| a.direction == direction && a.level == level)
        .unwrap()
}

/// Index of the largest action toward `direction`.
fn largest(direction: Direction) -> usize {
    action(direction, 3)
}

/// How [`learn_after_e2`] learns: `episodes` episodes of at most
/// `max_steps` actions, on one table.
struct AfterE2 {
    chain_stages: bool,
    handoff_decisions: usize,
    fall_risk: bool,
    max_steps: usize,
    episodes: usize,
}

impl Default for AfterE2 {
    fn default() -> AfterE2 {
        AfterE2 {
            chain_stages: false,
            handoff_decisions: 0,
            fall_risk: false,
            max_steps: 1,
            episodes: 1,
        }
    }
}

/// Episodes of eq. (1) at alpha 1 without exploration from the walk's
/// start, on a table where E2 is the greedy first action (it brings phase
/// 2's ZMP into the centre region, see above; the start's other actions
/// are valued -20) and `phase_3` has set each phase-3 state's row, with a
/// fall-risk table as `how` says. Returns the last record, the phase the
/// walk is in and what E2's entry learned.
fn learn_after_e2(
    walk: &Walk<Robot>,
    how: AfterE2,
    phase_3: impl Fn(&mut QTable, usize),
) -> (learner::episode::EpisodeRecord, Phase, f64) {
    let east = action(Direction::E, 2);
    let start = walk.episode(false).observe().state;
    let states = walk.encoder().state_count();
    let mut table = QTable::zeros(states, actions::ACTION_COUNT);
    table.values.row_mut(start).fill(-20.0);
    table.values[[start, east]] = 1.0;
    let first = learner::walk::learned_index(Phase::RightSwing).unwrap() * 100;
    for state in first..first + 100 {
        phase_3(&mut table, state);
    }
    if how.fall_risk {
        table.fall_risk = Some(ndarray::Array2::zeros(table.values.dim()));
    }
    let policy = Policy::Learn {
        epsilon: 0.0,
        step: learner::StepSize::Constant { alpha: 1.0 },
        gamma: 0.9,
        chain_stages: how.chain_stages,
        risk: 0.0,
        lambda: 0.0,
        handoff_decisions: how.handoff_decisions,
    };
    let reward = Reward::Continuous { psi: 0.35 };
    let mut last = None;
    for k in 0..how.episodes {
        let mut episode = walk.episode(false);
        let mut rng = episode_rng(0, k, Stream::Actions);
        let record = run_episode(
            &mut episode,
            &mut table,
            policy,
            &reward,
            how.max_steps,
            &mut rng,
            false,
        )
        .unwrap();
        last = Some((record, episode.phase()));
    }
    let (record, phase) = last.expect("at least one episode");
    (record, phase, table.values[[start, east]])
}

#[test]
fn the_scripted_gait_falls_in_its_first_step_and_east_actions_unload_the_free_foot() {
    let walk = walk(Terrain::Plain);
    let mut open = walk.episode(true);
    assert_eq!(open.phase(), Phase::RightLift);
    // On the key posture alone the free foot is barely off the floor and
    // the ZMP at the stance sole's inner edge.
    let zmp = open.observe().zmp.expect("standing on the right foot");
    assert!(zmp.right < -0.025, "{zmp:?}");
    // Swinging on, the robot tips toward the free foot and falls.
    let mut fell = false;
    for _ in 0..8 {
        let reached = open.act(0).unwrap();
        if reached.zmp.is_none() || open.advance(&reached).unwrap().zmp.is_none() {
            fell = true;
            break;
        }
    }
    let record = open.record();
    assert!(
        fell && record.cycles == 0,
        "the scripted gait walked: {record:?}"
    );
    assert!(
        open.robot.torso_uprightness() < 0.95,
        "the robot is still upright: {}",
        open.robot.torso_uprightness()
    );
    // East actions carry the weight over: the free foot is unloaded.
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
    let heading = |episode: &learner::walk::WalkEpisode<'_, Robot>| {
        episode.robot.ground_truth().unwrap().torso_heading_deg
    };
    let start_heading = heading(&episode);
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
    // The turn the walk counted is the torso's, start to end: over these
    // first cycles under a degree (0.02).
    let turned = heading(&episode) - start_heading;
    assert!(
        (record.heading_change_deg - turned).abs() < 1e-9 && turned.abs() < 1.0,
        "counted {} degrees, the torso turned {turned}",
        record.heading_change_deg
    );
}

#[test]
fn with_the_zmps_motion_in_the_state_each_label_splits_by_where_the_zmp_went() {
    use learner::ZmpMotion;
    let dead_band_m = 0.002;
    let walk = walk(Terrain::Plain).with_zmp_motion(dead_band_m * 1000.0);
    let encoder = walk.encoder();
    assert_eq!(encoder.state_count(), 4 * 3 * 100 + 1);
    let class = |state: usize| state / 100 % ZmpMotion::COUNT;
    let mut episode = walk.episode(false);
    let mut seen = episode.observe();
    // Entering a phase, the ZMP has not moved since any decision of it.
    assert_eq!(class(seen.state), ZmpMotion::Still as usize);
    let mut moved = Vec::new();
    for direction in [Direction::N, Direction::S, Direction::S, Direction::N] {
        let before = seen.zmp.expect("standing");
        // The smallest action toward `direction`.
        seen = episode.act(direction as usize).unwrap();
        let after = seen.zmp.expect("standing");
        // The class is the one the two readings the controller saw give.
        let expected = ZmpMotion::between(&before, &after, dead_band_m);
        assert_eq!(
            class(seen.state),
            expected as usize,
            "{before:?} to {after:?}"
        );
        assert_eq!(seen.state % 100, walk.encoder().encode(0, &after) % 100);
        moved.push(expected);
    }
    // Single actions move the ZMP by more than the dead band.
    assert!(moved.contains(&ZmpMotion::TowardToe), "{moved:?}");
    assert!(moved.contains(&ZmpMotion::TowardHeel), "{moved:?}");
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
fn the_retry_reflex_returns_a_phase_that_overruns_to_its_key_posture() {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot =
        Robot::load(&files, &Terrain::Plain, RobotConfig::default()).expect("the scene loads");
    let key = *Gait::default()
        .key_postures(Phase::RightLift, true)
        .last()
        .expect("phase 2 has key postures");
    let smallest_west = actions::table()
        .iter()
        .position(|a| a.direction == Direction::W && a.level == 1)
        .unwrap();
    let after_two_west = |retry_after| {
        let walk = Walk::new(&robot, Gait::default())
            .expect("the gait reaches phase 2")
            .with_retry_after(retry_after);
        let mut episode = walk.episode(false);
        for _ in 0..2 {
            let seen = episode.act(smallest_west).unwrap();
            assert!(seen.zmp.is_some() && !seen.in_region(), "{seen:?}");
        }
        assert_eq!(episode.phase(), Phase::RightLift);
        let off_key = episode
            .robot
            .goal()
            .iter()
            .zip(&key)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        (off_key, episode.record().retries)
    };
    let (off_key, retries) = after_two_west(0);
    assert!(off_key > 0.05 && retries == 0, "{off_key} rad, {retries}");
    let (off_key, retries) = after_two_west(2);
    assert!(off_key < 1e-9 && retries == 1, "{off_key} rad, {retries}");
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
        stages: Vec::new(),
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

#[test]
fn greedy_stability_needs_every_later_check_to_walk_on_through_its_cycles() {
    use learner::episode::EpisodeRecord;
    let check = |episodes, steps, fell, cycles, distance_m| GreedyCheck {
        episodes,
        record: EpisodeRecord {
            start: 0,
            steps,
            fell,
            total_reward: 0.0,
            steps_to_center: None,
            steps_in_center_after: 0,
            zmp: vec![],
            stages: Vec::new(),
            walk: Some(WalkRecord {
                cycles,
                distance_m,
                ..WalkRecord::default()
            }),
        },
    };
    let step_m = 0.035;
    let walking = check(0, 100, false, 25, 1.8);
    // One cycle and 0.05 m in 100 actions, 2000 a metre: standing in a phase.
    let standing_still = check(0, 100, false, 1, 0.05);
    // Every cycle gone through, the feet stepping in place: 0.18 m in 20
    // cycles is what two seeds learned.
    let in_place = check(0, 100, false, 20, 0.18);
    let falling = check(0, 40, true, 10, 0.7);
    assert!(walked(&walking, 100, step_m));
    assert!(!walked(&in_place, 100, step_m));
    let at = |c: &GreedyCheck, episodes| GreedyCheck {
        episodes,
        ..c.clone()
    };
    let checks = [
        at(&falling, 50),
        at(&walking, 100),
        at(&standing_still, 150),
        at(&walking, 200),
        at(&walking, 250),
    ];
    assert_eq!(greedy_stable_from(&checks, 100, step_m), Some(200));
    assert_eq!(greedy_stable_from(&checks[..3], 100, step_m), None);
    assert_eq!(greedy_stable_from(&checks[1..2], 100, step_m), Some(100));
    assert_eq!(greedy_stable_from(&[], 100, step_m), None);
}

#[test]
fn reaching_a_phase_region_bootstraps_from_the_next_phase_only_when_chained() {
    let walk = walk(Terrain::Plain);
    let learned_after = |chain_stages: bool| {
        // Phase 3's states look bad.
        let (record, phase, learned) = learn_after_e2(
            &walk,
            AfterE2 {
                chain_stages,
                ..AfterE2::default()
            },
            |table, state| table.values.row_mut(state).fill(-50.0),
        );
        assert_eq!((record.steps, record.fell), (1, false));
        assert_eq!(phase, Phase::RightSwing);
        learned
    };
    // In the region the reward is 0; chained, eq. (1) adds gamma times the
    // best value of the phase-3 state reached.
    assert_eq!(learned_after(false), 0.0);
    assert_eq!(learned_after(true), 0.9 * -50.0);
}

/// The fixed policy "E2 on the right foot, W2 on the left" as a table:
/// it walks the plain, and the seesaw with the hips leading by 1 cm.
fn east_west(walk: &Walk<Robot>) -> QTable {
    let mut table = QTable::zeros(walk.encoder().state_count(), actions::ACTION_COUNT);
    let level_2 = |d: Direction| {
        actions::table()
            .iter()
            .position(|a| a.direction == d && a.level == 2)
            .unwrap()
    };
    for phase in learner::walk::LEARNED_PHASES {
        let toward_stance = match phase.stance() {
            Some(Foot::Right) => level_2(Direction::E),
            _ => level_2(Direction::W),
        };
        let first_state = learner::walk::learned_index(phase).unwrap() * 100;
        for state in first_state..first_state + 100 {
            table.values[[state, toward_stance]] = 1.0;
        }
    }
    table
}

#[test]
fn a_walk_ends_without_a_fall_at_the_scenes_finish_line() {
    // "East on the right foot, west on the left" walks the plain; returns
    // the record of 16 actions at most and where the torso ended (x).
    let walk_on = |terrain: Terrain| {
        let walk = walk(terrain);
        let mut table = east_west(&walk);
        let mut episode = walk.episode(false);
        let mut rng = episode_rng(0, 0, Stream::Actions);
        let reward = Reward::Continuous { psi: 0.35 };
        let record = run_episode(
            &mut episode,
            &mut table,
            Policy::Greedy,
            &reward,
            16,
            &mut rng,
            false,
        )
        .unwrap();
        (record, episode.robot.torso_position()[0])
    };
    let finish_x = 0.1;
    let dir = std::env::temp_dir().join(format!("biped-test-finish-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).unwrap();
    let scene = files.get("plain.xml").unwrap().replace(
        "</worldbody>",
        &format!("<site name=\"finish\" pos=\"{finish_x} 0 0\"/></worldbody>"),
    );
    std::fs::write(dir.join("finish.xml"), scene).unwrap();

    let (no_line, no_line_x) = walk_on(Terrain::Plain);
    assert!(
        !no_line.fell
            && no_line.steps == 16
            && no_line_x > finish_x
            && !no_line.walk.unwrap().finished,
        "{no_line:?}"
    );
    let (line, line_x) = walk_on(Terrain::File(dir.join("finish.xml")));
    assert!(
        !line.fell && line.walk.unwrap().finished && line.steps < 16 && line_x > finish_x,
        "ended at x = {line_x}: {line:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_seesaw_swings_only_once_a_walk_carries_the_robot_past_its_pivot() {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &Terrain::Seesaw, RobotConfig::default()).unwrap();
    let gait = Gait {
        shift_m: 0.01,
        ..Gait::default()
    };
    let walk = Walk::new(&robot, gait).expect("the gait reaches phase 2");
    let table = east_west(&walk);
    let mut episode = walk.episode(false);
    let mut now = episode.observe();
    let mut records: Vec<WalkRecord> = Vec::new();
    while !episode.finished() && records.len() < 100 {
        let reached = episode.act(table.greedy(now.state)).unwrap();
        now = episode.advance(&reached).unwrap();
        assert!(now.zmp.is_some(), "fell: {:?}", episode.record());
        records.push(episode.record());
    }
    // Standing before the pivot, the robot holds the board on its stop:
    // tilted 2.5 degrees, not swinging.
    let first = records[0];
    assert!(
        first.max_board_tilt_deg > 2.0 && first.board_swing_deg < 0.5 && !first.crossed_pivot,
        "{first:?}"
    );
    let crossing = records
        .iter()
        .position(|r| r.crossed_pivot)
        .expect("the walk crosses the pivot");
    assert!(
        records[crossing - 1].board_swing_deg < 1.0,
        "the board swung before the robot reached the pivot: {:?}",
        records[crossing - 1]
    );
    // Past it, the board tips onto its other stop.
    let last = records.last().unwrap();
    assert!(
        last.finished && last.board_swing_deg > 4.5,
        "after {} actions: {last:?}",
        records.len()
    );
}

#[test]
fn the_probe_finds_the_single_actions_that_topple_a_walk() {
    use learner::probe::{fatal_fraction, single_actions};
    let walk = walk(Terrain::Plain);
    let table = east_west(&walk);
    let trials = single_actions(walk.episode(false), &table, 4, 8).unwrap();
    // Four decisions of a walk that does not fall, all 24 actions at each.
    assert_eq!(trials.len(), 4 * actions::ACTION_COUNT);
    assert!(trials.iter().filter(|t| t.greedy).all(|t| !t.fell));
    for t in &trials {
        assert_eq!(t.level, actions::table()[t.action].level);
    }
    // Today's gait takes one coarse decision a phase: many single actions
    // in place of the policy's are fatal, though not all.
    let fatal = fatal_fraction(&trials).unwrap();
    assert!(fatal > 0.1 && fatal < 1.0, "{fatal}");
}

#[test]
fn leaning_onto_the_free_foot_reads_off_the_stance_sole_and_holds_the_phase() {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &Terrain::Plain, RobotConfig::default()).expect("loads");
    let walk = Walk::place(
        &robot,
        Gait::default(),
        Grain::default(),
        PhaseEnd::Unloaded,
    )
    .expect("the gait reaches phase 2");
    let mut episode = walk.episode(false);
    let smallest_west = actions::table()
        .iter()
        .position(|a| a.direction == Direction::W && a.level == 1)
        .unwrap();
    let reached = episode.act(smallest_west).unwrap();
    let free: f64 = episode.robot.foot_forces(Foot::Left).iter().sum();
    let weight = episode.robot.weight();
    assert!(
        free > learner::FREE_FOOT_LOAD_FRACTION * weight,
        "the free foot carries only {free} N of {weight} N"
    );
    assert!(reached.free_foot_loaded && !reached.in_region());
    // The ZMP lies between the feet, past the stance sole's inner edge, by
    // about the free foot's share of the weight times the feet's spacing.
    let zmp = reached.zmp.expect("standing, on both feet");
    let share = free / (free + episode.robot.foot_forces(Foot::Right).iter().sum::<f64>());
    assert!(zmp.right < -bioloid::FOOT_WIDTH_M / 2.0, "{zmp:?}");
    assert!(
        zmp.right < -share * 2.0 * bioloid::gait::HIP_HALF_SPACING_M + 0.03,
        "{zmp:?} with {share} of the weight on the free foot"
    );
    // The phase goes on.
    let held = episode.advance(&reached).unwrap();
    assert_eq!(episode.phase(), Phase::RightLift);
    assert!(held.zmp.is_some());
    // By default the same lean reads on the stance sole alone.
    let default = Walk::new(&robot, Gait::default()).expect("the gait reaches phase 2");
    let own = default.episode(false).act(smallest_west).unwrap();
    let zmp = own.zmp.expect("standing");
    assert!(
        !own.free_foot_loaded && zmp.right >= -bioloid::FOOT_WIDTH_M / 2.0,
        "{zmp:?}"
    );
}

/// The default walking design (`crates/learner/designs/walk.toml`),
/// changed by `change`.
fn design(change: impl FnOnce(&mut learner::config::TrainConfig)) -> learner::task::Task<Robot> {
    use learner::config::{Learner, RewardKind, Scenario, TrainConfig};
    let mut config =
        TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Default);
    change(&mut config);
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &Terrain::Plain, config.robot.clone()).expect("loads");
    learner::task::Task::new(&config, &robot).expect("the gait reaches phase 2")
}

/// The fine design of the first walks at the paper's grain: the default
/// design with a fuller lean, short rests (0.15 s after every motion),
/// motions at 2.5 rad/s and a decision every 0.15 s, from the feet
/// together as it was measured.
fn fine(config: &mut learner::config::TrainConfig) {
    config.gait.staggered_start = false;
    config.robot.control_interval_s = 0.15;
    config.gait.speed_rad_s = 2.5;
    config.gait.transfer_speed_rad_s = 2.5;
    config.gait.lean_rad = 0.15;
    config.gait.settle_s = 0.15;
    config.gait.transfer_settle_s = 0.15;
}

#[test]
fn on_the_fine_design_few_single_actions_topple_the_centring_table_unless_the_actions_are_coarse() {
    use learner::centring::centring_table;
    use learner::probe::{fatal_fraction, single_actions};
    // Each of the 24 actions in place of the table's at each of the first
    // 12 decisions (a gait cycle), then 20 of the table's.
    let fatal = |level_scale: Option<[f64; 3]>| -> f64 {
        let task = design(|config| {
            fine(config);
            if let Some(scale) = level_scale {
                config.grain.level_scale = scale;
            }
        });
        let learner::task::Task::Walk(walk) = &task else {
            unreachable!("a walking design")
        };
        let table = centring_table(&task);
        let trials = single_actions(walk.episode(false), &table, 12, 20).unwrap();
        assert_eq!(
            trials.len(),
            12 * actions::ACTION_COUNT,
            "the table walks on"
        );
        fatal_fraction(&trials).expect("actions other than the table's")
    };
    // The bar for a learned table: at most 2% fatal.
    let fine = fatal(None);
    assert!(fine <= 0.02, "{:.1}% fatal", fine * 100.0);
    let coarse = fatal(Some(bioloid::actions::LEVEL_SCALE));
    assert!(coarse > 0.05, "{:.1}% fatal", coarse * 100.0);
}

#[test]
fn after_rests_in_full_later_lifts_leave_the_zmp_inside_the_sole_unless_the_lean_is_short() {
    use learner::centring::centring_table;
    // How far across the stance sole the ZMP reads as each lift after the
    // first one hands over to its learned phase, over the centring
    // table's first 40 decisions.
    let lift_starts = |task: &learner::task::Task<Robot>| -> Vec<f64> {
        let learner::task::Task::Walk(walk) = task else {
            unreachable!("a walking design")
        };
        let table = centring_table(task);
        let mut episode = walk.episode(false);
        let mut now = episode.observe();
        let mut starts = Vec::new();
        for _ in 0..40 {
            let reached = episode.act(table.greedy(now.state)).unwrap();
            assert!(reached.zmp.is_some(), "the centring table walks on");
            let next = episode.advance(&reached).unwrap();
            let zmp = next.zmp.expect("the centring table walks on");
            if next.stage != now.stage && !episode.phase().swung() {
                starts.push(zmp.right.abs());
            }
            now = next;
        }
        starts
    };
    let edge = bioloid::FOOT_WIDTH_M / 2.0;
    // The lean's geometry, after rests in full: the default's rests end
    // once the ZMP is still, and hand the right foot's later lifts over
    // while it still moves, 29 mm out (docs/MEASUREMENTS.md, "The gait's
    // cost").
    let task = design(|config| config.rest_when_still_mm = 0.0);
    let settled = lift_starts(&task);
    assert!(settled.len() >= 2, "{settled:?}");
    assert!(settled.iter().all(|&r| r < edge - 0.003), "{settled:?}");
    // With a lean of 0.12 rad the robot tips onto the sole's inner edge,
    // where the ZMP reads the same however far it tips.
    let short = lift_starts(&design(|config| {
        config.rest_when_still_mm = 0.0;
        config.gait.lean_rad = 0.12;
    }));
    assert!(short.iter().any(|&r| r > edge - 0.0005), "{short:?}");
    // Balance is still needed: the scripted gait alone falls.
    let learner::task::Task::Walk(walk) = &task else {
        unreachable!("a walking design")
    };
    let mut episode = walk.episode(true);
    let mut table = QTable::zeros(walk.encoder().state_count(), actions::ACTION_COUNT);
    let mut rng = episode_rng(0, 0, Stream::Actions);
    let record = run_episode(
        &mut episode,
        &mut table,
        Policy::Greedy,
        &Reward::Discrete,
        100,
        &mut rng,
        false,
    )
    .unwrap();
    assert!(record.fell, "{record:?}");
}

#[test]
fn with_the_first_step_a_stage_of_its_own_only_the_first_cycles_lift_is_in_it() {
    use learner::centring::centring_table;
    // Only a walk that starts with the feet together has a first step.
    let task = design(|config| {
        config.first_step_stage = true;
        config.gait.staggered_start = false;
    });
    let learner::task::Task::Walk(walk) = &task else {
        unreachable!("a walking task")
    };
    assert_eq!(walk.encoder().state_count(), 5 * 100 + 1);
    assert_eq!(task.ideal_regions().len(), 5);
    // The stage of every phase-2 decision of the centring table's walk,
    // in order of the lifts.
    let table = centring_table(&task);
    let mut episode = walk.episode(false);
    let mut now = episode.observe();
    let mut lifts: Vec<Vec<usize>> = Vec::new();
    let mut last_phase = None;
    for _ in 0..80 {
        if episode.phase() == Phase::RightLift {
            if last_phase != Some(Phase::RightLift) {
                lifts.push(Vec::new());
            }
            lifts.last_mut().unwrap().push(now.stage);
            assert_eq!(now.state / 100, now.stage, "a state of its stage");
        }
        last_phase = Some(episode.phase());
        let reached = episode.act(table.greedy(now.state)).unwrap();
        assert!(reached.zmp.is_some(), "the centring table walks on");
        now = episode.advance(&reached).unwrap();
    }
    assert!(lifts.len() >= 2, "{lifts:?}");
    assert!(lifts[0].iter().all(|&stage| stage == 4), "{lifts:?}");
    assert!(
        lifts[1..].iter().flatten().all(|&stage| stage == 0),
        "{lifts:?}"
    );
}

#[test]
fn a_shield_that_always_acts_walks_as_the_centring_table_and_one_that_never_does_as_the_table() {
    use learner::centring::centring_table;
    let task = design(|_| {});
    let learner::task::Task::Walk(walk) = &task else {
        unreachable!("a walking task")
    };
    // 16 actions at epsilon 0.05 from one seed, ZMPs recorded.
    let walk_with = |table: &mut QTable| {
        let mut rng = episode_rng(3, 0, Stream::Actions);
        let policy = Policy::Explore { epsilon: 0.05 };
        let mut episode = walk.episode(false);
        run_episode(
            &mut episode,
            table,
            policy,
            &Reward::Discrete,
            16,
            &mut rng,
            true,
        )
        .unwrap()
    };
    let centring = walk_with(&mut centring_table(&task));
    assert_eq!(centring.steps, 16, "the centring table walks on");
    // A recorded walk keeps each action's stage: it goes on through phases.
    assert_eq!(centring.stages.len(), 16);
    let changes = centring.stages.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(changes >= 2, "{:?}", centring.stages);
    // A fresh table, the shield acting in every state (no state is
    // updated u32::MAX times): the centring table's walk, ZMP for ZMP.
    let mut shielded = QTable::filled(walk.encoder().state_count(), actions::ACTION_COUNT, -2.0);
    shielded.shield_visits = u32::MAX;
    assert_eq!(walk_with(&mut shielded), centring);
    // One update in each state is enough for a threshold of 1: then the
    // table's own best (every entry -2, so the first action) walks.
    shielded.shield_visits = 1;
    shielded.visits.fill(1);
    let unshielded = walk_with(&mut shielded);
    assert_ne!(unshielded.zmp, centring.zmp);
    let mut plain = QTable::filled(walk.encoder().state_count(), actions::ACTION_COUNT, -2.0);
    assert_eq!(walk_with(&mut plain), unshielded);
}

#[test]
fn a_fall_soon_after_a_phases_start_is_the_handoffs_too_only_when_asked() {
    let walk = walk(Terrain::Plain);
    // What the action ending phase 2 learns when phase 3 then repeats
    // `toppling` until the robot falls, `handoff_decisions` as given.
    let learned_after = |toppling: usize, handoff_decisions: usize| {
        let (record, _, learned) = learn_after_e2(
            &walk,
            AfterE2 {
                handoff_decisions,
                max_steps: 5,
                ..AfterE2::default()
            },
            |table, state| table.values[[state, toppling]] = 1.0,
        );
        (record.steps, record.fell, learned)
    };
    // N3 fells the robot on phase 3's first decision, N1 on its second.
    // Reaching the region earns 0 and looks on to nothing of phase 3; a
    // fall within `handoff_decisions` of it is the handoff's as well.
    let (n1, n3) = (action(Direction::N, 1), action(Direction::N, 3));
    let fall = learner::FALL_REWARD;
    assert_eq!(learned_after(n3, 0), (2, true, 0.0));
    assert_eq!(learned_after(n3, 1), (2, true, fall));
    assert_eq!(learned_after(n1, 1), (3, true, 0.0));
    assert_eq!(learned_after(n1, 2), (3, true, fall));
}

#[test]
fn a_phases_end_learns_the_next_phases_fall_only_with_a_fall_risk_table() {
    let walk = walk(Terrain::Plain);
    // Phase 3 repeats N3, which fells the robot on its first decision,
    // every other action valued below a fall, so that N3 stays greedy.
    let n3 = action(Direction::N, 3);
    let learned_after = |episodes: usize, fall_risk: bool| {
        let how = AfterE2 {
            fall_risk,
            max_steps: 5,
            episodes,
            ..AfterE2::default()
        };
        let (record, _, learned) = learn_after_e2(&walk, how, |table, state| {
            table.values.row_mut(state).fill(-20.0);
            table.values[[state, n3]] = 1.0;
        });
        (record.steps, record.fell, learned)
    };
    // The first episode's fall teaches its state's risk, 1; the second
    // episode's E2 looks on to it: 0.9 x -10.
    assert_eq!(learned_after(1, true), (2, true, 0.0));
    let (steps, fell, learned) = learned_after(2, true);
    assert_eq!((steps, fell), (2, true));
    assert!((learned + 9.0).abs() < 1e-12, "{learned}");
    assert_eq!(learned_after(2, false), (2, true, 0.0));
}

#[test]
fn a_decision_once_still_waits_two_windows_at_least_and_the_control_interval_at_most() {
    use learner::centring::centring_table;
    // The simulated time each of the centring table's first 20 decisions
    // waited (s), by the episode's own account, and the seconds the walk
    // took in all.
    let waits = |change: fn(&mut learner::config::TrainConfig)| -> (Vec<f64>, f64) {
        let task = design(|config| {
            (config.decide_when_still_mm, config.rest_when_still_mm) = (0.0, 0.0);
            change(config);
        });
        let learner::task::Task::Walk(walk) = &task else {
            unreachable!("a walking design")
        };
        let table = centring_table(&task);
        let mut episode = walk.episode(false);
        let mut now = episode.observe();
        let mut waits = Vec::new();
        for _ in 0..20 {
            let before = episode.record().decision_s;
            let reached = episode.act(table.greedy(now.state)).unwrap();
            waits.push(episode.record().decision_s - before);
            assert!(reached.zmp.is_some(), "the centring table walks on");
            now = episode.advance(&reached).unwrap();
        }
        (waits, episode.record().seconds)
    };
    let dt = 0.008;
    let (full, full_s) = waits(|_| {});
    assert!(
        full.iter().all(|&w| (w - 19.0 * dt).abs() < 1e-9),
        "{full:?}"
    );
    // A bound no sway meets: never still, so every decision waits in full.
    let (never, _) = waits(|config| config.decide_when_still_mm = 1e-6);
    assert!(
        never.iter().all(|&w| (w - 19.0 * dt).abs() < 1e-9),
        "{never:?}"
    );
    // A bound every sway meets: still at the second window (2 x 5 steps),
    // unless the bearing foot's ZMP lies on its sole's edge, where it
    // reads still whatever the robot does (the first lift starts leaning
    // on the inner edge).
    let (soon, soon_s) = waits(|config| config.decide_when_still_mm = 1000.0);
    let at_second = soon
        .iter()
        .filter(|&&w| (w - 10.0 * dt).abs() < 1e-9)
        .count();
    assert!(
        at_second >= soon.len() / 2 && soon.iter().all(|&w| w >= 10.0 * dt - 1e-9),
        "{soon:?}"
    );
    // Between the two, some decisions end early and some wait in full.
    let (some, _) = waits(|config| config.decide_when_still_mm = 4.0);
    assert!(
        some.iter().any(|&w| w < 18.5 * dt) && some.iter().all(|&w| w >= 10.0 * dt - 1e-9),
        "{some:?}"
    );
    // Rests that end once still shorten the walk beyond its decisions.
    let (_, rests_s) = waits(|config| {
        config.decide_when_still_mm = 1000.0;
        config.rest_when_still_mm = 1000.0;
    });
    assert!(
        soon_s < full_s && rests_s < soon_s,
        "{full_s} {soon_s} {rests_s}"
    );
}

#[test]
fn a_staggered_start_stands_the_left_foot_a_step_behind_and_its_first_lift_is_like_the_later_ones()
{
    use bioloid::{Backend, Simulated};
    use learner::centring::centring_table;
    use learner::config::{Learner, RewardKind, Scenario, TrainConfig};
    let mut config =
        TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Default);
    config.gait.staggered_start = true;
    // After rests in full, as in the test above.
    config.rest_when_still_mm = 0.0;
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let mut robot = Robot::load(&files, &Terrain::Plain, config.robot.clone()).expect("loads");
    robot.reset_to(&config.gait.start_stance(), None).unwrap();
    robot.wait(1.0).unwrap();
    let ahead = robot.sole_frame(Foot::Right).0.x - robot.sole_frame(Foot::Left).0.x;
    assert!(
        (ahead - config.gait.step_m).abs() < 0.003,
        "the right sole {ahead} m ahead of the left"
    );
    for foot in Foot::BOTH {
        assert!(
            robot.foot_load_n(foot) > 0.1 * robot.weight_n(),
            "both feet carry weight"
        );
    }
    // The first lift leaves the free foot where later lifts do: the
    // centring table's first ZMP in phase 2 reads as after a later lift.
    let task = learner::task::Task::new(&config, &robot).expect("the gait reaches phase 2");
    let learner::task::Task::Walk(walk) = &task else {
        unreachable!("a walking task")
    };
    let table = centring_table(&task);
    let mut episode = walk.episode(false);
    let mut now = episode.observe();
    let first = now.zmp.expect("standing on the right foot");
    let mut later = None;
    for _ in 0..60 {
        let reached = episode.act(table.greedy(now.state)).unwrap();
        let next = episode.advance(&reached).unwrap();
        assert!(next.zmp.is_some(), "the centring table walks on");
        if next.stage != now.stage && episode.phase() == Phase::RightLift && later.is_none() {
            later = next.zmp;
        }
        now = next;
    }
    let later = later.expect("a second lift of the right foot's phase 2");
    assert!(
        first.distance(&later) < 0.004,
        "first lift at {first:?}, a later one at {later:?}"
    );
}
