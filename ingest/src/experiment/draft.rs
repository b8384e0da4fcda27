//! A draft `experiment.toml` for recordings that have none (`ident init`): a model-free
//! manifest whose guesses are marked with a `# guessed:` comment for the user to confirm.
//!
//! What is guessed, and from what:
//! - **Quantity and unit** of a channel from its name ([`guess_unit`]): `force`, `hammer`,
//!   `load` or `cell` → force in N; `acc` → m/s²; `vel` → m/s; `disp`, `pos`, `lvdt` → m;
//!   anything else → acceleration in m/s², the commonest sensor.
//! - **The input channel** ([`guess_input`]): the first force channel, else the first channel
//!   whose name says excitation (`input`, `ref`, `exc`, `drive`, `shaker`, `base`), else the
//!   first channel.
//! - **The run kind and band** from the signals (`dsp::recognise_excitation`), mapped by
//!   [`DraftRun::recognised`]: periodic → `periodic-chirp` with `period_s`, sweep → `sweep`,
//!   free decay → `free-decay`, impulsive records (hammer hits) → `impact` (its band read off
//!   the force when the run is analysed), noise → `noise`.
//!
//! The text is written line by line so that every guess carries its comment; values go through
//! `toml`'s own encoder, so any channel or file name is quoted correctly.

use dsp::RecognisedExcitation;

use super::{ChannelRole, EXPERIMENT_SCHEMA, RunKind, Unit};

/// A manifest to be written for the user to confirm.
#[derive(Debug, Clone, PartialEq)]
pub struct Draft {
    /// `name`.
    pub name: String,
    /// `description`.
    pub description: String,
    /// The channels, input first.
    pub channels: Vec<DraftChannel>,
    /// The runs.
    pub runs: Vec<DraftRun>,
    /// Comment lines for the top of the file (what was left out, what to check).
    pub notes: Vec<String>,
}

/// One `[[channel]]` of a draft.
#[derive(Debug, Clone, PartialEq)]
pub struct DraftChannel {
    /// The recording's channel name.
    pub name: String,
    /// Input or output.
    pub role: ChannelRole,
    /// The unit (the quantity follows from it).
    pub unit: Unit,
    /// What was guessed about it.
    pub guessed: Vec<String>,
}

/// One `[[run]]` of a draft.
#[derive(Debug, Clone, PartialEq)]
pub struct DraftRun {
    /// The run name.
    pub name: String,
    /// The recording, as the manifest names it.
    pub file: String,
    /// The excitation.
    pub kind: RunKind,
    /// The excitation band, Hz (not for free decays).
    pub band_hz: Option<[f64; 2]>,
    /// The period, s (periodic runs).
    pub period_s: Option<f64>,
    /// The sample rate of a table without a `time_s` column, Hz.
    pub sample_rate_hz: Option<f64>,
    /// What was guessed about it, and how.
    pub guessed: Vec<String>,
}

/// The unit a channel named `name` most likely records, and whether the name said so (`false`
/// when it is the default, acceleration).
pub fn guess_unit(name: &str) -> (Unit, bool) {
    let n = name.to_ascii_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| n.contains(w));
    if has(&["force", "hammer", "load", "cell"]) {
        (Unit::Newton, true)
    } else if has(&["acc"]) {
        (Unit::MetrePerSecondSquared, true)
    } else if has(&["vel"]) {
        (Unit::MetrePerSecond, true)
    } else if has(&["disp", "pos", "lvdt"]) {
        (Unit::Metre, true)
    } else {
        (Unit::MetrePerSecondSquared, false)
    }
}

/// The index of the channel most likely to be the excitation among `names` (`None` when there
/// are none): the first force channel, else the first whose name says excitation, else 0.
pub fn guess_input(names: &[String]) -> Option<usize> {
    if names.is_empty() {
        return None;
    }
    let says = |words: &[&str]| {
        names.iter().position(|n| {
            let n = n.to_ascii_lowercase();
            words.iter().any(|w| n.contains(w))
        })
    };
    says(&["force", "hammer", "load", "cell"])
        .or_else(|| says(&["input", "ref", "exc", "drive", "shaker", "base"]))
        .or(Some(0))
}

impl DraftRun {
    /// A run of recording `file` whose signals look like `recognised` at `sample_rate_hz`.
    pub fn recognised(
        name: String,
        file: String,
        recognised: &RecognisedExcitation,
        sample_rate_hz: f64,
    ) -> DraftRun {
        let band = recognised.band_hz().map(|(lo, hi)| [lo, hi]);
        let (kind, period_s, guessed) = match recognised {
            RecognisedExcitation::Periodic {
                period_samples,
                periodic_fraction,
                ..
            } => (
                RunKind::PeriodicChirp,
                Some(period_samples / sample_rate_hz),
                format!(
                    "the input repeats every {period_samples} samples ({:.1} % of its energy is \
                     periodic); the band spans its excited lines",
                    100.0 * periodic_fraction
                ),
            ),
            RecognisedExcitation::Sweep { rising, .. } => (
                RunKind::Sweep,
                None,
                format!(
                    "the input is one tone whose frequency {} through the band",
                    if *rising { "rises" } else { "falls" }
                ),
            ),
            RecognisedExcitation::Impulsive { hits, .. } => (
                RunKind::Impact,
                None,
                format!(
                    "the input is {hits} impulse(s) (hammer hits); each is checked, windowed and \
                     averaged when the run is analysed"
                ),
            ),
            RecognisedExcitation::FreeDecay { decay_ratio } => (
                RunKind::FreeDecay,
                None,
                format!(
                    "an output dies away ({decay_ratio:.0}× from the first to the last tenth) \
                     while the input is not an excitation"
                ),
            ),
            RecognisedExcitation::Noise { .. } => (
                RunKind::Noise,
                None,
                "the input is neither periodic, a sweep nor impulsive; the band is where its \
                 spectrum is within 20 dB of its peak"
                    .to_string(),
            ),
        };
        DraftRun {
            name,
            file,
            kind,
            band_hz: if kind.gives_frf() && kind != RunKind::Impact {
                band
            } else {
                None
            },
            period_s,
            sample_rate_hz: None,
            guessed: vec![guessed],
        }
    }
}

impl Draft {
    /// The manifest text.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        let mut line = |s: &str| {
            out.push_str(s);
            out.push('\n');
        };
        line("# A model-free manifest written by `ident init` from the recordings below.");
        line("# Lines marked `guessed:` come from the channel names and the signals: confirm them");
        line("# (docs/formats/experiment.md says what every key means), then `ident check` it.");
        for n in &self.notes {
            line(&format!("# {n}"));
        }
        line(&format!("schema = {}", string(EXPERIMENT_SCHEMA)));
        line(&format!("name = {}", string(&self.name)));
        line(&format!("description = {}", string(&self.description)));
        for c in &self.channels {
            line("");
            line("[[channel]]");
            for g in &c.guessed {
                line(&format!("# guessed: {g}"));
            }
            line(&format!("name = {}", string(&c.name)));
            line(&format!("role = {}", string(c.role.into())));
            line(&format!(
                "quantity = {}",
                string(<&str>::from(c.unit.quantity()))
            ));
            line(&format!("unit = {}", string(c.unit.as_str())));
        }
        for r in &self.runs {
            line("");
            line("[[run]]");
            for g in &r.guessed {
                line(&format!("# guessed: {g}"));
            }
            line(&format!("name = {}", string(&r.name)));
            line(&format!("file = {}", string(&r.file)));
            line(&format!("kind = {}", string(r.kind.into())));
            if let Some([lo, hi]) = r.band_hz {
                line(&format!("band_hz = [{}, {}]", number(lo), number(hi)));
            }
            if let Some(p) = r.period_s {
                line(&format!("period_s = {}", number(p)));
            }
            if let Some(fs) = r.sample_rate_hz {
                line(&format!("sample_rate_hz = {}", number(fs)));
            }
        }
        out
    }
}

/// A TOML basic string.
fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A TOML float (always with a decimal point or exponent).
fn number(v: f64) -> String {
    toml::Value::Float(v).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Experiment;
    use std::path::Path;

    #[test]
    fn names_give_units_and_the_input() {
        assert_eq!(guess_unit("Force_1"), (Unit::Newton, true));
        assert_eq!(guess_unit("acc_wing"), (Unit::MetrePerSecondSquared, true));
        assert_eq!(guess_unit("vel3"), (Unit::MetrePerSecond, true));
        assert_eq!(guess_unit("LVDT"), (Unit::Metre, true));
        assert_eq!(guess_unit("ch7"), (Unit::MetrePerSecondSquared, false));
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(guess_input(&names(&["acc1", "acc2", "hammer"])), Some(2));
        assert_eq!(guess_input(&names(&["disk1", "base", "disk2"])), Some(1));
        assert_eq!(guess_input(&names(&["a", "b"])), Some(0));
        assert_eq!(guess_input(&[]), None);
    }

    #[test]
    fn the_draft_is_a_valid_manifest_that_says_what_it_guessed() {
        let periodic = RecognisedExcitation::Periodic {
            period_samples: 8192.0,
            periodic_fraction: 0.97,
            band_hz: (2.0, 15.0),
        };
        let decay = RecognisedExcitation::FreeDecay { decay_ratio: 40.0 };
        let draft = Draft {
            name: "f16 \"level 3\"".into(),
            description: "two runs".into(),
            channels: vec![
                DraftChannel {
                    name: "force".into(),
                    role: ChannelRole::Input,
                    unit: Unit::Newton,
                    guessed: vec!["the input: its name says force".into()],
                },
                DraftChannel {
                    name: "acc wing".into(),
                    role: ChannelRole::Output,
                    unit: Unit::MetrePerSecondSquared,
                    guessed: Vec::new(),
                },
            ],
            runs: vec![
                DraftRun {
                    sample_rate_hz: Some(400.0),
                    ..DraftRun::recognised("msine".into(), "runs/a b.csv".into(), &periodic, 400.0)
                },
                DraftRun::recognised("decay".into(), "runs/decay.csv".into(), &decay, 400.0),
            ],
            notes: vec!["channel `time` left out".into()],
        };
        let text = draft.to_toml();
        assert!(text.contains("# guessed: the input repeats every 8192 samples (97.0 %"));
        assert!(text.contains("# channel `time` left out"));
        // The manifest names files that do not exist here: parse it in a directory that has
        // them.
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("runs")).unwrap();
        for f in ["a b.csv", "decay.csv"] {
            std::fs::write(dir.path().join("runs").join(f), "force,acc wing\n1,2\n").unwrap();
        }
        let exp = Experiment::from_str(&text, &dir.path().join("experiment.toml"))
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(exp.name, "f16 \"level 3\"");
        assert_eq!(exp.channels.len(), 2);
        assert_eq!(exp.channels[1].name, "acc wing");
        assert_eq!(exp.runs[0].kind, RunKind::PeriodicChirp);
        assert_eq!(exp.runs[0].band_hz, Some([2.0, 15.0]));
        assert_eq!(exp.runs[0].period_s, Some(20.48));
        assert_eq!(exp.runs[0].sample_rate_hz, Some(400.0));
        assert_eq!(exp.runs[0].file, Path::new("runs/a b.csv"));
        assert_eq!(exp.runs[1].kind, RunKind::FreeDecay);
        assert_eq!(exp.runs[1].band_hz, None);
    }
}
