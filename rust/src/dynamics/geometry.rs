//! Collision geometry read from the URDF, attached to bodies (for the simulator and drawing).

use std::sync::Arc;

use super::spatial::Se3;

/// A collision shape, in its own frame (URDF conventions: cylinders and capsules along z).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Box with full side lengths [m].
    Box { size: [f64; 3] },
    /// Cylinder of `radius` and `length` along z [m].
    Cylinder { radius: f64, length: f64 },
    /// Capsule of `radius` and cylinder `length` along z [m].
    Capsule { radius: f64, length: f64 },
    /// Sphere [m].
    Sphere { radius: f64 },
    /// The convex hull of a collision mesh: its vertices, (n, 3) [m], the URDF's `scale`
    /// applied (shared between the models loaded from the same file).
    ConvexHull { vertices: Arc<[[f64; 3]]> },
}

/// One collision shape of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// The URDF link it belongs to.
    pub link: String,
    /// The body it moves with (`None`: the world).
    pub body: Option<usize>,
    /// Shape frame in the body frame.
    pub placement: Se3,
    /// The shape.
    pub shape: Shape,
}
