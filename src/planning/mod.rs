//! Measurement-strategy planning: activity A2 of the thesis' function model
//! (section 2.2.2 (3)). A21 requirements and sensor selection
//! ([`selection`]), A22 laser views ([`laser_views`]), A23 touch points
//! ([`probe_points`]), A24 confocal raster ([`confocal_raster`]), A25
//! validation ([`collision`]) and approval, the sequence and time estimate
//! ([`sequence`]), the plan graph ([`plan_graph`]) and the DMIS program
//! ([`dmis_program`], checked by [`dmis_grammar`]).
//!
//! Knowledge is data: the decision rule, the selection rules and the
//! point-count rules live in the store and are evaluated by the library
//! queries (`queries/select_measurement_requirements.rq`,
//! `select_sensor_checks.rq`, `select_fired_selection_rules.rq`,
//! `select_touch_point_counts.rq`); this module reads their answers
//! ([`inputs`]) and combines them. It writes to the store only through
//! `Store::load` (one transaction per plan graph). It knows nothing of the
//! CLI; geometry comes from [`crate::geom`].

pub mod collision;
pub mod confocal_raster;
pub mod dmis_grammar;
pub mod dmis_program;
pub mod inputs;
pub mod laser_views;
pub mod lifecycle;
pub mod plan_graph;
pub mod probe_points;
pub mod selection;
pub mod sequence;
pub mod workpiece_mesh;

use crate::geom::vec3::V3;

/// What can go wrong while planning. Each names the input and what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Query(#[from] crate::query::QueryError),
    /// The product model, rule set or catalogue cannot be planned from.
    #[error("{0}")]
    Input(String),
    /// The workpiece mesh is unusable.
    #[error("{0}")]
    Mesh(String),
    /// A plan refused by validation: the step and point named.
    #[error("{0}")]
    Refused(String),
}

/// The kind of sensor, as planning treats it (from its class).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SensorKind {
    /// Laser line scanner: passes.
    Laser,
    /// Touch-trigger probe: points.
    Probe,
    /// Chromatic confocal pen: raster lines.
    Confocal,
}

impl SensorKind {
    /// The thesis' sequence: laser → probe → confocal (section 2.2.2 (3) (e)).
    pub fn sequence_rank(self) -> u8 {
        match self {
            SensorKind::Laser => 0,
            SensorKind::Probe => 1,
            SensorKind::Confocal => 2,
        }
    }
}

/// Multisensor configuration of a step (thesis section 1.3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Configuration {
    Complementary,
    Competitive,
    Cooperative,
}

impl Configuration {
    pub fn local_name(self) -> &'static str {
        match self {
            Configuration::Complementary => "Complementary",
            Configuration::Competitive => "Competitive",
            Configuration::Cooperative => "Cooperative",
        }
    }
}

/// A planned touch, in the workpiece frame (mm).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ProbePoint {
    /// Nominal contact point on the surface.
    pub position: V3,
    /// Unit outward surface normal there (the probe approaches along −normal).
    pub normal: V3,
    /// Start of the approach (mm from the surface, along the normal).
    pub approach_mm: f64,
    /// Index of the workpiece-mesh triangle the point lies on, if from a mesh.
    #[serde(skip)]
    pub triangle: Option<u32>,
}

/// One straight pass of a scanning sensor, in the workpiece frame (mm).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScanPass {
    pub start: V3,
    pub end: V3,
    /// Unit direction from the sensor to the surface.
    pub view: V3,
    /// Head angles (degrees) on the indexing grid.
    pub head_a: f64,
    pub head_b: f64,
}

/// One step of a plan: one sensor on one feature.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Step {
    pub index: usize,
    pub feature: String,
    pub feature_label: String,
    pub characteristics: Vec<String>,
    pub sensor: String,
    pub sensor_label: String,
    pub kind: SensorKind,
    pub configuration: Configuration,
    pub setup: u8,
    /// Stylus direction (unit, from the tip towards the head) for probe steps.
    pub stylus: Option<V3>,
    pub head_a: Option<f64>,
    pub head_b: Option<f64>,
    pub points: Vec<ProbePoint>,
    pub passes: Vec<ScanPass>,
    /// Fraction of the feature's area the passes see (laser, with a mesh).
    pub coverage: Option<f64>,
    pub duration_s: f64,
    pub reason: String,
}

/// A characteristic the plan does not cover, and why.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Gap {
    pub characteristic: String,
    pub characteristic_label: String,
    pub feature: String,
    pub reason: String,
}
