//! `granseg theory`: the kinetic-theory and model predictions the paper compares with, for one
//! sample (Barrat & Trizac 2002, Brey et al. 2005, Hong et al. 2001, Γ ↔ A).

use anyhow::Result;
use granseg_observables::theory::{
    BinaryMixture, amplitude_from_gamma_m, barrat_trizac_temperature_ratio, brey_intruder, epsilon_cond, epsilon_vf,
    gamma_from_amplitude, hong_prediction,
};
use granseg_physics::config::{D_LARGE_MM, GRAVITY_M_S2};

use crate::UsageError;

/// Arguments of `granseg theory`.
#[derive(clap::Args)]
pub struct TheoryArgs {
    /// Diameter ratio d_L/d_S (the paper's Table II: 1.5, 2, 3; all three when not given).
    #[arg(long)]
    ratio: Option<f64>,
    /// Normal restitution e of every pair.
    #[arg(long, default_value_t = 0.78)]
    e_normal: f64,
    /// Number of large particles.
    #[arg(long, default_value_t = 128.0)]
    n_large: f64,
    /// Number of small particles (default: the paper's equal-volume count 1040·(ratio/2)³).
    #[arg(long)]
    n_small: Option<f64>,
    /// Packing fraction for Enskog contact values (0: dilute).
    #[arg(long, default_value_t = 0.0)]
    phi: f64,
    /// Height ratio h_L/h_S of the species filled in separately (Hong's ε_cond; 1 = equal volumes).
    #[arg(long, default_value_t = 1.0)]
    height_ratio: f64,
    /// Drive frequency, in Hz, for the Γ ↔ A conversion.
    #[arg(long)]
    frequency_hz: Option<f64>,
    /// Γ to convert to an amplitude.
    #[arg(long)]
    gamma: Option<f64>,
    /// Amplitude in d_L to convert to Γ.
    #[arg(long)]
    amplitude_dl: Option<f64>,
}

/// Run the command.
pub fn theory(args: &TheoryArgs) -> Result<()> {
    let usage = |e: granseg_observables::error::Error| UsageError(e.to_string());
    let ratios = match args.ratio {
        Some(r) => vec![r],
        None => vec![1.5, 2.0, 3.0],
    };
    println!(
        "{:>7} {:>8} {:>9} {:>12} {:>10} {:>10} {:>8} {:>8}  Hong",
        "d_L/d_S", "N_L", "N_S", "BT T_L/T_S", "Brey phi", "Brey T", "e_cond", "e_vf"
    );
    for r in ratios {
        let n_small = args.n_small.unwrap_or(1040.0 * (r / 2.0f64).powi(3));
        let mut mixture = BinaryMixture::same_material(r, args.e_normal, args.n_large, n_small);
        mixture.packing_fraction = args.phi;
        let bt = barrat_trizac_temperature_ratio(&mixture).map_err(usage)?;
        let brey = brey_intruder(r, r.powi(3), args.e_normal, args.e_normal).map_err(usage)?;
        let cond = epsilon_cond(r, 1.0, args.height_ratio).map_err(usage)?;
        let vf = epsilon_vf(r).map_err(usage)?;
        println!(
            "{r:>7} {:>8} {n_small:>9.0} {bt:>12.3} {:>10.4} {:>10.3} {cond:>8.3} {vf:>8.3}  {:?}",
            args.n_large,
            brey.phi,
            brey.temperature_ratio,
            hong_prediction(cond, vf)
        );
    }
    println!(
        "(Barrat & Trizac 2002, white noise, Maxwellian; Brey et al. 2005, single intruder; Hong et al. 2001, Eqs. 2 and 4 of the paper)"
    );
    if let Some(f) = args.frequency_hz {
        let d = D_LARGE_MM * 1e-3;
        if let Some(g) = args.gamma {
            let a = amplitude_from_gamma_m(g, f, GRAVITY_M_S2).map_err(usage)?;
            println!("f = {f} Hz, Γ = {g}: A = {:.4} mm = {:.4} d_L", a * 1e3, a / d);
        }
        if let Some(a) = args.amplitude_dl {
            let g = gamma_from_amplitude(a * d, f, GRAVITY_M_S2).map_err(usage)?;
            println!("f = {f} Hz, A = {a} d_L = {:.4} mm: Γ = {g:.4}", a * d * 1e3);
        }
    } else if args.gamma.is_some() || args.amplitude_dl.is_some() {
        return Err(UsageError("--gamma and --amplitude-dl need --frequency-hz".into()).into());
    }
    Ok(())
}
