//! The ZMP figures: each action's shift (the paper's Figure 6) and the ZMP's path on the sole.

use super::{png, register_font};
use anyhow::Result;
use learner::episode::EpisodeRecord;
use plotters::prelude::*;
use sim::calibration::MeasuredShift;
use std::path::Path;

/// The paper's Figure 6: each action's ZMP shift as an arrow from the sole's
/// centre, labelled with its level.
pub fn action_shifts(path: &Path, shifts: &[MeasuredShift]) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (700, 700)).into_drawing_area();
        root.fill(&WHITE)?;
        let reach = shifts
            .iter()
            .map(|s| s.distance() * 1e3)
            .fold(10.0, f64::max)
            * 1.15;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "ZMP shift of the 24 joint actions (right-foot stance)",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-reach..reach, -reach..reach)?;
        chart
            .configure_mesh()
            .x_desc("toward the robot's right (mm)")
            .y_desc("toward the toe (mm)")
            .draw()?;
        let colours = [BLUE, RGBColor(0, 150, 0), RED];
        for s in shifts {
            let (x, y) = (s.zmp_shift.right * 1e3, s.zmp_shift.forward * 1e3);
            let colour = colours[s.action.level - 1];
            chart.draw_series(LineSeries::new(
                [(0.0, 0.0), (x, y)],
                colour.stroke_width(2),
            ))?;
            chart.draw_series([Circle::new((x, y), 4, colour.filled())])?;
            chart.draw_series([Text::new(
                format!("{:?}{}", s.action.direction, s.action.level),
                (x, y),
                ("sans-serif", 13),
            )])?;
        }
        root.present()?;
        Ok(())
    })
}

/// The sole (mm): half its length and width, and the centre region's.
fn sole_outline<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    region: &learner::IdealRegion,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (half_l, half_w) = (
        bioloid::FOOT_LENGTH_M * 500.0,
        bioloid::FOOT_WIDTH_M * 500.0,
    );
    let (rl, rw) = (region.half_length_m * 1e3, region.half_width_m * 1e3);
    chart.draw_series([Rectangle::new(
        [(-half_w, -half_l), (half_w, half_l)],
        BLACK.stroke_width(2),
    )])?;
    chart
        .draw_series([Rectangle::new(
            [(-rw, -rl), (rw, rl)],
            RGBColor(0, 150, 0).mix(0.15).filled(),
        )])?
        .label("ideal region (centre)")
        .legend(|(x, y)| {
            Rectangle::new(
                [(x, y - 5), (x + 10, y + 5)],
                RGBColor(0, 150, 0).mix(0.3).filled(),
            )
        });
    Ok(())
}

/// The ZMP on the stance sole over `episodes`: every sample as a dot (or,
/// with `trajectories`, each episode as a line), each episode's initial ZMP
/// as a red cross (the paper's Figures 15 to 18), over the sole and its
/// centre `region`.
pub fn zmp_scatter(
    path: &Path,
    title: &str,
    episodes: &[EpisodeRecord],
    trajectories: bool,
    region: &learner::IdealRegion,
) -> Result<()> {
    png(path, |path| {
        register_font()?;
        let root = BitMapBackend::new(path, (560, 800)).into_drawing_area();
        root.fill(&WHITE)?;
        let (half_l, half_w) = (
            bioloid::FOOT_LENGTH_M * 500.0,
            bioloid::FOOT_WIDTH_M * 500.0,
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 15))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-half_w - 5.0..half_w + 5.0, -half_l - 5.0..half_l + 5.0)?;
        chart
            .configure_mesh()
            .x_desc("toward the robot's right (mm)")
            .y_desc("toward the toe (mm)")
            .draw()?;
        sole_outline(&mut chart, region)?;
        let point = |z: &bioloid::Zmp| (z.right * 1e3, z.forward * 1e3);
        let colours = [
            BLUE,
            RGBColor(200, 120, 0),
            RGBColor(130, 0, 160),
            RGBColor(0, 130, 130),
            MAGENTA,
        ];
        for (i, episode) in episodes.iter().enumerate() {
            if trajectories {
                let colour = colours[i % colours.len()];
                chart
                    .draw_series(LineSeries::new(
                        episode.zmp.iter().map(point),
                        colour.stroke_width(1),
                    ))?
                    .label(format!("episode {}", i + 1))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], colour));
                chart.draw_series(
                    episode
                        .zmp
                        .iter()
                        .map(|z| Circle::new(point(z), 2, colour.filled())),
                )?;
            } else {
                chart.draw_series(
                    episode
                        .zmp
                        .iter()
                        .skip(1)
                        .map(|z| Circle::new(point(z), 1, BLUE.mix(0.15).filled())),
                )?;
            }
        }
        chart
            .draw_series(
                episodes
                    .iter()
                    .filter_map(|e| e.zmp.first())
                    .map(|z| Cross::new(point(z), 5, RED.stroke_width(2))),
            )?
            .label("initial ZMP")
            .legend(|(x, y)| Cross::new((x + 5, y), 5, RED.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 12))
            .draw()?;
        root.present()?;
        Ok(())
    })
}
