use super::*;

#[test]
fn the_defaults_are_valid_and_survive_toml() {
    let config = TrainConfig::default();
    config.validate().unwrap();
    let text = toml::to_string(&config).unwrap();
    assert_eq!(toml::from_str::<TrainConfig>(&text).unwrap(), config);
}

#[test]
fn the_grain_sets_the_regions_and_defaults_to_the_central_4_by_4_labels() {
    let grain = Grain::default();
    assert_eq!(grain.center_region(), crate::IdealRegion::sole_center());
    assert_eq!(grain.actions(), bioloid::actions::table());
    let fine = Grain {
        region_labels: 2,
        ..grain
    };
    let (centre, front) = (fine.center_region(), fine.front_region());
    assert!((centre.half_length_m - 0.1 * bioloid::FOOT_LENGTH_M).abs() < 1e-15);
    assert!((centre.half_width_m - 0.1 * bioloid::FOOT_WIDTH_M).abs() < 1e-15);
    assert_eq!(front.half_length_m, centre.half_length_m);
    assert!((front.center.forward - 0.25 * bioloid::FOOT_LENGTH_M).abs() < 1e-15);
    // A configuration without a [grain] table (an older run's) reads
    // as the defaults.
    let config: TrainConfig = toml::from_str("alpha = 0.5\n").unwrap();
    assert_eq!(config.grain, grain);
}

#[test]
fn walking_defaults_are_the_papers_table_2() {
    let discrete = TrainConfig::defaults_for(Scenario::Walk, RewardKind::Discrete, Learner::Paper);
    assert_eq!(discrete.episodes, 3000);
    assert_eq!(discrete.schedule(), Exploration::Constant { epsilon: 0.05 });
    let continuous =
        TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Paper);
    assert_eq!(
        continuous.schedule(),
        Exploration::Logistic { temperature: 500.0 }
    );
    assert_eq!(continuous.encoder().state_count(), 401);
    let balance =
        TrainConfig::defaults_for(Scenario::Balance, RewardKind::Discrete, Learner::Paper);
    assert_eq!(
        (balance.episodes, balance.reward),
        (1000, RewardKind::Discrete)
    );
    let mut bad = continuous;
    bad.gait.step_m = 0.2;
    assert_eq!(bad.validate().unwrap_err().field, "gait.step_m");
}

#[test]
fn out_of_range_values_are_named() {
    let field = |change: fn(&mut TrainConfig)| {
        let mut config = TrainConfig::default();
        change(&mut config);
        config.validate().unwrap_err().field
    };
    assert_eq!(field(|c| c.alpha = 0.0), "alpha");
    assert_eq!(field(|c| c.alpha = 1.01), "alpha");
    assert_eq!(field(|c| c.initial_q = f64::NAN), "initial_q");
    assert_eq!(
        field(|c| c.gait.transfer_speed_rad_s = 0.0),
        "gait.transfer_speed_rad_s"
    );
    assert_eq!(
        field(|c| c.gait.transfer_settle_s = -1.0),
        "gait.transfer_settle_s"
    );
    assert_eq!(field(|c| c.gait.shift_m = 0.2), "gait.shift_m");
    assert_eq!(field(|c| c.gamma = 1.0), "gamma");
    assert_eq!(field(|c| c.gamma = -0.1), "gamma");
    assert_eq!(field(|c| c.episodes = 0), "episodes");
    assert_eq!(field(|c| c.epsilon = 2.0), "epsilon");
    assert_eq!(field(|c| c.temperature = 0.0), "temperature");
    assert_eq!(field(|c| c.terrain = "moon".into()), "terrain");
    assert_eq!(field(|c| c.robot.payload_kg = -1.0), "payload_kg");
    assert_eq!(field(|c| c.seeds = 0), "seeds");
    assert_eq!(
        field(|c| c.grain.level_scale = [1.0, 0.5, 2.0]),
        "grain.level_scale"
    );
    assert_eq!(
        field(|c| c.grain.level_scale = [0.0, 0.5, 1.0]),
        "grain.level_scale"
    );
    assert_eq!(field(|c| c.grain.region_labels = 0), "grain.region_labels");
    assert_eq!(field(|c| c.grain.region_labels = 11), "grain.region_labels");
    // Balance (the default scenario) has no walking decisions to time.
    assert_eq!(
        field(|c| c.decide_when_still_mm = 3.0),
        "decide_when_still_mm"
    );
    assert_eq!(field(|c| c.still_window_s = 0.0), "still_window_s");
    assert_eq!(field(|c| c.rest_when_still_mm = -1.0), "rest_when_still_mm");
    assert!("sparse"
        .parse::<RewardKind>()
        .unwrap_err()
        .contains("discrete, continuous"));
    assert_eq!(
        "continuous".parse::<RewardKind>(),
        Ok(RewardKind::Continuous)
    );
}

#[test]
fn an_earlier_versions_configuration_reads_as_it_ran() {
    let mut table: toml::Table =
        "scenario = \"walk\"\n[gait]\nlean_rad = 0.14\nphase_end = \"unloaded\"\n"
            .parse()
            .unwrap();
    assert!(table.clone().try_into::<TrainConfig>().is_err());
    upgrade(&mut table);
    let config: TrainConfig = table.try_into().unwrap();
    assert_eq!(config.phase_end, PhaseEnd::Unloaded);
    assert_eq!(config.gait.lean_rad, 0.14);
    // A run written before `transfer_exploration` resumes as it began (a
    // transfer restarting eq. (5)); a design file is left as written.
    let mut run: toml::Table = "learner = \"default\"\ncheckpoint_every = 50\n"
        .parse()
        .unwrap();
    upgrade(&mut run);
    assert_eq!(run["transfer_exploration"].as_str(), Some("restart"));
    let mut design: toml::Table = "init_q = \"runs/plain\"\n".parse().unwrap();
    upgrade(&mut design);
    assert!(!design.contains_key("transfer_exploration"));
}

#[test]
fn a_run_that_keeps_falling_explores_in_proportion_to_its_recent_falls() {
    let record = |fell| crate::record::EpisodeRecord {
        start: 0,
        steps: 1,
        fell,
        total_reward: 0.0,
        steps_to_center: None,
        steps_in_center_after: 0,
        zmp: Vec::new(),
        stages: Vec::new(),
        walk: None,
    };
    let epsilon = |config: &TrainConfig, earlier: &[crate::record::EpisodeRecord]| match config
        .learning_policy(earlier, 0)
    {
        crate::episode::Policy::Learn { epsilon, .. } => epsilon,
        other => panic!("{other:?}"),
    };
    // 1000 episodes, where eq. (5) at T = 40 explores 1e-11; the last 100
    // hold 30 falls, the 100 before them all fell and count no more.
    let mut earlier: Vec<_> = (0..900).map(|k| record(k >= 800)).collect();
    earlier.extend((0..100).map(|k| record(k % 10 < 3)));
    let mut config = TrainConfig {
        temperature: 40.0,
        ..TrainConfig::default()
    };
    assert!(epsilon(&config, &earlier) < 1e-10);
    config.explore_on_falls = 0.2;
    assert!((epsilon(&config, &earlier) - 0.2 * 0.3).abs() < 1e-12);
    // Early on the schedule's larger epsilon holds.
    let schedule = 1.0 / (1.0 + (1.0f64 / 40.0).exp());
    assert_eq!(epsilon(&config, &earlier[..1]), schedule);
}

#[test]
fn a_transfer_continues_the_tables_schedule_or_restarts_it() {
    let epsilon = |config: &TrainConfig, table_episodes| match config
        .learning_policy(&[], config.schedule_start(table_episodes))
    {
        crate::episode::Policy::Learn { epsilon, .. } => epsilon,
        other => panic!("{other:?}"),
    };
    let default =
        TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Default);
    assert_eq!(default.transfer_exploration, TransferExploration::Continue);
    // A table learned for 1200 episodes at T = 120 explores 1/(1 + e^10).
    let continued = epsilon(&default, 1200);
    assert!(
        (continued - 1.0 / (1.0 + 10f64.exp())).abs() < 1e-15,
        "{continued}"
    );
    assert_eq!(epsilon(&default, 0), 0.5);
    let paper = TrainConfig::defaults_for(Scenario::Walk, RewardKind::Continuous, Learner::Paper);
    assert_eq!(epsilon(&paper, 3000), 0.5);
    assert_eq!(
        "resume".parse::<TransferExploration>().unwrap_err(),
        "unknown transfer exploration `resume`: expected one of restart, continue"
    );
}

#[test]
fn a_tilt_alone_draws_one_number_so_earlier_tilted_tables_stay() {
    use rand::{RngExt, SeedableRng};
    let randomize = Randomize {
        tilt_deg: 1.5,
        ..Randomize::default()
    };
    let rng = || rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let world = randomize.draw(&bioloid::Perturbation::default(), &mut rng());
    let alone: f64 = rng().random_range(-1.5..=1.5);
    assert_eq!(world.tilt_deg, alone);
    assert_eq!(
        bioloid::Perturbation {
            tilt_deg: 0.0,
            ..world
        },
        bioloid::Perturbation::default()
    );
    let all = Randomize {
        fsr_noise_n: 0.5,
        sensor_latency_ms: 30.0,
        ..randomize
    };
    let drawn = all.draw(&bioloid::Perturbation::default(), &mut rng());
    assert_eq!(drawn.tilt_deg, alone, "the tilt is drawn first");
    assert!((0.0..=0.5).contains(&drawn.fsr_noise_n) && drawn.fsr_noise_n > 0.0);
    assert!((0.0..=30.0).contains(&drawn.sensor_latency_ms));
}

#[test]
fn randomize_draws_only_in_its_first_episodes_when_limited() {
    let limited = Randomize {
        tilt_deg: 1.5,
        episodes: 800,
        ..Randomize::default()
    };
    assert!(limited.draws_in(0) && limited.draws_in(799));
    assert!(!limited.draws_in(800));
    let always = Randomize {
        episodes: 0,
        ..limited
    };
    assert!(always.draws_in(5000));
    let nothing = Randomize {
        episodes: 800,
        ..Randomize::default()
    };
    assert!(nothing.is_off() && !nothing.draws_in(0));
    // A transfer that continues a table's schedule continues its draws.
    assert_eq!(limited.continued_from(0), limited);
    let continued = limited.continued_from(500);
    assert!(continued.draws_in(299) && !continued.draws_in(300));
    assert!(limited.continued_from(800).is_off());
    assert!(limited.continued_from(1200).is_off());
    assert_eq!(always.continued_from(1200), always);
}

#[test]
fn the_hardware_channel_is_drawn_at_its_share_and_only_when_asked() {
    use rand::{RngExt, SeedableRng};
    let rng = |seed| rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let direct = bioloid::Channel::default();
    let never = Randomize {
        tilt_deg: 1.5,
        ..Randomize::default()
    };
    let mut drawn = rng(3);
    assert_eq!(never.draw_channel(&direct, &mut drawn), direct);
    assert_eq!(
        drawn.random::<u64>(),
        rng(3).random::<u64>(),
        "a share of 0 draws nothing"
    );
    let always = Randomize {
        hardware_channel: 1.0,
        ..never
    };
    assert_eq!(
        always.draw_channel(&direct, &mut rng(3)),
        bioloid::Channel::HARDWARE
    );
    let half = Randomize {
        hardware_channel: 0.5,
        ..never
    };
    let direct_draws = (0..400)
        .filter(|&seed| half.draw_channel(&direct, &mut rng(seed)).is_direct())
        .count();
    assert!(
        (160..=240).contains(&direct_draws),
        "{direct_draws} of 400 direct"
    );
}
