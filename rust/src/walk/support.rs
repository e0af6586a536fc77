//! The support polygon on flat ground — the convex hull of the soles in contact — and a point's
//! signed distance to its edge: the walk's "ZMP outside the support" criterion, the logged
//! support margin, and (through `gzmp._gzmp`) the polygons of `gzmp.FootstepPlan`. The only
//! polygon code of gzmp.

/// Most vertices of a support polygon: two sole boxes.
pub const MAX_VERTICES: usize = 8;

/// A convex polygon of at most [`MAX_VERTICES`] vertices, counter-clockwise, without
/// allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polygon {
    vertices: [[f64; 2]; MAX_VERTICES],
    len: usize,
}

impl Default for Polygon {
    fn default() -> Self {
        Self {
            vertices: [[f64::NAN; 2]; MAX_VERTICES],
            len: 0,
        }
    }
}

impl Polygon {
    /// The vertices, counter-clockwise [m].
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices[..self.len]
    }

    /// All [`MAX_VERTICES`] slots, NaN past the last vertex (the log's row).
    pub fn padded(&self) -> &[[f64; 2]; MAX_VERTICES] {
        &self.vertices
    }

    /// Signed distance [m] of `p` to the boundary: positive inside, negative outside (the
    /// largest violation of an edge's half-plane); −∞ for fewer than three vertices.
    pub fn edge_distance(&self, p: [f64; 2]) -> f64 {
        edge_distance(self.vertices(), p)
    }

    /// The point of the polygon shrunk by `margin` [m] nearest to `p` [m] (`p` itself when it
    /// lies inside): the saturation of a commanded ZMP. A margin past what the polygon allows
    /// is halved until the shrunk polygon exists; fewer than three vertices return `p`.
    pub fn clamp(&self, p: [f64; 2], margin: f64) -> [f64; 2] {
        let v = self.vertices();
        let n = v.len();
        if n < 3 {
            return p;
        }
        let mut m = margin.max(0.0);
        for _ in 0..30 {
            if let Some(inner) = self.shrunk(m) {
                if edge_distance(inner.vertices(), p) >= 0.0 {
                    return p;
                }
                return nearest_on_boundary(inner.vertices(), p);
            }
            m *= 0.5;
        }
        nearest_on_boundary(v, p)
    }

    /// The polygon with every edge moved inwards by `m` [m]; `None` when that leaves no
    /// polygon (an edge would turn over).
    fn shrunk(&self, m: f64) -> Option<Self> {
        let v = self.vertices();
        let n = v.len();
        if m == 0.0 {
            return Some(*self);
        }
        // Offset line of edge i: points a + t e moved by m along the inward normal.
        let line = |i: usize| {
            let (a, b) = (v[i], v[(i + 1) % n]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let len = e[0].hypot(e[1]);
            let inward = [-e[1] / len, e[0] / len];
            ([a[0] + m * inward[0], a[1] + m * inward[1]], e)
        };
        let mut out = Self::default();
        for i in 0..n {
            let (a0, e0) = line((i + n - 1) % n);
            let (a1, e1) = line(i);
            let det = e0[0] * e1[1] - e0[1] * e1[0];
            if det.abs() < 1e-15 {
                return None;
            }
            let t = ((a1[0] - a0[0]) * e1[1] - (a1[1] - a0[1]) * e1[0]) / det;
            out.vertices[i] = [a0[0] + t * e0[0], a0[1] + t * e0[1]];
        }
        out.len = n;
        for i in 0..n {
            let (a, b) = (out.vertices[i], out.vertices[(i + 1) % n]);
            let e = [v[(i + 1) % n][0] - v[i][0], v[(i + 1) % n][1] - v[i][1]];
            if (b[0] - a[0]) * e[0] + (b[1] - a[1]) * e[1] <= 0.0 {
                return None;
            }
        }
        Some(out)
    }

    /// The convex hull of the boxes of the soles given as (centre [m], yaw [rad]) with size
    /// (length, width) [m].
    pub fn of_soles(soles: &[([f64; 2], f64)], size: [f64; 2]) -> Self {
        let mut points = [[0.0; 2]; MAX_VERTICES];
        let mut n = 0;
        for &(centre, yaw) in soles.iter().take(MAX_VERTICES / 4) {
            for c in sole_corners(centre, yaw, size) {
                points[n] = c;
                n += 1;
            }
        }
        Self::hull(&mut points[..n])
    }

    /// The convex hull of `points` (at most [`MAX_VERTICES`]; reordered in place),
    /// counter-clockwise (Andrew's monotone chain; collinear and repeated points dropped).
    /// Fewer than three distinct points give what is there.
    pub fn hull(points: &mut [[f64; 2]]) -> Self {
        assert!(
            points.len() <= MAX_VERTICES,
            "at most {MAX_VERTICES} points"
        );
        points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let mut distinct = 0;
        for i in 0..points.len() {
            if distinct == 0 || points[i] != points[distinct - 1] {
                points[distinct] = points[i];
                distinct += 1;
            }
        }
        let p = &points[..distinct];
        let mut out = Self::default();
        if p.len() < 3 {
            out.vertices[..p.len()].copy_from_slice(p);
            out.len = p.len();
            return out;
        }
        // Points within round-off of an edge are dropped too (|cross| ≤ 1e-12 extent²): two soles
        // side by side put a corner of each on one line, 1e-17 m off it, and an edge that short
        // and that parallel to its neighbour leaves no polygon to shrink.
        let range = |axis: usize| {
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                    (lo.min(a[axis]), hi.max(a[axis]))
                });
            hi - lo
        };
        let extent = range(0).max(range(1));
        let tol = 1e-12 * extent * extent;
        // Lower then upper chain into a buffer of 2n points.
        let mut hull = [[0.0; 2]; 2 * MAX_VERTICES];
        let mut len = 0;
        for pass in 0..2 {
            let start = len;
            for k in 0..p.len() {
                let q = if pass == 0 { p[k] } else { p[p.len() - 1 - k] };
                while len >= start + 2 && cross(hull[len - 2], hull[len - 1], q) <= tol {
                    len -= 1;
                }
                hull[len] = q;
                len += 1;
            }
            len -= 1; // the last point starts the other chain
        }
        let len = len.min(MAX_VERTICES);
        out.vertices[..len].copy_from_slice(&hull[..len]);
        out.len = len;
        out
    }
}

/// Corners of a sole box of `size` = (length, width) [m] centred at `centre` [m] with heading
/// `yaw` [rad], counter-clockwise.
pub fn sole_corners(centre: [f64; 2], yaw: f64, size: [f64; 2]) -> [[f64; 2]; 4] {
    let (s, c) = yaw.sin_cos();
    let (hl, hw) = (0.5 * size[0], 0.5 * size[1]);
    [[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]]
        .map(|[x, y]| [centre[0] + c * x - s * y, centre[1] + s * x + c * y])
}

/// The point of the boundary of `polygon` nearest to `p`.
fn nearest_on_boundary(polygon: &[[f64; 2]], p: [f64; 2]) -> [f64; 2] {
    let n = polygon.len();
    let mut best = (f64::INFINITY, p);
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let l2 = e[0] * e[0] + e[1] * e[1];
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = [a[0] + t * e[0], a[1] + t * e[1]];
        let d = (p[0] - c[0]).hypot(p[1] - c[1]);
        if d < best.0 {
            best = (d, c);
        }
    }
    best.1
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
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
        let sole = Polygon::of_soles(&[([1.0, 0.5], 0.0)], [0.14, 0.08]);
        assert_eq!(sole.vertices().len(), 4);
        assert!((sole.edge_distance([1.0, 0.5]) - 0.04).abs() < 1e-12);
        assert!((sole.edge_distance([1.1, 0.5]) + 0.03).abs() < 1e-12);
        let turned = Polygon::of_soles(&[([0.0, 0.0], std::f64::consts::FRAC_PI_2)], [0.14, 0.08]);
        assert!((turned.edge_distance([0.0, 0.06]) - 0.01).abs() < 1e-12);
    }

    #[test]
    fn soles_side_by_side_with_round_off_clamp_nothing_inside() {
        // the start of a walk: corners of both soles on x = ±0.07, 1e-17 m apart
        let soles = [([1.39e-17, 0.06], -2.2e-26), ([-1.39e-17, -0.06], -7.1e-26)];
        let both = Polygon::of_soles(&soles, [0.14, 0.08]);
        assert_eq!(both.vertices().len(), 4, "{:?}", both.vertices());
        assert_eq!(both.clamp([0.0, 0.0], 0.005), [0.0, 0.0]);
        let outside = both.clamp([0.2, 0.0], 0.005);
        assert!(
            (outside[0] - 0.065).abs() < 1e-12 && outside[1].abs() < 1e-12,
            "{outside:?}"
        );
    }

    #[test]
    fn the_hull_of_two_soles_spans_the_gap() {
        let hull = Polygon::of_soles(&[([0.0, 0.06], 0.0), ([0.15, -0.06], 0.0)], [0.14, 0.08]);
        let v = hull.vertices();
        assert_eq!(v.len(), 6);
        // counter-clockwise: positive signed area
        let area: f64 = (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0;
        assert!(area > 0.0);
        assert!(hull.edge_distance([0.075, 0.0]) > 0.0); // between the feet: supported
        assert!(hull.edge_distance([0.075, 0.2]) < 0.0);
        assert!(hull.padded()[6][0].is_nan());
    }

    #[test]
    fn a_point_is_clamped_into_the_shrunk_polygon() {
        let sole = Polygon::of_soles(&[([0.0, 0.0], 0.0)], [0.2, 0.1]);
        // Inside by more than the margin: unchanged.
        assert_eq!(sole.clamp([0.02, 0.01], 0.01), [0.02, 0.01]);
        // Ahead of the sole: onto the front edge moved in by the margin.
        let c = sole.clamp([0.3, 0.02], 0.01);
        assert!(
            (c[0] - 0.09).abs() < 1e-12 && (c[1] - 0.02).abs() < 1e-12,
            "{c:?}"
        );
        // Beyond a corner: the shrunk corner.
        let c = sole.clamp([0.3, 0.3], 0.01);
        assert!(
            (c[0] - 0.09).abs() < 1e-12 && (c[1] - 0.04).abs() < 1e-12,
            "{c:?}"
        );
        // Inside, but within the margin of an edge: moved to the shrunk edge.
        let c = sole.clamp([0.0, 0.045], 0.01);
        assert!((c[1] - 0.04).abs() < 1e-12, "{c:?}");
        // A margin wider than the sole is halved until a polygon remains.
        let c = sole.clamp([0.3, 0.0], 0.2);
        assert!(sole.edge_distance(c) > 0.0 && c[0] < 0.1, "{c:?}");
        // Two soles: a point between them stays; a point beside both goes to the hull.
        let hull = Polygon::of_soles(&[([0.0, 0.06], 0.0), ([0.15, -0.06], 0.0)], [0.14, 0.08]);
        assert_eq!(hull.clamp([0.075, 0.0], 0.005), [0.075, 0.0]);
        let c = hull.clamp([0.075, 0.3], 0.005);
        assert!((hull.edge_distance(c) - 0.005).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn degenerate_inputs_give_what_is_there() {
        let mut two = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]];
        assert_eq!(Polygon::hull(&mut two).vertices().len(), 2);
        let mut line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        let h = Polygon::hull(&mut line);
        assert_eq!(h.vertices().len(), 2, "{:?}", h.vertices());
        assert_eq!(h.edge_distance([1.0, 0.0]), f64::NEG_INFINITY);
    }
}
