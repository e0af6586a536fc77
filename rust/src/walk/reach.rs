//! Before a walk: can the robot reach its plan? The generator's open-loop pattern gives the COM
//! path; the stance kinematics ([`crate::control::stance`]) is solved along it every
//! [`CHECK_PERIOD`] with the soles where the plan puts them — the same equations the walk's
//! start and the momentum prediction solve. A sample it cannot meet is an error naming the
//! time and the joints at their limits, before anything is simulated.

use crate::control::stance::{posture_guess, PlanPose, StanceSolver, StanceTasks};
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{M3, V3};
use crate::error::Result;
use crate::invalid;
use crate::pattern::Generator;
use crate::robot::Robot;

use super::plan::WalkPlan;

/// Time between two checked samples [s].
pub const CHECK_PERIOD: f64 = 0.02;

/// Checks every [`CHECK_PERIOD`] of `plan` (`ratio` simulator steps per generator sample,
/// simulator period `sim_dt` [s]) against the stance kinematics, along the generator's
/// open-loop pattern from rest; `base` is the base's nominal orientation.
pub fn check_reachable(
    robot: &Robot,
    generator: &Generator,
    plan: &WalkPlan,
    ratio: usize,
    sim_dt: f64,
    base: &M3,
) -> Result<()> {
    let pattern = generator.run(&plan.zmp_ref, plan.zmp_offset.as_deref())?;
    let com: Vec<[f64; 2]> = pattern
        .state_block(0)
        .chunks_exact(2)
        .map(|c| [c[0], c[1]])
        .collect();
    check_course(robot, plan, 0, &com, ratio, sim_dt, base)
}

/// Checks every [`CHECK_PERIOD`] of `plan` from generator sample `first` on, the COM (x, y)
/// of sample `first + j` at `com[j]`, against the stance kinematics.
pub fn check_course(
    robot: &Robot,
    plan: &WalkPlan,
    first: usize,
    com: &[[f64; 2]],
    ratio: usize,
    sim_dt: f64,
    base: &M3,
) -> Result<()> {
    let model = &robot.model;
    let mut solver = StanceSolver::new(model, StanceTasks::of(robot), &robot.posture)?;
    let stride = ((CHECK_PERIOD / (sim_dt * ratio as f64)).round() as usize).max(1);
    let mut q = Vec::new();
    for (j, c) in com.iter().enumerate().step_by(stride) {
        let k = first + j;
        let n = k * ratio;
        let [l, r] = [plan.feet[0].target(n), plan.feet[1].target(n)];
        let [yaw, _, _] = plan.heading(n);
        let pose = PlanPose {
            left: l.placement,
            right: r.placement,
            com: V3::new(c[0], c[1], plan.ground(n) + plan.com_height),
            base: yaw_rotation(yaw) * base,
        };
        if q.is_empty() {
            q = posture_guess(robot, pose.com, yaw);
        }
        solver
            .solve(model, &pose, &mut q, 1e-8, if j == 0 { 200 } else { 50 })
            .map_err(|f| {
                invalid!(
                    "the plan is not reachable at t = {:.3} s (generator sample {k}): the soles \
                     where the plan puts them with the COM at {:.3} m leave a {}; lower the COM \
                     height, shorten the step or widen the joint limits",
                    n as f64 * sim_dt,
                    plan.com_height,
                    f.describe()
                )
            })?;
    }
    Ok(())
}
