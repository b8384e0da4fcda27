//! `compare.json` and `compare.html`: several experiments side by side.
//!
//! Links are aligned by name: a link name found in two or more experiments (or every link, when
//! only one experiment is compared) is *shared* and gets one row with a cell per experiment;
//! the others are listed separately with the experiment they belong to. Modes are aligned by
//! their 1-based index. Each experiment gets the same [`Verdict`] as its own report.
use serde::{Deserialize, Serialize};

use crate::format::{MISSING, opt, pm};
use crate::html::{
    correction_class, link_row_cells, plot_error, render, tolerance_text, verdict_class,
};
use crate::plots::{self, CorrectionPoint};
use crate::{Error, Exporter, LinkResult, Summary, Verdict};

/// The schema tag of `compare.json`.
pub const COMPARE_SCHEMA: &str = "ident.compare/1";

/// The input of a comparison: the summaries of the experiments, in display order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CompareData {
    /// The experiments.
    pub experiments: Vec<NamedSummary>,
}

/// One experiment of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedSummary {
    /// The display name (e.g. the experiment directory name; distinct per experiment).
    pub name: String,
    /// Its `summary.json`.
    pub summary: Summary,
}

/// `compare.json`: the aligned comparison (also what `compare.html` shows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Always [`COMPARE_SCHEMA`].
    pub schema: String,
    /// The experiments, in input order; every `per_experiment` vector is aligned with it.
    pub experiments: Vec<ComparedExperiment>,
    /// Links whose name appears in two or more experiments.
    pub shared_links: Vec<LinkComparison>,
    /// Links that appear in one experiment only.
    pub unshared_links: Vec<UnsharedLink>,
    /// Modes aligned by index.
    pub modes: Vec<ModeComparison>,
    /// Every free-decay damping estimate.
    pub decays: Vec<DecayComparison>,
    /// Each measured mode of the lowest-level experiment followed through the others by
    /// increasing excitation level (`identify::level_dependence`); empty with fewer than two
    /// experiments that state a level (`runs[].input_rms`).
    #[serde(default)]
    pub level_dependence: Vec<identify::ModeTrack>,
    /// Quality problems of the comparison: `level-dependent` for every mode that moves with
    /// level by more than 3σ.
    #[serde(default)]
    pub warnings: Vec<crate::WarningEntry>,
}

/// The excitation level of an experiment: the mean input RMS of the FRF runs its FRFs are
/// stitched from (`frf[].bands`; every FRF run when it lists none), `None` when no such run
/// states one.
pub fn excitation_level(s: &Summary) -> Option<f64> {
    let stitched = |name: &str| {
        s.frf
            .first()
            .is_none_or(|f| f.bands.is_empty() || f.bands.iter().any(|b| b == name))
    };
    let levels: Vec<f64> = s
        .runs
        .iter()
        .filter(|r| r.kind != "free-decay" && stitched(&r.name))
        .filter_map(|r| r.input_rms)
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    (!levels.is_empty()).then(|| levels.iter().sum::<f64>() / levels.len() as f64)
}

/// One experiment's headline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparedExperiment {
    /// The display name.
    pub name: String,
    /// The experiment name from its summary.
    pub experiment: String,
    /// The verdict on its link corrections.
    pub verdict: Verdict,
    /// The number of warnings in its summary.
    pub n_warnings: usize,
}

/// The fitted values of one link in one experiment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkValues {
    /// k_fit / k_pred.
    pub correction: Option<f64>,
    /// One standard deviation of `correction`.
    pub correction_std: Option<f64>,
    /// Fitted stiffness, N/m.
    pub k_fit_n_per_m: Option<f64>,
    /// Fitted damping ratio.
    pub zeta_fit: Option<f64>,
    /// One standard deviation of `zeta_fit`.
    pub zeta_fit_std: Option<f64>,
}

impl From<&LinkResult> for LinkValues {
    fn from(l: &LinkResult) -> Self {
        LinkValues {
            correction: l.correction,
            correction_std: l.correction_std,
            k_fit_n_per_m: l.k_fit_n_per_m,
            zeta_fit: l.zeta_fit,
            zeta_fit_std: l.zeta_fit_std,
        }
    }
}

/// A link shared by several experiments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkComparison {
    /// The link name.
    pub name: String,
    /// Its values in each experiment (`None` where the experiment has no such link).
    pub per_experiment: Vec<Option<LinkValues>>,
}

/// A link found in one experiment only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnsharedLink {
    /// The link name.
    pub name: String,
    /// The display name of the experiment it belongs to.
    pub experiment: String,
    /// Its values.
    pub values: LinkValues,
}

/// One mode in one experiment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModeValues {
    /// Predicted natural frequency, Hz.
    pub f_pred_hz: Option<f64>,
    /// Fitted natural frequency, Hz.
    pub f_fit_hz: Option<f64>,
    /// Measured natural frequency, Hz.
    pub f_meas_hz: Option<f64>,
    /// Predicted damping ratio.
    pub zeta_pred: Option<f64>,
    /// Fitted damping ratio.
    pub zeta_fit: Option<f64>,
    /// Measured damping ratio.
    pub zeta_meas: Option<f64>,
}

/// A mode index across experiments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeComparison {
    /// 1-based mode index.
    pub index: usize,
    /// Its values in each experiment (`None` where the experiment has no such mode).
    pub per_experiment: Vec<Option<ModeValues>>,
}

/// One free-decay damping estimate of one experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecayComparison {
    /// The display name of the experiment.
    pub experiment: String,
    /// The run name.
    pub run: String,
    /// The channel.
    pub channel: String,
    /// Frequency of the decaying mode, Hz.
    pub f_hz: Option<f64>,
    /// Damping ratio.
    pub zeta: Option<f64>,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// The estimator.
    pub method: Option<String>,
}

impl Comparison {
    /// Aligns the experiments of `data` (see the module docs).
    pub fn new(data: &CompareData) -> Self {
        let exps = &data.experiments;
        let n = exps.len();
        let mut names: Vec<&str> = Vec::new();
        for e in exps {
            for l in &e.summary.links {
                if !names.contains(&l.name.as_str()) {
                    names.push(&l.name);
                }
            }
        }
        let mut shared_links = Vec::new();
        let mut unshared_links = Vec::new();
        for name in names {
            let per: Vec<Option<LinkValues>> = exps
                .iter()
                .map(|e| {
                    e.summary
                        .links
                        .iter()
                        .find(|l| l.name == name)
                        .map(LinkValues::from)
                })
                .collect();
            let count = per.iter().filter(|v| v.is_some()).count();
            if count >= 2 || n == 1 {
                shared_links.push(LinkComparison {
                    name: name.to_string(),
                    per_experiment: per,
                });
            } else if let Some((i, v)) = per
                .into_iter()
                .enumerate()
                .find_map(|(i, v)| v.map(|v| (i, v)))
            {
                unshared_links.push(UnsharedLink {
                    name: name.to_string(),
                    experiment: exps[i].name.clone(),
                    values: v,
                });
            }
        }
        let mut indices: Vec<usize> = exps
            .iter()
            .flat_map(|e| e.summary.modes.iter().map(|m| m.index))
            .collect();
        indices.sort_unstable();
        indices.dedup();
        let modes = indices
            .into_iter()
            .map(|index| ModeComparison {
                index,
                per_experiment: exps
                    .iter()
                    .map(|e| {
                        e.summary
                            .modes
                            .iter()
                            .find(|m| m.index == index)
                            .map(|m| ModeValues {
                                f_pred_hz: m.f_pred_hz,
                                f_fit_hz: m.f_fit_hz,
                                f_meas_hz: m.f_meas_hz,
                                zeta_pred: m.zeta_pred,
                                zeta_fit: m.zeta_fit,
                                zeta_meas: m.zeta_meas,
                            })
                    })
                    .collect(),
            })
            .collect();
        let decays = exps
            .iter()
            .flat_map(|e| {
                e.summary.decays.iter().map(|d| DecayComparison {
                    experiment: e.name.clone(),
                    run: d.run.clone(),
                    channel: d.channel.clone(),
                    f_hz: d.f_hz,
                    zeta: d.zeta,
                    zeta_std: d.zeta_std,
                    method: d.method.clone(),
                })
            })
            .collect();
        let levels: Vec<identify::LevelModes> = exps
            .iter()
            .filter_map(|e| {
                Some(identify::LevelModes {
                    name: &e.name,
                    level: excitation_level(&e.summary)?,
                    modes: &e.summary.measured_modes,
                })
            })
            .collect();
        let level_dependence = identify::level_dependence(&levels);
        let warnings = crate::level_warnings(&level_dependence);
        Comparison {
            schema: COMPARE_SCHEMA.to_string(),
            experiments: exps
                .iter()
                .map(|e| ComparedExperiment {
                    name: e.name.clone(),
                    experiment: e.summary.experiment.clone(),
                    verdict: Verdict::from_summary(&e.summary),
                    n_warnings: e.summary.warnings.len(),
                })
                .collect(),
            shared_links,
            unshared_links,
            modes,
            decays,
            level_dependence,
            warnings,
        }
    }
}

/// `compare.json`.
pub struct CompareJson<'a> {
    comparison: &'a Comparison,
}

impl<'a> CompareJson<'a> {
    /// The exporter of `comparison`.
    pub fn new(comparison: &'a Comparison) -> Self {
        CompareJson { comparison }
    }
}

impl Exporter for CompareJson<'_> {
    fn file_name(&self) -> &str {
        "compare.json"
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        crate::JsonFile::new("compare.json", self.comparison).serialize()
    }
}

/// `compare.html`: verdicts, a corrections plot with error bars, and the aligned tables.
pub struct CompareHtml<'a> {
    comparison: &'a Comparison,
    version: &'a str,
}

impl<'a> CompareHtml<'a> {
    /// The exporter of `comparison`; `version` is shown in the page footer (e.g. `ident 0.1.0`).
    pub fn new(comparison: &'a Comparison, version: &'a str) -> Self {
        CompareHtml {
            comparison,
            version,
        }
    }
}

const HTML_FILE: &str = "compare.html";

#[derive(Serialize)]
struct ExperimentView {
    name: String,
    colour: String,
    verdict: String,
    verdict_class: &'static str,
    warnings: usize,
}

#[derive(Serialize)]
struct RowView {
    name: String,
    cells: Vec<String>,
}

#[derive(Serialize)]
struct UnsharedView {
    name: String,
    experiment: String,
    correction: String,
    zeta_fit: String,
}

#[derive(Serialize)]
struct PairView {
    pred: String,
    fit: String,
}

#[derive(Serialize)]
struct ModeRowView {
    index: usize,
    cells: Vec<PairView>,
}

#[derive(Serialize)]
struct DecayView {
    experiment: String,
    run: String,
    channel: String,
    f: String,
    zeta: String,
    method: String,
}

#[derive(Serialize)]
struct CompareView {
    version: String,
    tolerance: String,
    experiments: Vec<ExperimentView>,
    svg: String,
    shared_links: Vec<RowView>,
    unshared_links: Vec<UnsharedView>,
    modes: Vec<ModeRowView>,
    damping: Vec<RowView>,
    decays: Vec<DecayView>,
    warnings: Vec<crate::WarningEntry>,
    /// The modes followed across levels, with their colours, and the plots.
    levels: crate::html::LevelView,
}

fn values_as_link(v: &LinkValues) -> LinkResult {
    LinkResult {
        correction: v.correction,
        correction_std: v.correction_std,
        zeta_fit: v.zeta_fit,
        zeta_fit_std: v.zeta_fit_std,
        k_fit_n_per_m: v.k_fit_n_per_m,
        ..Default::default()
    }
}

impl Exporter for CompareHtml<'_> {
    fn file_name(&self) -> &str {
        HTML_FILE
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let c = self.comparison;
        let link_names: Vec<String> = c.shared_links.iter().map(|l| l.name.clone()).collect();
        let points: Vec<CorrectionPoint> = c
            .shared_links
            .iter()
            .enumerate()
            .flat_map(|(li, l)| {
                l.per_experiment
                    .iter()
                    .enumerate()
                    .filter_map(move |(ei, v)| {
                        let v = v.as_ref()?;
                        Some(CorrectionPoint {
                            link: li,
                            experiment: ei,
                            correction: v.correction.filter(|c| c.is_finite())?,
                            std: v.correction_std,
                        })
                    })
            })
            .collect();
        let svg = if link_names.is_empty() {
            String::new()
        } else {
            plots::corrections_svg(&link_names, c.experiments.len(), &points)
                .map_err(|e| plot_error(HTML_FILE, "corrections plot", e))?
        };
        let cell = |v: &Option<LinkValues>, f: &dyn Fn(&LinkResult) -> String| {
            v.as_ref()
                .map_or(MISSING.to_string(), |v| f(&values_as_link(v)))
        };
        let shared_rows = c
            .shared_links
            .iter()
            .map(|l| RowView {
                name: l.name.clone(),
                cells: l
                    .per_experiment
                    .iter()
                    .map(|v| {
                        cell(v, &|x: &LinkResult| {
                            let text = link_row_cells(x).0;
                            if correction_class(x) == "bad" {
                                format!("{text} ✗")
                            } else {
                                text
                            }
                        })
                    })
                    .collect(),
            })
            .collect();
        let mut damping: Vec<RowView> = c
            .shared_links
            .iter()
            .map(|l| RowView {
                name: l.name.clone(),
                cells: l
                    .per_experiment
                    .iter()
                    .map(|v| cell(v, &|x: &LinkResult| link_row_cells(x).1))
                    .collect(),
            })
            .collect();
        for u in &c.unshared_links {
            damping.push(RowView {
                name: u.name.clone(),
                cells: c
                    .experiments
                    .iter()
                    .map(|e| {
                        if e.name == u.experiment {
                            link_row_cells(&values_as_link(&u.values)).1
                        } else {
                            MISSING.to_string()
                        }
                    })
                    .collect(),
            });
        }
        let view = CompareView {
            warnings: c.warnings.clone(),
            levels: crate::html::LevelView::of(HTML_FILE, &c.level_dependence)?,
            version: self.version.to_string(),
            tolerance: tolerance_text(),
            experiments: c
                .experiments
                .iter()
                .enumerate()
                .map(|(i, e)| ExperimentView {
                    name: e.name.clone(),
                    colour: plots::experiment_css(i),
                    verdict: e.verdict.text.clone(),
                    verdict_class: match verdict_class(&e.verdict) {
                        "holds" => "ok",
                        "fails" => "bad",
                        _ => "",
                    },
                    warnings: e.n_warnings,
                })
                .collect(),
            svg,
            shared_links: shared_rows,
            unshared_links: c
                .unshared_links
                .iter()
                .map(|u| {
                    let (correction, zeta_fit) = link_row_cells(&values_as_link(&u.values));
                    UnsharedView {
                        name: u.name.clone(),
                        experiment: u.experiment.clone(),
                        correction,
                        zeta_fit,
                    }
                })
                .collect(),
            modes: c
                .modes
                .iter()
                .map(|m| ModeRowView {
                    index: m.index,
                    cells: m
                        .per_experiment
                        .iter()
                        .map(|v| {
                            let (pred, fit) = v
                                .as_ref()
                                .map_or((None, None), |v| (v.f_pred_hz, v.f_fit_hz));
                            PairView {
                                pred: opt(pred, 4),
                                fit: opt(fit, 4),
                            }
                        })
                        .collect(),
                })
                .collect(),
            damping,
            decays: c
                .decays
                .iter()
                .map(|d| DecayView {
                    experiment: d.experiment.clone(),
                    run: d.run.clone(),
                    channel: d.channel.clone(),
                    f: opt(d.f_hz, 4),
                    zeta: pm(d.zeta, d.zeta_std, 3),
                    method: d.method.clone().unwrap_or_else(|| MISSING.into()),
                })
                .collect(),
        };
        render(HTML_FILE, "compare.html", &view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(name: &str, c: f64, s: f64) -> LinkResult {
        LinkResult {
            name: name.into(),
            correction: Some(c),
            correction_std: Some(s),
            zeta_fit: Some(0.0101),
            ..Default::default()
        }
    }

    fn data() -> CompareData {
        let mut a = Summary::new("three-mass");
        a.links = vec![
            link("wire1", 0.70, 0.002),
            link("wire2", 0.72, 0.004),
            link("clamp", 1.3, 0.1),
        ];
        a.modes = vec![crate::ModeResult {
            index: 1,
            f_pred_hz: Some(18.1),
            f_fit_hz: Some(15.2),
            ..Default::default()
        }];
        let mut b = Summary::new("two-mass");
        b.links = vec![
            link("wire2", 0.99, 0.003),
            link("wire1", 0.98, 0.001),
            link("spring", 1.0, 0.01),
        ];
        b.warnings.push(crate::WarningEntry {
            code: "low-coherence".into(),
            message: "m".into(),
        });
        CompareData {
            experiments: vec![
                NamedSummary {
                    name: "A".into(),
                    summary: a,
                },
                NamedSummary {
                    name: "B".into(),
                    summary: b,
                },
            ],
        }
    }

    #[test]
    fn shared_links_are_aligned_by_name_and_the_rest_listed_apart() {
        let c = Comparison::new(&data());
        let shared: Vec<&str> = c.shared_links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(shared, ["wire1", "wire2"]);
        let wire1 = &c.shared_links[0].per_experiment;
        assert_eq!(wire1[0].as_ref().unwrap().correction, Some(0.70));
        assert_eq!(
            wire1[1].as_ref().unwrap().correction,
            Some(0.98),
            "B lists wire1 second"
        );
        let unshared: Vec<(&str, &str)> = c
            .unshared_links
            .iter()
            .map(|u| (u.name.as_str(), u.experiment.as_str()))
            .collect();
        assert_eq!(unshared, [("clamp", "A"), ("spring", "B")]);
        assert_eq!(c.modes.len(), 1);
        assert!(c.modes[0].per_experiment[1].is_none());
        assert_eq!(c.experiments[0].verdict.holds, Some(false));
        assert_eq!(c.experiments[1].verdict.holds, Some(true));
        assert_eq!(c.experiments[1].n_warnings, 1);
    }

    #[test]
    fn json_round_trips_and_html_shows_every_experiment() {
        let data = data();
        let json = CompareJson::new(&Comparison::new(&data))
            .serialize()
            .unwrap();
        let back: Comparison = serde_json::from_slice(&json).unwrap();
        assert_eq!(back, Comparison::new(&data));
        let v: serde_json::Value = serde_json::from_slice(&json).unwrap();
        assert_eq!(v["schema"], COMPARE_SCHEMA);
        let html = String::from_utf8(
            CompareHtml::new(&Comparison::new(&data), "ident 0.1.0")
                .serialize()
                .unwrap(),
        )
        .unwrap();
        for needle in [
            "0.700 ± 0.002 ✗",
            "0.9800 ± 0.0010",
            "<td>18.10 / 15.20</td><td>— / —</td>",
            "wire1 is 30 % ± 0.2 % softer",
            "clamp",
            "spring",
            "<svg",
            "k_fit / k_pred",
        ] {
            assert!(html.contains(needle), "compare.html lacks {needle:?}");
        }
        assert!(
            !html.contains("http://")
                || html.matches("http://").count() == html.matches("xmlns=\"http://").count()
        );
    }
}
