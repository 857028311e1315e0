//! The headline numbers of a figures run (docs/figures.md): p at 80 Hz, p at 15 Hz at small and
//! large A, the Table II row and the counter's error, as a markdown table (`DIR/headline.md`).

use std::collections::BTreeMap;

use granseg_figures::{FigureOutput, RunResult};

fn values<'a>(out: &'a FigureOutput, name: &str) -> Option<&'a [f64]> {
    out.array(name)?.f64s()
}

fn fmt(v: f64) -> String {
    if v.is_finite() { format!("{v:.2}") } else { "n/a".into() }
}

fn pm(m: f64, s: f64) -> String {
    if s.is_finite() { format!("{} ± {}", fmt(m), fmt(s)) } else { fmt(m) }
}

/// The markdown table; `outputs` by figure id (items not assembled are skipped).
pub fn table(outputs: &BTreeMap<&str, FigureOutput>, results: &BTreeMap<String, RunResult>) -> String {
    let mut rows: Vec<[String; 4]> = Vec::new();
    if let Some(f6) = outputs.get("fig06_amplitude") {
        for (f, label) in [("f80", "80 Hz"), ("f15", "15 Hz")] {
            let (Some(g), Some(a)) = (values(f6, &format!("{f}/gamma")), values(f6, &format!("{f}/amplitude"))) else {
                continue;
            };
            for (i, (g, a)) in g.iter().zip(a).enumerate() {
                let get = |n: &str| values(f6, &format!("{f}/{n}")).map_or(f64::NAN, |v| v[i]);
                rows.push([
                    format!("p, {label}, Γ {g}, A = {a:.2} d_L"),
                    pm(get("p_heights"), get("p_heights_std")),
                    pm(get("p_images"), get("p_images_std")),
                    match (f, *g) {
                        ("f80", _) => "BNE at every A (§V B)".into(),
                        (_, g) if g < 4.5 => "BNE (§V B)".into(),
                        (_, g) if g > 4.5 => "weak RBNE (§V B: Γ > 4 at 15 Hz)".into(),
                        _ => "crossover at Γ ≈ 4.5 (§V B)".into(),
                    },
                ]);
            }
        }
    }
    if let Some(t2) = outputs.get("tab2_temp_ratio")
        && let (Some(r), Some(bt), Some(md), Some(sd), Some(paper), Some(err)) = (
            values(t2, "diameter_ratio"),
            values(t2, "barrat_trizac"),
            values(t2, "md_horizontal"),
            values(t2, "md_horizontal_std"),
            values(t2, "md_paper"),
            values(t2, "md_paper_err"),
        )
    {
        for i in 0..r.len() {
            rows.push([
                format!("T_L/T_S, d_L/d_S = {} (Table II; Barrat–Trizac {})", r[i], fmt(bt[i])),
                pm(md[i], sd[i]),
                "—".into(),
                format!("{} ± {}", paper[i], err[i]),
            ]);
        }
    }
    // Pooled over views: Σ |found − visible| / Σ visible (a view with one visible large particle
    // and a few false detections would dominate a mean of ratios).
    let (mut wrong, mut visible, mut views) = (0.0, 0.0, 0);
    for r in results.values() {
        for view in ["top", "bottom"] {
            if let (Ok(e), Ok(v)) = (
                r.scalar(&format!("imaging/large_count_error_{view}")),
                r.scalar(&format!("imaging/visible_large_{view}")),
            ) && e.is_finite()
                && v > 0.0
            {
                wrong += e * v;
                visible += v;
                views += 1;
            }
        }
    }
    if visible > 0.0 {
        rows.push([
            format!("counter: large-particle count error, pooled over {views} views of final states"),
            "—".into(),
            format!("{:.1} % (Σ abs(found − visible) / Σ visible)", 100.0 * wrong / visible),
            "< 6 % (§IV A)".into(),
        ]);
    }
    let mut s = String::from(
        "| quantity | ours: height rule (p) or MD (T_L/T_S) | ours: synthetic images | paper |\n|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!("| {} | {} | {} | {} |\n", r[0], r[1], r[2], r[3]));
    }
    s
}
