//! Analytic test surfaces with exact principal curvatures, regular or with
//! vertices jittered along the surface. Curvature sign: positive where the
//! surface bends away from its outward normal (convex), as in the CAD
//! ground truth. Units are the caller's.

use super::{build_mesh, BuildOptions, Mesh};

/// A small deterministic generator (SplitMix64) so tests need no crate.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    pub fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Exact principal curvatures (k1 >= k2) at each vertex.
pub type Truth = Vec<[f64; 2]>;

fn finish(p: Vec<[f64; 3]>, f: Vec<[u64; 3]>) -> Mesh {
    build_mesh(p, f, BuildOptions::default()).expect("generated meshes are valid").0
}

/// An icosphere of radius `r` after `levels` subdivisions, vertices on the
/// sphere; `jitter` moves each vertex tangentially by up to that fraction of
/// the local edge length before projecting back (an irregular tessellation).
pub fn sphere(r: f64, levels: u32, jitter: f64, seed: u64) -> (Mesh, Truth) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<[f64; 3]> = vec![[-1.0, t, 0.0], [1.0, t, 0.0], [-1.0, -t, 0.0], [1.0, -t, 0.0], [0.0, -1.0, t], [0.0, 1.0, t], [0.0, -1.0, -t], [0.0, 1.0, -t], [t, 0.0, -1.0], [t, 0.0, 1.0], [-t, 0.0, -1.0], [-t, 0.0, 1.0]];
    let mut f: Vec<[u64; 3]> =
        vec![[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut nf = Vec::with_capacity(f.len() * 4);
        let mut m = |a: u64, b: u64, p: &mut Vec<[f64; 3]>| -> u64 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (x, y) = (p[a as usize], p[b as usize]);
                p.push([(x[0] + y[0]) / 2.0, (x[1] + y[1]) / 2.0, (x[2] + y[2]) / 2.0]);
                (p.len() - 1) as u64
            })
        };
        for t in &f {
            let (a, b, c) = (t[0], t[1], t[2]);
            let (ab, bc, ca) = (m(a, b, &mut p), m(b, c, &mut p), m(c, a, &mut p));
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    let h = 1.1 * r / 2f64.powi(levels as i32); // ~ edge length
    let mut rng = SplitMix(seed);
    for q in &mut p {
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        let mut v = [q[0] / n * r, q[1] / n * r, q[2] / n * r];
        if jitter > 0.0 {
            for x in &mut v {
                *x += jitter * h * rng.symmetric();
            }
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v = [v[0] / n * r, v[1] / n * r, v[2] / n * r];
        }
        *q = v;
    }
    let n = p.len();
    (finish(p, f), vec![[1.0 / r, 1.0 / r]; n])
}

/// A grid mesh over (u, v) in [0,1]², `n` cells a side, alternating
/// diagonals, with `place(u, v)` giving the point and its true curvatures.
fn grid(n: usize, jitter: f64, seed: u64, place: impl Fn(f64, f64) -> ([f64; 3], [f64; 2])) -> (Mesh, Truth) {
    let mut rng = SplitMix(seed);
    let mut p = Vec::with_capacity((n + 1) * (n + 1));
    let mut truth = Vec::with_capacity((n + 1) * (n + 1));
    let h = 1.0 / n as f64;
    for j in 0..=n {
        for i in 0..=n {
            let (mut u, mut v) = (i as f64 * h, j as f64 * h);
            if jitter > 0.0 && i > 0 && i < n && j > 0 && j < n {
                u += jitter * h * rng.symmetric();
                v += jitter * h * rng.symmetric();
            }
            let (q, k) = place(u, v);
            p.push(q);
            truth.push(k);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u64;
    let mut f = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                f.push([a, b, c]);
                f.push([a, c, d]);
            } else {
                f.push([a, b, d]);
                f.push([b, c, d]);
            }
        }
    }
    (finish(p, f), truth)
}

/// An open cylinder of radius `r`, height `height`, axis z, `n` cells a side.
pub fn cylinder(r: f64, height: f64, n: usize, jitter: f64, seed: u64) -> (Mesh, Truth) {
    grid(n, jitter, seed, |u, v| {
        let a = u * std::f64::consts::PI; // half a turn: open patch, no seam
        ([r * a.cos(), r * a.sin(), v * height], [1.0 / r, 0.0])
    })
}

/// The saddle z = (x² − y²)/(2R) over [−a, a]², with its exact curvatures.
pub fn saddle(r: f64, a: f64, n: usize, jitter: f64, seed: u64) -> (Mesh, Truth) {
    grid(n, jitter, seed, |u, v| {
        let (x, y) = ((2.0 * u - 1.0) * a, (2.0 * v - 1.0) * a);
        let z = (x * x - y * y) / (2.0 * r);
        // Monge patch: fx = x/R, fy = −y/R, fxx = 1/R, fyy = −1/R, fxy = 0.
        // Outward normal taken as +z side; curvature > 0 bends away from it.
        let (fx, fy) = (x / r, -y / r);
        let w = (1.0 + fx * fx + fy * fy).sqrt();
        let (e, f, g) = (1.0 + fx * fx, fx * fy, 1.0 + fy * fy);
        let (l, m, nn) = (-(1.0 / r) / w, 0.0, (1.0 / r) / w);
        let det = e * g - f * f;
        let k_mean = (e * nn - 2.0 * f * m + g * l) / (2.0 * det);
        let k_gauss = (l * nn - m * m) / det;
        let d = (k_mean * k_mean - k_gauss).max(0.0).sqrt();
        ([x, y, z], [k_mean + d, k_mean - d])
    })
}

/// A flat square of side `a`.
pub fn plane(a: f64, n: usize, jitter: f64, seed: u64) -> (Mesh, Truth) {
    grid(n, jitter, seed, |u, v| ([u * a, v * a, 0.0], [0.0, 0.0]))
}

/// Applies `p -> s R p + t` to a mesh (R a rotation about axis `axis` by `angle`).
pub fn transformed(mesh: &Mesh, scale: f64, axis: [f64; 3], angle: f64, t: [f64; 3]) -> Mesh {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let (x, y, z) = (axis[0] / n, axis[1] / n, axis[2] / n);
    let (c, s) = (angle.cos(), angle.sin());
    let r = [[c + x * x * (1.0 - c), x * y * (1.0 - c) - z * s, x * z * (1.0 - c) + y * s], [y * x * (1.0 - c) + z * s, c + y * y * (1.0 - c), y * z * (1.0 - c) - x * s], [z * x * (1.0 - c) - y * s, z * y * (1.0 - c) + x * s, c + z * z * (1.0 - c)]];
    let mut m = mesh.clone();
    for p in &mut m.positions {
        let q = *p;
        for k in 0..3 {
            p[k] = scale * (r[k][0] * q[0] + r[k][1] * q[1] + r[k][2] * q[2]) + t[k];
        }
    }
    m
}
