//! The comparison's figure: every learner's learning curve, median and quartiles over the seeds.

use super::*;

/// Episodes of the moving mean the curves are drawn with.
const SMOOTHING: usize = 50;

/// Actions survived per episode (a `SMOOTHING`-episode moving mean), the
/// median and quartiles over each learner's seeds.
pub(super) fn learning_curves(
    path: &Path,
    curves: &[(String, usize, Vec<Vec<EpisodeRecord>>)],
    args: &CompareArgs,
) -> Result<()> {
    const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    let episodes = curves
        .iter()
        .flat_map(|(_, _, seeds)| seeds.iter().map(|r| r.len()))
        .max()
        .unwrap_or(1);
    let top = curves
        .iter()
        .map(|(_, max_steps, _)| *max_steps)
        .max()
        .unwrap_or(100);
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (1000, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Actions survived per episode on {}, {}-episode mean: median and quartiles over {}",
                    args.terrain,
                    SMOOTHING,
                    crate::plots::seeds(args.seeds)
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..episodes as f64, 0.0..1.05 * top as f64)?;
        chart
            .configure_mesh()
            .x_desc("episode")
            .y_desc("actions survived")
            .x_label_formatter(&|e| format!("{e:.0}"))
            .draw()?;
        for ((label, max_steps, seeds), colour) in curves.iter().zip(COLOURS.iter().cycle()) {
            let smoothed: Vec<Vec<f64>> = seeds
                .iter()
                .map(|records| {
                    let survived: Vec<f64> = records
                        .iter()
                        .map(|r| learner::walk::survived(r, *max_steps) as f64)
                        .collect();
                    crate::plots::moving_mean(&survived, SMOOTHING)
                })
                .collect();
            let length = smoothed.iter().map(Vec::len).min().unwrap_or(0);
            let quantile = |e: usize, q: f64| {
                let at: Vec<f64> = smoothed.iter().map(|c| c[e]).collect();
                bioloid::stats::quantile(&at, q).unwrap_or(f64::NAN)
            };
            let band: Vec<(f64, f64)> = (0..length)
                .map(|e| (e as f64, quantile(e, 0.75)))
                .chain((0..length).rev().map(|e| (e as f64, quantile(e, 0.25))))
                .collect();
            chart.draw_series([Polygon::new(band, colour.mix(0.15).filled())])?;
            chart
                .draw_series(LineSeries::new(
                    (0..length).map(|e| (e as f64, quantile(e, 0.5))),
                    colour.stroke_width(2),
                ))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 15, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    })
}
