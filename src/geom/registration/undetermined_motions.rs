//! The motions a point-to-plane fit leaves free, named as a metrologist
//! would: a rotation about a located axis (a turned part's axis, a sphere's
//! centre), a screw with its pitch (a thread), a translation along a
//! direction (a cylinder's axis, a plane's slide).
//!
//! Input is the basis of the flat directions of the 6×6 point-to-plane
//! normal matrix, each a unit vector (ω·L, t) of the linearised motion
//! `x ↦ x + ω × (x − c) + t` about the paired points' centroid `c`, with
//! rotations scaled by the length `L` (`rigid::fit_point_to_plane`). Knows
//! nothing of pairing, trees or files.
//!
//! Why the decomposition: eigenvectors of equal (zero) eigenvalues are any
//! basis of their space, so a cylinder's two flat eigenvectors mix its turn
//! and its slide, and neither alone names the axis. The space itself is
//! well defined: its translations are the combinations with no rotation
//! part, and each rotation part, once the free translations are taken out
//! of it, fixes a line (`through`) and a pitch.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::geom::vec3::*;

/// One undetermined motion, in the model frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "motion", rename_all = "snake_case")]
pub enum Undetermined {
    /// A turn about the line along the unit `axis` through `through` (the
    /// line's point nearest the paired points' centroid), advancing `pitch`
    /// input units along the axis per radian: 0 for a pure turn, nonzero for
    /// a screw (a thread maps onto itself turned and advanced).
    Rotation { axis: V3, through: V3, pitch: f64 },
    /// A slide along the unit `direction`.
    Translation { direction: V3 },
}

/// A flat direction whose rotation part (its share of the unit vector
/// (ω·L, t)) is below this is a translation. An axis at distance D from the
/// centroid gives a share L / √(L² + D²), so this takes axes up to about
/// ten lengths away as rotations.
const ROTATION_SHARE: f64 = 0.1;

/// A direction whose residual gradient has a mean square below this many
/// times the variance its normals' noise alone gives is not determined by
/// the data: for noise alone the ratio is 1. Measured (`METROGRAPH_TIMING=2`,
/// the `[flat]` lines): 0.9–1.0 for the slides of a plane and of a
/// half-cylinder with 0.01 mm noise on both sides, 15–394 for the least
/// determined motions of the pump-cover view pairs (their in-plane position
/// rests on a few hundred wall points).
pub const NOISE_RATIO: f64 = 4.0;

/// Directions with an eigenvalue above this share of the largest are not
/// tested against the noise.
const NOISE_SCREEN: f64 = 1e-2;

/// The noise is read from pairs `COMPARED_OFFSET` apart in stored (Morton)
/// order whose points lie between these many model spacings apart: far
/// enough that their normals' neighbourhoods (16 points, about 2.3
/// spacings across) share no point, so that their errors are independent,
/// and near enough that the geometry's part of the gradient changes little.
/// (Consecutive pairs share most of their neighbourhoods: on the noisy plane
/// and half-cylinder they read the noise 1.6–3.9 times low.)
const COMPARED_OFFSET: usize = 32;
const COMPARED_SPACINGS: (f64, f64) = (4.0, 12.0);

/// At least this many pairs, and this share of them, must be compared for
/// the noise to be read (probe points, far apart, say nothing of it).
const MIN_COMPARED: usize = 100;
const COMPARED_SHARE: f64 = 0.05;

/// Of the eigenvectors of the point-to-plane normal matrix (`directions`,
/// unit (ω·L, t) with their eigenvalues over the largest, as
/// `icp::normal_matrix_directions` gives them), those above `flat_share`
/// that the pairs determine no better than their normals' noise, each with
/// its ratio (see [`NOISE_RATIO`]). `points` are the moved scene points (#P, model frame,
/// in stored order so that consecutive ones are mostly neighbours),
/// `normals` the model normals they pair with (#P), `centre` and `length`
/// those the matrix was built with, `spacing` the model's point spacing.
///
/// Why: on noisy data a free motion's eigenvalue is not zero. A plane's
/// slide moves its points along their surface, but the k-NN normals tilt by
/// the noise, so each pair sees the slide at ε · |slide| (measured:
/// relative eigenvalues 7.6e-5 for a noisy plane's slides and 1.9e-4 for a
/// noisy half-cylinder's, against 1.2e-4 to 4.5e-4 for the pump-cover
/// views' determined in-plane position). What separates them is where the
/// information comes from: noise differs from neighbour to neighbour,
/// geometry does not. So the noise's variance along a direction is read
/// from the differences of its residual gradient between nearby pairs with
/// independent normals (robustly: their median), and compared with the
/// gradient's mean square.
pub fn noise_level_directions(directions: &[([f64; 6], f64)], points: &[V3], normals: &[V3], centre: V3, length: f64, spacing: f64, flat_share: f64) -> Vec<([f64; 6], f64)> {
    let screened: Vec<([f64; 6], f64)> = directions.iter().copied().filter(|&(_, rel)| rel >= flat_share && rel <= NOISE_SCREEN).collect();
    if screened.is_empty() {
        return Vec::new();
    }
    let n = points.len().min(normals.len());
    let (near2, far2) = ((COMPARED_SPACINGS.0 * spacing).powi(2), (COMPARED_SPACINGS.1 * spacing).powi(2));
    let compared: Vec<usize> = (COMPARED_OFFSET..n)
        .filter(|&i| {
            let d = sub(points[i], points[i - COMPARED_OFFSET]);
            // (The same model point twice would compare a normal with itself.)
            (near2..=far2).contains(&dot(d, d)) && normals[i] != normals[i - COMPARED_OFFSET]
        })
        .collect();
    if crate::util::timing_level() >= 2 {
        eprintln!("[flat] {} of {n} pairs compared for the normals' noise", compared.len());
    }
    if compared.len() < MIN_COMPARED.max((COMPARED_SHARE * n as f64) as usize) {
        return Vec::new();
    }
    let inv_l = 1.0 / length;
    let mut out = Vec::new();
    for (v, rel) in screened {
        let g: Vec<f64> = points[..n]
            .iter()
            .zip(normals)
            .map(|(q, nn)| {
                let c = cross(sub(*q, centre), *nn);
                (c[0] * v[0] + c[1] * v[1] + c[2] * v[2]) * inv_l + nn[0] * v[3] + nn[1] * v[4] + nn[2] * v[5]
            })
            .collect();
        let mean_square = g.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let mut diff: Vec<f64> = compared.iter().map(|&i| (g[i] - g[i - COMPARED_OFFSET]).abs()).collect();
        let mid = diff.len() / 2;
        // A Gaussian's σ from the median absolute difference of two draws.
        let sigma = 1.4826 * *diff.select_nth_unstable_by(mid, f64::total_cmp).1 / std::f64::consts::SQRT_2;
        if !(sigma > 0.0) {
            continue;
        }
        let ratio = mean_square / (sigma * sigma);
        if crate::util::timing_level() >= 2 {
            eprintln!("[flat] eigenvalue {:.3e} of the largest, (ω·L, t) [{:.3}, {:.3}, {:.3} | {:.3}, {:.3}, {:.3}]: {ratio:.1} × its noise", rel, v[0], v[1], v[2], v[3], v[4], v[5]);
        }
        if ratio < NOISE_RATIO {
            out.push((v, ratio));
        }
    }
    out
}

/// The undetermined motions spanned by `flat` (unit vectors (ω·L, t) about
/// `centre`, model frame, `length` L > 0): first the rotations, then the
/// translations, as many in all as `flat` has vectors. Axes and directions
/// are signed so that their largest component is positive.
pub fn undetermined_motions(flat: &[[f64; 6]], centre: V3, length: f64) -> Vec<Undetermined> {
    let k = flat.len();
    if k == 0 {
        return Vec::new();
    }
    // Gram matrix of the rotation parts: its eigenvectors are the
    // combinations of `flat` with the most and the least rotation.
    let g = DMatrix::from_fn(k, k, |i, j| (0..3).map(|r| flat[i][r] * flat[j][r]).sum::<f64>());
    let eig = SymmetricEigen::new(g);
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let combine = |col: usize| -> [f64; 6] {
        let mut v = [0.0; 6];
        for (i, f) in flat.iter().enumerate() {
            for (r, x) in v.iter_mut().enumerate() {
                *x += eig.eigenvectors[(i, col)] * f[r];
            }
        }
        v
    };
    let (rot, slide): (Vec<usize>, Vec<usize>) = order.iter().partition(|&&c| eig.eigenvalues[c].max(0.0).sqrt() >= ROTATION_SHARE);
    // The free translations, orthonormalised (Gram–Schmidt; they are nearly
    // orthonormal already, their rotation parts being near zero).
    let mut directions: Vec<V3> = Vec::new();
    for &c in &slide {
        let v = combine(c);
        let mut d = [v[3], v[4], v[5]];
        for e in &directions {
            d = sub(d, scale(*e, dot(d, *e)));
        }
        if norm(d) > 1e-6 {
            directions.push(normalize(d));
        }
    }
    let free = |t: V3| directions.iter().fold(t, |t, e| sub(t, scale(*e, dot(t, *e))));
    let mut out: Vec<Undetermined> = Vec::new();
    for &c in &rot {
        let v = combine(c);
        let omega = scale([v[0], v[1], v[2]], 1.0 / length);
        let w2 = dot(omega, omega);
        // The velocity field is ω × (x − centre) + t. Without the free
        // slides, t = ω × (centre − p) + h ω for the axis through p (p −
        // centre ⟂ ω) and the pitch h.
        let t = free([v[3], v[4], v[5]]);
        let pitch = dot(omega, t) / w2;
        let through = add(centre, scale(cross(omega, t), 1.0 / w2));
        let axis = signed(normalize(omega));
        out.push(Undetermined::Rotation { axis, through, pitch });
    }
    out.extend(directions.into_iter().map(|d| Undetermined::Translation { direction: signed(d) }));
    out
}

/// The free motions of a set lying on a plane: the spin about the unit
/// `normal` through `through`, and the slides along the unit in-plane
/// directions `in1`, `in2` (model frame), signed as everywhere here.
pub fn in_plane_motions(normal: V3, in1: V3, in2: V3, through: V3) -> Vec<Undetermined> {
    vec![Undetermined::Rotation { axis: signed(normalize(normal)), through, pitch: 0.0 }, Undetermined::Translation { direction: signed(normalize(in1)) }, Undetermined::Translation { direction: signed(normalize(in2)) }]
}

/// `v` or `−v`, whichever has its largest component positive: one sign
/// for a line's direction, so that runs and tests read the same axis.
pub(crate) fn signed(v: V3) -> V3 {
    let big = (0..3).max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs())).unwrap_or(0);
    if v[big] < 0.0 {
        scale(v, -1.0)
    } else {
        v
    }
}

/// Decimals for positions and lengths in the notes: four significant
/// figures of the part's size `length`, at least (0 to 12).
pub(crate) fn digits_for(length: f64) -> usize {
    (4 - length.max(1e-300).log10().floor() as i32).clamp(0, 12) as usize
}

/// A unit direction as the notes print it: "[x, y, z]", four decimals,
/// no "-0.0000".
pub(crate) fn direction_text(a: V3) -> String {
    format!("[{}, {}, {}]", fixed(a[0], 4), fixed(a[1], 4), fixed(a[2], 4))
}

/// `x` with `digits` decimals, and no sign on a figure that rounds to 0
/// ("-0.0000" reads as a direction's component).
pub(crate) fn fixed(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

/// The point nearest (least squares) to every rotation's axis, when they
/// all pass within `tol` of it: a sphere's centre, where any axis through
/// it is free.
fn common_point(rotations: &[(V3, V3)], tol: f64) -> Option<V3> {
    // Minimise Σ |(p − q) − ((p − q)·a) a|² over p, for the lines (q, a):
    // Σ (I − a aᵀ) p = Σ (I − a aᵀ) q.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (q, a) in rotations {
        let a = nalgebra::Vector3::from(*a);
        let proj = nalgebra::Matrix3::identity() - a * a.transpose();
        m += proj;
        b += proj * nalgebra::Vector3::from(*q);
    }
    let p = m.try_inverse()? * b;
    let p = [p[0], p[1], p[2]];
    let off = |(q, a): &(V3, V3)| {
        let d = sub(*q, p);
        norm(sub(d, scale(*a, dot(d, *a))))
    };
    rotations.iter().all(|r| off(r) <= tol).then_some(p)
}

/// What `motions` leave undetermined, in words (model frame); None when
/// nothing is. `length` is the part's size. A screw advancing less than
/// 1e-3 of it per turn is called a turn, and axes passing within 1e-2 of it
/// of one point are called concurrent: on a fit with residuals the flat
/// directions mix a little with the next-flattest ones (measured: a
/// half-cylinder of 46 mm with 0.01 mm noise reads a pitch of 3.5e-3 mm per
/// turn, and a sphere cap's axes pass 0.04 mm from its centre).
pub fn undetermined_note(motions: &[Undetermined], length: f64) -> Option<String> {
    if motions.is_empty() {
        return None;
    }
    let tol = 1e-3 * length;
    let v = direction_text;
    let digits = digits_for(length);
    let p = |a: V3| format!("({}, {}, {})", fixed(a[0], digits), fixed(a[1], digits), fixed(a[2], digits));
    let mut parts: Vec<String> = Vec::new();
    let rotations: Vec<(V3, V3, f64)> = motions
        .iter()
        .filter_map(|m| match *m {
            Undetermined::Rotation { axis, through, pitch } => Some((through, axis, pitch)),
            _ => None,
        })
        .collect();
    let directions: Vec<V3> = motions
        .iter()
        .filter_map(|m| match *m {
            Undetermined::Translation { direction } => Some(direction),
            _ => None,
        })
        .collect();
    let pure = rotations.iter().all(|r| r.2.abs() * std::f64::consts::TAU <= tol);
    let lines: Vec<(V3, V3)> = rotations.iter().map(|r| (r.0, r.1)).collect();
    match (rotations.len(), pure.then(|| common_point(&lines, 1e-2 * length)).flatten()) {
        (0, _) => {}
        (3, Some(c)) => parts.push(format!("rotation about any axis through {}", p(c))),
        (2, Some(c)) => parts.push(format!("rotation about any axis through {} normal to {}", p(c), v(signed(normalize(cross(lines[0].1, lines[1].1)))))),
        _ => {
            for &(through, axis, pitch) in &rotations {
                let mut s = format!("rotation about the axis {} through {}", v(axis), p(through));
                if pitch.abs() * std::f64::consts::TAU > tol {
                    s += &format!(", a screw advancing {:.4e} along it per turn", pitch * std::f64::consts::TAU);
                }
                parts.push(s);
            }
        }
    }
    match directions.len() {
        0 => {}
        1 => parts.push(format!("translation along {}", v(directions[0]))),
        2 => parts.push(format!("translation in the plane normal to {}", v(signed(normalize(cross(directions[0], directions[1])))))),
        _ => parts.push("translation in any direction".to_string()),
    }
    Some(match motions.len() {
        1 => format!("{} (model frame) is not determined by the data", parts[0]),
        n => format!("{n} motions are not determined by the data (model frame): {}", parts.join("; ")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::registration::icp::{flat_directions, normal_matrix_directions};
    use crate::geom::registration::rigid::fit_point_to_plane;

    /// The undetermined motions of points with their exact normals, paired
    /// with themselves (as at a converged fit).
    fn motions_of(points: &[V3], normals: &[V3]) -> (Vec<Undetermined>, Option<String>) {
        let c = crate::geom::fit::centroid(points);
        let (lo, hi) = crate::geom::vec3::bounding_box(points);
        let length = norm(sub(hi, lo));
        let (_, m) = fit_point_to_plane(points, points, normals, length).unwrap();
        let u = undetermined_motions(&flat_directions(&normal_matrix_directions(&m)), c, length);
        let note = undetermined_note(&u, length);
        (u, note)
    }

    fn grid(n: usize, f: impl Fn(f64, f64) -> (V3, V3)) -> (Vec<V3>, Vec<V3>) {
        (0..n * n).map(|i| f((i % n) as f64 / (n - 1) as f64, (i / n) as f64 / (n - 1) as f64)).unzip()
    }

    fn close(a: V3, b: V3, tol: f64) -> bool {
        norm(sub(a, b)) <= tol
    }

    #[test]
    fn undetermined_motions_of_a_cylinder_are_its_turn_and_slide() {
        // Half a cylinder of radius 10 about the line through (3, −2, ·)
        // along z, 40 long.
        let (p, n) = grid(60, |u, v| {
            let th = std::f64::consts::PI * u;
            ([3.0 + 10.0 * th.cos(), -2.0 + 10.0 * th.sin(), 40.0 * v], [th.cos(), th.sin(), 0.0])
        });
        let (u, note) = motions_of(&p, &n);
        assert_eq!(u.len(), 2, "{u:?}");
        let Undetermined::Rotation { axis, through, pitch } = u[0] else { panic!("{u:?}") };
        assert!(close(axis, [0.0, 0.0, 1.0], 1e-9), "{axis:?}");
        assert!(close([through[0], through[1], 0.0], [3.0, -2.0, 0.0], 1e-6), "{through:?}");
        assert!(pitch.abs() < 1e-9, "{pitch}");
        let Undetermined::Translation { direction } = u[1] else { panic!("{u:?}") };
        assert!(close(direction, [0.0, 0.0, 1.0], 1e-9), "{direction:?}");
        let note = note.unwrap();
        assert!(note.starts_with("2 motions are not determined by the data (model frame): rotation about the axis [0.0000, 0.0000, 1.0000] through (3.000, -2.000, "), "{note}");
        assert!(note.ends_with("; translation along [0.0000, 0.0000, 1.0000]"), "{note}");
    }

    #[test]
    fn undetermined_motions_of_a_sphere_cap_turn_about_its_centre() {
        let c = [5.0, 1.0, -7.0];
        let (p, n) = grid(50, |u, v| {
            let (th, ph) = (std::f64::consts::TAU * u, 0.9 * v);
            let d = [ph.sin() * th.cos(), ph.sin() * th.sin(), ph.cos()];
            (add(c, scale(d, 20.0)), d)
        });
        let (u, note) = motions_of(&p, &n);
        assert_eq!(u.len(), 3, "{u:?}");
        assert!(u.iter().all(|m| matches!(m, Undetermined::Rotation { .. })), "{u:?}");
        let note = note.unwrap();
        assert_eq!(note, "3 motions are not determined by the data (model frame): rotation about any axis through (5.000, 1.000, -7.000)");
    }

    #[test]
    fn undetermined_motions_of_a_plane_are_its_spin_and_slides() {
        let (p, n) = grid(40, |u, v| ([30.0 * u, 20.0 * v, 4.0], [0.0, 0.0, 1.0]));
        let (u, note) = motions_of(&p, &n);
        assert_eq!(u.len(), 3, "{u:?}");
        let Undetermined::Rotation { axis, pitch, .. } = u[0] else { panic!("{u:?}") };
        assert!(close(axis, [0.0, 0.0, 1.0], 1e-9) && pitch.abs() < 1e-9, "{u:?}");
        assert!(u[1..].iter().all(|m| matches!(m, Undetermined::Translation { direction } if direction[2].abs() < 1e-9)), "{u:?}");
        let note = note.unwrap();
        assert!(note.ends_with("; translation in the plane normal to [0.0000, 0.0000, 1.0000]"), "{note}");
    }

    /// A helicoid (a thread's flank) maps onto itself turned by θ about its
    /// axis and advanced c·θ along it: one screw, with pitch c per radian.
    #[test]
    fn undetermined_motions_of_a_helicoid_are_a_screw_with_its_pitch() {
        let pitch = 1.5;
        let (p, n) = grid(60, |u, v| {
            let (r, th) = (2.0 + 8.0 * u, 3.0 * v);
            // x = r cos θ, y = r sin θ, z = c θ; normal ∝ ∂r × ∂θ.
            let dr = [th.cos(), th.sin(), 0.0];
            let dth = [-r * th.sin(), r * th.cos(), pitch];
            ([r * th.cos() + 1.0, r * th.sin(), pitch * th], normalize(cross(dr, dth)))
        });
        let (u, note) = motions_of(&p, &n);
        assert_eq!(u.len(), 1, "{u:?}");
        let Undetermined::Rotation { axis, through, pitch: h } = u[0] else { panic!("{u:?}") };
        assert!(close(axis, [0.0, 0.0, 1.0], 1e-9), "{axis:?}");
        assert!(close([through[0], through[1], 0.0], [1.0, 0.0, 0.0], 1e-6), "{through:?}");
        // Signed with the axis: turning about +z advances +z here.
        assert!((h - pitch).abs() < 1e-6, "{h}");
        let note = note.unwrap();
        assert!(note.contains("a screw advancing 9.4248e0 along it per turn"), "{note}");
    }

    fn noisy(points: &[V3], sigma: f64, seed: u64) -> Vec<V3> {
        let mut rng = crate::geom::mesh::generate::SplitMix(seed);
        // Sums of uniforms: near enough to Gaussian for a noise level.
        let mut g = || (0..12).map(|_| 0.5 * rng.symmetric()).sum::<f64>() / 2.0f64.sqrt() * sigma;
        points.iter().map(|p| [p[0] + g(), p[1] + g(), p[2] + g()]).collect()
    }

    /// A noisy plane's slides and a noisy half-cylinder's slide along its
    /// axis have eigenvalues above `FLAT_SHARE` (their normals' noise sees
    /// them), and the noise test finds them; the same shapes' determined
    /// motions stay determined.
    #[test]
    fn noise_level_directions_of_a_noisy_plane_and_cylinder_are_their_slides() {
        use crate::geom::point_cloud::PointCloud;
        use crate::geom::registration::Prepared;
        let check = |clean: Vec<V3>, expect: &[V3]| {
            let prepared = Prepared::new(&PointCloud::new(noisy(&clean, 0.01, 3)).unwrap(), "test").unwrap();
            // Stored (Morton) order, as a fit's pairs come.
            let pts = prepared.points.clone();
            let normals: Vec<V3> = (0..pts.len()).map(|i| prepared.shape_at(i).normal).collect();
            let spacing = prepared.spacing;
            let c = crate::geom::fit::centroid(&pts);
            let length = prepared.size;
            let (_, m) = fit_point_to_plane(&pts, &pts, &normals, length).unwrap();
            let directions = normal_matrix_directions(&m);
            let flat = flat_directions(&directions);
            let noise = noise_level_directions(&directions, &pts, &normals, c, length, spacing, crate::geom::registration::icp::FLAT_SHARE);
            let all: Vec<[f64; 6]> = flat.iter().copied().chain(noise.iter().map(|d| d.0)).collect();
            let u = undetermined_motions(&all, c, length);
            let slides: Vec<V3> = u
                .iter()
                .filter_map(|m| match m {
                    Undetermined::Translation { direction } => Some(*direction),
                    _ => None,
                })
                .collect();
            assert_eq!(slides.len(), expect.len(), "{u:?}, noise {noise:?}");
            for d in expect {
                // Each expected slide lies in the found slides' span.
                let inside: f64 = slides.iter().map(|s| dot(*s, *d).powi(2)).sum();
                assert!(inside > 0.999, "{d:?} not in {slides:?}");
            }
            assert!(noise.iter().all(|d| d.1 < NOISE_RATIO), "{noise:?}");
        };
        let mut rng = crate::geom::mesh::generate::SplitMix(8);
        let plane: Vec<V3> = (0..20_000).map(|_| [20.0 * rng.symmetric(), 20.0 * rng.symmetric(), 0.0]).collect();
        check(plane, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let cylinder: Vec<V3> = (0..20_000)
            .map(|_| {
                let th = std::f64::consts::FRAC_PI_2 * (rng.symmetric() + 1.0);
                [10.0 * th.cos(), 10.0 * th.sin(), 20.0 * (rng.symmetric() + 1.0)]
            })
            .collect();
        check(cylinder, &[[0.0, 0.0, 1.0]]);
        // A box corner: nothing is free, noise or not.
        let corner: Vec<V3> = (0..21_000)
            .map(|i| {
                let (a, b) = (10.0 * (rng.symmetric() + 1.0), 10.0 * (rng.symmetric() + 1.0));
                match i % 3 {
                    0 => [a, b, 0.0],
                    1 => [a, 0.0, b],
                    _ => [0.0, a, b],
                }
            })
            .collect();
        check(corner, &[]);
    }

    #[test]
    fn a_determined_shape_has_no_undetermined_motion() {
        // Three faces of a box corner.
        let mut p = Vec::new();
        let mut n = Vec::new();
        for i in 0..400 {
            let (a, b) = ((i % 20) as f64, (i / 20) as f64);
            p.extend([[a, b, 0.0], [a, 0.0, b], [0.0, a, b]]);
            n.extend([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]);
        }
        let (u, note) = motions_of(&p, &n);
        assert!(u.is_empty() && note.is_none(), "{u:?}");
    }
}
