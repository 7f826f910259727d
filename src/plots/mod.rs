//! Figures (PNG) drawn with plotters: what every figure shares (this
//! file), the ZMP figures (`zmp.rs`), learning curves (`curves.rs`) and
//! bar charts against a threshold (`bars.rs`).

mod bars;
mod curves;
mod zmp;

pub use bars::{exploration_floor, fatal_actions, FatalBar, FloorPoint};
pub(crate) use curves::moving_mean;
pub use curves::{greedy_curve, learning_curve, DISTANCE, FELL, SURVIVED, TO_CENTER};
pub use zmp::{action_shifts, zmp_scatter};

use anyhow::{anyhow, Context, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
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
