//! The study's figures: episodes to stable and walking speed against the
//! slope (median and quartiles over the seeds, scratch beside transfer),
//! and the greedy walk of every run's tables on every terrain.

use super::report::{HeatRow, Spread, TerrainResult, HEAT_MAP_ACTIONS};
use super::Start;
use crate::plots::{category_at, png, register_font};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// The terrains in axis order: slopes by angle (the plain at 0), then the
/// seesaw and MJCF files, each at a position of its own.
fn axis_order(results: &[TerrainResult]) -> Vec<&TerrainResult> {
    let mut ordered: Vec<&TerrainResult> = results.iter().collect();
    ordered.sort_by(|a, b| match (a.angle_deg, b.angle_deg) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    ordered
}

fn colour(start: Start) -> RGBColor {
    match start {
        Start::Scratch => BLUE,
        Start::Transfer => RED,
    }
}

/// How [`spread_chart`] draws its measure.
struct Axes {
    title: &'static str,
    y_desc: &'static str,
    /// The y axis' top.
    top: f64,
    /// Where a quantile that is "never" is drawn (`None`: none is).
    never_at: Option<f64>,
    legend: SeriesLabelPosition,
}

/// Median and quartiles of one measure per terrain and start.
fn spread_chart(
    path: &Path,
    results: &[TerrainResult],
    measure: impl Fn(&super::report::RunResult) -> Spread,
    axes: Axes,
) -> Result<()> {
    let Axes {
        title,
        y_desc,
        top,
        never_at,
        legend,
    } = axes;
    png(path, |path| {
        register_font()?;
        let ordered = axis_order(results);
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = ordered.len() as f64;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n - 0.5, 0.0..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(ordered.len())
            .x_label_formatter(&|x| {
                category_at(*x)
                    .and_then(|k| ordered.get(k))
                    .map_or(String::new(), |t| t.label.clone())
            })
            .x_desc("terrain: slopes by their angle, then the others")
            .y_desc(y_desc)
            .draw()?;
        if let Some(never) = never_at {
            chart.draw_series([Text::new(
                "never",
                (-0.45, never + top * 0.01),
                ("sans-serif", 12),
            )])?;
            chart.draw_series(LineSeries::new(
                [(-0.5, never), (n - 0.5, never)],
                BLACK.mix(0.3),
            ))?;
        }
        for start in [Start::Scratch, Start::Transfer] {
            let offset = match start {
                Start::Scratch => -0.12,
                Start::Transfer => 0.12,
            };
            let mut labelled = false;
            for (k, terrain) in ordered.iter().enumerate() {
                let Some(run) = terrain.runs.iter().find(|r| r.start == start) else {
                    continue;
                };
                let s = measure(run);
                let place = |v: Option<f64>| v.or(never_at).unwrap_or(top);
                let x = k as f64 + offset;
                chart.draw_series([PathElement::new(
                    [(x, place(s.q1)), (x, place(s.q3))],
                    colour(start).stroke_width(2),
                )])?;
                let point = chart.draw_series([Circle::new(
                    (x, place(s.median)),
                    5,
                    colour(start).filled(),
                )])?;
                if !labelled {
                    labelled = true;
                    let c = colour(start);
                    point
                        .label(format!("from {}", start.name()))
                        .legend(move |(x, y)| Circle::new((x + 7, y), 5, c.filled()));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
        root.present()?;
        Ok(())
    })
}

/// Episodes to stable walking against the slope, from scratch and from
/// the transfer table.
pub(super) fn episodes_to_stable(
    path: &Path,
    results: &[TerrainResult],
    episodes: usize,
) -> Result<()> {
    spread_chart(
        path,
        results,
        |r| r.episodes_to_stable,
        Axes {
            title: "Episodes to stable walking (median, quartiles over seeds)",
            y_desc: "episodes to stable walking",
            top: episodes as f64 * 1.12,
            never_at: Some(episodes as f64 * 1.05),
            // Below the points: a run is rarely stable in its first episodes.
            legend: SeriesLabelPosition::LowerRight,
        },
    )
}

/// Walking speed of the last 100 episodes' walks without a fall.
pub(super) fn walking_speed(path: &Path, results: &[TerrainResult]) -> Result<()> {
    let top = results
        .iter()
        .flat_map(|t| &t.runs)
        .filter_map(|r| r.walking_speed_m_per_min.q3)
        .fold(1.0_f64, f64::max)
        * 1.2;
    spread_chart(
        path,
        results,
        |r| r.walking_speed_m_per_min,
        Axes {
            title: "Walking speed after learning (median, quartiles over seeds)",
            y_desc: "m/min, last 100 episodes' walks without a fall",
            top,
            never_at: None,
            legend: SeriesLabelPosition::UpperRight,
        },
    )
}

/// Rows every table (each seed of each run), columns the terrains, cells
/// the actions survived of 100 in a greedy walk.
pub(super) fn heat_map(path: &Path, runs: &[HeatRow], terrains: &[String]) -> Result<()> {
    let rows: Vec<(String, &Vec<usize>)> = runs
        .iter()
        .flat_map(|run| {
            run.per_seed_actions
                .iter()
                .zip(&run.seeds)
                .map(move |(cells, seed)| (format!("{} seed {seed}", run.tables), cells))
        })
        .collect();
    png(path, |path| {
        register_font()?;
        let height = 120 + 24 * rows.len().max(1) as u32;
        let root = BitMapBackend::new(path, (1000, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let (w, h) = (terrains.len().max(1) as f64, rows.len().max(1) as f64);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Each table walked greedily on each terrain: actions survived of {HEAT_MAP_ACTIONS}"),
                ("sans-serif", 16),
            )
            .margin(15)
            .x_label_area_size(30)
            .y_label_area_size(190)
            .build_cartesian_2d(0.0..w, 0.0..h)?;
        // Cells span [k, k + 1): their labels sit at the middles.
        let centre = |v: f64| category_at(v - 0.5);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(terrains.len() * 2 + 1)
            .y_labels(rows.len() * 2 + 1)
            .x_label_formatter(&|x| {
                centre(*x)
                    .and_then(|k| terrains.get(k).cloned())
                    .unwrap_or_default()
            })
            .y_label_formatter(&|y| {
                centre(*y)
                    .and_then(|k| rows.get(rows.len().checked_sub(1 + k)?))
                    .map_or(String::new(), |(name, _)| name.clone())
            })
            .draw()?;
        for (r, (_, cells)) in rows.iter().enumerate() {
            let y = h - 1.0 - r as f64;
            for (c, &value) in cells.iter().enumerate() {
                let x = c as f64;
                let share = value as f64 / HEAT_MAP_ACTIONS as f64;
                // Red (falls at once) to green (survives every action).
                let fill = RGBColor(
                    (220.0 * (1.0 - share)) as u8,
                    (180.0 * share + 40.0) as u8,
                    60,
                );
                chart.draw_series([Rectangle::new([(x, y), (x + 1.0, y + 1.0)], fill.filled())])?;
                chart.draw_series([Text::new(
                    value.to_string(),
                    (x + 0.45, y + 0.7),
                    ("sans-serif", 13).into_font().color(&WHITE),
                )])?;
            }
        }
        root.present()?;
        Ok(())
    })
}
