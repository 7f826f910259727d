//! Learning curves: a measure per episode, smoothed, median and quartiles over seeds; and the greedy checks of a walk.

use super::{axis_label, draw_legend, png, register_font};
use anyhow::Result;
use learner::episode::EpisodeRecord;
use learner::train::GreedyCheck;
use plotters::prelude::*;
use std::path::Path;

/// Episodes of the moving average in the learning curve.
const SMOOTHING: usize = 20;

/// How one panel of [`learning_curve`] reads an episode (`max_steps` given).
pub type Measure = fn(&EpisodeRecord, usize) -> f64;

/// Actions until the ZMP first reached the ideal region (the step limit if never).
pub const TO_CENTER: (&str, Measure) = ("actions to reach the centre", |r, max_steps| {
    r.steps_to_center.unwrap_or(max_steps) as f64
});

/// 1 for an episode that ended in a fall.
pub const FELL: (&str, Measure) = ("falls (fraction of episodes)", |r, _| {
    if r.fell {
        1.0
    } else {
        0.0
    }
});

/// Actions taken before the episode ended.
pub const SURVIVED: (&str, Measure) = ("actions survived", |r, _| r.steps as f64);

/// Forward distance walked (m).
pub const DISTANCE: (&str, Measure) = ("walking distance (m)", |r, _| {
    r.walk.map_or(0.0, |w| w.distance_m)
});

/// The mean of each value and the `window - 1` before it (fewer at the
/// start): a learning curve's smoothing.
pub(crate) fn moving_mean(values: &[f64], window: usize) -> Vec<f64> {
    (0..values.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(window);
            values[from..=i].iter().sum::<f64>() / (i + 1 - from) as f64
        })
        .collect()
}

/// The learning curve: one panel per measure, each the mean over seeds of
/// its moving average and the range over seeds, against the episode.
pub fn learning_curve(
    path: &Path,
    title: &str,
    runs: &[&[EpisodeRecord]],
    max_steps: usize,
    measures: &[(&str, Measure)],
) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let height = 350 * measures.len() as u32;
        let root = BitMapBackend::new(path, (900, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((measures.len(), 1));
        let episodes = runs.iter().map(|r| r.len()).min().unwrap_or(0);
        let smooth = |values: Vec<f64>| moving_mean(&values, SMOOTHING);
        for (i, (area, &(label, value))) in areas.iter().zip(measures).enumerate() {
            let curves: Vec<Vec<f64>> = runs
                .iter()
                .map(|run| {
                    smooth(
                        run[..episodes]
                            .iter()
                            .map(|r| value(r, max_steps))
                            .collect(),
                    )
                })
                .collect();
            let at = |e: usize, f: fn(f64, f64) -> f64, init: f64| {
                curves.iter().map(|c| c[e]).fold(init, f)
            };
            let mean: Vec<(f64, f64)> = (0..episodes)
                .map(|e| {
                    (
                        e as f64,
                        curves.iter().map(|c| c[e]).sum::<f64>() / curves.len() as f64,
                    )
                })
                .collect();
            let top = curves.iter().flatten().fold(0.0f64, |m, &v| m.max(v));
            let y_max = if top > 0.0 { top * 1.05 } else { 1.0 };
            let y_min = curves.iter().flatten().fold(0.0f64, |m, &v| m.min(v)) * 1.05;
            let mut chart = ChartBuilder::on(area)
                .caption(if i == 0 { title } else { "" }, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..episodes.max(1) as f64, y_min..y_max)?;
            chart
                .configure_mesh()
                .x_desc("episode")
                .x_label_formatter(&|e| format!("{e:.0}"))
                .y_desc(format!("{label}, {SMOOTHING}-episode mean"))
                .y_label_formatter(&|v| axis_label(*v, y_max - y_min))
                .draw()?;
            let band: Vec<(f64, f64)> = (0..episodes)
                .map(|e| (e as f64, at(e, f64::max, f64::MIN)))
                .chain(
                    (0..episodes)
                        .rev()
                        .map(|e| (e as f64, at(e, f64::min, f64::MAX))),
                )
                .collect();
            chart
                .draw_series([Polygon::new(band, BLUE.mix(0.15).filled())])?
                .label("range over seeds")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], BLUE.mix(0.2).filled())
                });
            chart
                .draw_series(LineSeries::new(mean, BLUE.stroke_width(2)))?
                .label("mean over seeds")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], BLUE.stroke_width(2)));
            draw_legend(&mut chart)?;
        }
        root.present()?;
        Ok(())
    })
}

/// The greedy checks of a walking run: actions walked and distance of each
/// seed's greedy episode against the episodes learned, and their mean.
pub fn greedy_curve(
    path: &Path,
    title: &str,
    runs: &[&[GreedyCheck]],
    max_steps: usize,
) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((2, 1));
        let checks = runs.iter().map(|r| r.len()).min().unwrap_or(0);
        let last = runs
            .iter()
            .filter_map(|r| r.last())
            .map(|c| c.episodes)
            .max()
            .unwrap_or(1);
        for (i, (area, (label, measure))) in areas.iter().zip([SURVIVED, DISTANCE]).enumerate() {
            let value = |r: &EpisodeRecord| measure(r, max_steps);
            let top = runs
                .iter()
                .flat_map(|r| r.iter().map(|c| value(&c.record)))
                .fold(if i == 0 { max_steps as f64 } else { 0.0 }, f64::max);
            let mut chart = ChartBuilder::on(area)
                .caption(if i == 0 { title } else { "" }, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..last.max(1) as f64, 0.0..(top * 1.05).max(1e-3))?;
            chart
                .configure_mesh()
                .x_desc("episodes learned")
                .x_label_formatter(&|e| format!("{e:.0}"))
                .y_desc(format!("greedy episode: {label}"))
                .y_label_formatter(&|v| axis_label(*v, top))
                .draw()?;
            for run in runs {
                chart.draw_series(LineSeries::new(
                    run.iter().map(|c| (c.episodes as f64, value(&c.record))),
                    BLUE.mix(0.25),
                ))?;
            }
            let mean = (0..checks).map(|k| {
                let sum: f64 = runs.iter().map(|r| value(&r[k].record)).sum();
                (runs[0][k].episodes as f64, sum / runs.len() as f64)
            });
            chart
                .draw_series(LineSeries::new(mean, BLUE.stroke_width(2)))?
                .label("mean over seeds (thin: each seed)")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], BLUE.stroke_width(2)));
            draw_legend(&mut chart)?;
        }
        root.present()?;
        Ok(())
    })
}
