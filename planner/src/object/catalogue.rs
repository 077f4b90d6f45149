//! The paper's models (DESIGN §5): unions of 30 mm cubes, and the pot lid `1t1p`.

use nalgebra::Point3;

use crate::geometry::BoxUnion;

/// Built-in object names.
pub const NAMES: [&str; 8] = ["l", "el", "3t", "3ts", "3t2s", "cross", "t", "1t1p"];

/// Edge of the paper's cube elements (m).
pub const CUBE_M: f64 = 0.03;

const L: [[i32; 3]; 5] = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1], [0, 0, 2]];

fn cells(name: &str) -> Option<Vec<[i32; 3]>> {
    let el = || [&L[..], &[[0, 1, 0], [0, 2, 0]]].concat();
    let three_t = || [el(), vec![[1, 1, 0], [1, 0, 1]]].concat();
    let three_ts = || [three_t(), vec![[0, 1, 1], [2, 1, 0]]].concat();
    Some(match name {
        "l" => L.to_vec(),
        "el" => el(),
        "3t" => three_t(),
        "3ts" => three_ts(),
        "3t2s" => [three_ts(), vec![[1, 2, 0], [2, 0, 1]]].concat(),
        "cross" => vec![
            [1, 1, 1],
            [0, 1, 1],
            [2, 1, 1],
            [1, 0, 1],
            [1, 2, 1],
            [1, 1, 0],
            [1, 1, 2],
        ],
        "t" => vec![[0, 0, 2], [1, 0, 2], [2, 0, 2], [1, 0, 1], [1, 0, 0]],
        _ => return None,
    })
}

/// The box union of a built-in object, `None` for other names.
pub fn boxes(name: &str) -> Option<BoxUnion> {
    if name == "1t1p" {
        // Pot lid: 120 × 120 × 15 mm plate, 20 × 20 × 25 mm stem, 60 × 20 × 15 mm bar;
        // plate centred on the z axis with its bottom at z = 0.
        let b = |lo: [f64; 3], hi: [f64; 3]| (Point3::from(lo), Point3::from(hi));
        return Some(BoxUnion {
            boxes: vec![
                b([-0.06, -0.06, 0.0], [0.06, 0.06, 0.015]),
                b([-0.01, -0.01, 0.015], [0.01, 0.01, 0.040]),
                b([-0.03, -0.01, 0.040], [0.03, 0.01, 0.055]),
            ],
        });
    }
    cells(name).map(|c| BoxUnion::from_cells(&c, CUBE_M))
}
