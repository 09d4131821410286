//! One gait from rest on one floor: power, velocity along its own direction of travel, heading,
//! roll and cost of transport over a window after the start-up (models/README.md, "Gait
//! families").

use crate::env::{EnvConfig, SnakeEnv};
use crate::error::Result;
use crate::mujoco::Model;
use crate::records::gaits::{Motion, MIN_TRAVEL_SPEED_MPS};
use crate::robot::Gait;
use std::sync::Arc;

/// Runs `gait` at frequency `freq_deg` from rest (lifted by `lift_m`) for `slots` slots and
/// measures the last `slots - skip_slots`.
pub fn measure(
    model: &Arc<Model>,
    gait: Gait,
    freq_deg: f64,
    slots: usize,
    skip_slots: usize,
    lift_m: f64,
) -> Result<Motion> {
    let config = EnvConfig {
        gait,
        start_lift_m: lift_m,
        max_slots: slots,
        // the window, not a goal, ends a measurement
        goal_distance_m: f64::MAX,
        ..EnvConfig::default()
    };
    let mut env = SnakeEnv::new(model, config)?;
    let middle = env.layout().link_bodies[env.layout().link_bodies.len() / 2];
    let roll_of = |env: &SnakeEnv| {
        // the link's y axis (column 1 of its rotation) seen in the world's y-z plane
        let m = env.data().xmat()[middle];
        m[7].atan2(m[4])
    };
    for _ in 0..skip_slots {
        env.step_slot(freq_deg)?;
    }
    let (start, started_s) = (env.com(), env.data().time());
    let (mut roll, mut last, mut power_sum_w) = (0.0, roll_of(&env), 0.0);
    let (mut com, mut along_m, mut across_m) = (start, 0.0, 0.0);
    // the straight start's axis until the body has one of its own
    let mut axis = body_axis(&env).unwrap_or([1.0, 0.0]);
    for _ in skip_slots..slots {
        let report = env.step_slot_watched(freq_deg, |env| {
            let now = roll_of(env);
            roll += (now - last + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            last = now;
            axis = body_axis(env).unwrap_or(axis);
            let now = env.com();
            let (dx, dy) = (now[0] - com[0], now[1] - com[1]);
            along_m += dx * axis[0] + dy * axis[1];
            across_m += dy * axis[0] - dx * axis[1];
            com = now;
        })?;
        power_sum_w += report.power_w;
    }
    let window_s = env.data().time() - started_s;
    let end = env.com();
    let (dx, dy) = (end[0] - start[0], end[1] - start[1]);
    let travel_speed_mps = dx.hypot(dy) / window_s;
    let power_w = power_sum_w / (slots - skip_slots) as f64;
    let mass = model.body_mass();
    let weight_n = env
        .layout()
        .link_bodies
        .iter()
        .map(|&b| mass[b])
        .sum::<f64>()
        * model.gravity()[2].abs();
    Ok(Motion {
        power_w,
        velocity_x_mps: dx / window_s,
        velocity_y_mps: dy / window_s,
        travel_speed_mps,
        heading_deg: dy.atan2(dx).to_degrees(),
        body_heading_deg: axis[1].atan2(axis[0]).to_degrees(),
        along_body_mps: along_m / window_s,
        across_body_mps: across_m / window_s,
        roll_deg: roll.to_degrees(),
        cost_of_transport: (travel_speed_mps >= MIN_TRAVEL_SPEED_MPS)
            .then(|| power_w / (weight_n * travel_speed_mps)),
    })
}

/// The direction the body points, seen from above: the mean of its links' forward (x) axes
/// projected on the floor, as a unit vector; `None` while that mean is shorter than
/// [`MIN_AXIS`] (the body is curled or stands on end, and has no axis to speak of).
fn body_axis(env: &SnakeEnv) -> Option<[f64; 2]> {
    let links = &env.layout().link_bodies;
    let xmat = env.data().xmat();
    let (x, y) = links.iter().fold((0.0, 0.0), |(x, y), &body| {
        // the link's x axis in world coordinates is its rotation's first column
        (x + xmat[body][0], y + xmat[body][3])
    });
    let (x, y) = (x / links.len() as f64, y / links.len() as f64);
    let length = x.hypot(y);
    (length >= MIN_AXIS).then(|| [x / length, y / length])
}

/// Shortest mean link axis that still gives the body a direction (a straight body's is 1).
const MIN_AXIS: f64 = 0.2;
