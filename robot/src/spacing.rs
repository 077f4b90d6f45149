//! Arms of one cell that would stand in each other's way: checked at rest (the home pose)
//! with each link shape's bounding sphere, so what passes has its arms clear at rest by
//! construction (a conservative test: arms close enough for their spheres to overlap are
//! refused even if their shapes would just clear).

use nalgebra::{Isometry3, Point3, Translation3};

use crate::{HOME, Primitive, RobotModel};
use cell_config::CellConfig;

/// Two arms, and the closest pair of their links at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmsInTheWay {
    pub first: String,
    pub second: String,
    pub first_link: String,
    pub second_link: String,
    /// How far the two links' bounding spheres overlap (m).
    pub overlap_m: f64,
    /// Distance between the two bases (m).
    pub bases_m: f64,
}

impl std::fmt::Display for ArmsInTheWay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.bases_m < 1e-9 {
            return write!(
                f,
                "arms `{}` and `{}` stand on the same base position: give each [[arm]] its own base_position_m",
                self.first, self.second
            );
        }
        write!(
            f,
            "arms `{}` and `{}` are in each other's way at rest: their links `{}` and `{}` come {:.0} mm into each other with the bases {:.3} m apart; move the bases apart (base_position_m) by at least that much",
            self.first,
            self.second,
            self.first_link,
            self.second_link,
            self.overlap_m * 1e3,
            self.bases_m
        )
    }
}

/// Centres (world) and radii of every link shape's bounding sphere for an arm at `base`.
fn spheres(robot: &RobotModel, base: &Isometry3<f64>) -> Vec<(usize, Point3<f64>, f64)> {
    let links = robot.forward(&HOME);
    let mut out = Vec::new();
    for (index, link) in robot.links.iter().enumerate() {
        for shape in &link.shapes {
            let radius = match shape.primitive {
                Primitive::Cuboid { half_extents_m } => half_extents_m.norm(),
                Primitive::Cylinder {
                    radius_m,
                    half_length_m,
                } => radius_m.hypot(half_length_m),
                Primitive::Sphere { radius_m } => radius_m,
            };
            let centre = base * links.get(index) * shape.origin * Point3::origin();
            out.push((index, centre, radius));
        }
    }
    out
}

/// The first pair of arms of `config` whose links overlap at rest, if any.
pub fn arms_in_each_others_way(config: &CellConfig, robot: &RobotModel) -> Option<ArmsInTheWay> {
    let bases: Vec<Isometry3<f64>> = config
        .arms
        .iter()
        .map(|a| {
            let [x, y, z] = a.base_position_m;
            Isometry3::from_parts(Translation3::new(x, y, z), Default::default())
        })
        .collect();
    let all: Vec<_> = bases.iter().map(|b| spheres(robot, b)).collect();
    for i in 0..config.arms.len() {
        for j in i + 1..config.arms.len() {
            let bases_m = (bases[i].translation.vector - bases[j].translation.vector).norm();
            let worst = all[i]
                .iter()
                .flat_map(|a| all[j].iter().map(move |b| (a, b)))
                .map(|(a, b)| (a.0, b.0, a.2 + b.2 - (a.1 - b.1).norm()))
                .max_by(|x, y| x.2.total_cmp(&y.2));
            if let Some((la, lb, overlap_m)) = worst
                && (overlap_m > 0.0 || bases_m < 1e-9)
            {
                return Some(ArmsInTheWay {
                    first: config.arms[i].name.clone(),
                    second: config.arms[j].name.clone(),
                    first_link: robot.links[la].name.clone(),
                    second_link: robot.links[lb].name.clone(),
                    overlap_m,
                    bases_m,
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_config::ArmConfig;

    fn two_arms(second_base: [f64; 3]) -> CellConfig {
        CellConfig {
            arms: vec![
                ArmConfig {
                    name: "left".into(),
                    base_position_m: [0.0, 0.0, 0.0],
                },
                ArmConfig {
                    name: "right".into(),
                    base_position_m: second_base,
                },
            ],
            ..CellConfig::default()
        }
    }

    #[test]
    fn two_arms_on_one_base_or_too_close_are_in_the_way_and_a_metre_apart_are_not() {
        let robot = RobotModel::builtin().unwrap();
        let same = arms_in_each_others_way(&two_arms([0.0, 0.0, 0.0]), &robot).unwrap();
        assert!(same.to_string().contains("same base position"), "{same}");
        let close = arms_in_each_others_way(&two_arms([0.0, 0.3, 0.0]), &robot).unwrap();
        let text = close.to_string();
        assert!(
            text.contains("in each other's way") && text.contains("left") && text.contains("right"),
            "{text}"
        );
        assert!(arms_in_each_others_way(&two_arms([0.0, 1.0, 0.0]), &robot).is_none());
        assert!(arms_in_each_others_way(&CellConfig::default(), &robot).is_none());
    }
}
