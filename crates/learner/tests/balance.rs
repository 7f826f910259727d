//! The one-leg balance scenario in the real MuJoCo model: its start
//! postures, the episode runner and the Q-table file.

use bioloid::{RobotConfig, Terrain};
use learner::balance::{Balance, CENTRING_TOLERANCE_M, STANCE, START_POSTURES, START_SETTLE_S};
use learner::config::{Grain, RewardKind, Scenario, TrainConfig};
use learner::episode::{Environment, Metrics, Policy};
use learner::qfile::{QFile, QFileError};
use learner::task::Task;
use learner::train::{run_policy, train_seed, SeedRun};
use sim::{ModelFiles, Robot, RobotError};

/// The plain with the default robot.
fn plain() -> Robot {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    Robot::load(&files, &Terrain::Plain, RobotConfig::default()).expect("the plain loads")
}

/// The default configuration of one-leg balance.
fn balance_defaults() -> TrainConfig {
    TrainConfig::defaults_for(
        Scenario::Balance,
        RewardKind::Continuous,
        learner::config::Learner::Default,
    )
}

fn scenario(config: RobotConfig) -> Balance<Robot> {
    let files = ModelFiles::from_dir(&ModelFiles::source_dir()).expect("models/ is readable");
    let robot = Robot::load(&files, &Terrain::Plain, config).expect("the plain loads");
    Balance::new(&robot).expect("every start posture stands")
}

#[test]
fn each_start_puts_the_zmp_off_centre_in_its_own_direction_and_holds() {
    let balance = scenario(RobotConfig::default());
    assert_eq!(balance.start_count(), 8);
    for (index, (direction, _)) in START_POSTURES.iter().enumerate() {
        let mut episode = balance.episode(index);
        let start = episode.observe();
        let zmp = start.zmp.expect("standing on one foot");
        assert!(
            !start.in_region(),
            "start {index} ({direction:?}) begins in the centre: {zmp:?}"
        );
        // Off the centre toward its direction: within 45 degrees of it.
        let (north, east) = direction.unit();
        let (df, dr) = (zmp.forward, zmp.right);
        let cos = (df * north + dr * east) / df.hypot(dr);
        assert!(
            cos > std::f64::consts::FRAC_1_SQRT_2,
            "start {index} ({direction:?}) shifts the ZMP by ({df}, {dr})"
        );
        // Holding the start posture for 2 s loses nothing.
        episode.robot.wait(2.0).unwrap();
        assert!(
            episode.observe().zmp.is_some(),
            "start {index} ({direction:?}) falls when held"
        );
    }
    assert_ne!(balance.start_posture(0), balance.start_posture(4));
}

#[test]
fn from_no_start_does_one_action_of_balances_grain_reach_the_centre() {
    let (robot, balance) = (plain(), balance_defaults().grain);
    // The starts each of the 24 actions, applied once, brings into the
    // centre region.
    let reached_in_one = |grain: Grain| -> Vec<usize> {
        let scenario = Balance::place(&robot, grain).expect("the starts stand");
        (0..scenario.start_count())
            .filter(|&start| {
                (0..24).any(|action| {
                    let mut episode = scenario.episode(start);
                    episode.act(action).expect("steps").in_region()
                })
            })
            .collect()
    };
    assert_eq!(reached_in_one(balance), Vec::<usize>::new());
    // Figure 6's actions and regions reach it in one from every start.
    assert_eq!(reached_in_one(Grain::default()), (0..8).collect::<Vec<_>>());
}

#[test]
fn the_stance_the_starts_leave_from_is_centred_with_and_without_the_payload() {
    for payload_kg in [0.0, 0.2] {
        let balance = scenario(RobotConfig {
            payload_kg,
            ..RobotConfig::default()
        });
        let files = ModelFiles::from_dir(&ModelFiles::source_dir()).unwrap();
        let config = RobotConfig {
            payload_kg,
            ..RobotConfig::default()
        };
        let mut robot = Robot::load(&files, &Terrain::Plain, config).unwrap();
        robot.reset_to(balance.stance(), Some(STANCE)).unwrap();
        robot.wait(START_SETTLE_S).unwrap();
        let zmp = robot.zmp(STANCE).expect("the stance stands");
        let off = zmp.forward.hypot(zmp.right);
        assert!(
            off <= CENTRING_TOLERANCE_M,
            "payload {payload_kg} kg: the stance's ZMP is {:.2} mm off the centre",
            off * 1e3
        );
    }
}

#[test]
fn a_learned_table_falls_less_and_centres_faster_than_random() {
    let balance = scenario(RobotConfig::default());
    let config = TrainConfig {
        episodes: 200,
        max_steps: 20,
        temperature: 30.0,
        ..TrainConfig::default()
    };
    let task = Task::Balance(Box::new(balance));
    let mut run = SeedRun::new(3, &task, 0.0);
    train_seed::<_, RobotError>(&task, &config, &mut run, false, |_| Ok(())).unwrap();
    let later = 200..230;
    let greedy = run_policy(
        &task,
        &run.table,
        Policy::Greedy,
        &config,
        3,
        later.clone(),
        false,
    )
    .unwrap();
    let random = run_policy(&task, &run.table, Policy::Random, &config, 3, later, false).unwrap();
    let (g, r) = (Metrics::of(&greedy, 20), Metrics::of(&random, 20));
    assert!(g.falls <= r.falls, "greedy {g:?}, random {r:?}");
    assert!(
        g.steps_to_center < 0.5 * r.steps_to_center,
        "greedy {g:?}, random {r:?}"
    );
}

#[test]
fn a_table_file_reads_back_bit_for_bit_and_refuses_damage() {
    let balance = scenario(RobotConfig::default());
    let config = TrainConfig {
        episodes: 3,
        max_steps: 10,
        ..TrainConfig::default()
    };
    let encoder = balance.encoder();
    let task = Task::Balance(Box::new(balance));
    let mut run = SeedRun::new(1, &task, 0.0);
    train_seed::<_, RobotError>(&task, &config, &mut run, false, |_| Ok(())).unwrap();
    assert!(run
        .table
        .values
        .iter()
        .any(|&v| v != 0.0 && v.fract() != 0.0));
    let file = QFile::new(&run.table, &encoder, &config, 1, 3);
    let text = serde_json::to_string(&file).unwrap();
    let back = QFile::parse(&text, "t.json", &encoder).unwrap();
    assert_eq!(back.table(), run.table, "values changed in the round trip");
    assert_eq!(back.config, config);
    let other = learner::StateEncoder::labels(4);
    assert!(matches!(
        QFile::parse(&text, "t.json", &other),
        Err(QFileError::Incompatible { .. })
    ));
    assert!(matches!(
        QFile::parse(&text[..text.len() - 10], "t.json", &encoder),
        Err(QFileError::Malformed { .. })
    ));
}

/// A table that, from every label, moves the ZMP toward the sole's centre
/// by a level-1 action: a hand-made balance that holds the centre.
fn centring_table() -> learner::QTable {
    use bioloid::actions::{Direction, ACTION_COUNT};
    let encoder = learner::StateEncoder::labels(1);
    let mut table = learner::QTable::zeros(encoder.state_count(), ACTION_COUNT);
    for row in 0..10 {
        for column in 0..10 {
            // From the label's centre toward the sole's (forward, right).
            let (toward_toe, toward_right) = (4.5 - row as f64, 4.5 - column as f64);
            let best = Direction::ALL
                .iter()
                .max_by(|a, b| {
                    let score = |d: &&Direction| {
                        let (n, e) = d.unit();
                        n * toward_toe + e * toward_right
                    };
                    score(a).total_cmp(&score(b))
                })
                .expect("eight directions");
            table.values[[row * 10 + column, *best as usize]] = 1.0;
        }
    }
    table
}

#[test]
fn one_action_from_a_centred_stance_is_fatal_only_in_a_coarse_action_set() {
    use learner::probe::{fatal_fraction, single_actions};
    let robot = plain();
    let table = centring_table();
    // Each of the 24 actions in place of the table's at each of the first
    // 3 decisions from the centred stance, then 20 of the table's.
    let fatal = |grain: Grain| -> f64 {
        let balance = Balance::place(&robot, grain).expect("the starts stand");
        let mut stance = robot.clone();
        stance.reset_to(balance.stance(), Some(STANCE)).unwrap();
        stance.wait(START_SETTLE_S).unwrap();
        let trials = single_actions(balance.episode_on(stance), &table, 3, 20).unwrap();
        assert!(
            trials.iter().any(|t| t.greedy && !t.fell),
            "the table holds the centre"
        );
        fatal_fraction(&trials).expect("actions other than the table's")
    };
    let balance = TrainConfig::defaults_for(
        Scenario::Balance,
        RewardKind::Continuous,
        learner::config::Learner::Default,
    )
    .grain;
    assert_eq!(fatal(balance), 0.0);
    let coarse = Grain {
        level_scale: [2.0, 3.0, 4.0],
        ..balance
    };
    let coarse_fatal = fatal(coarse);
    assert!(coarse_fatal > 0.05, "{:.1}% fatal", coarse_fatal * 100.0);
}

#[test]
fn figure_6s_actions_decide_the_next_label_and_balances_finer_ones_do_not() {
    use learner::probe::outcome_determinism;
    let (robot, balance) = (plain(), balance_defaults());
    // The centring table from each start once, at eq. (5)'s epsilon of
    // episode 2200: how often a (label, action) leads to its commonest label.
    let modal_share = |grain: Grain| -> f64 {
        let config = TrainConfig {
            grain,
            ..balance.clone()
        };
        let task = Task::new(&config, &robot).expect("the starts stand");
        let table = learner::centring::centring_table(&task);
        let Task::Balance(scenario) = &task else {
            unreachable!("a balance config")
        };
        let starts = (0..scenario.start_count()).map(|start| scenario.episode(start));
        let outcomes = outcome_determinism(starts, &table, 0.012, config.max_steps, 0)
            .expect("the episodes run");
        assert_eq!(outcomes.falls, 0, "the centring table balances");
        outcomes.modal_share.expect("pairs taken 4 times or more")
    };
    // Figure 6's actions jump a label or more: measured 98%. Balance's own,
    // a few millimetres within 6 mm labels, leave the outcome to where in
    // its label the ZMP lies: measured 71%.
    let coarse = modal_share(Grain::default());
    assert!(coarse > 0.9, "Figure 6's actions: {coarse:.3}");
    let fine = modal_share(balance.grain);
    assert!(fine < 0.85, "balance's actions: {fine:.3}");
}
