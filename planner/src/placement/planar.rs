//! Planar placements: a hull facet down on the table.

use nalgebra::Point2;

use super::{Placement, PlacementKind, placement_pose, table_rotation};
use crate::geometry::polygon::signed_distance_to_convex_border;
use crate::object::ObjectModel;

/// Every hull facet the part rests on stably with d/h ≥ `stability_margin`, in hull facet
/// order.
pub fn planar_placements(object: &ObjectModel, stability_margin: f64) -> Vec<Placement> {
    let mut out = Vec::new();
    for facet in &object.hull.facets {
        // Height of the centre of mass above the facet plane (the facet faces outwards).
        let h = facet.offset - facet.normal.dot(&object.com.coords);
        if h <= 0.0 {
            continue;
        }
        let polygon: Vec<Point2<f64>> = facet
            .polygon
            .iter()
            .map(|&i| facet.project(&object.mesh.vertices[i]))
            .collect();
        let d = signed_distance_to_convex_border(&polygon, &facet.project(&object.com));
        let margin = d / h;
        if margin < stability_margin {
            continue;
        }
        let foot = object.com + facet.normal * h;
        let first_edge =
            object.mesh.vertices[facet.polygon[1]] - object.mesh.vertices[facet.polygon[0]];
        let pose = placement_pose(table_rotation(&-facet.normal, &first_edge), &foot);
        out.push(Placement {
            id: out.len(),
            kind: PlacementKind::Planar,
            pose,
            com: pose * object.com,
            contacts: facet
                .polygon
                .iter()
                .map(|&i| pose * object.mesh.vertices[i])
                .collect(),
            pin: None,
            stability_margin: margin,
        });
    }
    out
}
