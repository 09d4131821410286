//! MuJoCo's renderer offscreen (src/mujoco/render.rs): a frame shows the robot where it is, the
//! same state gives the same bytes, and a machine without EGL gets a one-line reason.

use snakegait::env::{EnvConfig, SnakeEnv};
use snakegait::mujoco::render::{Frame, Renderer, View};
use snakegait::mujoco::Model;

/// The pixels of `frame` that differ from `empty` by more than a few levels, as a mask.
fn differing(frame: &Frame, empty: &Frame) -> Vec<bool> {
    frame
        .rgb
        .chunks_exact(3)
        .zip(empty.rgb.chunks_exact(3))
        .map(|(a, b)| a.iter().zip(b).any(|(x, y)| x.abs_diff(*y) > 8))
        .collect()
}

/// Sizes of the 4-connected regions of `mask` (`width` pixels per row), largest first.
fn regions(mask: &[bool], width: usize) -> Vec<usize> {
    let mut seen = vec![false; mask.len()];
    let mut sizes = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let (mut stack, mut size) = (vec![start], 0);
        seen[start] = true;
        while let Some(p) = stack.pop() {
            size += 1;
            let (x, y) = (p % width, p / width);
            let mut near = Vec::with_capacity(4);
            if x > 0 {
                near.push(p - 1);
            }
            if x + 1 < width {
                near.push(p + 1);
            }
            if y > 0 {
                near.push(p - width);
            }
            if p + width < mask.len() {
                near.push(p + width);
            }
            for q in near {
                if mask[q] && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        sizes.push(size);
    }
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes
}

/// Mean column of the masked pixels.
fn centre_column(mask: &[bool], width: usize) -> f64 {
    let (sum, n) = mask
        .iter()
        .enumerate()
        .filter(|(_, m)| **m)
        .fold((0.0, 0.0), |(s, n), (p, _)| {
            (s + (p % width) as f64, n + 1.0)
        });
    sum / n
}

#[test]
fn a_top_view_shows_the_robot_as_one_region_that_moves_with_its_gait() {
    let model = Model::from_xml("models/snake8.xml").unwrap();
    let (width, height) = (320, 240);
    let mut renderer = Renderer::new(&model, width, height).unwrap();
    let mut env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
    let view = View::Top {
        lookat: [-0.26, 0.0, 0.0],
    };
    let at_rest = renderer.render(env.data(), view).unwrap();
    assert_eq!(at_rest.rgb.len(), width * height * 3);
    assert_eq!(
        renderer.render(env.data(), view).unwrap(),
        at_rest,
        "same state, same bytes"
    );
    // the empty scene: the robot lifted out of the camera's view
    let mut lifted = snakegait::mujoco::Data::new(&model).unwrap();
    lifted.qpos_mut()[2] = 50.0;
    lifted.forward().unwrap();
    let empty = renderer.render(&lifted, view).unwrap();
    let robot = differing(&at_rest, &empty);
    let sizes = regions(&robot, width);
    let total: usize = robot.iter().filter(|m| **m).count();
    // 9 links of 6 x 6.5 cm in a 0.585 m row, seen from 1.5 m: one long region of a few
    // thousand pixels that holds (nearly) every differing pixel
    assert!(
        sizes[0] > 500 && sizes[0] as f64 > 0.95 * total as f64,
        "{sizes:?}"
    );
    // after 20 slots of F = 22 the region has moved forward (+x is right in this view)
    let before = centre_column(&robot, width);
    for _ in 0..20 {
        env.step_slot(22.0).unwrap();
    }
    let later = renderer.render(env.data(), view).unwrap();
    let after = centre_column(&differing(&later, &empty), width);
    assert!(after > before + 5.0, "centre column {before} -> {after}");
    std::fs::write(
        std::env::temp_dir().join("snakegait-render-top.ppm"),
        [
            format!("P6 {width} {height} 255\n").into_bytes(),
            at_rest.rgb.clone(),
        ]
        .concat(),
    )
    .unwrap();
}

#[test]
fn two_threads_render_with_two_renderers_and_a_machine_without_egl_gets_one_line() {
    let model = Model::from_xml("models/snake8.xml").unwrap();
    let frames: Vec<Frame> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(|| {
                    let env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
                    let mut renderer = Renderer::new(&model, 160, 120).unwrap();
                    renderer
                        .render(env.data(), View::Tracking { body: 5 })
                        .unwrap()
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap()).collect()
    });
    assert_eq!(frames[0], frames[1]);
    assert!(
        frames[0]
            .rgb
            .chunks_exact(3)
            .any(|p| p != &frames[0].rgb[..3]),
        "not blank"
    );
    let missing = Renderer::with_egl_library(&model, 64, 48, "libEGL-missing.so.0")
        .err()
        .unwrap();
    let message = missing.to_string();
    assert!(
        message.contains("no EGL library") && !message.contains('\n'),
        "{message}"
    );
}
