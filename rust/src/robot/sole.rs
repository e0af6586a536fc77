//! A sole's box from the foot's collision geometry: the bottom face of the shapes on the foot's
//! body, seen from the sole frame. Every shape of the body is turned into points (a box's
//! corners, a mesh's hull vertices, the bottom point of a sphere, rims of cylinders and
//! capsules), expressed in the sole frame; the points within [`BOTTOM_BAND`] of the lowest form
//! the bottom face, and its bounding rectangle along the frame's x and y is the sole: its size,
//! and its centre (at the lowest height) as the offset. G1's four collision spheres per foot
//! give 0.17 × 0.055 m at (0.035, 0, −0.035) in the ankle-roll frame; Talos' mesh feet
//! 0.221 × 0.134 m.

use crate::dynamics::geometry::Shape;
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::Model;

/// Points this close to the lowest [m] belong to the bottom face.
pub const BOTTOM_BAND: f64 = 0.003;
/// A bottom face narrower than this [m] (a rounded or pointed foot) is no sole.
pub const MIN_SOLE: f64 = 0.01;

/// Points of a shape in its own frame: enough to find its lowest face in any orientation.
fn points(shape: &Shape, down: &V3) -> Vec<V3> {
    let circle = |radius: f64, z: f64| -> Vec<V3> {
        (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                V3::new(radius * a.cos(), radius * a.sin(), z)
            })
            .collect()
    };
    match shape {
        Shape::Box { size } => {
            let h = V3::from(*size) * 0.5;
            (0..8)
                .map(|k| {
                    V3::new(
                        if k & 1 == 0 { -h.x } else { h.x },
                        if k & 2 == 0 { -h.y } else { h.y },
                        if k & 4 == 0 { -h.z } else { h.z },
                    )
                })
                .collect()
        }
        // The lowest point of a sphere (`down`: the sole frame's −z in the shape's frame).
        Shape::Sphere { radius } => vec![down * *radius],
        Shape::Cylinder { radius, length } => {
            let mut p = circle(*radius, -0.5 * length);
            p.extend(circle(*radius, 0.5 * length));
            p
        }
        Shape::Capsule { radius, length } => {
            let mut p = Vec::new();
            for z in [-0.5 * length, 0.5 * length] {
                p.push(V3::new(0.0, 0.0, z) + down * *radius);
                p.extend(circle(*radius, z));
            }
            p
        }
        Shape::ConvexHull { vertices } => vertices.iter().map(|v| V3::from(*v)).collect(),
    }
}

/// The sole box under frame `sole` (on body `body`) from the body's collision shapes: (length,
/// width) [m] along the frame's x and y and the centre of the bottom face in the frame [m];
/// `None` when the body has no shape or its bottom is narrower than [`MIN_SOLE`].
pub fn from_collisions(model: &Model, body: usize, sole: &Se3) -> Option<([f64; 2], V3)> {
    let inverse = sole.inverse();
    let mut all = Vec::new();
    for c in model.collisions.iter().filter(|c| c.body == Some(body)) {
        let to_sole = inverse.compose(&c.placement);
        let down = to_sole.rot.transpose() * V3::new(0.0, 0.0, -1.0);
        all.extend(
            points(&c.shape, &down)
                .into_iter()
                .map(|p| to_sole.act_point(&p)),
        );
    }
    let lowest = all.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    if !lowest.is_finite() {
        return None;
    }
    let bottom: Vec<&V3> = all.iter().filter(|p| p.z <= lowest + BOTTOM_BAND).collect();
    let range = |f: fn(&V3) -> f64| {
        let lo = bottom.iter().map(|p| f(p)).fold(f64::INFINITY, f64::min);
        let hi = bottom
            .iter()
            .map(|p| f(p))
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let (x0, x1) = range(|p| p.x);
    let (y0, y1) = range(|p| p.y);
    let size = [x1 - x0, y1 - y0];
    if size.iter().any(|s| s.is_nan() || *s < MIN_SOLE) {
        return None;
    }
    Some((size, V3::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), lowest)))
}
