//! Physical properties of the model and environment on the real MuJoCo 2.2.2 (no mocks).

use rand::{Rng, SeedableRng};
use snakegait::env::{EnvConfig, SlotReport, SnakeEnv, VelocityPoint};
use snakegait::mujoco::Model;
use snakegait::robot::gait::PhaseMode;
use snakegait::robot::{kinematics, PAPER_ACTIONS_DEG};
use std::sync::Arc;

fn model() -> Arc<Model> {
    Model::from_xml("models/snake8.xml").expect("shipped model loads")
}

fn constant_rollout(
    model: &Arc<Model>,
    freq_deg: f64,
    slots: usize,
) -> (SnakeEnv, Vec<SlotReport>) {
    let mut env = SnakeEnv::new(model, EnvConfig::default()).unwrap();
    let reports = (0..slots)
        .map(|_| env.step_slot(freq_deg).unwrap())
        .collect();
    (env, reports)
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    sum / n as f64
}

#[test]
fn every_action_crawls_forward_straight_and_upright() {
    let model = model();
    for freq in PAPER_ACTIONS_DEG {
        let (env, reports) = constant_rollout(&model, freq, 40);
        let last = reports.last().unwrap();
        assert!(
            last.progress_m > 0.02,
            "F = {freq}: head progressed only {} m",
            last.progress_m
        );
        let lateral = (last.head[1] - reports[0].head[1]).abs();
        assert!(
            lateral < 0.1 * last.progress_m,
            "F = {freq}: lateral drift {lateral} m"
        );
        // upright: every link's local y axis stays horizontal (no roll over onto its side)
        for xmat in &env.data().xmat()[1..] {
            assert!(
                xmat[4] > 0.95,
                "F = {freq}: a link rolled (y axis y-component {})",
                xmat[4]
            );
        }
    }
}

#[test]
fn velocity_and_power_rise_with_frequency() {
    let model = model();
    let summary: Vec<(f64, f64)> = PAPER_ACTIONS_DEG
        .iter()
        .map(|&freq| {
            let (_, reports) = constant_rollout(&model, freq, 40);
            (
                mean(reports.iter().map(|r| r.power_w)),
                mean(reports.iter().map(|r| r.velocity_mps)),
            )
        })
        .collect();
    for pair in summary.windows(2) {
        assert!(
            pair[1].0 > pair[0].0,
            "power does not rise with F: {summary:?}"
        );
        assert!(
            pair[1].1 > pair[0].1,
            "velocity does not rise with F: {summary:?}"
        );
    }
    // a real trade-off: the fastest action costs the most power, the cheapest is the slowest
    let cheapest = summary.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    assert!(summary.last().unwrap().0 > 3.0 * cheapest);
}

#[test]
fn every_action_reaches_the_goal_within_the_slot_cap() {
    let model = model();
    for freq in PAPER_ACTIONS_DEG {
        let mut env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
        let last = loop {
            let report = env.step_slot(freq).unwrap();
            if report.terminated || report.truncated {
                break report;
            }
        };
        assert!(
            last.terminated,
            "F = {freq}: truncated after {} slots at {} m",
            last.slot, last.progress_m
        );
        assert!(last.progress_m >= 0.5 && last.slot < 400);
    }
}

#[test]
fn slot_power_sums_modules_and_joints() {
    let (_, reports) = constant_rollout(&model(), 22.0, 5);
    for r in &reports {
        let modules: f64 = (1..=4).map(|j| r.module_power_w(j)).sum();
        assert!((modules - r.power_w).abs() < 1e-12);
        assert!(r.joint_power_w.iter().all(|p| p.is_finite() && *p >= 0.0));
        // the eq. (10) speed (the head's) is never below the head's forward velocity's magnitude
        assert!(r.speed_eq10_mps + 1e-12 >= r.head_velocity_mps.abs());
        assert!((r.t_end_s - 0.5 * r.slot as f64).abs() < 1e-9);
    }
}

#[test]
fn eq1_joint_angles_and_eq3_chain_match_mujoco() {
    let model = model();
    let mut env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
    for _ in 0..12 {
        env.step_slot(18.0).unwrap();
        let data = env.data();
        let layout = env.layout();
        let thetas: Vec<f64> = layout
            .link_bodies
            .iter()
            .map(|&b| kinematics::link_angle(&data.xmat()[b]))
            .collect();
        let phi = kinematics::joint_angles(&thetas);
        assert_eq!(phi.len(), layout.joints());
        for (joint, (angle, &adr)) in phi.iter().zip(&layout.joint_qpos).enumerate() {
            let q = data.qpos()[adr];
            assert!(
                (angle - q).abs() < 1e-9,
                "joint {}: eq. (1) {angle} vs qpos {q}",
                joint + 1
            );
        }
        // planar forward kinematics from the head pose reproduces every link's centre (x, z)
        let head = data.xipos()[layout.link_bodies[0]];
        let centres = kinematics::chain_centres(
            [head[0], head[2]].into(),
            thetas[0],
            &phi,
            layout.joint_spacing_m,
        );
        for (centre, &body) in centres.iter().zip(&layout.link_bodies) {
            let com = data.xipos()[body];
            assert!((centre.x - com[0]).abs() < 1e-9 && (centre.y - com[2]).abs() < 1e-9);
        }
        let com = kinematics::centre_of_mass_xy(
            &layout
                .link_bodies
                .iter()
                .map(|&b| data.xipos()[b])
                .collect::<Vec<_>>(),
        );
        assert!(com.x < head[0], "eq. (4) centre lies behind the head");
    }
}

/// Runs 30 control steps, switching the action every 7, and checks each held target against
/// `expected(t, freq, wave)` where `wave` is the sum of the frequencies of the earlier steps.
fn check_targets(phase: PhaseMode, expected: impl Fn(u64, f64, f64) -> f64) {
    let model = model();
    let mut env = SnakeEnv::new(
        &model,
        EnvConfig {
            phase,
            ..EnvConfig::default()
        },
    )
    .unwrap();
    let gait = env.config().gait;
    let mut wave = 0.0;
    for t in 0..30u64 {
        let freq = PAPER_ACTIONS_DEG[(t as usize / 7) % 5];
        assert_eq!(env.control_step(), t);
        env.step_control(freq).unwrap();
        let at = expected(t, freq, wave);
        for joint in 0..env.layout().joints() {
            let ctrl = env.data().ctrl()[env.layout().joint_actuator[joint]];
            assert_eq!(
                ctrl,
                gait.joint_angle_at_wave_deg(joint + 1, at).to_radians(),
                "{phase:?}, t = {t}"
            );
        }
        wave += freq;
    }
}

#[test]
fn literal_phase_targets_follow_eq5_exactly() {
    // eq. (5) with t since the episode start, even across action changes
    check_targets(PhaseMode::Literal, |t, freq, _| freq * t as f64);
}

#[test]
fn continuous_phase_is_eq5_for_a_constant_action_and_never_jumps() {
    // the phase is the sum of the frequencies so far: F t for a constant F, no jump at a switch
    check_targets(PhaseMode::Continuous, |_, _, wave| wave);
    let model = model();
    let mut env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
    let gait = env.config().gait;
    for t in 0..25u64 {
        env.step_control(18.0).unwrap();
        for joint in 0..env.layout().joints() {
            let ctrl = env.data().ctrl()[env.layout().joint_actuator[joint]];
            assert_eq!(
                ctrl,
                gait.joint_angle_at_wave_deg(joint + 1, 18.0 * t as f64)
                    .to_radians()
            );
        }
    }
}

#[test]
fn random_action_switching_for_1000_slots_stays_clean() {
    let model = model();
    let mut env = SnakeEnv::new(
        &model,
        EnvConfig {
            max_slots: 2000,
            ..EnvConfig::default()
        },
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let freq = PAPER_ACTIONS_DEG[rng.random_range(0..5)];
        let report = env
            .step_slot(freq)
            .expect("no MuJoCo warning, no non-finite state");
        assert!(report
            .observation
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 2.0));
        assert!(report.power_w.is_finite());
    }
    assert_eq!(env.data().warning_count(), 0);
}

#[test]
fn identical_inputs_give_identical_rollouts_across_threads() {
    let model = model();
    let csv = |freq: f64| {
        let (_, reports) = constant_rollout(&model, freq, 20);
        snakegait::env::rollout::to_csv(8, &reports)
    };
    let sequential = [csv(12.0), csv(31.0)];
    assert_eq!(sequential[0], csv(12.0));
    let parallel = std::thread::scope(|scope| {
        let a = scope.spawn(|| csv(12.0));
        let b = scope.spawn(|| csv(31.0));
        [a.join().unwrap(), b.join().unwrap()]
    });
    assert_eq!(sequential, parallel);
}

#[test]
fn reset_restores_the_episode_start() {
    let model = model();
    let (mut env, first) = constant_rollout(&model, 22.0, 6);
    env.reset().unwrap();
    let again: Vec<_> = (0..6).map(|_| env.step_slot(22.0).unwrap()).collect();
    assert_eq!(first, again);
}

#[test]
fn cloned_env_continues_identically() {
    let model = model();
    let (mut env, _) = constant_rollout(&model, 18.0, 4);
    let mut fork = env.clone();
    for freq in [31.0, 10.0, 22.0] {
        assert_eq!(env.step_slot(freq).unwrap(), fork.step_slot(freq).unwrap());
    }
}

fn sd(values: &[f64]) -> f64 {
    let m = mean(values.iter().copied());
    (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
}

#[test]
fn centre_of_mass_velocity_is_locomotion_without_the_heads_swing() {
    let model = model();
    for freq in PAPER_ACTIONS_DEG {
        let (_, reports) = constant_rollout(&model, freq, 80);
        // slots 5-80: after the 2 s start-up from the straight pose
        let steady = &reports[4..];
        let head: Vec<f64> = steady.iter().map(|r| r.head_velocity_mps).collect();
        let com: Vec<f64> = steady.iter().map(|r| r.com_velocity_mps).collect();
        let (head_mean, com_mean) = (mean(head.iter().copied()), mean(com.iter().copied()));
        let summary = format!(
            "F = {freq}: mean head {head_mean:.4} com {com_mean:.4}, per-slot SD head {:.4} com {:.4}",
            sd(&head),
            sd(&com)
        );
        println!("{summary}");
        assert!((com_mean / head_mean - 1.0).abs() < 0.05, "{summary}");
        // At F = 12 and 18 the head barely swings in x (per-slot SD 0.038 and 0.042 m/s against
        // 0.105-0.110 at F = 10 and 22, measured, models/README.md): there the centre of mass is
        // no quieter than the head, and at most 30 % noisier; elsewhere it is quieter.
        if freq == 12.0 || freq == 18.0 {
            assert!(sd(&com) < 1.3 * sd(&head), "{summary}");
        } else {
            assert!(sd(&com) < sd(&head), "{summary}");
        }
        // the default measuring point is the centre of mass, and it is the robot's mass centre
        assert!(steady.iter().all(|r| r.velocity_mps == r.com_velocity_mps));
    }
    let env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
    let masses: Vec<f64> = env
        .layout()
        .link_bodies
        .iter()
        .map(|&b| model.body_mass()[b])
        .collect();
    let total: f64 = masses.iter().sum();
    let x: f64 = env
        .layout()
        .link_bodies
        .iter()
        .zip(&masses)
        .map(|(&b, m)| m * env.data().xipos()[b][0])
        .sum::<f64>()
        / total;
    assert!((env.com()[0] - x).abs() < 1e-12);
}

#[test]
fn the_goal_and_progress_follow_the_velocity_point() {
    let model = model();
    for point in [VelocityPoint::Com, VelocityPoint::Head] {
        let config = EnvConfig {
            velocity_point: point,
            ..EnvConfig::default()
        };
        let mut env = SnakeEnv::new(&model, config).unwrap();
        let (start_head, start_com) = (env.head()[0], env.com()[0]);
        let last = loop {
            let report = env.step_slot(22.0).unwrap();
            if report.terminated {
                break report;
            }
        };
        let progress = match point {
            VelocityPoint::Com => last.com[0] - start_com,
            VelocityPoint::Head => last.head[0] - start_head,
        };
        assert_eq!(last.progress_m, progress, "{point:?}");
        assert!(progress >= 0.5);
    }
}
