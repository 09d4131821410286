//! The per-slot CSV of `snakegait rollout` (README, "Rollout CSV columns").

use super::SlotReport;
use std::fmt::Write;

/// Header of the rollout CSV of a snake with `joints` joints.
pub(crate) fn header(joints: usize) -> String {
    let joints: Vec<String> = (1..=joints).map(|j| format!("joint_power_w_{j}")).collect();
    format!(
        "slot,t_end_s,power_w,velocity_mps,speed_eq10_mps,head_x,head_y,head_z,{},com_x,head_velocity_mps,com_velocity_mps",
        joints.join(",")
    )
}

/// The rollout CSV of a snake with `joints` joints (one power column each), header included;
/// floats use Rust's shortest round-trip form, so equal runs give byte-identical files.
///
/// ```
/// let csv = snakegait::env::rollout::to_csv(4, &[]);
/// assert!(csv.starts_with("slot,t_end_s,power_w"));
/// assert!(csv.contains("joint_power_w_4,com_x"));
/// ```
#[must_use]
pub fn to_csv(joints: usize, reports: &[SlotReport]) -> String {
    let mut csv = header(joints);
    csv.push('\n');
    for r in reports {
        let _ = write!(
            csv,
            "{},{},{},{},{},{},{},{}",
            r.slot,
            r.t_end_s,
            r.power_w,
            r.velocity_mps,
            r.speed_eq10_mps,
            r.head[0],
            r.head[1],
            r.head[2]
        );
        for power in &r.joint_power_w {
            let _ = write!(csv, ",{power}");
        }
        let _ = writeln!(
            csv,
            ",{},{},{}",
            r.com[0], r.head_velocity_mps, r.com_velocity_mps
        );
    }
    csv
}
