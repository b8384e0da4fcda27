//! Reading a simulation spec (`ident.simulation/1`, `docs/formats/simulation.md`) into the types
//! that make the experiment: the nominal [`Experiment`], identify's [`TruthSpec`] and
//! [`Sensor`], and one [`SimulatedRun`] per `[[run]]`, every name checked against the model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use identify::{ChannelSource, Hold, MAX_RUN_SAMPLES, ModelDef, Quantity, SimExcitation};
use identify::{Sensor, TruthSpec, ViolinDraw, ViolinTruthSpec};
use toml::{Table, Value};

use crate::error::{Error, Result};
use crate::experiment::{ChannelRole, EXPERIMENT_SCHEMA, Experiment, RunKind};
use crate::walk::{Rule, Tbl};

/// The spec schema `ident simulate` reads.
pub const SIMULATION_SCHEMA: &str = "ident.simulation/1";

/// A parsed and validated simulation spec.
pub struct SimulationSpec {
    /// The spec file.
    pub file: PathBuf,
    /// Every random number derives from it.
    pub seed: u64,
    /// The nominal experiment (`[experiment]`, validated as a manifest without runs).
    pub experiment: Experiment,
    /// Its nominal model (`[experiment.model]`, which a simulation requires).
    pub model: ModelDef,
    /// `[experiment]` as written, for the generated `experiment.toml`.
    pub experiment_table: Table,
    /// How the truth differs from the nominal model.
    pub truth: TruthSpec,
    /// The sensor model.
    pub sensor: Sensor,
    /// What every channel of the experiment records, in channel order.
    pub sources: Vec<ChannelSource>,
    /// The runs, in spec order.
    pub runs: Vec<SimulatedRun>,
}

/// One `[[run]]` of a spec.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedRun {
    /// Its name (and file name `runs/<name>.mcap`).
    pub name: String,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples per MCAP message (the writer's default unless given).
    pub block_samples: usize,
    /// Excitation band, Hz (not for free decays).
    pub band_hz: Option<[f64; 2]>,
    /// The excitation.
    pub excitation: SimExcitation,
}

impl SimulatedRun {
    /// The run kind it is recorded as.
    pub fn kind(&self) -> RunKind {
        match self.excitation {
            SimExcitation::Chirp { .. } | SimExcitation::Multisine(_) => RunKind::PeriodicChirp,
            SimExcitation::Noise(_) => RunKind::Noise,
            SimExcitation::Sweep(_) => RunKind::Sweep,
            SimExcitation::Decay { .. } => RunKind::FreeDecay,
        }
    }
}

const TOP_KEYS: &[&str] = &["schema", "seed", "experiment", "truth", "sensor", "run"];
const TRUTH_KEYS: &[&str] = &[
    "note",
    "stiffness_factor",
    "stiffness_factors",
    "damping_ratios",
    "params",
    "violin",
    "draw_masses",
    "draw_skews",
];
const SENSOR_KEYS: &[&str] = &[
    "snr_db",
    "noise_rms",
    "rolloff_hz",
    "adc_bits",
    "headroom",
    "clip_fraction",
];
const RUN_COMMON: &[&str] = &["name", "kind", "sample_rate_hz", "block_samples"];

impl SimulationSpec {
    /// Reads and validates the spec at `file`.
    pub fn load(file: &Path) -> Result<SimulationSpec> {
        let text = std::fs::read_to_string(file).map_err(|source| Error::Io {
            file: file.to_path_buf(),
            source,
        })?;
        let table: Table = text.parse().map_err(|e: toml::de::Error| Error::Toml {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let top = Tbl {
            file,
            table: &table,
            path: "",
        };
        top.check_keys(TOP_KEYS)?;
        let schema = top.req_str("schema")?;
        if schema != SIMULATION_SCHEMA {
            return Err(top.invalid(
                "schema",
                format!("\"{SIMULATION_SCHEMA}\""),
                format!("{schema:?}"),
            ));
        }
        let seed = match top.opt_int("seed", 0)? {
            Some(s) => s as u64,
            None => {
                return Err(top.missing("seed", Some("every random number derives from it".into())));
            }
        };
        let experiment_table = match table.get("experiment") {
            Some(Value::Table(t)) => t.clone(),
            Some(_) => return Err(top.invalid("experiment", "a table", "another value")),
            None => {
                return Err(top.missing(
                    "experiment",
                    Some("the nominal experiment, as in experiment.toml".into()),
                ));
            }
        };
        for key in ["schema", "run"] {
            if experiment_table.contains_key(key) {
                return Err(top.invalid(
                    &format!("experiment.{key}"),
                    "no schema and no [[run]]: ident simulate writes them",
                    key,
                ));
            }
        }
        let mut with_schema = experiment_table.clone();
        with_schema.insert("schema".into(), Value::String(EXPERIMENT_SCHEMA.into()));
        let exp_text = toml::to_string(&with_schema).map_err(|e| Error::Toml {
            file: file.to_path_buf(),
            message: e.to_string(),
        })?;
        let experiment = Experiment::from_str(&exp_text, file)?;
        let (Some(model), Some(nominal)) = (experiment.model.clone(), experiment.build_model()?)
        else {
            return Err(top.missing(
                "experiment.model",
                Some("a simulation needs the nominal model of the structure it simulates".into()),
            ));
        };
        let sources = channel_sources(top, &experiment, nominal.model())?;
        let truth = match top.opt_table("truth")? {
            None => TruthSpec::default(),
            Some(t) => parse_truth(t.view(), &model, nominal.model(), seed)?,
        };
        let mut sensor = match top.opt_table("sensor")? {
            None => Sensor::default(),
            Some(t) => parse_sensor(t.view())?,
        };
        sensor.noise_asd = experiment.channels.iter().map(|c| c.noise_asd).collect();
        if let Some(seed) = truth.skew_seed {
            let stds: Vec<Option<f64>> = experiment.channels.iter().map(|c| c.skew_std_s).collect();
            sensor.delays_s = identify::drawn_delays(&stds, seed);
            if sensor.delays_s.iter().all(|&d| d == 0.0) {
                let t = top
                    .opt_table("truth")?
                    .expect("draw_skews is a [truth] key");
                return Err(t.view().invalid(
                    "draw_skews",
                    "an output [[experiment.channel]] with skew_std_s",
                    "no channel with a skew uncertainty",
                ));
            }
        }
        let mut runs: Vec<SimulatedRun> = Vec::new();
        for (i, r) in top.array_of_tables("run")?.iter().enumerate() {
            let r = r.view();
            let run = parse_run(r, seed, i, &model)?;
            if runs.iter().any(|x| x.name == run.name) {
                return Err(r.invalid(
                    "name",
                    "a name no other run has",
                    format!("{:?} again", run.name),
                ));
            }
            runs.push(run);
        }
        if runs.is_empty() {
            return Err(top.missing("run", Some("give at least one [[run]]".into())));
        }
        Ok(SimulationSpec {
            file: file.to_path_buf(),
            seed,
            experiment,
            model,
            experiment_table,
            truth,
            sensor,
            sources,
            runs,
        })
    }
}

/// What each channel of the nominal experiment records: the base channel of a base-driven model
/// (or the force of a force-driven one) records the excitation, the others the motion of their
/// body.
fn channel_sources(
    top: Tbl<'_>,
    exp: &Experiment,
    model: &dyn identify::Model,
) -> Result<Vec<ChannelSource>> {
    if exp.input_channel().is_none() {
        return Err(top.missing(
            "experiment.channel",
            Some("a simulated experiment needs exactly one input channel".into()),
        ));
    }
    let force_driven = matches!(
        model
            .mck()
            .map_err(|source| Error::Model {
                file: top.file.to_path_buf(),
                path: "experiment.model".into(),
                source,
            })?
            .input,
        identify::Input::Force { .. }
    );
    let dofs = model.dof_names();
    let mut out = Vec::new();
    for (i, c) in exp.channels.iter().enumerate() {
        let path = format!("experiment.channel[{i}]");
        let invalid = |key: &str, expected: String, got: String| Error::InvalidValue {
            file: top.file.to_path_buf(),
            path: format!("{path}.{key}"),
            expected,
            got,
        };
        let on_base = c.role == ChannelRole::Input && c.body.as_deref().is_none_or(|b| b == "base");
        if on_base {
            if force_driven == c.quantity.is_motion() {
                let expected = if force_driven {
                    "force (the model is driven by a force)"
                } else {
                    "acceleration, velocity or displacement (the model is driven by base motion)"
                };
                return Err(invalid("quantity", expected.into(), c.quantity.to_string()));
            }
            out.push(ChannelSource::Excitation);
            continue;
        }
        if c.quantity == Quantity::Force {
            return Err(invalid(
                "quantity",
                "a motion (acceleration, velocity or displacement) for a body channel".into(),
                c.quantity.to_string(),
            ));
        }
        let body = c.body.as_deref().unwrap_or_default();
        let dof = dofs.iter().position(|d| d == body).ok_or_else(|| {
            invalid(
                "body",
                format!("a dof of the model ({})", dofs.join(", ")),
                format!("`{body}`"),
            )
        })?;
        out.push(ChannelSource::Dof(dof, c.quantity));
    }
    Ok(out)
}

/// A table of numbers by name (`stiffness_factors = { wire1 = 0.7 }`).
fn number_map(t: Tbl<'_>, key: &str, rule: Rule) -> Result<BTreeMap<String, f64>> {
    let Some(sub) = t.opt_table(key)? else {
        return Ok(BTreeMap::new());
    };
    let sub = sub.view();
    sub.table
        .keys()
        .map(|k| Ok((k.clone(), sub.req_f64(k, rule)?)))
        .collect()
}

/// The most violin orders per wire a simulation spec may ask for.
const MAX_VIOLIN_ORDERS: usize = 64;

fn parse_truth(
    t: Tbl<'_>,
    def: &ModelDef,
    nominal: &dyn identify::Model,
    seed: u64,
) -> Result<TruthSpec> {
    t.check_keys(TRUTH_KEYS)?;
    let draw_masses = t.opt_bool("draw_masses")?.unwrap_or(false);
    let draw_skews = t.opt_bool("draw_skews")?.unwrap_or(false);
    let note = t.opt_str("note")?.unwrap_or_default();
    let stiffness_factor = t.opt_f64("stiffness_factor", Rule::Positive)?;
    let stiffness_factors = number_map(t, "stiffness_factors", Rule::Positive)?;
    if stiffness_factor.is_some() && !stiffness_factors.is_empty() {
        return Err(t.invalid(
            "stiffness_factors",
            "stiffness_factor (all links) or stiffness_factors (per link), not both",
            "both",
        ));
    }
    let damping_ratios = number_map(t, "damping_ratios", Rule::Positive)?;
    let params = number_map(t, "params", Rule::Finite)?;
    let violin = match t.opt_table("violin")? {
        None => None,
        Some(v) => {
            let v = v.view();
            v.check_keys(&[
                "coupling",
                "damping_ratio",
                "orders",
                "orders_max",
                "damping_ratio_spread",
            ])?;
            // Each order is a root of the string's frequency equation and a term of every
            // wire's stiffness: the count is bounded before anything is sized by it.
            let bounded = |key: &str| -> Result<Option<usize>> {
                match v.opt_int(key, 1)? {
                    Some(n) if n > MAX_VIOLIN_ORDERS as i64 => Err(v.invalid(
                        key,
                        format!("at most {MAX_VIOLIN_ORDERS} orders"),
                        n.to_string(),
                    )),
                    n => Ok(n.map(|n| n as usize)),
                }
            };
            let orders = bounded("orders")?.unwrap_or(1);
            let orders_max = bounded("orders_max")?;
            // σ(ln ζ) below 2: e^{2z} already spans a factor 50 at 2σ.
            let spread = v.opt_f64("damping_ratio_spread", Rule::HalfOpen(0.0, 2.0))?;
            if let Some(most) = orders_max
                && most < orders
            {
                return Err(v.invalid(
                    "orders_max",
                    format!("at least orders ({orders})"),
                    most.to_string(),
                ));
            }
            // Either key draws the wires' orders per seed, on a stream of their own.
            let draw = (orders_max.is_some() || spread.is_some()).then(|| ViolinDraw {
                orders_max: orders_max.unwrap_or(orders),
                damping_spread: spread.unwrap_or(0.0),
                seed: seed ^ 0x7669_6F6C_696E_0001,
            });
            Some(ViolinTruthSpec {
                coupling: v.req_f64("coupling", Rule::Positive)?,
                damping_ratio: v.req_f64("damping_ratio", Rule::Positive)?,
                orders,
                draw,
            })
        }
    };
    match def {
        ModelDef::Chain(c) => {
            let links: Vec<String> = c.links.iter().map(|l| l.name.clone()).collect();
            for (table, map) in [
                ("stiffness_factors", &stiffness_factors),
                ("damping_ratios", &damping_ratios),
            ] {
                for key in map.keys() {
                    if !links.contains(key) {
                        return Err(Error::Unresolved {
                            file: t.file.to_path_buf(),
                            path: format!("truth.{table}.{key}"),
                            name: key.clone(),
                            what: "link",
                            known: links.clone(),
                        });
                    }
                }
            }
            if !stiffness_factors.is_empty() && stiffness_factors.len() != links.len() {
                let missing: Vec<&str> = links
                    .iter()
                    .map(String::as_str)
                    .filter(|n| !stiffness_factors.contains_key(*n))
                    .collect();
                return Err(t.invalid(
                    "stiffness_factors",
                    "a factor for every link",
                    format!("none for {}", missing.join(", ")),
                ));
            }
        }
        other => {
            if violin.is_some() {
                return Err(t.invalid(
                    "violin",
                    "no violin coupling (it applies to chain models only)",
                    "a [truth.violin] table",
                ));
            }
            for key in ["stiffness_factors", "damping_ratios"] {
                if t.has(key) {
                    return Err(t.invalid(
                        key,
                        "truth.params (per-link values apply to chain models only)",
                        key,
                    ));
                }
            }
            if stiffness_factor.is_some() && !matches!(other, ModelDef::Mck(_)) {
                return Err(t.invalid(
                    "stiffness_factor",
                    "truth.params for a seed model (stiffness_factor applies to chain and mck models)",
                    "stiffness_factor",
                ));
            }
        }
    }
    // Every named parameter must exist in the model, with the violin coupling of
    // `[truth.violin]` when there is one (its orders' parameters are named `violin.…`).
    let mut probe = match &violin {
        Some(v) => {
            let with_violin = TruthSpec {
                violin: Some(*v),
                ..TruthSpec::default()
            };
            identify::true_model(def, &with_violin)
                .map_err(|source| Error::Model {
                    file: t.file.to_path_buf(),
                    path: "truth.violin".into(),
                    source,
                })?
                .0
                .into_model()
        }
        None => nominal.clone_model(),
    };
    for (name, &v) in &params {
        probe.set(name, v).map_err(|source| Error::Model {
            file: t.file.to_path_buf(),
            path: format!("truth.params.{name}"),
            source,
        })?;
    }
    if draw_masses {
        let uncertain = match def {
            ModelDef::Chain(c) => c.bodies.iter().any(|b| b.mass_std_kg.is_some()),
            _ => false,
        };
        if !uncertain {
            return Err(t.invalid(
                "draw_masses",
                "a chain model with mass_std_kg on some [[experiment.model.body]]",
                "no body with a mass uncertainty",
            ));
        }
    }
    Ok(TruthSpec {
        note,
        stiffness_factor,
        stiffness_factors,
        damping_ratios,
        params,
        violin,
        // A stream of its own: the recordings' noise does not move when masses are drawn.
        mass_seed: draw_masses.then_some(seed ^ 0x6D61_7373_6573_0001),
        skew_seed: draw_skews.then_some(seed ^ 0x736B_6577_7300_0001),
    })
}

fn parse_sensor(t: Tbl<'_>) -> Result<Sensor> {
    t.check_keys(SENSOR_KEYS)?;
    let d = Sensor::default();
    let snr_db = t.opt_f64("snr_db", Rule::Finite)?;
    let noise_rms = t.opt_f64("noise_rms", Rule::Positive)?;
    if snr_db.is_some() && noise_rms.is_some() {
        return Err(t.invalid("noise_rms", "snr_db or noise_rms, not both", "both"));
    }
    let adc_bits = match t.opt_int("adc_bits", 2)? {
        None => d.adc_bits,
        Some(b) if b <= 32 => b as u32,
        Some(b) => return Err(t.invalid("adc_bits", "an integer in 2..=32", b.to_string())),
    };
    Ok(Sensor {
        snr_db,
        noise_rms,
        rolloff_hz: t
            .opt_f64("rolloff_hz", Rule::NonNegative)?
            .unwrap_or(d.rolloff_hz),
        adc_bits,
        headroom: match t.opt_f64("headroom", Rule::Finite)? {
            Some(h) if h < 1.0 => {
                return Err(t.invalid(
                    "headroom",
                    "a number >= 1 (full scale / peak)",
                    h.to_string(),
                ));
            }
            other => other.unwrap_or(d.headroom),
        },
        clip_fraction: t.opt_f64("clip_fraction", Rule::OpenClosed(0.0, 1.0))?,
        delays_s: Vec::new(),
        noise_asd: Vec::new(),
    })
}

fn parse_run(t: Tbl<'_>, seed: u64, index: usize, model: &ModelDef) -> Result<SimulatedRun> {
    let name = t.req_name("name")?;
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(t.invalid(
            "name",
            "letters, digits, '-' or '_' (it names runs/<name>.mcap)",
            format!("{name:?}"),
        ));
    }
    // A multisine is recorded as a periodic run; the spec names it apart.
    let multisine = t.table.get("kind").and_then(|v| v.as_str()) == Some("multisine");
    let kind: RunKind = if multisine {
        RunKind::PeriodicChirp
    } else {
        t.req_choice("kind")?
    };
    if kind == RunKind::Impact {
        return Err(t.invalid(
            "kind",
            "periodic-chirp, multisine, noise, sweep or free-decay (impact runs are not \
             simulated)",
            "\"impact\"",
        ));
    }
    let specific: &[&str] = match kind {
        RunKind::Impact => unreachable!("refused above"),
        RunKind::PeriodicChirp if multisine => {
            &["band_hz", "amplitude", "period_s", "periods", "levels"]
        }
        RunKind::PeriodicChirp => &[
            "band_hz",
            "amplitude",
            "period_s",
            "periods",
            "shape",
            "band_limited",
        ],
        RunKind::Noise => &["band_hz", "amplitude", "duration_s"],
        RunKind::Sweep => &[
            "band_hz",
            "amplitude",
            "duration_s",
            "fade_in_s",
            "fade_out_s",
            "silence_s",
        ],
        RunKind::FreeDecay => &["body", "force_n", "displacement_m", "duration_s"],
    };
    t.check_keys(&[RUN_COMMON, specific].concat())?;
    let fs = t.req_f64("sample_rate_hz", Rule::Positive)?;
    let block_samples = t
        .opt_int("block_samples", 1)?
        .map_or(crate::WriterOptions::default().block_samples, |n| {
            n as usize
        });
    let band_hz = t.opt_band("band_hz")?;
    let band = || -> Result<[f64; 2]> {
        let b = band_hz.ok_or_else(|| t.missing("band_hz", None))?;
        if b[1] > fs / 2.0 {
            return Err(t.invalid(
                "band_hz",
                format!("a band below the Nyquist frequency {} Hz", fs / 2.0),
                format!("a band ending at {} Hz", b[1]),
            ));
        }
        Ok(b)
    };
    let amplitude = t.opt_f64("amplitude", Rule::Positive)?.unwrap_or(1.0);
    let periods = || -> Result<usize> {
        Ok(t.opt_int("periods", 1)?
            .ok_or_else(|| t.missing("periods", None))? as usize)
    };
    let excitation = match kind {
        RunKind::Impact => unreachable!("refused above"),
        RunKind::PeriodicChirp if multisine => {
            let b = band()?;
            let rules = [Rule::NonNegative, Rule::NonNegative, Rule::NonNegative];
            let levels = t
                .opt_rows("levels", &rules, "a row [lo_hz, hi_hz, level]")?
                .unwrap_or_default();
            let mut out = Vec::with_capacity(levels.len());
            for (i, r) in levels.iter().enumerate() {
                if r[0] > r[1] {
                    return Err(Error::InvalidValue {
                        file: t.file.to_path_buf(),
                        path: format!("{}[{i}]", t.key_path("levels")),
                        expected: "[lo_hz, hi_hz, level] with lo_hz ≤ hi_hz".into(),
                        got: format!("[{}, {}, {}]", r[0], r[1], r[2]),
                    });
                }
                out.push(dsp::MultisineLevel {
                    lo_hz: r[0],
                    hi_hz: r[1],
                    level: r[2],
                });
            }
            let m = dsp::Multisine {
                band_hz: (b[0], b[1]),
                period_s: t.req_f64("period_s", Rule::Positive)?,
                n_periods: periods()?,
                sample_rate_hz: fs,
                amplitude,
                levels: out,
            };
            match m.check() {
                Ok(()) => {}
                Err(dsp::Error::InvalidParameter {
                    parameter,
                    expected,
                    got,
                }) => {
                    let key = if parameter == "n_periods" {
                        "periods"
                    } else {
                        parameter
                    };
                    return Err(t.invalid(key, expected, got));
                }
                Err(e) => {
                    return Err(t.invalid("kind", "a multisine that can be made", e.to_string()));
                }
            }
            SimExcitation::Multisine(m)
        }
        RunKind::PeriodicChirp => {
            let b = band()?;
            let shape = match t.opt_str("shape")?.as_deref() {
                None | Some("linear") => dsp::ChirpShape::Linear,
                Some("log") => dsp::ChirpShape::Logarithmic,
                Some(other) => {
                    return Err(t.invalid("shape", "linear or log", format!("{other:?}")));
                }
            };
            let n_periods = periods()?;
            SimExcitation::Chirp {
                chirp: dsp::PeriodicChirp {
                    f_start_hz: b[0],
                    f_stop_hz: b[1],
                    period_s: t.req_f64("period_s", Rule::Positive)?,
                    n_periods,
                    sample_rate_hz: fs,
                    amplitude,
                    shape,
                    whole_samples: true,
                    whole_cycles: true,
                },
                band_limited: t.opt_bool("band_limited")?.unwrap_or(false),
            }
        }
        RunKind::Noise => {
            let b = band()?;
            let duration = t.req_f64("duration_s", Rule::Positive)?;
            SimExcitation::Noise(dsp::BandNoise {
                band_hz: (b[0], b[1]),
                sample_rate_hz: fs,
                n_samples: (duration * fs).round() as usize,
                rms: amplitude,
                // A per-run generator stream, distinct from the sensor-noise streams.
                seed: seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(index as u64 + 1)),
            })
        }
        RunKind::Sweep => {
            let b = band()?;
            let d = dsp::LogSweep::default();
            let seconds = |key: &str, default: f64| -> Result<f64> {
                Ok(t.opt_f64(key, Rule::NonNegative)?.unwrap_or(default))
            };
            SimExcitation::Sweep(dsp::LogSweep {
                f_start_hz: b[0],
                f_stop_hz: b[1],
                duration_s: t.req_f64("duration_s", Rule::Positive)?,
                sample_rate_hz: fs,
                amplitude,
                fade_in_s: seconds("fade_in_s", d.fade_in_s)?,
                fade_out_s: seconds("fade_out_s", d.fade_out_s)?,
                silence_s: seconds("silence_s", d.silence_s)?,
            })
        }
        RunKind::FreeDecay => {
            let force_n = t.opt_f64("force_n", Rule::Finite)?;
            let displacement_m = t.opt_f64("displacement_m", Rule::Finite)?;
            let hold = match (force_n, displacement_m) {
                (Some(_), Some(_)) => {
                    return Err(t.invalid(
                        "displacement_m",
                        "force_n or displacement_m, not both",
                        "both",
                    ));
                }
                (None, None) => {
                    return Err(t.missing(
                        "force_n",
                        Some("or displacement_m: what holds the body before release".into()),
                    ));
                }
                (Some(0.0), _) => return Err(t.invalid("force_n", "a non-zero force", "0")),
                (_, Some(0.0)) => {
                    return Err(t.invalid("displacement_m", "a non-zero offset", "0"));
                }
                (Some(f), None) => Hold::Force(f),
                (None, Some(d)) => Hold::Displacement(d),
            };
            let body = t.req_str("body")?;
            let dofs = model.dof_names();
            let dof = dofs
                .iter()
                .position(|d| *d == body)
                .ok_or_else(|| Error::Unresolved {
                    file: t.file.to_path_buf(),
                    path: t.key_path("body"),
                    name: body.clone(),
                    what: "body or dof of the model",
                    known: dofs.clone(),
                })?;
            SimExcitation::Decay {
                dof,
                hold,
                duration_s: t.req_f64("duration_s", Rule::Positive)?,
            }
        }
    };
    // The record's length sizes every signal of the run: bounded before anything is generated.
    let (samples, key) = match &excitation {
        SimExcitation::Chirp { chirp, .. } => {
            (chirp.period_s * fs * chirp.n_periods as f64, "periods")
        }
        SimExcitation::Multisine(m) => (m.period_s * fs * m.n_periods as f64, "periods"),
        SimExcitation::Noise(n) => (n.n_samples as f64, "duration_s"),
        SimExcitation::Sweep(w) => ((w.duration_s + w.silence_s) * fs, "duration_s"),
        SimExcitation::Decay { duration_s, .. } => (duration_s * fs, "duration_s"),
    };
    if !(samples.is_finite() && samples <= MAX_RUN_SAMPLES as f64) {
        return Err(t.invalid(
            key,
            format!("a record of at most {MAX_RUN_SAMPLES} samples at {fs} Hz"),
            format!("{samples:.0} samples"),
        ));
    }
    Ok(SimulatedRun {
        name,
        sample_rate_hz: fs,
        block_samples,
        band_hz: if kind == RunKind::FreeDecay {
            None
        } else {
            band_hz
        },
        excitation,
    })
}
