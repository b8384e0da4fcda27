//! `ident predict DIR`: the nominal model alone — modes, per-link stiffness with violin and
//! internal-mode frequencies, attenuation, optimum rod lengths and parameter sweeps.
//!
//! The FRFs at `--at` (the `attenuation` rows) are those of the output channels, in each channel's
//! quantity over the input channel's, as `ident run` measures them ([`identify::ChannelMap`]),
//! so an accelerometer over a force sensor gives −ω²·X/F. A manifest without channels gives every
//! model output in the model's own quantity (receptance X/F or transmissibility X/X_g), and says
//! so (`"basis": "model"`).

use std::io::Write;

use identify::{Mode, Model};
use reports::{FrfBasis, PredictedFrf, PredictedLink, PredictedMode, PredictedOptimum, SweepPoint};

use crate::cli::PredictArgs;
use crate::failure::Usage;

/// Violin and internal-mode orders listed per link.
const ORDERS: usize = 3;

pub fn run(args: &PredictArgs) -> anyhow::Result<()> {
    let exp = super::load(&args.dir)?;
    let p = predict(&exp, args)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &p)?;
        writeln!(out)?;
    } else {
        out.write_all(reports::prediction_text(&p).as_bytes())?;
    }
    Ok(())
}

fn predict(exp: &ingest::Experiment, args: &PredictArgs) -> anyhow::Result<reports::Prediction> {
    let built = exp.require_model("`ident predict`")?;
    let nominal = built.model();
    let dofs = nominal.dof_names();
    let mck = nominal.mck()?;
    let damped = identify::damped_modes(&mck)?;
    let undamped = identify::undamped_modes(&mck)?;
    let modes = damped
        .iter()
        .enumerate()
        .map(|(i, m)| mode(i + 1, m, undamped.get(i).map(|u| u.f_hz), &dofs))
        .collect();
    let links = match built.chain() {
        Some(c) => c
            .link_predictions(ORDERS)?
            .into_iter()
            .map(|l| PredictedLink {
                name: l.name,
                k_n_per_m: l.stiffness_n_per_m,
                violin_hz: l.violin_hz,
                internal_hz: l.internal_hz,
            })
            .collect(),
        None => Vec::new(),
    };
    let mut attenuation = Vec::new();
    if !args.at.is_empty() && args.optimize_length.is_none() {
        let h = nominal.frf(&args.at)?;
        for o in frf_outputs(exp, nominal, &mck.input)? {
            for (k, &f) in args.at.iter().enumerate() {
                let z = match &o.map {
                    Some(c) => c.to_channel(h[o.row][k], f),
                    None => h[o.row][k],
                };
                attenuation.push(PredictedFrf {
                    f_hz: f,
                    channel: o.name.clone(),
                    db: 20.0 * z.norm().log10(),
                    re: z.re,
                    im: z.im,
                    quantity: o.quantity.clone(),
                    unit: o.unit.clone(),
                    basis: o.basis,
                });
            }
        }
    }
    let mut optimum_length = Vec::new();
    if let Some(link) = &args.optimize_length {
        let chain = built.chain().ok_or_else(|| {
            Usage(format!(
                "--optimize-length {link}: the model is not a chain; optimum rod lengths need kind = \"chain\""
            ))
        })?;
        if args.at.is_empty() {
            return Err(Usage(format!(
                "--optimize-length {link} needs --at F_HZ: the frequency to isolate"
            ))
            .into());
        }
        for &f in &args.at {
            let best = chain
                .optimum_length(link, f)
                .map_err(|e| Usage(format!("--optimize-length {link}: {e}")))?;
            optimum_length.push(PredictedOptimum {
                link: link.clone(),
                f_hz: f,
                length_m: best.length_m,
                area_m2: best.area_m2,
                attenuation_db: best.attenuation_db,
            });
        }
    }
    let mut sweep = Vec::new();
    if let Some(s) = &args.sweep {
        let locus = identify::root_locus(nominal, &s.param, &s.values())
            .map_err(|e| Usage(format!("--sweep {}: {e}", s.param)))?;
        for point in locus {
            sweep.push(SweepPoint {
                param: s.param.clone(),
                value: point.value,
                modes: point
                    .modes
                    .iter()
                    .enumerate()
                    .map(|(i, m)| mode(i + 1, m, None, &dofs))
                    .collect(),
            });
        }
    }
    Ok(reports::Prediction {
        experiment: exp.name.clone(),
        model: exp
            .model
            .as_ref()
            .map(|m| m.kind().to_string())
            .unwrap_or_default(),
        modes,
        links,
        attenuation,
        optimum_length,
        sweep,
    })
}

fn mode(index: usize, m: &Mode, f_undamped_hz: Option<f64>, dofs: &[String]) -> PredictedMode {
    PredictedMode {
        index,
        f_hz: m.f_hz,
        zeta: m.zeta,
        f_undamped_hz,
        shape: m.unit_peak_shape(),
        dofs: dofs.to_vec(),
    }
}

/// Where one FRF of `ident predict` is read and what it is.
struct FrfOutput {
    /// The output channel, or the dof without channels.
    name: String,
    /// The row of [`Model::frf`].
    row: usize,
    /// The channel it converts to; `None` in the model's quantity.
    map: Option<identify::ChannelMap>,
    quantity: String,
    unit: Option<String>,
    basis: FrfBasis,
}

/// The FRFs to give: every output channel in its quantity over the input channel's; for a
/// manifest without channels, every model output under its dof name in the model's quantity.
fn frf_outputs(
    exp: &ingest::Experiment,
    m: &dyn Model,
    input: &identify::Input,
) -> anyhow::Result<Vec<FrfOutput>> {
    // The model's input quantity: what its FRF is per.
    let model_input = match input {
        identify::Input::Force { .. } => "force",
        identify::Input::Base { .. } => "base-displacement",
    };
    if exp.channels.is_empty() {
        let dofs = m.dof_names();
        return Ok(m
            .outputs()
            .iter()
            .enumerate()
            .map(|(row, &d)| FrfOutput {
                name: dofs[d].clone(),
                row,
                map: None,
                quantity: format!("displacement/{model_input}"),
                unit: None,
                basis: FrfBasis::Model,
            })
            .collect());
    }
    let input_channel = exp.input_channel();
    Ok(exp
        .channel_maps(m)?
        .into_iter()
        .zip(exp.output_channels())
        .map(|(map, ch)| {
            let (quantity, unit) = match input_channel {
                Some(i) => (
                    format!("{}/{}", ch.quantity, i.quantity),
                    Some(unit_ratio(ch.unit.as_str(), i.unit.as_str())),
                ),
                // Without an input channel the channel's quantity is per the model's input.
                None => (format!("{}/{model_input}", ch.quantity), None),
            };
            FrfOutput {
                name: ch.name.clone(),
                row: map.output,
                map: Some(map),
                quantity,
                unit,
                basis: FrfBasis::Channel,
            }
        })
        .collect())
}

/// `num/den` with compound units parenthesised: `(m/s^2)/N`.
fn unit_ratio(num: &str, den: &str) -> String {
    let wrap = |u: &str| {
        if u.contains(['/', '*']) {
            format!("({u})")
        } else {
            u.to_string()
        }
    };
    format!("{}/{}", wrap(num), wrap(den))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::Sweep;

    #[test]
    fn compound_units_are_parenthesised() {
        assert_eq!(unit_ratio("m/s^2", "N"), "(m/s^2)/N");
        assert_eq!(unit_ratio("m", "N*m"), "m/(N*m)");
        assert_eq!(unit_ratio("m/s^2", "m/s^2"), "(m/s^2)/(m/s^2)");
    }

    #[test]
    fn sweep_values_cover_the_range() {
        let s: Sweep = "control.gain=0:2.5:10".parse().unwrap();
        assert_eq!(s.values(), vec![0.0, 2.5, 5.0, 7.5, 10.0]);
    }
}
