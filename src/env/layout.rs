//! Where the snake's parts live in a compiled model: ids and addresses looked up once by name.
//! The snake's size comes from the model: one joint per actuator, two per module.

use crate::error::{Error, Result};
use crate::mujoco::{Model, ObjectKind};

/// Body, joint and actuator indices of the snake, resolved from the names `joint_1..joint_J`
/// (one per actuator, two per module) and `link_1..link_{J + 1}` (head first); each joint's
/// actuator is the one whose transmission drives it.
#[derive(Debug, Clone)]
pub struct SnakeLayout {
    /// Body id of each link, head first.
    pub link_bodies: Vec<usize>,
    /// `qpos` address of each joint.
    pub joint_qpos: Vec<usize>,
    /// `qvel` address of each joint.
    pub joint_dof: Vec<usize>,
    /// Actuator driving each joint.
    pub joint_actuator: Vec<usize>,
    /// Distance between consecutive joints (`2 alpha` of Table 1), from the model, metres.
    pub joint_spacing_m: f64,
    /// `qpos` address of the free base joint's height (its z coordinate).
    pub base_height_qpos: usize,
}

/// MuJoCo's `mjJNT_FREE`.
const FREE: i32 = 0;
/// MuJoCo's `mjJNT_HINGE`.
const HINGE: i32 = 3;

impl SnakeLayout {
    /// Resolves the layout, failing with the model file and the missing or malformed element.
    pub fn resolve(model: &Model) -> Result<SnakeLayout> {
        let structure = |message: String| Error::ModelStructure {
            path: model.path().to_path_buf(),
            message,
        };
        let joints = model.nu();
        if joints == 0 || !joints.is_multiple_of(2) {
            return Err(structure(format!(
                "a snake of two-joint modules has an even number of actuators, one per joint; found {joints}"
            )));
        }
        let link_bodies = (1..=joints + 1)
            .map(|k| model.require_id(ObjectKind::Body, &format!("link_{k}")))
            .collect::<Result<Vec<_>>>()?;
        let (mut joint_qpos, mut joint_dof, mut joint_actuator) =
            (Vec::new(), Vec::new(), Vec::new());
        for index in 0..joints {
            let name = format!("joint_{}", index + 1);
            let joint = model.require_id(ObjectKind::Joint, &name)?;
            if model.jnt_type()[joint] != HINGE {
                return Err(structure(format!("joint '{name}' must be a hinge")));
            }
            joint_qpos.push(model.jnt_qposadr()[joint] as usize);
            joint_dof.push(model.jnt_dofadr()[joint] as usize);
            joint_actuator.push(
                model
                    .actuator_trnid()
                    .iter()
                    .position(|trn| trn[0] as usize == joint)
                    .ok_or_else(|| structure(format!("no actuator drives joint '{name}'")))?,
            );
        }
        let base = (0..model.njnt())
            .find(|&j| model.jnt_type()[j] == FREE)
            .ok_or_else(|| structure("the head link needs a free joint (freejoint)".into()))?;
        let offset = model.body_pos()[link_bodies[1]];
        let joint_spacing_m = offset.iter().map(|c| c * c).sum::<f64>().sqrt();
        Ok(SnakeLayout {
            link_bodies,
            joint_qpos,
            joint_dof,
            joint_actuator,
            joint_spacing_m,
            base_height_qpos: model.jnt_qposadr()[base] as usize + 2,
        })
    }

    /// Actuated joints: two per module, odd = male, even = female.
    #[must_use]
    pub fn joints(&self) -> usize {
        self.joint_qpos.len()
    }

    /// Modules `N` of the paper's equations.
    #[must_use]
    pub fn modules(&self) -> usize {
        self.joints() / 2
    }

    /// Rigid links: one more than the joints.
    #[must_use]
    pub fn links(&self) -> usize {
        self.link_bodies.len()
    }
}
