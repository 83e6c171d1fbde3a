//! The repository's structure, checked: the core's modules depend on each other one way only,
//! in the layers `ARCHITECTURE.md` draws; no two parts of one module form a cycle; and every
//! "DESIGN §…" cited in the sources is a section of `docs/DESIGN.md`.
//!
//! A dependency is a path `crate::<module>` (or `use crate::{…}` group, or `super::` from a
//! file inside a module) outside comments and outside the file's `#[cfg(test)]` part, the
//! same rule as `../shared/tools/module_cycles.py`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

mod common;

/// A source file of the core, as its module path (`["wavelet", "sphere"]`) and its code with
/// comments and the test part removed.
struct Source {
    path: PathBuf,
    module: Vec<String>,
    code: String,
}

fn core_sources() -> Vec<Source> {
    let src = common::root().join("core/src");
    common::files_with_ext(&src, "rs")
        .into_iter()
        .filter_map(|path| {
            let rel = path.strip_prefix(&src).ok()?.to_path_buf();
            let mut module: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            let last = module.pop()?;
            match last.as_str() {
                "lib.rs" if module.is_empty() => return None,
                "mod.rs" => {}
                other => module.push(other.trim_end_matches(".rs").to_owned()),
            }
            let text = std::fs::read_to_string(&path).ok()?;
            let code = strip_comments(text.split("#[cfg(test)]").next().unwrap_or(""));
            Some(Source { path, module, code })
        })
        .collect()
}

/// The text without `//` comments (line and doc comments), string contents kept.
fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|line| {
            let mut in_str = false;
            let b = line.as_bytes();
            let mut i = 0;
            while i < b.len() {
                match b[i] {
                    b'"' if i == 0 || b[i - 1] != b'\\' => in_str = !in_str,
                    b'/' if !in_str && b.get(i + 1) == Some(&b'/') => return &line[..i],
                    _ => {}
                }
                i += 1;
            }
            line
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The first path segments named after `prefix` (`crate::` or `super::`): `a` in `prefix a::…`
/// and every `a` in `prefix {a::…, b, …}`.
fn segments_after(code: &str, prefix: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices(prefix) {
        // `xsuper::` or `my_crate::` are other paths.
        if code[..i]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_alphanumeric() || c == '_')
        {
            continue;
        }
        let rest = &code[i + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0usize;
            let mut start = true;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if c.is_whitespace() => {}
                    _ if start && depth == 0 => {
                        out.push(ident(&group[j..]));
                        start = false;
                    }
                    _ => {}
                }
            }
        } else {
            out.push(ident(rest));
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// Edges between the core's top-level modules, each with one file that makes it.
fn top_level_edges(sources: &[Source]) -> BTreeMap<(String, String), PathBuf> {
    let tops: BTreeSet<String> = sources.iter().map(|s| s.module[0].clone()).collect();
    let mut edges = BTreeMap::new();
    for s in sources {
        for t in segments_after(&s.code, "crate::") {
            if tops.contains(&t) && t != s.module[0] {
                edges
                    .entry((s.module[0].clone(), t))
                    .or_insert_with(|| s.path.clone());
            }
        }
    }
    edges
}

/// The layers of `ARCHITECTURE.md`'s `layers` block, top first.
fn layers() -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(common::root().join("ARCHITECTURE.md"))
        .expect("ARCHITECTURE.md at the repository root");
    let start = text
        .find("```layers")
        .expect("ARCHITECTURE.md has a ```layers block");
    let body = &text[start + "```layers".len()..];
    let end = body.find("```").expect("the layers block is closed");
    body[..end]
        .lines()
        .map(|l| l.split_whitespace().map(str::to_owned).collect::<Vec<_>>())
        .filter(|l| !l.is_empty())
        .collect()
}

#[test]
fn core_modules_depend_only_on_lower_layers() {
    let sources = core_sources();
    let layers = layers();
    let n = layers.len();
    let rank: BTreeMap<&str, usize> = layers
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.iter().map(move |m| (m.as_str(), n - i)))
        .collect();
    let tops: BTreeSet<&str> = sources.iter().map(|s| s.module[0].as_str()).collect();
    let unlisted: Vec<&&str> = tops.iter().filter(|m| !rank.contains_key(**m)).collect();
    assert!(
        unlisted.is_empty(),
        "modules missing from ARCHITECTURE.md: {unlisted:?}"
    );
    let gone: Vec<&&str> = rank.keys().filter(|m| !tops.contains(**m)).collect();
    assert!(
        gone.is_empty(),
        "ARCHITECTURE.md lists modules that do not exist: {gone:?}"
    );
    let mut wrong = Vec::new();
    for ((from, to), file) in top_level_edges(&sources) {
        if rank[from.as_str()] <= rank[to.as_str()] {
            wrong.push(format!(
                "{from} -> {to} ({}): {to} is not below {from}",
                file.display()
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "upward or sideways uses:\n{}",
        wrong.join("\n")
    );
}

/// Strongly connected sets of more than one node (Tarjan).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on.insert(v);
        if let Some(ws) = s.edges.get(v) {
            for w in ws {
                if !s.index.contains_key(w.as_str()) {
                    visit(s, w);
                    let lw = s.low[w.as_str()];
                    let lv = s.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(lw);
                } else if s.on.contains(w.as_str()) {
                    let iw = s.index[w.as_str()];
                    let lv = s.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(iw);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                comp.push(w.to_owned());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    let nodes: BTreeSet<&str> = edges
        .iter()
        .flat_map(|(a, bs)| std::iter::once(a.as_str()).chain(bs.iter().map(String::as_str)))
        .collect();
    for v in nodes {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn the_cycle_finder_finds_a_planted_cycle() {
    let mut e: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d"), ("d", "e")] {
        e.entry(a.into()).or_default().insert(b.into());
    }
    assert_eq!(cycles(&e), vec![vec!["a", "b", "c"]]);
    e.get_mut("c").expect("c").remove("a");
    assert!(cycles(&e).is_empty());
    // The path reader sees single paths, `use` groups and nested groups.
    let code = "use crate::{io::Limits, spectrum::{A, B}, wavelet};\nlet x = crate::render::f();\nmy_crate::no;";
    assert_eq!(
        segments_after(code, "crate::"),
        vec!["io", "spectrum", "wavelet", "render"]
    );
    assert_eq!(strip_comments("a // crate::x\n\"//\" b"), "a \n\"//\" b");
}

#[test]
fn no_two_parts_of_one_core_module_form_a_cycle() {
    let sources = core_sources();
    // Edges between siblings `top::a -> top::b`, from `super::b` in a file of `top::a` and from
    // `crate::top::b` anywhere under `top::a`.
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let children: BTreeSet<(String, String)> = sources
        .iter()
        .filter(|s| s.module.len() >= 2)
        .map(|s| (s.module[0].clone(), s.module[1].clone()))
        .collect();
    for s in sources.iter().filter(|s| s.module.len() >= 2) {
        let (top, part) = (&s.module[0], &s.module[1]);
        let mut targets = Vec::new();
        if s.module.len() == 2 {
            targets.extend(segments_after(&s.code, "super::"));
        } else {
            targets.extend(segments_after(&s.code, "super::super::"));
        }
        targets.extend(segments_after(&s.code, &format!("crate::{top}::")));
        for t in targets {
            if &t != part && children.contains(&(top.clone(), t.clone())) {
                edges
                    .entry(format!("{top}::{part}"))
                    .or_default()
                    .insert(format!("{top}::{t}"));
            }
        }
    }
    let found = cycles(&edges);
    assert!(found.is_empty(), "cycles inside core modules: {found:?}");
}

/// Every file of the repository's own sources and documents.
fn repository_texts() -> Vec<PathBuf> {
    let root = common::root();
    let mut files = Vec::new();
    for dir in [
        "core",
        "app",
        "tests",
        "tools",
        "docs",
        "src",
        "fuzz/fuzz_targets",
    ] {
        for ext in ["rs", "md", "py", "sh"] {
            files.extend(common::files_with_ext(&root.join(dir), ext));
        }
    }
    for f in ["README.md", "ARCHITECTURE.md"] {
        files.push(root.join(f));
    }
    files.retain(|p| !p.components().any(|c| c.as_os_str() == "target"));
    files
}

/// The section numbers cited after `DESIGN §`, `DESIGN ` or `DESIGN.md` `§` (a range `3.3–3.4`
/// gives both ends).
fn citations(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for marker in ["DESIGN §", "DESIGN.md` §", "DESIGN.md §", "DESIGN "] {
        for (i, _) in text.match_indices(marker) {
            let rest = &text[i + marker.len()..];
            let take = |s: &str| -> String {
                let n: String = s
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '.')
                    .collect();
                n.trim_end_matches('.').to_owned()
            };
            let first = take(rest);
            if first.is_empty() || !first.starts_with(|c: char| c.is_ascii_digit()) {
                continue;
            }
            let after = &rest[first.len()..];
            if let Some(second) = after.strip_prefix('–').or_else(|| after.strip_prefix('-')) {
                let second = take(second);
                if second.starts_with(|c: char| c.is_ascii_digit()) {
                    out.push(second);
                }
            }
            out.push(first);
        }
    }
    out
}

#[test]
fn every_design_citation_is_a_section_of_docs_design() {
    let design = std::fs::read_to_string(common::root().join("docs/DESIGN.md"))
        .expect("docs/DESIGN.md in the repository");
    let sections: BTreeSet<String> = design
        .lines()
        .filter(|l| l.starts_with('#'))
        .filter_map(|l| l.trim_start_matches('#').split_whitespace().next())
        .map(str::to_owned)
        .collect();
    let this_file = Path::new(file!()).file_name().expect("a file name");
    let mut missing = Vec::new();
    let mut seen = 0;
    for f in repository_texts() {
        if f.file_name() == Some(this_file) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            for c in citations(line) {
                seen += 1;
                if !sections.contains(&c) {
                    missing.push(format!("{}:{}: §{c}", f.display(), n + 1));
                }
            }
        }
    }
    assert!(
        seen >= 20,
        "only {seen} citations found: is the search broken?"
    );
    assert!(
        missing.is_empty(),
        "citations with no section in docs/DESIGN.md:\n{}",
        missing.join("\n")
    );
    assert_eq!(
        citations("see DESIGN §3.3–3.4 and DESIGN 2."),
        ["3.4", "3.3", "2"]
    );
}
