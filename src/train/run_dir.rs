//! A run's directory: its configuration, each seed's checkpoint and
//! table, and the check that `--resume` meets the same parameters.

use anyhow::{bail, Context, Result};
use learner::config::TrainConfig;
use learner::episode::EpisodeRecord;
use learner::qfile::{write_atomic, QFile};
use learner::task::Task;
use learner::train::GreedyCheck;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::PathBuf;

/// What a seed's checkpoint file holds.
#[derive(Serialize, Deserialize)]
pub(super) struct Checkpoint {
    pub(super) qtable: QFile,
    pub(super) records: Vec<EpisodeRecord>,
    /// The random policy on the last window's episodes, once learning is done.
    pub(super) random: Option<Vec<EpisodeRecord>>,
    /// The walking gait without balance actions on the same episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) open_loop: Option<Vec<EpisodeRecord>>,
    /// Walking: the greedy checks so far.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) greedy: Vec<GreedyCheck>,
    /// Wall time spent on this seed (s), summed over every invocation
    /// that learned or ran its baselines.
    #[serde(default)]
    pub(super) seconds: f64,
}

/// The files of a run directory.
pub(super) struct RunDir(pub(super) PathBuf);

impl RunDir {
    pub(super) fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }
    pub(super) fn checkpoint(&self, seed: u64) -> PathBuf {
        self.0
            .join("checkpoints")
            .join(format!("seed-{seed:04}.json"))
    }
    pub(super) fn qtable(&self, seed: u64) -> PathBuf {
        self.0.join("qtables").join(format!("seed-{seed:04}.json"))
    }
    pub(super) fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Creates the directory for a new run, or checks that `--resume` meets
    /// the same configuration.
    pub(super) fn prepare(&self, config: &TrainConfig, resume: bool) -> Result<()> {
        let stored = self.config();
        if stored.exists() {
            if !resume {
                bail!(
                    "{} holds a run already: pass --resume to continue it, or choose another --out",
                    self.0.display()
                );
            }
            let text = std::fs::read_to_string(&stored)
                .with_context(|| format!("reading {}", stored.display()))?;
            let unreadable = |e: toml::de::Error| anyhow::anyhow!("{}: {e}", stored.display());
            let mut table: toml::Table = toml::from_str(&text).map_err(unreadable)?;
            learner::config::upgrade(&mut table);
            let mut before: TrainConfig = table.try_into().map_err(unreadable)?;
            // Named by today's presets, as the resolved configuration is:
            // a preset changed since the run began makes both `custom`.
            before.learner = learner::config::Learner::renaming(before.learner, &before);
            if &before != config {
                let differing = differing_fields(&before, config);
                bail!(
                    "{}: the run was started with other parameters ({}); resume it with the same ones, or choose another --out",
                    stored.display(),
                    differing.join(", ")
                );
            }
        } else if !resume
            && self.0.exists()
            && std::fs::read_dir(&self.0)
                .with_context(|| format!("reading {}", self.0.display()))?
                .next()
                .is_some()
        {
            bail!(
                "{} exists and is not empty: choose another --out",
                self.0.display()
            );
        }
        for dir in ["checkpoints", "qtables"] {
            std::fs::create_dir_all(self.0.join(dir))
                .with_context(|| format!("creating {}", self.0.join(dir).display()))?;
        }
        if stored.exists() {
            // The same parameters: left alone, so that the processes
            // learning a run's seeds apart (`--only-seed`) never write it
            // at once.
            return Ok(());
        }
        let text = toml::to_string(config).context("serialising the configuration")?;
        write_atomic(&stored, text.as_bytes())
            .with_context(|| format!("writing {}", stored.display()))
    }

    pub(super) fn load_checkpoint<S>(
        &self,
        seed: u64,
        scenario: &Task<S>,
    ) -> Result<Option<Checkpoint>> {
        let path = self.checkpoint(seed);
        if !path.exists() {
            return Ok(None);
        }
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {name}"))?;
        let mut value: Value = serde_json::from_str(&text).with_context(|| {
            format!("{name}: not a complete checkpoint (truncated or corrupt?)")
        })?;
        let table = value
            .get_mut("qtable")
            .map(Value::take)
            .with_context(|| format!("{name}: no `qtable`"))?;
        let qtable = QFile::parse(&table.to_string(), &name, &scenario.encoder())?;
        let records = serde_json::from_value(value["records"].take());
        let random = serde_json::from_value(value["random"].take());
        let open_loop = serde_json::from_value(value["open_loop"].take());
        let greedy = match value["greedy"].take() {
            Value::Null => Ok(Vec::new()),
            checks => serde_json::from_value(checks),
        };
        let seconds = value["seconds"].as_f64().unwrap_or(0.0);
        let (Ok(records), Ok(random), Ok(open_loop), Ok(greedy)) =
            (records, random, open_loop, greedy)
        else {
            bail!("{name}: not a complete checkpoint (its episodes are unreadable)");
        };
        Ok(Some(Checkpoint {
            qtable,
            records,
            random,
            open_loop,
            greedy,
            seconds,
        }))
    }

    pub(super) fn save_checkpoint(&self, checkpoint: &Checkpoint) -> Result<()> {
        let path = self.checkpoint(checkpoint.qtable.seed);
        let text = serde_json::to_string(checkpoint)?;
        write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
    }
}

/// The fields in which two configurations (or any two values of one
/// serialisable type) differ, each as `path: then, now`.
pub(crate) fn differing_fields<T: Serialize>(a: &T, b: &T) -> Vec<String> {
    let (a, b) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let mut fields = Vec::new();
    pub(super) fn walk(prefix: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                // Keys of either side: a table one side lacks differs too.
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for key in keys {
                    let name = if prefix.is_empty() {
                        key.clone()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    let missing = Value::Null;
                    let (then, now) = (x.get(key), y.get(key));
                    walk(
                        &name,
                        then.unwrap_or(&missing),
                        now.unwrap_or(&missing),
                        out,
                    );
                }
            }
            _ if a != b => out.push(format!("{prefix}: {a} then, {b} now")),
            _ => {}
        }
    }
    walk("", &a, &b, &mut fields);
    fields
}

#[cfg(test)]
mod tests {
    use super::differing_fields;

    #[test]
    fn a_table_on_one_side_only_is_named() {
        let a = serde_json::json!({"alpha": 0.9});
        let b = serde_json::json!({"alpha": 0.9, "randomize": {"tilt_deg": 0.0}});
        assert_eq!(
            differing_fields(&a, &b),
            ["randomize: null then, {\"tilt_deg\":0.0} now"]
        );
        assert_eq!(
            differing_fields(&b, &a),
            ["randomize: {\"tilt_deg\":0.0} then, null now"]
        );
        assert!(differing_fields(&a, &a).is_empty());
    }
}
