//! Sets of grasp ids as bitsets: placements share grasps when their sets intersect.

/// A set of grasp ids below a fixed capacity.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GraspSet {
    words: Vec<u64>,
}

impl GraspSet {
    /// An empty set for ids below `capacity`.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            words: vec![0; capacity.div_ceil(64)],
        }
    }

    pub fn insert(&mut self, id: usize) {
        self.words[id / 64] |= 1 << (id % 64);
    }

    pub fn contains(&self, id: usize) -> bool {
        self.words
            .get(id / 64)
            .is_some_and(|w| w & (1 << (id % 64)) != 0)
    }

    pub fn len(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|w| *w == 0)
    }

    /// Whether the two sets share an id.
    pub fn intersects(&self, other: &GraspSet) -> bool {
        self.words.iter().zip(&other.words).any(|(a, b)| a & b != 0)
    }

    /// Ids in both sets, ascending.
    pub fn intersection(&self, other: &GraspSet) -> impl Iterator<Item = usize> + '_ {
        let other = other.words.clone();
        self.words
            .iter()
            .zip(other)
            .enumerate()
            .flat_map(|(i, (a, b))| {
                let mut bits = a & b;
                std::iter::from_fn(move || {
                    (bits != 0).then(|| {
                        let bit = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        i * 64 + bit
                    })
                })
            })
    }

    /// Ids in the set, ascending.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.intersection(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersection_lists_shared_ids() {
        let mut a = GraspSet::with_capacity(200);
        let mut b = GraspSet::with_capacity(200);
        for id in [1, 64, 130, 199] {
            a.insert(id);
        }
        for id in [2, 64, 199] {
            b.insert(id);
        }
        assert!(a.intersects(&b));
        assert_eq!(a.intersection(&b).collect::<Vec<_>>(), [64, 199]);
        assert_eq!(a.len(), 4);
        assert!(a.contains(130) && !a.contains(2));
    }
}
