//! The study's report as Markdown: the terrains' table, the transfer verdicts and the heat map.

use super::*;

fn cell(value: Option<f64>, digits: usize) -> String {
    value.map_or("never".into(), |v| format!("{v:.digits$}"))
}

/// `report.md`.
pub(super) fn markdown(
    study: &Study,
    results: &[TerrainResult],
    heat: &[HeatRow],
    unfinished: &[Unfinished],
    seconds: f64,
) -> String {
    let config = &study.spec.config;
    let mut text = String::from("# Slope study\n\n");
    let _ = writeln!(
        text,
        "Walking on {} terrains, {} from scratch{}. Every run: {} episodes of at most {} actions, {} reward, alpha {}, gamma {}, exploration {} (temperature {}, epsilon {}), initial Q {}. Made by `biped study` on {}; {:.0} s of training summed over the tasks.\n",
        study.terrains.len(),
        crate::plots::seeds(config.seeds),
        study
            .spec
            .transfer_from
            .as_ref()
            .map_or(String::new(), |f| format!(
                " and from the table each seed learned on `{f}` (its exploration {})",
                match config.transfer_exploration {
                    learner::config::TransferExploration::Continue =>
                        "continuing eq. (5) from that table's episodes",
                    learner::config::TransferExploration::Restart => "restarting at episode 0",
                }
            )),
        config.episodes,
        config.max_steps,
        config.reward,
        config.alpha,
        config.gamma,
        serde_json::to_value(config.exploration)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default(),
        config.temperature,
        config.epsilon,
        config.initial_q,
        crate::reproduce::machine(),
        seconds
    );
    let gait = toml::to_string(&config.gait).unwrap_or_default();
    let _ = writeln!(
        text,
        "One gait for every terrain, so that they are compared on equal terms:\n\n```toml\n[gait]\n{}```\n",
        gait
    );
    text += "## Episodes to stable walking, and speed\n\n";
    text += "Episodes to stable walking: the first episode from which every later window of 100 fell at most twice, and the last window walked (median [quartiles] over the seeds; `never` where the seeds that never got there decide it).\n\n";
    text += "| terrain | start | stable seeds | episodes to stable | walking speed (m/min) | transfer verdict |\n|---|---|---|---|---|---|\n";
    for terrain in results {
        for run in &terrain.runs {
            let s = &run.episodes_to_stable;
            let v = &run.walking_speed_m_per_min;
            let verdict = match (&terrain.transfer_verdict, run.start) {
                (Some(verdict), Start::Transfer) => {
                    format!("{}: {}", verdict.outcome, verdict.reading)
                }
                _ => String::new(),
            };
            let _ = writeln!(
                text,
                "| {} | {} | {} of {} | {} [{}, {}] | {} [{}, {}] | {} |",
                terrain.label,
                run.start.name(),
                run.stable_seeds,
                run.per_seed.len(),
                cell(s.median, 0),
                cell(s.q1, 0),
                cell(s.q3, 0),
                cell(v.median, 2),
                cell(v.q1, 2),
                cell(v.q3, 2),
                verdict
            );
        }
    }
    text += "\n![episodes to stable](episodes_to_stable.png)\n\n![walking speed](walking_speed.png)\n\n";
    let _ = writeln!(
        text,
        "## Each table on each terrain\n\nActions survived of {HEAT_MAP_ACTIONS} in a greedy walk (median over the seeds' tables; a walk that reached the finish line counts as survived).\n"
    );
    let labels: Vec<String> = study.terrains.iter().map(|t| t.label()).collect();
    let _ = writeln!(
        text,
        "| tables | {} |\n|---|{}",
        labels.join(" | "),
        "---|".repeat(labels.len())
    );
    for row in heat {
        let cells: Vec<String> = row
            .median_actions
            .iter()
            .map(|v| v.map_or("-".into(), |v| format!("{v}")))
            .collect();
        let _ = writeln!(text, "| {} | {} |", row.tables, cells.join(" | "));
    }
    text += "\n![greedy walks](greedy_walks.png)\n";
    if !unfinished.is_empty() {
        let _ = writeln!(
            text,
            "\n## Tasks not finished\n\nRun `biped study` again with the same arguments to run them.\n"
        );
        for u in unfinished {
            let _ = writeln!(
                text,
                "- `{}`{}{}",
                u.task,
                u.slurm_job
                    .as_ref()
                    .map_or(String::new(), |j| format!(", Slurm job {j}")),
                u.log.as_ref().map_or(", never started".into(), |l| format!(
                    ", log `{}`",
                    l.display()
                ))
            );
            if !u.log_tail.is_empty() {
                let _ = writeln!(text, "\n  ```\n  {}\n  ```", u.log_tail.join("\n  "));
            }
        }
    }
    text
}
