//! `ident predict DIR`: the nominal model alone — modes, per-link stiffness with violin and
//! internal-mode frequencies, attenuation, optimum rod lengths and parameter sweeps.
//!
//! The FRFs at `--at` (the `attenuation` rows) are those of the output channels, in each channel's
//! quantity over the input channel's, as `ident run` measures them: the model's X/F or X/X_g
//! times (iω)^order ([`model::ChannelOutput::factor`]), so an accelerometer over a force sensor
//! gives −ω²·X/F. A manifest without channels gives every model output in the model's own
//! quantity (receptance X/F or transmissibility X/X_g), and says so (`"basis": "model"`).

use std::io::Write;

use anyhow::Context;
use serde::Serialize;

use identify::{ChainModel, Mode, Model};

use crate::cli::PredictArgs;
use crate::failure::Usage;
use crate::model;

/// Violin and internal-mode orders listed per link.
const ORDERS: usize = 3;

/// The `--json` output (contract: `modes`, `links`, `attenuation`, `optimum_length`, `sweep`).
#[derive(Debug, Serialize)]
pub struct Prediction {
    experiment: String,
    model: String,
    modes: Vec<ModeOut>,
    links: Vec<LinkOut>,
    attenuation: Vec<AttenuationOut>,
    optimum_length: Vec<OptimumOut>,
    sweep: Vec<SweepOut>,
}

#[derive(Debug, Serialize)]
struct ModeOut {
    index: usize,
    f_hz: f64,
    zeta: f64,
    /// Undamped natural frequency, Hz.
    f_undamped_hz: Option<f64>,
    /// The mode shape over `dofs`, scaled so that its largest component is 1.
    shape: Vec<f64>,
    dofs: Vec<String>,
}

#[derive(Debug, Serialize)]
struct LinkOut {
    name: String,
    k_n_per_m: f64,
    violin_hz: Vec<f64>,
    internal_hz: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct AttenuationOut {
    f_hz: f64,
    channel: String,
    /// 20·log₁₀|H|.
    db: f64,
    /// Real part of H, in `unit`.
    re: f64,
    /// Imaginary part of H, in `unit`.
    im: f64,
    /// What H is a ratio of: `acceleration/force` (the channel's quantity over the input
    /// channel's), or the model's `displacement/force` or `displacement/base-displacement`.
    quantity: String,
    /// The unit of H, e.g. `(m/s^2)/N`; `null` in the model's quantity (the model's own units)
    /// or without an input channel.
    unit: Option<String>,
    /// Whether H is in the channel's quantity or, for a manifest without channels, the model's.
    basis: FrfBasis,
}

/// The quantity an FRF of `ident predict` is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
enum FrfBasis {
    /// The output channel's quantity over the input channel's, as measured.
    Channel,
    /// The model's: X/F for a force input, X/X_g for a base input (no channels in the manifest).
    Model,
}

/// Where one FRF of `ident predict` is read and what it is.
struct FrfOutput {
    /// The output channel, or the dof without channels.
    name: String,
    /// The row of [`Model::frf`].
    row: usize,
    /// The channel it converts to (H = factor · model FRF); `None` in the model's quantity.
    channel: Option<model::ChannelOutput>,
    quantity: String,
    unit: Option<String>,
    basis: FrfBasis,
}

#[derive(Debug, Serialize)]
struct OptimumOut {
    link: String,
    f_hz: f64,
    length_m: f64,
    area_m2: f64,
    attenuation_db: f64,
}

#[derive(Debug, Serialize)]
struct SweepOut {
    param: String,
    value: f64,
    modes: Vec<ModeOut>,
}

pub fn run(args: &PredictArgs) -> anyhow::Result<()> {
    let exp = ingest::Experiment::load(&args.dir)
        .with_context(|| format!("experiment {} is invalid", args.dir.display()))?;
    let p = predict(&exp, args)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &p)?;
        writeln!(out)?;
    } else {
        write_text(&mut out, &p)?;
    }
    Ok(())
}

fn predict(exp: &ingest::Experiment, args: &PredictArgs) -> anyhow::Result<Prediction> {
    let nominal = model::build_model(exp)?;
    let dofs = nominal.dof_names();
    let mck = nominal.mck()?;
    let modes = mode_table(&mck, &dofs)?;
    let chain = match &exp.model {
        ingest::ModelSpec::Chain(spec) => {
            Some(ChainModel::new(model::build_chain(spec, &exp.materials)?)?)
        }
        _ => None,
    };
    let links = match &chain {
        Some(c) => c
            .link_predictions(ORDERS)?
            .into_iter()
            .map(|l| LinkOut {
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
        for o in frf_outputs(exp, nominal.as_ref(), &mck.input)? {
            for (k, &f) in args.at.iter().enumerate() {
                let z = match &o.channel {
                    Some(c) => h[o.row][k] * c.factor(f),
                    None => h[o.row][k],
                };
                attenuation.push(AttenuationOut {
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
        let chain = chain.as_ref().ok_or_else(|| {
            Usage(format!("--optimize-length {link}: the model is not a chain; optimum rod lengths need kind = \"chain\""))
        })?;
        if args.at.is_empty() {
            return Err(Usage(format!(
                "--optimize-length {link} needs --at F_HZ: the frequency to isolate"
            ))
            .into());
        }
        for &f in &args.at {
            optimum_length.push(optimum(chain, link, f)?);
        }
    }
    let mut sweep = Vec::new();
    if let Some(s) = &args.sweep {
        let values = s.values();
        let locus = identify::root_locus(nominal.as_ref(), &s.param, &values)
            .map_err(|e| Usage(format!("--sweep {}: {e}", s.param)))?;
        for point in locus {
            sweep.push(SweepOut {
                param: s.param.clone(),
                value: point.value,
                modes: point
                    .modes
                    .iter()
                    .enumerate()
                    .map(|(i, m)| mode_out(i + 1, m, None, &dofs))
                    .collect(),
            });
        }
    }
    Ok(Prediction {
        experiment: exp.name.clone(),
        model: match &exp.model {
            ingest::ModelSpec::Chain(_) => "chain".into(),
            ingest::ModelSpec::Mck(_) => "mck".into(),
            ingest::ModelSpec::Seed(s) => s.kind.to_string(),
        },
        modes,
        links,
        attenuation,
        optimum_length,
        sweep,
    })
}

/// The damped modes with their undamped frequencies, matched by order.
fn mode_table(mck: &identify::Mck, dofs: &[String]) -> anyhow::Result<Vec<ModeOut>> {
    let damped = identify::damped_modes(mck)?;
    let undamped = identify::undamped_modes(mck)?;
    Ok(damped
        .iter()
        .enumerate()
        .map(|(i, m)| mode_out(i + 1, m, undamped.get(i).map(|u| u.f_hz), dofs))
        .collect())
}

fn mode_out(index: usize, m: &Mode, f_undamped_hz: Option<f64>, dofs: &[String]) -> ModeOut {
    let peak = m
        .shape
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap_or_default();
    let shape = if peak.norm() > 0.0 {
        m.shape.iter().map(|c| (c / peak).re).collect()
    } else {
        vec![0.0; m.shape.len()]
    };
    ModeOut {
        index,
        f_hz: m.f_hz,
        zeta: m.zeta,
        f_undamped_hz,
        shape,
        dofs: dofs.to_vec(),
    }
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
                channel: None,
                quantity: format!("displacement/{model_input}"),
                unit: None,
                basis: FrfBasis::Model,
            })
            .collect());
    }
    let input_channel = exp.input_channel();
    Ok(model::channel_outputs(exp, m)?
        .into_iter()
        .map(|c| {
            let ch = &exp.channels[c.channel];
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
                row: c.output,
                channel: Some(c),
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

/// The optimum length of a chain link at `f_hz`: its material, the mass hanging below it and
/// its safety factor (3, as in [GRAIL], when the link gives none).
fn optimum(chain: &ChainModel, link: &str, f_hz: f64) -> anyhow::Result<OptimumOut> {
    let def = chain.definition();
    let names: Vec<&str> = def.links.iter().map(|l| l.name.as_str()).collect();
    let i = names.iter().position(|n| *n == link).ok_or_else(|| {
        Usage(format!(
            "--optimize-length {link}: no such link; links are {}",
            names.join(", ")
        ))
    })?;
    let l = &def.links[i];
    let material = l.material.clone().ok_or_else(|| {
        Usage(format!(
            "--optimize-length {link}: the link has no material (a {:?} element)",
            l.element
        ))
    })?;
    let end_mass_kg: f64 = def.bodies[i..]
        .iter()
        .map(|b| b.mass_kg.unwrap_or(0.0))
        .sum();
    if end_mass_kg <= 0.0 {
        return Err(Usage(format!(
            "--optimize-length {link}: the bodies below the link have no mass_kg"
        ))
        .into());
    }
    let cfg = identify::OptimumLengthConfig {
        material,
        end_mass_kg,
        safety_factor: l.safety_factor.unwrap_or(3.0),
        frequency_hz: f_hz,
        g_m_per_s2: def.g_m_per_s2,
        loss_factor: l.loss_factor.unwrap_or(0.0),
        ..Default::default()
    };
    let best = identify::optimum_length(&cfg)?;
    Ok(OptimumOut {
        link: link.to_string(),
        f_hz,
        length_m: best.length_m,
        area_m2: best.area_m2,
        attenuation_db: best.attenuation_db,
    })
}

fn write_text(out: &mut impl Write, p: &Prediction) -> std::io::Result<()> {
    writeln!(out, "{} — nominal {} model", p.experiment, p.model)?;
    writeln!(out, "\nmodes")?;
    writeln!(
        out,
        "  {:>3}  {:>12}  {:>12}  {:>9}  shape",
        "#", "f [Hz]", "f0 [Hz]", "zeta"
    )?;
    for m in &p.modes {
        let shape: Vec<String> = m
            .dofs
            .iter()
            .zip(&m.shape)
            .map(|(d, v)| format!("{d} {v:+.3}"))
            .collect();
        writeln!(
            out,
            "  {:>3}  {:>12.4}  {:>12}  {:>9.5}  {}",
            m.index,
            m.f_hz,
            m.f_undamped_hz.map_or("-".into(), |f| format!("{f:.4}")),
            m.zeta,
            shape.join(", ")
        )?;
    }
    if !p.links.is_empty() {
        writeln!(out, "\nlinks")?;
        writeln!(
            out,
            "  {:<10}  {:>12}  {:<28}  internal [Hz]",
            "link", "k [N/m]", "violin [Hz]"
        )?;
        for l in &p.links {
            let list = |v: &[f64]| {
                if v.is_empty() {
                    "-".to_string()
                } else {
                    v.iter()
                        .map(|f| format!("{f:.1}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                }
            };
            writeln!(
                out,
                "  {:<10}  {:>12.4e}  {:<28}  {}",
                l.name,
                l.k_n_per_m,
                list(&l.violin_hz),
                list(&l.internal_hz)
            )?;
        }
    }
    if let Some(first) = p.attenuation.first() {
        match first.basis {
            FrfBasis::Channel => writeln!(
                out,
                "\nattenuation (20·log10|H|, H in each channel's quantity over the input's)"
            )?,
            FrfBasis::Model => writeln!(
                out,
                "\nattenuation (20·log10|H|; no channels: H in the model's quantity, {}, model units)",
                first.quantity
            )?,
        }
        for a in &p.attenuation {
            let what = match &a.unit {
                Some(u) => format!("{} [{u}]", a.quantity),
                None => a.quantity.clone(),
            };
            writeln!(
                out,
                "  {:<10}  {:>10.3} Hz  {:>10.2} dB  H = {:+.4e} {:+.4e}i  {what}",
                a.channel, a.f_hz, a.db, a.re, a.im
            )?;
        }
    }
    for o in &p.optimum_length {
        writeln!(
            out,
            "\noptimum length of {} at {} Hz: {:.4} m (cross-section {:.3e} m²), {:.2} dB",
            o.link, o.f_hz, o.length_m, o.area_m2, o.attenuation_db
        )?;
    }
    if let Some(first) = p.sweep.first() {
        writeln!(out, "\nsweep of {}", first.param)?;
        for s in &p.sweep {
            let modes: Vec<String> = s
                .modes
                .iter()
                .map(|m| format!("{:.4} Hz (ζ {:.4})", m.f_hz, m.zeta))
                .collect();
            writeln!(out, "  {:>12.6}  {}", s.value, modes.join(", "))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::Sweep;

    #[test]
    fn shapes_are_scaled_to_a_unit_peak() {
        let m = Mode {
            f_hz: 1.0,
            zeta: 0.0,
            eigenvalue: Default::default(),
            shape: vec![
                num_complex::Complex64::new(0.0, 2.0),
                num_complex::Complex64::new(0.0, -4.0),
            ],
        };
        let out = mode_out(1, &m, None, &["a".into(), "b".into()]);
        assert_eq!(out.shape, vec![-0.5, 1.0]);
    }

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
