//! Every rule a config value must meet, in one place. Rules are data where they repeat
//! (`Rule` lists checked by `first_violation`); a violation is an `Error::InvalidValue` naming
//! the dotted key and the value, which loading attributes to the file and any `--set` override.
//! The environment's own rules ([`crate::env::EnvConfig::validate`]) and the gait's and fuzzy
//! memberships' are theirs, called from here rather than repeated.

use super::{ExperimentConfig, ScenarioConfig};
use crate::error::Result;
use crate::records::{is_identifier, Method, IDENTIFIER_RULE};

/// One condition on one value.
struct Rule {
    key: String,
    value: String,
    ok: bool,
    reason: String,
}

fn rule(key: impl Into<String>, value: impl ToString, ok: bool, reason: impl Into<String>) -> Rule {
    Rule {
        key: key.into(),
        value: value.to_string(),
        ok,
        reason: reason.into(),
    }
}

/// The first rule that fails, as an error.
fn first_violation(rules: impl IntoIterator<Item = Rule>) -> Result<()> {
    match rules.into_iter().find(|r| !r.ok) {
        Some(r) => Err(crate::invalid!(r.key, r.value, r.reason)),
        None => Ok(()),
    }
}

fn unit_interval(v: f64) -> bool {
    (0.0..=1.0).contains(&v)
}

/// Upper bounds of every size a user sets (README, key table): far above any run this project
/// makes, low enough that nothing a user types can abort an allocation or hang a start. Each is
/// (dotted key, value, largest accepted).
fn size_bounds(c: &ExperimentConfig) -> Vec<(String, u64, u64)> {
    let mut bounds = vec![
        (
            "seeds".to_string(),
            u64::from(c.seeds),
            u64::from(crate::records::MAX_SEEDS),
        ),
        (
            "episodes".into(),
            u64::from(c.episodes),
            u64::from(crate::records::MAX_EPISODES),
        ),
        (
            "env.control_steps_per_slot".into(),
            c.env.control_steps_per_slot as u64,
            1_000,
        ),
        ("env.max_slots".into(), c.env.max_slots as u64, 100_000),
        (
            "calibration.slots".into(),
            c.calibration.slots as u64,
            10_000,
        ),
        (
            "report.steady_window".into(),
            u64::from(c.report.steady_window),
            1_000_000,
        ),
        (
            "report.curve_block".into(),
            u64::from(c.report.curve_block),
            1_000_000,
        ),
        (
            "report.hold_evaluations".into(),
            u64::from(c.report.hold_evaluations),
            1_000,
        ),
        (
            "report.front_weights".into(),
            c.report.front_weights.len() as u64,
            101,
        ),
        (
            "dqn.buffer_size".into(),
            c.dqn.buffer_size as u64,
            1_000_000,
        ),
        ("dqn.batch_size".into(), c.dqn.batch_size as u64, 100_000),
        (
            "dqn.gradient_steps".into(),
            c.dqn.gradient_steps as u64,
            1_000,
        ),
    ];
    for (section, p) in [("ppo", &c.ppo), ("ac", &c.ac), ("vpg", &c.vpg)] {
        bounds.extend([
            (
                format!("{section}.n_steps"),
                usize::from(p.n_steps) as u64,
                1_000_000,
            ),
            (
                format!("{section}.batch_size"),
                usize::from(p.batch_size) as u64,
                1_000_000,
            ),
            (format!("{section}.n_epochs"), p.n_epochs as u64, 1_000),
            (
                format!("{section}.value_epochs"),
                p.value_epochs as u64,
                1_000,
            ),
        ]);
    }
    bounds
}

/// Most episode records a run may hold (each about 1 kB in memory until the final write, measured
/// on the full run: 535 MB for 600,000 rows): the start-up estimate refuses more.
pub(crate) const MAX_EPISODE_ROWS: u64 = 20_000_000;

impl ExperimentConfig {
    /// Checks every value; the first problem is an `Error::InvalidValue` naming key and value.
    pub fn validate(&self) -> Result<()> {
        let model_problem = if self.model.is_dir() {
            Some("is a folder, not a model file")
        } else if !self.model.exists() {
            Some("model file not found")
        } else if !self.model.is_file() {
            Some("is not a regular file")
        } else {
            None
        };
        first_violation([
            rule(
                "name",
                format!("{:?}", self.name),
                is_identifier(&self.name),
                IDENTIFIER_RULE,
            ),
            rule(
                "model",
                format!("{:?}", self.model.display().to_string()),
                model_problem.is_none(),
                model_problem.unwrap_or_default(),
            ),
            rule("seeds", self.seeds, self.seeds >= 1, "must be at least 1"),
            rule(
                "episodes",
                self.episodes,
                self.episodes >= 1,
                "must be at least 1",
            ),
            rule(
                "methods",
                "[]",
                !self.methods.is_empty(),
                "name at least one method",
            ),
        ])?;
        first_violation(size_bounds(self).into_iter().map(|(key, value, max)| {
            rule(key, value, value <= max, format!("must be at most {max}"))
        }))?;
        self.validate_methods()?;
        if self.scenarios.is_empty() {
            return Err(crate::invalid!(
                "scenarios",
                "[]",
                "define at least one [[scenarios]]",
            ));
        }
        let rows = self.methods.len() as u64
            * u64::from(self.seeds)
            * self.scenarios.len() as u64
            * u64::from(self.episodes);
        if rows > MAX_EPISODE_ROWS {
            return Err(crate::invalid!(
                "episodes",
                self.episodes,
                format!(
                    "methods x seeds x scenarios x episodes = {rows} episode records, about {} GB in memory; at most {MAX_EPISODE_ROWS}",
                    rows / 1_000_000
                ),
            ));
        }
        self.tabular.validate("tabular")?;
        for (index, scenario) in self.scenarios.iter().enumerate() {
            self.validate_scenario(index, scenario)?;
            if let Some(own) = &scenario.tabular {
                own.validate(&format!("scenarios[{index}].tabular"))?;
            }
        }
        self.dqn.validate()?;
        self.mo_dqn.validate()?;
        self.mo_ec.validate()?;
        for (section, config) in [("ppo", &self.ppo), ("ac", &self.ac), ("vpg", &self.vpg)] {
            config.validate(section)?;
        }
        self.validate_actions()?;
        self.env_config()?.validate()?;
        self.validate_calibration()?;
        self.fuzzy.validate()?;
        if let Some(dt) = self.physics.timestep_s {
            use crate::mujoco::{MAX_TIMESTEP_S, MIN_TIMESTEP_S};
            first_violation([rule(
                "physics.timestep_s",
                dt,
                dt.is_finite() && (MIN_TIMESTEP_S..=MAX_TIMESTEP_S).contains(&dt),
                format!("must be between {MIN_TIMESTEP_S} and {MAX_TIMESTEP_S} s"),
            )])?;
        }
        self.optimum.validate()?;
        self.validate_render()?;
        let report = &self.report;
        report.settings().validate()?;
        first_violation([rule(
            "report.oracle_starts",
            report.oracle_starts,
            (1..=64).contains(&report.oracle_starts),
            "must be in 1..=64",
        )])?;
        first_violation(report.front_weights.iter().enumerate().map(|(index, &w)| {
            rule(
                format!("report.front_weights[{index}]"),
                w,
                unit_interval(w),
                "must be in [0, 1]",
            )
        }))
    }

    fn validate_render(&self) -> Result<()> {
        use crate::mujoco::render::MAX_SIDE;
        let render = &self.render;
        let dt = self.env.control_dt_s;
        first_violation([
            rule(
                "render.seed",
                render.seed,
                render.seed < self.seeds,
                format!("must be below seeds ({})", self.seeds),
            ),
            rule(
                "render.width",
                render.width,
                (1..=MAX_SIDE).contains(&render.width),
                format!("must be in 1..={MAX_SIDE} pixels"),
            ),
            rule(
                "render.height",
                render.height,
                (1..=MAX_SIDE).contains(&render.height),
                format!("must be in 1..={MAX_SIDE} pixels"),
            ),
            rule(
                "render.fps",
                render.fps,
                super::control_steps_per_frame(render.fps, dt).is_some(),
                format!(
                    "must be the control rate {} Hz divided by a whole number",
                    1.0 / dt
                ),
            ),
        ])
    }

    fn validate_methods(&self) -> Result<()> {
        for (index, name) in self.methods.iter().enumerate() {
            let key = format!("methods[{index}]");
            if Method::from_name(name).is_none() {
                let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                return Err(crate::invalid!(
                    key,
                    format!("{name:?}"),
                    format!("unknown method; known: {}", known.join(", ")),
                ));
            }
            if self.methods[..index].contains(name) {
                return Err(crate::invalid!(key, format!("{name:?}"), "listed twice"));
            }
        }
        Ok(())
    }

    fn validate_scenario(&self, index: usize, scenario: &ScenarioConfig) -> Result<()> {
        let key = |field: &str| format!("scenarios[{index}].{field}");
        let name = format!("{:?}", scenario.name);
        first_violation([
            rule(
                key("name"),
                &name,
                is_identifier(&scenario.name),
                IDENTIFIER_RULE,
            ),
            rule(
                key("name"),
                &name,
                !self.scenarios[..index]
                    .iter()
                    .any(|s| s.name == scenario.name),
                "scenario names must be unique",
            ),
        ])?;
        let Some(first) = scenario.schedule.first() else {
            return Err(crate::invalid!(
                key("schedule"),
                "[]",
                "needs at least one {{ episode, w }}",
            ));
        };
        if first.episode != 0 {
            return Err(crate::invalid!(
                key("schedule[0].episode"),
                first.episode,
                "the first weight must start at episode 0",
            ));
        }
        for (step, change) in scenario.schedule.iter().enumerate() {
            let entry = |field: &str| key(&format!("schedule[{step}].{field}"));
            first_violation([
                rule(
                    entry("w"),
                    change.w,
                    change.w > 0.0 && change.w < 1.0,
                    "w must be in (0, 1)",
                ),
                rule(
                    entry("episode"),
                    change.episode,
                    change.episode < self.episodes,
                    format!("must be below episodes = {}", self.episodes),
                ),
                rule(
                    entry("episode"),
                    change.episode,
                    step == 0 || change.episode > scenario.schedule[step - 1].episode,
                    "schedule episodes must be strictly increasing",
                ),
            ])?;
        }
        Ok(())
    }

    fn validate_actions(&self) -> Result<()> {
        let key = if self.gait.actions.is_empty() {
            "gait.actions_deg"
        } else {
            "gait.actions"
        };
        crate::records::validate_actions(key, &self.gait.actions_deg)?;
        first_violation(self.gait.actions.iter().enumerate().flat_map(|(index, a)| {
            [
                rule(
                    format!("gait.actions[{index}].amp_deg"),
                    a.amp_deg,
                    (0.0..=90.0).contains(&a.amp_deg),
                    "must be within 0..=90 deg, the joint range",
                ),
                rule(
                    format!("gait.actions[{index}].spatial_deg"),
                    a.spatial_deg,
                    a.spatial_deg.is_finite(),
                    "must be a finite number",
                ),
            ]
        }))
    }

    fn validate_calibration(&self) -> Result<()> {
        let cal = &self.calibration;
        let fixed = [
            ("calibration.p_min_w", cal.p_min_w),
            ("calibration.p_max_w", cal.p_max_w),
            ("calibration.v_min_mps", cal.v_min_mps),
            ("calibration.v_max_mps", cal.v_max_mps),
            ("calibration.joint_p_max_w", cal.joint_p_max_w),
        ];
        first_violation(
            [rule(
                "calibration.slots",
                cal.slots,
                cal.slots >= 1,
                "must be at least 1",
            )]
            .into_iter()
            .chain(fixed.into_iter().map(|(key, value)| {
                rule(
                    key,
                    format!("{value:?}"),
                    value.is_none_or(f64::is_finite),
                    "must be finite",
                )
            }))
            .chain([rule(
                "calibration.joint_p_max_w",
                format!("{:?}", cal.joint_p_max_w),
                cal.joint_p_max_w.is_none_or(|v| v > 0.0),
                "must be positive",
            )]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;
    use std::path::Path;

    /// The shipped smoke config (unit tests run in the crate root).
    fn smoke() -> String {
        std::fs::read_to_string("experiments/smoke.toml").unwrap()
    }

    fn config(overrides: &[&str]) -> Result<ExperimentConfig> {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let path = Path::new("unit.toml");
        let config = super::super::overrides::resolve(path, &smoke(), &overrides)?;
        config
            .validate()
            .map_err(|err| super::super::overrides::attribute(err, path, &overrides))?;
        Ok(config)
    }

    /// The key and value of a rejected config.
    fn rejected(overrides: &[&str]) -> (String, String, String) {
        match config(overrides) {
            Err(Error::ConfigValue {
                key, value, origin, ..
            }) => (key, value, origin.unwrap_or_default()),
            Err(other) => panic!("not a value error: {other}"),
            Ok(_) => panic!("accepted: {overrides:?}"),
        }
    }

    #[test]
    fn the_good_config_passes() {
        assert!(config(&[]).is_ok());
    }

    #[test]
    fn each_rule_names_its_key_and_value() {
        let cases: &[(&[&str], &str, &str)] = &[
            (&["name=a/b"], "name", "\"a/b\""),
            (&["name=\"a\\nb\""], "name", "\"a\\nb\""),
            (&["model=models"], "model", "\"models\""),
            (&["seeds=0"], "seeds", "0"),
            (&["episodes=0"], "episodes", "0"),
            (&["methods=[]"], "methods", "[]"),
            (
                &[r#"methods=["FI-MORL", "FI-MORL"]"#],
                "methods[1]",
                "\"FI-MORL\"",
            ),
            (&["scenarios=[]"], "scenarios", "[]"),
            (
                &[r#"scenarios=[{ name = "s", schedule = [{ episode = 3, w = 0.5 }] }]"#],
                "scenarios[0].schedule[0].episode",
                "3",
            ),
            (
                &[
                    r#"scenarios=[{ name = "s", schedule = [{ episode = 0, w = 0.5 }, { episode = 50, w = 0.5 }] }]"#,
                ],
                "scenarios[0].schedule[1].episode",
                "50",
            ),
            (&["tabular.gamma=1"], "tabular.gamma", "1"),
            (&["tabular.epsilon=1.5"], "tabular.epsilon", "1.5"),
            (&["dqn.batch_size=0"], "dqn.batch_size", "0"),
            (&["ppo.clip_range=1"], "ppo.clip_range", "1"),
            (&["vpg.learning_rate=0"], "vpg.learning_rate", "0"),
            (&["gait.actions_deg=[10, -2]"], "gait.actions_deg[1]", "-2"),
            (&["gait.amp_male_deg=120"], "gait.amp_male_deg", "120"),
            (&["env.goal_distance_m=0"], "env.goal_distance_m", "0"),
            (&["env.max_slots=0"], "env.max_slots", "0"),
            (&["calibration.slots=0"], "calibration.slots", "0"),
            (
                &["calibration.joint_p_max_w=-1"],
                "calibration.joint_p_max_w",
                "Some(-1.0)",
            ),
            (
                &["report.steady_tolerance=0"],
                "report.steady_tolerance",
                "0",
            ),
            (&["report.curve_block=0"], "report.curve_block", "0"),
            (
                &["report.hold_evaluations=0"],
                "report.hold_evaluations",
                "0",
            ),
            (
                &["report.bootstrap_resamples=0"],
                "report.bootstrap_resamples",
                "0",
            ),
            (
                &["report.front_weights=[0.5, 1.5]"],
                "report.front_weights[1]",
                "1.5",
            ),
        ];
        for (overrides, key, value) in cases {
            let (k, v, origin) = rejected(overrides);
            assert_eq!((k.as_str(), v.as_str()), (*key, *value), "{overrides:?}");
            assert_eq!(origin, format!("--set {}", overrides[0]), "{overrides:?}");
        }
    }

    #[test]
    fn a_bad_value_in_the_file_blames_no_override() {
        let overrides = ["seeds=2".to_string()];
        let path = Path::new("unit.toml");
        let text = smoke().replacen("w = 0.9", "w = 1.5", 1);
        let err = super::super::overrides::resolve(path, &text, &overrides)
            .unwrap()
            .validate()
            .map_err(|err| super::super::overrides::attribute(err, path, &overrides))
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "unit.toml: scenarios[0].schedule[1].w = 1.5: w must be in (0, 1)"
        );
    }
}
