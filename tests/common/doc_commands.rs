//! The `sdfmarch ...` commands shown in README.md and docs/*.md: every line of a fenced block
//! that starts with `sdfmarch ` or `$ sdfmarch ` (continuation lines ending in `\` joined, a
//! trailing `# comment` dropped), except synopses (a line with `[`, `|`, `...` or `<`, or a
//! shell variable). Shared by the binary's parse test (src/main.rs) and tests/doc_commands.rs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The languages of the fenced blocks whose lines are commands.
const SHELL: [&str; 6] = ["", "sh", "bash", "console", "shell", "text"];

/// One shown command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DocCommand {
    /// `README.md:12` or `docs/compare.md:40`.
    pub place: String,
    /// The words after `sdfmarch`.
    pub args: Vec<String>,
    /// Whether the block shows it failing (the next line starts with `error:`).
    pub fails: bool,
}

/// The documentation files: README.md and docs/*.md, sorted.
pub fn doc_files(root: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    files.sort();
    files.insert(0, root.join("README.md"));
    files
}

/// Every shown command of the documentation under `root`.
pub fn doc_commands(root: &Path) -> Vec<DocCommand> {
    let mut out = Vec::new();
    for file in doc_files(root) {
        let text = std::fs::read_to_string(&file).expect("a readable doc");
        let name = file
            .strip_prefix(root)
            .unwrap_or(&file)
            .display()
            .to_string();
        out.extend(commands_in(&name, &text));
    }
    out
}

/// The shown commands of one Markdown text.
pub fn commands_in(name: &str, text: &str) -> Vec<DocCommand> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    // `None` outside a fenced block, else whether the block is a shell or output block.
    let mut block: Option<bool> = None;
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        i += 1;
        if let Some(lang) = line.strip_prefix("```") {
            // Shell and output blocks only (a TOML `sdfmarch = ...` line is no command).
            block = match block {
                Some(_) => None,
                None => Some(SHELL.contains(&lang.trim())),
            };
            continue;
        }
        let Some(rest) = (block == Some(true))
            .then(|| line.strip_prefix("$ ").unwrap_or(line))
            .and_then(|l| l.strip_prefix("sdfmarch "))
        else {
            continue;
        };
        let start = i;
        let mut cmd = rest.to_string();
        while cmd.ends_with('\\') && i < lines.len() {
            cmd.pop();
            cmd.push(' ');
            cmd.push_str(lines[i].trim());
            i += 1;
        }
        if let Some(at) = cmd.find(" #") {
            cmd.truncate(at);
        }
        if ["[", "|", "...", "<", "$"].iter().any(|s| cmd.contains(s)) {
            continue;
        }
        let fails = lines.get(i).is_some_and(|l| l.trim().starts_with("error:"));
        out.push(DocCommand {
            place: format!("{name}:{start}"),
            args: cmd
                .split_whitespace()
                .map(|w| w.trim_matches(['\'', '"']).to_string())
                .collect(),
            fails,
        });
    }
    out
}
