//! Closed triangle meshes with solid mass properties.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Point3, Vector3};

/// What makes a mesh unusable as a part.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("the mesh has no triangles")]
    Empty,
    #[error("vertex {index} is not finite: {value:?}")]
    NonFinite { index: usize, value: [f64; 3] },
    #[error("triangle {index} refers to vertex {vertex}, but there are only {count} vertices")]
    BadIndex {
        index: usize,
        vertex: u32,
        count: usize,
    },
    #[error("triangle {index} is degenerate (area {area:.3e} m²)")]
    Degenerate { index: usize, area: f64 },
    #[error(
        "the mesh is not closed: edge ({a}, {b}) is used by {uses} triangle(s) in that direction; a part must be a watertight solid (every edge shared by exactly two triangles)"
    )]
    NotClosed { a: u32, b: u32, uses: usize },
    #[error("the mesh encloses no volume ({volume:.3e} m³)")]
    NoVolume { volume: f64 },
    #[error(
        "the mesh is {pieces} separate pieces (the first has {first} of its {triangles} triangles); a part is one connected solid: save each piece as its own file, or join them in CAD"
    )]
    Pieces {
        pieces: usize,
        first: usize,
        triangles: usize,
    },
    #[error(
        "the mesh is {size_m:.4} m across; parts must be between {min_m} m and {max_m} m (is the file in millimetres? pass --scale 0.001)"
    )]
    AbsurdSize { size_m: f64, min_m: f64, max_m: f64 },
}

/// Smallest and largest part the cell handles (bounding box diagonal, m).
pub const PART_SIZE_RANGE_M: (f64, f64) = (0.005, 1.0);

/// A triangle mesh in metres. Triangles wind counter-clockwise seen from outside.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Welds vertices that are closer than `tolerance_m` (STL files repeat every vertex).
    pub fn from_triangle_soup(corners: &[[Point3<f64>; 3]], tolerance_m: f64) -> Self {
        let mut index: HashMap<[i64; 3], u32> = HashMap::new();
        let mut vertices = Vec::new();
        let key = |p: &Point3<f64>| [p.x, p.y, p.z].map(|v| (v / tolerance_m).round() as i64);
        let triangles = corners
            .iter()
            .map(|tri| {
                tri.map(|p| {
                    *index.entry(key(&p)).or_insert_with(|| {
                        vertices.push(p);
                        (vertices.len() - 1) as u32
                    })
                })
            })
            .collect();
        Self {
            vertices,
            triangles,
        }
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [Point3<f64>; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Area-weighted normal (length = 2 × area) of triangle `t`.
    pub fn scaled_normal(&self, t: usize) -> Vector3<f64> {
        let [a, b, c] = self.corners(t);
        (b - a).cross(&(c - a))
    }

    /// Unit outward normal of triangle `t`.
    pub fn normal(&self, t: usize) -> Vector3<f64> {
        self.scaled_normal(t).normalize()
    }

    /// Enclosed volume (m³), positive for outward winding.
    pub fn volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                a.coords.dot(&b.coords.cross(&c.coords)) / 6.0
            })
            .sum()
    }

    /// Centre of mass of the solid of uniform density (not the mean of the vertices).
    pub fn center_of_mass(&self) -> Point3<f64> {
        let mut moment = Vector3::zeros();
        let mut volume = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            // Signed tetrahedron (origin, a, b, c): volume and centroid.
            let v = a.coords.dot(&b.coords.cross(&c.coords)) / 6.0;
            moment += v * (a.coords + b.coords + c.coords) / 4.0;
            volume += v;
        }
        Point3::from(moment / volume)
    }

    /// Axis-aligned bounds (min, max).
    pub fn bounds(&self) -> (Point3<f64>, Point3<f64>) {
        let mut lo = Point3::from([f64::INFINITY; 3]);
        let mut hi = Point3::from([f64::NEG_INFINITY; 3]);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }

    /// Scales about `center`.
    pub fn scaled(&self, factor: f64, center: &Point3<f64>) -> Self {
        Self {
            vertices: self
                .vertices
                .iter()
                .map(|v| center + (v - center) * factor)
                .collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// Checks the mesh is a usable part: finite, non-degenerate, closed (every directed
    /// edge used once and its reverse once), enclosing positive volume, of sensible size.
    /// A closed mesh wound inwards is flipped, not rejected.
    pub fn validate_closed(&mut self) -> Result<(), MeshError> {
        if self.triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        for (index, v) in self.vertices.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NonFinite {
                    index,
                    value: [v.x, v.y, v.z],
                });
            }
        }
        let count = self.vertices.len();
        for (index, tri) in self.triangles.iter().enumerate() {
            if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= count) {
                return Err(MeshError::BadIndex {
                    index,
                    vertex,
                    count,
                });
            }
        }
        let (lo, hi) = self.bounds();
        let size_m = (hi - lo).norm();
        let (min_m, max_m) = PART_SIZE_RANGE_M;
        if !(min_m..=max_m).contains(&size_m) {
            return Err(MeshError::AbsurdSize {
                size_m,
                min_m,
                max_m,
            });
        }
        let min_area = (size_m * 1e-6).powi(2);
        for index in 0..self.triangles.len() {
            let area = self.scaled_normal(index).norm() / 2.0;
            if area <= min_area {
                return Err(MeshError::Degenerate { index, area });
            }
        }
        // Sorted, so a mesh with several open edges always reports the same one.
        let mut directed: BTreeMap<(u32, u32), usize> = BTreeMap::new();
        for tri in &self.triangles {
            for k in 0..3 {
                *directed.entry((tri[k], tri[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &uses) in &directed {
            let reverse = directed.get(&(b, a)).copied().unwrap_or(0);
            if uses != 1 || reverse != 1 {
                return Err(MeshError::NotClosed { a, b, uses });
            }
        }
        self.check_one_piece()?;
        let volume = self.volume();
        if volume.abs() <= size_m.powi(3) * 1e-9 {
            return Err(MeshError::NoVolume { volume });
        }
        if volume < 0.0 {
            for tri in &mut self.triangles {
                tri.swap(1, 2);
            }
        }
        Ok(())
    }

    /// A closed mesh whose triangles do not all connect through shared vertices is
    /// several parts (two bodies in one file), which no single grasp can move.
    fn check_one_piece(&self) -> Result<(), MeshError> {
        let mut parent: Vec<u32> = (0..self.vertices.len() as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        for tri in &self.triangles {
            let a = root(&mut parent, tri[0]);
            for &v in &tri[1..] {
                let b = root(&mut parent, v);
                parent[b as usize] = a;
            }
        }
        let first = root(&mut parent, self.triangles[0][0]);
        let mut in_first = 0;
        let mut roots = std::collections::HashSet::new();
        for tri in &self.triangles {
            let r = root(&mut parent, tri[0]);
            roots.insert(r);
            in_first += usize::from(r == first);
        }
        if roots.len() > 1 {
            return Err(MeshError::Pieces {
                pieces: roots.len(),
                first: in_first,
                triangles: self.triangles.len(),
            });
        }
        Ok(())
    }
}
