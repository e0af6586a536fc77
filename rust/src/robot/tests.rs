//! The robot description resolved on biped12: geometry, mistakes, the derived defaults.
use super::testing::biped12_model as biped;
use super::*;

fn description() -> RobotDescription {
    RobotDescription {
        left_foot: "l_sole".into(),
        right_foot: "r_sole".into(),
        sole_size: Some([0.14, 0.08]),
        ..Default::default()
    }
}

#[test]
fn the_stance_geometry_follows_from_the_model() {
    let model = biped();
    let robot = Robot::new(&model, &description()).unwrap();
    assert_eq!(robot.model.frames[robot.base].name, "pelvis");
    assert!(
        (robot.step_width - 0.12).abs() < 1e-9,
        "{}",
        robot.step_width
    );
    assert!(robot.nominal_com_height > 0.25 && robot.nominal_com_height < 0.35);
    assert!((robot.com_height - robot.nominal_com_height).abs() < 1e-8);
    assert!(robot.leg_length > 0.3 && robot.leg_length < 0.45);
    assert!((robot.mass() - model.mass()).abs() < 1e-12);
    // No posture: the legs crouched 0.06 leg lengths below straight, knees bent.
    assert_eq!(robot.posture_source, PostureSource::Crouch);
    let drop = robot.straight_com_height - robot.nominal_com_height;
    assert!(
        (drop - CROUCH_PER_LEG * robot.leg_length).abs() < 1e-8,
        "{drop}"
    );
    let knee = robot
        .model
        .bodies
        .iter()
        .find(|b| b.joint_name == "l_knee")
        .unwrap();
    assert!(
        robot.posture[knee.idx_q] > 0.3,
        "{}",
        robot.posture[knee.idx_q]
    );
    assert!(robot.notes.iter().any(|n| n.contains("crouched")));
}

#[test]
fn the_legs_and_their_joints_roles_follow_from_the_axes() {
    let robot = Robot::new(&biped(), &description()).unwrap();
    let roles: Vec<(String, JointRole)> = robot.legs[0]
        .joints
        .iter()
        .map(|j| (j.name.clone(), j.role))
        .collect();
    let expected = [
        ("l_hip_yaw", JointRole::HipYaw),
        ("l_hip_roll", JointRole::HipRoll),
        ("l_hip_pitch", JointRole::HipPitch),
        ("l_knee", JointRole::Knee),
        ("l_ankle_pitch", JointRole::AnklePitch),
        ("l_ankle_roll", JointRole::AnkleRoll),
    ];
    assert_eq!(
        roles,
        expected.map(|(n, r)| (n.to_string(), r)).to_vec(),
        "{roles:?}"
    );
    assert!(robot.legs[1]
        .joints
        .iter()
        .all(|j| j.name.starts_with("r_")));
    let knee = robot.legs[0].joints[3].body;
    assert_eq!(robot.leg_joint(knee).map(|(i, _)| i), Some(0));
}

#[test]
fn a_turned_root_is_undone_by_the_walking_frame() {
    // The same robot with its root link's frame yawed by π (iCub's root_link has x
    // backward): the soles decide forward, the walking geometry is the same.
    let model = biped();
    let reference = Robot::new(&model, &description()).unwrap();
    let mut turned = model.clone();
    let flip = crate::dynamics::kinematics::yaw_rotation(std::f64::consts::PI);
    for b in turned.bodies.iter_mut().filter(|b| b.parent == Some(0)) {
        b.placement = Se3 {
            rot: flip,
            trans: V3::zeros(),
        }
        .compose(&b.placement);
    }
    for f in turned.frames.iter_mut().filter(|f| f.body == Some(0)) {
        f.placement = Se3 {
            rot: flip,
            trans: V3::zeros(),
        }
        .compose(&f.placement);
    }
    let robot = Robot::new(&turned, &description()).unwrap();
    assert!((robot.step_width - reference.step_width).abs() < 1e-9);
    assert!((robot.nominal_com_height - reference.nominal_com_height).abs() < 1e-6);
    let rot = robot.root_rotation();
    assert!((rot[(0, 0)] + 1.0).abs() < 1e-9, "turned by π: {rot}");
    // Soles whose x points backward: crossed feet, and sole_forward = π undoes it.
    let backward = RobotDescription {
        sole_forward: std::f64::consts::PI,
        ..description()
    };
    let e = Robot::new(&model, &backward).unwrap_err();
    assert!(matches!(e, RobotError::FeetCrossed { .. }), "{e}");
    assert!(e.to_string().contains("sole_forward"), "{e}");
}

#[test]
fn the_sole_box_is_the_bottom_face_of_the_foot_geometry() {
    let model = biped();
    let robot = Robot::new(
        &model,
        &RobotDescription {
            sole_size: None,
            ..description()
        },
    )
    .unwrap();
    // biped12's foot boxes: 0.14 × 0.08, the sole frame at the centre of their bottom
    assert!(
        (robot.soles[0].size[0] - 0.14).abs() < 1e-9,
        "{:?}",
        robot.soles[0].size
    );
    assert!((robot.soles[0].size[1] - 0.08).abs() < 1e-9);
    assert_eq!(robot.soles[0].frame, model.frame_index("l_sole").unwrap());
    assert!(robot.notes.iter().any(|n| n.contains("derived")));
}

#[test]
fn an_offset_adds_a_sole_centre_frame() {
    let model = biped();
    let d = RobotDescription {
        sole_offset: Some([V3::new(0.01, 0.0, 0.0); 2]),
        ..description()
    };
    let robot = Robot::new(&model, &d).unwrap();
    assert_eq!(robot.model.frames.len(), model.frames.len() + 2);
    let f = &robot.model.frames[robot.soles[0].frame];
    assert_eq!(f.name, "l_sole_sole_centre");
    let base = &model.frames[model.frame_index("l_sole").unwrap()];
    assert!((f.placement.trans - base.placement.trans - V3::new(0.01, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn locked_joints_leave_a_smaller_model_at_the_posture() {
    let model = biped();
    let d = RobotDescription {
        posture: vec![
            ("l_hip_pitch".into(), -0.25),
            ("l_knee".into(), 0.5),
            ("l_ankle_pitch".into(), -0.25),
            ("r_hip_pitch".into(), -0.2),
            ("r_knee".into(), 0.4),
            ("r_ankle_pitch".into(), -0.2),
        ],
        locked_joints: vec!["l_hip_yaw".into(), "r_hip_yaw".into(), "l_knee".into()],
        ..description()
    };
    let robot = Robot::new(&model, &d).unwrap();
    assert_eq!(robot.model.nv, model.nv - 3);
    assert_eq!(robot.locked.len(), 3);
    assert_eq!(robot.locked[2], ("l_knee".to_string(), 0.5));
    assert!(robot.model.bodies.iter().all(|b| b.joint_name != "l_knee"));
    assert!((robot.mass() - model.mass()).abs() < 1e-12);
    let r_knee = robot
        .model
        .bodies
        .iter()
        .find(|b| b.joint_name == "r_knee")
        .unwrap();
    assert_eq!(robot.posture[r_knee.idx_q], 0.4);
    // Locked at their posture values, the joints leave the nominal stance as it was.
    let unlocked = Robot::new(
        &model,
        &RobotDescription {
            locked_joints: Vec::new(),
            ..d.clone()
        },
    )
    .unwrap();
    assert!((robot.nominal_com_height - unlocked.nominal_com_height).abs() < 1e-12);
    assert!((robot.step_width - unlocked.step_width).abs() < 1e-12);
    assert_eq!(robot.posture_source, PostureSource::Given);
}

#[test]
fn mistakes_are_typed_by_the_key_they_are_about() {
    let model = biped();
    let e = Robot::new(
        &model,
        &RobotDescription {
            right_foot: "toe".into(),
            ..description()
        },
    )
    .unwrap_err();
    assert!(
        matches!(&e, RobotError::UnknownFrame { key: "right_foot", name, .. } if name == "toe")
    );
    assert_eq!(e.key(), Some("right_foot"));
    let e = Robot::new(
        &model,
        &RobotDescription {
            posture: vec![("l_knee".into(), 9.0)],
            ..description()
        },
    )
    .unwrap_err();
    assert!(matches!(e, RobotError::OutOfLimits { value, .. } if value == 9.0));
}

#[test]
fn mistakes_name_the_frame_or_joint() {
    let model = biped();
    let err = |d: RobotDescription| Robot::new(&model, &d).unwrap_err().to_string();
    let e = err(RobotDescription {
        left_foot: "left_sole_link".into(),
        ..description()
    });
    assert!(
        e.contains("left_foot") && e.contains("left_sole_link"),
        "{e}"
    );
    assert!(e.contains("l_sole"), "suggests the close frames: {e}");
    let e = err(RobotDescription {
        posture: vec![("elbow".into(), 0.3)],
        ..description()
    });
    assert!(e.contains("posture") && e.contains("elbow"), "{e}");
    let e = err(RobotDescription {
        left_foot: "r_sole".into(),
        right_foot: "l_sole".into(),
        ..description()
    });
    assert!(e.contains("not to the left"), "{e}");
    let e = err(RobotDescription {
        sole_size: Some([0.0, 0.08]),
        ..description()
    });
    assert!(e.contains("sole_size"), "{e}");
    let e = err(RobotDescription {
        base: Some("l_foot".into()),
        ..description()
    });
    assert!(e.contains("below the foot"), "{e}");
}
