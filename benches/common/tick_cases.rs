//! The controller ticks timed by `benches/tick_min.rs` and `benches/control.rs` (criterion) and
//! counted by `benches/tick_count.rs`.
use gzmp::control::{FootTarget, Targets};
use gzmp::dynamics::centroidal::com_at;
use gzmp::dynamics::kinematics::{frame_placement, placements};
use gzmp::dynamics::spatial::{Motion, M3, V3};
use gzmp::dynamics::Data;
use gzmp::robot::Robot;

/// Targets that hold the current pose; `swing_left` makes the left foot a task.
fn holding_targets(robot: &Robot, q: &[f64], swing_left: bool) -> Targets {
    let model = &robot.model;
    let mut data = Data::new(model);
    let com = com_at(model, &mut data, q);
    placements(model, &mut data, q);
    let [left, right] = robot.sole_frames();
    let foot = |frame: usize, contact: bool| FootTarget {
        placement: frame_placement(model, &data, frame),
        velocity: Motion::zero(),
        acceleration: Motion::zero(),
        contact,
    };
    Targets {
        com: [com, V3::zeros(), V3::zeros()],
        ham: [[0.0; 2]; 2],
        base: (M3::identity(), V3::zeros(), V3::zeros()),
        feet: [foot(left, !swing_left), foot(right, true)],
    }
}

/// The three ticks of a robot: holding in double and in single support, and pushed in single
/// support (base velocity 0.3 m/s forward, a pitch acceleration asked of the base: 100 rad/s²
/// of the light biped12, 20 of the humanoids, so that the cones bind).
pub fn ticks(robot: &Robot, q: &[f64]) -> Vec<(&'static str, Vec<f64>, Targets)> {
    let nv = robot.model.nv;
    let still = vec![0.01; nv];
    let mut pushed = still.clone();
    pushed[0] = 0.3;
    let mut asked = holding_targets(robot, q, true);
    let pitch = if robot.mass() < 20.0 { 100.0 } else { 20.0 };
    asked.base.2 = V3::new(0.0, pitch, 0.0);
    vec![
        (
            "double_support",
            still.clone(),
            holding_targets(robot, q, false),
        ),
        ("single_support", still, holding_targets(robot, q, true)),
        ("single_support_pushed", pushed, asked),
    ]
}
