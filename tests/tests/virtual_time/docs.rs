//! The README is for users: at most 200 lines, no dated figure in it, and every file and heading
//! it or a doc links exists in the repository (a clone without `../shared` is complete).

use std::path::{Path, PathBuf};

/// Markdown links `](target)`, local ones only: `(path, anchor)`.
fn links(text: &str) -> Vec<(String, Option<String>)> {
    text.split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .filter(|t| !t.is_empty() && !t.starts_with("http") && !t.starts_with("mailto:"))
        .map(|t| match t.split_once('#') {
            Some((p, a)) => (p.to_string(), Some(a.to_string())),
            None => (t.to_string(), None),
        })
        .collect()
}

/// GitHub's anchor of a heading: lower case, spaces to `-`, punctuation but `-` and `_` dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(text: &str) -> Vec<String> {
    let mut in_code = false;
    let mut out = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        }
        if !in_code && l.starts_with('#') {
            out.push(slug(l.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn the_readme_is_short_and_every_link_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let n = readme.lines().count();
    assert!(n <= 200, "README.md has {n} lines");
    assert!(!readme.contains("../shared"), "the README points outside the clone");
    let dated: Vec<&str> = readme
        .lines()
        .filter(|l| {
            l.as_bytes().windows(10).any(|w| {
                w[4] == b'-'
                    && w[7] == b'-'
                    && w.iter().enumerate().all(|(i, c)| i == 4 || i == 7 || c.is_ascii_digit())
            })
        })
        .collect();
    assert!(dated.is_empty(), "dated lines in the README: {dated:?}");
    let mut files: Vec<PathBuf> = vec![root.join("README.md")];
    for dir in ["docs", "deploy", "sim-mujoco", "vendor"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
    }
    let mut checked = 0;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (l, anchor) in links(&text) {
            let target = if l.is_empty() { file.clone() } else { file.parent().unwrap().join(&l) };
            assert!(target.exists(), "{} links {l}, which is not in the repository", file.display());
            if let (Some(a), true) = (anchor, target.extension().is_some_and(|x| x == "md")) {
                let there = anchors(&std::fs::read_to_string(&target).unwrap());
                assert!(there.contains(&a), "{} links {l}#{a}: no such heading there", file.display());
            }
            checked += 1;
        }
    }
    assert!(checked >= 11, "{checked} links checked");
    assert!(root.join("docs/method.md").exists());
}

#[test]
fn a_heading_becomes_githubs_anchor() {
    assert_eq!(slug(" Arms it did not write (issue 38)"), "arms-it-did-not-write-issue-38");
    assert_eq!(
        slug("ros2_control: a station's arm over rmw_zenoh (issue 38)"),
        "ros2_control-a-stations-arm-over-rmw_zenoh-issue-38"
    );
    assert_eq!(
        links("see [a](b.md#c) and [d](https://x) and [e](#f)"),
        [("b.md".to_string(), Some("c".to_string())), (String::new(), Some("f".to_string()))]
    );
}
