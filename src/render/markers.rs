//! What a frame shows besides the robot: the ZMP and the ideal region on
//! the sole, and the panel with the ZMP's trail.

use super::RecordOptions;
use anyhow::{anyhow, Result};
use bioloid::{Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};
use learner::IdealRegion;
use mujoco::render::{Image, Marker, Renderer};
use plotters::prelude::*;
use sim::Robot;

/// The stance foot: the one carrying more of the weight, but with `current`
/// kept until the other carries half as much again, so that standing on
/// both feet does not flicker between them.
pub(super) fn loaded_foot(robot: &Robot, current: Option<Foot>) -> Foot {
    let load = |foot| robot.foot_forces(foot).iter().sum::<f64>();
    match current {
        Some(foot) if load(foot.other()) <= 1.5 * load(foot) => foot,
        Some(foot) => foot.other(),
        None if load(Foot::Left) > load(Foot::Right) => Foot::Left,
        None => Foot::Right,
    }
}

/// Draws both feet (sole plate and pads) see-through, so that the markers on
/// the soles show from any view.
pub(super) fn see_through_feet(
    robot: &Robot,
    renderer: &mut Renderer<std::sync::Arc<mujoco::Model>>,
) -> Result<()> {
    let model = robot.model();
    for foot in Foot::BOTH {
        let site = model.id(mujoco::ObjKind::Site, &format!("{}_sole", foot.prefix()))?;
        let body = model.site_body(site);
        for (geom, &owner) in model.geom_body().iter().enumerate() {
            if owner as usize == body {
                renderer.set_geom_alpha(geom, Some(0.35))?;
            }
        }
    }
    Ok(())
}

/// The ideal region and the ZMP as markers on a sole.
pub(super) fn sole_markers(
    robot: &Robot,
    foot: Foot,
    zmp: Option<&Zmp>,
    ideal: &IdealRegion,
) -> Vec<Marker> {
    let (origin, sole) = robot.sole_frame(foot);
    // A point (forward, right, up) of the sole frame in the world.
    let at = |forward: f64, right: f64, up: f64| {
        (origin + sole * nalgebra::Vector3::new(forward, -right, up)).into()
    };
    let rot: [f64; 9] = std::array::from_fn(|i| sole.matrix()[(i / 3, i % 3)]);
    let mut markers = vec![Marker::cuboid(
        at(ideal.center.forward, ideal.center.right, 0.0008),
        rot,
        [ideal.half_length_m, ideal.half_width_m, 0.0008],
        [0.1, 0.8, 0.2, 0.6],
    )];
    if let Some(zmp) = zmp {
        // A dot, and a cross-hair through it reaching 3 cm past the sole's
        // edges, so that its position reads from any view even where the
        // ankle hides the dot.
        markers.push(Marker::sphere(
            at(zmp.forward, zmp.right, 0.005),
            0.005,
            ZMP_RGBA,
        ));
        let (reach, line, up) = (0.03, 0.002, 0.0022);
        markers.push(Marker::cuboid(
            at(zmp.forward, 0.0, up),
            rot,
            [line, FOOT_WIDTH_M / 2.0 + reach, 0.0006],
            ZMP_RGBA,
        ));
        markers.push(Marker::cuboid(
            at(0.0, zmp.right, up),
            rot,
            [FOOT_LENGTH_M / 2.0 + reach, line, 0.0006],
            ZMP_RGBA,
        ));
    }
    markers
}

/// The ZMP's colour, on the sole and in the panel (the pads are red).
pub(super) const ZMP_RGBA: [f32; 4] = [1.0, 0.85, 0.0, 1.0];

/// The inset with the ZMP's trajectory on the stance sole, in the top right
/// corner: the sole seen from above, toe up, the robot's right to the right.
pub(super) struct Panel {
    /// ZMP samples on `foot`, oldest first (`None`: the foot carried nothing).
    pub(super) trail: Vec<Option<Zmp>>,
    /// The sole of the trail.
    pub(super) foot: Option<Foot>,
    /// The ideal region drawn, on the sole and in the panel (a walk's
    /// changes with its phase).
    pub(super) ideal: IdealRegion,
    pub(super) shown: bool,
}

/// Frames of trajectory the panel keeps (10 s at 25 frames per second).
pub(super) const TRAIL_FRAMES: usize = 250;

impl Panel {
    pub(super) fn new(options: &RecordOptions) -> Result<Panel> {
        let shown = options.height >= 120 && options.width >= 160;
        if shown {
            crate::plots::register_font()?;
        }
        Ok(Panel {
            trail: Vec::new(),
            foot: None,
            ideal: options.ideal,
            shown,
        })
    }

    /// Adds a sample; a change of stance foot starts a new trail.
    pub(super) fn push(&mut self, foot: Foot, zmp: Option<Zmp>) {
        if self.foot != Some(foot) {
            self.foot = Some(foot);
            self.trail.clear();
        }
        if self.trail.len() == TRAIL_FRAMES {
            self.trail.remove(0);
        }
        self.trail.push(zmp);
    }

    pub(super) fn draw(&self, image: &mut Image, foot: Foot, time: f64) -> Result<()> {
        if !self.shown {
            return Ok(());
        }
        let (width, height) = (image.width(), image.height());
        let root = BitMapBackend::with_buffer(image.rgb_mut(), (width, height)).into_drawing_area();
        let h = height as i32;
        let font = (h / 28).max(9);
        // Sole drawn `sole_h` pixels long; the panel adds margins and text.
        let sole_h = (f64::from(height) * 0.32) as i32;
        let scale = f64::from(sole_h) / FOOT_LENGTH_M;
        let sole_w = (FOOT_WIDTH_M * scale) as i32;
        let margin = font / 2 + 4;
        let panel_w = (sole_w + 2 * margin).max(font * 7);
        let panel_h = sole_h + 2 * margin + 2 * font + 6;
        let left = width as i32 - panel_w - 8;
        let top = 8;
        let draw = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the ZMP panel: {e}");
        root.draw(&Rectangle::new(
            [(left, top), (left + panel_w, top + panel_h)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(draw)?;
        let title = format!("ZMP, {} sole", foot_name(foot));
        root.draw(&Text::new(
            title,
            (left + margin / 2, top + 3),
            ("sans-serif", font).into_font().color(&BLACK),
        ))
        .map_err(draw)?;
        // Sole centre in pixels; forward is up, right is to the right.
        let cx = left + panel_w / 2;
        let cy = top + font + 6 + margin + sole_h / 2;
        let px = |zmp: &Zmp| {
            (
                cx + (zmp.right * scale).round() as i32,
                cy - (zmp.forward * scale).round() as i32,
            )
        };
        let corner = |forward: f64, right: f64| px(&Zmp { forward, right });
        let (half_l, half_w) = (FOOT_LENGTH_M / 2.0, FOOT_WIDTH_M / 2.0);
        root.draw(&Rectangle::new(
            [corner(half_l, -half_w), corner(-half_l, half_w)],
            RGBColor(200, 210, 235).filled(),
        ))
        .map_err(draw)?;
        root.draw(&Rectangle::new(
            [corner(half_l, -half_w), corner(-half_l, half_w)],
            RGBColor(50, 90, 200).stroke_width(1),
        ))
        .map_err(draw)?;
        let ideal = &self.ideal;
        let (fc, rc) = (ideal.center.forward, ideal.center.right);
        root.draw(&Rectangle::new(
            [
                corner(fc + ideal.half_length_m, rc - ideal.half_width_m),
                corner(fc - ideal.half_length_m, rc + ideal.half_width_m),
            ],
            RGBColor(25, 200, 50).mix(0.5).filled(),
        ))
        .map_err(draw)?;
        // The trail, one polyline per loaded stretch.
        for stretch in self.trail.split(Option::is_none) {
            let points: Vec<(i32, i32)> = stretch.iter().flatten().map(px).collect();
            if points.len() > 1 {
                root.draw(&PathElement::new(
                    points,
                    RGBColor(30, 30, 160).stroke_width(1),
                ))
                .map_err(draw)?;
            }
        }
        let now = self.trail.last().copied().flatten();
        let status = match &now {
            Some(zmp) => {
                let [r, g, b, _] = ZMP_RGBA.map(|c| (c * 255.0) as u8);
                let dot = px(zmp);
                root.draw(&Circle::new(
                    dot,
                    (font / 3).max(3),
                    RGBColor(r, g, b).filled(),
                ))
                .map_err(draw)?;
                root.draw(&Circle::new(dot, (font / 3).max(3), BLACK.stroke_width(1)))
                    .map_err(draw)?;
                format!(
                    "t {time:.1} s  {:+.0}, {:+.0} mm",
                    zmp.forward * 1e3,
                    zmp.right * 1e3
                )
            }
            None => format!("t {time:.1} s  no load"),
        };
        root.draw(&Text::new(
            status,
            (left + margin / 2, top + panel_h - font - 3),
            ("sans-serif", (font * 4 / 5).max(8))
                .into_font()
                .color(&BLACK),
        ))
        .map_err(draw)?;
        root.present().map_err(draw)?;
        Ok(())
    }
}

pub(super) fn foot_name(foot: Foot) -> &'static str {
    match foot {
        Foot::Right => "right",
        Foot::Left => "left",
    }
}
