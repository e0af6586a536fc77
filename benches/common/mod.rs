//! Setup shared by the criterion benches: the packaged biped and its standing pose.
// Each bench uses a subset of these helpers.
#![allow(dead_code)]

use gzmp::dynamics::{model_from_urdf_file, Model, UrdfOptions};
use gzmp::robot::{Robot, RobotDescription};

/// The packaged 12-dof biped (`python/gzmp/robots/biped12/biped12.urdf`), floating base.
pub fn biped() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("python/gzmp/robots/biped12/biped12.urdf");
    model_from_urdf_file(&path, &UrdfOptions::default()).expect("biped12.urdf loads")
}

/// Standing on both soles with the knees bent (COM at 0.30 m), 0.1 mm into the ground.
pub fn standing_pose(nq: usize) -> Vec<f64> {
    let mut q = vec![0.0; nq];
    q[2] = 0.435_599_268_111_161_3 - 1e-4;
    q[6] = 1.0;
    for (k, value) in [
        (9, -0.35),
        (10, 0.7),
        (11, -0.35),
        (15, -0.35),
        (16, 0.7),
        (17, -0.35),
    ] {
        q[k] = value;
    }
    q
}

/// biped12 as a walking robot: its soles, bent knees (a bench input; the packaged description
/// is `python/gzmp/robots/biped12/robot.toml`).
pub fn biped_robot() -> Robot {
    let posture = ["l", "r"]
        .iter()
        .flat_map(|s| {
            [
                (format!("{s}_hip_pitch"), -0.35),
                (format!("{s}_knee"), 0.7),
                (format!("{s}_ankle_pitch"), -0.35),
            ]
        })
        .collect();
    let d = RobotDescription {
        left_foot: "l_sole".into(),
        right_foot: "r_sole".into(),
        sole_size: [0.14, 0.08],
        posture,
        ..Default::default()
    };
    Robot::new(&biped(), &d).expect("biped12 robot")
}
