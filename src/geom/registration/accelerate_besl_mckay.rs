//! Besl–McKay's accelerated ICP (Besl & McKay 1992, section IV.C): when the
//! registration state has moved in a nearly constant direction for three
//! iterations, jump ahead along that direction to where a line or a
//! parabola through the last three errors predicts the minimum.
//!
//! Point-to-point pairing converges linearly, and slowly along motions the
//! surface hardly resists (a plate sliding or turning in its own plane):
//! measured before this, a pump-cover view started 5° / 3 mm from itself was
//! still 4.4° off after 70 iterations. Those are exactly the motions whose
//! steps keep one direction, which is what this detects.
//!
//! The state is the unit quaternion of the rotation and the image of a
//! fixed reference point (the scene centroid) divided by a length (the
//! model size), so the direction test and the jump do not depend on where
//! the frame's origin is, and rotations and translations compare.
//! Knows nothing of pairing: poses and errors in, maybe a pose out.

use super::rigid::{rotation_from_quaternion, Rigid};
use crate::geom::vec3::*;

/// Directions closer than this count as the same (Besl–McKay's δθ).
const SAME_DIRECTION_DEG: f64 = 10.0;
/// Longest jump, in multiples of the last step (Besl–McKay's v_max).
const MAX_JUMP: f64 = 25.0;

type State = [f64; 7];

/// Extrapolates along a run of same-direction steps. Feed every iterate
/// with [`push`](Self::push). A jump needs two step-to-step angles, so
/// four iterates; after a jump the history restarts.
#[derive(Debug, Clone)]
pub struct Accelerator {
    reference: V3,
    length: f64,
    /// (state, mean squared error) of the last iterates, oldest first.
    history: Vec<(State, f64)>,
    /// Angle between the last two steps, degrees.
    last_angle: f64,
}

impl Accelerator {
    /// `reference`: a point moved by the poses (the scene centroid);
    /// `length`: the scale at which a rotation and a translation compare.
    pub fn new(reference: V3, length: f64) -> Self {
        Accelerator { reference, length: length.max(1e-300), history: Vec::with_capacity(3), last_angle: 180.0 }
    }

    /// Records `pose` with its mean squared error `e`, and returns the
    /// extrapolated pose when the last three steps point the same way
    /// (both angles θ_k, θ_k−1 below δθ) and a line or a parabola through
    /// the last three errors puts the minimum ahead.
    pub fn push(&mut self, pose: &Rigid, e: f64) -> Option<Rigid> {
        let mut q = self.state(pose);
        if let Some((prev, _)) = self.history.last() {
            // q and −q are one rotation: stay on the previous one's side.
            if (0..4).map(|i| q[i] * prev[i]).sum::<f64>() < 0.0 {
                q[..4].iter_mut().for_each(|v| *v = -*v);
            }
        }
        if !e.is_finite() || q.iter().any(|v| !v.is_finite()) {
            self.history.clear();
            return None;
        }
        if self.history.len() == 3 {
            self.history.remove(0);
        }
        self.history.push((q, e));
        if self.history.len() < 3 {
            return None;
        }
        let [(q2, d2), (q1, d1), (q0, d0)] = [self.history[0], self.history[1], self.history[2]];
        let (dq0, dq1) = (diff(&q0, &q1), diff(&q1, &q2));
        let (n0, n1) = (len(&dq0), len(&dq1));
        if n0 <= 1e-15 || n1 <= 1e-15 {
            return None;
        }
        let angle = (dot7(&dq0, &dq1) / (n0 * n1)).clamp(-1.0, 1.0).acos().to_degrees();
        let both = angle < SAME_DIRECTION_DEG && self.last_angle < SAME_DIRECTION_DEG;
        self.last_angle = angle;
        if !both {
            return None;
        }
        let v = jump_length([-(n0 + n1), -n0, 0.0], [d2, d1, d0], MAX_JUMP * n0)?;
        let mut next = [0.0; 7];
        for i in 0..7 {
            next[i] = q0[i] + v * dq0[i] / n0;
        }
        self.history.clear();
        self.last_angle = 180.0;
        Some(self.pose(&next))
    }

    fn state(&self, pose: &Rigid) -> State {
        let [w, x, y, z] = quaternion(&pose.r);
        let c = scale(pose.apply(self.reference), 1.0 / self.length);
        [w, x, y, z, c[0], c[1], c[2]]
    }

    fn pose(&self, q: &State) -> Rigid {
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt().max(1e-300);
        let mut out = Rigid { r: rotation_from_quaternion([q[0] / n, q[1] / n, q[2] / n, q[3] / n]), t: [0.0; 3] };
        let c = scale([q[4], q[5], q[6]], self.length);
        out.t = sub(c, out.rotate(self.reference));
        out
    }
}

/// How far to go past the last iterate (at v = 0) given errors `d` at arc
/// lengths `v` (increasing, the last 0): the minimum of the parabola through
/// the three, or else the zero of the least-squares line, whichever is
/// valid and nearer, at most `v_max`; None when neither puts it ahead.
fn jump_length(v: [f64; 3], d: [f64; 3], v_max: f64) -> Option<f64> {
    if !(d[2] < d[1] && d[1] < d[0]) {
        return None; // not descending: nothing to extrapolate
    }
    // Line by least squares: d = a + b v; zero at −a/b.
    let mv = (v[0] + v[1] + v[2]) / 3.0;
    let md = (d[0] + d[1] + d[2]) / 3.0;
    let b = (0..3).map(|i| (v[i] - mv) * (d[i] - md)).sum::<f64>() / (0..3).map(|i| (v[i] - mv).powi(2)).sum::<f64>();
    let a = md - b * mv;
    let linear = (b < 0.0).then(|| -a / b).filter(|x| *x > 0.0);
    // Parabola through the three points (Newton's divided differences).
    let f01 = (d[1] - d[0]) / (v[1] - v[0]);
    let f12 = (d[2] - d[1]) / (v[2] - v[1]);
    let c2 = (f12 - f01) / (v[2] - v[0]);
    let parabolic = (c2 > 0.0)
        .then(|| {
            // d'(x) = f01 + c2 (2x − v0 − v1) = 0
            0.5 * (v[0] + v[1]) - f01 / (2.0 * c2)
        })
        .filter(|x| *x > 0.0);
    let pick = match (parabolic, linear) {
        (Some(p), Some(l)) => p.min(l),
        (Some(p), None) => p,
        (None, Some(l)) => l,
        (None, None) => return None,
    };
    Some(pick.min(v_max))
}

/// Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix (Shepperd: the
/// largest diagonal term chooses the stable formula).
pub fn quaternion(r: &[[f64; 3]; 3]) -> [f64; 4] {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let q = if tr > r[0][0].max(r[1][1]).max(r[2][2]) {
        let s = 2.0 * (1.0 + tr).max(0.0).sqrt();
        [0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s]
    } else if r[0][0] >= r[1][1] && r[0][0] >= r[2][2] {
        let s = 2.0 * (1.0 + r[0][0] - r[1][1] - r[2][2]).max(1e-300).sqrt();
        [(r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s]
    } else if r[1][1] >= r[2][2] {
        let s = 2.0 * (1.0 + r[1][1] - r[0][0] - r[2][2]).max(1e-300).sqrt();
        [(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s]
    } else {
        let s = 2.0 * (1.0 + r[2][2] - r[0][0] - r[1][1]).max(1e-300).sqrt();
        [(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s]
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    q.map(|v| sign * v / n)
}

fn diff(a: &State, b: &State) -> State {
    std::array::from_fn(|i| a[i] - b[i])
}

fn dot7(a: &State, b: &State) -> f64 {
    (0..7).map(|i| a[i] * b[i]).sum()
}

fn len(a: &State) -> f64 {
    dot7(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Rigid, b: &Rigid, tol: f64) -> bool {
        (0..3).all(|i| (0..3).all(|j| (a.r[i][j] - b.r[i][j]).abs() < tol) && (a.t[i] - b.t[i]).abs() < tol)
    }

    #[test]
    fn quaternion_round_trips_through_every_branch() {
        let acc = Accelerator::new([1.0, -2.0, 0.5], 3.0);
        for (axis, deg) in [([0.0, 0.0, 1.0], 0.0), ([1.0, 2.0, 3.0], 40.0), ([1.0, 0.0, 0.0], 179.0), ([0.0, 1.0, 0.1], 170.0), ([0.1, 0.2, 1.0], 175.0)] {
            let mut r = Rigid::rotation(axis, f64::to_radians(deg));
            r.t = [0.3, -4.0, 2.0];
            let back = acc.pose(&acc.state(&r));
            assert!(close(&r, &back, 1e-12), "{axis:?} {deg}°: {back:?}");
        }
    }

    #[test]
    fn jump_length_finds_the_vertex_of_a_parabola() {
        // d = (v − 2)² + 10 sampled at −2, −1, 0: vertex 2 ahead, the
        // line's zero at 2.28 (a floor of 1 would put it at 0.78, nearer).
        let d = |v: f64| (v - 2.0).powi(2) + 10.0;
        let v = jump_length([-2.0, -1.0, 0.0], [d(-2.0), d(-1.0), d(0.0)], 100.0).unwrap();
        assert!((v - 2.0).abs() < 1e-12, "{v}");
        // Capped at v_max.
        assert_eq!(jump_length([-2.0, -1.0, 0.0], [d(-2.0), d(-1.0), d(0.0)], 0.5), Some(0.5));
        // Rising errors: no jump.
        assert_eq!(jump_length([-2.0, -1.0, 0.0], [1.0, 2.0, 3.0], 10.0), None);
    }

    /// A rotation creeping about a fixed axis with an error quadratic in the
    /// remaining angle over a floor: one jump lands on the minimum. (With no
    /// floor the line's zero comes first: 6° here, Besl–McKay's cautious
    /// choice.)
    #[test]
    fn accelerator_jumps_to_the_end_of_a_steady_rotation() {
        let c = [5.0, 1.0, -2.0];
        let target = 10f64.to_radians();
        let about_c = |a: f64| {
            let mut r = Rigid::rotation([0.2, 0.3, 1.0], a);
            r.t = sub(c, r.rotate(c));
            r
        };
        let mut acc = Accelerator::new(c, 10.0);
        let mut out = None;
        for k in 0..4 {
            let a = k as f64 * 1f64.to_radians();
            assert!(out.is_none());
            out = acc.push(&about_c(a), (target - a).powi(2) + target.powi(2));
        }
        let got = out.expect("three steps in one direction");
        let want = about_c(target);
        // Quaternion arcs are not straight lines: exact to second order.
        assert!(close(&got, &want, 1e-3), "{got:?} vs {want:?}");
        assert!((got.angle_deg() - 10.0).abs() < 0.05, "{}", got.angle_deg());
    }

    #[test]
    fn accelerator_holds_still_when_the_direction_turns() {
        let mut acc = Accelerator::new([0.0; 3], 1.0);
        let mut p = Rigid::IDENTITY;
        let mut out = None;
        for (k, t) in [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.0], [0.0, 0.1, 0.0]].iter().enumerate() {
            p.t = *t;
            out = out.or(acc.push(&p, 1.0 / (k + 1) as f64));
        }
        assert!(out.is_none());
    }
}
