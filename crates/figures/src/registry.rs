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
    fn fig03_alone_plans_every_run_of_its_diameter_ratio() {
        // its calibration is over every ratio-2 run of the preset, with or without `--only`
        for q in Quality::ALL {
            let alone = crate::Plan::new(&[find("fig03_repro").unwrap()], q).unwrap();
            let figs: Vec<&Figure> = all().iter().collect();
            let whole = crate::Plan::new(&figs, q).unwrap();
            let ratio_two = |config: &str| {
                let v = granseg_physics::config::RunConfig::from_toml(config).unwrap().validate().unwrap();
                (v.sample.d_large_m / v.sample.d_small_m - 2.0).abs() < 0.02
            };
            let keys = |p: &crate::Plan, keep: &dyn Fn(&str) -> bool| -> Vec<String> {
                p.runs.iter().filter(|r| keep(&r.config)).map(|r| r.key.clone()).collect()
            };
            assert_eq!(keys(&alone, &|_| true), keys(&whole, &ratio_two), "{q}");
            // and more than its own sample's points: the typical sample's runs (128 large) too
            let typical = |config: &str| {
                granseg_physics::config::RunConfig::from_toml(config).unwrap().validate().unwrap().sample.n_large == 128
            };
            assert!(!keys(&alone, &typical).is_empty(), "{q}");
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
