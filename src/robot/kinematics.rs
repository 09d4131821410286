//! Planar kinematics of Section II in the robot's x-z plane (Fig. 1), with `nalgebra`.
//!
//! A link angle `Theta_i` is measured counter-clockwise from the global x axis towards z, as in
//! Fig. 1. With the model's joint axes along +y this makes eq. (1) equal MuJoCo's hinge angle:
//! `Phi_i = Theta_i - Theta_{i+1} = qpos(joint_i)`.

use nalgebra::{Point2, Rotation2, Vector2};

/// `Theta` of a body from its row-major world rotation matrix (`xmat`): the angle of its local x
/// axis in the global x-z plane.
#[must_use]
pub fn link_angle(xmat: &[f64; 9]) -> f64 {
    // The local x axis in world coordinates is the matrix's first column.
    xmat[6].atan2(xmat[0])
}

/// Eq. (1): joint angles `Phi_i = Theta_i - Theta_{i+1}` from consecutive link angles, wrapped to
/// `(-pi, pi]`.
///
/// ```
/// let phi = snakegait::robot::kinematics::joint_angles(&[0.3, 0.1, 0.4]);
/// assert!((phi[0] - 0.2).abs() < 1e-12 && (phi[1] + 0.3).abs() < 1e-12);
/// ```
#[must_use]
pub fn joint_angles(link_angles: &[f64]) -> Vec<f64> {
    link_angles
        .windows(2)
        .map(|pair| wrap_angle(pair[0] - pair[1]))
        .collect()
}

/// Eq. (2): heading of the robot, the mean link angle.
#[must_use]
pub fn heading(link_angles: &[f64]) -> f64 {
    link_angles.iter().sum::<f64>() / link_angles.len() as f64
}

/// Eq. (3): rotation from link `i`'s local frame to the global x-z frame.
#[must_use]
pub fn link_rotation(link_angle: f64) -> Rotation2<f64> {
    Rotation2::new(link_angle)
}

/// Eq. (4): position of the robot as the mean of its link centres of mass in the ground plane;
/// `link_com` holds world `[x, y, z]` centres.
#[must_use]
pub fn centre_of_mass_xy(link_com: &[[f64; 3]]) -> Point2<f64> {
    let sum = link_com.iter().fold(Vector2::zeros(), |acc, com| {
        acc + Vector2::new(com[0], com[1])
    });
    Point2::from(sum / link_com.len() as f64)
}

/// Planar forward kinematics of the serial chain: from the first link's centre (x-z) and angle, the
/// joint angles `Phi` and the joint spacing `2 alpha`, the x-z centres of all links. Each link's
/// half-length is rotated by eq. (3) to reach the next joint, so the chain follows the angles of
/// eq. (1) backwards (`Theta_{i+1} = Theta_i - Phi_i`).
///
/// ```
/// use snakegait::robot::kinematics::chain_centres;
/// // a straight chain pointing along +x lies along -x behind its head
/// let centres = chain_centres([0.0, 0.0].into(), 0.0, &[0.0, 0.0], 0.1);
/// assert!((centres[2].x + 0.2).abs() < 1e-12);
/// ```
#[must_use]
pub fn chain_centres(
    head: Point2<f64>,
    head_angle: f64,
    joint_angles: &[f64],
    spacing: f64,
) -> Vec<Point2<f64>> {
    let half = Vector2::new(-spacing / 2.0, 0.0);
    let mut centres = Vec::with_capacity(joint_angles.len() + 1);
    let (mut centre, mut angle) = (head, head_angle);
    centres.push(centre);
    for phi in joint_angles {
        let joint = centre + link_rotation(angle) * half;
        angle -= phi;
        centre = joint + link_rotation(angle) * half;
        centres.push(centre);
    }
    centres
}

/// Wraps an angle to `(-pi, pi]`.
fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(std::f64::consts::TAU);
    if wrapped > std::f64::consts::PI {
        wrapped - std::f64::consts::TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_angle_reads_pitch_rotation() {
        // rotation by q about +y maps x to (cos q, 0, -sin q): Theta = -q
        let q: f64 = 0.4;
        let xmat = [q.cos(), 0.0, q.sin(), 0.0, 1.0, 0.0, -q.sin(), 0.0, q.cos()];
        assert!((link_angle(&xmat) + q).abs() < 1e-12);
    }

    #[test]
    fn heading_and_com_are_means() {
        assert!((heading(&[0.1, 0.2, 0.6]) - 0.3).abs() < 1e-12);
        let com = centre_of_mass_xy(&[[1.0, 2.0, 9.0], [3.0, -2.0, 9.0]]);
        assert_eq!(com, Point2::new(2.0, 0.0));
    }

    #[test]
    fn joint_angles_wrap() {
        let phi = joint_angles(&[3.0, -3.0]);
        assert!((phi[0] - (6.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn bent_chain_keeps_link_spacing() {
        let centres = chain_centres(Point2::origin(), 0.2, &[0.5, -0.3, 0.9], 0.065);
        for pair in centres.windows(2) {
            let gap = (pair[1] - pair[0]).norm();
            assert!(gap <= 0.065 + 1e-12 && gap > 0.05);
        }
    }
}
