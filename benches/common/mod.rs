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
        sole_size: Some([0.14, 0.08]),
        posture,
        ..Default::default()
    };
    Robot::new(&biped(), &d).expect("biped12 robot")
}

/// The `robots` folder of PyPI `example-robot-data`: `$EXAMPLE_ROBOT_DATA`, else looked for in
/// the active virtual environment (`$VIRTUAL_ENV`) and in the repository's `.venv`.
pub fn example_robot_data() -> Option<std::path::PathBuf> {
    if let Some(dir) = std::env::var_os("EXAMPLE_ROBOT_DATA") {
        return Some(dir.into());
    }
    let mut envs: Vec<std::path::PathBuf> = Vec::new();
    if let Some(venv) = std::env::var_os("VIRTUAL_ENV") {
        envs.push(venv.into());
    }
    envs.push(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv"));
    for env in envs {
        let Ok(libs) = std::fs::read_dir(env.join("lib")) else {
            continue;
        };
        for lib in libs.flatten() {
            let dir = lib
                .path()
                .join("site-packages/cmeel.prefix/share/example-robot-data/robots");
            if dir.is_dir() {
                return Some(dir);
            }
        }
    }
    None
}

/// A robot for the simulator benches: model, feet, standing pose, implicit-PD gains.
pub struct SimRobot {
    pub name: &'static str,
    pub model: Model,
    pub feet: Vec<gzmp::sim::Foot>,
    /// Standing on its feet, 0.1 mm above the ground.
    pub q0: Vec<f64>,
    /// kp = 10 rad⁻¹ × effort limit, kd = 0.025 s × kp (benches/compare_simulators.py).
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
}

impl SimRobot {
    /// The implicit joint PD that holds the standing joints of `q0` with the bench gains.
    pub fn holding_pd(&self) -> gzmp::sim::JointPd<'_> {
        gzmp::sim::JointPd {
            q_target: Some(&self.q0[7..]),
            v_target: None,
            kp: &self.kp,
            kd: &self.kd,
        }
    }

    /// Zero feed-forward joint torques, one per actuated joint.
    pub fn no_torques(&self) -> Vec<f64> {
        vec![0.0; self.kp.len()]
    }

    fn new(name: &'static str, model: Model, feet: Vec<gzmp::sim::Foot>, q0: Vec<f64>) -> Self {
        let kp: Vec<f64> = model.bodies[1..].iter().map(|b| 10.0 * b.effort).collect();
        let kd = kp.iter().map(|k| 0.025 * k).collect();
        Self {
            name,
            model,
            feet,
            q0,
            kp,
            kd,
        }
    }
}

/// Lifts `q` (its base height) so that the lowest point of the feet is 0.1 mm above the ground.
fn on_the_ground(model: &Model, feet: &[gzmp::sim::Foot], mut q: Vec<f64>) -> Vec<f64> {
    use gzmp::dynamics::geometry::Shape;
    use gzmp::dynamics::kinematics::{frame_placement, placements};
    use gzmp::sim::Foot;
    let mut data = gzmp::dynamics::Data::new(model);
    placements(model, &mut data, &q);
    let mut lowest = f64::INFINITY;
    for foot in feet {
        match foot {
            Foot::Sole(s) => {
                let f = model.frame_index(&s.frame).expect("sole frame");
                lowest = lowest.min(frame_placement(model, &data, f).trans.z);
            }
            Foot::Link(link) => {
                for c in model.collisions.iter().filter(|c| c.link == *link) {
                    let body = c.body.expect("a moving foot");
                    let centre = data.o_m_i[body].compose(&c.placement).trans.z;
                    if let Shape::Sphere { radius } = c.shape {
                        lowest = lowest.min(centre - radius);
                    }
                }
            }
        }
    }
    q[2] -= lowest + 1e-4;
    q
}

/// biped12 (knees bent), and G1 / Talos from `example-robot-data` when it is installed (see
/// benches/compare_simulators.py for the set-up, the same there).
pub fn sim_robots() -> Vec<SimRobot> {
    let model = biped();
    let q0 = standing_pose(model.nq);
    let mut robots = vec![SimRobot::new(
        "biped12",
        model,
        vec!["l_foot".into(), "r_foot".into()],
        q0,
    )];
    let Some(dir) = example_robot_data() else {
        eprintln!(
            "example-robot-data not found (set EXAMPLE_ROBOT_DATA to its robots folder): \
             G1 and Talos skipped"
        );
        return robots;
    };
    robots.extend(humanoids(&dir));
    robots
}

/// G1 and Talos from `example-robot-data`, for a test that needs them: missing, it fails
/// unless `GZMP_ALLOW_MISSING_ROBOTS=1` (then it runs on biped12 only, with a note), so that
/// the corpora are present wherever the tests run (CI installs them with `.[test]`).
pub fn sim_robots_required() -> Vec<SimRobot> {
    let model = biped();
    let q0 = standing_pose(model.nq);
    let mut robots = vec![SimRobot::new(
        "biped12",
        model,
        vec!["l_foot".into(), "r_foot".into()],
        q0,
    )];
    match example_robot_data() {
        Some(dir) => robots.extend(humanoids(&dir)),
        None if std::env::var("GZMP_ALLOW_MISSING_ROBOTS").as_deref() == Ok("1") => {
            eprintln!(
                "example-robot-data not found: G1 and Talos skipped (GZMP_ALLOW_MISSING_ROBOTS=1)"
            )
        }
        None => panic!(
            "example-robot-data not found (pip install example-robot-data, or set \
             EXAMPLE_ROBOT_DATA to its robots folder; GZMP_ALLOW_MISSING_ROBOTS=1 runs without it)"
        ),
    }
    robots
}

/// G1 and Talos standing on their feet (`dir`: the robots folder of example-robot-data).
fn humanoids(dir: &std::path::Path) -> Vec<SimRobot> {
    use gzmp::sim::{Foot, Sole};
    let mut robots = Vec::new();
    let load = |path: &str| {
        let text = std::fs::read_to_string(dir.join(path)).expect("URDF readable");
        gzmp::dynamics::model_from_urdf_str(&text, &UrdfOptions::default()).expect("URDF loads")
    };
    let g1 = load("g1_description/urdf/g1_29dof_rev_1_0.urdf");
    let feet: Vec<Foot> = vec![
        "left_ankle_roll_link".into(),
        "right_ankle_roll_link".into(),
    ];
    let q = on_the_ground(&g1, &feet, neutral(&g1));
    robots.push(SimRobot::new("g1", g1, feet, q));
    let talos = load("talos_data/robots/talos_reduced.urdf");
    let feet: Vec<Foot> = ["left_sole_link", "right_sole_link"]
        .iter()
        .map(|f| {
            Foot::Sole(Sole {
                frame: f.to_string(),
                offset: [0.0; 3],
                size: [0.21, 0.13, 0.02],
            })
        })
        .collect();
    let q = on_the_ground(&talos, &feet, neutral(&talos));
    robots.push(SimRobot::new("talos", talos, feet, q));
    robots
}

/// The neutral configuration (base at the origin, upright).
fn neutral(model: &Model) -> Vec<f64> {
    let mut q = vec![0.0; model.nq];
    q[6] = 1.0;
    q
}

/// A walking robot for the controller benches.
pub struct ControlRobot {
    pub name: &'static str,
    pub robot: Robot,
    /// Standing on both soles at the nominal posture.
    pub q0: Vec<f64>,
}

/// biped12, and G1 and Talos from `example-robot-data` when it is installed, as walking robots
/// with the sole frames, sizes and postures of `examples/g1.toml` and `examples/talos.toml`.
pub fn control_robots() -> Vec<ControlRobot> {
    let biped = biped_robot();
    let q0 = standing_pose(biped.model.nq);
    let mut out = vec![ControlRobot {
        name: "biped12",
        robot: biped,
        q0,
    }];
    let Some(dir) = example_robot_data() else {
        eprintln!(
            "example-robot-data not found (set EXAMPLE_ROBOT_DATA to its robots folder): \
             G1 and Talos skipped"
        );
        return out;
    };
    let load = |path: &str| {
        let text = std::fs::read_to_string(dir.join(path)).expect("URDF readable");
        gzmp::dynamics::model_from_urdf_str(&text, &UrdfOptions::default()).expect("URDF loads")
    };
    let posture = |pairs: &[(&str, f64)]| -> Vec<(String, f64)> {
        pairs.iter().map(|(n, x)| (n.to_string(), *x)).collect()
    };
    let g1 = RobotDescription {
        left_foot: "left_ankle_roll_link".into(),
        right_foot: "right_ankle_roll_link".into(),
        sole_offset: Some([nalgebra::Vector3::new(0.035, 0.0, -0.035); 2]),
        sole_size: Some([0.17, 0.06]),
        base: Some("pelvis".into()),
        posture: posture(&[
            ("left_hip_pitch_joint", -0.3),
            ("left_knee_joint", 0.6),
            ("left_ankle_pitch_joint", -0.3),
            ("right_hip_pitch_joint", -0.3),
            ("right_knee_joint", 0.6),
            ("right_ankle_pitch_joint", -0.3),
            ("left_shoulder_roll_joint", 0.25),
            ("right_shoulder_roll_joint", -0.25),
            ("left_elbow_joint", 0.9),
            ("right_elbow_joint", 0.9),
        ]),
        armature: 0.01,
        ..Default::default()
    };
    let talos = RobotDescription {
        left_foot: "left_sole_link".into(),
        right_foot: "right_sole_link".into(),
        sole_size: Some([0.21, 0.13]),
        base: Some("base_link".into()),
        posture: posture(&[
            ("arm_left_1_joint", 0.25847),
            ("arm_left_2_joint", 0.173046),
            ("arm_left_4_joint", -0.525366),
            ("arm_right_1_joint", -0.25847),
            ("arm_right_2_joint", -0.173046),
            ("arm_right_4_joint", -0.525366),
            ("leg_left_3_joint", -0.411354),
            ("leg_left_4_joint", 0.859395),
            ("leg_left_5_joint", -0.448041),
            ("leg_right_3_joint", -0.411354),
            ("leg_right_4_joint", 0.859395),
            ("leg_right_5_joint", -0.448041),
        ]),
        armature: 0.1,
        ..Default::default()
    };
    for (name, path, d) in [
        ("g1", "g1_description/urdf/g1_29dof_rev_1_0.urdf", g1),
        ("talos", "talos_data/robots/talos_reduced.urdf", talos),
    ] {
        let robot = Robot::new(&load(path), &d).expect("robot");
        let q0 = robot.posture.clone();
        out.push(ControlRobot { name, robot, q0 });
    }
    out
}
