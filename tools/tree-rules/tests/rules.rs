//! The house rules hold for this repository, and the checker finds what breaks them in a
//! small tree written here (so a clean report means something).

use std::fs;
use std::path::{Path, PathBuf};
use tree_rules::{Limits, check};

fn write(root: &Path, file: &str, text: &str) {
    let path = root.join(file);
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    fs::write(path, text).unwrap();
}

fn scratch(name: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("tree-rules-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&root);
    root
}

#[test]
fn this_repository_keeps_the_rules() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let report = check(&root, Limits::default());
    assert!(
        report.unreadable.is_empty(),
        "unreadable: {:?}",
        report.unreadable
    );
    let functions: Vec<String> = report
        .long_functions
        .iter()
        .map(|f| {
            format!(
                "{}:{} {} ({} lines)",
                f.file.display(),
                f.line,
                f.name,
                f.lines
            )
        })
        .collect();
    assert!(
        report.long_files.is_empty(),
        "files over 500 lines: {:?}",
        report.long_files
    );
    assert!(
        functions.is_empty(),
        "functions over 100 lines: {functions:#?}"
    );
    assert!(
        report.cycles.is_empty(),
        "import circles: {:?}",
        report.cycles
    );
}

#[test]
fn long_files_long_functions_and_circles_are_found_and_a_facade_is_not_a_circle() {
    let root = scratch("found");
    write(&root, "Cargo.toml", "[package]\nname = \"x\"\n");
    let long_body = "    let _ = 1;\n".repeat(8);
    write(
        &root,
        "src/lib.rs",
        &format!(
            "mod a;\nmod b;\nmod facade;\npub fn short() {{}}\npub fn long() {{\n{long_body}}}\n"
        ),
    );
    // a and b import one another: one through `use`, one through a path in code.
    write(
        &root,
        "src/a.rs",
        "use crate::b::B;\npub struct A;\npub fn f(_: B) {}\n",
    );
    write(
        &root,
        "src/b.rs",
        "pub struct B;\npub fn g() -> crate::a::A { crate::a::A }\n",
    );
    // A parent that only re-exports its child, which uses the parent: no circle.
    write(
        &root,
        "src/facade/mod.rs",
        "mod child;\npub use child::C;\npub struct P;\n",
    );
    write(
        &root,
        "src/facade/child.rs",
        "use super::P;\npub struct C(pub P);\n",
    );
    let limits = Limits {
        file_lines: 6,
        function_lines: 5,
    };
    let report = check(&root, limits);
    assert_eq!(report.long_files, vec![(PathBuf::from("src/lib.rs"), 14)]);
    let names: Vec<(&str, usize)> = report
        .long_functions
        .iter()
        .map(|f| (f.name.as_str(), f.lines))
        .collect();
    assert_eq!(names, vec![("long", 10)]);
    assert_eq!(
        report.cycles,
        vec![vec![PathBuf::from("src/a.rs"), PathBuf::from("src/b.rs")]]
    );
    // A sibling that names the parent's re-export depends on the child it comes from, not
    // on the parent (which may use the sibling).
    write(&root, "src/facade/child.rs", "pub struct C;\n");
    write(
        &root,
        "src/facade/mod.rs",
        "mod child;\nmod other;\npub use child::C;\npub fn g() { other::o(C) }\n",
    );
    write(&root, "src/facade/other.rs", "pub fn o(_: super::C) {}\n");
    let report = check(&root, limits);
    assert_eq!(report.cycles.len(), 1, "{:?}", report.cycles);
    // A parent whose own code names what it re-exports imports the child: a circle.
    write(
        &root,
        "src/facade/child.rs",
        "use super::P;\npub struct C(pub P);\n",
    );
    write(
        &root,
        "src/facade/mod.rs",
        "mod child;\npub use child::C;\npub struct P;\npub fn h(_: C) {}\n",
    );
    let _ = fs::remove_file(root.join("src/facade/other.rs"));
    let report = check(&root, limits);
    assert_eq!(report.cycles.len(), 2, "{:?}", report.cycles);
    // The same parent using its child in its own code is a circle.
    write(
        &root,
        "src/facade/mod.rs",
        "mod child;\npub struct P;\npub fn h(_: child::C) {}\n",
    );
    let report = check(&root, limits);
    assert_eq!(report.cycles.len(), 2, "{:?}", report.cycles);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn a_declared_module_without_its_file_is_reported() {
    let root = scratch("missing");
    write(&root, "Cargo.toml", "[package]\nname = \"x\"\n");
    write(&root, "src/lib.rs", "mod gone;\n");
    let report = check(&root, Limits::default());
    assert_eq!(report.unreadable.len(), 1, "{:?}", report.unreadable);
    assert!(!report.is_clean());
    let _ = fs::remove_dir_all(&root);
}
