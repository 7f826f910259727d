//! `biped lab robustness`: a saved table on robots unlike the model it was
//! learned on. Each cell of a grid changes one thing ([`bioloid::Perturbation`], or
//! the payload) and walks the table a few seeded episodes; falls, distance
//! and stay per cell go to `robustness.json` and a heat map,
//! `robustness.png`.

use crate::cli::{check_epsilon, print, write_text};
use crate::plots::{png, register_font};
use crate::train::scenario_for;
use anyhow::{bail, Context, Result};
use bioloid::RobotConfig;
use learner::config::TrainConfig;
use learner::episode::{EpisodeRecord, Policy};
use learner::qfile::QFile;
use learner::record::Metrics;
use learner::train::run_policy;
use learner::walk::WalkMetrics;
use learner::QTable;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Options of `biped lab robustness`.
#[derive(clap::Args)]
pub struct RobustnessArgs {
    /// Q-table files written by `biped train` (qtables/seed-NNNN.json),
    /// comma-separated or repeated.
    #[arg(long, value_delimiter = ',', required = true)]
    q: Vec<PathBuf>,
    /// Directory of `robustness.json` and `robustness.png` (created); for
    /// several tables, one `table-K` directory each and `summary.md` and
    /// `summary.json` beside them.
    #[arg(long)]
    out: PathBuf,
    /// A TOML grid (`[[row]]` tables of `perturbation` and `values`; see
    /// docs/LAB.md). Default: the built-in grid.
    #[arg(long)]
    grid: Option<PathBuf>,
    /// Episodes per cell whose robot has random parts (drawn masses, gains
    /// or noise) or whose walk has random actions; episode k draws with
    /// seed `--seed` + k. Any other cell walks once: a greedy walk on it is
    /// the same every time.
    #[arg(long, default_value_t = 3)]
    episodes: usize,
    /// Actions per episode (default: the table's).
    #[arg(long)]
    steps: Option<usize>,
    /// Probability of a random action in each decision (0: greedy).
    #[arg(long, default_value_t = 0.0)]
    epsilon: f64,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: every core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Machine-readable output (JSON on stdout).
    #[arg(long)]
    json: bool,
}

/// A grid: rows of one perturbation each, a cell per value, every other
/// setting the table's own.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// The rows, in the figure's order.
    pub row: Vec<GridRow>,
}

/// One row of a [`Grid`].
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridRow {
    /// A field of `[robot.perturb]` ([`bioloid::PERTURBATIONS`]) or `payload_kg`.
    pub perturbation: String,
    /// Its values, one cell each.
    pub values: Vec<f64>,
}

/// The perturbations drawn from a seed: a cell of them walks
/// `--episodes` robots, each drawn anew.
const RANDOM_PARTS: [&str; 3] = ["link_mass_jitter", "fsr_gain_jitter", "fsr_noise_n"];

/// The payload, the one row that is a `[robot]` setting, not a perturbation.
const PAYLOAD: &str = "payload_kg";

impl Grid {
    /// The built-in grid: the masses +-10% (all, and each link its own
    /// draw), the paper's 0.2 kg payload, friction 0.6 to 1.4, the force
    /// sensors' gains +-20% (each its own draw), offset and noise, servo
    /// play, sensor latency to 30 ms, the ground tilted +-1 degree.
    pub fn built_in() -> Grid {
        let row = |perturbation: &str, values: &[f64]| GridRow {
            perturbation: perturbation.into(),
            values: values.to_vec(),
        };
        Grid {
            row: vec![
                row("mass_scale", &[0.9, 0.95, 1.05, 1.1]),
                row("link_mass_jitter", &[0.05, 0.1]),
                row(PAYLOAD, &[0.1, 0.2]),
                row("friction_scale", &[0.6, 0.8, 1.2, 1.4]),
                row("fsr_gain_jitter", &[0.1, 0.2]),
                row("fsr_offset_n", &[-0.5, -0.25, 0.25, 0.5]),
                row("fsr_noise_n", &[0.1, 0.25, 0.5]),
                row("servo_backlash_deg", &[0.5, 1.0, 2.0]),
                row("sensor_latency_ms", &[8.0, 16.0, 32.0]),
                row("tilt_deg", &[-1.0, -0.5, 0.5, 1.0]),
            ],
        }
    }

    /// Reads a grid file, every row checked.
    ///
    /// # Errors
    /// An unreadable or malformed file, an unknown perturbation, an empty
    /// row or a value out of its range, named with the file.
    pub fn load(path: &Path) -> Result<Grid> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let grid: Grid = toml::from_str(&text).with_context(|| path.display().to_string())?;
        grid.validate(&RobotConfig::default())
            .with_context(|| path.display().to_string())?;
        Ok(grid)
    }

    /// Checks that every cell can be built on a robot of `base`.
    ///
    /// # Errors
    /// The first row or cell that cannot.
    pub fn validate(&self, base: &RobotConfig) -> Result<()> {
        if self.row.is_empty() {
            bail!("a grid needs at least one [[row]]");
        }
        for (k, row) in self.row.iter().enumerate() {
            if row.values.is_empty() {
                bail!(
                    "row {} ({}): expected at least one value",
                    k + 1,
                    row.perturbation
                );
            }
            for &value in &row.values {
                perturbed(base, &row.perturbation, value, 0)
                    .with_context(|| format!("row {} ({})", k + 1, row.perturbation))?;
            }
        }
        Ok(())
    }
}

/// `base` with `name` set to `value` and the random parts drawn from `seed`.
fn perturbed(base: &RobotConfig, name: &str, value: f64, seed: u64) -> Result<RobotConfig> {
    let mut config = base.clone();
    config.perturb.seed = seed;
    if name == PAYLOAD {
        config.payload_kg = value;
    } else {
        config.perturb.set(name, value)?;
    }
    config.validate()?;
    Ok(config)
}

/// What one cell's episodes did.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// The perturbation of the row.
    pub perturbation: String,
    /// Its value in this cell.
    pub value: f64,
    /// Episodes walked.
    pub episodes: usize,
    /// Of them, those that fell.
    pub falls: usize,
    /// Mean forward distance per episode (m, ground truth).
    pub distance_m: f64,
    /// Mean share of each learned phase's actions spent in its ideal region
    /// after reaching it ([`Metrics::stay_fraction`]).
    pub stay_fraction: f64,
}

/// `biped lab robustness`.
pub fn robustness(args: &RobustnessArgs) -> Result<()> {
    let grid = match &args.grid {
        Some(path) => Grid::load(path)?,
        None => Grid::built_in(),
    };
    if args.episodes == 0 {
        bail!("--episodes 0: expected at least one episode per cell");
    }
    if args.steps == Some(0) {
        bail!("--steps 0: expected at least one action");
    }
    check_epsilon(args.epsilon)?;
    if args.q.is_empty() {
        bail!("--q: expected at least one table");
    }
    // Every table read and its grid checked before any is walked.
    let tables: Vec<(TrainConfig, QTable)> = args
        .q
        .iter()
        .map(|q| {
            let file = QFile::load_any(q)?;
            let mut config = file.config.clone();
            if let Some(steps) = args.steps {
                config.max_steps = steps;
            }
            config.validate()?;
            grid.validate(&config.robot)?;
            Ok((config, file.table()))
        })
        .collect::<Result<_>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let mut reports = Vec::new();
    for (k, (q, (config, table))) in args.q.iter().zip(&tables).enumerate() {
        let out = match args.q.len() {
            1 => args.out.clone(),
            _ => args.out.join(format!("table-{}", k + 1)),
        };
        let cells = pool.install(|| map_cells(args, config, table, &grid))?;
        std::fs::create_dir_all(&out).with_context(|| out.display().to_string())?;
        let report = Report::of(args, q, &cells);
        write_text(
            &out.join("robustness.json"),
            &serde_json::to_string_pretty(&report)?,
        )?;
        heat_map(&out.join("robustness.png"), &report)?;
        reports.push(report);
    }
    let (json, text) = match reports.as_slice() {
        [one] => (serde_json::to_value(one)?, one.text()),
        all => {
            let summary = Summary::of(all);
            let markdown = summary.markdown();
            write_text(
                &args.out.join("summary.json"),
                &serde_json::to_string_pretty(&summary)?,
            )?;
            write_text(&args.out.join("summary.md"), &markdown)?;
            (serde_json::to_value(&summary)?, markdown)
        }
    };
    print(args.json, &json, || text);
    Ok(())
}

/// Walks `table` (of a run with `config`) on every cell of `grid`, the
/// nominal robot first.
fn map_cells(
    args: &RobustnessArgs,
    config: &TrainConfig,
    table: &QTable,
    grid: &Grid,
) -> Result<Vec<Cell>> {
    let policy = if args.epsilon > 0.0 {
        Policy::Explore {
            epsilon: args.epsilon,
        }
    } else {
        Policy::Greedy
    };
    // The table's robot as it is, then every cell; a greedy walk on a
    // robot without random parts is the same every time, so it runs once.
    let episodes_of = |name: &str| {
        if args.epsilon == 0.0 && !RANDOM_PARTS.contains(&name) {
            1
        } else {
            args.episodes
        }
    };
    let mut jobs = vec![("nominal".to_string(), 0.0)];
    for row in &grid.row {
        jobs.extend(row.values.iter().map(|&v| (row.perturbation.clone(), v)));
    }
    let total: usize = jobs.iter().map(|(name, _)| episodes_of(name)).sum();
    let bar = indicatif::ProgressBar::new(total as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("robustness {bar:40} {pos}/{len} episodes ({eta})")
    {
        bar.set_style(style);
    }
    let cells = jobs
        .par_iter()
        .map(|(name, value)| {
            let mut records: Vec<EpisodeRecord> = Vec::new();
            for k in 0..episodes_of(name) {
                let mut cell = config.clone();
                let seed = args.seed + k as u64;
                if name != "nominal" {
                    cell.robot = perturbed(&config.robot, name, *value, seed)?;
                }
                let task = scenario_for(&cell)?;
                records.extend(run_policy(
                    &task,
                    table,
                    policy,
                    &cell,
                    seed,
                    k..k + 1,
                    false,
                )?);
                bar.inc(1);
            }
            let metrics = Metrics::of(&records, config.max_steps);
            Ok(Cell {
                perturbation: name.clone(),
                value: *value,
                episodes: records.len(),
                falls: metrics.falls,
                distance_m: WalkMetrics::of(&records).map_or(0.0, |w| w.distance_m),
                stay_fraction: metrics.stay_fraction,
            })
        })
        .collect::<Result<Vec<Cell>>>();
    bar.finish_and_clear();
    cells
}

/// Several tables' maps in one table: each its cells without a fall,
/// holding, and its worst cell, and the totals.
#[derive(Serialize)]
struct Summary {
    tables: Vec<SummaryRow>,
    cells: usize,
    cells_without_fall: usize,
    cells_holding: usize,
}

/// One table's line of a [`Summary`].
#[derive(Serialize)]
struct SummaryRow {
    q: PathBuf,
    cells: usize,
    cells_without_fall: usize,
    cells_holding: usize,
    worst: Cell,
}

impl Summary {
    fn of(reports: &[Report]) -> Summary {
        let tables: Vec<SummaryRow> = reports
            .iter()
            .map(|r| SummaryRow {
                q: r.q.clone(),
                cells: r.cells,
                cells_without_fall: r.cells_without_fall,
                cells_holding: r.cells_holding,
                worst: r.worst.clone(),
            })
            .collect();
        Summary {
            cells: tables.iter().map(|t| t.cells).sum(),
            cells_without_fall: tables.iter().map(|t| t.cells_without_fall).sum(),
            cells_holding: tables.iter().map(|t| t.cells_holding).sum(),
            tables,
        }
    }

    fn markdown(&self) -> String {
        let share = |n: usize| 100.0 * n as f64 / self.cells.max(1) as f64;
        let mut text = String::from(
            "| table | cells without a fall | holding (no fall, half the nominal distance) | worst cell |\n|---|---|---|---|\n",
        );
        for (k, t) in self.tables.iter().enumerate() {
            text += &format!(
                "| {} `{}` | {} of {} | {} | {} = {}: {} of {} fell, {:.2} m |\n",
                k + 1,
                t.q.display(),
                t.cells_without_fall,
                t.cells,
                t.cells_holding,
                t.worst.perturbation,
                t.worst.value,
                t.worst.falls,
                t.worst.episodes,
                t.worst.distance_m
            );
        }
        text += &format!(
            "| all | {} of {} ({:.0}%) | {} ({:.0}%) | |\n",
            self.cells_without_fall,
            self.cells,
            share(self.cells_without_fall),
            self.cells_holding,
            share(self.cells_holding)
        );
        text
    }
}

/// The share of the nominal distance a cell without a fall must walk to
/// count as holding.
const HOLDS_DISTANCE: f64 = 0.5;

/// The map and its summary.
#[derive(Serialize)]
struct Report {
    q: PathBuf,
    /// Episodes of a cell with random parts or random actions (the others
    /// walk once).
    episodes_per_cell: usize,
    epsilon: f64,
    first_seed: u64,
    /// Cells (the nominal one aside) in which no episode fell.
    cells_without_fall: usize,
    /// Of them, those that also walked at least [`HOLDS_DISTANCE`] of the
    /// nominal cell's distance: a table that stands still does not fall.
    cells_holding: usize,
    /// Cells, the nominal one aside.
    cells: usize,
    /// The cell with the most falls, the shortest distance among equals.
    worst: Cell,
    /// The nominal cell first, then the grid's rows in order.
    map: Vec<Cell>,
}

impl Report {
    fn of(args: &RobustnessArgs, q: &Path, cells: &[Cell]) -> Report {
        let perturbed = &cells[1..];
        let worst = perturbed
            .iter()
            .max_by(|a, b| {
                a.falls
                    .cmp(&b.falls)
                    .then(b.distance_m.total_cmp(&a.distance_m))
            })
            .unwrap_or(&cells[0])
            .clone();
        Report {
            q: q.to_path_buf(),
            episodes_per_cell: args.episodes,
            epsilon: args.epsilon,
            first_seed: args.seed,
            cells_without_fall: perturbed.iter().filter(|c| c.falls == 0).count(),
            cells_holding: perturbed.iter().filter(|c| holds(c, &cells[0])).count(),
            cells: perturbed.len(),
            worst,
            map: cells.to_vec(),
        }
    }

    fn text(&self) -> String {
        let mut text = format!(
            "{} of {} cells without a fall, {} of them walking at least half the nominal distance (up to {} episodes each); worst: {} = {} ({} of {} fell, {:.2} m)\n",
            self.cells_without_fall,
            self.cells,
            self.cells_holding,
            self.episodes_per_cell,
            self.worst.perturbation,
            self.worst.value,
            self.worst.falls,
            self.worst.episodes,
            self.worst.distance_m
        );
        for cell in &self.map {
            text += &format!(
                "{:>20} {:>6}  falls {}/{}  {:.2} m  stay {:.2}\n",
                cell.perturbation,
                cell.value,
                cell.falls,
                cell.episodes,
                cell.distance_m,
                cell.stay_fraction
            );
        }
        text
    }
}

/// True when `cell` did not fall and walked at least [`HOLDS_DISTANCE`] of
/// the `nominal` cell's distance.
fn holds(cell: &Cell, nominal: &Cell) -> bool {
    cell.falls == 0 && cell.distance_m >= HOLDS_DISTANCE * nominal.distance_m
}

/// The heat map: a row per perturbation, a cell per value, its colour the
/// share of its episodes that fell (green none, red all; amber for no fall
/// but less than half the nominal distance), its text the value, the falls
/// and the distance.
fn heat_map(path: &Path, report: &Report) -> Result<()> {
    let mut rows: Vec<(String, Vec<&Cell>)> = Vec::new();
    for cell in &report.map {
        match rows.last_mut() {
            Some((name, cells)) if *name == cell.perturbation => cells.push(cell),
            _ => rows.push((cell.perturbation.clone(), vec![cell])),
        }
    }
    let columns = rows.iter().map(|(_, c)| c.len()).max().unwrap_or(1);
    let (cell_w, cell_h, label_w, title_h) = (150, 44, 190, 50);
    let size = (
        (label_w + columns * cell_w + 20) as u32,
        (title_h + rows.len() * cell_h + 20) as u32,
    );
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, size).into_drawing_area();
        root.fill(&WHITE)?;
        root.draw(&Text::new(
            format!(
                "{}: {} of {} cells without a fall, {} walking (amber: stood), up to {} episodes each",
                report.q.display(),
                report.cells_without_fall,
                report.cells,
                report.cells_holding,
                report.episodes_per_cell
            ),
            (10, 15),
            ("sans-serif", 16),
        ))?;
        for (r, (name, cells)) in rows.iter().enumerate() {
            let y = (title_h + r * cell_h) as i32;
            root.draw(&Text::new(
                name.clone(),
                (10, y + cell_h as i32 / 2 - 7),
                ("sans-serif", 14),
            ))?;
            for (c, cell) in cells.iter().enumerate() {
                let x = (label_w + c * cell_w) as i32;
                let share = cell.falls as f64 / cell.episodes.max(1) as f64;
                let colour = if cell.falls == 0 && !holds(cell, &report.map[0]) {
                    RGBColor(240, 180, 60)
                } else {
                    RGBColor(
                        (90.0 + 165.0 * share) as u8,
                        (200.0 - 140.0 * share) as u8,
                        90,
                    )
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell_w as i32 - 4, y + cell_h as i32 - 4)],
                    colour.filled(),
                ))?;
                let text = format!(
                    "{}: {}/{} fell, {:.2} m",
                    cell.value, cell.falls, cell.episodes, cell.distance_m
                );
                root.draw(&Text::new(
                    text,
                    (x + 6, y + cell_h as i32 / 2 - 8),
                    ("sans-serif", 12),
                ))?;
            }
        }
        root.present()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> Result<Grid> {
        let grid: Grid = toml::from_str(text)?;
        grid.validate(&RobotConfig::default())?;
        Ok(grid)
    }

    fn cell(perturbation: &str, falls: usize, distance_m: f64) -> Cell {
        Cell {
            perturbation: perturbation.into(),
            value: 1.0,
            episodes: 3,
            falls,
            distance_m,
            stay_fraction: 0.3,
        }
    }

    #[test]
    fn a_cell_holds_only_without_a_fall_and_walking_half_the_nominal_distance() {
        let nominal = cell("nominal", 0, 0.6);
        assert!(holds(&cell("tilt_deg", 0, 0.3), &nominal));
        assert!(!holds(&cell("tilt_deg", 0, 0.29), &nominal), "stood");
        assert!(!holds(&cell("tilt_deg", 1, 0.6), &nominal), "fell");
        let args = RobustnessArgs {
            q: vec!["t.json".into()],
            out: "out".into(),
            grid: None,
            episodes: 3,
            steps: None,
            epsilon: 0.0,
            seed: 0,
            threads: None,
            json: false,
        };
        let map = [
            nominal,
            cell("fsr_offset_n", 0, 0.0),
            cell("friction_scale", 2, 0.1),
            cell("friction_scale", 0, 0.5),
        ];
        let report = Report::of(&args, Path::new("t.json"), &map);
        assert_eq!(
            (
                report.cells,
                report.cells_without_fall,
                report.cells_holding
            ),
            (3, 2, 1)
        );
        assert_eq!(
            (report.worst.perturbation.as_str(), report.worst.falls),
            ("friction_scale", 2)
        );
    }

    #[test]
    fn the_built_in_grid_is_valid_and_a_file_reads_in_order() {
        Grid::built_in().validate(&RobotConfig::default()).unwrap();
        let grid = parsed(
            "[[row]]\nperturbation = \"tilt_deg\"\nvalues = [1.0]\n[[row]]\nperturbation = \"payload_kg\"\nvalues = [0.2, 0.4]\n",
        )
        .unwrap();
        let names: Vec<&str> = grid.row.iter().map(|r| r.perturbation.as_str()).collect();
        assert_eq!(names, ["tilt_deg", "payload_kg"]);
    }

    #[test]
    fn a_bad_grid_is_refused_naming_what_is_wrong() {
        for (text, named) in [
            (
                "[[row]]\nperturbation = \"mass\"\nvalues = [1.0]\n",
                "`mass`",
            ),
            (
                "[[row]]\nperturbation = \"friction_scale\"\nvalues = [0.0]\n",
                "friction_scale",
            ),
            (
                "[[row]]\nperturbation = \"mass_scale\"\nvalues = [-1.0]\n",
                "mass_scale",
            ),
            (
                "[[row]]\nperturbation = \"payload_kg\"\nvalues = [-0.1]\n",
                "payload_kg",
            ),
            (
                "[[row]]\nperturbation = \"tilt_deg\"\nvalues = []\n",
                "at least one value",
            ),
            ("row = []\n", "at least one [[row]]"),
            (
                "[[row]]\nperturbation = \"tilt_deg\"\nvalue = [1.0]\n",
                "value",
            ),
        ] {
            let error = format!("{:#}", parsed(text).unwrap_err());
            assert!(error.contains(named), "{text}: {error}");
        }
    }
}
