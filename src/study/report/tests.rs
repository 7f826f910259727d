use super::*;

fn seeds(episodes: &[Option<usize>]) -> Vec<SeedResult> {
    (0..)
        .zip(episodes)
        .map(|(seed, &e)| SeedResult {
            seed,
            episodes_to_stable: e,
            walks_last_100: e.is_some(),
            falls_last_100: 0,
            distance_last_100_m: 1.0,
            walking_speed_m_per_min: 0.8,
        })
        .collect()
}

#[test]
fn transfer_is_earlier_only_when_the_rank_test_says_so() {
    let scratch = seeds(&[Some(300), Some(320), None, Some(350)]);
    let sooner = seeds(&[Some(100), Some(120), Some(90), Some(110)]);
    let verdict = transfer_verdict(&scratch, &sooner);
    assert_eq!(verdict.outcome, "earlier");
    assert!((verdict.p_value.unwrap() - 1.0 / 70.0).abs() < 1e-12);
    // The same seeds the other way round, and mixed ranks, are not.
    assert_eq!(transfer_verdict(&sooner, &scratch).outcome, "not shown");
    let mixed = seeds(&[Some(100), Some(330), None, Some(310)]);
    assert_eq!(transfer_verdict(&scratch, &mixed).outcome, "not shown");
    // A transfer that never becomes stable is not earlier than a
    // scratch run that never does either.
    let never = seeds(&[None, None, None, None]);
    assert_eq!(transfer_verdict(&never, &never).outcome, "not shown");
    let three = seeds(&[Some(1), Some(2), Some(3)]);
    let verdict = transfer_verdict(&three, &three);
    assert_eq!((verdict.outcome, verdict.p_value), ("too few seeds", None));
}

#[test]
fn quartiles_fall_on_never_only_where_the_never_stable_seeds_decide() {
    let spread = Spread::of(&[100.0, 200.0, 300.0, f64::INFINITY]);
    assert_eq!(spread.q1, Some(175.0));
    assert_eq!(spread.median, Some(250.0));
    assert_eq!(spread.q3, None);
    let none = Spread::of(&[]);
    assert_eq!((none.q1, none.median, none.q3), (None, None, None));
}
