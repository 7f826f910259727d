//! What a finished run writes: `summary.json`, the CSV files and the
//! figures.

use super::run_dir::{Checkpoint, RunDir};
use super::{last_window, STABLE_FALLS, WINDOW};
use crate::plots;
use crate::summary::{
    self, BaselineSeed, BaselineSummary, FirstWindow, LastWindow, MeanSummary, RunSummary,
    SeedSummary, StableWindow, WalkWindow,
};
use anyhow::Result;
use learner::config::{Scenario, TrainConfig};
use learner::episode::{EpisodeRecord, Metrics};
use learner::qfile::write_atomic;
use learner::train::{greedy_stable_from, walked, GreedyCheck};
use learner::walk::{episodes_to_stable, paper_stable_from, survived_curve, WalkRecord};

/// The paper's reading of Figure 21: a 100-episode moving mean of the
/// actions survived, over the seeds, of at least 99 of 100.
pub(crate) const PAPER_STABLE_SURVIVED: f64 = 0.99;

/// The run's summary from its seeds' checkpoints.
pub(super) fn run_summary(
    config: &TrainConfig,
    runs: &[Checkpoint],
    elapsed_s: f64,
    actions_per_s: f64,
) -> RunSummary {
    let steps = config.max_steps;
    let step_m = config.gait.step_m;
    let first = 0..WINDOW.min(config.episodes);
    let last = last_window(config.episodes);
    let walking = config.scenario == Scenario::Walk;
    let walk_of = |records: &[EpisodeRecord]| WalkWindow::of(records, step_m);
    let per_seed: Vec<SeedSummary> = runs
        .iter()
        .map(|run| {
            let records = &run.records;
            let window = &records[last.clone()];
            let mut seed = SeedSummary {
                seed: run.qtable.seed,
                last: LastWindow::of(&Metrics::of(window, steps)),
                first: FirstWindow::of(&Metrics::of(&records[first.clone()], steps)),
                walk: walk_of(window),
                walks_last_100: None,
                episodes_to_stable: None,
                greedy_stable_from: None,
                greedy_last_steps: None,
                greedy_last_distance_m: None,
                greedy_last_walked: None,
            };
            if walking {
                // The window as one walk, judged as a greedy check is: a
                // seed standing still or walking in place does not count.
                let together = WalkRecord {
                    cycles: window.iter().filter_map(|r| r.walk).map(|w| w.cycles).sum(),
                    distance_m: window
                        .iter()
                        .filter_map(|r| r.walk)
                        .map(|w| w.distance_m)
                        .sum(),
                    ..WalkRecord::default()
                };
                let actions: usize = window.iter().map(|r| r.steps).sum();
                let last_check = run.greedy.last().map(|c| &c.record);
                seed.walks_last_100 = Some(together.walks(actions, step_m));
                seed.episodes_to_stable = episodes_to_stable(records, WINDOW, STABLE_FALLS);
                seed.greedy_stable_from = greedy_stable_from(&run.greedy, steps, step_m);
                seed.greedy_last_steps = last_check.map(|r| r.steps);
                seed.greedy_last_distance_m = last_check.and_then(|r| r.walk).map(|w| w.distance_m);
                seed.greedy_last_walked = run.greedy.last().map(|c| walked(c, steps, step_m));
            }
            seed
        })
        .collect();
    let baseline = |records: Option<&[EpisodeRecord]>, seed: u64| {
        let records = records.unwrap_or_default();
        BaselineSeed {
            seed,
            last: LastWindow::of(&Metrics::of(records, steps)),
            walk: walk_of(records),
        }
    };
    let random = BaselineSummary::of(
        runs.iter()
            .map(|run| baseline(run.random.as_deref(), run.qtable.seed))
            .collect(),
    );
    let open_loop = walking.then(|| {
        BaselineSummary::of(
            runs.iter()
                .map(|run| baseline(run.open_loop.as_deref(), run.qtable.seed))
                .collect(),
        )
    });
    let count = |keep: fn(&SeedSummary) -> bool| {
        walking.then(|| per_seed.iter().filter(|s| keep(s)).count())
    };
    let mean_of =
        |field: fn(&SeedSummary) -> Option<f64>| summary::mean(per_seed.iter().filter_map(field));
    let mean = MeanSummary {
        last: LastWindow::mean(per_seed.iter().map(|s| &s.last)),
        first: FirstWindow::mean(per_seed.iter().map(|s| &s.first)),
        walk: WalkWindow::mean(per_seed.iter().map(|s| &s.walk)),
        falls_last_100_max: per_seed
            .iter()
            .map(|s| s.last.falls_last_100)
            .max()
            .unwrap_or(0),
        episodes_to_stable: mean_of(|s| s.episodes_to_stable.map(|e| e as f64)),
        greedy_stable_from: mean_of(|s| s.greedy_stable_from.map(|e| e as f64)),
        greedy_last_steps: mean_of(|s| s.greedy_last_steps.map(|e| e as f64)),
        greedy_last_distance_m: mean_of(|s| s.greedy_last_distance_m),
        seeds_stable: count(|s| s.episodes_to_stable.is_some()),
        seeds_stable_walking: count(|s| s.stable_walking_from().is_some()),
        seeds_greedy_stable: count(|s| s.greedy_stable_from.is_some()),
        paper_stable_from: walking
            .then(|| {
                let seeds: Vec<&[EpisodeRecord]> = runs.iter().map(|r| &r.records[..]).collect();
                let curve = survived_curve(&seeds, steps);
                paper_stable_from(&curve, WINDOW, PAPER_STABLE_SURVIVED * steps as f64)
            })
            .flatten(),
    };
    RunSummary {
        learner: config.learner,
        scenario: config.scenario,
        reward: config.reward,
        terrain: config.terrain.clone(),
        payload_kg: config.robot.payload_kg,
        episodes: config.episodes,
        max_steps: config.max_steps,
        seeds: config.seeds,
        window_episodes: last.len(),
        elapsed_s,
        actions_per_s,
        seed_seconds_total: runs.iter().map(|r| r.seconds).sum(),
        threads: rayon::current_num_threads(),
        mean,
        random_policy: random,
        per_seed,
        greedy_check_every: walking.then_some(config.checkpoint_every),
        stable_window: walking.then_some(StableWindow {
            episodes: WINDOW,
            falls_at_most: STABLE_FALLS,
        }),
        open_loop,
    }
}

pub(super) fn write_outputs(
    dir: &RunDir,
    config: &TrainConfig,
    runs: &[Checkpoint],
    elapsed_s: f64,
    actions_per_s: f64,
) -> Result<()> {
    let steps = config.max_steps;
    write_atomic(
        &dir.file("summary.json"),
        serde_json::to_string_pretty(&run_summary(config, runs, elapsed_s, actions_per_s))?
            .as_bytes(),
    )?;
    let mut csv = String::from(
        "seed,episode,start,steps,fell,return,steps_to_center,stay_fraction,distance_m,cycles,seconds,max_board_tilt_deg,finished\n",
    );
    for run in runs {
        for (episode, r) in run.records.iter().enumerate() {
            let walk = r.walk.map_or(",,,,".into(), |w| {
                format!(
                    "{},{},{},{},{}",
                    w.distance_m, w.cycles, w.seconds, w.max_board_tilt_deg, w.finished
                )
            });
            csv += &format!(
                "{},{episode},{},{},{},{},{},{},{walk}\n",
                run.qtable.seed,
                r.start,
                r.steps,
                r.fell,
                r.total_reward,
                r.steps_to_center.map_or(String::new(), |s| s.to_string()),
                r.stay_fraction(steps)
                    .map_or(String::new(), |s| s.to_string()),
            );
        }
    }
    write_atomic(&dir.file("episodes.csv"), csv.as_bytes())?;
    if config.scenario == Scenario::Walk {
        let mut csv =
            String::from("seed,episodes_learned,steps,fell,cycles,distance_m,seconds,walked\n");
        for run in runs {
            for check in &run.greedy {
                let walk = check.record.walk.unwrap_or_default();
                csv += &format!(
                    "{},{},{},{},{},{},{},{}\n",
                    run.qtable.seed,
                    check.episodes,
                    check.record.steps,
                    check.record.fell,
                    walk.cycles,
                    walk.distance_m,
                    walk.seconds,
                    walked(check, steps, config.gait.step_m)
                );
            }
        }
        write_atomic(&dir.file("greedy_checks.csv"), csv.as_bytes())?;
    }
    let shown = runs
        .iter()
        .find(|r| r.records.iter().any(|e| !e.zmp.is_empty()))
        .unwrap_or(&runs[0]);
    let mut zmp = String::from("seed,episode,step,forward_mm,right_mm\n");
    for (episode, r) in shown.records.iter().enumerate() {
        for (step, z) in r.zmp.iter().enumerate() {
            zmp += &format!(
                "{},{episode},{step},{:.3},{:.3}\n",
                shown.qtable.seed,
                z.forward * 1e3,
                z.right * 1e3
            );
        }
    }
    write_atomic(&dir.file("zmp.csv"), zmp.as_bytes())?;
    let payload = if config.robot.payload_kg > 0.0 {
        format!(", carrying {} kg", config.robot.payload_kg)
    } else {
        String::new()
    };
    let curves: Vec<&[EpisodeRecord]> = runs.iter().map(|r| r.records.as_slice()).collect();
    let (terrain, reward, seeds) = (&config.terrain, config.reward, plots::seeds(runs.len()));
    if config.scenario == Scenario::Walk {
        // The paper's Figures 19 and 20 (plain) or 22 and 23 (seesaw).
        let title = format!("Walking on {terrain}, {reward} reward{payload}: {seeds}");
        let panels = [plots::SURVIVED, plots::FELL, plots::DISTANCE];
        plots::learning_curve(
            &dir.file("learning_curve.png"),
            &title,
            &curves,
            steps,
            &panels,
        )?;
        let checks: Vec<&[GreedyCheck]> = runs.iter().map(|r| r.greedy.as_slice()).collect();
        let title = format!("Greedy walks during learning, {reward} on {terrain}: {seeds}");
        plots::greedy_curve(&dir.file("greedy_checks.png"), &title, &checks, steps)?;
        return Ok(());
    }
    let (all_fig, last_fig) = if config.robot.payload_kg > 0.0 {
        (17, 18)
    } else {
        (15, 16)
    };
    let episodes = &shown.records;
    plots::zmp_scatter(
        &dir.file("zmp_all_episodes.png"),
        &format!(
            "ZMP over all {} episodes, seed {}{payload} (paper Fig. {all_fig})",
            episodes.len(),
            shown.qtable.seed
        ),
        episodes,
        false,
        &config.grain.center_region(),
    )?;
    let tail = &episodes[episodes.len().saturating_sub(5)..];
    plots::zmp_scatter(
        &dir.file("zmp_last_5_episodes.png"),
        &format!(
            "ZMP in the last {} episodes, seed {}{payload} (paper Fig. {last_fig})",
            tail.len(),
            shown.qtable.seed
        ),
        tail,
        true,
        &config.grain.center_region(),
    )?;
    plots::learning_curve(
        &dir.file("learning_curve.png"),
        &format!(
            "One-leg balance, {} reward{payload}: {}",
            config.reward, seeds
        ),
        &curves,
        steps,
        &[plots::TO_CENTER, plots::FELL],
    )?;
    Ok(())
}
