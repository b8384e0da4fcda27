//! `[[channel]]`: what each recorded channel measures and where.

use std::collections::BTreeMap;

use identify::{ModelDef, Quantity};
use strum::{Display, EnumString, IntoStaticStr, VariantNames};

use super::{resolve, unique};
use crate::error::Result;
use crate::walk::{Rule, Tbl};
use crate::warning::Warning;

/// Whether a channel is the excitation or a response.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Display, EnumString, IntoStaticStr, VariantNames,
)]
#[strum(serialize_all = "kebab-case")]
pub enum ChannelRole {
    /// The reference (excitation) channel; exactly one when there are runs.
    Input,
    /// A response channel on a model body.
    Output,
}

/// The SI unit of a calibrated channel.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Display, EnumString, IntoStaticStr, VariantNames,
)]
pub enum Unit {
    /// m/s².
    #[strum(serialize = "m/s^2")]
    MetrePerSecondSquared,
    /// m/s.
    #[strum(serialize = "m/s")]
    MetrePerSecond,
    /// m.
    #[strum(serialize = "m")]
    Metre,
    /// N.
    #[strum(serialize = "N")]
    Newton,
    /// rad/s².
    #[strum(serialize = "rad/s^2")]
    RadianPerSecondSquared,
    /// rad/s.
    #[strum(serialize = "rad/s")]
    RadianPerSecond,
    /// rad.
    #[strum(serialize = "rad")]
    Radian,
    /// N·m.
    #[strum(serialize = "N*m")]
    NewtonMetre,
}

impl Unit {
    /// Every unit, in declaration order.
    pub const ALL: [Unit; 8] = [
        Unit::MetrePerSecondSquared,
        Unit::MetrePerSecond,
        Unit::Metre,
        Unit::Newton,
        Unit::RadianPerSecondSquared,
        Unit::RadianPerSecond,
        Unit::Radian,
        Unit::NewtonMetre,
    ];

    /// The quantity this unit measures.
    pub fn quantity(self) -> Quantity {
        match self {
            Unit::MetrePerSecondSquared | Unit::RadianPerSecondSquared => Quantity::Acceleration,
            Unit::MetrePerSecond | Unit::RadianPerSecond => Quantity::Velocity,
            Unit::Metre | Unit::Radian => Quantity::Displacement,
            Unit::Newton | Unit::NewtonMetre => Quantity::Force,
        }
    }

    /// The name as written in `experiment.toml`.
    pub fn as_str(self) -> &'static str {
        self.into()
    }
}

/// One `[[channel]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// Unique name; the recording's column or MCAP channel name.
    pub name: String,
    /// Input or output.
    pub role: ChannelRole,
    /// Measured quantity.
    pub quantity: Quantity,
    /// Unit after calibration.
    pub unit: Unit,
    /// Recorded value per unit (e.g. V per m/s²), > 0; default 1.
    pub sensitivity: f64,
    /// The model body or dof it sits on (required for outputs when there is a model, absent
    /// without one), by its current name.
    pub body: Option<String>,
    /// Output channels: the standard deviation of the channel's sampling instant relative to the
    /// input channel's, s (the acquisition's channel-to-channel skew), when it is not exact.
    pub skew_std_s: Option<f64>,
    /// The channel's white-noise floor, a one-sided amplitude spectral density in its unit per
    /// √Hz (what the sensor and its conditioning add), when known: `ident simulate` gives the
    /// channel this noise, and planning a test takes it.
    pub noise_asd: Option<f64>,
}

const CHANNEL_KEYS: &[&str] = &[
    "name",
    "role",
    "quantity",
    "unit",
    "sensitivity",
    "body",
    "skew_std_s",
    "noise_asd",
];

/// Every `[[channel]]`; a body given by an older dof name is read as the new one, with a
/// warning.
/// Without a model (a model-free experiment), no channel names a body.
pub(crate) fn parse_channels(
    t: Tbl<'_>,
    model: Option<&ModelDef>,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<ChannelSpec>> {
    let bodies = model.map(ModelDef::dof_names).unwrap_or_default();
    let mut channels = Vec::new();
    let mut seen = BTreeMap::new();
    for c in t.array_of_tables("channel")? {
        let c = c.view();
        c.check_keys(CHANNEL_KEYS)?;
        let name = c.req_name("name")?;
        unique(&mut seen, c, "name", &name)?;
        let role: ChannelRole = c.req_choice("role")?;
        let quantity: Quantity = c.req_choice("quantity")?;
        let unit: Unit = c.req_choice("unit")?;
        if unit.quantity() != quantity {
            let valid: Vec<&str> = Unit::ALL
                .iter()
                .filter(|u| u.quantity() == quantity)
                .map(|u| u.as_str())
                .collect();
            return Err(c.invalid(
                "unit",
                format!("a unit of {quantity}: {}", valid.join(" or ")),
                format!("\"{unit}\""),
            ));
        }
        let sensitivity = c.opt_f64("sensitivity", Rule::Positive)?.unwrap_or(1.0);
        // A skew is a fraction of a sample period: a second bounds any acquisition.
        let skew_std_s = c.opt_f64("skew_std_s", Rule::OpenClosed(0.0, 1.0))?;
        if skew_std_s.is_some() && role == ChannelRole::Input {
            return Err(c.invalid(
                "skew_std_s",
                "no skew on the input channel: the outputs' skews are relative to it",
                "a skew on the input",
            ));
        }
        let noise_asd = c.opt_f64("noise_asd", Rule::Positive)?;
        let mut body = c.opt_str("body")?;
        match model {
            None => {
                if let Some(b) = &body {
                    return Err(c.invalid(
                        "body",
                        "no body: the experiment has no [model] (add one, or remove the body)",
                        format!("{b:?}"),
                    ));
                }
            }
            Some(model) => {
                if let Some(b) = &body
                    && !bodies.contains(b)
                    && let Some(new) = model.renamed_dof(b)
                {
                    warnings.push(Warning::RenamedDof {
                        file: c.file.to_path_buf(),
                        path: c.key_path("body"),
                        old: b.clone(),
                        new: new.to_string(),
                    });
                    body = Some(new.to_string());
                }
                match (&body, role) {
                    (None, ChannelRole::Output) => {
                        return Err(c.missing(
                            "body",
                            Some("output channels name the model body they sit on".into()),
                        ));
                    }
                    (Some(b), ChannelRole::Output) => {
                        resolve(c, "body", b, "model body or dof", &bodies)?
                    }
                    (Some(b), ChannelRole::Input) if b != "base" => {
                        let mut known = bodies.clone();
                        known.insert(0, "base".into());
                        resolve(c, "body", b, "model body or dof", &known)?
                    }
                    _ => {}
                }
            }
        }
        channels.push(ChannelSpec {
            name,
            role,
            quantity,
            unit,
            sensitivity,
            body,
            skew_std_s,
            noise_asd,
        });
    }
    Ok(channels)
}
