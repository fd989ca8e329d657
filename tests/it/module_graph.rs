//! The top-level modules of src/ form a layered graph without cycles
//! (issue 11): ingest → align → geodesy → solve → stats → model → plot →
//! report, with `time` and `error` below all of them. The graph is read from
//! the source text: every `crate::X` path (and every name in a
//! `use crate::{X, Y::…}` group) outside comments is an edge from the module
//! the file belongs to, to `X`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without `//` comments (line and doc comments: doc links are
/// not dependencies). String literals holding `//` are rare enough in
/// src/ not to matter here, and could only hide an edge in that one line.
fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

fn ident_at(s: &str) -> String {
    s.trim_start()
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The top-level modules a source text refers to through `crate::`.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let mut rest = text;
    while let Some(i) = rest.find("crate::") {
        let after = &rest[i + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            // `use crate::{a, b::{c, d}, e}`: the first name of each entry at depth 0.
            let mut depth = 0;
            let mut start = true;
            for (k, ch) in group.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if start && !c.is_whitespace() => {
                        start = false;
                        let id = ident_at(&group[k..]);
                        if !id.is_empty() {
                            refs.insert(id);
                        }
                    }
                    _ => {}
                }
            }
        } else {
            let id = ident_at(after);
            if !id.is_empty() {
                refs.insert(id);
            }
        }
        rest = after;
    }
    refs
}

/// Top-level module → the other top-level modules it uses.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files_of: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if name == "lib" || name == "main" {
            continue;
        }
        let mut files = Vec::new();
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p);
        } else {
            continue;
        }
        files_of.entry(name).or_default().extend(files);
    }
    let tops: BTreeSet<String> = files_of.keys().cloned().collect();
    files_of
        .iter()
        .map(|(m, files)| {
            let mut deps = BTreeSet::new();
            for f in files {
                let text = strip_comments(&std::fs::read_to_string(f).unwrap());
                deps.extend(
                    crate_refs(&text)
                        .into_iter()
                        .filter(|d| d != m && tops.contains(d)),
                );
            }
            (m.clone(), deps)
        })
        .collect()
}

/// A cycle of the graph as a path `a → b → … → a`, if there is one.
fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for d in g.get(n).into_iter().flatten() {
            match state.get(d.as_str()).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|s| s == d).unwrap_or(0);
                    let mut c = stack[from..].to_vec();
                    c.push(d.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(d, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_parser_sees_paths_and_groups_but_not_comments() {
    let text = strip_comments(
        "use crate::{align::{self, Ping}, error::Result};\n\
         let x = crate::time::iso_utc(t); // crate::report::iso_utc\n\
         /// [`crate::plot`]\n",
    );
    let refs: Vec<String> = crate_refs(&text).into_iter().collect();
    assert_eq!(refs, ["align", "error", "time"]);
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    g.insert("c".to_string(), BTreeSet::new());
    assert_eq!(find_cycle(&g), None);
    g.get_mut("c").unwrap().insert("a".to_string());
    assert_eq!(find_cycle(&g).unwrap(), ["a", "b", "c", "a"]);
}

#[test]
fn top_level_modules_have_no_import_cycle() {
    let g = module_graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    assert!(g.contains_key("ingest") && g.contains_key("align") && g.contains_key("time"));
    if let Some(c) = find_cycle(&g) {
        panic!(
            "import cycle between top-level modules: {}\ngraph: {g:#?}",
            c.join(" → ")
        );
    }
    // The bottom layer depends on nothing else in the crate.
    assert!(g["time"].is_empty(), "time uses {:?}", g["time"]);
    assert!(!g["ingest"].contains("align"), "ingest must not use align");
    assert!(!g["align"].contains("report"), "align must not use report");
}
