//! The snake as a model family: MJCF text from the robot's parameters (`snakegait model`). The
//! default parameters give `models/snake8.xml` exactly (the compiled models are equal byte for
//! byte, tested); models/README.md explains every parameter.
//!
//! The joints of a module bend in one plane (`pitch`: every axis horizontal and across the body,
//! the paper's D-MR-like modules, so the snake moves in the vertical plane) or in two
//! (`pitch-yaw`: the second joint of each module is turned 90 degrees about the body's long axis,
//! as in M-TRAN's and CMU's snake modules that are mounted each rotated against the last, so the
//! body can bend sideways too and side-winding and rolling become possible).

use crate::error::Result;
use crate::mujoco::Integrator;
use std::fmt::Write as _;

/// How the joints of each module are arranged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointArrangement {
    /// Every joint pitches (axis `0 1 0`): planar motion in the x-z plane.
    Pitch,
    /// Odd joints pitch, even joints yaw (axis `0 0 1`): the body bends in two planes.
    PitchYaw,
}

impl JointArrangement {
    /// Every arrangement.
    pub const ALL: [JointArrangement; 2] = [JointArrangement::Pitch, JointArrangement::PitchYaw];

    /// Its name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            JointArrangement::Pitch => "pitch",
            JointArrangement::PitchYaw => "pitch-yaw",
        }
    }

    /// The arrangement of a name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<JointArrangement> {
        JointArrangement::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The physics step at which this arrangement's shipped model meets `snakegait converge`'s
    /// criterion (models/README.md): 2 ms for the planar snake, 0.5 ms for the 3-D one, whose
    /// rolling motions make 2 ms and 1 ms move slot velocities by up to 91 % and 40 %. It is the
    /// generator's default step, so `snakegait model --joints pitch-yaw` writes `snake8_3d.xml`.
    ///
    /// ```
    /// use snakegait::robot::model::JointArrangement;
    /// assert_eq!(JointArrangement::Pitch.converged_timestep_s(), 0.002);
    /// assert_eq!(JointArrangement::PitchYaw.converged_timestep_s(), 0.0005);
    /// ```
    #[must_use]
    pub fn converged_timestep_s(self) -> f64 {
        match self {
            JointArrangement::Pitch => 0.002,
            JointArrangement::PitchYaw => 0.0005,
        }
    }

    /// The hinge axis of joint `joint` (1-based, odd = male, even = female), in its link's frame.
    fn axis(self, joint: usize) -> &'static str {
        match self {
            JointArrangement::PitchYaw if joint.is_multiple_of(2) => "0 0 1",
            _ => "0 1 0",
        }
    }
}

/// Most modules a generated snake may have (32 joints).
pub const MAX_MODULES: usize = 16;

/// The parameters of a snake of identical two-joint modules in a chain of box links.
#[derive(Debug, Clone, PartialEq)]
pub struct SnakeParameters {
    /// Modules, two joints each: `2 modules + 1` links.
    pub modules: usize,
    /// How each module's two joints bend.
    pub joints: JointArrangement,
    /// A link's box: length (along the body), width and height, metres.
    pub link_size_m: [f64; 3],
    /// Distance between the centres of neighbouring links, metres (the joint sits half-way).
    pub link_spacing_m: f64,
    /// A link's mass, kilograms.
    pub link_mass_kg: f64,
    /// The position servo's stiffness, N m per radian of error.
    pub servo_kp: f64,
    /// The servo's largest torque, N m.
    pub servo_torque_nm: f64,
    /// Viscous damping of each joint, N m s per radian.
    pub joint_damping: f64,
    /// Rotor inertia added to each joint, kg m^2.
    pub joint_armature: f64,
    /// Sliding friction coefficient between links and floor (along world x, the body's axis at
    /// rest, when `friction_across` is set; in every direction when not).
    pub friction: f64,
    /// Sliding friction across world x (along y), for a floor whose friction depends on the
    /// direction (`None`: isotropic). The anisotropy is the floor's, fixed in the world, not the
    /// links' (models/README.md, "The model family").
    pub friction_across: Option<f64>,
    /// Physics timestep, seconds (the generator's default: the arrangement's
    /// [`JointArrangement::converged_timestep_s`]).
    pub timestep_s: f64,
    /// Numerical integrator.
    pub integrator: Integrator,
}

impl Default for SnakeParameters {
    /// `models/snake8.xml`'s parameters.
    fn default() -> Self {
        SnakeParameters {
            modules: 4,
            joints: JointArrangement::Pitch,
            link_size_m: [0.06, 0.065, 0.065],
            link_spacing_m: 0.065,
            link_mass_kg: 0.05,
            servo_kp: 3.0,
            servo_torque_nm: 0.52,
            joint_damping: 0.01,
            joint_armature: 0.002,
            friction: 1.0,
            friction_across: None,
            timestep_s: 0.002,
            integrator: Integrator::Euler,
        }
    }
}

/// Joint and servo range, radians as MJCF text (+-90 degrees: the modules' mechanical limit).
const JOINT_RANGE_RAD: &str = "1.5708";

impl SnakeParameters {
    /// Refuses parameters no robot has: each a one-line error naming the parameter and value.
    ///
    /// ```
    /// use snakegait::robot::model::SnakeParameters;
    /// assert!(SnakeParameters::default().validate().is_ok());
    /// let none = SnakeParameters { modules: 0, ..SnakeParameters::default() };
    /// assert!(none.validate().unwrap_err().to_string().contains("modules"));
    /// ```
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_MODULES).contains(&self.modules) {
            return Err(crate::invalid!(
                "--modules",
                self.modules,
                "between 1 and {MAX_MODULES}"
            ));
        }
        let positive: [(&str, f64, f64); 10] = [
            ("--link-size-m (length)", self.link_size_m[0], 1.0),
            ("--link-size-m (width)", self.link_size_m[1], 1.0),
            ("--link-size-m (height)", self.link_size_m[2], 1.0),
            ("--link-spacing-m", self.link_spacing_m, 2.0),
            ("--link-mass-kg", self.link_mass_kg, 100.0),
            ("--servo-kp", self.servo_kp, 1e4),
            ("--servo-torque-nm", self.servo_torque_nm, 1e3),
            ("--friction", self.friction, 10.0),
            (
                "--friction-across",
                self.friction_across.unwrap_or(self.friction),
                10.0,
            ),
            ("--timestep-ms", self.timestep_s * 1e3, 50.0),
        ];
        for (key, value, max) in positive {
            if !(value.is_finite() && value > 0.0 && value <= max) {
                return Err(crate::invalid!(key, value, "a number in (0, {max}]"));
            }
        }
        for (key, value) in [
            ("--joint-damping", self.joint_damping),
            ("--joint-armature", self.joint_armature),
        ] {
            if !(value.is_finite() && (0.0..=10.0).contains(&value)) {
                return Err(crate::invalid!(key, value, "a number in [0, 10]"));
            }
        }
        Ok(())
    }

    /// Joints: two per module.
    #[must_use]
    pub fn n_joints(&self) -> usize {
        2 * self.modules
    }

    /// The model's MJCF text. Links are boxes in a chain along -x from the head (`link_1`, which
    /// carries the free joint), resting on the floor; joint `k` (`joint_k`, driven by position
    /// servo `servo_k`) sits half-way between links `k` and `k + 1`.
    ///
    /// # Errors
    ///
    /// The parameters' [`SnakeParameters::validate`] error.
    pub fn mjcf(&self) -> Result<String> {
        self.validate()?;
        let [length, width, height] = self.link_size_m;
        let (half_height, spacing) = (height / 2.0, self.link_spacing_m);
        let mut xml = String::new();
        let _ = writeln!(
            xml,
            "<!-- {}-joint snake-like modular robot: {} two-joint modules ({} joints), {} box links.\n     Generated by `snakegait model`; models/README.md explains every parameter. Angles in radians. -->",
            self.n_joints(),
            self.modules,
            self.joints.name(),
            self.n_joints() + 1
        );
        let _ = writeln!(xml, "<mujoco model=\"snake{}\">", self.n_joints());
        xml += "  <compiler angle=\"radian\"/>\n";
        let _ = writeln!(
            xml,
            "  <option timestep=\"{}\" integrator=\"{}\"/>",
            self.timestep_s,
            self.integrator.name()
        );
        let _ = writeln!(
            xml,
            "  <size njmax=\"{}\" nconmax=\"{}\"/>\n",
            200.max(20 * (self.n_joints() + 1)),
            100.max(10 * (self.n_joints() + 1))
        );
        xml += "  <default>\n";
        let _ = writeln!(
            xml,
            "    <joint type=\"hinge\" axis=\"0 1 0\" limited=\"true\" range=\"-{JOINT_RANGE_RAD} {JOINT_RANGE_RAD}\" damping=\"{}\" armature=\"{}\"/>",
            self.joint_damping, self.joint_armature
        );
        let _ = writeln!(
            xml,
            "    <geom type=\"box\" size=\"{} {} {}\" mass=\"{}\" contype=\"1\" conaffinity=\"0\" condim=\"3\"\n          friction=\"{} 0.005 0.0001\" rgba=\"0.85 0.45 0.1 1\"/>",
            length / 2.0,
            width / 2.0,
            half_height,
            self.link_mass_kg,
            self.friction
        );
        let _ = writeln!(
            xml,
            "    <position kp=\"{}\" ctrllimited=\"true\" ctrlrange=\"-{JOINT_RANGE_RAD} {JOINT_RANGE_RAD}\" forcelimited=\"true\" forcerange=\"-{torque} {torque}\"/>",
            self.servo_kp,
            torque = self.servo_torque_nm
        );
        xml += "  </default>\n\n  <worldbody>\n    <light pos=\"0 0 3\" dir=\"0 0 -1\"/>\n";
        // an anisotropic floor touches the links through explicit pairs only (conaffinity 0)
        let _ = writeln!(
            xml,
            "    <geom name=\"floor\" type=\"plane\" size=\"20 20 0.1\" contype=\"0\" conaffinity=\"{}\" rgba=\"0.8 0.8 0.8 1\"/>",
            u8::from(self.friction_across.is_none())
        );
        let links = self.n_joints() + 1;
        for link in 1..=links {
            let indent = "  ".repeat(link + 1);
            if link == 1 {
                let _ = writeln!(
                    xml,
                    "{indent}<body name=\"link_1\" pos=\"0 0 {half_height}\">"
                );
                let _ = writeln!(xml, "{indent}  <freejoint name=\"base\"/>");
            } else {
                let joint = link - 1;
                let _ = writeln!(
                    xml,
                    "{indent}<body name=\"link_{link}\" pos=\"-{spacing} 0 0\">"
                );
                let axis = match self.joints.axis(joint) {
                    "0 1 0" => String::new(),
                    other => format!(" axis=\"{other}\""),
                };
                let _ = writeln!(
                    xml,
                    "{indent}  <joint name=\"joint_{joint}\" pos=\"{} 0 0\"{axis}/>",
                    spacing / 2.0
                );
            }
            let _ = writeln!(xml, "{indent}  <geom name=\"shell_{link}\"/>");
        }
        for link in (1..=links).rev() {
            let _ = writeln!(xml, "{}</body>", "  ".repeat(link + 1));
        }
        xml += "  </worldbody>\n\n";
        if let Some(across) = self.friction_across {
            // MuJoCo's contact frame on a horizontal plane has its first tangent along world y
            // and its second along x (measured: a box under sideways gravity slides along the
            // direction of the pair's smaller coefficient), so the pair lists y's first
            xml += "  <contact>\n";
            for link in 1..=links {
                let _ = writeln!(
                    xml,
                    "    <pair geom1=\"floor\" geom2=\"shell_{link}\" condim=\"3\" friction=\"{across} {} 0.005 0.0001 0.0001\"/>",
                    self.friction
                );
            }
            xml += "  </contact>\n\n";
        }
        xml += "  <actuator>\n";
        for joint in 1..=self.n_joints() {
            let _ = writeln!(
                xml,
                "    <position name=\"servo_{joint}\" joint=\"joint_{joint}\"/>"
            );
        }
        xml += "  </actuator>\n</mujoco>\n";
        Ok(xml)
    }
}
