//! Command-line arguments: what the user typed, checked by clap, with no I/O.
//!
//! Each command's arguments are one struct; `pipeline` validates them against the input and runs
//! the work.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Measurement and system identification for vibration-isolation experiments.
#[derive(Debug, Parser)]
#[command(name = "ident", version, about, long_about = None, propagate_version = true)]
pub struct Args {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The whole pipeline on one experiment: FRFs, predictions, the model fit (stiffness
    /// corrections and damping), nonparametric modes, violin modes and free-decay damping.
    ///
    /// Writes OUT (default DIR/report) atomically: summary.json (schema ident.summary/1) and
    /// frf.parquet. Nothing else is written inside the experiment directory.
    #[command(
        after_help = "Examples:\n  ident run fixtures/three-mass\n  ident run fixtures/three-mass --out /tmp/three-mass-report --quiet"
    )]
    Run(RunArgs),
    /// Draft a model-free experiment.toml in DIR from recordings: the channels, which one is the
    /// input, their units, and each run's kind, band and period, guessed from the channel names
    /// and the signals and marked `# guessed:` for you to confirm.
    ///
    /// Writes DIR/experiment.toml only (never over an existing one); recordings inside DIR are
    /// named relative to it, others by their absolute path. Channels every recording has are
    /// kept; voltage, current, temperature, trigger and time channels are left out with a note.
    #[command(
        after_help = "Examples:\n  ident init my-test my-test/runs/chirp.mcap my-test/runs/decay.mcap\n  ident init gvt runs/noise.csv --sample-rate-hz 4096"
    )]
    Init(InitArgs),
    /// Show what a recording holds: groups, channels, rate, duration and per-channel statistics.
    ///
    /// The recording is validated like in every command; an invalid one is refused (exit 2).
    #[command(
        after_help = "Examples:\n  ident inspect fixtures/python-mcap/two-groups.mcap\n  ident inspect runs/noise.csv --sample-rate-hz 4096 --json"
    )]
    Inspect(InspectArgs),
    /// Validate an experiment (its manifest and every recording it names) without analysing it.
    #[command(after_help = "Example:\n  ident check fixtures/three-mass")]
    Check(CheckArgs),
    /// The spectral stage alone: FRFs of every run and the stitched FRF of every output channel.
    ///
    /// Writes OUT/frf.parquet (columns channel, band, f_hz, re, im, coherence, rel_err; band is a
    /// run name or `stitched`) and OUT/frf-summary.json.
    #[command(after_help = "Example:\n  ident frf fixtures/three-mass --out /tmp/three-mass-frf")]
    Frf(FrfArgs),
    /// Compare experiments: per link, the stiffness corrections with error bars side by side;
    /// modes predicted against fitted; damping; one verdict per experiment.
    ///
    /// Each DIR is an experiment directory or an output directory of `ident run` (holding
    /// summary.json). An experiment's DIR/report/summary.json is used when it is newer than the
    /// manifest and every recording; otherwise the experiment is analysed again (nothing is
    /// written inside it). Writes OUT/compare.html and OUT/compare.json atomically.
    #[command(
        after_help = "Example:\n  ident compare fixtures/one-mass fixtures/two-mass fixtures/three-mass --out /tmp/compare"
    )]
    Compare(CompareArgs),
    /// The nominal (design) model alone: modes, link stiffnesses with violin and internal-mode
    /// frequencies, attenuation, optimum rod lengths and parameter sweeps.
    #[command(
        after_help = "Examples:\n  ident predict fixtures/three-mass\n  ident predict fixtures/three-mass --at 100 700 --json\n  ident predict fixtures/three-mass --optimize-length wire3 --at 700\n  ident predict fixtures/lateral --sweep cart_damping_lb_s_per_in=0:0.01:0.1"
    )]
    Predict(PredictArgs),
    /// Write a virtual experiment (recordings, nominal manifest and truth) from a simulation spec:
    /// a truth model, an excitation plan and a sensor model.
    ///
    /// SPEC is a TOML file with `schema = "ident.simulation/1"` (see fixtures/specs/README.md).
    /// OUT gets experiment.toml, truth.toml, README.md and runs/*.mcap, written atomically; the
    /// same SPEC always gives byte-identical files.
    #[command(
        after_help = "Example:\n  ident simulate fixtures/specs/three-mass.toml --out fixtures/three-mass"
    )]
    Simulate(SimulateArgs),
    /// Design the test that reaches the uncertainties you need, before you shake: bands,
    /// periods, sample rates and drive levels from the Fisher information of the fit at the
    /// prior, the shortest test that meets every target within the shaker's limits.
    ///
    /// The noise comes from the channels' noise_asd or from the recorded runs, the limits from
    /// `[shaker]` or from the recorded runs. Writes OUT atomically: plan.toml (a simulation spec
    /// that `ident simulate` executes as it is, its `[[run]]` tables the signal generator's
    /// settings), excitation-BAND.csv (one period of each band's drive signal), plan.json
    /// (schema ident.plan/1) and plan.html.
    #[command(
        after_help = "Examples:\n  ident plan fixtures/three-mass --target correction_std=0.002 --target zeta_rel_std=0.05 --out /tmp/plan\n  ident plan fixtures/three-mass --target correction_std=1e-4 --prior fixtures/three-mass/report/summary.json --out /tmp/plan2"
    )]
    Plan(PlanArgs),
}

/// Arguments of `ident run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The experiment directory (holding experiment.toml).
    pub dir: PathBuf,
    /// The output directory, written atomically [default: DIR/report].
    #[arg(long, value_name = "OUT")]
    pub out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write OUT/recording.rrd for the Rerun viewer: the time series of every run, the
    /// measured, predicted and fitted FRFs and the decay envelopes. Needs a build with the
    /// `rerun` cargo feature.
    #[arg(long)]
    pub rerun: bool,
}

/// Arguments of `ident init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// The experiment directory to write experiment.toml into (created when missing).
    pub dir: PathBuf,
    /// The recordings, one run each: .mcap, .csv or .parquet.
    #[arg(required = true, num_args = 1.., value_name = "RECORDING")]
    pub recordings: Vec<PathBuf>,
    /// Sample rate of CSV/Parquet files that have no `time_s` column.
    #[arg(long, value_name = "HZ", value_parser = positive_f64)]
    pub sample_rate_hz: Option<f64>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `ident inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// The recording: .mcap, .csv or .parquet.
    pub file: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Sample rate of a CSV/Parquet file that has no `time_s` column.
    #[arg(long, value_name = "HZ", value_parser = positive_f64)]
    pub sample_rate_hz: Option<f64>,
}

/// Arguments of `ident check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The experiment directory (holding experiment.toml).
    pub dir: PathBuf,
}

/// Arguments of `ident frf`.
#[derive(Debug, clap::Args)]
pub struct FrfArgs {
    /// The experiment directory (holding experiment.toml).
    pub dir: PathBuf,
    /// The output directory, written atomically [default: DIR/report].
    #[arg(long, value_name = "OUT")]
    pub out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `ident compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Experiment directories or `ident run` output directories, in the order to show them.
    #[arg(required = true, num_args = 1.., value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// The output directory, written atomically.
    #[arg(long, value_name = "OUT")]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `ident simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The simulation spec (TOML, schema "ident.simulation/1").
    pub spec: PathBuf,
    /// The experiment directory to write (replaced only if it is itself a simulation output).
    #[arg(long, value_name = "OUT")]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One target of `ident plan --target KEY=VALUE`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// `correction_std=V`: every link's correction known to ±V.
    CorrectionStd(f64),
    /// `zeta_rel_std=V`: every link's damping ratio known to ±V relative.
    ZetaRelStd(f64),
    /// `f_rel_std=V`: every fitted mode's frequency known to ±V relative.
    FRelStd(f64),
    /// `violin=found`: every predicted violin mode in the analysis range found.
    ViolinFound,
}

fn parse_target(text: &str) -> Result<Target, String> {
    let Some((key, value)) = text.split_once('=') else {
        return Err(format!("expected KEY=VALUE, got `{text}`"));
    };
    let number = || positive_f64(value.trim()).map_err(|e| format!("{key}: {e}"));
    match key.trim() {
        "correction_std" => Ok(Target::CorrectionStd(number()?)),
        "zeta_rel_std" => Ok(Target::ZetaRelStd(number()?)),
        "f_rel_std" => Ok(Target::FRelStd(number()?)),
        "violin" if value.trim() == "found" => Ok(Target::ViolinFound),
        "violin" => Err(format!("violin: expected `found`, got `{value}`")),
        other => Err(format!(
            "unknown target `{other}`; valid: correction_std, zeta_rel_std, f_rel_std, violin"
        )),
    }
}

/// What drives a planned band (`ident plan --excitation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Excitation {
    /// A band-limited periodic chirp.
    Chirp,
    /// A multisine shaped to the band's modes.
    Multisine,
}

/// Arguments of `ident plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The experiment directory (holding experiment.toml with a model).
    pub dir: PathBuf,
    /// A target, KEY=VALUE: correction_std (every link's correction_std at most VALUE),
    /// zeta_rel_std (every link's zeta_fit_std / zeta_fit at most VALUE) or f_rel_std (every
    /// fitted mode's f_fit_std_hz / f_fit_hz at most VALUE), or violin=found (every predicted
    /// violin mode in the analysis range found by the violin search, with probability 0.9).
    /// Repeat for several.
    #[arg(long = "target", value_name = "KEY=VALUE", required = true, value_parser = parse_target)]
    pub targets: Vec<Target>,
    /// A summary.json of `ident run` on this experiment: plan on its fitted model instead of the
    /// design model (its mode frequencies are then known to 3σ of the fit, at least 1 %).
    #[arg(long, value_name = "SUMMARY")]
    pub prior: Option<PathBuf>,
    /// The relative uncertainty of the design model's mode frequencies, which every band must
    /// cover [default: 0.2].
    #[arg(long, value_name = "U", value_parser = positive_f64)]
    pub frequency_uncertainty: Option<f64>,
    /// For violin=found, the coupling ε of the violin modes into each wire's stiffness where no
    /// earlier fit measured them [default: 0.05].
    #[arg(long, value_name = "EPS", value_parser = positive_f64)]
    pub violin_coupling: Option<f64>,
    /// For violin=found, the damping ratio of each violin mode no earlier fit measured
    /// [default: 0.002].
    #[arg(long, value_name = "ZETA", value_parser = positive_f64)]
    pub violin_damping: Option<f64>,
    /// For violin=found, the relative uncertainty of each predicted violin frequency no earlier
    /// fit measured; its band covers it, and it must be found anywhere within it
    /// [default: 0.05].
    #[arg(long, value_name = "U", value_parser = non_negative_f64)]
    pub violin_uncertainty: Option<f64>,
    /// What drives each planned band: a band-limited periodic chirp (the same density over the
    /// band) or a multisine (full level over the regions of the band's modes, a tenth of it
    /// between them).
    #[arg(long, value_enum, default_value_t = Excitation::Chirp)]
    pub excitation: Excitation,
    /// The seed plan.toml gives the simulated execution's noise (at most 2^63 − 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    pub seed: u64,
    /// The output directory, written atomically.
    #[arg(long, value_name = "OUT")]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `ident predict`.
#[derive(Debug, clap::Args)]
pub struct PredictArgs {
    /// The experiment directory (holding experiment.toml).
    pub dir: PathBuf,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Frequencies for the FRF and attenuation table (or for --optimize-length), Hz. The FRFs are
    /// those of the output channels, in each channel's quantity over the input channel's.
    #[arg(long, value_name = "F_HZ", num_args = 1.., value_parser = positive_f64)]
    pub at: Vec<f64>,
    /// Sweep a named model parameter and list the modes at each value: PARAM=START:STEP:STOP.
    #[arg(long, value_name = "PARAM=START:STEP:STOP")]
    pub sweep: Option<Sweep>,
    /// The length of this chain link (a rod sized by its load) that isolates best at --at.
    #[arg(long, value_name = "LINK")]
    pub optimize_length: Option<String>,
}

/// A parameter sweep `PARAM=START:STEP:STOP` (inclusive of STOP within rounding).
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The parameter name, e.g. `wire1.stiffness`.
    pub param: String,
    /// First value.
    pub start: f64,
    /// Increment (non-zero, towards `stop`).
    pub step: f64,
    /// Last value.
    pub stop: f64,
}

/// The most values a sweep may list.
pub const MAX_SWEEP_POINTS: usize = 10_000;

impl Sweep {
    /// The swept values.
    pub fn values(&self) -> Vec<f64> {
        let n = ((self.stop - self.start) / self.step + 1e-9).floor() as usize;
        (0..=n).map(|i| self.start + i as f64 * self.step).collect()
    }
}

impl std::str::FromStr for Sweep {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (param, range) = text
            .split_once('=')
            .ok_or_else(|| format!("expected PARAM=START:STEP:STOP, got `{text}`"))?;
        let parts: Vec<&str> = range.split(':').collect();
        let [start, step, stop] = parts.as_slice() else {
            return Err(format!(
                "expected START:STEP:STOP after `{param}=`, got `{range}`"
            ));
        };
        let num = |what: &str, v: &str| -> Result<f64, String> {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{what} `{v}` is not a finite number"))
        };
        let (start, step, stop) = (num("START", start)?, num("STEP", step)?, num("STOP", stop)?);
        if param.trim().is_empty() {
            return Err("the parameter name before `=` is empty".into());
        }
        if step == 0.0 || (stop - start) * step < 0.0 {
            return Err(format!(
                "STEP {step} does not lead from START {start} to STOP {stop}"
            ));
        }
        if ((stop - start) / step).abs() > MAX_SWEEP_POINTS as f64 {
            return Err(format!(
                "more than {MAX_SWEEP_POINTS} values; use a larger STEP"
            ));
        }
        Ok(Sweep {
            param: param.trim().to_string(),
            start,
            step,
            stop,
        })
    }
}

/// A finite number greater than zero.
fn positive_f64(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a positive finite number, got {v}")),
        Err(e) => Err(format!("not a number: {e}")),
    }
}

/// A finite number at least zero.
fn non_negative_f64(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number at least 0, got {v}")),
        Err(e) => Err(format!("not a number: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Args::command().debug_assert();
    }

    #[test]
    fn sweeps_parse_and_refuse_nonsense() {
        let s: Sweep = "wire1.stiffness=1e5:1e5:3e5".parse().unwrap();
        assert_eq!(s.param, "wire1.stiffness");
        assert_eq!(s.values().len(), 3);
        for bad in ["k=1:0:3", "k=3:1:1", "k=1:2", "=1:1:2", "k1:1:2", "k=a:1:2"] {
            assert!(bad.parse::<Sweep>().is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn positive_numbers_only() {
        assert_eq!(positive_f64("4096"), Ok(4096.0));
        for bad in ["0", "-5", "inf", "NaN", "fast"] {
            assert!(positive_f64(bad).is_err(), "{bad} accepted");
        }
    }
}
