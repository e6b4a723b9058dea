//! The queries of `queries/`, compiled into the binary.

use super::{parse_doc, QueryDoc, QueryError};

/// One library query.
#[derive(Debug, Clone, Copy)]
pub struct LibraryQuery {
    /// File stem, e.g. `select_features_with_tolerances`.
    pub name: &'static str,
    /// The `.rq` text, header comment included.
    pub text: &'static str,
}

impl LibraryQuery {
    /// The parsed header.
    pub fn doc(&self) -> Result<QueryDoc, QueryError> {
        parse_doc(self.name, self.text)
    }

    /// Repository path of the file.
    pub fn path(&self) -> String {
        format!("queries/{}.rq", self.name)
    }
}

macro_rules! queries {
    ($($name:literal),* $(,)?) => {
        &[$(LibraryQuery { name: $name, text: include_str!(concat!("../../queries/", $name, ".rq")) }),*]
    };
}

/// Every query of the library, in the order `inspect` runs them. A test
/// checks this list against the files in `queries/`.
pub fn library() -> &'static [LibraryQuery] {
    queries![
        "select_workpiece_admin_data",
        "select_features_with_tolerances",
        "select_tightest_tolerance_per_feature",
        "select_datums_of_workpiece",
        "select_adjacent_features",
        "select_features_by_surface_condition",
        "select_sensor_capabilities",
        "select_candidate_sensors_for_feature",
        "select_measurement_requirements",
        "select_sensor_checks",
        "select_fired_selection_rules",
        "select_touch_point_counts",
        "select_feature_nominal_geometry",
        "select_sensor_choice_explanation",
        "select_features_without_planned_measurement",
        "select_plan_steps_in_order",
        "select_raw_data_of_execution",
        "select_lineage_of_result",
        "select_entities_with_sha256",
        "select_registrations_of_execution",
        "select_characteristics_out_of_tolerance",
        "select_algorithm_versions_of_inspection",
        "select_model_graphs",
    ]
}
