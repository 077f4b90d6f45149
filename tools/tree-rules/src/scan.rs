//! One pass over each file's syntax tree: the length of every function (free, in an
//! `impl`, a trait's default) and every path that names a module of the same crate (`use`
//! trees and paths in code, macro arguments that parse as expressions included). A `pub
//! use` of a module below the current one is a facade, not an import: a parent that
//! re-exports its children does not depend on them for its own code. Called by `check`.

use crate::modules::{Crate, ModulePath, Tree};
use std::collections::{BTreeMap, BTreeSet};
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

pub fn scan(tree: &Tree) -> Scanned {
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
    scanned: &'a mut Scanned,
}

impl FileVisitor<'_> {
    fn current(&self) -> &ModulePath {
        self.modules
            .last()
            .expect("the file's own module is always there")
    }

    /// The file holding the module that a path starting with `segments` names, if it is
    /// one of this crate's.
    fn resolve(&self, segments: &[String]) -> Option<PathBuf> {
        let current = self.current();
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
                if !self.krate.modules.contains_key(&child) {
                    return None;
                }
                current.iter().chain(segments).cloned().collect()
            }
        };
        (0..=absolute.len())
            .rev()
            .find_map(|len| self.krate.modules.get(&absolute[..len]))
            .cloned()
    }

    fn import(&mut self, segments: &[String], facade: bool, line: usize) {
        let Some(target) = self.resolve(segments) else {
            return;
        };
        if &target == self.file {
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
        let written = segments.join("::");
        let key = (self.file.clone(), target.clone());
        self.scanned.evidence.entry(key).or_insert((line, written));
        self.scanned
            .imports
            .entry(self.file.clone())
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

fn flatten(tree: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match tree {
        syn::UseTree::Path(path) => {
            prefix.push(path.ident.to_string());
            flatten(&path.tree, prefix, out);
            prefix.pop();
        }
        syn::UseTree::Name(name) if name.ident == "self" => out.push(prefix.clone()),
        syn::UseTree::Name(name) => {
            out.push([prefix.clone(), vec![name.ident.to_string()]].concat())
        }
        syn::UseTree::Rename(rename) => {
            out.push([prefix.clone(), vec![rename.ident.to_string()]].concat())
        }
        syn::UseTree::Glob(_) => out.push(prefix.clone()),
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
            visit::visit_item_mod(self, item);
            self.modules.pop();
        }
    }

    fn visit_item_use(&mut self, item: &'ast syn::ItemUse) {
        let mut paths = Vec::new();
        flatten(&item.tree, &mut Vec::new(), &mut paths);
        let facade = !matches!(item.vis, syn::Visibility::Inherited);
        let line = item.span().start().line;
        for path in paths {
            self.import(&path, facade, line);
        }
    }

    fn visit_path(&mut self, path: &'ast syn::Path) {
        let segments: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
        if segments.len() > 1 {
            self.import(&segments, false, path.span().start().line);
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
