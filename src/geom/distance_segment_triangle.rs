//! Exact distance between a segment and a triangle in 3D, and the
//! Möller–Trumbore ray–triangle intersection: the two primitives the
//! collision and visibility checks of planning rest on.

use super::vec3::{add, cross, dot, norm, scale, sub, V3};

/// Closest point of triangle `t` to point `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5: Voronoi regions of vertices, edges, face).
pub fn closest_point_triangle(p: V3, t: &[V3; 3]) -> V3 {
    let [a, b, c] = *t;
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add(a, scale(ab, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add(a, scale(ac, d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add(b, scale(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    add(a, add(scale(ab, vb * denom), scale(ac, vc * denom)))
}

/// Distance between segments `p0p1` and `q0q1` (Ericson 5.1.9, clamped).
pub fn distance_segment_segment(p0: V3, p1: V3, q0: V3, q1: V3) -> f64 {
    let d1 = sub(p1, p0);
    let d2 = sub(q1, q0);
    let r = sub(p0, q0);
    let a = dot(d1, d1);
    let e = dot(d2, d2);
    let f = dot(d2, r);
    let (s, t);
    if a <= 1e-300 && e <= 1e-300 {
        return norm(r);
    }
    if a <= 1e-300 {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = dot(d1, r);
        if e <= 1e-300 {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = dot(d1, d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    norm(sub(add(p0, scale(d1, s)), add(q0, scale(d2, t))))
}

/// Ray parameter `t ≥ 0` where `origin + t·dir` meets triangle `tri`
/// (either side), if it does (Möller–Trumbore).
pub fn ray_triangle(origin: V3, dir: V3, tri: &[V3; 3]) -> Option<f64> {
    let e1 = sub(tri[1], tri[0]);
    let e2 = sub(tri[2], tri[0]);
    let p = cross(dir, e2);
    let det = dot(e1, p);
    let scale_ref = dot(e1, e1).max(dot(e2, e2)) * norm(dir);
    if det.abs() <= 1e-14 * scale_ref {
        return None;
    }
    let inv = 1.0 / det;
    let s = sub(origin, tri[0]);
    let u = dot(s, p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = cross(s, e1);
    let v = dot(dir, q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = dot(e2, q) * inv;
    (t >= 0.0).then_some(t)
}

/// Distance between segment `p0p1` and triangle `tri`: zero when the
/// segment pierces it, else the least of the endpoint–face and the
/// segment–edge distances (the closest pair lies on one of those features).
pub fn distance_segment_triangle(p0: V3, p1: V3, tri: &[V3; 3]) -> f64 {
    let d = sub(p1, p0);
    if let Some(t) = ray_triangle(p0, d, tri) {
        if t <= 1.0 {
            return 0.0;
        }
    }
    let mut best = norm(sub(p0, closest_point_triangle(p0, tri))).min(norm(sub(p1, closest_point_triangle(p1, tri))));
    for k in 0..3 {
        best = best.min(distance_segment_segment(p0, p1, tri[k], tri[(k + 1) % 3]));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [V3; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn distance_segment_triangle_on_an_analytic_triangle() {
        // (segment, expected distance)
        let cases: &[([V3; 2], f64)] = &[
            ([[0.2, 0.2, 1.0], [0.2, 0.2, 2.0]], 1.0),   // above the face
            ([[0.2, 0.2, -1.0], [0.2, 0.2, 1.0]], 0.0),  // pierces it
            ([[2.0, 0.0, 0.5], [2.0, 0.0, -0.5]], 1.0),  // beside vertex (1,0,0)
            ([[-1.0, -1.0, 3.0], [3.0, 3.0, 3.0]], 3.0), // parallel above, crossing over
            ([[0.5, -2.0, 0.0], [0.5, -1.0, 0.0]], 1.0), // in-plane, below edge y = 0
        ];
        for (s, want) in cases {
            let got = distance_segment_triangle(s[0], s[1], &T);
            assert!((got - want).abs() < 1e-12, "{s:?}: {got} != {want}");
        }
    }

    #[test]
    fn ray_triangle_hits_inside_and_misses_outside() {
        assert_eq!(ray_triangle([0.25, 0.25, 2.0], [0.0, 0.0, -1.0], &T), Some(2.0));
        assert_eq!(ray_triangle([0.75, 0.75, 2.0], [0.0, 0.0, -1.0], &T), None);
        assert_eq!(ray_triangle([0.25, 0.25, 2.0], [0.0, 0.0, 1.0], &T), None);
    }
}
