//! The Q-table file: JSON that records, beside the values, the state and
//! action spaces and the configuration they were learned with, and a
//! checksum of the values.
//!
//! ```json
//! { "format": "biped-qtable", "version": 1, "scenario": "balance",
//!   "state_space": { "grid": 10, "phases": 1, "states": 101 },
//!   "action_space": { "actions": 24, "angles_deg": [[0, 13, 0, -20, 0, 0, 0], ...] },
//!   "seed": 0, "episodes": 1000, "config": { ...the resolved config.toml... },
//!   "values": [[...24 numbers...], ...101 rows...],
//!   "checksum": "fnv1a64:0123456789abcdef" }
//! ```
//!
//! Rows are states (row-major labels `row * 10 + column` per phase, the
//! fallen state last), columns the actions in `angles_deg` order. The
//! checksum is FNV-1a (64 bits) over the values' little-endian IEEE bytes,
//! row by row. Numbers are written so that they read back bit for bit.

use crate::config::{Scenario, TrainConfig};
use crate::{QTable, StateEncoder, GRID};
use bioloid::actions::{self, ActionAngles};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of every Q-table file.
pub const FORMAT: &str = "biped-qtable";
/// The format version this code writes and reads.
pub const VERSION: u32 = 1;

/// The state space a table was learned on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSpace {
    /// Labels along each axis of the sole.
    pub grid: usize,
    /// Learned gait phases.
    pub phases: usize,
    /// Classes of the ZMP's motion each label is split into (1, the
    /// paper's, is not written).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub motions: usize,
    /// Rows of the table.
    pub states: usize,
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

impl StateSpace {
    /// The space of an encoder.
    pub fn of(encoder: &StateEncoder) -> StateSpace {
        StateSpace {
            grid: GRID,
            phases: encoder.phases,
            motions: encoder.motions,
            states: encoder.state_count(),
        }
    }
}

/// The action space a table was learned on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionSpace {
    /// Columns of the table.
    pub actions: usize,
    /// Each action's relative angles for a right-foot stance (degrees).
    pub angles_deg: Vec<ActionAngles>,
}

impl ActionSpace {
    /// The 24 joint actions at `grain`'s levels.
    pub fn of(grain: &crate::config::Grain) -> ActionSpace {
        let table = grain.actions();
        ActionSpace {
            actions: table.len(),
            angles_deg: table.iter().map(|a| a.angles_deg).collect(),
        }
    }
}

/// A Q-table with what it was learned on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The task.
    pub scenario: Scenario,
    /// The states.
    pub state_space: StateSpace,
    /// The actions.
    pub action_space: ActionSpace,
    /// The seed of the run.
    pub seed: u64,
    /// Episodes learned.
    pub episodes: usize,
    /// The configuration of the run.
    pub config: TrainConfig,
    /// The values, one row per state.
    pub values: Vec<Vec<f64>>,
    /// How often each entry was updated, when any was (a learned table;
    /// what a visit-count learning rate resumes from).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visits: Option<Vec<Vec<u32>>>,
    /// The actions' ZMP shifts learned, when the run values fresh entries
    /// by them ([`crate::model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<crate::model::ActionEffects>,
    /// Each entry's learned chance of a fall before the episode ends, when
    /// the run charges a phase's end by it ([`QTable::fall_risk`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_risk: Option<Vec<Vec<f64>>>,
    /// See the module documentation.
    pub checksum: String,
}

/// Why a Q-table file was refused.
#[derive(Debug, thiserror::Error)]
pub enum QFileError {
    /// It could not be read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It is not a readable Q-table file.
    #[error("{path}: not a Q-table file this version reads (truncated or corrupt, or of another version?): {detail}")]
    Malformed {
        /// The file.
        path: String,
        /// What the parser said.
        detail: String,
    },
    /// It is a Q-table file, but not one this code can use.
    #[error("{path}: {detail}")]
    Incompatible {
        /// The file.
        path: String,
        /// What differs.
        detail: String,
    },
}

/// Whether `rows` holds `n` rows of `m` items each.
fn is_grid<T>(rows: &[Vec<T>], n: usize, m: usize) -> bool {
    rows.len() == n && rows.iter().all(|row| row.len() == m)
}

/// FNV-1a over the values' little-endian bytes, row by row, then the
/// visit counts', the action effects' and the fall risks' (when the file
/// has them).
pub fn checksum(
    values: &[Vec<f64>],
    visits: Option<&[Vec<u32>]>,
    effects: Option<&crate::model::ActionEffects>,
    fall_risk: Option<&[Vec<f64>]>,
) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let counts = visits.into_iter().flatten().flatten();
    let shifts = effects
        .into_iter()
        .flat_map(|e| e.sums.iter().flatten().flatten());
    let risks = fall_risk.into_iter().flatten().flatten();
    for byte in values
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .chain(counts.flat_map(|n| n.to_le_bytes()))
        .chain(shifts.flat_map(|x| x.to_le_bytes()))
        .chain(risks.flat_map(|x| x.to_le_bytes()))
    {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{hash:016x}")
}

impl QFile {
    /// Wraps a learned table.
    pub fn new(
        table: &QTable,
        encoder: &StateEncoder,
        config: &TrainConfig,
        seed: u64,
        episodes: usize,
    ) -> QFile {
        let values: Vec<Vec<f64>> = table
            .values
            .rows()
            .into_iter()
            .map(|r| r.to_vec())
            .collect();
        let visits: Option<Vec<Vec<u32>>> = table.visits.iter().any(|&n| n > 0).then(|| {
            table
                .visits
                .rows()
                .into_iter()
                .map(|r| r.to_vec())
                .collect()
        });
        let fall_risk: Option<Vec<Vec<f64>>> = table
            .fall_risk
            .as_ref()
            .map(|risks| risks.rows().into_iter().map(|r| r.to_vec()).collect());
        QFile {
            format: FORMAT.into(),
            version: VERSION,
            scenario: config.scenario,
            state_space: StateSpace::of(encoder),
            action_space: ActionSpace::of(&config.grain),
            seed,
            episodes,
            config: config.clone(),
            checksum: checksum(
                &values,
                visits.as_deref(),
                table.effects.as_ref(),
                fall_risk.as_deref(),
            ),
            values,
            visits,
            effects: table.effects.clone(),
            fall_risk,
        }
    }

    /// The table.
    pub fn table(&self) -> QTable {
        let (rows, columns) = (self.values.len(), self.action_space.actions);
        let flat: Vec<f64> = self.values.iter().flatten().copied().collect();
        let visits = match &self.visits {
            Some(rows) => rows.iter().flatten().copied().collect(),
            None => vec![0; rows * columns],
        };
        QTable {
            values: ndarray::Array2::from_shape_vec((rows, columns), flat)
                .expect("checked by `parse`"),
            visits: ndarray::Array2::from_shape_vec((rows, columns), visits)
                .expect("checked by `parse`"),
            effects: self.effects.clone(),
            shield_visits: self.config.shield_visits,
            fall_risk: self.fall_risk.as_ref().map(|rows| {
                let flat = rows.iter().flatten().copied().collect();
                ndarray::Array2::from_shape_vec((rows.len(), columns), flat)
                    .expect("checked by `parse`")
            }),
        }
    }

    /// Parses and checks a file's text against the spaces this code uses
    /// for `encoder`'s scenario.
    ///
    /// # Errors
    /// Malformed JSON, another format or version, other spaces, rows of the
    /// wrong length, or a checksum that does not match.
    pub fn parse(text: &str, path: &str, encoder: &StateEncoder) -> Result<QFile, QFileError> {
        let malformed = |detail: String| QFileError::Malformed {
            path: path.into(),
            detail,
        };
        let incompatible = |detail: String| QFileError::Incompatible {
            path: path.into(),
            detail,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| malformed(e.to_string()))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(incompatible(format!(
                    "format is {other:?}, expected \"{FORMAT}\""
                )))
            }
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(VERSION) => {}
            other => {
                return Err(incompatible(format!(
                    "version {other:?}, this build reads version {VERSION}"
                )))
            }
        }
        let mut value = value;
        upgrade(&mut value);
        let file: QFile = serde_json::from_value(value).map_err(|e| malformed(e.to_string()))?;
        let states = StateSpace::of(encoder);
        if file.state_space != states {
            return Err(incompatible(format!(
                "state space {:?}, expected {states:?}",
                file.state_space
            )));
        }
        if file.action_space != ActionSpace::of(&file.config.grain) {
            return Err(incompatible(format!(
                "action space of {} actions with other angles than this build's {} joint actions at the file's grain.level_scale {:?}",
                file.action_space.actions,
                actions::ACTION_COUNT,
                file.config.grain.level_scale
            )));
        }
        let actions = file.action_space.actions;
        let shaped = |rows: usize, what: &str, of: &str, ok: bool| {
            ok.then_some(())
                .ok_or_else(|| malformed(format!("{what} are not {rows} rows of {actions} {of}")))
        };
        shaped(
            states.states,
            "values",
            "numbers",
            is_grid(&file.values, states.states, actions),
        )?;
        if let Some(visits) = &file.visits {
            shaped(
                states.states,
                "visits",
                "counts",
                is_grid(visits, states.states, actions),
            )?;
        }
        if let Some(effects) = &file.effects {
            shaped(
                states.phases,
                "effects",
                "shifts",
                is_grid(&effects.sums, states.phases, actions),
            )?;
        }
        if let Some(risks) = &file.fall_risk {
            shaped(
                states.states,
                "fall risks",
                "chances",
                is_grid(risks, states.states, actions),
            )?;
        }
        let sum = checksum(
            &file.values,
            file.visits.as_deref(),
            file.effects.as_ref(),
            file.fall_risk.as_deref(),
        );
        if sum != file.checksum {
            return Err(malformed(format!(
                "checksum {} does not match the values ({sum})",
                file.checksum
            )));
        }
        Ok(file)
    }

    /// Reads and checks a file (see [`QFile::parse`]).
    ///
    /// # Errors
    /// As [`QFile::parse`], or the file cannot be read.
    pub fn load(path: &Path, encoder: &StateEncoder) -> Result<QFile, QFileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| QFileError::Io {
            path: name.clone(),
            source,
        })?;
        QFile::parse(&text, &name, encoder)
    }

    /// Reads and checks a file against the spaces of the scenario its own
    /// configuration names (see [`QFile::parse`]).
    ///
    /// # Errors
    /// As [`QFile::load`].
    pub fn load_any(path: &Path) -> Result<QFile, QFileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| QFileError::Io {
            path: name.clone(),
            source,
        })?;
        let encoder = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|mut v| {
                upgrade(&mut v);
                serde_json::from_value::<TrainConfig>(v["config"].clone()).ok()
            })
            .map_or(StateEncoder::labels(1), |config| config.encoder());
        QFile::parse(&text, &name, &encoder)
    }

    /// Writes the file atomically.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), QFileError> {
        let text = serde_json::to_string(self).expect("a Q-table serialises");
        write_atomic(path, text.as_bytes()).map_err(|source| QFileError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

/// Brings a table file of an earlier version's configuration to today's
/// keys (as [`crate::config::upgrade`] does a TOML configuration).
fn upgrade(file: &mut serde_json::Value) {
    let Some(config) = file.get_mut("config").and_then(|c| c.as_object_mut()) else {
        return;
    };
    let moved = config
        .get_mut("gait")
        .and_then(serde_json::Value::as_object_mut)
        .and_then(|gait| gait.remove("phase_end"));
    if let Some(phase_end) = moved {
        config.entry("phase_end").or_insert(phase_end);
    }
}

/// Writes `bytes` to a temporary file beside `path` ([`temp_beside`]),
/// then renames it over `path`: a reader (or a run killed mid-write) sees
/// the old file or the new one, never half of one, and a failed write
/// leaves no temporary file behind.
///
/// # Errors
/// The file cannot be written or renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let temp = temp_beside(path)?;
    let mut file = std::fs::File::create(&temp)?;
    file.write_all(bytes)?;
    file.sync_all()?;
    drop(file);
    persist(temp, path)
}

/// Where a file on its way to `path` is written first: a fresh name in the
/// same directory (`.NAME.` then random characters, and `path`'s
/// extension, for writers that choose a format by it), so that the rename
/// that puts it in place stays on one file system and is atomic. The file
/// is removed when the returned path is dropped without [`persist`]. Every
/// file the project writes whole goes through it (`biped render`'s videos
/// too).
///
/// # Errors
/// `path` has no file name, or its directory does not exist.
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::TempPath> {
    use std::io::{Error, ErrorKind};
    let name = path
        .file_name()
        .ok_or_else(|| Error::new(ErrorKind::InvalidInput, "expected a file name"))?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::new(
            ErrorKind::NotFound,
            format!("the directory {} does not exist", dir.display()),
        ));
    }
    let suffix = path
        .extension()
        .map(|ext| format!(".{}", ext.to_string_lossy()))
        .unwrap_or_default();
    // 0o666 less the umask, as `File::create` makes a file (tempfile's
    // default, 0o600, would hide a run's outputs from the other users of a
    // shared cluster).
    use std::os::unix::fs::PermissionsExt;
    Ok(tempfile::Builder::new()
        .prefix(&format!(".{}.", name.to_string_lossy()))
        .suffix(&suffix)
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)?
        .into_temp_path())
}

/// Puts the temporary file `temp` ([`temp_beside`]) in place at `path`.
///
/// # Errors
/// The rename fails, naming both paths; the temporary file is removed then.
pub fn persist(temp: tempfile::TempPath, path: &Path) -> std::io::Result<()> {
    let moving = format!("moving {} to {}", temp.display(), path.display());
    temp.persist(path)
        .map_err(|e| std::io::Error::new(e.error.kind(), format!("{moving}: {}", e.error)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_written_whole_through_a_temporary_that_does_not_stay() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("table.json");
        let names = || -> Vec<String> {
            let mut names: Vec<_> = std::fs::read_dir(dir.path())
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            names
        };
        // A temporary beside the target keeps its extension and goes when
        // dropped.
        let temp = temp_beside(&target).unwrap();
        assert_eq!(temp.parent(), Some(dir.path()));
        assert_eq!(temp.extension().unwrap(), "json");
        assert!(temp
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(".table.json."));
        drop(temp);
        assert!(names().is_empty(), "{:?}", names());
        write_atomic(&target, b"[1]").unwrap();
        write_atomic(&target, b"[2]").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"[2]");
        assert_eq!(names(), ["table.json"]);
        // Readable by others, as a file `File::create` makes (umask 022).
        use std::os::unix::fs::PermissionsExt;
        let created = dir.path().join("created.json");
        std::fs::write(&created, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&target), mode(&created));
        std::fs::remove_file(&created).unwrap();
        // A directory that is not there is named.
        let missing = dir.path().join("nowhere").join("t.json");
        let error = write_atomic(&missing, b"x").unwrap_err().to_string();
        assert!(error.contains("nowhere"), "{error}");
    }
}
