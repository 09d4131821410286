//! What `snakegait gaits` measures (models/README.md, "Gait families"): every point of each gait
//! family's sweep on every floor, one record per lifted start.

use crate::robot::GaitFamily;

/// A floor: its sliding friction along world x (the body's axis at rest) and across it.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// `mu_<x>` for an isotropic floor, `mu_<x>_<y>` for an anisotropic one.
    pub name: String,
    /// Friction along x.
    pub friction_x: f64,
    /// Friction along y.
    pub friction_y: f64,
}

impl Floor {
    /// The floor of a `--floors` entry: `MU` (isotropic) or `MUX/MUY`.
    ///
    /// ```
    /// use snakegait::records::gaits::Floor;
    /// let floor = Floor::parse("0.5/1").unwrap();
    /// assert_eq!((floor.name.as_str(), floor.friction_x, floor.friction_y), ("mu_0.5_1", 0.5, 1.0));
    /// assert_eq!(Floor::parse("1").unwrap().name, "mu_1");
    /// assert!(Floor::parse("-1").is_err() && Floor::parse("a/b").is_err());
    /// ```
    pub fn parse(text: &str) -> crate::Result<Floor> {
        let invalid = || {
            crate::invalid!(
                "--floors",
                text,
                "a floor is MU (isotropic) or MUX/MUY, each in (0, 10]"
            )
        };
        let numbers = text
            .split('/')
            .map(|part| part.trim().parse::<f64>().map_err(|_| invalid()))
            .collect::<crate::Result<Vec<_>>>()?;
        let (x, y) = match numbers[..] {
            [mu] => (mu, mu),
            [x, y] => (x, y),
            _ => return Err(invalid()),
        };
        if ![x, y]
            .iter()
            .all(|mu| mu.is_finite() && *mu > 0.0 && *mu <= 10.0)
        {
            return Err(invalid());
        }
        let name = if numbers.len() == 1 {
            format!("mu_{x}")
        } else {
            format!("mu_{x}_{y}")
        };
        Ok(Floor {
            name,
            friction_x: x,
            friction_y: y,
        })
    }

    /// Whether its friction depends on the direction.
    #[must_use]
    pub fn anisotropic(&self) -> bool {
        self.friction_x != self.friction_y
    }
}

/// One gait (a family's point at a frequency) from one lifted start on one floor.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitRecord {
    /// The floor's name ([`Floor::name`]).
    pub floor: String,
    /// Its friction along x.
    pub friction_x: f64,
    /// Its friction along y.
    pub friction_y: f64,
    /// The gait family.
    pub family: GaitFamily,
    /// The family's amplitude `A`, degrees.
    pub amp_deg: f64,
    /// Its spatial frequency `Omega`, degrees per joint (0 for lateral rolling).
    pub spatial_deg: f64,
    /// The temporal frequency `F`, degrees per control step.
    pub freq_deg: f64,
    /// Start ensemble member: the start is lifted by `start` x 0.1 um.
    pub start: u32,
    /// What the gait did.
    pub motion: Motion,
}

/// Slowest travel a cost of transport is given for, m/s (1 mm/s: 2 cm in a 20 s rollout).
pub const MIN_TRAVEL_SPEED_MPS: f64 = 1e-3;

/// What a gait did over its measuring window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Mean robot power (eq. 8 averaged over the window's slots), watts.
    pub power_w: f64,
    /// The centre of mass's mean velocity along world x (the body's axis at rest), m/s.
    pub velocity_x_mps: f64,
    /// ... and along world y (sideways at rest), m/s.
    pub velocity_y_mps: f64,
    /// Speed along the direction of travel: the window's net displacement / its time, m/s.
    pub travel_speed_mps: f64,
    /// Direction of travel, degrees counter-clockwise from +x (0 = forward, +-90 = sideways).
    pub heading_deg: f64,
    /// The direction the body points at the window's end (its links' mean forward axis, seen
    /// from above), degrees from +x.
    pub body_heading_deg: f64,
    /// Mean velocity of the centre of mass along the body's own axis (its links' mean forward
    /// axis seen from above, at each control step; the last one while the body is curled), m/s:
    /// what linear progression makes.
    pub along_body_mps: f64,
    /// ... and across it (to the body's left), m/s: what side-winding and rolling make.
    pub across_body_mps: f64,
    /// Net rotation of the middle link about its long axis over the window, degrees (unwrapped
    /// control step by control step; a full turn is 360).
    pub roll_deg: f64,
    /// Cost of transport `P / (m g v)` with `v` the travel speed (dimensionless); `None` for a
    /// gait slower than [`MIN_TRAVEL_SPEED_MPS`], which goes nowhere.
    pub cost_of_transport: Option<f64>,
}

/// One link's centre of mass at one control step of a recorded gait (the animations of
/// `snakegait gaits`).
#[derive(Debug, Clone, PartialEq)]
pub struct GaitPoseRecord {
    /// The gait's family.
    pub family: GaitFamily,
    /// Its amplitude, degrees.
    pub amp_deg: f64,
    /// Its spatial frequency, degrees per joint.
    pub spatial_deg: f64,
    /// Its temporal frequency, degrees per control step.
    pub freq_deg: f64,
    /// Control step since rest (0 is the start pose).
    pub frame: u32,
    /// Simulated time of the frame since rest, seconds.
    pub t_s: f64,
    /// Link, 0 = head.
    pub link: u32,
    /// World x of the link's centre of mass, metres.
    pub x_m: f64,
    /// World y.
    pub y_m: f64,
    /// World z (height).
    pub z_m: f64,
}
