//! The comparison with the paper and `report.md`.

use super::floor::{ExplorationFloor, Tolerance, DISCRETE_RATE, LATE_RATE};
use super::{Figure, ReproduceArgs, Runs, Walks};
use crate::plots;
use crate::verdicts::{self, Outcome, Verdict, Walked};
use anyhow::{Context, Result};
use serde_json::{json, Value};
use std::path::Path;

/// The figures of the training runs, named by the paper's numbers.
pub(super) fn training_figures(runs: &Runs) -> Vec<Figure> {
    let entries: [(&str, &str, &str); 21] = [
        ("15", "balance", "zmp_all_episodes.png"),
        ("16", "balance", "zmp_last_5_episodes.png"),
        ("17", "balance-payload", "zmp_all_episodes.png"),
        ("18", "balance-payload", "zmp_last_5_episodes.png"),
        ("19", "plain-discrete", "learning_curve.png"),
        ("20, 21", "plain-continuous", "learning_curve.png"),
        ("22", "seesaw-discrete", "learning_curve.png"),
        ("23", "seesaw-continuous", "learning_curve.png"),
        ("25, 26", "seesaw-from-qp", "learning_curve.png"),
        ("19 (greedy)", "plain-discrete", "greedy_checks.png"),
        ("20, 21 (greedy)", "plain-continuous", "greedy_checks.png"),
        ("22 (greedy)", "seesaw-discrete", "greedy_checks.png"),
        ("23 (greedy)", "seesaw-continuous", "greedy_checks.png"),
        ("25, 26 (greedy)", "seesaw-from-qp", "greedy_checks.png"),
        (
            "20, 21 (default learner)",
            "plain-continuous-default",
            "learning_curve.png",
        ),
        (
            "20, 21 (default learner, greedy)",
            "plain-continuous-default",
            "greedy_checks.png",
        ),
        (
            "23 (default learner)",
            "seesaw-continuous-default",
            "learning_curve.png",
        ),
        (
            "23 (default learner, greedy)",
            "seesaw-continuous-default",
            "greedy_checks.png",
        ),
        (
            "25, 26 (default learner)",
            "seesaw-from-qp-default",
            "learning_curve.png",
        ),
        (
            "25, 26 (default learner, greedy)",
            "seesaw-from-qp-default",
            "greedy_checks.png",
        ),
        ("15-18 (curve)", "balance", "learning_curve.png"),
    ];
    let or_dash = |v: Option<f64>, digits: usize| v.map_or("-".into(), |v| format!("{v:.digits$}"));
    entries
        .iter()
        .map(|&(number, run, file)| {
            let summary = &runs[run];
            let mean = &summary.mean;
            let reading = if run.starts_with("balance") {
                format!(
                    "last 100 episodes: {:.1} falls, {:.2} of the steps after reaching the centre spent in it (an episode never reaching it counting 0)",
                    mean.last.falls_last_100, mean.last.stay_fraction_last_100
                )
            } else if file.starts_with("greedy") {
                format!(
                    "the greedy policy of each seed every {} episodes: {} of the seeds walk every later check (from episode {} on average); last check {} actions, {} m",
                    summary.greedy_check_every.unwrap_or(0),
                    mean.seeds_greedy_stable.unwrap_or(0),
                    or_dash(mean.greedy_stable_from, 0),
                    or_dash(mean.greedy_last_steps, 0),
                    or_dash(mean.greedy_last_distance_m, 2)
                )
            } else {
                format!(
                    "last 100 episodes (exploring): {:.1} falls, {} m per episode; {} of the seeds stable and walking",
                    mean.last.falls_last_100,
                    or_dash(mean.walk.distance_last_100_m, 2),
                    mean.seeds_stable_walking.unwrap_or(0)
                )
            };
            Figure {
                number,
                file: format!("{run}/{file}"),
                reading,
            }
        })
        .collect()
}

/// A line of the comparison: a claim of the paper (or this project's
/// check of one) or a control, and its verdict.
pub(super) struct Row {
    pub(super) claim: &'static str,
    pub(super) paper: String,
    pub(super) verdict: Verdict,
    /// Whether only learning can make it hold (a claim); a control holds
    /// without it, and shows the claims are not free.
    pub(super) needs_learning: bool,
    /// Whether the runs behind it use the paper's own parameters.
    pub(super) paper_parameters: bool,
}

impl Row {
    /// The verdict in words: a claim reproduced or not, a control holding
    /// or not, or too few seeds to tell.
    fn verdict_word(&self) -> &'static str {
        match (self.verdict.outcome, self.needs_learning) {
            (Outcome::Holds, true) => "reproduced",
            (Outcome::Fails, true) => "not reproduced",
            (Outcome::Holds, false) => "holds",
            (Outcome::Fails, false) => "does not hold",
            (Outcome::TooFewSeeds, _) => "too few seeds",
        }
    }

    pub(super) fn to_json(&self) -> Value {
        json!({
            "claim": self.claim,
            "paper": self.paper,
            "ours": self.verdict.ours,
            "reproduced": self.verdict.holds(),
            "outcome": self.verdict.outcome,
            "why": self.verdict.criterion,
            "p_value": self.verdict.p_value,
            "needs_learning": self.needs_learning,
            "paper_parameters": self.paper_parameters,
        })
    }
}

/// The report's first line: how many claims and controls hold.
pub(super) fn headline(rows: &[Row]) -> String {
    let count = |keep: &dyn Fn(&Row) -> bool| {
        let of: Vec<&Row> = rows.iter().filter(|r| keep(r)).collect();
        (of.iter().filter(|r| r.verdict.holds()).count(), of.len())
    };
    let (k, n) = count(&|r| r.needs_learning && r.paper_parameters);
    let (m, j) = count(&|r| !r.needs_learning);
    let (f, g) = count(&|r| r.needs_learning && !r.paper_parameters);
    format!(
        "{k} of {n} claims reproduced with the paper's parameters; {m} of {j} controls hold; {f} of {g} claims reproduced with the default learner (not the paper's)"
    )
}

/// The header of [`glance_table`], which the README's results table copies.
const GLANCE_HEADER: &str = "| claim | learner | paper | stable from: ours (seeds), the paper's measure | verdict |\n|---|---|---|---|---|\n";

/// Every row in one short table, for the README: whose parameters, the
/// paper's figure, for a stable-walking claim the episode of stable
/// walking by our rule and by the paper's measure, and the verdict alone.
pub(super) fn glance_table(rows: &[Row]) -> String {
    let mut table = GLANCE_HEADER.to_string();
    for row in rows {
        let learner = match (row.needs_learning, row.paper_parameters) {
            (false, _) => "control",
            (true, true) => "paper's",
            (true, false) => "default",
        };
        let stable = row.verdict.stability.map_or("-".to_string(), |s| {
            let ours = s
                .mean_episode
                .map_or("never".to_string(), |e| format!("{e:.0}"));
            let papers = s
                .papers_episode
                .map_or("never".to_string(), |e| e.to_string());
            format!("{ours} ({} of {}), {papers}", s.seeds_stable, s.seeds)
        });
        let verdict = row.verdict_word();
        table += &format!(
            "| {} | {learner} | {} | {stable} | {verdict} |\n",
            row.claim, row.paper
        );
    }
    table
}

pub(super) fn comparison(
    runs: &Runs,
    evals: &Walks,
    floor: &ExplorationFloor,
    probe: &Tolerance,
    args: &ReproduceArgs,
) -> Result<Vec<Row>> {
    let scale = args.episodes_scale;
    let walk = |name: &str| -> Result<Walked> {
        let evaluation = &evals[name];
        evaluation
            .episodes
            .first()
            .and_then(|record| Walked::of(record, evaluation.config.gait.step_m))
            .with_context(|| format!("the walk `{name}` has no walking episode"))
    };
    let claim = |claim, paper: &str, verdict, paper_parameters| Row {
        claim,
        paper: paper.into(),
        verdict,
        needs_learning: true,
        paper_parameters,
    };
    let control = |claim, verdict| Row {
        claim,
        paper: "-".into(),
        verdict,
        needs_learning: false,
        paper_parameters: true,
    };
    Ok(vec![
        claim(
            "One-leg balance (Figs. 15, 16)",
            "the ZMP kept in the central area after 1000 episodes",
            verdicts::balance(&runs["balance"]),
            true,
        ),
        claim(
            "One-leg balance carrying 200 g (Figs. 17, 18)",
            "the ZMP kept in the central area after 1000 episodes",
            verdicts::balance(&runs["balance-payload"]),
            true,
        ),
        claim(
            "Plain, continuous reward: stable walking (Figs. 19-21)",
            "about 2200 episodes",
            verdicts::stable_walking(&runs["plain-continuous"], 2200.0, scale),
            true,
        ),
        claim(
            "Plain, discrete reward: stable walking (Figs. 19-21)",
            "about 2600 episodes",
            verdicts::stable_walking(&runs["plain-discrete"], 2600.0, scale),
            true,
        ),
        claim(
            "Continuous reward learns faster than discrete",
            "2200 against 2600 episodes",
            verdicts::earlier(&runs["plain-continuous"], &runs["plain-discrete"]),
            true,
        ),
        claim(
            "Walking speed after learning on the plain",
            "approaching 0.9 m/min",
            verdicts::walking_speed(&runs["plain-continuous"]),
            true,
        ),
        claim(
            "The seesaw tilts under the walking robot (its own table, seed 0)",
            "about 2.5 degrees",
            verdicts::seesaw_tilt(&walk("qs-seesaw")?),
            true,
        ),
        claim(
            "Seesaw from scratch: stable walking (Figs. 22, 23)",
            "about 2800 episodes",
            verdicts::stable_walking(&runs["seesaw-continuous"], 2800.0, scale),
            true,
        ),
        claim(
            "Qp walks the plain and falls on the seesaw (Fig. 24)",
            "1 m in about 300 steps on the plain; falls after about 30 on the seesaw",
            verdicts::qp_transfer(&walk("qp-plain")?, &walk("qp-seesaw")?),
            true,
        ),
        claim(
            "The seesaw learned from Qp is stable earlier than from scratch (Figs. 25, 26)",
            "faster from Qp",
            verdicts::earlier(&runs["seesaw-from-qp"], &runs["seesaw-continuous"]),
            true,
        ),
        claim(
            "Qp' still walks the plain (Fig. 27)",
            "nothing forgotten",
            verdicts::qp_prime_walks(&walk("qp-prime-plain")?),
            true,
        ),
        claim(
            "Plain, default learner: stable walking",
            "about 2200 episodes",
            verdicts::stable_walking(&runs["plain-continuous-default"], 2200.0, scale),
            false,
        ),
        claim(
            "A stable table under the paper's exploration (this project's check of the stable rows; the default learner's Qp)",
            "at most 2% falls while exploring, from episode 2200 (continuous) and 2600 (discrete)",
            verdicts::exploration_floor(&walk("qp-default-plain")?, &floor.walks, &[LATE_RATE, DISCRETE_RATE]),
            false,
        ),
        claim(
            "A stable table tolerates single random actions (this project's check; the default learner's Qp, `biped lab probe`)",
            "-",
            verdicts::single_action_tolerance(&walk("qp-default-plain")?, probe.fatal_percent, probe.trials),
            false,
        ),
        claim(
            "Walking speed, default learner",
            "approaching 0.9 m/min",
            verdicts::walking_speed(&runs["plain-continuous-default"]),
            false,
        ),
        claim(
            "The seesaw tilts under the walking robot, default learner",
            "about 2.5 degrees",
            verdicts::seesaw_tilt(&walk("qs-default-seesaw")?),
            false,
        ),
        claim(
            "Seesaw from scratch, default learner: stable walking",
            "about 2800 episodes",
            verdicts::stable_walking(&runs["seesaw-continuous-default"], 2800.0, scale),
            false,
        ),
        claim(
            "Qp walks the plain and falls on the seesaw, default learner",
            "1 m in about 300 steps on the plain; falls after about 30 on the seesaw",
            verdicts::qp_transfer(&walk("qp-default-plain")?, &walk("qp-default-seesaw")?),
            false,
        ),
        claim(
            "The seesaw from Qp is stable earlier than from scratch, default learner",
            "faster from Qp",
            verdicts::earlier(&runs["seesaw-from-qp-default"], &runs["seesaw-continuous-default"]),
            false,
        ),
        claim(
            "Qp' still walks the plain, default learner",
            "nothing forgotten",
            verdicts::qp_prime_walks(&walk("qp-prime-default-plain")?),
            false,
        ),
        control(
            "The scripted gait alone falls",
            verdicts::open_loop_falls(&runs["plain-continuous"]),
        ),
        control(
            "A random policy does not balance on one leg",
            verdicts::random_balance_falls(&runs["balance"]),
        ),
    ])
}

/// The CPU and core count of this machine.
/// The CPU's model and the cores: the machine a measurement was made on.
pub(crate) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores")
}

pub(super) fn report_text(
    args: &ReproduceArgs,
    design: Option<&Path>,
    figures: &[Figure],
    clips: &[String],
    rows: &[Row],
    elapsed: f64,
    training_s: f64,
) -> String {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut text = format!(
        "# Reproduction of Hwang, Lin, Li (2015), simulation section\n\n\
         **{}.**\n\n\
         {} per training, episodes scaled by {} (1: the paper's 1000 and 3000), on {}. \
         The trainings took {:.0} s of one core per seed, summed over seeds and over every \
         invocation that worked on them (about {:.1} h of wall time on {} threads); this \
         invocation ran {:.0} s.\n\n\
         The walking trainings use {}.\n\n\
         A claim needs learning: an untrained table fails it. A control holds without \
         learning and shows what the claims are measured against.\n\n\
         ## At a glance\n\n{}",
        headline(rows),
        plots::seeds(args.seeds),
        args.episodes_scale,
        machine(),
        training_s,
        training_s / threads as f64 / 3600.0,
        threads,
        elapsed,
        design.map_or("the default design".to_string(), |path| format!(
            "the design `{}` (`--walk-config`)",
            path.display()
        )),
        glance_table(rows)
    );
    let sections = [
        ("Claims, with the paper's parameters", true, true),
        (
            "Claims, with the default learner (not the paper's: see `biped train --learner default`, crates/learner/presets/default.toml)",
            true,
            false,
        ),
        ("Controls", false, true),
    ];
    for (title, needs_learning, paper_parameters) in sections {
        let keep =
            |r: &&Row| r.needs_learning == needs_learning && r.paper_parameters == paper_parameters;
        text += &format!(
            "\n## {title}\n\n| claim | paper | ours (mean ± spread over seeds) | verdict |\n|---|---|---|---|\n"
        );
        for row in rows.iter().filter(keep) {
            let verdict = match row.verdict.outcome {
                Outcome::Holds => row.verdict_word().to_string(),
                _ => format!("{}: {}", row.verdict_word(), row.verdict.criterion),
            };
            text += &format!(
                "| {} | {} | {} | {verdict} |\n",
                row.claim, row.paper, row.verdict.ours
            );
        }
    }
    if !clips.is_empty() {
        text += &format!(
            "\n## Clips\n\nQp (the plain's table, seed 0) walking greedily for {} actions: {}.\n",
            args.clip_actions,
            clips
                .iter()
                .map(|c| format!("[{c}]({c})"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    text += "\n## Figures\n\n";
    for figure in figures {
        text += &format!(
            "### Figure {}\n\n![Figure {}]({})\n\n{}\n\n",
            figure.number, figure.number, figure.file, figure.reading
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::GLANCE_HEADER;

    /// The README's results table, between its two markers.
    fn readme_table() -> Vec<&'static str> {
        let readme = include_str!("../../README.md");
        let start = readme
            .find("<!-- results: biped reproduce -->")
            .expect("the README marks its results table");
        let end = readme[start..]
            .find("<!-- end of results -->")
            .expect("the README ends its results table")
            + start;
        readme[start..end]
            .lines()
            .filter(|l| l.starts_with('|'))
            .collect()
    }

    #[test]
    fn the_readmes_results_table_is_the_one_a_report_writes() {
        let table = readme_table();
        let header: Vec<&str> = GLANCE_HEADER.lines().collect();
        assert_eq!(table[..2], header[..], "the README's header");
        assert!(table.len() > 2, "no rows");
        let columns = header[0].matches('|').count();
        for row in &table[2..] {
            assert_eq!(row.matches('|').count(), columns, "{row}");
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            assert!(
                ["paper's", "default", "control"].contains(&cells[2]),
                "{row}"
            );
            assert!(
                [
                    "reproduced",
                    "not reproduced",
                    "holds",
                    "does not hold",
                    "too few seeds"
                ]
                .contains(&cells[5]),
                "{row}"
            );
        }
    }
}
