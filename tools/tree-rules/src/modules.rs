//! Which files make up which crate, and which module each file (or inline `mod` block)
//! is: every package's crate roots (`src/lib.rs`, `src/main.rs`, `src/bin/*`, `tests/*`,
//! `benches/*`, `examples/*`, `build.rs`) and the `mod name;` declarations from them.
//! [`load`] is called by `check` in the crate root; `scan` reads the result.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};

/// A module's path from its crate root: `["service", "arm"]` for `crate::service::arm`.
pub type ModulePath = Vec<String>;

/// One crate: its modules, each with the file that holds it.
pub struct Crate {
    pub modules: HashMap<ModulePath, PathBuf>,
    /// The crate's files, each with the module it is and its parsed text.
    pub files: Vec<(PathBuf, ModulePath, syn::File)>,
}

/// Every crate under the root, and the line count of every `.rs` file found there
/// (reached by a crate or not).
pub struct Tree {
    pub crates: Vec<Crate>,
    pub line_counts: BTreeMap<PathBuf, usize>,
}

pub fn load(root: &Path, unreadable: &mut Vec<(PathBuf, String)>) -> Tree {
    let mut rust_files = Vec::new();
    let mut packages = Vec::new();
    walk(root, &mut rust_files, &mut packages);
    let mut line_counts = BTreeMap::new();
    for file in rust_files {
        match fs::read_to_string(&file) {
            Ok(text) => {
                line_counts.insert(file, text.lines().count());
            }
            Err(error) => unreadable.push((file, error.to_string())),
        }
    }
    let mut crates = Vec::new();
    for package in packages {
        for root_file in crate_roots(&package) {
            let mut krate = Crate {
                modules: HashMap::new(),
                files: Vec::new(),
            };
            let dir = root_file.parent().unwrap_or(&package).to_path_buf();
            load_file(&root_file, Vec::new(), &dir, &mut krate, unreadable);
            crates.push(krate);
        }
    }
    Tree {
        crates,
        line_counts,
    }
}

fn walk(dir: &Path, rust_files: &mut Vec<PathBuf>, packages: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') || name == "target" {
            continue;
        }
        if path.is_dir() {
            walk(&path, rust_files, packages);
        } else if name == "Cargo.toml" {
            packages.push(dir.to_path_buf());
        } else if name.ends_with(".rs") {
            rust_files.push(path);
        }
    }
}

fn crate_roots(package: &Path) -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = ["src/lib.rs", "src/main.rs", "build.rs"]
        .iter()
        .map(|file| package.join(file))
        .filter(|path| path.is_file())
        .collect();
    for folder in ["src/bin", "tests", "benches", "examples"] {
        let Ok(entries) = fs::read_dir(package.join(folder)) else {
            continue;
        };
        let mut found: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|entry| entry.path())
            .filter_map(|path| {
                if path.extension().is_some_and(|ext| ext == "rs") {
                    Some(path)
                } else {
                    let main = path.join("main.rs");
                    main.is_file().then_some(main)
                }
            })
            .collect();
        found.sort();
        roots.extend(found);
    }
    roots
}

/// Reads one module file and, through its `mod` items, the files below it. `dir` is where
/// this file's `mod name;` declarations are looked for.
fn load_file(
    file: &Path,
    module: ModulePath,
    dir: &Path,
    krate: &mut Crate,
    unreadable: &mut Vec<(PathBuf, String)>,
) {
    let parsed = match fs::read_to_string(file) {
        Ok(text) => {
            syn::parse_file(&text).map_err(|e| format!("{e} (line {})", e.span().start().line))
        }
        Err(error) => Err(error.to_string()),
    };
    let parsed = match parsed {
        Ok(parsed) => parsed,
        Err(why) => {
            unreadable.push((file.to_path_buf(), why));
            return;
        }
    };
    krate.modules.insert(module.clone(), file.to_path_buf());
    load_items(&parsed.items, file, &module, dir, krate, unreadable);
    krate.files.push((file.to_path_buf(), module, parsed));
}

fn load_items(
    items: &[syn::Item],
    file: &Path,
    module: &ModulePath,
    dir: &Path,
    krate: &mut Crate,
    unreadable: &mut Vec<(PathBuf, String)>,
) {
    for item in items {
        let syn::Item::Mod(declared) = item else {
            continue;
        };
        let name = declared.ident.to_string();
        let mut child = module.clone();
        child.push(name.clone());
        match &declared.content {
            Some((_, inner)) => {
                krate.modules.insert(child.clone(), file.to_path_buf());
                load_items(inner, file, &child, &dir.join(&name), krate, unreadable);
            }
            None => {
                let flat = dir.join(format!("{name}.rs"));
                let nested = dir.join(&name).join("mod.rs");
                let child_file = if flat.is_file() { flat } else { nested };
                if child_file.is_file() {
                    load_file(&child_file, child, &dir.join(&name), krate, unreadable);
                } else {
                    let why = format!("module `{name}` declared but no {name}.rs or {name}/mod.rs");
                    unreadable.push((file.to_path_buf(), why));
                }
            }
        }
    }
}
