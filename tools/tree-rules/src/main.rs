//! `tree-rules [ROOT] [--file-lines N] [--function-lines N]`: prints the files and
//! functions over the limits (500 and 100 lines) and the import circles under ROOT (the
//! current folder by default); exits 1 if there is any, 0 if the tree keeps the rules.

use anyhow::{Context, bail};
use std::path::PathBuf;
use tree_rules::{Limits, Report, check};

fn main() -> anyhow::Result<()> {
    let mut root = PathBuf::from(".");
    let mut limits = Limits::default();
    let mut arguments = std::env::args().skip(1);
    while let Some(argument) = arguments.next() {
        let mut number = |flag: &str| -> anyhow::Result<usize> {
            let value = arguments
                .next()
                .with_context(|| format!("{flag} needs a number of lines"))?;
            value
                .parse()
                .with_context(|| format!("{flag} {value}: not a whole number of lines"))
        };
        match argument.as_str() {
            "--file-lines" => limits.file_lines = number("--file-lines")?,
            "--function-lines" => limits.function_lines = number("--function-lines")?,
            flag if flag.starts_with('-') => {
                bail!(
                    "unknown option {flag}; usage: tree-rules [ROOT] [--file-lines N] [--function-lines N]"
                )
            }
            path => root = PathBuf::from(path),
        }
    }
    let report = check(&root, limits);
    print(&report, limits);
    if !report.is_clean() {
        std::process::exit(1);
    }
    Ok(())
}

fn print(report: &Report, limits: Limits) {
    println!(
        "files over {} lines: {}",
        limits.file_lines,
        report.long_files.len()
    );
    for (file, lines) in &report.long_files {
        println!("  {:>5}  {}", lines, file.display());
    }
    println!(
        "functions over {} lines: {}",
        limits.function_lines,
        report.long_functions.len()
    );
    for function in &report.long_functions {
        println!(
            "  {:>5}  {}:{}  {}",
            function.lines,
            function.file.display(),
            function.line,
            function.name
        );
    }
    println!("import circles: {}", report.cycles.len());
    for circle in &report.cycles {
        let names: Vec<String> = circle.iter().map(|p| p.display().to_string()).collect();
        println!("  {}", names.join(" <-> "));
        for (from, line, to, written) in &report.cycle_imports {
            if circle.contains(from) {
                println!(
                    "      {}:{line} uses {} ({written})",
                    from.display(),
                    to.display()
                );
            }
        }
    }
    for (file, why) in &report.unreadable {
        println!("unreadable: {}: {why}", file.display());
    }
}
