//! Bar charts against a threshold: falls under an exploration rate, and fatal single actions by level and phase.

use super::{category_at, png, register_font};
use anyhow::Result;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// One point of [`exploration_floor`]: an exploration rate, the share of a
/// learned table's episodes that fell under it, and what the rate is.
pub struct FloorPoint {
    /// Probability of a random action.
    pub epsilon: f64,
    /// Episodes that fell (%).
    pub falls_percent: f64,
    /// Where the rate comes from (e.g. "eq. 5 at episode 2200").
    pub label: String,
}

/// A learned table walked with random actions mixed in: its fall rate
/// against the exploration rate (log scale), with the stability window's
/// 2% line.
pub fn exploration_floor(path: &Path, title: &str, points: &[FloorPoint]) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let (low, high) = points.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), p| {
            (lo.min(p.epsilon), hi.max(p.epsilon))
        });
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((low / 2.0..high * 2.0).log_scale(), 0.0..100.0)?;
        chart
            .configure_mesh()
            .x_desc("epsilon: probability of a random action")
            .y_desc("episodes that fell (%)")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.epsilon, p.falls_percent)),
                BLUE.stroke_width(2),
            ))?
            .label("the learned table, epsilon-greedy")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], BLUE.stroke_width(2)));
        for (k, p) in points.iter().enumerate() {
            chart.draw_series([Circle::new((p.epsilon, p.falls_percent), 4, BLUE.filled())])?;
            // Neighbouring points can lie close: their labels alternate above
            // and below the curve.
            let offset = if k % 2 == 0 { 3.0 } else { -5.0 };
            chart.draw_series([Text::new(
                format!("{} ({:.0}%)", p.label, p.falls_percent),
                (p.epsilon, p.falls_percent + offset),
                ("sans-serif", 12),
            )])?;
        }
        two_percent_line(
            &mut chart,
            low / 2.0..high * 2.0,
            SeriesLabelPosition::UpperLeft,
        )?;
        root.present()?;
        Ok(())
    })
}

/// One bar of [`fatal_actions`]: a group of single-action trials.
pub struct FatalBar {
    /// What the group is (`level 1`, `phase 3`...).
    pub label: String,
    /// Trials that fell (%).
    pub percent: f64,
    /// Trials in the group.
    pub trials: usize,
}

/// The single-action tolerance test (`biped probe`): the share of actions
/// other than the greedy one that led to a fall, by group, with the 2%
/// line.
pub fn fatal_actions(path: &Path, title: &str, bars: &[FatalBar]) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = bars.len() as f64;
        let top = bars.iter().map(|b| b.percent).fold(10.0_f64, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(-0.5..n - 0.5, 0.0..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(bars.len())
            .x_label_formatter(&|x| {
                category_at(*x)
                    .and_then(|k| bars.get(k))
                    .map_or(String::new(), |b| b.label.clone())
            })
            .y_desc("single actions that led to a fall (%)")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
        for (k, bar) in bars.iter().enumerate() {
            let x = k as f64;
            chart.draw_series([Rectangle::new(
                [(x - 0.35, 0.0), (x + 0.35, bar.percent)],
                BLUE.mix(0.7).filled(),
            )])?;
            chart.draw_series([Text::new(
                format!("{:.1}% of {}", bar.percent, bar.trials),
                (x - 0.3, bar.percent + top * 0.02),
                ("sans-serif", 12),
            )])?;
        }
        two_percent_line(&mut chart, -0.5..n - 0.5, SeriesLabelPosition::UpperRight)?;
        root.present()?;
        Ok(())
    })
}

/// The 2% a stable run may fall, across `xs`, and the legend at `legend`.
fn two_percent_line<'a, X>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, RangedCoordf64>>,
    xs: std::ops::Range<f64>,
    legend: SeriesLabelPosition,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(
            [(xs.start, 2.0), (xs.end, 2.0)],
            RED.stroke_width(1),
        ))?
        .label("2%: the most a stable run may fall")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], RED));
    chart
        .configure_series_labels()
        .position(legend)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
    Ok(())
}
