//! The planned support polygon on flat ground and a point's signed distance to its edge: the
//! closed loop's "ZMP outside the support for too long" fall criterion.

/// Corners of a sole box of `size` = (length, width) [m] centred at `centre` [m] with heading
/// `yaw` [rad], counter-clockwise.
pub fn sole_corners(centre: [f64; 2], yaw: f64, size: [f64; 2]) -> [[f64; 2]; 4] {
    let (s, c) = yaw.sin_cos();
    let (hl, hw) = (0.5 * size[0], 0.5 * size[1]);
    [[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]]
        .map(|[x, y]| [centre[0] + c * x - s * y, centre[1] + s * x + c * y])
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull of `points`, counter-clockwise (Andrew's monotone chain; collinear points
/// dropped). Fewer than three distinct points give what is there.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop(); // the last point starts the other chain
    }
    hull
}

/// Signed distance [m] of `p` to the boundary of the counter-clockwise convex `polygon`:
/// positive inside, negative outside (the largest violation of an edge's half-plane).
pub fn edge_distance(polygon: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = polygon.len();
    if n < 3 {
        return f64::NEG_INFINITY;
    }
    let mut worst = f64::NEG_INFINITY;
    for i in 0..n {
        let a = polygon[i];
        let b = polygon[(i + 1) % n];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = ex.hypot(ey);
        if len == 0.0 {
            continue;
        }
        // outward normal of a counter-clockwise edge: (ey, -ex)
        let outside = ((p[0] - a[0]) * ey - (p[1] - a[1]) * ex) / len;
        worst = worst.max(outside);
    }
    -worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_in_a_sole_is_inside_by_its_margin() {
        let sole = sole_corners([1.0, 0.5], 0.0, [0.14, 0.08]);
        assert!((edge_distance(&sole, [1.0, 0.5]) - 0.04).abs() < 1e-12);
        assert!((edge_distance(&sole, [1.1, 0.5]) + 0.03).abs() < 1e-12);
        let turned = sole_corners([0.0, 0.0], std::f64::consts::FRAC_PI_2, [0.14, 0.08]);
        assert!((edge_distance(&turned, [0.0, 0.06]) - 0.01).abs() < 1e-12);
    }

    #[test]
    fn the_hull_of_two_soles_spans_the_gap() {
        let mut pts = sole_corners([0.0, 0.06], 0.0, [0.14, 0.08]).to_vec();
        pts.extend(sole_corners([0.15, -0.06], 0.0, [0.14, 0.08]));
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 6);
        // counter-clockwise: positive signed area
        let area: f64 = (0..hull.len())
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0;
        assert!(area > 0.0);
        assert!(edge_distance(&hull, [0.075, 0.0]) > 0.0); // between the feet: supported
        assert!(edge_distance(&hull, [0.075, 0.2]) < 0.0);
    }
}
