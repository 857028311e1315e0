//! The quick validation set (`cargo xtask validate --quality quick`) as a test: every check must
//! pass, except the known failures listed here with their reason (printed, and documented in
//! docs/validation.md); a known failure that starts passing is reported so the list shrinks.

use granseg_tests::validation::{self, Quality};

/// Checks of the quick set that fail for a reason under investigation (quantity → reason).
const KNOWN_FAILURES: &[(&str, &str)] = &[];

#[test]
fn quick_validation_set_passes() {
    let groups = validation::run(Quality::Quick, None, &mut |g| {
        eprintln!("{}: {} checks in {:.1} s", g.name, g.checks.len(), g.seconds);
    })
    .expect("validation runs complete");
    let mut unexpected = Vec::new();
    for c in groups.iter().flat_map(|g| &g.checks) {
        let known = KNOWN_FAILURES.iter().find(|(q, _)| *q == c.quantity);
        match (c.passed(), known) {
            (true, Some(_)) => eprintln!("known failure now passes, remove it from KNOWN_FAILURES: {}", c.quantity),
            (false, Some((_, why))) => eprintln!(
                "known failure: {}: {} ± {} vs {} ({why})",
                c.quantity, c.measured.mean, c.measured.sigma, c.expected
            ),
            (false, None) => unexpected.push(format!(
                "{}: measured {} ± {}, expected {} ({}), rule {}",
                c.quantity,
                c.measured.mean,
                c.measured.sigma,
                c.expected,
                c.source,
                c.rule()
            )),
            (true, None) => {}
        }
    }
    assert!(unexpected.is_empty(), "failed checks:\n{}", unexpected.join("\n"));
}
