//! A25's geometric checks: a touch (ball path from the approach point to
//! the contact, the stylus shaft at both) and a move (the ball swept along
//! a segment) against the workpiece mesh and the table, the stylus modelled
//! as a capsule; and a non-contact sensor's body along its scan passes.
//! Used when planning (to skip inaccessible points and colliding views) and
//! again when validating a stored plan, with the clearance given then.

use std::collections::HashSet;

use super::workpiece_mesh::WorkpieceMesh;
use super::{ProbePoint, ScanPass};
use crate::geom::vec3::{add, dot, norm, scale, sub, V3};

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

/// A non-contact sensor's front end as a capsule on its optical axis: from
/// its front face, `standoff` back from the measured point, a further
/// `length` back, `radius` around. Millimetres.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct SensorBody {
    pub standoff: f64,
    pub radius: f64,
    pub length: f64,
}

/// The body at one pose: measuring `at` along `view` (unit, from the sensor
/// towards the surface), kept `margin` from the workpiece and the table.
pub fn check_sensor_pose(mesh: &WorkpieceMesh, at: V3, view: V3, body: &SensorBody, setup: u8, margin: f64) -> Result<(), String> {
    let (up, table) = setup_up(mesh.lo, mesh.hi, setup);
    let front = sub(at, scale(view, body.standoff));
    // Capsule axis from one radius behind the front face (the cap just
    // reaches the face) to the back of the body.
    let a = sub(front, scale(view, body.radius));
    let b = sub(front, scale(view, body.length.max(body.radius)));
    if let Some((t, d)) = mesh.bvh.segment_within(a, b, body.radius + margin, &|_| false) {
        return Err(format!("the sensor body (radius {} mm) comes within {:.3} mm of face {} (margin {margin} mm)", body.radius, (d - body.radius).max(0.0), mesh.labels[t as usize]));
    }
    for c in [a, b] {
        if !above_table(c, up, table, body.radius + margin) {
            return Err(format!("the sensor body reaches below the table of setup {setup}"));
        }
    }
    Ok(())
}

/// Every pose the body takes along `passes`: poses at most `radius` apart
/// along each pass (its ends included), each checked with the margin
/// widened by half that spacing so the swept body is covered; poses within
/// a quarter radius of one already checked are skipped (a confocal raster's
/// thousands of short lines sweep a few millimetres). `Err` names the pass.
pub fn check_scan_passes(mesh: &WorkpieceMesh, passes: &[ScanPass], body: &SensorBody, setup: u8, clearance: f64) -> Result<usize, String> {
    let step = body.radius.max(0.5);
    let margin = clearance + step / 2.0;
    let mut checked: Vec<V3> = Vec::new();
    for (k, p) in passes.iter().enumerate() {
        let len = norm(sub(p.end, p.start));
        let n = ((len / step).ceil() as usize).clamp(1, 10_000);
        for i in 0..=n {
            let at = add(p.start, scale(sub(p.end, p.start), i as f64 / n as f64));
            if checked.iter().any(|c| norm(sub(*c, at)) < step / 4.0) {
                continue;
            }
            check_sensor_pose(mesh, at, p.view, body, setup, margin).map_err(|e| format!("pass {} at ({:.3}, {:.3}, {:.3}): {e}", k + 1, at[0], at[1], at[2]))?;
            checked.push(at);
        }
    }
    Ok(checked.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 mm square plate in z = 10 (one face): the table is its own plane.
    fn plate() -> WorkpieceMesh {
        let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n\
                   element face 2\nproperty list uchar int vertex_indices\nproperty int face_id\nend_header\n\
                   -50 -50 10\n50 -50 10\n50 50 10\n-50 50 10\n3 0 1 2 7\n3 0 2 3 7\n";
        WorkpieceMesh::from_ply("plate", ply.as_bytes()).unwrap()
    }

    fn check(at: V3, view: V3, margin: f64, expected: Result<(), &str>) {
        let body = SensorBody { standoff: 90.0, radius: 30.0, length: 120.0 };
        let got = check_sensor_pose(&plate(), at, view, &body, 1, margin);
        match (got, expected) {
            (Ok(()), Ok(())) => {}
            (Err(e), Err(part)) => assert!(e.contains(part), "{e}"),
            (got, want) => panic!("at {at:?} along {view:?}: got {got:?}, expected {want:?}"),
        }
    }

    #[test]
    fn check_sensor_pose_on_a_plate() {
        // From above at standoff: the body's cap is 90 mm over the plate.
        check([0.0, 0.0, 10.0], [0.0, 0.0, -1.0], 0.5, Ok(()));
        // A margin larger than the standoff: the body comes too close.
        check([0.0, 0.0, 10.0], [0.0, 0.0, -1.0], 95.0, Err("comes within"));
        // Sideways at table height: half the body would be under the table.
        check([0.0, 0.0, 10.0], [1.0, 0.0, 0.0], 0.5, Err("below the table"));
        // Sideways from 40 mm up: clear of the plate and of the table.
        check([-200.0, 0.0, 50.0], [1.0, 0.0, 0.0], 0.5, Ok(()));
    }

    #[test]
    fn check_scan_passes_names_the_pass_that_collides() {
        let body = SensorBody { standoff: 90.0, radius: 30.0, length: 120.0 };
        let pass = |z: f64| ScanPass { start: [-40.0, 0.0, z], end: [40.0, 0.0, z], view: [0.0, 0.0, -1.0], head_a: 0.0, head_b: 0.0 };
        let n = check_scan_passes(&plate(), &[pass(10.0)], &body, 1, 0.5).unwrap();
        // 80 mm at one pose per radius (30 mm): 4 poses.
        assert_eq!(n, 4);
        // A pass "measured" 100 mm under the plate puts the body through it.
        let e = check_scan_passes(&plate(), &[pass(10.0), pass(-100.0)], &body, 1, 0.5).unwrap_err();
        assert!(e.starts_with("pass 2 at"), "{e}");
    }
}
