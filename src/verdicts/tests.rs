//! Tests of the verdicts: each on an input where it must hold and one where it must not.

use super::*;
use crate::summary::fixtures::{good_run, good_seed, run};

/// A seed that learned nothing: falls in most of its last episodes.
fn untrained(seed: u64) -> SeedSummary {
    let mut s = good_seed(seed);
    s.last.falls_last_100 = 97;
    s.last.stay_fraction_last_100 = 0.05;
    s.walk.walking_speed_m_per_min = None;
    s.walks_last_100 = Some(false);
    s.episodes_to_stable = None;
    s
}

#[test]
fn balance_needs_every_seed_in_the_centre() {
    assert!(balance(&good_run(2)).holds());
    let mut one_falls = good_run(2);
    one_falls.per_seed[1] = untrained(1);
    one_falls.mean.falls_last_100_max = 97;
    assert!(!balance(&one_falls).holds());
    // Staying in the centre only in the episodes that reach it is not
    // enough: the stay is over all of them.
    let mut wanders = good_run(2);
    for s in &mut wanders.per_seed {
        s.last.stay_fraction_last_100 = 0.5;
    }
    assert!(!balance(&wanders).holds());
    // Two perfect episodes are not the paper's last 100.
    let mut short = good_run(2);
    short.window_episodes = 2;
    assert!(!balance(&short).holds());
}

#[test]
fn stable_walking_needs_every_seed_stable_and_walking_in_time() {
    assert!(stable_walking(&good_run(2), 2200.0, 1.0).holds());
    assert!(
        !stable_walking(&good_run(2), 200.0, 1.0).holds(),
        "too late"
    );
    let mut standing = good_run(2);
    standing.per_seed[0].walks_last_100 = Some(false);
    let verdict = stable_walking(&standing, 2200.0, 1.0);
    assert!(!verdict.holds());
    assert!(verdict.ours.contains("standing"), "{}", verdict.ours);
    // Stable while learning, but the final table falls with learning off.
    let mut carried = good_run(2);
    carried.per_seed[1].greedy_last_walked = Some(false);
    let verdict = stable_walking(&carried, 2200.0, 1.0);
    assert!(!verdict.holds());
    assert!(verdict.ours.contains("final table"), "{}", verdict.ours);
    // A run without greedy checks is judged by its episodes alone.
    let mut unchecked = good_run(2);
    unchecked.per_seed[1].greedy_last_walked = None;
    assert!(stable_walking(&unchecked, 2200.0, 1.0).holds());
    let untrained_run = run(vec![untrained(0)], 100, 100);
    assert!(!stable_walking(&untrained_run, 2200.0, 1.0).holds());
}

#[test]
fn earlier_is_decided_by_the_rank_test() {
    let at = |episodes: &[Option<usize>]| {
        run(
            episodes
                .iter()
                .enumerate()
                .map(|(i, e)| SeedSummary {
                    episodes_to_stable: *e,
                    ..good_seed(i as u64)
                })
                .collect(),
            100,
            100,
        )
    };
    let soon = at(&[Some(100), Some(120), Some(140), Some(160), Some(180)]);
    let late = at(&[Some(300), Some(320), None, Some(340), Some(360)]);
    let verdict = earlier(&soon, &late);
    assert!(verdict.holds(), "{verdict:?}");
    assert!(verdict.p_value.unwrap() < 0.01);
    assert!(!earlier(&late, &soon).holds());
    // The same seeds either way: no evidence.
    assert!(!earlier(&soon, &soon).holds());
    // Never stable in both runs: ties, not a lead.
    let never = at(&[None; 5]);
    assert!(!earlier(&never, &never).holds());
    // A lead of two seeds is too few to test.
    let verdict = earlier(&at(&[Some(1), Some(2)]), &at(&[None, None]));
    assert_eq!(verdict.outcome, Outcome::TooFewSeeds);
}

#[test]
fn the_rank_test_is_exact() {
    // 3 against 3, no overlap: 1 of the C(6, 3) = 20 splits.
    let p = mann_whitney_less(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
    assert!((p - 1.0 / 20.0).abs() < 1e-12, "{p}");
    // Interleaved 1 3 5 | 2 4 6: rank sum 9; sums at most 9 come from
    // {1,2,3} 6, {1,2,4} 7, {1,2,5} {1,3,4} 8, {1,2,6} {1,3,5} {2,3,4} 9.
    let p = mann_whitney_less(&[1.0, 3.0, 5.0], &[2.0, 4.0, 6.0]);
    assert!((p - 7.0 / 20.0).abs() < 1e-12, "{p}");
    // All tied: every split has the same sum.
    let inf = f64::INFINITY;
    assert_eq!(mann_whitney_less(&[inf; 4], &[inf; 4]), 1.0);
}

#[test]
fn a_speed_must_come_from_walks() {
    assert!(walking_speed(&good_run(2)).holds());
    // Episodes that fall at once cover ground fast, but are not walks.
    let mut falls = good_run(2);
    for s in &mut falls.per_seed {
        s.walk.speed_m_per_min = Some(1.55);
        s.walk.walking_speed_m_per_min = None;
    }
    assert!(!walking_speed(&falls).holds());
    let mut slow = good_run(2);
    for s in &mut slow.per_seed {
        s.walk.walking_speed_m_per_min = Some(0.8);
    }
    assert!(!walking_speed(&slow).holds());
}

#[test]
fn controls_hold_only_when_the_baselines_fail() {
    assert!(open_loop_falls(&good_run(1)).holds());
    assert!(!open_loop_falls(&run(vec![good_seed(0)], 100, 10)).holds());
    assert!(random_balance_falls(&good_run(1)).holds());
    assert!(!random_balance_falls(&run(vec![good_seed(0)], 20, 100)).holds());
}

fn walked(steps: usize, fell: bool, distance_m: f64, cycles: usize) -> Walked {
    Walked {
        steps,
        fell,
        walk: WalkRecord {
            distance_m,
            cycles,
            ..WalkRecord::default()
        },
        step_m: 0.035,
    }
}

#[test]
fn the_board_must_swing_under_a_walk_past_the_pivot() {
    let mut across = walked(55, false, 1.05, 14);
    across.walk.crossed_pivot = true;
    across.walk.board_swing_deg = 5.0;
    across.walk.max_board_tilt_deg = 2.5;
    assert!(seesaw_tilt(&across).holds());
    // A table that stands before the pivot: the board rests on its
    // stop, tilted 2.5 degrees, and does not swing.
    let mut standing = walked(100, false, 0.0, 0);
    standing.walk.max_board_tilt_deg = 2.5;
    assert!(!seesaw_tilt(&standing).holds());
    let mut shaken = standing;
    shaken.walk.board_swing_deg = 3.0;
    assert!(!seesaw_tilt(&shaken).holds(), "swung without crossing");
}

#[test]
fn qp_must_walk_the_plain_and_fall_on_the_seesaw() {
    let plain = walked(300, false, 5.4, 75);
    let falls = walked(30, true, 0.2, 3);
    assert!(qp_transfer(&plain, &falls).holds());
    // An untrained table falls on the seesaw too, but not only there.
    let falls_at_once = walked(1, true, 0.0, 0);
    assert!(!qp_transfer(&falls_at_once, &falls_at_once).holds());
    assert!(!qp_transfer(&plain, &plain).holds());
    assert!(!qp_transfer(&plain, &walked(150, true, 1.0, 20)).holds());
}

#[test]
fn qp_prime_must_walk_on() {
    assert!(qp_prime_walks(&walked(300, false, 5.4, 75)).holds());
    // Standing 300 steps without a fall is not walking.
    assert!(!qp_prime_walks(&walked(300, false, 0.01, 0)).holds());
    // Nor stepping in place.
    assert!(!qp_prime_walks(&walked(300, false, 0.2, 75)).holds());
    assert!(!qp_prime_walks(&walked(22, true, 0.3, 5)).holds());
}

#[test]
fn the_floor_needs_a_walking_table_and_few_falls() {
    let floor = |percent: f64| {
        vec![
            FloorWalk {
                epsilon: 0.05,
                label: "discrete".into(),
                falls: percent as usize,
                falls_percent: percent,
                distance_m: 1.0,
            },
            FloorWalk {
                epsilon: 0.012,
                label: "late".into(),
                falls: percent as usize,
                falls_percent: percent,
                distance_m: 1.0,
            },
        ]
    };
    let rates = ["discrete", "late"];
    let table = walked(100, false, 1.8, 25);
    assert!(exploration_floor(&table, &floor(1.0), &rates).holds());
    assert!(!exploration_floor(&table, &floor(34.0), &rates).holds());
    // A table that falls at once falls little more with random
    // actions: its floor proves nothing.
    let verdict = exploration_floor(&walked(1, true, 0.0, 0), &floor(0.0), &rates);
    assert!(!verdict.holds());
    assert!(verdict.ours.contains("does not walk"), "{}", verdict.ours);
    assert!(
        !exploration_floor(&table, &floor(1.0)[..1], &rates).holds(),
        "a rate missing"
    );
}

#[test]
fn tolerance_needs_a_walking_table_and_few_fatal_actions() {
    let table = walked(100, false, 1.8, 25);
    assert!(single_action_tolerance(&table, 1.5, 2300).holds());
    assert!(!single_action_tolerance(&table, 44.4, 2300).holds());
    assert!(
        !single_action_tolerance(&table, 0.0, 0).holds(),
        "nothing probed"
    );
    let verdict = single_action_tolerance(&walked(1, true, 0.0, 0), 0.0, 23);
    assert!(!verdict.holds() && verdict.ours.contains("does not walk"));
}
