//! A25's geometric checks: a touch (ball path from the approach point to
//! the contact, the stylus shaft at both) and a move (the ball swept along
//! a segment) against the workpiece mesh and the table, the stylus modelled
//! as a capsule. Used when placing points (to skip inaccessible ones) and
//! again when validating a stored plan, with the clearance given then.

use std::collections::HashSet;

use super::workpiece_mesh::WorkpieceMesh;
use super::ProbePoint;
use crate::geom::vec3::{add, dot, scale, V3};

/// The stylus and the margins, in mm.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Stylus {
    pub tip_radius: f64,
    pub stem_radius: f64,
    pub reach: f64,
    pub clearance: f64,
}

/// The workpiece's up direction in its own frame for a setup (1: as
/// modelled, 2: turned over about x), and the table's height along it.
pub fn setup_up(mesh_lo: V3, mesh_hi: V3, setup: u8) -> (V3, f64) {
    if setup == 2 {
        ([0.0, 0.0, -1.0], -mesh_hi[2])
    } else {
        ([0.0, 0.0, 1.0], mesh_lo[2])
    }
}

/// The height along the setup's up direction (see [`setup_up`]) at which
/// moves between features pass: 10 mm above the top of the workpiece.
pub fn safe_height(mesh_lo: V3, mesh_hi: V3, setup: u8) -> f64 {
    let top = if setup == 2 { -mesh_lo[2] } else { mesh_hi[2] };
    top + 10.0
}

fn above_table(p: V3, up: V3, table: f64, margin: f64) -> bool {
    dot(p, up) - table >= margin
}

/// Checks one touch; `Err` says what collides.
pub fn check_touch(mesh: &WorkpieceMesh, pt: &ProbePoint, stylus_dir: V3, setup: u8, s: &Stylus, own: &HashSet<u32>) -> Result<(), String> {
    let (up, table) = setup_up(mesh.lo, mesh.hi, setup);
    let touch = add(pt.position, scale(pt.normal, s.tip_radius));
    let pre = add(pt.position, scale(pt.normal, s.tip_radius + pt.approach_mm));
    // The ball touches its own feature at the end of the approach: those triangles are skipped.
    let skip_own = |t: u32| own.contains(&t);
    if let Some((t, d)) = mesh.bvh.segment_within(pre, touch, s.tip_radius - 1e-6, &skip_own) {
        return Err(format!("the ball's approach passes {d:.3} mm from face {} (ball radius {} mm)", mesh.labels[t as usize], s.tip_radius));
    }
    for (what, c) in [("at the approach point", pre), ("at the touch", touch)] {
        if !above_table(c, up, table, s.tip_radius + s.clearance) {
            return Err(format!("the ball {what} is below the table of setup {setup}"));
        }
        let a = add(c, scale(stylus_dir, s.tip_radius));
        let b = add(c, scale(stylus_dir, s.reach));
        if let Some((t, d)) = mesh.bvh.segment_within(a, b, s.stem_radius + s.clearance, &skip_own) {
            return Err(format!("the stylus shaft {what} comes within {d:.3} mm of face {} (stem radius {} + clearance {} mm)", mesh.labels[t as usize], s.stem_radius, s.clearance));
        }
        // Along its own feature the shaft may run close (a stem in a bore), not touch.
        if let Some((t, d)) = mesh.bvh.segment_within(a, b, s.stem_radius, &|t| !own.contains(&t)) {
            return Err(format!("the stylus shaft {what} touches its own feature (face {}, {d:.3} mm)", mesh.labels[t as usize]));
        }
        if !above_table(b, up, table, s.clearance) {
            return Err(format!("the stylus shaft {what} reaches below the table of setup {setup}"));
        }
    }
    Ok(())
}

/// Checks a straight move of the ball centre from `a` to `b`.
pub fn check_move(mesh: &WorkpieceMesh, a: V3, b: V3, s: &Stylus) -> Result<(), String> {
    match mesh.bvh.segment_within(a, b, s.tip_radius + s.clearance, &|_| false) {
        Some((t, d)) => Err(format!("the ball passes {d:.3} mm from face {} (radius {} + clearance {} mm)", mesh.labels[t as usize], s.tip_radius, s.clearance)),
        None => Ok(()),
    }
}

/// Moves of the ball centre from the approach point of `from` to that of
/// `to`: straight when clear, else up along the stylus to `safe` height
/// (along `up`), across, and down. `Err` when even that collides.
pub fn route(mesh: &WorkpieceMesh, from: V3, to: V3, stylus_dir: V3, up: V3, safe: f64, s: &Stylus) -> Result<Vec<V3>, String> {
    if check_move(mesh, from, to, s).is_ok() {
        return Ok(vec![to]);
    }
    let lift = |p: V3| {
        let h = (safe - dot(p, up)) / dot(stylus_dir, up).max(1e-6);
        add(p, scale(stylus_dir, h.max(0.0)))
    };
    let (ua, ub) = (lift(from), lift(to));
    for (a, b) in [(from, ua), (ua, ub), (ub, to)] {
        check_move(mesh, a, b, s)?;
    }
    Ok(vec![ua, ub, to])
}
