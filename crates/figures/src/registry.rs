//! The registry: every figure and table of the paper in the paper's order (the list `items`
//! defines), found by id.

use crate::error::{Error, Result};
pub use crate::figure::{Context, Figure, assemble};
use crate::items;

/// Every figure and table of the paper, in order.
pub fn all() -> &'static [Figure] {
    items::FIGURES
}

/// The figure with this id.
pub fn find(id: &str) -> Result<&'static Figure> {
    all().iter().find(|f| f.id == id).ok_or_else(|| Error::UnknownFigure(id.to_owned()))
}

/// The figures with these ids (surrounding spaces ignored), or every figure for none.
pub fn select(ids: &[String]) -> Result<Vec<&'static Figure>> {
    if ids.is_empty() {
        return Ok(all().iter().collect());
    }
    ids.iter().map(|id| find(id.trim())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::Quality;

    #[test]
    fn seventeen_items_with_distinct_ids_in_the_specs_order() {
        let ids: Vec<&str> = all().iter().map(|f| f.id).collect();
        assert_eq!(
            ids,
            [
                "fig01_setup",
                "fig02_high_speed",
                "fig03_repro",
                "fig04_relax",
                "fig05_driving",
                "fig06_amplitude",
                "fig07_convection_md",
                "fig08_conv_walls",
                "fig09_gran_temp",
                "fig10_diameter_ratio",
                "fig11_dr_md",
                "tab2_temp_ratio",
                "fig12_dr_conv",
                "fig13_volume_ratio",
                "fig14_msd",
                "fig15_layer_depth",
                "tab1_mechanisms"
            ]
        );
    }

    #[test]
    fn every_run_config_is_valid_at_every_preset() {
        for q in Quality::ALL {
            for f in all() {
                for spec in (f.runs)(q) {
                    spec.config().unwrap().validate().unwrap_or_else(|e| panic!("{} {}: {e}", f.id, spec.label()));
                }
            }
        }
    }

    #[test]
    fn runs_are_shared_between_figures() {
        let figs: Vec<&Figure> = all().iter().collect();
        let plan = crate::Plan::new(&figs, Quality::Smoke).unwrap();
        let total: usize = all().iter().map(|f| (f.runs)(Quality::Smoke).len()).sum();
        assert!(plan.runs.len() < total, "{} of {total}", plan.runs.len());
    }
}
