//! The learners: one entry each, holding everything the rest of the tool knows about a learner
//! (its name in configs and outputs, its config sections, how to build it, what sizes its
//! buffers, its colour in figures, its family and origin for the claims, the random stream it
//! draws). Every other layer reads this table; adding a learner is its agent's file plus one
//! [`Method`] variant and one [`LEARNERS`] entry here (recipe: docs/DESIGN.md, "Runs, records
//! and the report", adding a learner).

use super::deep::{Dqn, DqnConfig, OnPolicy, OnPolicyConfig};
use super::mo_dqn::{MoDqn, MoDqnConfig};
use super::mo_ec::{MoEc, MoEcConfig};
use super::tabular::{Bootstrap, FiMorl, FiSorl, TabularConfig};
use super::Agent;
use crate::env::Spaces;
use crate::error::Result;
use rand_chacha::ChaCha8Rng;

/// The learners, by their names in configs and outputs, in Table 4 order (the order of
/// [`LEARNERS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Fuzzy-inference multi-objective Q-learning (the paper's method, eq. 21).
    FiMorl,
    /// FI-MORL with the scalarised bootstrap (this project's variant, docs/DESIGN.md).
    FiMorlS,
    /// Fuzzy-inference single-objective Q-learning.
    FiSorl,
    /// Deep Q-network.
    Dqn,
    /// Two-head multi-objective DQN with the scalarised bootstrap (this project's, docs/DESIGN.md).
    MoDqn,
    /// Proximal policy optimisation.
    Ppo,
    /// Advantage actor-critic.
    Ac,
    /// Vanilla policy gradient (REINFORCE with a value baseline).
    Vpg,
    /// Multi-objective episodic control over action sequences (this project's, docs/DESIGN.md).
    MoEc,
}

/// What a learner is built from: the config's hyperparameter sections (`tabular` may be a
/// scenario's own).
#[derive(Debug, Clone, Copy)]
pub struct Hyperparameters<'a> {
    /// `[tabular]`, or the scenario's `tabular` table.
    pub tabular: &'a TabularConfig,
    /// `[dqn]`.
    pub dqn: &'a DqnConfig,
    /// `[mo_dqn]`.
    pub mo_dqn: &'a MoDqnConfig,
    /// `[ppo]`.
    pub ppo: &'a OnPolicyConfig,
    /// `[ac]`.
    pub ac: &'a OnPolicyConfig,
    /// `[vpg]`.
    pub vpg: &'a OnPolicyConfig,
    /// `[mo_ec]`.
    pub mo_ec: &'a MoEcConfig,
}

/// How a learner represents what it knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Q-tables over the 3^N fuzzy states.
    Tabular,
    /// Neural networks over the continuous observation.
    Deep,
    /// A memory of the action sequences played from rest and their mean objectives.
    Episodic,
}

/// Where a learner comes from: the claims compare the paper's learners with each other, and
/// every output marks this project's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// Compared in the paper.
    Paper,
    /// Added by this project (docs/DESIGN.md).
    Ours,
}

/// The buffer that bounds a learner's memory: its config key and its size in transitions.
#[derive(Debug, Clone, Copy)]
pub struct Buffer {
    /// The dotted config key that sizes it (named by memory refusals).
    pub key: &'static str,
    /// Its size in transitions, at most, for episodes of at most the given number of slots.
    pub transitions: fn(&Hyperparameters<'_>, usize) -> usize,
}

/// Everything the tool knows about one learner.
#[derive(Debug, Clone, Copy)]
pub struct Learner {
    /// The learner.
    pub method: Method,
    /// Its name in configs and outputs.
    pub name: &'static str,
    /// The config sections holding its hyperparameters (`--resume` may change a section no
    /// finished task used).
    pub sections: &'static [&'static str],
    /// Builds a fresh learner for an environment's spaces, initialised from the RNG.
    pub build: fn(&Hyperparameters<'_>, &Spaces, &mut ChaCha8Rng) -> Result<Box<dyn Agent>>,
    /// Its replay buffer or rollout (`None`: a table, sized by the fuzzy states).
    pub buffer: Option<Buffer>,
    /// Its colour in figures, `[r, g, b]`: Okabe-Ito's seven (MO-EC's yellow the last), black and
    /// grey (MO-DQN's, DQN's neighbour in Table 4), distinguishable with colour blindness.
    pub colour: [u8; 3],
    /// How it represents what it knows.
    pub family: Family,
    /// Where it comes from.
    pub origin: Origin,
    /// The learner whose random stream it draws (itself, but FI-MORL-S draws FI-MORL's: the
    /// same initial tables and exploration draws, so the two differ by their bootstrap alone, a
    /// paired comparison).
    pub random_stream: Method,
}

/// Every learner, in Table 4 order; entry `i` is [`Method::ALL`]`[i]`.
pub const LEARNERS: [Learner; 9] = [
    Learner {
        method: Method::FiMorl,
        name: "FI-MORL",
        sections: &["tabular"],
        build: |h, spaces, rng| {
            let agent = FiMorl::new(h.tabular.clone(), Bootstrap::PerObjective, spaces, rng)?;
            Ok(Box::new(agent))
        },
        buffer: None,
        colour: [0xD5, 0x5E, 0x00],
        family: Family::Tabular,
        origin: Origin::Paper,
        random_stream: Method::FiMorl,
    },
    Learner {
        method: Method::FiMorlS,
        name: "FI-MORL-S",
        sections: &["tabular"],
        build: |h, spaces, rng| {
            let agent = FiMorl::new(h.tabular.clone(), Bootstrap::Scalarized, spaces, rng)?;
            Ok(Box::new(agent))
        },
        buffer: None,
        colour: [0x00, 0x00, 0x00],
        family: Family::Tabular,
        origin: Origin::Ours,
        random_stream: Method::FiMorl,
    },
    Learner {
        method: Method::FiSorl,
        name: "FI-SORL",
        sections: &["tabular"],
        build: |h, spaces, rng| Ok(Box::new(FiSorl::new(h.tabular.clone(), spaces, rng)?)),
        buffer: None,
        colour: [0x00, 0x72, 0xB2],
        family: Family::Tabular,
        origin: Origin::Paper,
        random_stream: Method::FiSorl,
    },
    Learner {
        method: Method::Dqn,
        name: "DQN",
        sections: &["dqn"],
        build: |h, spaces, rng| Ok(Box::new(Dqn::new(h.dqn.clone(), spaces, rng)?)),
        buffer: Some(Buffer {
            key: "dqn.buffer_size",
            transitions: |h, _| h.dqn.buffer_size,
        }),
        colour: [0x00, 0x9E, 0x73],
        family: Family::Deep,
        origin: Origin::Paper,
        random_stream: Method::Dqn,
    },
    Learner {
        method: Method::MoDqn,
        name: "MO-DQN",
        sections: &["dqn", "mo_dqn"],
        build: |h, spaces, rng| {
            let agent = MoDqn::new(h.dqn.clone(), h.mo_dqn.clone(), spaces, rng)?;
            Ok(Box::new(agent))
        },
        buffer: Some(Buffer {
            key: "dqn.buffer_size",
            transitions: |h, _| h.dqn.buffer_size,
        }),
        colour: [0x99, 0x99, 0x99],
        family: Family::Deep,
        origin: Origin::Ours,
        random_stream: Method::MoDqn,
    },
    Learner {
        method: Method::Ppo,
        name: "PPO",
        sections: &["ppo"],
        build: |h, spaces, rng| Ok(Box::new(OnPolicy::new(h.ppo.clone(), spaces, rng)?)),
        buffer: Some(Buffer {
            key: "ppo.n_steps",
            transitions: |h, max_slots| h.ppo.n_steps.most_slots(max_slots),
        }),
        colour: [0xE6, 0x9F, 0x00],
        family: Family::Deep,
        origin: Origin::Paper,
        random_stream: Method::Ppo,
    },
    Learner {
        method: Method::Ac,
        name: "AC",
        sections: &["ac"],
        build: |h, spaces, rng| Ok(Box::new(OnPolicy::new(h.ac.clone(), spaces, rng)?)),
        buffer: Some(Buffer {
            key: "ac.n_steps",
            transitions: |h, max_slots| h.ac.n_steps.most_slots(max_slots),
        }),
        colour: [0x56, 0xB4, 0xE9],
        family: Family::Deep,
        origin: Origin::Paper,
        random_stream: Method::Ac,
    },
    Learner {
        method: Method::Vpg,
        name: "VPG",
        sections: &["vpg"],
        build: |h, spaces, rng| Ok(Box::new(OnPolicy::new(h.vpg.clone(), spaces, rng)?)),
        buffer: Some(Buffer {
            key: "vpg.n_steps",
            transitions: |h, max_slots| h.vpg.n_steps.most_slots(max_slots),
        }),
        colour: [0xCC, 0x79, 0xA7],
        family: Family::Deep,
        origin: Origin::Paper,
        random_stream: Method::Vpg,
    },
    Learner {
        method: Method::MoEc,
        name: "MO-EC",
        sections: &["mo_ec"],
        build: |h, spaces, _| Ok(Box::new(MoEc::new(h.mo_ec.clone(), spaces)?)),
        buffer: None,
        colour: [0xF0, 0xE4, 0x42],
        family: Family::Episodic,
        origin: Origin::Ours,
        random_stream: Method::MoEc,
    },
];

impl Method {
    /// Every method, in Table 4 order (the order of [`LEARNERS`]).
    pub const ALL: [Method; LEARNERS.len()] = {
        let mut all = [Method::FiMorl; LEARNERS.len()];
        let mut i = 0;
        while i < LEARNERS.len() {
            all[i] = LEARNERS[i].method;
            i += 1;
        }
        all
    };

    /// The method's registry entry.
    ///
    /// ```
    /// use snakegait::agents::registry::{Method, LEARNERS};
    /// for (i, method) in Method::ALL.into_iter().enumerate() {
    ///     assert_eq!(method.learner().method, method);
    ///     assert_eq!(LEARNERS[i].method, method);
    /// }
    /// ```
    #[must_use]
    pub fn learner(self) -> &'static Learner {
        // the variants are declared in LEARNERS' order (the doctest above checks it)
        &LEARNERS[self as usize]
    }

    /// The method's name (`FI-MORL`, `FI-SORL`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        self.learner().name
    }

    /// Looks a method up by name.
    ///
    /// ```
    /// use snakegait::records::Method;
    /// assert_eq!(Method::from_name("FI-MORL"), Some(Method::FiMorl));
    /// assert_eq!(Method::from_name("fi-morl"), None);
    /// ```
    #[must_use]
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

serde_by_name!(Method, Method::name, |name: &str| {
    Method::from_name(name).ok_or_else(|| format!("unknown method {name:?}"))
});
