//! The ground's contact manifolds without allocation: a query dispatcher that computes the
//! manifold of a half-space (the ground) and a convex shape with a polygonal feature map (the
//! feet's boxes and hulls, capsules, cylinders) and leaves every other query to parry's
//! [`DefaultQueryDispatcher`] (chained after it).
//!
//! parry 0.31's `contact_manifold_halfspace_pfm` moves the manifold's points out
//! (`mem::take`) to match the new points against them, so the manifold's point buffer is
//! reallocated for every such pair every step (two allocations a step on a robot standing on
//! two feet). This is the same computation, in the same floating-point order, with the old
//! points copied to the stack instead: the buffer keeps its capacity. The fix belongs in parry
//! (the same change in `contact_manifolds_halfspace_pfm.rs`); until then it lives here.

use rapier3d_f64::geometry::{ContactData, ContactManifoldData};
use rapier3d_f64::math::{Pose, Real, Vector};
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, NonlinearRigidMotion,
    PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit, ShapeCastOptions, ShapeDistance,
    ShapeIntersection, TrackedContact, Unsupported,
};
use rapier3d_f64::parry::shape::{
    HalfSpace, PackedFeatureId, PolygonalFeature, PolygonalFeatureMap, Shape, ShapeType,
};

/// See the module doc; use as `GroundDispatcher.chain(DefaultQueryDispatcher)`.
pub struct GroundDispatcher;

/// Most points a half-space–feature manifold has (a polygonal feature's vertices).
const MAX_POINTS: usize = 4;

/// The manifold of `halfspace1` and `pfm2` (`pos12`: shape 2 in shape 1's frame; `flipped`:
/// the half-space is the pair's second shape), the contact data carried over from the
/// manifold's previous points with the same feature ids. `false` (manifold untouched) when the
/// manifold holds more old points than a feature has vertices (not one this function made).
fn halfspace_pfm(
    pos12: &Pose,
    halfspace1: &HalfSpace,
    pfm2: &dyn PolygonalFeatureMap,
    border_radius2: Real,
    prediction: Real,
    manifold: &mut ContactManifold<ContactManifoldData, ContactData>,
    flipped: bool,
) -> bool {
    let n_old = manifold.points.len();
    if n_old > MAX_POINTS {
        return false;
    }
    let normal1_2 = pos12.rotation.inverse() * halfspace1.normal;
    let mut feature2 = PolygonalFeature::default();
    pfm2.local_support_feature(-normal1_2, &mut feature2);
    let mut old: [Option<TrackedContact<ContactData>>; MAX_POINTS] = [None; MAX_POINTS];
    for (slot, point) in old.iter_mut().zip(&manifold.points) {
        *slot = Some(*point);
    }
    manifold.points.clear();
    for i in 0..feature2.num_vertices {
        let vtx2 = feature2.vertices[i];
        let vtx2_1 = pos12 * vtx2;
        let dist_to_plane = vtx2_1.dot(halfspace1.normal);
        if dist_to_plane - border_radius2 <= prediction {
            manifold.points.push(TrackedContact::flipped(
                vtx2_1 - halfspace1.normal * dist_to_plane,
                vtx2 - normal1_2 * border_radius2,
                PackedFeatureId::face(0),
                feature2.vids[i],
                dist_to_plane - border_radius2,
                flipped,
            ));
        }
    }
    if flipped {
        manifold.local_n1 = -normal1_2;
        manifold.local_n2 = halfspace1.normal;
    } else {
        manifold.local_n1 = halfspace1.normal;
        manifold.local_n2 = -normal1_2;
    }
    // parry's `match_contacts`: the last old point with the same feature ids wins.
    for contact in &mut manifold.points {
        for o in old[..n_old].iter().flatten() {
            if contact.fid1 == o.fid1 && contact.fid2 == o.fid2 {
                contact.data = o.data;
            }
        }
    }
    true
}

/// The half-space and the other shape of a pair that parry's default dispatcher sends to
/// `contact_manifold_halfspace_pfm` (a ball goes to its own routine, composite shapes have no
/// feature map), with the flag that the half-space is the second shape.
fn halfspace_pair<'a>(
    g1: &'a dyn Shape,
    g2: &'a dyn Shape,
) -> Option<(&'a HalfSpace, (&'a dyn PolygonalFeatureMap, Real), bool)> {
    let (t1, t2) = (g1.shape_type(), g2.shape_type());
    if t1 == ShapeType::Ball || t2 == ShapeType::Ball {
        return None;
    }
    if t1 == ShapeType::HalfSpace {
        Some((g1.as_halfspace()?, g2.as_polygonal_feature_map()?, false))
    } else if t2 == ShapeType::HalfSpace {
        Some((g2.as_halfspace()?, g1.as_polygonal_feature_map()?, true))
    } else {
        None
    }
}

impl QueryDispatcher for GroundDispatcher {
    fn intersection_test(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        Err(Unsupported)
    }
    fn distance(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
    ) -> Result<ShapeDistance, Unsupported> {
        Err(Unsupported)
    }
    fn contact(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        Err(Unsupported)
    }
    fn closest_points(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        Err(Unsupported)
    }
    fn cast_shapes(
        &self,
        _: &Pose,
        _: Vector,
        _: &dyn Shape,
        _: &dyn Shape,
        _: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }
    fn cast_shapes_nonlinear(
        &self,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: &NonlinearRigidMotion,
        _: &dyn Shape,
        _: Real,
        _: Real,
        _: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        Err(Unsupported)
    }
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for GroundDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<ContactManifoldData, ContactData>>,
        _: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        let Some((halfspace, (pfm, radius), flipped)) = halfspace_pair(g1, g2) else {
            return Err(Unsupported);
        };
        if manifolds.is_empty() {
            manifolds.push(ContactManifold::new());
        }
        let pos = if flipped { pos12.inverse() } else { *pos12 };
        if halfspace_pfm(
            &pos,
            halfspace,
            pfm,
            radius,
            prediction,
            &mut manifolds[0],
            flipped,
        ) {
            Ok(())
        } else {
            Err(Unsupported)
        }
    }

    fn contact_manifold_convex_convex(
        &self,
        _: &Pose,
        _: &dyn Shape,
        _: &dyn Shape,
        _: Option<&dyn NormalConstraints>,
        _: Option<&dyn NormalConstraints>,
        _: Real,
        _: &mut ContactManifold<ContactManifoldData, ContactData>,
    ) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d_f64::math::Rotation;
    use rapier3d_f64::parry::query::DefaultQueryDispatcher;
    use rapier3d_f64::parry::shape::{Ball, Capsule, Cuboid, Cylinder, RoundCuboid};

    type Manifolds = Vec<ContactManifold<ContactManifoldData, ContactData>>;

    /// Everything a manifold's points carry, bit for bit (`{:?}` of an `f64` round-trips).
    fn bits(m: &Manifolds) -> String {
        m.iter()
            .map(|m| format!("{:?} {:?} {:?}", m.local_n1, m.local_n2, m.points))
            .collect()
    }

    /// The same manifolds as parry's default dispatcher, bit for bit, along a motion that
    /// tilts and lifts shapes over the ground (points appear, vanish and are matched to the
    /// previous ones, which carry impulses), the half-space first or second.
    #[test]
    fn ground_manifolds_equal_parrys() {
        let ground = HalfSpace::new(Vector::Z);
        let shapes: Vec<Box<dyn Shape>> = vec![
            Box::new(Cuboid::new(Vector::new(0.1, 0.05, 0.01))),
            Box::new(RoundCuboid {
                inner_shape: Cuboid::new(Vector::new(0.1, 0.05, 0.01)),
                border_radius: 0.002,
            }),
            Box::new(Capsule::new_z(0.1, 0.03)),
            Box::new(Cylinder::new(0.05, 0.04)),
            Box::new(Ball::new(0.05)),
        ];
        let ours = GroundDispatcher.chain(DefaultQueryDispatcher);
        let mut matched = 0;
        for shape in &shapes {
            for flipped in [false, true] {
                let (mut a, mut b): (Manifolds, Manifolds) = (Vec::new(), Vec::new());
                let (mut wa, mut wb) = (None, None);
                for k in 0..200 {
                    let t = k as f64 * 0.05;
                    let pose = Pose::from_parts(
                        Vector::new(0.01 * t, 0.0, 0.02 * (1.3 * t).sin() + 0.005),
                        Rotation::from_scaled_axis(Vector::new(
                            0.3 * (0.7 * t).sin(),
                            0.2 * (1.1 * t).cos(),
                            0.1 * t,
                        )),
                    );
                    let (g1, g2, pos12): (&dyn Shape, &dyn Shape, Pose) = if flipped {
                        (&**shape, &ground, pose.inverse())
                    } else {
                        (&ground, &**shape, pose)
                    };
                    let ra = ours.contact_manifolds(&pos12, g1, g2, 0.002, &mut a, &mut wa);
                    let rb = DefaultQueryDispatcher
                        .contact_manifolds(&pos12, g1, g2, 0.002, &mut b, &mut wb);
                    assert_eq!(ra.is_ok(), rb.is_ok());
                    assert_eq!(bits(&a), bits(&b), "step {k}, flipped {flipped}");
                    // impulses to carry over to the next step's matching points
                    for m in a.iter_mut().chain(b.iter_mut()) {
                        for (i, p) in m.points.iter_mut().enumerate() {
                            p.data.impulse = k as f64 + 0.1 * i as f64 + 0.01 * p.dist;
                        }
                    }
                    matched += a.iter().map(|m| m.points.len()).sum::<usize>();
                }
            }
        }
        assert!(matched > 1000, "{matched} points compared");
    }
}
