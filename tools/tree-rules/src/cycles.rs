//! Circles in the file import graph: the strongly connected components of more than one
//! file (Tarjan's algorithm), each listed from its smallest path. Called by `check`.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;

pub fn find(imports: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Vec<Vec<PathBuf>> {
    let mut nodes: BTreeSet<&PathBuf> = imports.keys().collect();
    nodes.extend(imports.values().flatten());
    let mut search = Tarjan {
        imports,
        index: HashMap::new(),
        low: HashMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        components: Vec::new(),
    };
    for node in nodes {
        if !search.index.contains_key(node) {
            search.visit(node);
        }
    }
    search.components
}

struct Tarjan<'a> {
    imports: &'a BTreeMap<PathBuf, BTreeSet<PathBuf>>,
    index: HashMap<&'a PathBuf, usize>,
    low: HashMap<&'a PathBuf, usize>,
    stack: Vec<&'a PathBuf>,
    on_stack: BTreeSet<&'a PathBuf>,
    components: Vec<Vec<PathBuf>>,
}

impl<'a> Tarjan<'a> {
    fn visit(&mut self, node: &'a PathBuf) {
        let order = self.index.len();
        self.index.insert(node, order);
        self.low.insert(node, order);
        self.stack.push(node);
        self.on_stack.insert(node);
        for next in self.imports.get(node).into_iter().flatten() {
            if !self.index.contains_key(next) {
                self.visit(next);
                let low = self.low[node].min(self.low[next]);
                self.low.insert(node, low);
            } else if self.on_stack.contains(next) {
                let low = self.low[node].min(self.index[next]);
                self.low.insert(node, low);
            }
        }
        if self.low[node] == self.index[node] {
            let mut component = Vec::new();
            while let Some(member) = self.stack.pop() {
                self.on_stack.remove(member);
                component.push(member.clone());
                if member == node {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                self.components.push(component);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(edges: &[(&str, &str)]) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
        let mut imports: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
        for (from, to) in edges {
            imports.entry(from.into()).or_default().insert(to.into());
        }
        imports
    }

    #[test]
    fn a_pair_and_a_triangle_are_found_and_a_chain_is_not() {
        let imports = graph(&[
            ("a", "b"),
            ("b", "a"),
            ("c", "d"),
            ("d", "e"),
            ("e", "c"),
            ("x", "y"),
            ("y", "z"),
        ]);
        let found = find(&imports);
        let names: Vec<Vec<&str>> = found
            .iter()
            .map(|c| c.iter().map(|p| p.to_str().unwrap()).collect())
            .collect();
        assert_eq!(names, vec![vec!["a", "b"], vec!["c", "d", "e"]]);
    }
}
