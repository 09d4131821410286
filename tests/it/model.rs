//! The model family (`snakegait model`, src/robot/model.rs): the generator reproduces the shipped
//! model, its snakes compile for every size and arrangement, and the arrangement decides in which
//! planes the body bends.

use crate::common::{assert_one_line_error, assert_success, scratch, snakegait};
use snakegait::env::{Direction, EnvConfig, Observation, SnakeEnv};
use snakegait::experiment::gaits::measure;
use snakegait::mujoco::{Data, Model};
use snakegait::records::gaits::Motion;
use snakegait::robot::model::{JointArrangement, SnakeParameters, MAX_MODULES};
use snakegait::robot::{GaitFamily, GaitPreset};
use std::path::Path;

/// The generated model through the binary, compiled.
fn generated(dir: &Path, name: &str, args: &[&str]) -> std::sync::Arc<Model> {
    let path = dir.join(name);
    let mut all = vec!["model", "--out", path.to_str().unwrap()];
    all.extend_from_slice(args);
    let output = snakegait(&all);
    assert_success(&output);
    Model::from_xml(&path).unwrap()
}

/// The snake of `parameters` through the library, written to a scratch folder of its own and
/// compiled.
fn compiled(parameters: &SnakeParameters, name: &str) -> std::sync::Arc<Model> {
    let path = scratch(&format!("model_{name}")).join("snake.xml");
    std::fs::write(&path, parameters.mjcf().unwrap()).unwrap();
    Model::from_xml(&path).unwrap()
}

#[test]
fn the_generator_with_its_defaults_is_the_shipped_model() {
    let dir = scratch("model_default");
    let shipped = Model::from_xml("models/snake8.xml").unwrap();
    let made = generated(&dir, "snake8.xml", &[]);
    // MuJoCo's binary model holds every compiled number and name: equal bytes, equal models
    assert_eq!(made.binary().unwrap(), shipped.binary().unwrap());
    // and the library writes the same text the command does
    assert_eq!(
        std::fs::read_to_string(dir.join("snake8.xml")).unwrap(),
        SnakeParameters::default().mjcf().unwrap()
    );
}

#[test]
fn the_shipped_3d_model_is_the_generators_pitch_yaw_snake_at_its_converged_step() {
    let pitch_yaw = SnakeParameters {
        joints: JointArrangement::PitchYaw,
        timestep_s: JointArrangement::PitchYaw.converged_timestep_s(),
        ..SnakeParameters::default()
    };
    let shipped = std::fs::read_to_string("models/snake8_3d.xml").unwrap();
    let regenerate =
        "regenerate it with `snakegait model --joints pitch-yaw --out models/snake8_3d.xml`";
    assert_eq!(shipped, pitch_yaw.mjcf().unwrap(), "{regenerate}");
    // the command's default step for the arrangement is that step
    let dir = scratch("model_3d");
    generated(&dir, "snake8_3d.xml", &["--joints", "pitch-yaw"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("snake8_3d.xml")).unwrap(),
        shipped,
        "{regenerate}"
    );
    assert_eq!(
        Model::from_xml("models/snake8_3d.xml").unwrap().timestep(),
        0.0005
    );
}

#[test]
fn snakes_of_every_size_compile_with_two_joints_and_a_servo_per_module() {
    for modules in [1, 2, 8, MAX_MODULES] {
        for joints in JointArrangement::ALL {
            let parameters = SnakeParameters {
                modules,
                joints,
                ..SnakeParameters::default()
            };
            let model = compiled(&parameters, &format!("{modules}_{}", joints.name()));
            let joints_n = 2 * modules;
            assert_eq!(model.nu(), joints_n, "{modules} {joints:?}");
            assert_eq!(model.njnt(), joints_n + 1, "hinges and the free joint");
            assert_eq!(model.nbody(), joints_n + 2, "links and the world");
            let mut data = Data::new(&model).unwrap();
            for _ in 0..500 {
                data.step().unwrap();
            }
            assert!(data.qpos().iter().all(|q| q.is_finite()));
        }
    }
}

/// The largest sideways (y) excursion of any link after the second joint is driven to 0.8 rad.
fn sideways_m(joints: JointArrangement) -> f64 {
    let parameters = SnakeParameters {
        joints,
        ..SnakeParameters::default()
    };
    let model = compiled(&parameters, &format!("bend_{}", joints.name()));
    let mut data = Data::new(&model).unwrap();
    data.ctrl_mut()[1] = 0.8;
    for _ in 0..1000 {
        data.step().unwrap();
    }
    data.kinematics().unwrap();
    data.xpos().iter().map(|p| p[1].abs()).fold(0.0, f64::max)
}

#[test]
fn a_pitch_yaw_snake_bends_sideways_and_a_pitch_snake_stays_in_its_plane() {
    let (planar, bent) = (
        sideways_m(JointArrangement::Pitch),
        sideways_m(JointArrangement::PitchYaw),
    );
    assert!(
        planar < 1e-6,
        "pitch joints moved the tail sideways by {planar} m"
    );
    // the yawing joint swings the two links ahead of it out by 7 cm (its 0.52 N m cannot drag
    // the seven behind it against the floor's friction)
    assert!(bent > 0.05, "pitch-yaw links sideways by only {bent} m");
}

#[test]
fn bad_generator_arguments_are_one_line_errors_and_write_nothing() {
    let dir = scratch("model_bad");
    let out = dir.join("bad.xml");
    for (args, needle) in [
        (vec!["--modules", "0"], "--modules"),
        (vec!["--modules", "17"], "--modules"),
        (vec!["--joints", "roll"], "--joints"),
        (vec!["--link-mass-kg", "-1"], "--link-mass-kg"),
        (vec!["--friction", "nan"], "--friction"),
        (vec!["--timestep-ms", "0"], "--timestep-ms"),
        (vec!["--integrator", "leapfrog"], "--integrator"),
    ] {
        let mut all = vec!["model", "--out", out.to_str().unwrap()];
        all.extend_from_slice(&args);
        assert_one_line_error(&snakegait(&all), &[needle]);
        assert!(!out.exists(), "{args:?} wrote a file");
    }
}

/// A gait of Table 2 at `freq_deg` for 20 slots (10 s) from rest: the centre of mass's (dx, dy)
/// in metres and the net roll of the middle link (link 5) about the body's long axis in degrees,
/// unwrapped control step by control step.
fn motion(model: &str, preset: GaitPreset, freq_deg: f64) -> (f64, f64, f64) {
    let model = Model::from_xml(model).unwrap();
    let config = EnvConfig {
        gait: preset.gait().into(),
        ..EnvConfig::default()
    };
    let mut env = SnakeEnv::new(&model, config).unwrap();
    let roll_of = |env: &SnakeEnv| {
        // the link's y axis (column 1 of its rotation) seen in the world's y-z plane
        let m = env.data().xmat()[5];
        m[7].atan2(m[4])
    };
    let start = env.com();
    let (mut roll, mut last) = (0.0, roll_of(&env));
    for _ in 0..200 {
        env.step_control(freq_deg).unwrap();
        let now = roll_of(&env);
        roll += (now - last + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        last = now;
    }
    let end = env.com();
    (end[0] - start[0], end[1] - start[1], roll.to_degrees())
}

/// Table 2 as written on the two models (models/README.md, "Table 2 on the two models").
#[test]
fn on_the_3d_model_table_2s_rolling_gait_rolls_and_its_side_winding_stays_planar() {
    // pitch-yaw: lateral rolling (20, 20) rolls over and over and travels sideways
    let (dx, dy, roll) = motion("models/snake8_3d.xml", GaitPreset::LateralRolling2, 10.0);
    assert!(roll.abs() > 720.0, "rolled only {roll} deg");
    assert!(dy.abs() > 3.0 * dx.abs(), "dx {dx}, dy {dy}: not sideways");
    // linear progression (30, 0) leaves the yaw joints still: forward, no roll
    let (dx, dy, roll) = motion("models/snake8_3d.xml", GaitPreset::LinearProgression1, 22.0);
    assert!(
        dx > 0.1 && dy.abs() < 1e-3 && roll.abs() < 1.0,
        "{dx} {dy} {roll}"
    );
    // side-winding as written (A_f = 0) is the same planar wave: no sideways motion at all
    let (_, dy, roll) = motion("models/snake8_3d.xml", GaitPreset::SideWinding1, 22.0);
    assert!(
        dy.abs() < 1e-3 && roll.abs() < 1.0,
        "side-winding moved {dy} m sideways"
    );
    // the pitch-only snake never leaves its plane, whatever the gait
    let (_, dy, roll) = motion("models/snake8.xml", GaitPreset::LateralRolling2, 10.0);
    assert!(dy.abs() < 1e-6 && roll.abs() < 1e-3, "{dy} {roll}");
}

/// The compound serpenoid's families on the 3-D model (models/README.md, "Gait families"): 36
/// slots from rest, the last 32 measured.
fn family_motion(family: GaitFamily, amp_deg: f64, spatial_deg: f64, freq_deg: f64) -> Motion {
    let model = Model::from_xml("models/snake8_3d.xml").unwrap();
    measure(
        &model,
        family.gait(amp_deg, spatial_deg).into(),
        freq_deg,
        36,
        4,
        0.0,
    )
    .unwrap()
}

#[test]
fn on_the_3d_model_side_winding_goes_sideways_rolling_rolls_and_linear_progression_goes_forward() {
    // side-winding: the centre of mass moves across the body more than along it
    let side = family_motion(GaitFamily::SideWinding, 20.0, 45.0, 22.0);
    assert!(
        side.across_body_mps.abs() > 1.4 * side.along_body_mps.abs()
            && side.travel_speed_mps > 0.03,
        "{side:?}"
    );
    // lateral rolling: the body turns about its long axis, more than two turns, and travels across
    let rolling = family_motion(GaitFamily::LateralRolling, 20.0, 0.0, 10.0);
    assert!(rolling.roll_deg.abs() > 720.0, "{rolling:?}");
    assert!(
        rolling.across_body_mps.abs() > 5.0 * rolling.along_body_mps.abs(),
        "{rolling:?}"
    );
    // helix rolling coils and rolls too
    let helix = family_motion(GaitFamily::HelixRolling, 45.0, 30.0, 10.0);
    assert!(helix.roll_deg.abs() > 720.0, "{helix:?}");
    // linear progression: forward along its own axis, heading 0, no roll, nothing sideways
    let linear = family_motion(GaitFamily::LinearProgression, 30.0, 45.0, 22.0);
    assert!(
        linear.along_body_mps > 0.05 && linear.heading_deg.abs() < 1.0,
        "{linear:?}"
    );
    assert!(
        linear.across_body_mps.abs() < 1e-3 && linear.roll_deg.abs() < 1.0,
        "{linear:?}"
    );
    // the planar snake cannot leave its plane with the same side-winding gait
    let planar = Model::from_xml("models/snake8.xml").unwrap();
    let gait = GaitFamily::SideWinding.gait(20.0, 45.0).into();
    let flat = measure(&planar, gait, 22.0, 36, 4, 0.0).unwrap();
    assert!(
        flat.velocity_y_mps.abs() < 1e-6 && flat.roll_deg.abs() < 1e-3,
        "{flat:?}"
    );
}

#[test]
fn mujocos_plane_contact_lists_world_y_friction_first_as_the_anisotropic_floor_assumes() {
    // a box pushed by sideways gravity slides along the direction of the pair's smaller
    // coefficient: the first one acts along world y
    let dir = scratch("model_friction_axes");
    let slide = |gravity: &str| {
        let path = dir.join(format!("box_{}.xml", gravity.replace(' ', "_")));
        std::fs::write(
            &path,
            format!(
                r#"<mujoco><option timestep="0.002" gravity="{gravity}"/><worldbody>
<geom name="floor" type="plane" size="5 5 0.1" contype="0" conaffinity="1"/>
<body pos="0 0 0.05"><freejoint/><geom name="box" type="box" size="0.05 0.05 0.05" contype="1" conaffinity="0"/></body>
</worldbody><contact><pair geom1="floor" geom2="box" condim="3" friction="0.1 1 0.005 0.0001 0.0001"/></contact></mujoco>"#
            ),
        )
        .unwrap();
        let model = Model::from_xml(&path).unwrap();
        let mut data = Data::new(&model).unwrap();
        for _ in 0..500 {
            data.step().unwrap();
        }
        [data.qpos()[0], data.qpos()[1]]
    };
    let pushed_along_x = slide("3 0 -9.81");
    let pushed_along_y = slide("0 3 -9.81");
    assert!(
        pushed_along_x[0].abs() < 1e-3,
        "x held by mu = 1: {pushed_along_x:?}"
    );
    assert!(
        pushed_along_y[1] > 0.5,
        "y slides with mu = 0.1: {pushed_along_y:?}"
    );
    // and the generator writes an anisotropic floor in that order, through pairs only
    let floor = SnakeParameters {
        friction: 0.5,
        friction_across: Some(1.0),
        ..SnakeParameters::default()
    };
    let xml = floor.mjcf().unwrap();
    assert!(xml.contains(r#"<pair geom1="floor" geom2="shell_9" condim="3" friction="1 0.5 "#));
    assert!(
        xml.contains(r#"name="floor" type="plane" size="20 20 0.1" contype="0" conaffinity="0""#)
    );
    let model = compiled(&floor, "anisotropic");
    let mut data = Data::new(&model).unwrap();
    for _ in 0..100 {
        data.step().unwrap();
    }
    assert!(
        data.ncon() > 0,
        "the links rest on the floor through the pairs"
    );
}

#[test]
fn along_the_direction_of_travel_a_sideways_gait_reaches_its_goal() {
    // the paper's gait rolls sideways on the 3-D model (+0.74 m across, -0.35 m along x in 10 s)
    let model = Model::from_xml("models/snake8_3d.xml").unwrap();
    let episode = |direction: Direction| {
        let config = EnvConfig {
            direction,
            goal_distance_m: 0.3,
            max_slots: 30,
            ..EnvConfig::default()
        };
        let mut env = SnakeEnv::new(&model, config).unwrap();
        let start = env.com();
        let mut reports = Vec::new();
        loop {
            let report = env.step_slot(10.0).unwrap();
            let done = report.terminated || report.truncated;
            reports.push(report);
            if done {
                return (start, reports);
            }
        }
    };
    let (start, travel) = episode(Direction::Travel);
    let last = travel.last().unwrap();
    assert!(last.terminated, "never reached 0.3 m: {}", last.progress_m);
    // progress is the distance from the start in the floor plane...
    let distance = (last.com[0] - start[0]).hypot(last.com[1] - start[1]);
    assert!((last.progress_m - distance).abs() < 1e-12);
    // ... and the slots' velocities along the travel direction add up to about that distance
    let travelled: f64 = travel.iter().map(|r| r.velocity_mps * 0.5).sum();
    assert!(
        (travelled - distance).abs() < 0.15 * distance,
        "{travelled} vs {distance}"
    );
    // forward (x, the paper's) the same gait goes backwards and never gets there
    let (_, forward) = episode(Direction::Forward);
    let last = forward.last().unwrap();
    assert!(
        last.truncated && last.progress_m < 0.3,
        "{}",
        last.progress_m
    );
}

#[test]
fn snakes_of_two_and_eight_modules_crawl_with_3_to_the_n_fuzzy_states_and_every_learner_learns() {
    use rand::SeedableRng;
    use snakegait::agents::deep::{DqnConfig, OnPolicyConfig, Rollout};
    use snakegait::agents::episode::{play_episode, Policy};
    use snakegait::agents::mo_dqn::MoDqnConfig;
    use snakegait::agents::mo_ec::MoEcConfig;
    use snakegait::agents::registry::{Hyperparameters, LEARNERS};
    use snakegait::agents::tabular::TabularConfig;
    use snakegait::env::{LearningEnv, LearningTask, Normalization};
    use snakegait::fuzzy::{FuzzyConfig, ModuleFis, StateEncoder};
    // small buffers and rollouts, so every deep learner takes gradient steps within 12 slots
    let dqn = DqnConfig {
        learning_starts: 4,
        batch_size: 4,
        ..DqnConfig::default()
    };
    let ppo = OnPolicyConfig {
        n_steps: Rollout::Slots(6),
        ..OnPolicyConfig::ppo()
    };
    let (tabular, mo_dqn) = (TabularConfig::default(), MoDqnConfig::default());
    let (ac, vpg) = (OnPolicyConfig::ac(), OnPolicyConfig::vpg());
    let mo_ec = MoEcConfig::default();
    let hyperparameters = Hyperparameters {
        tabular: &tabular,
        dqn: &dqn,
        mo_dqn: &mo_dqn,
        ppo: &ppo,
        ac: &ac,
        vpg: &vpg,
        mo_ec: &mo_ec,
    };
    for modules in [2, 8] {
        let model = compiled(
            &SnakeParameters {
                modules,
                ..SnakeParameters::default()
            },
            &format!("modules_{modules}"),
        );
        let task = LearningTask {
            actions_deg: vec![10.0, 22.0, 31.0],
            normalization: Normalization {
                p_min_w: 0.0,
                p_max_w: 0.5 * modules as f64,
                v_min_mps: 0.0,
                v_max_mps: 0.1,
                joint_p_max_w: 0.25,
            },
            velocity: Default::default(),
            terminal_at_goal: false,
            encoder: StateEncoder::new(ModuleFis::table3(FuzzyConfig::default().variable(0.25))),
        };
        let config = EnvConfig {
            max_slots: 12,
            ..EnvConfig::default()
        };
        let mut env = LearningEnv::new(&model, config, task.into(), 0.5).unwrap();
        let spaces = env.spaces();
        assert_eq!(spaces.modules, modules);
        assert_eq!(
            spaces.states,
            3usize.pow(modules as u32),
            "eq. (20): 3^N states"
        );
        assert_eq!(spaces.observation_len, 3 * 2 * modules);
        // the paper's gait (eq. 5, the default) at F = 22 moves the snake forward
        env.reset(0).unwrap();
        let mut last = None;
        for _ in 0..12 {
            let step = env.step(1).unwrap();
            assert_eq!(step.slot.joint_power_w.len(), 2 * modules);
            assert_eq!(step.observation.continuous.len(), spaces.observation_len);
            assert!(step.observation.state < spaces.states);
            last = Some(step);
        }
        let progress = last.unwrap().slot.progress_m;
        assert!(progress > 0.01, "{modules} modules: {progress} m in 6 s");
        // every learner of the registry is built for these spaces and learns from its episodes
        for learner in &LEARNERS {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let mut agent = (learner.build)(&hyperparameters, &spaces, &mut rng).unwrap();
            for seed in 0..2 {
                let mut policy = Policy::Learning(agent.as_mut(), &mut rng);
                play_episode(
                    &mut env,
                    &mut policy,
                    seed,
                    None,
                    |action, observation, _| {
                        assert!(action < spaces.actions);
                        assert_eq!(observation.continuous.len(), spaces.observation_len);
                    },
                )
                .unwrap();
            }
            let greedy = agent.greedy_action(&Observation::initial(spaces.observation_len), 0.5);
            assert!(greedy < spaces.actions, "{}", learner.name);
            if learner.family == snakegait::agents::registry::Family::Tabular {
                assert_eq!(agent.state_beliefs(0.5).len(), spaces.states);
            }
        }
    }
}
