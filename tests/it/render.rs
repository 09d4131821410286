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

/// The frames of the animated PNG `bytes`, each composed onto the one before (APNG's default
/// disposal and source blending, which `Clip::apng` writes), as RGB rows.
fn decode_apng(bytes: &[u8]) -> (usize, usize, Vec<Vec<u8>>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let (width, height) = (reader.info().width as usize, reader.info().height as usize);
    let count = reader.info().animation_control.unwrap().num_frames as usize;
    let mut canvas = vec![0u8; width * height * 3];
    let mut frames = Vec::new();
    let mut buffer = vec![0u8; reader.output_buffer_size()];
    for _ in 0..count {
        let output = reader.next_frame(&mut buffer).unwrap();
        let control = reader.info().frame_control.unwrap();
        let (x, y) = (control.x_offset as usize, control.y_offset as usize);
        let (w, h) = (control.width as usize, control.height as usize);
        assert_eq!((output.width as usize, output.height as usize), (w, h));
        for row in 0..h {
            let target = ((y + row) * width + x) * 3;
            canvas[target..target + w * 3].copy_from_slice(&buffer[row * w * 3..(row + 1) * w * 3]);
        }
        frames.push(canvas.clone());
    }
    (width, height, frames)
}

#[test]
fn a_clip_is_an_animated_png_whose_frames_decode_to_the_rendered_ones() {
    use snakegait::experiment::clips::{render_gait, ClipOptions};
    use snakegait::mujoco::render::Camera;
    let model = Model::from_xml("models/snake8.xml").unwrap();
    let env = EnvConfig::default();
    for camera in Camera::ALL {
        let options = ClipOptions {
            width: 96,
            height: 72,
            fps: 10.0,
            camera,
        };
        let counted = std::cell::Cell::new(0);
        let clip = render_gait(&model, &env, &[22.0; 3], false, &options, &|| {
            counted.set(counted.get() + 1)
        })
        .unwrap();
        // the start and one frame per two 50 ms control steps of three 10-step slots
        assert_eq!((clip.frames.len(), counted.get(), clip.slots), (16, 16, 3));
        assert!(
            clip.frames.windows(2).any(|p| p[0] != p[1]),
            "{camera:?} moves"
        );
        let (width, height, decoded) = decode_apng(&clip.apng().unwrap());
        assert_eq!((width, height), (96, 72));
        let rendered: Vec<Vec<u8>> = clip.frames.iter().map(|f| f.rgb.clone()).collect();
        assert!(decoded == rendered, "{camera:?}: the decoded frames differ");
    }
    // a frame rate that is not the control rate divided by a whole number is refused
    let odd = ClipOptions {
        fps: 7.0,
        ..ClipOptions::default()
    };
    let err = render_gait(&model, &env, &[22.0], false, &odd, &|| {}).unwrap_err();
    assert!(err.to_string().contains("--fps"), "{err}");
}

/// The report page of `results` and its manifest's `clips`.
fn page_and_clips(results: &std::path::Path) -> (String, serde_json::Value) {
    let page = std::fs::read_to_string(results.join("report.html")).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results.join("manifest.json")).unwrap())
            .unwrap();
    (page, manifest["clips"].clone())
}

#[test]
fn a_folders_greedy_policy_renders_as_the_episode_its_records_hold() {
    use crate::common::{assert_one_line_error, assert_success, coarse_smoke, scratch, snakegait};
    use snakegait::experiment::clips::FolderSource;
    let dir = scratch("render-folder");
    let config = dir.join("render.toml");
    let text = coarse_smoke(r#"["FI-MORL", "DQN"]"#, 6).replace("episode = 20", "episode = 3");
    std::fs::write(&config, text).unwrap();
    let results = dir.join("results");
    // the run renders seed 0's policies at its end ([render], small frames)
    let render_settings = [
        "--set",
        "render.clips=true",
        "--set",
        "render.width=64",
        "--set",
        "render.height=48",
        "--set",
        "render.fps=5",
    ];
    let run = |extra: &[&str], egl: Option<&str>| {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_snakegait"));
        command
            .args(["run", config.to_str().unwrap(), "--out"])
            .arg(&results)
            .args(render_settings)
            .args(extra)
            .arg("--quiet");
        if let Some(library) = egl {
            command.env("SNAKEGAIT_EGL_LIBRARY", library);
        }
        command.output().unwrap()
    };
    assert_success(&run(&[], None));
    let (page, clips) = page_and_clips(&results);
    let rendered = clips["rendered"].as_array().unwrap();
    // two learners x two scenarios x two phases of seed 0
    assert_eq!(rendered.len(), 8, "{clips}");
    assert_eq!(
        (
            clips["camera"].as_str(),
            clips["width"].as_u64(),
            clips["seed"].as_u64()
        ),
        (Some("side"), Some(64), Some(0))
    );
    for clip in rendered {
        for key in ["clip", "still"] {
            let name = clip[key].as_str().unwrap();
            assert!(results.join(name).is_file(), "{name}");
            assert!(
                page.contains(&format!("href=\"{name}\"")),
                "{name} not linked"
            );
        }
    }
    let entry = |method: &str, scenario: &str, phase: &str, key: &str| {
        rendered
            .iter()
            .find(|c| c["method"] == method && c["scenario"] == scenario && c["phase"] == phase)
            .map(|c| c[key].as_str().unwrap().to_string())
            .unwrap()
    };
    let (_, _, frames) =
        decode_apng(&std::fs::read(results.join(entry("DQN", "to_0.1", "after", "clip"))).unwrap());
    assert!(frames.len() > 1 && frames.windows(2).any(|p| p[0] != p[1]));
    // the summary shows a still of each learner's gait, linking its clip
    for method in ["FI-MORL", "DQN"] {
        let still = entry(method, "to_0.9", "after", "still");
        assert!(page.contains(&format!("<img src=\"{still}\"")), "{still}");
    }
    assert!(
        !page.contains("data:image"),
        "clips are linked, not inlined"
    );
    // `report` reads the clips from the manifest: the same page, without rendering
    assert_success(&snakegait(&["report", results.to_str().unwrap()]));
    assert_eq!(page_and_clips(&results).0, page);
    // `merge` renders at its end as `run` does: the same clips, byte for byte
    let merged = dir.join("merged");
    let mut merge = vec!["merge", merged.to_str().unwrap(), results.to_str().unwrap()];
    merge.extend(["--config", config.to_str().unwrap()]);
    merge.extend(render_settings);
    assert_success(&snakegait(&merge));
    assert_eq!(page_and_clips(&merged).1, clips);
    for clip in rendered {
        for key in ["clip", "still"] {
            let name = clip[key].as_str().unwrap();
            let bytes = |folder: &std::path::Path| std::fs::read(folder.join(name)).unwrap();
            assert!(bytes(&merged) == bytes(&results), "{name} differs");
        }
    }
    // without a GL context the run still completes, says why, and its page has no clips
    let no_gl = run(&["--resume"], Some("libEGL-missing.so.0"));
    assert_success(&no_gl);
    let stderr = String::from_utf8_lossy(&no_gl.stderr);
    assert!(
        stderr.contains("warning: no clips rendered") && stderr.contains("no EGL library"),
        "{stderr}"
    );
    let (page, clips) = page_and_clips(&results);
    assert_eq!(clips["rendered"].as_array().map(Vec::len), Some(0));
    assert!(clips["skipped"]
        .as_str()
        .unwrap()
        .contains("no EGL library"));
    assert!(
        page.contains("<li>clips: ") && !page.contains("<img src=\"clips/"),
        "{page}"
    );
    // --no-render: no clips and no record of them
    assert_success(&run(&["--resume", "--no-render"], None));
    assert!(page_and_clips(&results).1.is_null());
    let folder = FolderSource::read(&results).unwrap();
    let choices = folder.source().policies();
    // two learners x two scenarios x two seeds x two phases, each with its greedy path
    assert_eq!(choices.len(), 16, "{choices:?}");
    // the replay: the path's actions through the learning environment earn the recorded U,
    // slot by slot, to the last bit
    let choice = choices
        .iter()
        .find(|c| {
            c.method.name() == "DQN" && c.seed == 1 && c.scenario == "to_0.1" && c.phase == "after"
        })
        .unwrap();
    let policy = folder.source().policy(choice).unwrap();
    assert_eq!(policy.weight, 0.1);
    let loaded = snakegait::experiment::config::ExperimentConfig::load(&config, &[]).unwrap();
    let factory = snakegait::experiment::EnvFactory::calibrated(&loaded, &config).unwrap();
    let mut env = factory.env(policy.weight).unwrap();
    env.reset(0).unwrap();
    for (slot, (freq, recorded)) in policy
        .freqs_deg
        .iter()
        .zip(&policy.recorded_reward_u)
        .enumerate()
    {
        let action = loaded
            .gait
            .actions_deg
            .iter()
            .position(|f| f == freq)
            .unwrap();
        let step = env.step(action).unwrap();
        assert_eq!(step.reward_u.to_bits(), recorded.to_bits(), "slot {slot}");
        if step.terminated || step.truncated {
            break;
        }
    }
    // one policy to a file; then seed 0's every policy into the folder's clips/
    let clip = dir.join("dqn.png");
    let render = |args: &[&str]| {
        let small = ["--width", "64", "--height", "48", "--fps", "5", "--quiet"];
        let folder = results.to_str().unwrap();
        snakegait(&[&["render", folder], args, &small[..]].concat())
    };
    let one = render(&[
        "--method",
        "DQN",
        "--seed",
        "1",
        "--scenario",
        "to_0.1",
        "--out",
        clip.to_str().unwrap(),
    ]);
    assert_success(&one);
    let (_, _, frames) = decode_apng(&std::fs::read(&clip).unwrap());
    assert!(frames.len() > 1 && frames.windows(2).any(|p| p[0] != p[1]));
    assert_success(&render(&["--camera", "top"]));
    let mut written: Vec<String> = std::fs::read_dir(results.join("clips"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert!(written.contains(&"FI-MORL_to_0.9_seed0_before_top.png".to_string()));
    assert!(written.contains(&"FI-MORL_to_0.9_seed0_before_top_still.png".to_string()));
    // and records them, so the page links them again; the first phase, shared by both
    // scenarios, is one clip that both link
    let (page, clips) = page_and_clips(&results);
    let rendered = clips["rendered"].as_array().unwrap();
    assert_eq!(rendered.len(), 8);
    let linked = |scenario: &str, phase: &str| {
        rendered
            .iter()
            .find(|c| c["method"] == "FI-MORL" && c["scenario"] == scenario && c["phase"] == phase)
            .map(|c| c["clip"].as_str().unwrap().to_string())
            .unwrap()
    };
    assert_eq!(linked("to_0.1", "before"), linked("to_0.9", "before"));
    let mut distinct: Vec<&str> = rendered
        .iter()
        .map(|c| c["clip"].as_str().unwrap())
        .collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() <= 6, "{distinct:?}");
    assert_eq!(written.len(), 2 * distinct.len(), "{written:?}");
    for name in &distinct {
        assert!(name.ends_with("_top.png") && page.contains(&format!("href=\"{name}\"")));
    }
    // bad choices are one line naming the flag; a machine without EGL too
    assert_one_line_error(
        &snakegait(&[
            "render",
            results.to_str().unwrap(),
            "--method",
            "PPO",
            "--out",
            "x.png",
        ]),
        &["--method", "PPO", "FI-MORL, DQN"],
    );
    assert_one_line_error(
        &snakegait(&[
            "render",
            results.to_str().unwrap(),
            "--method",
            "DQN",
            "--phase",
            "middle",
            "--out",
            "x.png",
        ]),
        &["--phase", "middle", "before, after"],
    );
    let no_gl = std::process::Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .args(["render", "--freq-deg", "22", "--slots", "1", "--out"])
        .arg(dir.join("none.png"))
        .env("SNAKEGAIT_EGL_LIBRARY", "libEGL-missing.so.0")
        .output()
        .unwrap();
    assert_one_line_error(&no_gl, &["no EGL library"]);
    assert!(!dir.join("none.png").exists());
}
