//! Where the snake's parts live in a compiled model: ids and addresses looked up once by name.

use crate::error::{Error, Result};
use crate::mujoco::{Model, ObjectKind};
use crate::robot::{N_JOINTS, N_LINKS};

/// Body, joint and actuator indices of the snake, resolved from the names `link_1..link_9` and
/// `joint_1..joint_8` (head first); each joint's actuator is the one whose transmission drives it.
#[derive(Debug, Clone)]
pub struct SnakeLayout {
    /// Body id of each link, head first.
    pub link_bodies: [usize; N_LINKS],
    /// `qpos` address of each joint.
    pub joint_qpos: [usize; N_JOINTS],
    /// `qvel` address of each joint.
    pub joint_dof: [usize; N_JOINTS],
    /// Actuator driving each joint.
    pub joint_actuator: [usize; N_JOINTS],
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
        let mut link_bodies = [0; N_LINKS];
        for (index, body) in link_bodies.iter_mut().enumerate() {
            *body = model.require_id(ObjectKind::Body, &format!("link_{}", index + 1))?;
        }
        let (mut joint_qpos, mut joint_dof, mut joint_actuator) =
            ([0; N_JOINTS], [0; N_JOINTS], [0; N_JOINTS]);
        for index in 0..N_JOINTS {
            let name = format!("joint_{}", index + 1);
            let joint = model.require_id(ObjectKind::Joint, &name)?;
            if model.jnt_type()[joint] != HINGE {
                return Err(structure(format!("joint '{name}' must be a hinge")));
            }
            joint_qpos[index] = model.jnt_qposadr()[joint] as usize;
            joint_dof[index] = model.jnt_dofadr()[joint] as usize;
            joint_actuator[index] = model
                .actuator_trnid()
                .iter()
                .position(|trn| trn[0] as usize == joint)
                .ok_or_else(|| structure(format!("no actuator drives joint '{name}'")))?;
        }
        let model_nu = model.nu();
        if model_nu != N_JOINTS {
            return Err(structure(format!(
                "expected {N_JOINTS} actuators, found {model_nu}"
            )));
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
}
