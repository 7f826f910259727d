//! Headless rendering with the real MuJoCo library and Mesa's EGL: images
//! show the scene, change when the scene changes, and follow a falling body.

use mujoco::render::{Camera, Image, Marker, RenderError, Renderer, IDENTITY};
use mujoco::{Data, Model, ObjKind};
use std::path::Path;

/// A red box above a grey floor, lit from above; its offscreen buffer is
/// MuJoCo's default 640 x 480.
const SCENE: &str = r#"
<mujoco model="drop">
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.6 0.6 0.6 1"/>
    <body name="box" pos="0 0 0.8">
      <freejoint/>
      <geom name="box" type="box" size="0.08 0.08 0.08" rgba="1 0 0 1"/>
    </body>
  </worldbody>
</mujoco>
"#;

fn model() -> Model {
    Model::from_xml_str(SCENE, Path::new("."), "drop.xml", &[]).expect("the scene compiles")
}

/// A camera on the world origin from the side, slightly above.
fn side_camera() -> Camera {
    Camera::free([0.0, 0.0, 0.4], 2.5, 90.0, -10.0)
}

/// Pixels that are strongly red (the box), and their mean row.
fn red_pixels(image: &Image) -> (usize, f64) {
    let (mut count, mut rows) = (0usize, 0.0);
    for y in 0..image.height() {
        for x in 0..image.width() {
            let [r, g, b] = image.pixel(x, y).unwrap();
            if r > 120 && u32::from(g) * 2 < u32::from(r) && u32::from(b) * 2 < u32::from(r) {
                count += 1;
                rows += f64::from(y);
            }
        }
    }
    (
        count,
        if count > 0 {
            rows / count as f64
        } else {
            f64::NAN
        },
    )
}

fn distinct_colours(image: &Image) -> usize {
    let mut colours: Vec<[u8; 3]> = image
        .rgb()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    colours.sort_unstable();
    colours.dedup();
    colours.len()
}

#[test]
fn a_falling_box_is_drawn_and_moves_down_the_image() {
    let model = model();
    let mut data = Data::new(&model).unwrap();
    let mut renderer = Renderer::new(&model, 320, 240).expect("headless rendering works");
    assert!(!renderer.vendor().is_empty());
    let camera = side_camera();

    let mut frames = Vec::new();
    for _ in 0..3 {
        frames.push(renderer.render(&data, &camera, &[]).unwrap());
        for _ in 0..100 {
            data.step().unwrap();
        }
    }
    for (k, frame) in frames.iter().enumerate() {
        assert_eq!((frame.width(), frame.height()), (320, 240));
        assert_eq!(frame.rgb().len(), 320 * 240 * 3);
        let colours = distinct_colours(frame);
        assert!(
            colours > 50,
            "frame {k} is (nearly) blank: {colours} colours"
        );
    }
    assert_ne!(
        frames[0], frames[1],
        "the scene changed but the image did not"
    );
    assert_ne!(
        frames[1], frames[2],
        "the scene changed but the image did not"
    );

    // The box falls for 0.4 s (0.8 m: it lands): its pixels move down.
    let rows: Vec<f64> = frames
        .iter()
        .map(|f| {
            let (count, row) = red_pixels(f);
            assert!(
                count > 100,
                "the box is not in the image ({count} red pixels)"
            );
            row
        })
        .collect();
    assert!(rows[1] > rows[0] + 5.0, "box rows {rows:?}");
    assert!(rows[2] > rows[1] + 5.0, "box rows {rows:?}");

    // Rendering the same state twice gives the same image.
    let again = renderer.render(&data, &camera, &[]).unwrap();
    assert_eq!(again, renderer.render(&data, &camera, &[]).unwrap());
}

#[test]
fn a_tracking_camera_keeps_the_body_in_the_middle() {
    let model = model();
    let mut data = Data::new(&model).unwrap();
    let body = model.id(ObjKind::Body, "box").unwrap();
    let mut renderer = Renderer::new(&model, 200, 150).unwrap();
    let camera = Camera::tracking(body, 1.5, 90.0, -10.0);
    let first = red_pixels(&renderer.render(&data, &camera, &[]).unwrap());
    for _ in 0..100 {
        data.step().unwrap();
    }
    let later = red_pixels(&renderer.render(&data, &camera, &[]).unwrap());
    assert!(first.0 > 100 && later.0 > 100, "{first:?} {later:?}");
    // Image centre row is 75: the box stays on it, while falling 0.2 m.
    for (_, row) in [first, later] {
        assert!((row - 75.0).abs() < 6.0, "box centre row {row}");
    }
}

#[test]
fn larger_than_the_models_offscreen_buffer_and_with_markers() {
    let model = model();
    let data = Data::new(&model).unwrap();
    // Wider and taller than the model's 640 x 480 offscreen buffer.
    let mut renderer = Renderer::new(&model, 1000, 700).unwrap();
    let camera = Camera::free([0.0, 0.0, 0.0], 2.0, 90.0, -45.0);
    let plain = renderer.render(&data, &camera, &[]).unwrap();
    assert_eq!((plain.width(), plain.height()), (1000, 700));
    assert!(distinct_colours(&plain) > 50);

    let green = |image: &Image| {
        image
            .rgb()
            .chunks_exact(3)
            .filter(|c| c[1] > 120 && c[0] < c[1] / 2 && c[2] < c[1] / 2)
            .count()
    };
    assert_eq!(green(&plain), 0);
    let markers = [
        Marker::sphere([0.4, 0.0, 0.05], 0.05, [0.0, 1.0, 0.0, 1.0]),
        Marker::cuboid(
            [-0.4, 0.0, 0.01],
            IDENTITY,
            [0.1, 0.2, 0.01],
            [0.0, 0.8, 0.0, 0.5],
        ),
    ];
    let marked = renderer.render(&data, &camera, &markers).unwrap();
    assert!(green(&marked) > 500, "{} green pixels", green(&marked));
}

#[test]
fn see_through_geoms() {
    let model = model();
    let data = Data::new(&model).unwrap();
    let mut renderer = Renderer::new(&model, 160, 120).unwrap();
    let camera = side_camera();
    let opaque = red_pixels(&renderer.render(&data, &camera, &[]).unwrap()).0;
    let geom = model.id(ObjKind::Geom, "box").unwrap();
    renderer.set_geom_alpha(geom, Some(0.0)).unwrap();
    let hidden = red_pixels(&renderer.render(&data, &camera, &[]).unwrap()).0;
    renderer.set_geom_alpha(geom, None).unwrap();
    let back = red_pixels(&renderer.render(&data, &camera, &[]).unwrap()).0;
    assert!(
        opaque > 50 && hidden < opaque / 10 && back == opaque,
        "{opaque} {hidden} {back}"
    );
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let model = model();
    let other = self::model();
    let data = Data::new(&model).unwrap();
    let other_data = Data::new(&other).unwrap();
    assert_eq!(
        Renderer::new(&model, 0, 10).err(),
        Some(RenderError::BadSize {
            width: 0,
            height: 10
        })
    );
    assert!(Renderer::new(&model, 10, 100_000).is_err());
    let mut renderer = Renderer::new(&model, 64, 48).unwrap();
    assert_eq!(
        renderer.render(&other_data, &side_camera(), &[]).err(),
        Some(RenderError::WrongModel)
    );
    let far = Camera::tracking(99, 1.0, 0.0, 0.0);
    let error = renderer.render(&data, &far, &[]).unwrap_err().to_string();
    assert!(error.contains("body 99"), "{error}");
    let nan = Camera::free([0.0; 3], f64::NAN, 0.0, 0.0);
    assert!(matches!(
        renderer.render(&data, &nan, &[]),
        Err(RenderError::BadCamera(_))
    ));
    let bad = Marker::sphere([0.0; 3], -1.0, [1.0; 4]);
    let error = renderer.render(&data, &side_camera(), &[bad]).unwrap_err();
    assert!(
        matches!(error, RenderError::BadMarker { index: 0, .. }),
        "{error}"
    );
    let many = vec![Marker::sphere([0.0; 3], 0.01, [1.0; 4]); 5000];
    assert!(matches!(
        renderer.render(&data, &side_camera(), &many),
        Err(RenderError::TooManyMarkers { .. })
    ));
    assert!(matches!(
        renderer.set_geom_alpha(99, Some(0.5)),
        Err(RenderError::NoSuchGeom { index: 99, .. })
    ));
    // The renderer still works after the errors.
    assert!(renderer.render(&data, &side_camera(), &[]).is_ok());
}

#[test]
fn renderers_on_several_threads() {
    let model = std::sync::Arc::new(model());
    let images: Vec<Image> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..2)
            .map(|_| {
                let model = std::sync::Arc::clone(&model);
                scope.spawn(move || {
                    let data = Data::new(std::sync::Arc::clone(&model)).unwrap();
                    let mut renderer = Renderer::new(model, 120, 90).unwrap();
                    renderer.render(&data, &side_camera(), &[]).unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(images[0], images[1]);
    assert!(distinct_colours(&images[0]) > 20);
}
