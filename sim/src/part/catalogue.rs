//! The paper's models (DESIGN §5) as boxes: unions of 30 mm cubes, and the pot lid `1t1p`.
//! The planner builds their exact boundary meshes from these boxes; the physics world
//! holds them as exact compounds.

/// A box by its min and max corner (m).
pub type Box = ([f64; 3], [f64; 3]);

/// Built-in object names.
pub const NAMES: [&str; 8] = ["l", "el", "3t", "3ts", "3t2s", "cross", "t", "1t1p"];

/// Edge of the paper's cube elements (m).
pub const CUBE_M: f64 = 0.03;

const L: [[i32; 3]; 5] = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 1], [0, 0, 2]];

/// The grid cells of a cube-union part, `None` for other names.
pub fn cells(name: &str) -> Option<Vec<[i32; 3]>> {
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

/// The boxes of a built-in part (they do not overlap), `None` for other names.
pub fn boxes(name: &str) -> Option<Vec<Box>> {
    if name == "1t1p" {
        // Pot lid: 120 × 120 × 15 mm plate, 20 × 20 × 25 mm stem, 60 × 20 × 15 mm bar;
        // plate centred on the z axis with its bottom at z = 0.
        return Some(vec![
            ([-0.06, -0.06, 0.0], [0.06, 0.06, 0.015]),
            ([-0.01, -0.01, 0.015], [0.01, 0.01, 0.040]),
            ([-0.03, -0.01, 0.040], [0.03, 0.01, 0.055]),
        ]);
    }
    let cube = |c: &[i32; 3]| {
        let lo = c.map(|i| f64::from(i) * CUBE_M);
        (lo, lo.map(|v| v + CUBE_M))
    };
    cells(name).map(|c| c.iter().map(cube).collect())
}
