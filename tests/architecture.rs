//! The house rules of the source tree (docs/architecture.md), checked on the files themselves:
//!
//! - imports go one way: every `crate::`, `super::` (and, in the binary, `sdfmarch::`) path of a
//!   source file names a module of a lower layer than the file's own, or its own top-level
//!   module ([`LAYERS`]); every top-level module has a layer; the reports reach the backends
//!   through `render` only ([`BYPASSES`]);
//! - no import cycle between folders (a file's folder is its directory under `src/`, a top-level
//!   file is a folder of its own; a folder and its own subfolders are one module tree, so their
//!   imports of each other do not count);
//! - no source file over [`MAX_FILE_LINES`] lines, no function over [`MAX_FN_LINES`].
//!
//! Paths are read from the code with comments and string literals blanked out, so doc links and
//! messages do not count; `use` groups (`use crate::{a, b::{c, d}}`) count for each member.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first: a module may import from a lower layer only (and from itself).
/// Modules on one layer do not import each other. `oracle` may not exist yet (another branch).
/// `main` is the binary's root (`src/main.rs`), `cli` its commands; `(root)` is what `src/lib.rs`
/// itself defines (the curated re-exports; `Precision` is in `precision`).
const LAYERS: &[&[&str]] = &[
    &["(root)", "fnv", "precision", "rng", "files"],
    &["scene", "frame"],
    &["plan", "oracle", "abi"],
    &["cpu", "codegen"],
    &["gpu"],
    &["render"],
    &["report", "testing"],
    &["cli"],
    &["main"],
];

/// Modules a module may not import although they are lower: the reports reach the backends
/// through `render` only.
const BYPASSES: &[(&str, &[&str])] = &[("report", &["cpu", "codegen", "gpu", "abi"])];

/// Longest source file (Rust, GLSL), in lines.
const MAX_FILE_LINES: usize = 800;

/// Longest function, in lines from its `fn` line to its closing brace.
const MAX_FN_LINES: usize = 120;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files under `dir` whose name ends with one of `exts`, sorted.
fn files(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p, exts));
        } else if exts.iter().any(|x| p.to_string_lossy().ends_with(x)) {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The source with comments, string and character literals replaced by spaces (line breaks
/// kept, so line numbers stay right).
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let blank = |out: &mut Vec<u8>, s: &[u8]| {
        out.extend(s.iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }));
    };
    while i < b.len() {
        let rest = &b[i..];
        let ident_before = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let end = if rest.starts_with(b"//") {
            rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len())
        } else if rest.starts_with(b"/*") {
            block_comment_len(rest)
        } else if !ident_before && (rest.starts_with(b"r\"") || rest.starts_with(b"r#")) {
            raw_string_len(rest).unwrap_or(1)
        } else if !ident_before && rest.starts_with(b"br") {
            raw_string_len(&rest[1..]).map_or(1, |n| n + 1)
        } else if rest[0] == b'"' {
            string_len(rest)
        } else if rest[0] == b'\'' {
            char_len(rest).unwrap_or(1)
        } else {
            out.push(rest[0]);
            i += 1;
            continue;
        };
        if end <= 1 && !(rest[0] == b'"' || rest.starts_with(b"//")) {
            out.push(rest[0]);
            i += 1;
            continue;
        }
        blank(&mut out, &rest[..end]);
        i += end;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn block_comment_len(s: &[u8]) -> usize {
    let (mut depth, mut i) = (0, 0);
    while i < s.len() {
        if s[i..].starts_with(b"/*") {
            depth += 1;
            i += 2;
        } else if s[i..].starts_with(b"*/") {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            i += 1;
        }
    }
    s.len()
}

/// Length of `r"…"`, `r#"…"#`, …; `None` when `s` is no raw string.
fn raw_string_len(s: &[u8]) -> Option<usize> {
    let hashes = s[1..].iter().take_while(|&&c| c == b'#').count();
    if s.get(1 + hashes) != Some(&b'"') {
        return None;
    }
    let body = 2 + hashes;
    let mut close = vec![b'"'];
    close.extend(std::iter::repeat_n(b'#', hashes));
    let at = s[body..].windows(close.len()).position(|w| w == close)?;
    Some(body + at + close.len())
}

fn string_len(s: &[u8]) -> usize {
    let mut i = 1;
    while i < s.len() {
        match s[i] {
            b'\\' => i += 2,
            b'"' => return i + 1,
            _ => i += 1,
        }
    }
    s.len()
}

/// Length of a character literal (`'a'`, `'\n'`, `'\u{..}'`, `'é'`); `None` for a lifetime.
fn char_len(s: &[u8]) -> Option<usize> {
    if s.get(1) == Some(&b'\\') {
        let close = s[2..].iter().take(10).position(|&c| c == b'\'')?;
        return Some(close + 3);
    }
    let ch = std::str::from_utf8(&s[1..s.len().min(5)])
        .ok()
        .or_else(|| std::str::from_utf8(&s[1..s.len().min(4)]).ok())
        .or_else(|| std::str::from_utf8(&s[1..s.len().min(3)]).ok())?
        .chars()
        .next()?;
    let n = ch.len_utf8();
    (s.get(1 + n) == Some(&b'\'')).then_some(n + 2)
}

/// A source file as a module: its path of module names (`src/report/tradeoff/run.rs` is
/// `[report, tradeoff, run]`, `mod.rs` names its folder), whether it belongs to the binary.
struct Module {
    file: String,
    names: Vec<String>,
    binary: bool,
}

fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap();
    let mut names: Vec<String> = rel
        .with_extension("")
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    if matches!(
        names.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        names.pop();
    }
    let first = rel.iter().next().unwrap().to_string_lossy();
    Module {
        file: format!("src/{}", rel.display()),
        names,
        binary: first == "main.rs" || first == "cli",
    }
}

/// Every path a file names: (line, absolute module path, into the binary's crate).
fn paths(m: &Module, code: &str) -> Vec<(usize, Vec<String>, bool)> {
    let inline = inline_modules(code);
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(at) = find_path_start(&code[from..]).map(|a| a + from) {
        let (expanded, used) = expand(&code[at..]);
        // `super::` inside an inline `mod tests { .. }` names the file's own module first.
        let nested = inline.iter().filter(|(a, b)| *a < at && at < *b).count();
        let line = line_of(code, at);
        for p in expanded {
            if let Some(r) = resolve(m, &p, nested) {
                out.push((line, r.0, r.1));
            }
        }
        from = at + used.max(1);
    }
    out
}

/// 1-based line of a byte offset.
fn line_of(code: &str, at: usize) -> usize {
    code[..at].bytes().filter(|&c| c == b'\n').count() + 1
}

/// The byte ranges of the inline modules (`mod name { .. }`) of a source.
fn inline_modules(code: &str) -> Vec<(usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for (at, _) in code.match_indices("mod ") {
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let rest = code[at + 4..].trim_start();
        let name_len = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if name_len == 0 || !rest[name_len..].trim_start().starts_with('{') {
            continue;
        }
        let open = at + 4 + (code[at + 4..].len() - rest.len()) + name_len;
        let open = open + code[open..].find('{').unwrap_or(0);
        out.push((open, matching_brace(b, open)));
    }
    out
}

/// The offset of the `}` that closes the `{` at `open` (the end when none does).
fn matching_brace(b: &[u8], open: usize) -> usize {
    let mut depth = 0;
    for (k, &c) in b.iter().enumerate().skip(open) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return k;
                }
            }
            _ => {}
        }
    }
    b.len().saturating_sub(1)
}

fn find_path_start(s: &str) -> Option<usize> {
    ["crate::", "super::", "sdfmarch::"]
        .iter()
        .filter_map(|k| {
            s.match_indices(k)
                .find(|(i, _)| {
                    *i == 0
                        || !s.as_bytes()[i - 1].is_ascii_alphanumeric()
                            && s.as_bytes()[i - 1] != b'_'
                })
                .map(|(i, _)| i)
        })
        .min()
}

/// The paths of one path expression, `use` groups expanded: `crate::{a, b::{c}}` gives
/// `crate::a`, `crate::b::c`; with the bytes read.
fn expand(s: &str) -> (Vec<String>, usize) {
    let mut prefix = String::new();
    let mut i = 0;
    let b = s.as_bytes();
    while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b':') {
        prefix.push(b[i] as char);
        i += 1;
    }
    let rest = s[i..].trim_start();
    if !prefix.ends_with("::") || !rest.starts_with('{') {
        return (vec![prefix.trim_end_matches(':').to_string()], i);
    }
    let skipped = s.len() - rest.len();
    let mut depth = 0;
    let mut end = rest.len();
    let mut parts = Vec::new();
    let mut start = 1;
    for (k, c) in rest.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    parts.push(&rest[start..k]);
                    end = k + 1;
                    break;
                }
            }
            ',' if depth == 1 => {
                parts.push(&rest[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for p in parts.iter().map(|p| p.trim()).filter(|p| !p.is_empty()) {
        for e in expand(p).0 {
            out.push(format!("{prefix}{e}"));
        }
    }
    (out, skipped + end)
}

/// `crate::a::b`, `super::x` (relative to the file) or `sdfmarch::a` as an absolute module path,
/// and whether it is in the binary's crate.
fn resolve(m: &Module, path: &str, nested: usize) -> Option<(Vec<String>, bool)> {
    let mut parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
    let (mut base, binary) = match parts.first().copied()? {
        "crate" => (Vec::new(), m.binary),
        "sdfmarch" => (Vec::new(), false),
        "super" => (m.names.clone(), m.binary),
        _ => return None,
    };
    if parts[0] == "super" {
        let mut inline = nested;
        while parts.first() == Some(&"super") {
            if inline > 0 {
                inline -= 1;
            } else {
                base.pop()?;
            }
            parts.remove(0);
        }
    } else {
        parts.remove(0);
    }
    base.extend(parts.iter().map(|s| s.to_string()));
    Some((base, binary))
}

/// The top-level module (layer entry) of a module path; a name `src/lib.rs` re-exports counts
/// as the module it comes from.
fn top(path: &[String], binary: bool, src: &Path) -> String {
    match path.first() {
        Some(f) if binary && f == "cli" => "cli".into(),
        _ if binary => "main".into(),
        Some(f) if src.join(f).is_dir() || src.join(format!("{f}.rs")).is_file() => f.clone(),
        Some(f) => root_reexports(src)
            .get(f)
            .cloned()
            .unwrap_or_else(|| "(root)".into()),
        None => "(root)".into(),
    }
}

/// The names `src/lib.rs` re-exports (`pub use module::…::Name`), with their module.
fn root_reexports(src: &Path) -> &'static BTreeMap<String, String> {
    static MAP: std::sync::OnceLock<BTreeMap<String, String>> = std::sync::OnceLock::new();
    MAP.get_or_init(|| {
        let code = code_only(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
        let mut map = BTreeMap::new();
        for (at, _) in code.match_indices("pub use ") {
            for p in expand(&code[at + 8..]).0 {
                let parts: Vec<&str> = p.split("::").collect();
                if let (Some(m), Some(name)) = (parts.first(), parts.last()) {
                    map.insert(name.to_string(), m.to_string());
                }
            }
        }
        map
    })
}

/// The folder of a module path: its longest prefix that is a directory under `src`, else its
/// top-level module.
fn folder(path: &[String], binary: bool, src: &Path) -> String {
    let t = top(path, binary, src);
    if t == "(root)" || t == "main" {
        return t;
    }
    let mut best = t;
    for k in 2..=path.len() {
        if src.join(path[..k].join("/")).is_dir() {
            best = path[..k].join("/");
        }
    }
    best
}

fn layer(name: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&name))
}

#[test]
fn imports_go_down_the_layers_only() {
    let src = root().join("src");
    let mut bad = Vec::new();
    let mut tops = BTreeSet::new();
    for f in files(&src, &[".rs"]) {
        let m = module_of(&src, &f);
        let own = top(&m.names, m.binary, &src);
        tops.insert(own.clone());
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        for (line, path, binary) in paths(&m, &code) {
            let to = top(&path, binary, &src);
            if to == own {
                continue;
            }
            let bypass = BYPASSES
                .iter()
                .any(|(from, not)| *from == own && not.contains(&to.as_str()));
            match (layer(&own), layer(&to)) {
                (Some(_), Some(_)) if bypass => bad.push(format!(
                    "{}:{line}: {own} imports {} from {to}: it goes through render instead",
                    m.file,
                    path.join("::")
                )),
                (Some(a), Some(b)) if b < a => {}
                (Some(a), Some(b)) => bad.push(format!(
                    "{}:{line}: {own} (layer {a}) imports {} from {to} (layer {b}): only lower \
                     layers may be imported",
                    m.file,
                    path.join("::")
                )),
                _ => {}
            }
        }
    }
    for t in &tops {
        if layer(t).is_none() {
            bad.push(format!(
                "src/{t}: a top-level module without a layer: add it to LAYERS in \
                 tests/architecture.rs and to docs/architecture.md"
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "{} bad imports:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn no_import_cycle_between_folders() {
    let src = root().join("src");
    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for f in files(&src, &[".rs"]) {
        let m = module_of(&src, &f);
        let dir = f.parent().unwrap();
        let own = if dir == src {
            folder(&m.names, m.binary, &src)
        } else {
            let rel = dir
                .strip_prefix(&src)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if m.binary {
                top(&m.names, true, &src)
            } else {
                rel
            }
        };
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        for (line, path, binary) in paths(&m, &code) {
            let to = folder(&path, binary, &src);
            // A folder and its subfolders are one module tree: their imports both ways are
            // not a cycle between folders (siblings and unrelated folders are).
            if to != own && !nested(&own, &to) {
                graph
                    .entry(own.clone())
                    .or_default()
                    .entry(to)
                    .or_insert_with(|| format!("{}:{line}", m.file));
            }
        }
    }
    let cycles = cycles(&graph);
    assert!(
        cycles.is_empty(),
        "import cycles between folders (each edge with the first file that makes it):\n{}",
        cycles.join("\n")
    );
}

/// True when one folder lies inside the other (`codegen` and `codegen/map`).
fn nested(a: &str, b: &str) -> bool {
    let inside = |x: &str, y: &str| x.strip_prefix(y).is_some_and(|r| r.starts_with('/'));
    inside(a, b) || inside(b, a)
}

/// Every cycle found by a depth-first search, as `a -> b (file:line) -> … -> a`.
fn cycles(graph: &BTreeMap<String, BTreeMap<String, String>>) -> Vec<String> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeMap<String, String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        out: &mut Vec<String>,
    ) {
        if let Some(at) = stack.iter().position(|s| s == n) {
            let mut ring: Vec<String> = stack[at..].to_vec();
            ring.push(n.to_string());
            let described: Vec<String> = ring
                .windows(2)
                .map(|w| format!("{} -> {} ({})", w[0], w[1], graph[&w[0]][&w[1]]))
                .collect();
            out.push(described.join(", "));
            return;
        }
        if !done.insert(n.to_string()) {
            return;
        }
        stack.push(n.to_string());
        for next in graph.get(n).into_iter().flat_map(|e| e.keys()) {
            visit(next, graph, stack, done, out);
        }
        stack.pop();
    }
    let mut out = Vec::new();
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        visit(n, graph, &mut Vec::new(), &mut done, &mut out);
    }
    out
}

#[test]
fn no_source_file_is_over_the_limit() {
    let r = root();
    let mut all = Vec::new();
    for dir in ["src", "tests", "examples", "shaders"] {
        all.extend(files(&r.join(dir), &[".rs", ".glsl", ".comp"]));
    }
    all.push(r.join("build.rs"));
    let long: Vec<String> = all
        .iter()
        .map(|f| (f, std::fs::read_to_string(f).unwrap().lines().count()))
        .filter(|(_, n)| *n > MAX_FILE_LINES)
        .map(|(f, n)| {
            let name = f.strip_prefix(&r).unwrap().display();
            format!(
                "{name}: {n} lines, {} over {MAX_FILE_LINES}",
                n - MAX_FILE_LINES
            )
        })
        .collect();
    assert!(long.is_empty(), "files too long:\n{}", long.join("\n"));
}

/// Every function of a source (blanked by [`code_only`]): (name, first line, lines).
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for (at, _) in code.match_indices("fn ") {
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let name: String = code[at + 3..]
            .trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body starts at the first `{` outside brackets; a `;` first means no body.
        let mut depth = 0i32;
        let mut open = None;
        for (k, &c) in b.iter().enumerate().skip(at) {
            match c {
                b'(' | b'[' | b'<' => depth += 1,
                b')' | b']' => depth -= 1,
                b'>' if k > 0 && b[k - 1] != b'-' && b[k - 1] != b'=' => depth -= 1,
                b';' if depth <= 0 => break,
                b'{' if depth <= 0 => {
                    open = Some(k);
                    break;
                }
                _ => {}
            }
        }
        let Some(open) = open else { continue };
        let close = matching_brace(b, open);
        let first = line_of(code, at);
        out.push((name, first, line_of(code, close) + 1 - first));
    }
    out
}

#[test]
fn no_function_is_over_the_limit() {
    let r = root();
    let mut all = Vec::new();
    for dir in ["src", "tests", "examples"] {
        all.extend(files(&r.join(dir), &[".rs"]));
    }
    all.push(r.join("build.rs"));
    let mut long = Vec::new();
    for f in &all {
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        for (name, line, n) in functions(&code) {
            if n > MAX_FN_LINES {
                let file = f.strip_prefix(&r).unwrap().display();
                long.push(format!(
                    "{file}:{line}: fn {name}: {n} lines, {} over {MAX_FN_LINES}",
                    n - MAX_FN_LINES
                ));
            }
        }
    }
    assert!(long.is_empty(), "functions too long:\n{}", long.join("\n"));
}

#[test]
fn the_checks_read_paths_groups_and_sizes_right() {
    // The readers themselves, on made-up code: a test that cannot fail proves nothing.
    let code = code_only(
        "use crate::{a::X, b::{c, d::Y}};\n// crate::commented\nlet s = \"crate::quoted\";\n\
         fn f() {\n    super::g();\n}\nfn decl();\nlet c = '{';\nmod tests {\n    use super::*;\n}\n",
    );
    let m = Module {
        file: "src/p/q.rs".into(),
        names: vec!["p".into(), "q".into()],
        binary: false,
    };
    let found: Vec<String> = paths(&m, &code)
        .into_iter()
        .map(|(_, p, _)| p.join("::"))
        .collect();
    assert_eq!(found, ["a::X", "b::c", "b::d::Y", "p::g", "p::q"]);
    let fns = functions(&code);
    assert_eq!(fns, [("f".to_string(), 4, 3)]);
    let mut g: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    g.entry("a".into())
        .or_default()
        .insert("b".into(), "x:1".into());
    assert!(cycles(&g).is_empty());
    g.entry("b".into())
        .or_default()
        .insert("a".into(), "y:2".into());
    assert_eq!(cycles(&g), ["a -> b (x:1), b -> a (y:2)"]);
    assert!(layer("plan") < layer("cpu") && layer("frame") < layer("gpu"));
    assert!(layer("oracle") == layer("plan") && layer("cli") < layer("main"));
    assert!(nested("codegen", "codegen/map") && nested("report/bench", "report"));
    assert!(!nested("report/bench", "report/bench2") && !nested("cpu", "codegen"));
    // A name the crate root re-exports is its module's, not the root's.
    let src = root().join("src");
    assert_eq!(top(&["VulkanRenderer".into()], false, &src), "render");
    assert_eq!(top(&["Precision".into()], false, &src), "precision");
}
