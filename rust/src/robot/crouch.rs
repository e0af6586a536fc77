//! The automatic crouch: a nominal posture for a robot that comes with none (no SRDF, no joint
//! values for its legs). With straight legs the stance kinematics is singular at the knees and
//! the COM cannot move down, so the legs are bent by solving the stance tasks
//! ([`crate::control::stance`]) for the soles flat where they stand with straight legs, the
//! COM above their midpoint at the walking height and the base as it is; the rest of the body
//! holds its posture, the knees their first guess (the null space of the tasks). Joint limits are respected (the solver
//! clamps into them); a height they do not allow is an error.

use crate::control::stance::{PlanPose, StanceSolver, StanceTasks};
use crate::dynamics::centroidal::com_at;
use crate::dynamics::kinematics::{frame_placement, placements, yaw_rotation};
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::{Data, Model};

use super::legs::{JointRole, Leg};
use super::Sole;

/// The knee bend of the first guess [rad]: a hip drop of about 6 % of the leg for equal thigh
/// and shank (1 − cos(0.35)).
const KNEE_GUESS: f64 = 0.7;

/// The posture (nq) with the legs crouched to `com_height` [m] above the soles, from
/// `posture` (nq, the root turned into the walking frame); the root stays at the origin.
/// Errors are the stance solver's account of why it stopped.
pub fn crouch(
    model: &Model,
    soles: &[Sole; 2],
    base: usize,
    legs: &[Leg; 2],
    posture: &[f64],
    com_height: f64,
) -> Result<Vec<f64>, String> {
    let mut data = Data::new(model);
    placements(model, &mut data, posture);
    let feet = [0, 1].map(|i| frame_placement(model, &data, soles[i].frame));
    let ground = 0.5 * (feet[0].trans.z + feet[1].trans.z);
    let flat = |x: &Se3| Se3 {
        rot: yaw_rotation(x.rot[(1, 0)].atan2(x.rot[(0, 0)])),
        trans: V3::new(x.trans.x, x.trans.y, ground),
    };
    let mid = 0.5 * (feet[0].trans + feet[1].trans);
    let target = PlanPose {
        left: flat(&feet[0]),
        right: flat(&feet[1]),
        com: V3::new(mid.x, mid.y, ground + com_height),
        base: frame_placement(model, &data, base).rot,
    };
    // First guess: the knees bent away from their straight limit, the body lowered as much.
    let mut q = posture.to_vec();
    for joint in legs.iter().flat_map(|l| &l.joints) {
        if joint.role == JointRole::Knee {
            let b = &model.bodies[joint.body];
            let bend = if Leg::knee_straightens_up(model, joint.body) {
                -KNEE_GUESS
            } else {
                KNEE_GUESS
            };
            q[b.idx_q] = (q[b.idx_q] + bend).clamp(b.lower, b.upper);
        }
    }
    let drop = com_at(model, &mut data, &q).z - ground - com_height;
    q[2] -= drop;
    let tasks = StanceTasks {
        left: soles[0].frame,
        right: soles[1].frame,
        base,
    };
    // The guess is also the posture the null space holds: the straight one would pull the
    // knees straight through the joints the tasks leave free (a waist pitch trading COM).
    let mut solver = StanceSolver::new(model, tasks, &q).map_err(|e| e.to_string())?;
    solver
        .solve(model, &target, &mut q, 1e-10, 300)
        .map_err(|f| f.describe())?;
    // Back to the root at the origin (the stance solve moved it down with the COM).
    q[..3].fill(0.0);
    Ok(q)
}
