//! One pass over each file's syntax tree: the length of every function (free, in an
//! `impl`, a trait's default) and every path that names a module of the same crate (`use`
//! trees and paths in code, macro arguments that parse as expressions included). A `pub
//! use` of a module below the current one is a facade, not an import: a parent that
//! re-exports its children does not depend on them for its own code, unless that code
//! names what it re-exports (then it imports the child). Called by `check`.

use crate::modules::{Crate, ModulePath, Tree};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use syn::punctuated::Punctuated;
use syn::spanned::Spanned;
use syn::visit::{self, Visit};

/// A function and its length: from its `fn` line to its closing brace.
#[derive(Debug, Clone)]
pub struct LongFunction {
    pub file: PathBuf,
    pub line: usize,
    pub name: String,
    pub lines: usize,
}

/// Every function found, and for each file the files it imports.
pub struct Scanned {
    pub functions: Vec<LongFunction>,
    pub imports: BTreeMap<PathBuf, BTreeSet<PathBuf>>,
    /// For each import, where it is first made: the line and the path as written.
    pub evidence: BTreeMap<(PathBuf, PathBuf), (usize, String)>,
}

/// Per file: a name it re-exports, and the file that name comes from.
type Defined = HashMap<PathBuf, HashMap<String, PathBuf>>;

pub fn scan(tree: &Tree) -> Scanned {
    let defined = reexports(tree);
    let mut scanned = Scanned {
        functions: Vec::new(),
        imports: BTreeMap::new(),
        evidence: BTreeMap::new(),
    };
    for krate in &tree.crates {
        for (file, module, parsed) in &krate.files {
            let mut visitor = FileVisitor {
                krate,
                file,
                modules: vec![module.clone()],
                owners: Vec::new(),
                nodes: Vec::new(),
                defined: &defined,
                scanned: &mut scanned,
            };
            visitor.visit_file(parsed);
        }
    }
    scanned
}

struct FileVisitor<'a> {
    krate: &'a Crate,
    file: &'a PathBuf,
    /// The module being read: the file's own, then each inline `mod` block entered.
    modules: Vec<ModulePath>,
    /// The `impl` or trait a function belongs to, for its name.
    owners: Vec<String>,
    /// The inline test modules entered (each counted as a node of its own).
    nodes: Vec<PathBuf>,
    /// Every file's re-exports, to find where a re-exported name is defined.
    defined: &'a Defined,
    scanned: &'a mut Scanned,
}

/// The module `segments` names from module `current` of `krate`: the file of its longest
/// module prefix, the path made absolute, and that prefix's length.
fn resolve_module(
    krate: &Crate,
    current: &ModulePath,
    segments: &[String],
) -> Option<(PathBuf, Vec<String>, usize)> {
    let first = segments.first()?;
    let absolute: Vec<String> = match first.as_str() {
        "crate" => segments[1..].to_vec(),
        "self" => current.iter().chain(&segments[1..]).cloned().collect(),
        "super" => {
            let ups = segments.iter().take_while(|s| *s == "super").count();
            let base = current.get(..current.len().checked_sub(ups)?)?;
            base.iter().chain(&segments[ups..]).cloned().collect()
        }
        _ => {
            let mut child = current.clone();
            child.push(first.clone());
            if !krate.modules.contains_key(&child) {
                return None;
            }
            current.iter().chain(segments).cloned().collect()
        }
    };
    let len = (0..=absolute.len())
        .rev()
        .find(|len| krate.modules.contains_key(&absolute[..*len]))?;
    let file = krate.modules[&absolute[..len]].clone();
    Some((file, absolute, len))
}

/// For each file, the names its top-level `pub use` items re-export, with the file each
/// comes from (one step: a chain is followed where it is used).
fn reexports(tree: &Tree) -> Defined {
    let mut defined = Defined::new();
    for krate in &tree.crates {
        for (file, module, parsed) in &krate.files {
            for item in &parsed.items {
                let syn::Item::Use(used) = item else { continue };
                if matches!(used.vis, syn::Visibility::Inherited) {
                    continue;
                }
                let mut paths = Vec::new();
                flatten(&used.tree, &mut Vec::new(), &mut paths);
                for (path, local) in paths {
                    let Some((from, absolute, len)) = resolve_module(krate, module, &path) else {
                        continue;
                    };
                    // `pub use child::Item`: the item's name, from the child's file (a
                    // module re-exported whole is the module's own file).
                    if !local.is_empty() && from != *file && len + 1 >= absolute.len() {
                        defined.entry(file.clone()).or_default().insert(local, from);
                    }
                }
            }
        }
    }
    defined
}

/// `#[cfg(test)]`.
fn is_cfg_test(attr: &syn::Attribute) -> bool {
    attr.path().is_ident("cfg")
        && attr
            .parse_args::<syn::Ident>()
            .is_ok_and(|ident| ident == "test")
}

impl FileVisitor<'_> {
    /// Where imports are counted from now: the file, or an inline test module in it.
    fn node(&self) -> &PathBuf {
        self.nodes.last().unwrap_or(self.file)
    }

    fn current(&self) -> &ModulePath {
        self.modules
            .last()
            .expect("the file's own module is always there")
    }

    /// The file that defines what a path starting with `segments` names, if it is one of
    /// this crate's: the file of the longest module prefix, or, where that file only
    /// re-exports the next name, the file it re-exports it from.
    fn resolve(&self, segments: &[String]) -> Option<PathBuf> {
        let (mut file, absolute, mut len) = resolve_module(self.krate, self.current(), segments)?;
        // A re-export chain is short; the bound only stops a circle of `pub use`s.
        for _ in 0..8 {
            let Some(next) = absolute
                .get(len)
                .and_then(|name| self.defined.get(&file)?.get(name))
            else {
                break;
            };
            file = next.clone();
            len += 1;
        }
        Some(file)
    }

    fn import(&mut self, segments: &[String], facade: bool, line: usize) {
        let Some(target) = self.resolve(segments) else {
            return;
        };
        if target == *self.node() {
            return;
        }
        if facade {
            let below = self
                .krate
                .modules
                .iter()
                .any(|(path, file)| *file == target && path.starts_with(self.current()));
            if below {
                return;
            }
        }
        self.record(target, line, segments.join("::"));
    }

    /// An import of `target`'s file from here, first seen at `line` as `written`.
    fn record(&mut self, target: PathBuf, line: usize, written: String) {
        let key = (self.node().clone(), target.clone());
        self.scanned.evidence.entry(key).or_insert((line, written));
        self.scanned
            .imports
            .entry(self.node().clone())
            .or_default()
            .insert(target);
    }

    fn function(&mut self, name: &syn::Ident, start: proc_macro2::Span, block: &syn::Block) {
        let first = start.start().line;
        let last = block.brace_token.span.close().end().line;
        let name = match self.owners.last() {
            Some(owner) => format!("{owner}::{name}"),
            None => name.to_string(),
        };
        self.scanned.functions.push(LongFunction {
            file: self.file.clone(),
            line: first,
            name,
            lines: last + 1 - first,
        });
    }
}

/// Each path a `use` tree names, with the name it is known by here (empty for a glob).
fn flatten(tree: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<(Vec<String>, String)>) {
    match tree {
        syn::UseTree::Path(path) => {
            prefix.push(path.ident.to_string());
            flatten(&path.tree, prefix, out);
            prefix.pop();
        }
        syn::UseTree::Name(name) if name.ident == "self" => {
            let local = prefix.last().cloned().unwrap_or_default();
            out.push((prefix.clone(), local))
        }
        syn::UseTree::Name(name) => {
            let local = name.ident.to_string();
            out.push(([prefix.clone(), vec![local.clone()]].concat(), local))
        }
        syn::UseTree::Rename(rename) => {
            let path = [prefix.clone(), vec![rename.ident.to_string()]].concat();
            out.push((path, rename.rename.to_string()))
        }
        syn::UseTree::Glob(_) => out.push((prefix.clone(), String::new())),
        syn::UseTree::Group(group) => {
            for item in &group.items {
                flatten(item, prefix, out);
            }
        }
    }
}

impl<'ast> Visit<'ast> for FileVisitor<'_> {
    fn visit_item_mod(&mut self, item: &'ast syn::ItemMod) {
        if item.content.is_some() {
            let mut inner = self.current().clone();
            inner.push(item.ident.to_string());
            self.modules.push(inner);
            // An inline test module is a node of its own: what only the tests use is
            // their import, not the file's.
            let test = item.attrs.iter().any(is_cfg_test);
            if test {
                let name = format!("{} (tests)", self.file.display());
                self.nodes.push(PathBuf::from(name));
            }
            visit::visit_item_mod(self, item);
            if test {
                self.nodes.pop();
            }
            self.modules.pop();
        }
    }

    fn visit_item_use(&mut self, item: &'ast syn::ItemUse) {
        let mut paths = Vec::new();
        flatten(&item.tree, &mut Vec::new(), &mut paths);
        let public = !matches!(item.vis, syn::Visibility::Inherited);
        let line = item.span().start().line;
        for (path, _) in paths {
            self.import(&path, public, line);
        }
    }

    fn visit_path(&mut self, path: &'ast syn::Path) {
        let segments: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
        let line = path.span().start().line;
        // A name this file re-exports, used in its own code: an import of where it is from.
        let reexported = segments
            .first()
            .and_then(|name| self.defined.get(self.file)?.get(name))
            .cloned();
        if let Some(target) = reexported {
            self.record(target, line, segments.join("::"));
        }
        if segments.len() > 1 {
            self.import(&segments, false, line);
        }
        visit::visit_path(self, path);
    }

    /// `pub(in crate::x)` names a module it is visible in, not one it uses.
    fn visit_vis_restricted(&mut self, _: &'ast syn::VisRestricted) {}

    fn visit_macro(&mut self, mac: &'ast syn::Macro) {
        let parser = Punctuated::<syn::Expr, syn::Token![,]>::parse_terminated;
        if let Ok(arguments) = mac.parse_body_with(parser) {
            for argument in &arguments {
                self.visit_expr(argument);
            }
        }
        visit::visit_macro(self, mac);
    }

    fn visit_item_impl(&mut self, item: &'ast syn::ItemImpl) {
        let owner = match &*item.self_ty {
            syn::Type::Path(path) => path.path.segments.last().map(|s| s.ident.to_string()),
            _ => None,
        };
        self.owners.push(owner.unwrap_or_else(|| "impl".into()));
        visit::visit_item_impl(self, item);
        self.owners.pop();
    }

    fn visit_item_trait(&mut self, item: &'ast syn::ItemTrait) {
        self.owners.push(item.ident.to_string());
        visit::visit_item_trait(self, item);
        self.owners.pop();
    }

    fn visit_item_fn(&mut self, item: &'ast syn::ItemFn) {
        self.function(&item.sig.ident, item.sig.span(), &item.block);
        // A function's own items (helpers, nested impls) are named without its owner.
        let owners = std::mem::take(&mut self.owners);
        visit::visit_item_fn(self, item);
        self.owners = owners;
    }

    fn visit_impl_item_fn(&mut self, item: &'ast syn::ImplItemFn) {
        self.function(&item.sig.ident, item.sig.span(), &item.block);
        visit::visit_impl_item_fn(self, item);
    }

    fn visit_trait_item_fn(&mut self, item: &'ast syn::TraitItemFn) {
        if let Some(block) = &item.default {
            self.function(&item.sig.ident, item.sig.span(), block);
        }
        visit::visit_trait_item_fn(self, item);
    }
}
