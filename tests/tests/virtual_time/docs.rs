//! The README is for users: at most about 300 lines, and every file it or a doc links exists in
//! the repository (a clone without `../shared` is complete).

use std::path::Path;

fn links(text: &str) -> Vec<String> {
    // markdown links `](target)`, local ones only
    text.split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .map(|t| t.split('#').next().unwrap_or(t).to_string())
        .filter(|t| !t.is_empty() && !t.starts_with("http"))
        .collect()
}

#[test]
fn the_readme_is_short_and_every_link_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let n = readme.lines().count();
    assert!(n <= 300, "README.md has {n} lines");
    assert!(!readme.contains("../shared"), "the README points outside the clone");
    let mut docs = vec![(root.join("README.md"), readme)];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            let t = std::fs::read_to_string(&p).unwrap();
            docs.push((p, t));
        }
    }
    let mut checked = 0;
    for (file, text) in &docs {
        for l in links(text) {
            let target = file.parent().unwrap().join(&l);
            assert!(target.exists(), "{} links {l}, which is not in the repository", file.display());
            checked += 1;
        }
    }
    assert!(checked >= 11, "{checked} links checked");
    assert!(root.join("docs/method.md").exists());
}
