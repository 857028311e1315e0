//! Tidy checks of the figures crate: the items listed in docs/figures.md are exactly the
//! registry's, in its order.

#[test]
fn docs_figures_md_lists_exactly_the_registry() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/figures.md");
    let text = std::fs::read_to_string(&path).unwrap();
    // Item rows of the table under "## Items" start with "| `ID` |".
    let section = text.split("## Items").nth(1).expect("docs/figures.md has a section `## Items`");
    let section = section.split("\n## ").next().unwrap();
    let listed: Vec<&str> =
        section.lines().filter_map(|l| l.strip_prefix("| `")).filter_map(|l| l.split('`').next()).collect();
    let registry: Vec<&str> = granseg_figures::all().iter().map(|f| f.id).collect();
    assert_eq!(listed, registry, "docs/figures.md `## Items` vs granseg_figures::all()");
}
