//! The tasks of a config: a learner of one method and seed through one scenario group.

use crate::experiment::config::ExperimentConfig;
use crate::records::Method;

/// One unit of work: a learner of `method` and `seed` through the scenarios of `group` (those
/// with equal learner settings, whose shared schedule prefixes run once). Tasks are what a
/// resumed run skips, what shards divide, and what `merge` checks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Task {
    /// Learner.
    pub method: Method,
    /// Seed index.
    pub seed: u32,
    /// Indices of the scenarios the learner runs through.
    pub group: Vec<usize>,
    /// [`Task::id`], computed once when the task list is made.
    id: String,
}

impl Task {
    /// A stable name, e.g. `FI-MORL_seed3_group0` (the group's index among the config's groups).
    #[must_use]
    pub fn id(&self) -> &str {
        &self.id
    }
}

/// Scenarios that can share computation: equal learner hyperparameters, in config order.
fn scenario_groups(config: &ExperimentConfig) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (index, scenario) in config.scenarios.iter().enumerate() {
        let tabular = config.tabular_for(scenario);
        match groups
            .iter_mut()
            .find(|g| config.tabular_for(&config.scenarios[g[0]]) == tabular)
        {
            Some(group) => group.push(index),
            None => groups.push(vec![index]),
        }
    }
    groups
}

/// Every task of a config, in a fixed order (method, seed, group): the order shards divide.
#[must_use]
pub fn tasks(config: &ExperimentConfig) -> Vec<Task> {
    let groups = scenario_groups(config);
    let mut out = Vec::new();
    for method in config.methods() {
        for seed in 0..config.seeds {
            out.extend(groups.iter().enumerate().map(|(index, group)| Task {
                method,
                seed,
                group: group.clone(),
                id: format!("{}_seed{seed}_group{index}", method.name()),
            }));
        }
    }
    out
}
