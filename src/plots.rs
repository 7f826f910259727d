//! Figures (PNG) drawn with plotters.

use anyhow::{anyhow, Context, Result};
use learner::episode::EpisodeRecord;
use learner::train::GreedyCheck;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use robot::calibration::MeasuredShift;
use std::path::Path;
use std::sync::OnceLock;

/// Debian's DejaVu Sans (package fonts-dejavu-core), the figures' font.
const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Draws a PNG into a temporary file beside `path` (`draw` gets its path)
/// and moves it into place once whole, so that an interrupted run leaves
/// the old figure or the new one, never half of one.
pub(crate) fn png(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let temp = learner::qfile::temp_beside(path).with_context(|| path.display().to_string())?;
    draw(&temp)?;
    Ok(learner::qfile::persist(temp, path)?)
}

/// The category whose tick is at `x` on an axis of categories at 0, 1,
/// 2, ... (`None` between ticks).
pub(crate) fn category_at(x: f64) -> Option<usize> {
    let k = x.round();
    ((x - k).abs() < 1e-6 && k >= 0.0).then_some(k as usize)
}

/// "1 seed", "2 seeds": for titles and reports.
pub fn seeds(n: usize) -> String {
    format!("{n} seed{}", if n == 1 { "" } else { "s" })
}

/// Registers the figures' font with plotters (once per process; a failure
/// is reported to every caller).
pub fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let bytes = std::fs::read(FONT_PATH).map_err(|e| {
                format!("{FONT_PATH}: {e} (install it with `apt-get install fonts-dejavu-core`, or run `cargo xtask setup`)")
            })?;
            plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
                .map_err(|_| format!("{FONT_PATH}: not a usable TrueType font"))
        })
        .clone()
        .map_err(|message| anyhow!(message))
}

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

/// A tick label with no more decimals than an axis spanning `span` needs
/// (actions: "100", not "100.0").
fn axis_label(value: f64, span: f64) -> String {
    let decimals = if span > 0.0 {
        (1.0 - span.log10().floor()).clamp(0.0, 4.0) as usize
    } else {
        1
    };
    format!("{value:.decimals$}")
}

/// The legend of a curve panel: the series' labels in a framed box.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
    Ok(())
}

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
